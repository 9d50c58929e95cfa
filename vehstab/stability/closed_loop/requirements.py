"""Design requirements on an autopilot's loops, checked against the margins the layer computes
(``Control.requirements``; docs/autopilot.md, "Requirements").

Each loop-wide requirement applies to every loop (``"all"``) or to one actuator's; a loop's
own entry replaces the ``"all"`` one of the same quantity.  ``min_decay_rate`` is the whole
closed loop's.  What is compared (each "at least the required value"):

* ``gain_margin_db``: min(-20 log10 k_lower, 20 log10 k_upper) of ``margins.LoopMargins``, a
  side without a destabilising factor in the range searched counting as +inf: g dB asks that
  every gain factor in [10^(-g/20), 10^(g/20)] keeps the loop stable (6 dB: x0.5 to x2), the
  two sides ``analyze`` reports as "down / up";
* ``phase_margin_deg``: the phase margin (the smallest in magnitude, signed; +inf without a
  gain crossover); ``delay_margin_s``: the delay margin (+inf without a crossover);
* ``disk_alpha``: the balanced disk margin alpha;
* ``min_decay_rate`` (1/s): the slowest decay, -max Re lambda of the closed loop.

A requirement fails wherever the closed loop is not asymptotically stable (no margins) and
where its loop has no margins at all (no gains at that point).  No I/O.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.control import ALL_LOOPS, REQUIREMENT_QUANTITIES, Control, Requirement
from vehstab.stability.protocol import Column
from vehstab.stability.verdicts import ERROR_CODE

Array = NDArray[np.float64]


@dataclass
class RequirementCheck:
    """One requirement at N points: ``loop`` (an actuator's name, or None for the whole closed
    loop), ``quantity``, ``required``, ``actual`` (N,) (+inf: unbounded, NaN: undefined) and
    ``passed`` (N,)."""

    loop: str | None
    quantity: str
    required: float
    actual: Array
    passed: NDArray[np.bool_]


def expand(requirements: Sequence[Requirement], loops: Sequence[str]) -> list[tuple[str | None, str, float]]:
    """(loop, quantity, value) for every loop in ``loops`` order and quantity in
    ``REQUIREMENT_QUANTITIES`` order, a loop's own entry over the ``all`` one; then the
    whole closed loop's (loop None)."""
    given = {(r.loop, r.quantity): r.value for r in requirements}
    out: list[tuple[str | None, str, float]] = []
    for loop in loops:
        for quantity, (_, scope) in REQUIREMENT_QUANTITIES.items():
            if scope != "loop":
                continue
            value = given.get((loop, quantity), given.get((ALL_LOOPS, quantity)))
            if value is not None:
                out.append((loop, quantity, value))
    for quantity, (_, scope) in REQUIREMENT_QUANTITIES.items():
        if scope == "closed_loop" and (ALL_LOOPS, quantity) in given:
            out.append((None, quantity, given[(ALL_LOOPS, quantity)]))
    return out


def loop_quantity(quantity: str, margins: Any, n: int) -> Array:
    """The value of a loop-wide ``quantity`` (module docstring) at n points of a
    ``LoopMargins`` (NaN where the closed loop is not asymptotically stable)."""
    if margins is None:
        return np.full(n, np.nan)
    stable = np.asarray(margins.stable, bool)
    no_crossover = ~np.isfinite(np.asarray(margins.crossovers)).any(axis=1) if np.ndim(margins.crossovers) == 2 \
        and np.shape(margins.crossovers)[1] else np.ones(n, bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        if quantity == "gain_margin_db":
            lower = np.where(np.isfinite(margins.gain_lower), -20.0 * np.log10(margins.gain_lower), np.inf)
            upper = np.where(np.isfinite(margins.gain_upper), 20.0 * np.log10(margins.gain_upper), np.inf)
            value = np.minimum(lower, upper)
        elif quantity == "phase_margin_deg":
            value = np.where(no_crossover, np.inf, margins.phase_margin)
        elif quantity == "delay_margin_s":
            value = np.where(no_crossover, np.inf, margins.delay_margin)
        elif quantity == "disk_alpha":
            value = np.asarray(margins.disk_alpha, float)
        else:
            raise ValueError(f"not a loop's requirement: {quantity!r}")
    return np.where(stable, value, np.nan)


def check_requirements(requirements: Sequence[Requirement], loops: Sequence[str], margins: dict[str, Any],
                       growth_rate: Array, stable: NDArray[np.bool_]) -> list[RequirementCheck]:
    """Every requirement (``expand``) at N points: ``margins`` actuator name -> ``LoopMargins``
    (N points), ``growth_rate`` (N,) the closed loop's largest real part (1/s), ``stable`` (N,)
    where its verdict is asymptotically stable."""
    n = len(growth_rate)
    stable = np.asarray(stable, bool)
    out = []
    for loop, quantity, value in expand(requirements, loops):
        if loop is None:
            actual = -np.asarray(growth_rate, float)
        else:
            actual = loop_quantity(quantity, margins.get(loop), n)
        with np.errstate(invalid="ignore"):
            passed = stable & (actual >= value)            # NaN (undefined) fails, +inf passes
        out.append(RequirementCheck(loop, quantity, value, actual, passed))
    return out


def all_passed(checks: Sequence[RequirementCheck], n: int) -> NDArray[np.bool_]:
    """Where every requirement passed (n points; True without requirements)."""
    out = np.ones(n, bool)
    for c in checks:
        out &= c.passed
    return out


REQUIREMENT_WORDS = {1: "pass", 0: "fail"}


def result_checks(result: Any, control: Control, stable_code: int) -> list[RequirementCheck]:
    """``check_requirements`` of ``control.requirements`` on a closed-loop layer's result
    (its ``margins``, ``growth_rate`` and ``verdict``; ``stable_code`` the code of
    asymptotically stable)."""
    loops = [control.actuators[a].name for a in control.controlled]
    return check_requirements(control.requirements, loops, result.margins, result.growth_rate,
                              np.asarray(result.verdict) == stable_code)


def requirement_columns(control: Control, stable_code: int) -> tuple[Column, ...]:
    """The sweep-row columns of ``control.requirements``: ``requirements_passed`` and one per
    requirement, ``requirement_LOOP_QUANTITY`` (LOOP ``closed_loop`` for the whole loop's),
    each pass or fail (null where the point failed)."""
    loops = [control.actuators[a].name for a in control.controlled]

    def codes(result: Any, passed: NDArray[np.bool_]) -> NDArray[np.int8]:
        return np.where(np.asarray(result.verdict) == ERROR_CODE, ERROR_CODE, passed).astype(np.int8)

    def every(result: Any) -> NDArray[np.int8]:
        return codes(result, all_passed(result_checks(result, control, stable_code), len(result.verdict)))

    def one(k: int) -> Any:
        return lambda result: codes(result, result_checks(result, control, stable_code)[k].passed)
    columns = [Column("requirements_passed", "verdict", every, {"comment": "every control.requirements entry met"},
                      REQUIREMENT_WORDS)]
    for k, (loop, quantity, value) in enumerate(expand(control.requirements, loops)):
        columns.append(Column(f"requirement_{loop or 'closed_loop'}_{quantity}", "verdict", one(k),
                              {"comment": f"{quantity} of the {loop or 'closed'} loop >= {value:g}"},
                              REQUIREMENT_WORDS))
    return tuple(columns)
