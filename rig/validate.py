"""One validation layer for every command: numbers, paths, memory bounds, safe outputs.

Every check raises rig.errors.BadInput with one line that names the argument or the file and
says what is allowed (the range, the limit); rig.cli maps it to exit code 2. Commands call these
before they start anything, so a bad argument never leaves a process, a pty or a file behind.

Memory: work whose size the input decides (a script's duration times its rate, a mesh's cube
size) is estimated before anything is allocated and refused above the limit: 2 GiB by default,
`--max-memory SIZE` on every command (or DROPLET_MAX_MEMORY in the environment) to change it.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import tempfile
from contextlib import contextmanager
from pathlib import Path

from rig.errors import BadInput

DEFAULT_MEMORY_LIMIT = 2 << 30
MEMORY_ENV = "DROPLET_MAX_MEMORY"
_limit: int | None = None

_UNITS = {"": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}


def parse_size(text: str) -> int:
    """'512M', '2G', '1.5GiB', '4096' -> bytes; ValueError if not a size."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*([kKmMgGtT]?)(i?[bB])?\s*", str(text))
    if not m:
        raise ValueError(f"not a size: {text!r} (e.g. 512M, 4G)")
    value = float(m.group(1)) * _UNITS[m.group(2).lower()]
    if not math.isfinite(value) or value < 1 << 20 or value > 1 << 50:
        raise ValueError(f"{text!r}: give from 1M to 1024T")
    return int(value)


def size_arg(text: str) -> int:
    """argparse type of --max-memory."""
    try:
        return parse_size(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def format_bytes(n: float) -> str:
    """1536 -> '1.5 KiB'."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.3g} {unit}"
        n /= 1024.0
    return f"{n:.3g} EiB"


def memory_limit() -> int:
    """The memory limit in force: --max-memory, else DROPLET_MAX_MEMORY, else 2 GiB."""
    if _limit is not None:
        return _limit
    env = os.environ.get(MEMORY_ENV)
    if env:
        try:
            return parse_size(env)
        except ValueError:
            raise BadInput(f"{MEMORY_ENV}={env}: not a size (e.g. 512M, 4G)") from None
    return DEFAULT_MEMORY_LIMIT


def set_memory_limit(limit: int | None) -> None:
    """Set (or with None, reset to the default) the limit of memory_limit()."""
    global _limit
    _limit = limit


def check_memory(estimate: float, what: str) -> None:
    """BadInput if `estimate` bytes are over the limit; `what` says what needs them."""
    limit = memory_limit()
    if not estimate <= limit:
        raise BadInput(f"{what} needs about {format_bytes(estimate)}, over the memory limit of "
                       f"{format_bytes(limit)} (raise it with --max-memory SIZE)")


# --- numbers -------------------------------------------------------------------------------------

def range_text(minimum=None, maximum=None, above=None) -> str:
    parts = []
    if above is not None:
        parts.append(f"above {above:g}")
    if minimum is not None:
        parts.append(f"at least {minimum:g}")
    if maximum is not None:
        parts.append(f"at most {maximum:g}")
    return " and ".join(parts) if parts else "finite"


def number(name: str, value, minimum=None, maximum=None, above=None):
    """`value` if it is a finite number in range, else BadInput naming `name` and the range."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise BadInput(f"{name} {value}: must be a finite number, {range_text(minimum, maximum, above)}")
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum) \
            or (above is not None and value <= above):
        raise BadInput(f"{name} {value:g}: must be {range_text(minimum, maximum, above)}")
    return value


# --- paths ---------------------------------------------------------------------------------------

def input_file(path, name: str = "input") -> Path:
    """An existing, readable regular file."""
    p = Path(path)
    if not p.exists():
        hint = " (a dangling link)" if p.is_symlink() else ""
        raise BadInput(f"{p}: no such file{hint}")
    if p.is_dir():
        raise BadInput(f"{p}: is a folder, not a {name} file")
    if not os.access(p, os.R_OK):
        raise BadInput(f"{p}: permission denied (cannot read the {name})")
    return p


def _writable_folder(folder: Path, what: Path) -> None:
    if not folder.exists():
        raise BadInput(f"{what}: the folder {folder} does not exist")
    if not folder.is_dir():
        raise BadInput(f"{what}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise BadInput(f"{what}: permission denied (cannot write in {folder})")


def output_file(path, name: str = "output") -> Path:
    """A file we may write: not a folder, its folder exists and is writable."""
    p = Path(path)
    if p.is_dir():
        raise BadInput(f"{p}: is a folder; give a file name for the {name}")
    if p.exists() and not os.access(p, os.W_OK):
        raise BadInput(f"{p}: permission denied (cannot write the {name})")
    _writable_folder(p.parent if str(p.parent) else Path("."), p)
    return p


def output_folder(path, name: str = "output") -> Path:
    """A folder we may write into: existing or creatable (its parent exists), not a file."""
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise BadInput(f"{p}: is a file, not a folder (give a folder for the {name})")
        if not os.access(p, os.W_OK | os.X_OK):
            raise BadInput(f"{p}: permission denied (cannot write in it)")
        return p
    _writable_folder(p.parent if str(p.parent) else Path("."), p)
    return p


def link_path(path, target_prefix: str = "/dev/pts/") -> Path:
    """A path for a symlink to a pty: free, or a symlink of ours (pointing into /dev/pts/), in a
    writable folder. Anything else already there (a file, a folder, a link to a real serial
    port) is the user's and is never replaced."""
    p = Path(path)
    if p.is_symlink():
        target = os.readlink(p)
        if not target.startswith(target_prefix):
            raise BadInput(f"--link {p}: a symlink to {target} is already there (not a pty link of ours); "
                           "remove it or choose another path")
    elif p.is_dir():
        raise BadInput(f"--link {p}: is a folder; give a path for the link")
    elif p.exists():
        raise BadInput(f"--link {p}: a file is already there; it would be replaced (remove it or choose another path)")
    _writable_folder(p.parent if str(p.parent) else Path("."), Path(f"--link {p}"))
    return p


@contextmanager
def atomic_output(path, suffix: str | None = None):
    """Yield a temporary path beside `path`; on success it is renamed onto `path`, on any error
    (or Ctrl-C) it is removed, so a failed run leaves neither half a file nor a lost old one.
    A `path` that exists and is no regular file (/dev/null, a fifo) is yielded as it is."""
    p = Path(path)
    if p.exists() and not p.is_file():  # /dev/null, a fifo: written in place, never replaced
        yield p
        return
    folder = p.parent if str(p.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=suffix if suffix is not None else (p.suffix or ".tmp"),
                               dir=folder)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())   # mkstemp makes 0600; a plain open() would not
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
