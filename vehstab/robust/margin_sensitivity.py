"""Exact first-order derivatives of each loop's phase and gain margins at the nominal point.

Loop j broken at its command (the margins kernel's convention, ``closed_loop.margins``):
with the closed loop x_dot = A x and the law u = -K x (``pipeline.linearize.linear_system``),
A0 = A + b c opens it (b = B[:, j], c = K[j]) and L(s) = c (sI - A0)^-1 b is its return ratio.
With R = (j w I - A0)^-1 and primes d/dp (central differences of A0, b and c, which are
smooth in p):

    dL/dp = c' R b + c R b' + c R A0' R b,        dL/dw = -j c R^2 b.

* Phase margin, PM = 180 deg + arg L(j w_c) where |L(j w_c)| = 1: the crossover moves with p,
  dw_c/dp = -Re(dlogL/dp) / Re(dlogL/dw), and dPM/dp = Im(dlogL/dp) + Im(dlogL/dw) dw_c/dp
  (in degrees).
* Gain margin, a factor k = -1/L(j w_k) where L is real: w_k moves so that Im L stays 0,
  dw_k/dp = -Im(dL/dp) / Im(dL/dw) (w_k = 0 stays 0), and dk/dp = (dL/dp + dL/dw dw_k/dp) / L^2.

This is implicit differentiation of the equations the margins solve, not a difference of the
margins; tests/test_robust.py checks it against central differences of ``analyze``'s margins.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.pipeline import analysis
from vehstab.pipeline.linearize import linear_system
from vehstab.robust.spec import UncertaintyBox
from vehstab.sweep.grid import apply_parameters

Array = NDArray[np.float64]
CONSISTENCY_RTOL = 1e-6           # the kernel's margin and L(j w) must agree this well, else no derivative


def _loops(vehicle: Any, motion: Any, names: tuple[str, ...], values: Array) -> dict[str, tuple[Array, Array, Array]]:
    """(A0, b, c) of every loop with gains, at one parameter vector."""
    v, m = apply_parameters(vehicle, motion, {n: np.asarray(x) for n, x in zip(names, values)})
    system = linear_system(v, m, closed_loop=True)
    control = v.control
    out = {}
    for j in control.controlled:
        b, c = system.b[:, j], system.gain[j]
        out[control.actuators[j].name] = (system.a + np.outer(b, c), b, c)
    return out


def _response(a0: Array, b: Array, c: Array, w: float) -> tuple[Array, complex, complex]:
    r = np.linalg.inv(1j * w * np.eye(len(a0)) - a0)
    return r, complex(c @ r @ b), complex(-1j * (c @ r @ r @ b))


def _dl_dp(r: Array, loop: tuple[Array, Array, Array], up: tuple, down: tuple, h: float) -> complex:
    a0, b, c = loop
    da0, db, dc = ((u - d) / (2 * h) for u, d in zip(up, down))
    return complex(dc @ r @ b + c @ r @ db + c @ r @ da0 @ r @ b)


def _phase(r: Array, l: complex, dl_w: complex, dl_p: complex) -> float:
    dlog_p, dlog_w = dl_p / l, dl_w / l
    dw = -dlog_p.real / dlog_w.real
    return float(np.degrees(dlog_p.imag + dlog_w.imag * dw))


def _gain(l: complex, dl_w: complex, dl_p: complex, w: float) -> float:
    total = dl_p + (dl_w * (-dl_p.imag / dl_w.imag) if w > 0 else 0.0)
    return float(total.real / l.real ** 2)


def margin_derivatives(vehicle: Any, motion: Any, box: UncertaintyBox, steps: Array) -> dict[str, Array]:
    """``{LOOP}_phase_margin``, ``{LOOP}_gain_margin_lower|upper`` -> (d,) derivatives at the
    nominal point (deg and factor per SI unit; NaN where the margin does not exist there or
    the kernel's frequency does not reproduce it)."""
    p0 = box.nominal
    with np.errstate(all="ignore"):
        batch = analysis.classify(*apply_parameters(vehicle, motion, {n: np.asarray(x) for n, x in
                                                                      zip(box.names, p0)}))
    margins = batch.layers["closed_loop"].margins
    loops = _loops(vehicle, motion, box.names, p0)
    shifted = []
    for k in range(box.dimension):
        up, down = p0.copy(), p0.copy()
        up[k] += steps[k]
        down[k] -= steps[k]
        shifted.append((_loops(vehicle, motion, box.names, up), _loops(vehicle, motion, box.names, down)))
    out: dict[str, Array] = {}
    for name, loop in loops.items():
        lm = margins.get(name)
        if lm is None:
            continue
        targets = []
        pm = float(lm.phase_margin[0])
        if np.isfinite(pm):
            w_c = float(lm.crossovers[0][np.nanargmin(np.abs(lm.phase_margins[0] - pm))])
            targets.append((f"{name}_phase_margin", w_c, pm, "phase"))
        for side, col in (("lower", 0), ("upper", 1)):
            k = float(getattr(lm, f"gain_{side}")[0])
            if np.isfinite(k):
                targets.append((f"{name}_gain_margin_{side}", float(lm.gain_frequencies[0][col]), k, "gain"))
        for column, w, value, kind in targets:
            r, l, dl_w = _response(*loop, w)
            reproduced = np.degrees(np.angle(l)) + 180 if kind == "phase" else -1 / l.real
            if kind == "phase":
                reproduced = (reproduced + 180) % 360 - 180
            if abs(reproduced - value) > CONSISTENCY_RTOL * max(1.0, abs(value)):
                out[column] = np.full(box.dimension, np.nan)
                continue
            derivative = np.empty(box.dimension)
            for k, (up, down) in enumerate(shifted):
                dl_p = _dl_dp(r, loop, up[name], down[name], steps[k])
                derivative[k] = _phase(r, l, dl_w, dl_p) if kind == "phase" else _gain(l, dl_w, dl_p, w)
            out[column] = derivative
    return out
