"""Configuration files: YAML text -> validated, frozen `VehicleConfig`.

The YAML is composed (not constructed) by `_Loader`, a `yaml.SafeLoader` subclass with
stricter scalar resolution (``1e-3`` is a float, ``010`` is refused instead of read as
octal 8, sexagesimal and hex forms are plain strings) that records the node of every
key path and rejects duplicate keys. Validation is hand-written so that every failure is
a `ConfigError` with file, line, column, key path and a message of the form
``what is wrong (got X); expected Y``. Nothing here prints or exits, and no other
exception type escapes, whatever the input.
"""

from __future__ import annotations

import difflib
import math
import os
import re
import sys
from dataclasses import dataclass
from typing import Any

import yaml

from vehstab.errors import ConfigError
from vehstab.physics.equilibria import AXIS_NAMES, AxialMotion
from vehstab.physics.vehicle import Vehicle

__all__ = ["VehicleConfig", "load_config", "parse_config", "default_motions"]

MASS_TOLERANCE = 0.02
SEMIAXIS_RANGE = (1e-6, 1e6)
DENSITY_RANGE = (1e-3, 1e5)
GRAVITY_RANGE = (1e-6, 1e3)
FAMILIES = ("axial",)
TOP_KEYS = ("name", "fluid_density", "gravity", "semiaxes", "mass", "cg_offset",
            "inertia", "equilibria")
MOTION_KEYS = ("name", "family", "axis", "speed", "spin")
_MAX_DEPTH = 32
_MAX_NODES = 100_000
_MAX_BYTES = 10_000_000
_RANGE_WHY = ("is outside the range where the model is meaningful and floating-point "
              "arithmetic is safe")

_T = "tag:yaml.org,2002:"
_NULL, _BOOL, _INT, _FLOAT, _STR = (_T + s for s in ("null", "bool", "int", "float", "str"))
_SEQ, _MAP = _T + "seq", _T + "map"
_TEXT_TAGS = {_STR, _T + "timestamp", _T + "value", _T + "merge"}


@dataclass(frozen=True)
class VehicleConfig:
    """A validated configuration.

    Parameters
    ----------
    vehicle
        The vehicle, with Python floats and tuples (mass None: neutral; inertia None:
        uniform solid ellipsoid).
    motions
        The steady motions to analyse, in file order (or the default set).
    source
        File name, ``"<stdin>"`` or ``"<string>"``.
    notes
        Informational remarks for the user (defaults used, accepted mass difference).
    displaced_mass
        rho*(4/3)*pi*a1*a2*a3, in kg.
    """

    vehicle: Vehicle
    motions: tuple[AxialMotion, ...]
    source: str
    notes: tuple[str, ...]
    displaced_mass: float


def default_motions(cg_offset: float) -> tuple[AxialMotion, ...]:
    """The default set: rest, then surge, sway and heave at 1 m/s, all without spin.

    Parameters
    ----------
    cg_offset
        The CG offset l in m; unused (without spin these are equilibria for any l).

    Returns
    -------
    tuple of AxialMotion
    """
    del cg_offset
    return (AxialMotion("rest", 0, 0.0, 0.0), AxialMotion("surge", 0, 1.0, 0.0),
            AxialMotion("sway", 1, 1.0, 0.0), AxialMotion("heave", 2, 1.0, 0.0))


def _got(node: yaml.Node) -> str:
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


def _error(message: str, source: str, node: yaml.Node | None, path: str) -> ConfigError:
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


class _Loader(yaml.SafeLoader):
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

    def load_tree(self) -> Any:
        """Compose the single document and return it as dicts, lists and scalars."""
        root = self.get_single_node()
        if root is None:
            return None
        self.nodes[""] = root
        return self._walk(root, "", 0)

    def _walk(self, node: yaml.Node, path: str, depth: int) -> Any:
        self._count += 1
        if depth > _MAX_DEPTH or self._count > _MAX_NODES:
            raise _error("document nests too deeply or expands too many aliases; "
                         "expected a plain configuration mapping", self.source, node, path)
        if not isinstance(node, yaml.ScalarNode) and node.tag not in (_SEQ, _MAP):
            raise _error(f"unsupported YAML tag (got {node.tag}); expected plain lists and "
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
                raise _error(f"mapping keys must be plain words (got {_got(key_node)}); "
                             "expected a key such as 'semiaxes'", self.source, key_node, path)
            key = str(key_node.value)
            sub = f"{path}.{key}" if path else key
            if key in out:
                first = self.key_nodes[sub].start_mark.line + 1
                raise _error(f"duplicate key (got {key!r} again, first at line {first}); "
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
                    raise _error(f"ambiguous octal-looking integer (got {text}; YAML 1.1 "
                                 "would read a leading 0 as octal); expected a decimal "
                                 f"number without leading zeros, e.g. {int(digits)}",
                                 self.source, node, path)
                return int(text.replace("_", ""))
            if tag == _FLOAT:
                return _parse_float(text)
        except (KeyError, ValueError) as exc:
            if isinstance(exc, ConfigError):
                raise
            raise _error(f"not a valid {tag.rsplit(':', 1)[-1]} (got {_got(node)}); "
                         "expected a plain number, true/false or text", self.source, node,
                         path) from None
        if tag in _TEXT_TAGS:
            return text
        raise _error(f"unsupported YAML tag (got {tag}); expected plain numbers, lists "
                     "and text without tags", self.source, node, path)


# Plain resolution for numbers: decimal integers (leading zeros are refused later),
# floats with a dot and/or an exponent (sign of the exponent optional), inf and nan.
_Loader.add_implicit_resolver(_INT, re.compile(r"^[-+]?[0-9][0-9_]*$"),
                              list("-+0123456789"))
_Loader.add_implicit_resolver(_FLOAT, re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*\.[0-9_]*|\.[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)?
        |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
        |[-+]?\.(?:inf|Inf|INF)|[-+]?\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


class _Checker:
    """Validates the walked tree; every failure is a positioned `ConfigError`."""

    def __init__(self, loader: _Loader, source: str) -> None:
        self.nodes, self.key_nodes, self.source = loader.nodes, loader.key_nodes, source

    def fail(self, path: str, what: str, expected: str, *, key: bool = False,
             got: str | None = None, show_got: bool = True, hint: str = "") -> ConfigError:
        """Error ``what (got X); expected Y`` at the value (or key) of `path`."""
        node, at = None, path
        if key and path in self.key_nodes:
            node = self.key_nodes[path]
        while node is None:
            if at in self.nodes:
                node = self.nodes[at]
            else:  # a missing key: point at the enclosing mapping
                cut = max(at.rfind("."), at.rfind("["))
                at = at[:cut] if cut > 0 else ""
        if got is None and show_got and at == path:
            got = _got(node)
        return _error(f"{what}{f' (got {got})' if got else ''}; {hint}expected {expected}",
                      self.source, node, path)

    def check_keys(self, mapping: dict[str, Any], prefix: str,
                   allowed: tuple[str, ...]) -> None:
        """Refuse unknown keys, suggesting the closest valid one."""
        for key in mapping:
            if key not in allowed:
                close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
                hint = f"did you mean {close[0]!r}? " if close else ""
                raise self.fail(_join(prefix, key), "unknown key",
                                f"one of {', '.join(allowed)}", key=True, hint=hint)

    def require(self, mapping: dict[str, Any], prefix: str, key: str, expected: str) -> Any:
        """The value of a required key."""
        if key not in mapping:
            raise self.fail(_join(prefix, key), f"required key {key!r} is missing",
                            f"{key}: {expected}", show_got=False)
        return mapping[key]

    def number(self, value: Any, path: str, expected: str, *, positive: bool = False,
               bounds: tuple[float, float] | None = None, unit: str = "") -> float:
        """A finite float (ints accepted, bools and text refused), optionally > 0 and in
        `bounds`."""
        if isinstance(value, bool):
            raise self.fail(path, "must be a number, not a boolean", expected)
        if value is None:
            raise self.fail(path, "missing value", expected)
        if not isinstance(value, (int, float)):
            raise self.fail(path, "must be a number", expected)
        try:
            x = float(value)
        except OverflowError:
            raise self.fail(path, "is too large to be a float", expected) from None
        if not math.isfinite(x):
            raise self.fail(path, "must be finite", expected)
        if positive and x <= 0:
            raise self.fail(path, "must be > 0", expected)
        if bounds and not bounds[0] <= x <= bounds[1]:
            raise self.fail(path, _RANGE_WHY,
                            f"{expected} between {bounds[0]:g} and {bounds[1]:g} {unit}")
        return x

    def triple(self, value: Any, path: str, expected: str, item: str,
               bounds: tuple[float, float] | None = None) -> tuple[float, float, float]:
        """A list of exactly 3 positive finite numbers."""
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(path, "must be a list of exactly 3 numbers", expected)
        a, b, c = (self.number(v, f"{path}[{i}]", item, positive=True, bounds=bounds,
                               unit=item.rsplit(" ", 1)[-1]) for i, v in enumerate(value))
        return a, b, c

    def motion(self, item: Any, prefix: str, cg_offset: float,
               seen: dict[str, str]) -> AxialMotion:
        """One entry of ``equilibria``."""
        if not isinstance(item, dict):
            raise self.fail(prefix, "each equilibrium must be a mapping",
                            "name: ..., axis: b1|b2|b3, speed: ..., spin: ...")
        self.check_keys(item, prefix, MOTION_KEYS)
        family = item.get("family", "axial")
        if family not in FAMILIES or not isinstance(family, str):
            raise self.fail(f"{prefix}.family", "unknown equilibrium family",
                            f"one of {', '.join(FAMILIES)}")
        name = self.require(item, prefix, "name", "a unique label such as cruise")
        if not isinstance(name, str) or not name.strip():
            raise self.fail(f"{prefix}.name", "must be a non-empty string",
                            'a label (quote it if it looks like a number: "1")')
        if name in seen:
            raise self.fail(f"{prefix}.name", "duplicate equilibrium name",
                            f"a unique name ({name!r} is already used by {seen[name]})")
        seen[name] = prefix
        axis_name = self.require(item, prefix, "axis", "b1, b2 or b3")
        if not isinstance(axis_name, str) or axis_name not in AXIS_NAMES:
            raise self.fail(f"{prefix}.axis", "unknown axis",
                            f"one of {', '.join(AXIS_NAMES)}")
        axis = AXIS_NAMES.index(axis_name)
        speed = self.number(item.get("speed", 0.0), f"{prefix}.speed",
                            "a signed speed in m/s")
        spin = self.number(item.get("spin", 0.0), f"{prefix}.spin",
                           "a signed spin rate in rad/s")
        if cg_offset != 0 and axis != 2 and spin != 0:
            raise self.fail(f"{prefix}.spin", f"spin about horizontal axis {axis_name} "
                            "with cg_offset != 0 is not a relative equilibrium",
                            "spin: 0, or axis: b3 (or cg_offset: 0)", got=f"{spin:g} rad/s")
        return AxialMotion(name, axis, speed, spin)


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _build(tree: dict[str, Any], chk: _Checker, source: str) -> VehicleConfig:
    """Validate the top-level mapping and assemble the config."""
    chk.check_keys(tree, "", TOP_KEYS)
    notes: list[str] = []
    name = tree.get("name")
    if "name" in tree and not isinstance(name, str):
        raise chk.fail("name", "must be a string", 'a label (quote it: "...")')
    rho = chk.number(tree.get("fluid_density", 1025.0), "fluid_density",
                     "a positive density in kg/m^3", positive=True, bounds=DENSITY_RANGE,
                     unit="kg/m^3")
    g = chk.number(tree.get("gravity", 9.81), "gravity", "a positive acceleration in m/s^2",
                   positive=True, bounds=GRAVITY_RANGE, unit="m/s^2")
    semi = chk.triple(chk.require(tree, "", "semiaxes", "[a1, a2, a3] in m"), "semiaxes",
                      "[a1, a2, a3], three positive lengths in m", "a positive length in m",
                      SEMIAXIS_RANGE)
    displaced = rho * (4.0 / 3.0) * math.pi * semi[0] * semi[1] * semi[2]
    mass: float | None = None
    if tree.get("mass", "neutral") != "neutral":
        if isinstance(tree["mass"], str):
            raise chk.fail("mass", "must be 'neutral' or a number", "neutral, or a mass in kg")
        mass = chk.number(tree["mass"], "mass", "neutral, or a positive mass in kg",
                          positive=True)
        rel = (mass - displaced) / displaced
        lo, hi = displaced * (1 - MASS_TOLERANCE), displaced * (1 + MASS_TOLERANCE)
        if abs(rel) > MASS_TOLERANCE:
            raise chk.fail("mass", f"{mass:g} kg is {abs(rel) * 100:.1f} % from the "
                           f"displaced mass {displaced:.4g} kg; the model assumes neutral "
                           f"buoyancy (within {MASS_TOLERANCE * 100:g} %)",
                           f"mass: neutral, or between {lo:.4g} and {hi:.4g} kg",
                           show_got=False)
        if mass != displaced:
            notes.append(f"mass {mass:g} kg differs from the displaced mass "
                         f"{displaced:.6g} kg by {rel * 100:+.3g} % ({mass - displaced:+.3g}"
                         f" kg); accepted as neutrally buoyant (within "
                         f"{MASS_TOLERANCE * 100:g} %)")
    cg = chk.number(tree.get("cg_offset", 0.0), "cg_offset", "a signed length in m")
    inertia: tuple[float, float, float] | None = None
    if tree.get("inertia", "uniform") != "uniform":
        if not isinstance(tree["inertia"], list):
            raise chk.fail("inertia", "must be 'uniform' or a list of 3 numbers",
                           "uniform, or [I1, I2, I3] in kg m^2")
        inertia = chk.triple(tree["inertia"], "inertia", "uniform, or [I1, I2, I3] in kg m^2",
                             "a positive moment of inertia in kg m^2")
        for i, j, k in ((0, 1, 2), (1, 2, 0), (0, 2, 1)):
            if inertia[i] + inertia[j] < inertia[k] * (1 - 1e-9):
                raise chk.fail("inertia", f"violates the triangle inequality I{i + 1} + "
                               f"I{j + 1} >= I{k + 1}", "principal moments of a physical "
                               "body (each at most the sum of the other two)",
                               got=f"I{i + 1} + I{j + 1} = {inertia[i] + inertia[j]:g} < "
                               f"I{k + 1} = {inertia[k]:g}")
    if "equilibria" not in tree:
        motions = default_motions(cg)
        notes.append("no equilibria given: analysing the default set rest, surge, sway, "
                     "heave (axial motions along b1, b1, b2, b3 at 0, 1, 1, 1 m/s, no spin)")
    else:
        items = tree["equilibria"]
        if not isinstance(items, list) or not items:
            raise chk.fail("equilibria", "must be a non-empty list of equilibria",
                           "a list of {name, axis, speed, spin} mappings, or omit "
                           "'equilibria' to analyse the default set")
        seen: dict[str, str] = {}
        motions = tuple(chk.motion(item, f"equilibria[{i}]", cg, seen)
                        for i, item in enumerate(items))
    vehicle = Vehicle(semiaxes=semi, fluid_density=rho, gravity=g, mass=mass,
                      cg_offset=cg, inertia=inertia, name=name)
    return VehicleConfig(vehicle, motions, source, tuple(notes), displaced)


def _decode(data: bytes, source: str) -> str:
    """UTF-8 (optional BOM) bytes to text, or a positioned ConfigError."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ConfigError(f"not UTF-8 text (got byte 0x{data[exc.start]:02x} at offset "
                          f"{exc.start}); expected a UTF-8 encoded YAML file",
                          source=source, line=line, column=col) from None


def parse_config(text: str, source: str = "<string>") -> VehicleConfig:
    """Parse and validate configuration text.

    Parameters
    ----------
    text
        YAML text (UTF-8 bytes are accepted too).
    source
        Name used in error messages and stored in the result.

    Returns
    -------
    VehicleConfig

    Raises
    ------
    ConfigError
        For any invalid input, with position and key path where known.
    """
    if isinstance(text, (bytes, bytearray)):
        text = _decode(bytes(text), source)
    if not isinstance(text, str):
        raise ConfigError(f"configuration must be text (got {type(text).__name__}); "
                          "expected a YAML string", source=source)
    if not text.strip():
        raise ConfigError("empty configuration (got no text); expected a YAML mapping "
                          "with at least 'semiaxes'", source=source)
    loader: _Loader | None = None
    try:
        loader = _Loader(text, source)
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
    chk = _Checker(loader, source)
    if not isinstance(tree, dict):
        raise chk.fail("", "the top level must be a mapping",
                       "keys such as 'semiaxes: [a1, a2, a3]'")
    return _build(tree, chk, source)


_READ_ERRORS = {FileNotFoundError: "file not found", IsADirectoryError: "is a directory",
                PermissionError: "permission denied"}


def _strerror(exc: Exception) -> str:
    return str(getattr(exc, "strerror", None) or exc)


def _read_stdin() -> str:
    stream = sys.stdin
    try:
        if stream is None:
            raise OSError("no standard input")
        buffer = getattr(stream, "buffer", None)
        data = buffer.read() if buffer is not None else stream.read()
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read standard input ({exc}); expected YAML text on "
                          "stdin", source="<stdin>") from None
    return _decode(bytes(data), "<stdin>") if not isinstance(data, str) else data


def load_config(path: str | os.PathLike[str]) -> VehicleConfig:
    """Read and validate a configuration file (``"-"`` reads standard input).

    Parameters
    ----------
    path
        File path, or ``"-"`` for stdin (reported as ``"<stdin>"``).

    Returns
    -------
    VehicleConfig

    Raises
    ------
    ConfigError
        If the file cannot be read or is invalid.
    """
    try:
        name = os.fspath(path)
        name = os.fsdecode(name) if isinstance(name, bytes) else name
    except TypeError:
        raise ConfigError(f"invalid path (got {type(path).__name__}); expected a file "
                          "name or '-'") from None
    if name == "-":
        return parse_config(_read_stdin(), "<stdin>")
    try:
        if os.path.isdir(name):
            raise IsADirectoryError(name)
        with open(name, "rb") as fh:
            data = fh.read(_MAX_BYTES + 1)
        if len(data) > _MAX_BYTES:
            raise OSError(f"larger than {_MAX_BYTES} bytes")
    except (OSError, ValueError) as exc:
        why = _READ_ERRORS.get(type(exc), f"cannot read file ({_strerror(exc)})")
        raise ConfigError(f"{why} (got {name!r}); expected a readable YAML file",
                          source=name) from None
    return parse_config(_decode(data, name), name)
