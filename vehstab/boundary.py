"""Stability thresholds: where along a parameter the verdict changes (``vehstab boundary``).

The design question "how bottom-heavy, how fast, how much spin" is a root of the
classification along one parameter p in [lo, hi]:

1. **Bracket.** Classify a grid of ``samples`` values (one batched ``classify`` call) and
   take every adjacent pair whose verdicts differ.  An isolated ``inconclusive`` sample
   (a grid point that lands on the boundary itself) is merged into its neighbours' change.
2. **Refine.** Bisect every bracket at once (one batched call per step):
   - on the sign of the energy-Casimir margin when one side is certified
     (``lyapunov_stable``) and the margin changes sign: the margin is linear in the
     distance to such a boundary, so its sign is exact to round-off;
   - otherwise on the verdict itself.  Where one side is unstable, the growth rate leaves
     zero like sqrt(|p - p*|), so the verdict can only resolve p* to about the square of
     the growth tolerance; the bisected value is then polished by extrapolating growth^2,
     which is linear in p near p*, from two points just inside the unstable side.
   Bisection stops when the bracket is narrower than ``rtol`` times the magnitude of its
   ends (with a floor of 1e-15 * max(|lo|, |hi|) for a threshold at p = 0).
3. **Closed form.** Where one of Leonard's theorems applies on both sides, the condition
   whose truth flips is solved for p the same way, on the sign of lhs - rhs of the closed
   form alone, and the two values are compared.

``thresholds`` takes a function that builds the vehicle and motion for a batch of
parameter values (and, for a traced curve, values of a second parameter), so the caller
decides how a parameter enters the vehicle or the motion.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.analysis import ERROR_LABELS, THEOREM_IDS, classify, theorem_checks
from vehstab.stability.theorems import THEOREM_EXPRS
from vehstab.stability.verdict import ERROR_CODE, VERDICT_BY_CODE, VERDICT_CODES, Tolerances, Verdict

Array = NDArray[np.float64]
Build = Callable[[Array, Array], tuple]           # (p values, q values) -> (Vehicle, motion)

_LYAPUNOV = VERDICT_CODES[Verdict.LYAPUNOV_STABLE]
_INCONCLUSIVE = VERDICT_CODES[Verdict.INCONCLUSIVE]
_MAX_BISECTIONS = 200


@dataclass(frozen=True)
class Threshold:
    """One verdict change at p = value (SI units of the parameter).

    ``below``/``above`` are the verdicts for p just below/above, None where the point has
    no verdict; ``below_error``/``above_error`` then say why (``analysis.ERROR_LABELS``:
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

    def to_dict(self) -> dict[str, object]:
        return {"value": self.value, "below": self.below.value if self.below else None,
                "above": self.above.value if self.above else None, "closed_form": self.closed_form,
                "difference": self.difference, "theorem": self.theorem, "condition": self.condition,
                "method": self.method, "tolerance": self.tolerance, "below_error": self.below_error,
                "above_error": self.above_error}


def _status(batch) -> NDArray[np.int64]:
    """The verdict code of each point, or -2 - error_code where it failed: a change from
    "no equilibrium" to "non-physical" is a change too."""
    return np.where(batch.verdict == ERROR_CODE, -2 - batch.error_code, batch.verdict)


def _verdict(code: int) -> Verdict | None:
    return None if code < 0 else VERDICT_BY_CODE[int(code)]


def _error_label(code: int) -> str | None:
    return ERROR_LABELS[-2 - int(code)] if code <= -2 else None


def _brackets(codes: NDArray[np.int8]) -> list[tuple[int, int]]:
    """Index pairs (i, j), j > i, of adjacent samples whose verdicts differ, skipping
    isolated inconclusive samples between two different verdicts."""
    out = []
    i = 0
    n = len(codes)
    while i < n - 1:
        j = i + 1
        if codes[j] == _INCONCLUSIVE and codes[i] != _INCONCLUSIVE and j + 1 < n and codes[j + 1] != _INCONCLUSIVE:
            j += 1
        if codes[j] != codes[i]:
            out.append((i, j))
        i = j
    return out


def _bisect(side: Callable[[Array, Array], NDArray[np.bool_]], lo: Array, hi: Array, q: Array,
            atol: Array) -> Array:
    """Vectorised bisection: ``side(p, q)`` is True on the ``lo`` side of each root."""
    lo, hi = lo.copy(), hi.copy()
    for _ in range(_MAX_BISECTIONS):
        active = np.abs(hi - lo) > atol
        if not active.any():
            break
        mid = 0.5 * (lo + hi)
        left = side(mid, q)
        lo = np.where(active & left, mid, lo)
        hi = np.where(active & ~left, mid, hi)
    return 0.5 * (lo + hi)


def thresholds(build: Build, lo: float, hi: float, q_values: Array, *, samples: int = 201,
               rtol: float = 1e-9, tolerances: Tolerances | None = None) -> list[list[Threshold]]:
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
    """

    def evaluate(p: Array, q: Array):
        return classify(*build(p, q), tolerances)

    def closed_form(p: Array, q: Array):
        return theorem_checks(*build(p, q), tolerances)

    grid = np.linspace(lo, hi, samples)
    q_values = np.asarray(q_values, dtype=float)
    p_all = np.tile(grid, len(q_values))
    q_all = np.repeat(q_values, samples)
    batch = evaluate(p_all, q_all)
    codes = _status(batch).reshape(len(q_values), samples)
    margin = batch.margin.reshape(len(q_values), samples)
    theorem = batch.theorem.reshape(len(q_values), samples)
    holds = batch.theorem_holds.reshape(len(q_values), samples, -1)
    found: list[tuple[int, int, int]] = [(row, i, j) for row in range(len(q_values)) for i, j in _brackets(codes[row])]
    results: list[list[Threshold]] = [[] for _ in q_values]
    if not found:
        return results
    rows = np.array([f[0] for f in found])
    a = grid[[f[1] for f in found]]
    b = grid[[f[2] for f in found]]
    q = q_values[rows]
    code_a = codes[rows, [f[1] for f in found]]
    code_b = codes[rows, [f[2] for f in found]]
    m_a, m_b = margin[rows, [f[1] for f in found]], margin[rows, [f[2] for f in found]]
    by_margin = (((code_a == _LYAPUNOV) | (code_b == _LYAPUNOV)) & np.isfinite(m_a) & np.isfinite(m_b)
                 & (np.sign(m_a) != np.sign(m_b)))
    sign_a = np.sign(m_a)
    atol = np.maximum(rtol * np.maximum(np.abs(a), np.abs(b)), 1e-15 * max(abs(lo), abs(hi)))

    # Towards a failed side, bisect on that failure itself: near the edge of positive
    # definiteness the spectrum diverges, its tolerance with it, and the verdict next to
    # the edge is not the one a sample further in shows.
    into_error = (code_b <= -2) & (code_a > -2)

    def side(p: Array, qq: Array) -> NDArray[np.bool_]:
        b_mid = evaluate(p, qq)
        status = _status(b_mid)
        by_status = np.where(into_error, status != code_b, status == code_a)
        return np.where(by_margin, np.sign(b_mid.margin) == sign_a, by_status)

    values = _bisect(side, a, b, q, atol)
    # A change that sits at an end of the interval within the classification's own
    # resolution (e.g. rest -> moving: the rank tolerance) is reported at the end itself.
    span = hi - lo
    at_end = np.minimum(np.abs(values - lo), np.abs(values - hi)) <= 1e-8 * span
    values = np.where(at_end, np.where(np.abs(values - lo) < np.abs(values - hi), lo, hi), values)
    # A threshold within its own tolerance of zero is zero (e.g. bottom-heavy vs top-heavy).
    values = np.where(np.abs(values) <= atol, 0.0, values)
    unstable = VERDICT_CODES[Verdict.UNSTABLE]
    # Only between two classified verdicts: next to "no equilibrium" growth need not vanish.
    polish = (~by_margin & ~at_end & (code_a >= 0) & (code_b >= 0)
              & ((code_a == unstable) ^ (code_b == unstable)))
    if polish.any():
        values[polish] = _polish_by_growth(evaluate, values[polish], q[polish],
                                           np.where(code_b[polish] == unstable, 1.0, -1.0), atol[polish])
    closed, condition, tid = _closed_forms(closed_form, a, b, q, theorem, holds, rows, found, atol)
    for k, (row, _, _) in enumerate(found):
        cf = closed[k]
        results[row].append(Threshold(
            value=float(values[k]), below=_verdict(code_a[k]), above=_verdict(code_b[k]),
            closed_form=None if np.isnan(cf) else float(cf),
            difference=None if np.isnan(cf) else float(values[k] - cf),
            theorem=tid[k], condition=condition[k], method="endpoint" if at_end[k] else ("margin" if by_margin[k] else ("growth" if polish[k] else "verdict")),
            tolerance=float(atol[k]), below_error=_error_label(code_a[k]),
            above_error=_error_label(code_b[k])))
    return results


def _polish_by_growth(evaluate: Callable, p0: Array, q: Array, direction: Array, atol: Array) -> Array:
    """p* from growth^2 = c (p - p*) through two points on the unstable side of p0."""
    step = 1e3 * atol * direction
    p1, p2 = p0 + step, p0 + 2.0 * step
    b1, b2 = evaluate(p1, q), evaluate(p2, q)
    g1, g2 = b1.growth_rate**2, b2.growth_rate**2
    unstable = VERDICT_CODES[Verdict.UNSTABLE]
    with np.errstate(divide="ignore", invalid="ignore"):
        root = p1 - g1 * (p2 - p1) / (g2 - g1)
    ok = ((b1.verdict == unstable) & (b2.verdict == unstable) & np.isfinite(root) & (g2 > g1)
          & (np.abs(root - p0) <= 2e3 * atol))
    return np.where(ok, root, p0)


def _closed_forms(evaluate: Callable, a: Array, b: Array, q: Array, theorem: NDArray[np.int64],
                  holds: NDArray[np.bool_], rows: NDArray[np.int64], found: list, atol: Array):
    """Root of the theorem condition that flips across each bracket (NaN where none)."""
    n = len(a)
    closed = np.full(n, np.nan)
    condition: list[str | None] = [None] * n
    tid: list[str | None] = [None] * n
    which = np.full(n, -1)
    for k, (row, i, j) in enumerate(found):
        t = theorem[row, i]
        if t < 0 or t != theorem[row, j]:
            continue
        flips = np.flatnonzero(holds[row, i] != holds[row, j])
        if len(flips):
            which[k] = flips[0]
            tid[k] = THEOREM_IDS[t]
            condition[k] = THEOREM_EXPRS[tid[k]][flips[0]]
    sel = np.flatnonzero(which >= 0)
    if len(sel):
        holds_a = holds[rows[sel], [found[k][1] for k in sel], which[sel]]

        def side(p: Array, qq: Array) -> NDArray[np.bool_]:
            batch = evaluate(p, qq)
            c = which[sel]
            diff = batch.theorem_lhs[np.arange(len(p)), c] - batch.theorem_rhs[np.arange(len(p)), c]
            return (diff > 0) == holds_a

        closed[sel] = _bisect(side, a[sel], b[sel], q[sel], atol[sel] * 1e-3)
    return closed, condition, tid
