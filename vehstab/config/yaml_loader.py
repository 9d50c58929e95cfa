"""Position-aware YAML reading for configs.

``Loader`` is a ``yaml.SafeLoader`` subclass with stricter scalar resolution (``1e-3`` is a
float, ``010`` is refused instead of read as octal 8, sexagesimal and hex forms are plain
strings).  It composes the node tree, records the node of every key path (for
FILE:LINE:COL in errors), and rejects duplicate keys, which PyYAML would silently drop.
"""

from __future__ import annotations

import math
import os
import re
import sys
from pathlib import Path
from typing import Any

import yaml

from vehstab.errors import ConfigError

_MAX_DEPTH = 32
_MAX_NODES = 100_000             # values after alias expansion
_MAX_COMPOSED = 20_000           # nodes in the text itself: PyYAML composes ~12,000 a second
MAX_BYTES = 10_000_000

_T = "tag:yaml.org,2002:"
_NULL, _BOOL, _INT, _FLOAT, _STR = (_T + s for s in ("null", "bool", "int", "float", "str"))
_SEQ, _MAP = _T + "seq", _T + "map"
_TEXT_TAGS = {_STR, _T + "timestamp", _T + "value", _T + "merge"}


def got_text(node: yaml.Node) -> str:
    """Short text of what the file holds at `node`, for ``(got X)``."""
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return f"a list of {len(node.value)} item{'s' if len(node.value) != 1 else ''}"
    text = str(node.value)
    if node.tag == _NULL and not text:
        return "an empty value"
    text = repr(text) if node.tag in _TEXT_TAGS else text
    return text if len(text) <= 40 else text[:37] + "..."


def positioned_error(message: str, source: str, node: yaml.Node | None, path: str) -> ConfigError:
    mark = getattr(node, "start_mark", None)
    return ConfigError(message, source=source, key_path=path or None,
                       line=mark.line + 1 if mark else None,
                       column=mark.column + 1 if mark else None)


def _parse_float(text: str) -> float:
    """YAML float text (``1e-3``, ``-.inf``, ``1_000.5``) to float; ValueError if bad."""
    t = text.replace("_", "").lower()
    body = t.lstrip("+-")
    if body == ".inf":
        return -math.inf if t.startswith("-") else math.inf
    return math.nan if body == ".nan" else float(t)


class Loader(yaml.SafeLoader):
    """SafeLoader that composes a node tree and walks it into plain data.

    Records the value node (`nodes`) and key node (`key_nodes`) of every key path, and
    rejects duplicate keys at the second occurrence.
    """

    yaml_implicit_resolvers = {
        first: [(tag, rx) for tag, rx in resolvers if tag not in (_INT, _FLOAT)]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}

    def __init__(self, text: str, source: str) -> None:
        super().__init__(text)
        self.source = source
        self.nodes: dict[str, yaml.Node] = {}
        self.key_nodes: dict[str, yaml.Node] = {}
        self._count = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        # Counted as composed, so that a huge document stops at its 20,001st node (under two
        # seconds) instead of after composing all of it (43 s for 238k equilibria).
        self._composed = getattr(self, "_composed", 0) + 1
        if self._composed > _MAX_COMPOSED:
            raise positioned_error(f"the document has more than {_MAX_COMPOSED:,} YAML values, keys and list "
                                   "items (this is the next); a vehicle config has a few hundred, about 10 per "
                                   "equilibrium; expected fewer equilibria (to analyse one motion over many "
                                   "parameter values, use vehstab sweep)", self.source, self.peek_event(), "")
        return super().compose_node(parent, index)

    def load_tree(self) -> Any:
        """Compose the single document and return it as dicts, lists and scalars."""
        root = self.get_single_node()
        if root is None:
            return None
        self.nodes[""] = root
        return self._walk(root, "", 0)

    def _walk(self, node: yaml.Node, path: str, depth: int) -> Any:
        self._count += 1
        if depth > _MAX_DEPTH:
            raise positioned_error(f"document nests too deeply (more than {_MAX_DEPTH} levels); "
                         "expected a plain configuration mapping", self.source, node, path)
        if self._count > _MAX_NODES:
            # Composition stops at _MAX_NODES nodes, so only aliases can get here.
            raise positioned_error(f"document expands too many aliases (to more than {_MAX_NODES:,} values); "
                         "expected a plain configuration mapping (few or no aliases)", self.source, node, path)
        if not isinstance(node, yaml.ScalarNode) and node.tag not in (_SEQ, _MAP):
            raise positioned_error(f"unsupported YAML tag (got {node.tag}); expected plain lists and "
                         "mappings without tags", self.source, node, path)
        if isinstance(node, yaml.SequenceNode):
            items = []
            for i, item in enumerate(node.value):
                self.nodes[f"{path}[{i}]"] = item
                items.append(self._walk(item, f"{path}[{i}]", depth + 1))
            return items
        if not isinstance(node, yaml.MappingNode):
            return self._scalar(node, path)
        out: dict[str, Any] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise positioned_error(f"mapping keys must be plain words (got {got_text(key_node)}); "
                             "expected a key such as 'semiaxes'", self.source, key_node, path)
            key = str(key_node.value)
            sub = f"{path}.{key}" if path else key
            if key in out:
                first = self.key_nodes[sub].start_mark.line + 1
                raise positioned_error(f"duplicate key (got {key!r} again, first at line {first}); "
                             "expected each key once (YAML would silently keep the last)",
                             self.source, key_node, sub)
            self.key_nodes[sub], self.nodes[sub] = key_node, value_node
            out[key] = self._walk(value_node, sub, depth + 1)
        return out

    def _scalar(self, node: yaml.Node, path: str) -> Any:
        tag, text = node.tag, str(node.value)
        try:
            if tag == _NULL:
                return None
            if tag == _BOOL:
                return self.bool_values[text.lower()]
            if tag == _INT:
                digits = text.replace("_", "").lstrip("+-")
                if len(digits) > 1 and digits.startswith("0") and digits.isdigit():
                    raise positioned_error(f"ambiguous octal-looking integer (got {text}; YAML 1.1 "
                                 "would read a leading 0 as octal); expected a decimal "
                                 f"number without leading zeros, e.g. {int(digits)}",
                                 self.source, node, path)
                return int(text.replace("_", ""))
            if tag == _FLOAT:
                return _parse_float(text)
        except (KeyError, ValueError) as exc:
            if isinstance(exc, ConfigError):
                raise
            raise positioned_error(f"not a valid {tag.rsplit(':', 1)[-1]} (got {got_text(node)}); "
                         "expected a plain number, true/false or text", self.source, node,
                         path) from None
        if tag in _TEXT_TAGS:
            return text
        raise positioned_error(f"unsupported YAML tag (got {tag}); expected plain numbers, lists "
                     "and text without tags", self.source, node, path)


# Plain resolution for numbers: decimal integers (leading zeros are refused later),
# floats with a dot and/or an exponent (sign of the exponent optional), inf and nan.
Loader.add_implicit_resolver(_INT, re.compile(r"^[-+]?[0-9][0-9_]*$"),
                              list("-+0123456789"))
Loader.add_implicit_resolver(_FLOAT, re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*\.[0-9_]*|\.[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)?
        |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
        |[-+]?\.(?:inf|Inf|INF)|[-+]?\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def decode_text(data: bytes, source: str) -> str:
    """UTF-8 (optional BOM) bytes to text, or a positioned ConfigError."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ConfigError(f"not UTF-8 text (got byte 0x{data[exc.start]:02x} at offset "
                          f"{exc.start}); expected a UTF-8 encoded YAML file",
                          source=source, line=line, column=col) from None




def parse_tree(text: str, source: str) -> tuple[Any, "Loader"]:
    """Compose YAML text into plain data plus the loader holding every key's node."""
    loader: Loader | None = None
    try:
        loader = Loader(text, source)
        tree = loader.load_tree()
    except ConfigError:
        raise
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = "; ".join(str(s) for s in (exc.context, exc.problem) if s)
        raise ConfigError(f"invalid YAML: {what}; expected valid YAML syntax (check "
                          "indentation, ':' after keys and quotes; tabs cannot indent)",
                          source=source, line=mark.line + 1 if mark else None,
                          column=mark.column + 1 if mark else None) from None
    except yaml.reader.ReaderError as exc:
        pos = max(0, min(int(exc.position), len(text)))
        raise ConfigError(f"invalid character in YAML text (got U+{exc.character:04X}); "
                          "expected printable text", source=source,
                          line=text.count("\n", 0, pos) + 1,
                          column=pos - (text.rfind("\n", 0, pos) + 1) + 1) from None
    except (yaml.YAMLError, RecursionError, ValueError, TypeError) as exc:
        raise ConfigError(f"cannot parse YAML ({type(exc).__name__}: {exc}); expected a "
                          "plain YAML mapping", source=source) from None
    finally:
        if loader is not None:
            loader.dispose()
    if tree is None:
        raise ConfigError("empty configuration (the document has no content); expected a "
                          "YAML mapping with at least 'semiaxes'", source=source)
    return tree, loader


_READ_ERRORS = {FileNotFoundError: "file not found", IsADirectoryError: "is a directory",
                PermissionError: "permission denied"}
# The example configs shipped in the package (``vehstab.example``; a link to the repository's
# configs/).  A path that is not found but names one of them says where it is: the README
# and ``vehstab --help`` start from configs/remus100.yaml, which is only there in a clone.
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _example_hint(name: str) -> str:
    """Where the shipped example ``name`` names is ('configs/remus100.yaml', 'remus100'), or ''."""
    stem = Path(name).name
    stem = stem[:-5] if stem.endswith(".yaml") else stem
    path = EXAMPLES / f"{stem}.yaml"
    try:
        shipped = bool(stem) and path.is_file()
    except (OSError, ValueError):                  # a name no file system can hold: no example either
        shipped = False
    return f" (the example {stem!r} ships with vehstab: {path})" if shipped else ""


def _strerror(exc: Exception) -> str:
    return str(getattr(exc, "strerror", None) or exc)


def _read_stdin() -> str:
    stream = sys.stdin
    try:
        if stream is None:
            raise OSError("no standard input")
        buffer = getattr(stream, "buffer", None)
        # At most one byte more than the limit, as for a file: `yes | vehstab analyze -`
        # must stop at 10 MB, not grow until the machine gives out.
        data = buffer.read(MAX_BYTES + 1) if buffer is not None else stream.read(MAX_BYTES + 1)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read standard input ({exc}); expected YAML text on "
                          "stdin", source="<stdin>") from None
    if len(data) > MAX_BYTES:
        raise ConfigError(f"standard input holds more than {MAX_BYTES:,} bytes; expected a YAML vehicle config "
                          f"(a few kB; at most {MAX_BYTES:,} bytes)", source="<stdin>")
    return decode_text(bytes(data), "<stdin>") if not isinstance(data, str) else data




def read_source(path: str | os.PathLike[str]) -> tuple[str, str]:
    """The text of a config file (``"-"``: stdin) and the name to report it by."""
    try:
        name = os.fspath(path)
        name = os.fsdecode(name) if isinstance(name, bytes) else name
    except TypeError:
        raise ConfigError(f"invalid path (got {type(path).__name__}); expected a file "
                          "name or '-'") from None
    if name == "-":
        return _read_stdin(), "<stdin>"
    try:
        if os.path.isdir(name):
            raise IsADirectoryError(name)
        with open(name, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
        if len(data) > MAX_BYTES:
            raise OSError(f"larger than {MAX_BYTES} bytes")
    except (OSError, ValueError) as exc:
        why = _READ_ERRORS.get(type(exc), f"cannot read file ({_strerror(exc)})")
        hint = _example_hint(name) if isinstance(exc, FileNotFoundError) else ""
        raise ConfigError(f"{why} (got {name!r}); expected a readable YAML file{hint}",
                          source=name) from None
    return decode_text(data, name), name
