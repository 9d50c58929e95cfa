"""The ``equilibria`` entries of a config: one parser per motion family.

``MOTION_PARSERS`` maps a family name to its allowed keys and its parser, mirroring the
core's ``vehstab.physics.equilibria.FAMILIES`` (a test checks that the two agree).
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from vehstab.config.checker import Checker, join_path
from vehstab.physics import checks
from vehstab.physics.dynamics import attitude_turns
from vehstab.physics.equilibria import AXIS_NAMES, PLANE_NAMES, AxialMotion, ObliqueMotion, StateMotion

_COMMON = ("name", "family")
_UNIT_RTOL = checks.UNIT_RTOL          # |gravity_direction| must be 1 to this, then it is normalised


def default_motions(cg_offset: float) -> tuple[AxialMotion, ...]:
    """The default set: rest, then surge, sway and heave at 1 m/s, all without spin
    (equilibria for any cg_offset)."""
    del cg_offset
    return (AxialMotion("rest", 0, 0.0, 0.0), AxialMotion("surge", 0, 1.0, 0.0),
            AxialMotion("sway", 1, 1.0, 0.0), AxialMotion("heave", 2, 1.0, 0.0))


def _axial(chk: Checker, item: dict[str, Any], prefix: str, name: str, cg_offset: float,
           readers: tuple[str, ...] = ()) -> AxialMotion:
    """An axial motion; refused where it spins about a horizontal axis while something reads
    Gamma (``readers``: gravity's moment for cg_offset != 0, the controller's attitude
    gains or potential shaping), since Gamma_dot = Gamma x Omega is then not zero."""
    axis_name = chk.require(item, prefix, "axis", "b1, b2 or b3")
    if not isinstance(axis_name, str) or axis_name not in AXIS_NAMES:
        raise chk.fail(f"{prefix}.axis", "unknown axis", f"one of {', '.join(AXIS_NAMES)}")
    axis = AXIS_NAMES.index(axis_name)
    speed = chk.number(item.get("speed", 0.0), f"{prefix}.speed", checks.SPEED, bounds=checks.SPEED_BOUNDS, unit="m/s")
    spin = chk.number(item.get("spin", 0.0), f"{prefix}.spin", checks.SPIN, bounds=checks.SPIN_BOUNDS, unit="rad/s")
    readers = (("cg_offset",) if cg_offset != 0 else ()) + tuple(readers)
    if readers and bool(attitude_turns(spin * np.eye(3)[axis], np.array([0.0, 0.0, 1.0]))):
        what, expected = checks.turning_attitude(readers[0], f"spin about horizontal axis {axis_name}")
        raise chk.fail(f"{prefix}.spin", what, expected, got=f"{spin:g} rad/s")
    return AxialMotion(name, axis, speed, spin)


def _oblique(chk: Checker, item: dict[str, Any], prefix: str, name: str, cg_offset: float,
             readers: tuple[str, ...] = ()) -> ObliqueMotion:
    plane = chk.choice(chk.require(item, prefix, "plane", "b1b3 or b2b3"), f"{prefix}.plane", PLANE_NAMES)
    speed = chk.number(chk.require(item, prefix, "speed", "a speed in m/s"), f"{prefix}.speed", checks.SPEED,
                       bounds=checks.SPEED_BOUNDS, unit="m/s")
    angle = chk.angle(item.get("angle_deg", 0.0), f"{prefix}.angle_deg", checks.ANGLE, bounds=checks.ANGLE_BOUNDS,
                      unit="degrees")
    branch = chk.choice(item.get("branch", "upright"), f"{prefix}.branch", ("upright", "inverted"))
    return ObliqueMotion(name, PLANE_NAMES.index(plane), speed, angle, 1 if branch == "upright" else -1)


def _state(chk: Checker, item: dict[str, Any], prefix: str, name: str, cg_offset: float,
           readers: tuple[str, ...] = ()) -> StateMotion:
    by_velocity = "omega" in item or "velocity" in item
    by_momentum = "Pi" in item or "P" in item
    if by_velocity == by_momentum:
        raise chk.fail(prefix, "a state needs either omega and velocity, or Pi and P (not both)",
                       "omega: [..], velocity: [..], gravity_direction: [..]", show_got=False)
    keys = ("omega", "velocity") if by_velocity else ("Pi", "P")
    units = ("rad/s", "m/s") if by_velocity else ("kg m^2/s", "kg m/s")
    first, second = (chk.vector(chk.require(item, prefix, k, f"[x, y, z] in {u}"), f"{prefix}.{k}",
                                f"[x, y, z] in {u}") for k, u in zip(keys, units))
    gamma = None
    if "gravity_direction" in item or cg_offset != 0:
        path = f"{prefix}.gravity_direction"
        gamma = chk.vector(chk.require(item, prefix, "gravity_direction", "a unit vector [x, y, z] in body axes"),
                           path, "a unit vector in body axes")
        norm = math.sqrt(sum(g * g for g in gamma))
        if abs(norm - 1.0) > _UNIT_RTOL:
            raise chk.fail(path, "must be a unit vector", "|gravity_direction| = 1, e.g. [0, 0, 1]",
                           got=f"length {norm:.6g}")
        gamma = tuple(g / norm for g in gamma)
    refine = item.get("refine", False)
    if not isinstance(refine, bool):
        raise chk.fail(f"{prefix}.refine", "must be true or false", "refine: true")
    fixed = item.get("fixed", [])
    if not isinstance(fixed, list) or not all(isinstance(f, str) for f in fixed):
        raise chk.fail(f"{prefix}.fixed", "must be a list of component names",
                       f"e.g. [{keys[1]}, 'gravity_direction[2]']")
    allowed = (*keys, "gravity_direction")
    for j, f in enumerate(fixed):
        base = f.split("[", 1)[0]
        if base not in allowed or (f != base and f not in {f"{base}[{i}]" for i in range(3)}):
            raise chk.fail(f"{prefix}.fixed[{j}]", "unknown component",
                           f"one of {', '.join(allowed)}, optionally indexed [0], [1] or [2]")
    if by_velocity:
        return StateMotion(name, omega=first, velocity=second, gravity_direction=gamma, refine=refine,
                           fixed=tuple(fixed))
    return StateMotion(name, pi=first, p=second, gravity_direction=gamma, refine=refine, fixed=tuple(fixed))


Parser = Callable[[Checker, dict[str, Any], str, str, float, tuple[str, ...]], object]

MOTION_PARSERS: dict[str, tuple[tuple[str, ...], Parser]] = {
    "axial": (_COMMON + ("axis", "speed", "spin"), _axial),
    "oblique": (_COMMON + ("plane", "speed", "angle_deg", "branch"), _oblique),
    "state": (_COMMON + ("omega", "velocity", "Pi", "P", "gravity_direction", "refine", "fixed"), _state),
}


def parse_motion(chk: Checker, item: Any, prefix: str, cg_offset: float, seen: dict[str, str],
                 readers: tuple[str, ...] = ()) -> object:
    """One entry of ``equilibria``: common keys, then the family's own parser (``readers``:
    the config keys of the controller that read Gamma, ``Control.attitude_readers``)."""
    if not isinstance(item, dict):
        raise chk.fail(prefix, "each equilibrium must be a mapping",
                       "name: ..., family: axial|oblique|state, and the family's keys")
    family = item.get("family", "axial")
    if not isinstance(family, str) or family not in MOTION_PARSERS:
        raise chk.fail(join_path(prefix, "family"), "unknown equilibrium family",
                       f"one of {', '.join(MOTION_PARSERS)}")
    allowed, parser = MOTION_PARSERS[family]
    chk.check_keys(item, prefix, allowed)
    name = chk.require(item, prefix, "name", "a unique label such as cruise")
    if not isinstance(name, str) or not name.strip():
        raise chk.fail(f"{prefix}.name", checks.NOT_NAME, checks.MOTION_LABEL)
    if name in seen:
        raise chk.fail(f"{prefix}.name", "duplicate equilibrium name",
                       f"a unique name ({name!r} is already used by {seen[name]})")
    seen[name] = prefix
    return parser(chk, item, prefix, name, cg_offset, readers)
