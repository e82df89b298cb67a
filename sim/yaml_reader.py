"""The one YAML reader of the project: tilt scripts (rig.script), scenes (sim.scene_file) and ball
files (rig.commands.mesh) all read their files through it, so they give one answer to every
question of syntax, and every error is one line, `FILE:LINE: message`, a `YamlInputError`.

What it reads (YAML 1.2 core schema, a safe subset of YAML):

- one document of mappings, lists and plain or quoted scalars, nested at most `MAX_DEPTH` deep
  (deeper is an error, never a RecursionError: the tree is built from PyYAML's event stream with
  an explicit stack, not by its recursive composer);
- numbers as YAML 1.2 writes them: `1`, `-3`, `0x1f`, `0o17`, `1.5`, `1e0`, `.5`, `.inf`,
  `.nan` (YAML 1.1, which PyYAML follows, reads `1e0` as text and `1:30` as 90: here `1:30` is
  text); a quoted scalar is always text; integers of more than `MAX_DIGITS` digits are refused;
- booleans `true` / `false` only (`yes`, `no`, `on`, `off` are text); `null`, `~` and an empty
  value are null;
- keys are names (scalars); a key given twice is an error in every file, naming both lines;
- no anchors, aliases, tags or merge keys (`&a`, `*a`, `!tag`, `<<`): refused with their line;
- control characters (PyYAML's ReaderError) and invalid UTF-8 are refused with their line and
  character or byte offset; a file over `MAX_FILE_BYTES` is refused before it is parsed.

The walker methods (`mapping`, `sequence`, `number`, `text`, `vector`, ...) check a value's type,
range and keys and raise the same error with the line of the value. `sim` stays at the bottom:
rig wraps these errors in its own `BadInput` where it needs to.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from sim.errors import SimInputError

MAX_DEPTH = 32                 # nesting of lists and mappings (the formats need 4)
MAX_DIGITS = 30                # digits of an integer
MAX_FILE_BYTES = 16 << 20      # a bigger tilt script, scene or ball file is not one
MAX_NAME = 200                 # characters of a name (a script's, a solid's, a kind)


class YamlInputError(SimInputError):
    """A YAML file that cannot be used; the message starts with `FILE:LINE:`."""


# --- the tree ------------------------------------------------------------------------------------

@dataclass
class Node:
    """A value of the document with its place in the file (1-based line and column)."""

    line: int
    column: int


@dataclass
class Scalar(Node):
    value: object = None   # None, bool, int, float or str, resolved by the YAML 1.2 core schema
    raw: str = ""           # the text as written
    quoted: bool = False


@dataclass
class Seq(Node):
    items: list = field(default_factory=list)


@dataclass
class Map(Node):
    keys: dict = field(default_factory=dict)     # name -> Scalar (the key node)
    values: dict = field(default_factory=dict)   # name -> Node


def kind_of(node: Node) -> str:
    """How a value reads in an error message."""
    if isinstance(node, Map):
        return "a mapping"
    if isinstance(node, Seq):
        return "a list"
    return repr(node.raw) if node.quoted else (node.raw if node.raw else "empty")


_INT = re.compile(r"[-+]?[0-9]+\Z")
_HEX = re.compile(r"0x[0-9a-fA-F]+\Z")
_OCT = re.compile(r"0o[0-7]+\Z")
_FLOAT = re.compile(r"[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?\Z")
_INF = re.compile(r"[-+]?\.(inf|Inf|INF)\Z")
_NAN = re.compile(r"\.(nan|NaN|NAN)\Z")


def resolve_plain(text: str):
    """The value of a plain (unquoted) scalar under the YAML 1.2 core schema; ValueError for an
    integer too long to be a number of ours."""
    if text in ("", "~", "null", "Null", "NULL"):
        return None
    if text in ("true", "True", "TRUE"):
        return True
    if text in ("false", "False", "FALSE"):
        return False
    digits = text.lstrip("+-")
    if _INT.match(text) or _HEX.match(text) or _OCT.match(text):
        if len(digits) > MAX_DIGITS:
            raise ValueError(f"integer of {len(digits)} digits (at most {MAX_DIGITS})")
        return int(text, 0) if not _INT.match(text) else int(text, 10)
    if _FLOAT.match(text):
        if len(digits) > 4 * MAX_DIGITS:
            raise ValueError(f"number of {len(digits)} characters")
        return float(text)
    if _INF.match(text):
        return -math.inf if text.startswith("-") else math.inf
    if _NAN.match(text):
        return math.nan
    return text


# --- reading -------------------------------------------------------------------------------------

def read_file(path, what: str = "file", error: type[YamlInputError] = YamlInputError) -> str:
    """The text of `path` as UTF-8; errors name the file (and, for bad bytes, line and byte offset)."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise error(f"{p}: no such {what}") from None
    except IsADirectoryError:
        raise error(f"{p}: is a folder, not a {what}") from None
    except OSError as exc:
        raise error(f"{p}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise error(f"{p}: over {MAX_FILE_BYTES >> 20} MiB, too big for a {what}")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise error(f"{p}:{line}: not UTF-8 text (byte offset {exc.start}: 0x{raw[exc.start]:02x})") from None


def parse(text: str, source: str, error: type[YamlInputError] = YamlInputError) -> Node | None:
    """The document in `text` as a tree of Map / Seq / Scalar (None for an empty document)."""
    try:
        return _build(yaml.parse(text, Loader=yaml.SafeLoader), source, error)
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1 if isinstance(exc.position, int) else 1
        char = exc.character if isinstance(exc.character, str) else chr(exc.character)
        raise error(f"{source}:{line}: control character {ord(char):#04x} (character offset "
                    f"{exc.position}) is not allowed in YAML") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else 1
        problem = " ".join(str(exc.problem or exc.context or "").split())
        raise error(f"{source}:{line}: YAML syntax error: {problem}") from None
    except yaml.YAMLError as exc:
        raise error(f"{source}:1: YAML error: {' '.join(str(exc).split())}") from None


def _build(events, source: str, error) -> Node | None:
    def fail(mark, message):
        return error(f"{source}:{mark.line + 1}: {message}")

    stack: list = []     # open containers: [node, pending key (Map only)]
    root = None
    documents = 0
    for event in events:
        if isinstance(event, yaml.DocumentStartEvent):
            documents += 1
            if documents > 1:
                raise fail(event.start_mark, "only one YAML document is allowed (found a second '---')")
            continue
        if isinstance(event, yaml.AliasEvent):
            raise fail(event.start_mark, f"aliases (*{event.anchor}) are not supported")
        if not isinstance(event, (yaml.ScalarEvent, yaml.SequenceStartEvent, yaml.MappingStartEvent,
                                  yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            continue
        if isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            node = stack.pop()[0]
        else:
            if event.anchor is not None:
                raise fail(event.start_mark, f"anchors (&{event.anchor}) are not supported")
            if event.tag not in (None, "!"):
                raise fail(event.start_mark, f"tags ({event.tag}) are not supported")
            line, col = event.start_mark.line + 1, event.start_mark.column + 1
            if isinstance(event, yaml.ScalarEvent):
                quoted = event.style is not None   # quoted or a block scalar: text
                if quoted:
                    value = event.value
                else:
                    try:
                        value = resolve_plain(event.value)
                    except ValueError as exc:
                        raise fail(event.start_mark, f"{event.value[:20]}...: {exc}") from None
                node = Scalar(line, col, value, event.value, quoted)
            else:
                if len(stack) >= MAX_DEPTH:
                    raise fail(event.start_mark, f"nested more than {MAX_DEPTH} levels deep")
                node = Seq(line, col) if isinstance(event, yaml.SequenceStartEvent) else Map(line, col)
                stack.append([node, None])
                continue
        if not stack:
            root = node
            continue
        parent = stack[-1]
        if isinstance(parent[0], Seq):
            parent[0].items.append(node)
        elif parent[1] is None:   # a key
            if not isinstance(node, Scalar) or node.value is None:
                raise error(f"{source}:{node.line}: a key must be a name, not {kind_of(node)}")
            name = node.raw
            if name == "<<" and not node.quoted:
                raise error(f"{source}:{node.line}: merge keys (<<) are not supported")
            if name in parent[0].keys:
                first = parent[0].keys[name].line
                raise error(f"{source}:{node.line}: duplicate key {name!r} (first given at line {first})")
            parent[1] = node
        else:
            key = parent[1]
            parent[0].keys[key.raw] = key
            parent[0].values[key.raw] = node
            parent[1] = None
    return root


# --- walking -------------------------------------------------------------------------------------

class Reader:
    """Reads a file's tree with checks; every error is `error` with `source:line: message`."""

    def __init__(self, source: str, error: type[YamlInputError] = YamlInputError):
        self.source = source
        self.error = error

    @classmethod
    def open(cls, path, what: str = "file", error: type[YamlInputError] = YamlInputError):
        """(reader, root node or None) of the file at `path`."""
        reader = cls(str(path), error)
        return reader, parse(read_file(path, what, error), str(path), error)

    def root(self, text: str) -> Node | None:
        """The tree of `text` (None when empty)."""
        return parse(text, self.source, self.error)

    def fail(self, node: Node | None, message: str) -> YamlInputError:
        line = node.line if node is not None else 1
        return self.error(f"{self.source}:{line}: {message}")

    def mapping(self, node: Node, what: str, allowed=None, required=()) -> dict:
        """name -> value node of a mapping; unknown keys (when `allowed` is given) and missing
        `required` keys are errors."""
        if not isinstance(node, Map):
            raise self.fail(node, f"{what} must be a mapping, not {kind_of(node)}")
        if allowed is not None:
            for name, key in node.keys.items():
                if name not in allowed:
                    raise self.fail(key, f"unknown key {name!r} in {what} (allowed: {', '.join(allowed)})")
        for name in required:
            if name not in node.values:
                raise self.fail(node, f"missing key {name!r} in {what}")
        return dict(node.values)

    def key(self, node: Map, name: str) -> Scalar:
        """The key node of `name` in a mapping (for errors about the key itself)."""
        return node.keys[name]

    def sequence(self, node: Node, what: str, min_items: int = 0) -> list:
        if not isinstance(node, Seq):
            raise self.fail(node, f"{what} must be a list, not {kind_of(node)}")
        if len(node.items) < min_items:
            raise self.fail(node, f"{what} must not be empty" if min_items == 1
                            else f"{what} needs at least {min_items} items")
        return list(node.items)

    def scalar(self, node: Node, what: str):
        if not isinstance(node, Scalar):
            raise self.fail(node, f"{what} must be a single value, not {kind_of(node)}")
        return node.value

    def number(self, node: Node, what: str, minimum=None, maximum=None, integer: bool = False,
               above=None) -> float | int:
        """A finite number (an int when `integer`) with minimum <= x <= maximum and x > above."""
        kind = "a whole number" if integer else "a number"
        value = node.value if isinstance(node, Scalar) else None
        if not isinstance(node, Scalar) or isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(node, f"{what} must be {kind}, not {kind_of(node)}")
        if not math.isfinite(value):
            raise self.fail(node, f"{what} must be a finite number, not {node.raw}")
        if integer and not isinstance(value, int):
            if not float(value).is_integer():
                raise self.fail(node, f"{what} must be a whole number, not {node.raw}")
            value = int(value)
        if (minimum is not None and value < minimum) or (maximum is not None and value > maximum) \
                or (above is not None and value <= above):
            raise self.fail(node, f"{what} must be {_range_text(minimum, maximum, above)}, not {node.raw}")
        return value

    def text(self, node: Node, what: str, choices=None, max_length: int = MAX_NAME) -> str:
        """A non-empty text of at most `max_length` characters (one of `choices` when given)."""
        value = self.scalar(node, what)
        if not isinstance(value, str) or not value:
            raise self.fail(node, f"{what} must be a name, not {kind_of(node)}")
        if len(value) > max_length:
            raise self.fail(node, f"{what} must be at most {max_length} characters, not {len(value)}")
        if choices is not None and value not in choices:
            raise self.fail(node, f"{what} must be one of {', '.join(choices)}, not {value!r}")
        return value

    def vector(self, node: Node, what: str, n: int, **limits) -> tuple:
        """A list of exactly `n` numbers (each checked as by `number`)."""
        if not isinstance(node, Seq) or len(node.items) != n:
            got = f"{len(node.items)} items" if isinstance(node, Seq) else kind_of(node)
            raise self.fail(node, f"{what} must be a list of {n} numbers, not {got}")
        return tuple(self.number(v, f"{what}[{i}]", **limits) for i, v in enumerate(node.items))


def _range_text(minimum, maximum, above) -> str:
    if above is not None:
        return f"above {above:g}" + (f" and at most {maximum:g}" if maximum is not None else "")
    if minimum is not None and maximum is not None:
        return f"from {minimum:g} to {maximum:g}"
    if minimum is not None:
        return f"at least {minimum:g}"
    return f"at most {maximum:g}"
