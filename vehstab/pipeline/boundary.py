"""Stability thresholds: where along a parameter the verdict changes (``vehstab boundary``).

The design question "how bottom-heavy, how fast, how much spin" is a root of the
classification along one parameter p in [lo, hi]:

1. **Bracket.** Classify a grid of ``samples`` values (one batched ``classify`` call) and
   take every adjacent pair whose verdicts differ.  An isolated ``inconclusive`` sample
   (a grid point that may land on the boundary itself) is merged into its neighbours'
   change, and that change is looked into (step 3).
2. **Refine.** Bisect every bracket at once (one batched call per step):
   - on the sign of the energy-Casimir margin when one side is certified
     (``lyapunov_stable``) and the margin changes sign: the margin is linear in the
     distance to such a boundary, so its sign is exact to round-off;
   - otherwise on the verdict itself.  Where one side is unstable, the growth rate leaves
     zero like sqrt(|p - p*|), so the verdict can only resolve p* to about the square of
     the growth tolerance; the bisected value is then polished by extrapolating growth^2,
     which is linear in p near p*, from two points just inside the unstable side.  In the
     dissipative layer, from the side the growth rate decides (unstable or
     asymptotically stable), with the power read off the two points (a damped mode
     crosses linearly, an undamped one like a square root).
   Bisection stops when the bracket is narrower than ``rtol`` times the magnitude of its
   ends (with a floor of 1e-15 * max(|lo|, |hi|) for a threshold at p = 0).
3. **Look between.** Where a change skips a verdict of the layer's table (unstable ->
   lyapunov_stable, unstable -> asymptotically_stable) or steps over a lone inconclusive
   sample, the end of the lower verdict's region and the start of the upper one's are
   found by bisection on the verdict (polished by the growth rate where it decides; the
   sign root where it bounds a side exactly, as the margin does the certified one).  A
   band between them wider than ``brackets._BAND_ATOL`` tolerances is a verdict of its own,
   narrower than a sample step perhaps, and gets its two thresholds (``brackets.split_bands``).
4. **Closed form.** Where one of Leonard's theorems applies on both sides, the condition
   whose truth flips is solved for p the same way, on the sign of lhs - rhs of the closed
   form alone, and the two values are compared.

``thresholds`` takes a function that builds the vehicle and motion for a batch of
parameter values (and, for a traced curve, values of a second parameter), so the caller
decides how a parameter enters the vehicle or the motion.

Any layer of the registry (``stability.layers.LAYERS``) can be solved, through its
protocol (``stability.protocol.Layer``): what it bisects on the sign of, and when; its
closed forms (``threshold_forms``); whether its verdict bisection is polished.  In the
dissipative layer the growth rate max Re(lambda) of the forced spectrum crosses zero
linearly (a real eigenvalue or a Hopf pair crossing the axis), so a change between
``asymptotically_stable`` and ``unstable`` is bisected on its sign, exact to round-off
("growth-root"); its closed forms are the Routh-Hurwitz cruise check and, where that does
not apply, a threshold's own: for a cruise along b1 with l != 0, the sway-yaw factor of
Routh-Hurwitz's last coefficient det(-L), whose root is the critical rudder area (or
derivative) where a real root crosses zero.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.pipeline.analysis import build_points, classify, closed_form_values
from vehstab.pipeline.brackets import (Build, Changes, bisect, brackets, layer_status, polish_by_growth, polish_side,
                                       skips, split_bands)
from vehstab.stability.closed_form import ClosedFormResult, Condition
from vehstab.stability.ideal.layer import TABLE as IDEAL_TABLE
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.layers import LAYERS
from vehstab.pipeline.crossing import forced_mechanisms, without_end_bands
from vehstab.stability.protocol import Layer, layer_growth
from vehstab.stability.results import ERROR_LABELS, NONFINITE_RESULT_ERROR, BatchAnalysis
from vehstab.stability.verdicts import ERROR_CODE, Verdict

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Threshold:
    """One verdict change at p = value (SI units of the parameter).

    ``below``/``above`` are the verdicts for p just below/above, None where the point has
    no verdict; ``below_error``/``above_error`` then say why (``stability.results.ERROR_LABELS``:
    "no equilibrium", "non-physical: kinetic energy not positive definite", ...) and are
    None otherwise.  ``closed_form`` is the theorem's threshold or None, and
    ``difference`` = value - closed_form.  ``method`` is "margin", "growth" (verdict
    bisection polished by the growth rate), "verdict", or "endpoint" (the change sits at
    an end of the interval, within the classification's resolution).
    """

    value: float
    below: Verdict | None
    above: Verdict | None
    closed_form: float | None
    difference: float | None
    theorem: str | None
    condition: str | None
    method: str
    tolerance: float
    below_error: str | None = None
    above_error: str | None = None
    mechanism: dict | None = None

    def to_dict(self) -> dict[str, object]:
        return {"value": self.value, "below": self.below.value if self.below else None,
                "above": self.above.value if self.above else None, "closed_form": self.closed_form,
                "difference": self.difference, "theorem": self.theorem, "condition": self.condition,
                "method": self.method, "tolerance": self.tolerance, "below_error": self.below_error,
                "above_error": self.above_error,
                "mechanism": None if self.mechanism is None else self.mechanism["mechanism"],
                "colliding_modes": None if self.mechanism is None else self.mechanism["modes"],
                "collision_frequency": None if self.mechanism is None else self.mechanism["frequency"]}


def _verdict(code: int, layer: Layer) -> Verdict | None:
    return None if code < 0 else layer.table.by_code[int(code)]


def _error_label(code: int) -> str | None:
    """Why a side has no verdict: its point's error, or (status -1) the layer's own failed
    computation; None where it has a verdict."""
    if code == ERROR_CODE:
        return ERROR_LABELS[NONFINITE_RESULT_ERROR]
    return ERROR_LABELS[-2 - int(code)] if code <= -2 else None


def _closed(layer: Layer, vehicle: object, motion: object, tolerances: Tolerances | None,
            margins: bool = False) -> ClosedFormResult:
    """The layer's threshold forms at a batch: from the closed forms alone where the layer
    can evaluate them without a spectrum (the ideal layer's theorems), else from the whole
    classification (with the loop margins only if ``margins``)."""
    tol = tolerances or Tolerances()
    with np.errstate(all="ignore"):
        quick = layer.forms_without_spectrum(build_points(vehicle, motion, tol), tol)
    return quick if quick is not None else layer.threshold_forms(classify(vehicle, motion, tolerances,
                                                                          margins=margins), vehicle)


def thresholds(build: Build, lo: float, hi: float, q_values: Array, *, samples: int = 201,
               rtol: float = 1e-9, tolerances: Tolerances | None = None, layer: str = "ideal",
               resolution: float | None = None, margins: bool = False) -> list[list[Threshold]]:
    """Every verdict change of p in [lo, hi], for each value of the second parameter q.

    Parameters
    ----------
    build
        Builds (vehicle, motion) with array fields for points (p_k, q_k), arrays of equal
        length.
    lo, hi
        The search interval of p, lo < hi.
    q_values
        Values of the second parameter (a single NaN when there is none).
    samples
        Grid points per q for bracketing; changes closer together than the grid spacing
        can be missed.
    rtol
        Relative tolerance of each threshold.
    tolerances
        The classification tolerances.
    layer
        The name of a layer of ``stability.layers.LAYERS``: whose verdict changes.
    resolution
        How close to an end of [lo, hi] a change is that end itself (the classification's
        own resolution, e.g. rest -> moving at the rank tolerance): END_RTOL times the
        parameter's natural range (``sweep.solve`` passes it), by default END_RTOL (hi - lo).
        Never less than the threshold's own tolerance.
    margins
        Whether the classifications compute the closed loop's loop margins too.  Nothing
        here reads them (verdicts, growth rates, spectra, closed forms and modes only), and
        they were about 40 % of a delay's solve: False, the same thresholds.
    """
    lay = LAYERS[layer]

    def evaluate(p: Array, q: Array) -> BatchAnalysis:
        return classify(*build(p, q), tolerances, margins=margins)

    def closed_form(p: Array, q: Array) -> ClosedFormResult:
        return _closed(lay, *build(p, q), tolerances, margins)

    grid = np.linspace(lo, hi, samples)
    q_values = np.asarray(q_values, dtype=float)
    p_all = np.tile(grid, len(q_values))
    q_all = np.repeat(q_values, samples)
    vehicle, motion = build(p_all, q_all)
    batch = classify(vehicle, motion, tolerances, margins=margins)
    shape = (len(q_values), samples)
    codes = layer_status(batch, lay).reshape(shape)
    signed = lay.bisection_value(batch.layers[lay.name]).reshape(shape)
    forms = lay.threshold_forms(batch, vehicle)
    theorem, holds = forms.index.reshape(shape), forms.holds.reshape(shape + (-1,))
    found: list[tuple[int, int, int]] = [(row, i, j) for row in range(len(q_values))
                                         for i, j in brackets(codes[row], lay.table.inconclusive)]
    results: list[list[Threshold]] = [[] for _ in q_values]
    growth = layer_growth(batch.layers[lay.name]).reshape(shape)
    tol = batch.layers[lay.name].spectrum.growth_tol.reshape(shape)
    if not found:
        return failed_samples(without_end_bands(results, lay, codes, growth, tol, lo, hi), lay, codes, grid)
    rows = np.array([f[0] for f in found])
    ia, ib = np.array([f[1] for f in found]), np.array([f[2] for f in found])
    a, b, q = grid[ia], grid[ib], q_values[rows]
    code_a, code_b = codes[rows, ia], codes[rows, ib]
    s_a, s_b = signed[rows, ia], signed[rows, ib]
    by_sign = lay.bisects_on_sign(code_a, code_b, s_a, s_b)
    sign_a = np.sign(s_a)
    atol = np.maximum(rtol * np.maximum(np.abs(a), np.abs(b)), 1e-15 * max(abs(lo), abs(hi)))

    # Towards a failed side, bisect on that failure itself: near the edge of positive
    # definiteness the spectrum diverges, its tolerance with it, and the verdict next to
    # the edge is not the one a sample further in shows.
    into_error = (code_b <= -2) & (code_a > -2)

    def side_of(k: NDArray[np.intp]) -> Callable[[Array, Array], NDArray[np.bool_]]:
        def side(p: Array, qq: Array) -> NDArray[np.bool_]:
            b_mid = evaluate(p, qq)
            status = layer_status(b_mid, lay)
            by_status = np.where(into_error[k], status != code_b[k], status == code_a[k])
            return np.where(by_sign[k], np.sign(lay.bisection_value(b_mid.layers[lay.name])) == sign_a[k], by_status)
        return side

    coarse = atol
    values, atol = _bisect_relative(side_of, a, b, q, atol, rtol, 1e-15 * max(abs(lo), abs(hi)))
    # A change that sits at an end of the interval within the classification's resolution
    # (e.g. rest -> moving: the rank tolerance) is reported at the end itself; the
    # resolution is the parameter's own, not the span's (1e-8 of the span put the change at
    # psi = 0.0132 on the end 0.01 of --within 0.01:1e6).
    near = END_RTOL * (hi - lo) if resolution is None else resolution
    at_end = np.minimum(np.abs(values - lo), np.abs(values - hi)) <= np.maximum(atol, near)
    values = np.where(at_end, np.where(np.abs(values - lo) < np.abs(values - hi), lo, hi), values)
    # A threshold within its bracket's tolerance of zero is zero (e.g. bottom-heavy vs
    # top-heavy: the growth sqrt(-l) is polished only to round-off), where zero is inside
    # the interval.
    values = np.where((np.abs(values) <= coarse) & (lo <= 0.0) & (0.0 <= hi), 0.0, values)
    # Only between two classified verdicts: next to "no equilibrium" growth need not vanish.
    toward = polish_side(lay, code_a, code_b)
    hidden = _hidden_band(evaluate, lay, q, a, b, code_a, code_b, values)
    polish = ~by_sign & ~at_end & (code_a >= 0) & (code_b >= 0) & (toward != 0) & ~hidden
    if polish.any():
        values[polish], polished = polish_by_growth(evaluate, lay, values[polish], q[polish], toward[polish],
                                                     coarse[polish], np.where(toward[polish] > 0, code_b[polish],
                                                                              code_a[polish]))
        atol = np.where(polish, coarse, atol)        # the polish works to the bracket's tolerance
        # The ideal layer's Hamiltonian crossings always bear the polish out; a forced one
        # that does not (growth vanishing faster than a root) keeps the verdict's value.
        polish[np.flatnonzero(polish)] = polished | (lay.polish_power != 0)
    method = np.where(at_end, "endpoint", np.where(by_sign, lay.sign_methods(code_a, code_b), np.where(polish, "growth", "verdict")))
    changes = Changes(rows, q, a, b, code_a, code_b, values, method, atol, theorem[rows, ia], theorem[rows, ib],
                       holds[rows, ia], holds[rows, ib])
    # Where a change skips a verdict (unstable -> lyapunov_stable, unstable ->
    # asymptotically_stable), or steps over a lone inconclusive sample, look between: a band
    # of the verdict between, narrower than a sample step, has its own two thresholds.
    look = ((skips(lay, code_a, code_b) | (ib - ia == 2) | hidden)
            & (code_a >= 0) & (code_b >= 0) & ~at_end)
    if look.any():
        changes = split_bands(changes, look, evaluate, build, lay, tolerances, margins)
        # As above: a band's edge within its bracket's tolerance of zero is zero.
        near_zero = np.abs(changes.value) <= rtol * np.maximum(np.abs(changes.a), np.abs(changes.b))
        changes.value = np.where(near_zero & (lo <= 0.0) & (0.0 <= hi), 0.0, changes.value)
    closed, condition, tid = _closed_forms(closed_form, changes, forms)
    # How stability is lost: a Hamiltonian spectrum's collisions, or a forced one's crossing.
    n = len(changes.value)
    sides = _side_points(evaluate, changes.value, q_values[changes.row], 0.1 * (hi - lo) / max(samples - 1, 1), lo, hi)
    mechanisms = _mechanisms(sides, n) if lay.hamiltonian else forced_mechanisms(sides, lay, n)
    for k in range(n):
        cf, below, above = closed[k], changes.code_a[k], changes.code_b[k]
        results[changes.row[k]].append(Threshold(
            value=float(changes.value[k]), below=_verdict(below, lay), above=_verdict(above, lay),
            closed_form=None if np.isnan(cf) else float(cf),
            difference=None if np.isnan(cf) else float(changes.value[k] - cf),
            theorem=tid[k], condition=condition[k], method=str(changes.method[k]),
            tolerance=float(changes.atol[k]), below_error=_error_label(below), above_error=_error_label(above),
            mechanism=mechanisms[k]))
    return failed_samples(without_end_bands(results, lay, codes, growth, tol, lo, hi), lay, codes, grid)


def failed_samples(rows: list[Any], lay: Layer, codes: NDArray[np.int64], grid: Array) -> list[Any]:
    """``rows`` with, on each, the bracketing samples at which the computation failed
    (``ThresholdList.failed``): the layer alone (status -1: its verdict is null where the
    point has none of the errors of its inputs) or the point's own linear algebra
    (``computation failed``).  A sample that fails for its inputs (non-physical, no
    equilibrium) is not one: its side of a threshold says why, and the notes give the fix."""
    computation = -2 - NONFINITE_RESULT_ERROR
    for row, found in enumerate(rows):
        for status, label in ((ERROR_CODE, f"the {lay.name} layer's computation failed"),
                              (computation, ERROR_LABELS[NONFINITE_RESULT_ERROR])):
            where = np.flatnonzero(codes[row] == status)
            if where.size:
                found.failed.append({"label": label, "count": int(where.size), "samples": int(codes.shape[1]),
                                     "first": float(grid[where[0]])})
    return rows


_REFINE_PASSES = 6
END_RTOL = 1e-8          # ``thresholds``' resolution at an end, relative to the parameter's range


def _bisect_relative(side_of: Callable, a: Array, b: Array, q: Array, atol: Array, rtol: float,
                     floor: float) -> tuple[Array, Array]:
    """Bisection of each bracket [a, b] (``side_of(k)``: the side test of changes k) to
    ``rtol`` of the threshold itself, not of the bracket's ends: a first pass to ``atol``
    (rtol times the larger end), then passes in [value - atol, value + atol] to rtol |value|
    (at least ``floor``) while that is finer.  A threshold at 32292 in a sample step of
    5e27 is then found to 1e-9 of 32292, not to 5e18.  Returns the values and the
    tolerance each was found to."""
    every = np.arange(len(a))
    values = bisect(side_of(every), a, b, q, atol)
    for _ in range(_REFINE_PASSES):
        finer = np.maximum(rtol * np.abs(values), floor)
        k = np.flatnonzero(finer < 0.5 * atol)
        if not k.size:
            break
        lo_k, hi_k = np.maximum(a[k], values[k] - atol[k]), np.minimum(b[k], values[k] + atol[k])
        values[k] = bisect(side_of(k), lo_k, hi_k, q[k], finer[k])
        atol = atol.copy()
        atol[k] = finer[k]
    return values, atol


def _hidden_band(evaluate: Callable, lay: Layer, q: Array, a: Array, b: Array, code_a: NDArray[np.int64],
                 code_b: NDArray[np.int64], values: Array) -> NDArray[np.bool_]:
    """Changes whose bracket [a, b] hides another verdict on either side of the threshold
    bisected: a sample step over two changes (unstable -> asymptotically_stable ->
    inconclusive in one step of --within 0:1e6 --samples 21, the change at 32292) bisects
    to one of them, and halfway to the bracket's end the verdict is not that end's.  One
    batched classification at the two midpoints."""
    if not len(values):
        return np.zeros(0, bool)
    status = layer_status(evaluate(np.concatenate([0.5 * (a + values), 0.5 * (values + b)]),
                                   np.concatenate([q, q])), lay)
    n = len(values)
    return ((status[:n] >= 0) & (status[:n] != code_a)) | ((status[n:] >= 0) & (status[n:] != code_b))


def _side_points(evaluate: Callable, values: Array, q: Array, delta: float, lo: float,
                 hi: float) -> list[BatchAnalysis]:
    """The classifications at a tenth of a grid step below and above each threshold (one
    batched call per side), kept inside [lo, hi]: at a threshold on an end of the interval
    the end itself is that side.  How each threshold is crossed is read from them."""
    if not len(values):
        return []
    return [evaluate(np.maximum(values - delta, lo), q), evaluate(np.minimum(values + delta, hi), q)]


def _mechanisms(sides: list[BatchAnalysis], n: int) -> list[dict]:
    """How each of the n thresholds is crossed in the ideal fluid
    (``stability.modes.mechanism.threshold_mechanism``), from the modes on its two sides."""
    from vehstab.stability.modes.mechanism import threshold_mechanism

    unstable = IDEAL_TABLE.unstable
    out = []
    for k in range(n):
        codes = [int(side.verdict[k]) for side in sides]
        if ERROR_CODE in codes:
            out.append(threshold_mechanism(None, None))
            continue
        s = 0 if codes[1] == unstable else 1
        u = 1 - s if unstable in codes and codes[s] != unstable else None
        out.append(threshold_mechanism((sides[s], k), None if u is None else (sides[u], k)))
    return out


def _closed_forms(evaluate: Callable, c: Changes, forms: ClosedFormResult):
    """Root of the theorem condition that flips across each change's bracket (NaN where none)."""
    n = len(c.value)
    closed = np.full(n, np.nan)
    condition: list[str | None] = [None] * n
    tid: list[str | None] = [None] * n
    which = np.full(n, -1)
    for k in range(n):
        t = c.theorem_a[k]
        if t < 0 or t != c.theorem_b[k]:
            continue
        flips = np.flatnonzero(c.holds_a[k] != c.holds_b[k])
        if len(flips):
            which[k] = flips[0]
            tid[k] = forms.forms[t].id
            condition[k] = forms.forms[t].conditions[flips[0]].expr
    sel = np.flatnonzero(which >= 0)
    if len(sel):
        holds_a = c.holds_a[sel, which[sel]]

        def side(p: Array, qq: Array) -> NDArray[np.bool_]:
            result = evaluate(p, qq)
            lhs, rhs = result.lhs, result.rhs
            w = which[sel]
            diff = lhs[np.arange(len(p)), w] - rhs[np.arange(len(p)), w]
            return (diff > 0) == holds_a

        closed[sel] = bisect(side, c.a[sel], c.b[sel], c.q[sel], c.atol[sel] * 1e-3)
    return closed, condition, tid


def condition_roots(build: Build, lo: float, hi: float, form_id: str,
                    samples: int = 2000) -> list[tuple[Condition, list[float]]]:
    """The roots in [lo, hi] of each condition lhs = rhs of Leonard's theorem ``form_id``
    along p (``build(p, q)`` as for ``thresholds``; q unused): sign changes of lhs - rhs on
    ``samples`` points, bisected to 1e-14 relative, and exact zeros between opposite signs."""
    x = np.linspace(lo, hi, samples)
    nan = np.full(x.shape, np.nan)
    out = []
    for c, (condition, f) in enumerate(closed_form_values(*build(x, nan), form_id)):
        s = np.nan_to_num(np.sign(f))
        cross = np.flatnonzero(s[:-1] * s[1:] < 0)

        def side(p: Array, q: Array, c: int = c, left: Array = s[cross]) -> NDArray[np.bool_]:
            return np.sign(closed_form_values(*build(p, q), form_id)[c][1]) == left

        roots = bisect(side, x[cross], x[cross + 1], nan[cross], 1e-14 * np.maximum(1.0, np.abs(x[cross])))
        exact = [x[i] for i in np.flatnonzero(s[1:-1] == 0) + 1 if s[i - 1] * s[i + 1] < 0 and np.isfinite(f[i])]
        out.append((condition, sorted(float(r) for r in [*roots, *exact])))
    return out
