"""`rig.yaml`: the settings of `droplet-rig run` in a file instead of a long command line.

Found in the working folder (./rig.yaml) or given with `--config FILE`; the command line
overrides it; read through the project's one YAML reader (sim.yaml_reader), so every error is
one line naming the file and the line. Every key is optional:

    port: /dev/ttyUSB0          # serial device or pyserial URL (default: find a board)
    baud: 115200
    rate_hz: 200                # SET_RATE sent to the board at start (100..1000)
    commands: [LEVEL]           # commands sent at start, in order (NAME or NAME:ARG)
    surface: marching           # surface method: marching or octree
    cube_size: 0.15             # relative to the droplet's influence radius
    movement: following         # following or interpolation
    merge: momentum             # momentum or thesis
    density: wyvill             # blinn, murakami, nishimura, nishimura_printed or wyvill
    scene: thesis               # bundled level name or a scene file (relative to this file)
    size: [1280, 720]           # render size in pixels
    fps: 30                     # frames per second of device time
    record: run.mcap            # also record the raw bytes (relative to this file)
    route: a                    # bundled route when there is no board
    speed: 1.0                  # replay / emulation speed (0 = as fast as possible)
    headless: false
    out: out                    # folder of the headless files (relative to this file)

`droplet-rig run --print-config` prints the merged settings (file, then command line) as YAML.
"""
from __future__ import annotations

from pathlib import Path

from rig.errors import BadInput
from sim.yaml_reader import Reader, YamlInputError

DEFAULT_NAME = "rig.yaml"


class ConfigError(YamlInputError):
    """A rig.yaml that cannot be used; the message starts with `FILE:LINE:`."""


def _choice(*names):
    return lambda r, node, what: r.text(node, what, choices=names)


def _number(integer=False, **limits):
    return lambda r, node, what: r.number(node, what, integer=integer, **limits)


def _text(r, node, what):
    return r.text(node, what, max_length=4096)


def _flag(r, node, what):
    value = r.scalar(node, what)
    if not isinstance(value, bool):
        raise r.fail(node, f"{what} must be true or false")
    return value


def _path(r, node, what):
    """A path, relative to the config file's folder."""
    text = r.text(node, what, max_length=4096)
    p = Path(text)
    return p if p.is_absolute() else Path(r.source).resolve().parent / p


def _size(r, node, what):
    return tuple(int(v) for v in r.vector(node, what, 2, minimum=16, maximum=8192))


def _commands(r, node, what):
    return [r.text(item, f"{what}[{i}]", max_length=64) for i, item in enumerate(r.sequence(node, what))]


def _scene(r, node, what):
    text = r.text(node, what, max_length=4096)
    p = Path(text)
    if p.suffix in (".yaml", ".yml") and not p.is_absolute():
        return str(Path(r.source).resolve().parent / p)
    return text


# key -> (argparse dest of `droplet-rig run`, value reader)
KEYS = {
    "port": ("port", _text),
    "baud": ("baud", _number(integer=True, minimum=50, maximum=4_000_000)),
    "rate_hz": ("rate_hz", _number(integer=True, minimum=100, maximum=1000)),
    "commands": ("commands", _commands),
    "surface": ("surface", _choice("marching", "octree")),
    "cube_size": ("cube_size", _number(above=0, maximum=10)),
    "movement": ("movement", _choice("following", "interpolation")),
    "merge": ("merge", _choice("momentum", "thesis")),
    "density": ("density", _choice("blinn", "murakami", "nishimura", "nishimura_printed", "wyvill")),
    "scene": ("scene", _scene),
    "size": ("size", _size),
    "fps": ("fps", _number(above=0, maximum=1000)),
    "record": ("record", _path),
    "route": ("route", _choice("a", "b", "c", "d")),
    "speed": ("speed", _number(minimum=0, maximum=1000)),
    "headless": ("headless", _flag),
    "out": ("out", _path),
}


def find_config(given: Path | None, cwd: Path | None = None) -> Path | None:
    """The config file to read: the one given (which must exist), else ./rig.yaml if present."""
    if given is not None:
        if not given.is_file():
            raise BadInput(f"{given}: no such config file")
        return given
    candidate = (cwd or Path.cwd()) / DEFAULT_NAME
    return candidate if candidate.is_file() else None


def load_config(path: Path) -> dict:
    """argparse dest -> value of the settings in a rig.yaml (ConfigError with FILE:LINE)."""
    reader, root = Reader.open(path, "config file", ConfigError)
    if root is None:
        return {}
    values = reader.mapping(root, "the config", allowed=tuple(KEYS))
    out = {}
    for key, node in values.items():
        dest, read = KEYS[key]
        out[dest] = read(reader, node, key)
    return out


def as_yaml(settings: dict) -> str:
    """The settings of `run` as rig.yaml text (for --print-config), keys in KEYS order."""
    import yaml

    by_dest = {dest: key for key, (dest, _) in KEYS.items()}
    plain = {}
    for dest, key in by_dest.items():
        value = settings.get(dest)
        if isinstance(value, Path):
            value = str(value)
        elif isinstance(value, tuple):
            value = list(value)
        plain[key] = value
    return yaml.safe_dump(plain, sort_keys=False, default_flow_style=None)
