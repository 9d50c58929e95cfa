"""The optional ``added_mass`` key: SNAME added-mass coefficients -> the 6x6 matrix M_A.

``added_mass: {X_udot: -0.93, Y_vdot: -35.5, Y_rdot: 1.93, N_vdot: 1.93, ...}`` replaces
Lamb's ellipsoid values as a whole: a coefficient that is not given is zero.  The matrix is
M_A = -[[X_udot, X_vdot, ..., X_rdot], ..., [N_udot, ..., N_rdot]] in SNAME order
(u, v, w, p, q, r) (docs/physics.md, "Hydrodynamic forces, fins and thrust").  It must be symmetric; the
generalized inertia it makes with the body's must be positive definite (checked by the
caller, which knows the body).
"""

from __future__ import annotations

import difflib
import re
from typing import Any

from vehstab.config.checker import Checker
from vehstab.config.magnitudes import VehicleUnits
from vehstab.errors import non_ascii_note
from vehstab.physics.forces import FORCE_NAMES, VELOCITY_NAMES

FORCES, VELOCITIES = "".join(FORCE_NAMES), "".join(VELOCITY_NAMES)     # SNAME order
COEFFICIENT_NAMES = tuple(f"{f}_{v}dot" for f in FORCES for v in VELOCITIES)
NAME_PATTERN = "<X|Y|Z|K|M|N>_<u|v|w|p|q|r>dot"
SYMMETRY_RTOL = 1e-9
_NAME = re.compile(r"^([XYZKMN])_([uvwpqr])dot$")
_LOOSE = re.compile(r"^([xyzkmn])[_ ]?([uvwpqr])[_ ]?(?:dot|d|_dot)?$", re.IGNORECASE)


def coefficient_index(name: str) -> tuple[int, int] | None:
    """(row, column) of a coefficient in SNAME order, e.g. Y_rdot -> (1, 5); None if not a name."""
    match = _NAME.match(name)
    return (FORCES.index(match.group(1)), VELOCITIES.index(match.group(2))) if match else None


def coefficient_unit(row: int, col: int) -> str:
    """kg (force/linear acceleration), kg m (mixed) or kg m^2 (moment/angular acceleration)."""
    return {0: "kg", 1: "kg m", 2: "kg m^2"}[(row >= 3) + (col >= 3)]


def _suggestion(key: str) -> str:
    loose = _LOOSE.match(key.strip())
    if loose:
        return f"{loose.group(1).upper()}_{loose.group(2).lower()}dot"
    close = difflib.get_close_matches(key, COEFFICIENT_NAMES, n=1, cutoff=0.5)
    return close[0] if close else ""


def parse_added_mass(chk: Checker, value: Any, units: VehicleUnits | None = None
                     ) -> tuple[tuple[tuple[float, ...], ...], list[str]]:
    """The ``added_mass`` mapping -> (M_A as a 6x6 tuple, notes).

    Raises ConfigError (positioned) for a value that is not a mapping, a name that is not
    ``NAME_PATTERN`` (with a suggestion), a value that is not a finite number (or, with
    ``units``, beyond ``config.magnitudes``' bound), or a non-symmetric matrix (naming the
    two entries that differ).
    """
    if not isinstance(value, dict):
        raise chk.fail("added_mass", "must be a mapping of SNAME coefficients",
                       f"entries {NAME_PATTERN}: number, e.g. X_udot: -0.93, Y_rdot: 1.93")
    coeff: dict[tuple[int, int], float] = {}
    names: dict[tuple[int, int], str] = {}
    for key, raw in value.items():
        index = coefficient_index(str(key))
        path = f"added_mass.{key}"
        if index is None:
            guess = _suggestion(str(key))
            raise chk.fail(path, "not an SNAME added-mass coefficient", f"a name {NAME_PATTERN}, such as "
                           "X_udot or Y_rdot", key=True,
                           hint=non_ascii_note(str(key)) + (f"did you mean {guess!r}? " if guess else ""))
        unit = coefficient_unit(*index)
        coeff[index] = chk.number(raw, path, f"a coefficient in {unit}")
        if units is not None:              # kg m^k: k = 0, 1, 2 rotational indices (config.magnitudes)
            chk.bounded(coeff[index], path, f"a coefficient in {unit}",
                        units.limit(1, (index[0] >= 3) + (index[1] >= 3), 0), unit)
        names[index] = str(key)
    _check_symmetric(chk, coeff, names)
    matrix = tuple(tuple(-0.5 * (coeff.get((i, j), 0.0) + coeff.get((j, i), 0.0)) for j in range(6))
                   for i in range(6))
    notes = [f"added mass: {len(coeff)} SNAME coefficient{'s' if len(coeff) != 1 else ''} from the config "
             "replace Lamb's ellipsoid values (entries not given are zero); the semiaxes still give the "
             "displaced volume and the length scale"]
    for (i, j), x in coeff.items():
        if i == j and x > 0:
            notes.append(f"added_mass.{names[(i, j)]} = {x:g} > 0: a diagonal added-mass coefficient is normally "
                         "negative (the fluid adds inertia); check its sign")
    return matrix, notes


def _check_symmetric(chk: Checker, coeff: dict[tuple[int, int], float], names: dict[tuple[int, int], str]) -> None:
    """Refuse M_A != M_A^T, at the later of the two entries (or the one given)."""
    order = list(names)
    for (i, j) in order:
        if i == j:
            continue
        a, b = coeff[(i, j)], coeff.get((j, i), 0.0)
        if abs(a - b) <= SYMMETRY_RTOL * max(abs(a), abs(b)):
            continue
        partner = f"{FORCES[j]}_{VELOCITIES[i]}dot"
        given = (j, i) in coeff
        at = (i, j) if not given or order.index((i, j)) > order.index((j, i)) else (j, i)
        here, there = (names[at], partner if at == (i, j) else names[(i, j)])
        x, y = coeff[at], coeff.get((at[1], at[0]), 0.0)
        missing = "" if given else " (not given, so 0)"
        raise chk.fail(f"added_mass.{here}", f"the added-mass matrix must be symmetric, but {here} = {x:g} and "
                       f"{there} = {y:g}{missing}", f"{there}: {x:g} as well (M_A = M_A^T: e.g. Y_rdot = N_vdot, "
                       "Z_qdot = M_wdot)", show_got=False)


def coefficients(matrix: Any) -> dict[str, float]:
    """The non-zero SNAME coefficients of an added-mass matrix M_A (the inverse of
    ``parse_added_mass``: a config mapping that loads back to the same matrix)."""
    import numpy as np

    m = np.asarray(matrix, dtype=float)
    return {COEFFICIENT_NAMES[6 * i + j]: float(-m[i, j]) for i in range(6) for j in range(6) if m[i, j] != 0}
