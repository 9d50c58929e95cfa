"""The Python API's argument checks: what a caller of ``analyze``, ``classify`` and the
functions of ``vehstab.api`` may pass, said once.

The constructors (``Vehicle``, the motions, ``Tolerances``) check their own fields
(``physics.checks``).  What they cannot see is how they are put together at a call: a dict
where a ``Vehicle`` goes, one motion where a list goes, a motion's name without its config,
batch fields whose shapes do not broadcast or hold no point, a flag or a count that is not
one.  Each check here refuses such an argument with a ``ModelError`` that names it and says
what is accepted, in the one form of ``physics.checks.message`` (``motions: must be a list
of motions, not one motion (got an AxialMotion); expected ...``), before any computation:
a caller never meets a raw ``TypeError``, ``AttributeError`` or numpy broadcasting error.

Only numpy and the physics layer.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any, TypeVar

import numpy as np

from vehstab.physics import checks
from vehstab.physics.equilibria import FAMILIES
from vehstab.physics.vehicle import Vehicle
from vehstab.pipeline.blocks import VECTOR_FAMILIES

T = TypeVar("T")

MOTION_TYPES = "an AxialMotion, ObliqueMotion or StateMotion"
MOTIONS = f"a list of motions ({MOTION_TYPES}), e.g. cfg.motions or [AxialMotion('cruise', 'b1', speed=1.0)]"
VEHICLE = "a Vehicle, e.g. load_config(path).vehicle or Vehicle(semiaxes=[1.0, 0.2, 0.2], cg_offset=0.01)"
NAME_HINT = "a name needs its config (load_config(path).motions holds the motions by name); "


def _a(value: Any) -> str:
    name = type(value).__name__
    return f"{'an' if name[:1].lower() in 'aeiou' else 'a'} {name}"


def vehicle(value: Any, path: str = "vehicle") -> Vehicle:
    """``value`` if it is a ``Vehicle``; else ModelError naming ``path``."""
    if value is None:
        raise checks.fail(path, checks.MISSING, VEHICLE)
    if not isinstance(value, Vehicle):
        raise checks.fail(path, "must be a Vehicle", VEHICLE, _a(value))
    return value


def _is_motion(value: Any) -> bool:
    family = FAMILIES.get(getattr(value, "family", None)) if isinstance(getattr(value, "family", None), str) else None
    return family is not None and hasattr(value, "parameters")


def motion(value: Any, path: str = "motion") -> Any:
    """``value`` if it is a motion of a registered family (``physics.equilibria.FAMILIES``)."""
    expected = f"{MOTION_TYPES}, e.g. AxialMotion('cruise', 'b1', speed=1.0)"
    if value is None:
        raise checks.fail(path, checks.MISSING, expected)
    if isinstance(value, str):
        raise checks.fail(path, "must be a motion object, not a name", expected, checks.show(value), NAME_HINT)
    if not _is_motion(value):
        raise checks.fail(path, "must be a motion", expected, _a(value))
    return value


def motions(value: Any, path: str = "motions") -> list[Any]:
    """A list of motions from a list, tuple or other iterable of them (never one motion, a
    name or a mapping), each checked by ``motion`` as ``motions[i]``."""
    if value is None:
        raise checks.fail(path, checks.MISSING, MOTIONS)
    if isinstance(value, str):
        raise checks.fail(path, "must be a list of motion objects, not a name", MOTIONS, checks.show(value),
                          NAME_HINT)
    if _is_motion(value):
        raise checks.fail(path, "must be a list of motions, not one motion", MOTIONS, _a(value),
                          "wrap it in a list, [motion]; ")
    if isinstance(value, (Mapping, bytes)) or not isinstance(value, Iterable):
        raise checks.fail(path, "must be a list of motions", MOTIONS, _a(value))
    items = list(value)
    for i, item in enumerate(items):
        motion(item, f"{path}[{i}]")
    return items


def instance_or_none(value: Any, path: str, kind: type[T], example: str) -> T | None:
    """``value`` if it is None (the default) or a ``kind``: tolerances, for instance."""
    if value is None or isinstance(value, kind):
        return value
    raise checks.fail(path, f"must be a {kind.__name__}", f"a {kind.__name__}, e.g. {example}, or None for the "
                      "defaults", _a(value))


def _field_shapes(vehicle_: Vehicle, motion_: Any, vehicle_path: str, motion_path: str) -> list[tuple[str, tuple]]:
    """(name, batch shape) of every numeric field of the vehicle and the motion."""
    out: list[tuple[str, tuple]] = []
    for name, trailing in (("semiaxes", 1), ("fluid_density", 0), ("gravity", 0), ("mass", 0), ("cg_offset", 0),
                           ("inertia", 1), ("added_mass", 2)):
        value = getattr(vehicle_, name)
        if value is not None:
            out.append((f"{vehicle_path}.{name}", np.shape(value)[:max(np.ndim(value) - trailing, 0)]))
    for name in ("hydrodynamics", "control"):
        part = getattr(vehicle_, name)
        if part is not None:
            out.append((f"{vehicle_path}.{name}", part.batch_shape()))
    trailing = 1 if motion_.family in VECTOR_FAMILIES else 0
    for name, value in motion_.parameters().items():
        out.append((f"{motion_path}.{name}", np.shape(value)[:max(np.ndim(value) - trailing, 0)]))
    return out


def batch_shape(vehicle_: Vehicle, motion_: Any, vehicle_path: str = "vehicle",
                motion_path: str = "motion") -> tuple[int, ...]:
    """The broadcast batch shape of a vehicle and a motion; ModelError naming the field whose
    shape does not broadcast with the others (numpy's rules), or that holds no point."""
    expected = "batch fields whose shapes broadcast (numpy's rules), each with at least one value"
    shape: tuple[int, ...] = ()
    first = ""
    for name, field_shape in _field_shapes(vehicle_, motion_, vehicle_path, motion_path):
        if 0 in field_shape:
            raise checks.fail(name, "is an empty array, with no point to analyse", expected, f"shape {field_shape}")
        try:
            shape = np.broadcast_shapes(shape, field_shape)
        except ValueError:
            raise checks.fail(name, f"has a shape that does not broadcast with {first}'s", expected,
                              f"shape {field_shape} against {shape}") from None
        if field_shape and not first:
            first = name
    return shape


def flag(value: Any, path: str) -> bool:
    """A True/False argument (not a string, whose truth is its length, nor a number)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise checks.fail(path, "must be True or False", "True or False", checks.show(value))


def whole_number(value: Any, path: str, lo: int, hi: int | None = None) -> int:
    """A whole number in [lo, hi] (a bool is not one)."""
    expected = f"a whole number >= {lo:,}" if hi is None else f"a whole number from {lo:,} to {hi:,}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise checks.fail(path, "must be a whole number", expected, checks.show(value))
    if value < lo or (hi is not None and value > hi):
        raise checks.fail(path, "is out of range", expected, checks.show(value))
    return int(value)


def real(value: Any, path: str, expected: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    """One finite real number in the open interval (lo, hi) (a bool is not one)."""
    x = checks.number(value, path, expected)
    if x.ndim:
        raise checks.fail(path, "must be a single number", expected, checks.show(value))
    if not lo < float(x) < hi:
        raise checks.fail(path, "is out of range", expected, checks.show(value))
    return float(x)


def number_list(value: Any, path: str, expected: str = "a 1-D sequence of numbers") -> np.ndarray:
    """A 1-D float array from a number or a sequence of them (text, booleans, nesting refused)."""
    if isinstance(value, (str, bytes, Mapping)) or np.ndim(value) > 1:
        raise checks.fail(path, "must be a 1-D sequence of numbers", expected, checks.show(value))
    items = value.tolist() if isinstance(value, np.ndarray) else value
    if isinstance(items, Iterable) and any(isinstance(x, (bool, np.bool_)) for x in items):
        raise checks.fail(path, checks.NOT_BOOLEAN, expected, checks.show(value))
    return np.atleast_1d(checks.numbers(value, path, expected))


def interval(value: Any, path: str, unit: str = "") -> tuple[float, float] | None:
    """``(lo, hi)``, two finite real numbers with lo < hi, or None."""
    expected = f"(lo, hi), two finite numbers{f' in {unit}' if unit else ''} with lo < hi, or None for the default"
    if value is None:
        return None
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
        raise checks.fail(path, "must be a pair of numbers", expected, checks.show(value))
    items = list(value)
    if len(items) != 2:
        raise checks.fail(path, "must be a pair of numbers", expected, checks.show(value))
    lo, hi = (real(x, f"{path}[{k}]", expected) for k, x in enumerate(items))
    if not lo < hi:
        raise checks.fail(path, "must have lo < hi", expected, f"({lo:g}, {hi:g})")
    return lo, hi


def number_map(value: Any, path: str, expected: str) -> dict[str, float]:
    """{name: one real number} from a mapping (``simulate``'s steps); None or {} is {}."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise checks.fail(path, "must be a mapping {signal: step}", expected, checks.show(value))
    out: dict[str, float] = {}
    for key, item in value.items():
        if not isinstance(key, str):
            raise checks.fail(path, "must be keyed by signal names", expected, checks.show(key))
        out[key] = real(item, f"{path}.{key}", expected)
    return out

