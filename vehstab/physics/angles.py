"""Angles as a person writes them: a number with an optional unit.

The rule (docs/configuration.md, "Angles"): what a person types, in YAML or on the command
line, is in degrees when it carries no unit; the Python API is SI (radians), except a field
whose name says ``_deg``; everywhere an angle is taken, an explicit unit is accepted and
wins: ``"10deg"``, ``"10°"``, ``"0.17rad"`` (rates likewise: ``"5deg/s"``, ``"0.1rad/s"``).
Pure Python: the core may use it.
"""

from __future__ import annotations

import math
import re

DEGREE_WORDS = ("deg", "°", "degree", "degrees")
RADIAN_WORDS = ("rad", "radian", "radians")
ANGLE_EXAMPLE = "e.g. 10deg, 10° or 0.17rad"
# the factor from each spelling to SI (rad, rad/s)
_FACTORS = {**{w: math.pi / 180.0 for w in DEGREE_WORDS}, **{w: 1.0 for w in RADIAN_WORDS}}
_NUMBER = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*$")


def split_number(text: str) -> tuple[str, str] | None:
    """``"10 deg"`` -> ``("10", "deg")``; ``"10"`` -> ``("10", "")``; None if ``text`` does
    not start with a number."""
    match = _NUMBER.match(text)
    return None if match is None else (match.group(1), match.group(2))


def si_factor(unit: str, si: str) -> float | None:
    """The factor taking a number in ``unit`` to ``si`` ("rad" or "rad/s"): 1 for ``rad``
    (``rad/s``), pi/180 for ``deg``, ``°`` (``deg/s``, ``°/s``); None if ``unit`` is not a
    spelling of an angle (or rate) in that form."""
    if si == "rad":
        return _FACTORS.get(unit.strip().lower())
    if si == "rad/s":
        head, slash, tail = unit.replace(" ", "").lower().partition("/")
        return _FACTORS.get(head) if slash and tail == "s" else None
    return None


def angle_text(value: str, si: str = "rad") -> float | None:
    """An angle (or rate) written with its unit, ``"30deg"``, ``"0.5rad"``, ``"30 °"``, in
    ``si`` (rad or rad/s); None if ``value`` is not a number followed by an angle unit."""
    parts = split_number(value)
    if parts is None or not parts[1]:
        return None
    factor = si_factor(parts[1], si)
    return None if factor is None else float(parts[0]) * factor


def written_unit(value: str) -> str:
    """The unit a text ``value`` was written with ("" if none or not a number)."""
    parts = split_number(value)
    return "" if parts is None else parts[1]
