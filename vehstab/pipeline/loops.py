"""The frequency responses of an autopilot's loops at one steady motion (``vehstab loops``).

Each loop is broken at its command, the others closed, as the margins are
(``stability.closed_loop.margins``): L(s) = K_j (sI - A0)^-1 B_j with A0 = A_cl + B_j K_j,
for the closed loop x_dot = A_cl x + B u and the law u = -K x of ``linearize``
(``pipeline.linearize.linear_system``; the transfer function does not depend on the
coordinates, so it is the layer's restricted loop).  The marks (gain crossovers with their
phase margins, the phase crossings of the two gain margins, the disk margin) are the margins
``analyze`` reports (``classify``'s closed-loop layer), never recomputed here; the curves are
evaluated on a grid that covers them and the closed loop's mode frequencies
(``frequency.frequency_grid``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ModelError
from vehstab.physics.vehicle import Vehicle
from vehstab.pipeline.analysis import classify
from vehstab.pipeline.linearize import linear_system
from vehstab.stability.closed_loop import delay_margins, frequency
from vehstab.stability.closed_loop.frequency import LoopResponse

Array = NDArray[np.float64]


@dataclass
class LoopMarks:
    """What ``analyze`` reports of one loop (NaN where undefined): the gain crossovers (rad/s)
    and their phase margins (deg), the lower and upper gain factors and the frequencies of
    their phase crossings (rad/s; 0 for a crossing at w = 0), the phase margin (the smallest
    in magnitude), delay margin (s) and disk margin alpha with its gain interval and phase."""

    crossovers: Array
    phase_margins: Array
    gain_lower: float
    gain_upper: float
    gain_frequencies: tuple[float, float]
    phase_margin: float
    delay_margin: float
    disk_alpha: float
    disk_gain: tuple[float, float]
    disk_phase: float


@dataclass
class LoopFrequencyResponse:
    """One loop's response and marks at one motion."""

    equilibrium: str
    loop: str
    response: LoopResponse
    marks: LoopMarks
    poles: NDArray[np.complex128] = field(repr=False)


def _marks(m: Any) -> LoopMarks:
    """The first point of a ``margins.LoopMargins``."""
    crossovers = np.asarray(m.crossovers)[0]
    keep = np.isfinite(crossovers)
    return LoopMarks(crossovers[keep], np.asarray(m.phase_margins)[0][keep], float(m.gain_lower[0]),
                     float(m.gain_upper[0]), tuple(float(x) for x in m.gain_frequencies[0]),
                     float(m.phase_margin[0]), float(m.delay_margin[0]), float(m.disk_alpha[0]),
                     tuple(float(x) for x in m.disk_gain[0]), float(m.disk_phase[0]))


def loop_responses(vehicle: Vehicle, motion: Any, loops: list[str] | None = None) -> list[LoopFrequencyResponse]:
    """L, S and T of every loop (or of the actuators named in ``loops``) at ``motion``, with
    the marks ``analyze`` reports (module docstring).

    Raises
    ------
    ModelError
        No controller with gains, an actuator name that is not a loop, or a closed loop that
        is not asymptotically stable at the motion (then no loop has margins to draw).
    """
    control = vehicle.control
    names = [control.actuators[j].name for j in control.controlled] if control is not None else []
    if not names:
        raise ModelError("the vehicle has no loop: loops needs control.actuators with control.gains")
    for name in loops or []:
        if name not in names:
            raise ModelError(f"--loop: no loop named {name!r}; expected one of {', '.join(names)}")
    batch = classify(vehicle, motion)
    layer = batch.layers["closed_loop"]
    verdict = layer.verdict_at(0)
    found = [layer.margins.get(n) for n in names]
    if any(m is None or not bool(np.asarray(m.stable)[0]) for m in found):
        raise ModelError(f"{motion.name}: the closed loop is {verdict.value if verdict else 'not analysed'}, not "
                         "asymptotically stable: its loops have no margins and no frequency response to mark")
    system = linear_system(vehicle, motion, closed_loop=True)
    poles = np.linalg.eigvals(system.a)
    rows = [system.inputs.index(n) for n in names]
    delays = control.delays()[list(control.controlled)]
    delayed = bool(np.any(delays > 0))
    a_open = system.a + system.b[:, rows] @ system.gain[rows]          # every loop open
    out = []
    for name in loops or names:
        j = system.inputs.index(name)
        marks = _marks(layer.margins[name])
        b, c = system.b[:, j], system.gain[j]
        # L's own poles (A0's) make its resonances; the closed loop's make S's and T's.
        open_poles = np.linalg.eigvals(system.a + np.outer(b, c))
        w = frequency.frequency_grid(np.concatenate([marks.crossovers, marks.gain_frequencies]),
                                     np.concatenate([poles, open_poles]))
        if delayed:
            # Each command reaches its actuator T_k late: L_j(jw) of the delay equation with the
            # other loops closed through their own delays, as the margins are (delay_margins).
            loop = delay_margins.loop_response(a_open, system.b[:, rows], system.gain[rows], delays,
                                               rows.index(j), w)
            with np.errstate(divide="ignore", invalid="ignore"):
                response = LoopResponse(np.asarray(w, float), loop, 1.0 / (1.0 + loop), loop / (1.0 + loop))
        else:
            response = frequency.loop_response(system.a, b, c, w)
        out.append(LoopFrequencyResponse(motion.name, name, response, marks, poles))
    return out


def finite(x: float) -> float | None:
    """x, or None where it is not finite (JSON has no NaN)."""
    return float(x) if math.isfinite(x) else None
