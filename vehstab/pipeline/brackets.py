"""Brackets of verdict changes along one parameter, and the bands between them.

The machinery of ``boundary.thresholds``: the layer's status at each point (a verdict, or
why it has none), the brackets of adjacent samples whose status differs, vectorised
bisection, the polish of a verdict bisection by the growth rate, and, where a change skips
a verdict or steps over a lone inconclusive sample, the band of the verdict between, whose
two thresholds replace the one (``split_bands``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.pipeline.analysis import classify
from vehstab.stability.ideal.layer import TABLE as IDEAL_TABLE
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.protocol import Layer
from vehstab.stability.results import BatchAnalysis
from vehstab.stability.verdicts import ERROR_CODE

Array = NDArray[np.float64]
Build = Callable[[Array, Array], tuple]           # (p values, q values) -> (Vehicle, motion)

_MAX_BISECTIONS = 200


def layer_status(batch: BatchAnalysis, layer: Layer) -> NDArray[np.int64]:
    """The layer's verdict code of each point, or -2 - error_code where it failed: a change
    from "no equilibrium" to "non-physical" is a change too (a point the ideal layer
    failed fails in every layer)."""
    verdict = batch.layers[layer.name].verdict
    return np.where(verdict == ERROR_CODE, -2 - batch.points.error_code, verdict)


def brackets(codes: NDArray[np.int8], inconclusive: int = IDEAL_TABLE.inconclusive) -> list[tuple[int, int]]:
    """Index pairs (i, j), j > i, of adjacent samples whose verdicts differ, skipping
    isolated inconclusive samples between two different verdicts."""
    out = []
    i = 0
    n = len(codes)
    while i < n - 1:
        j = i + 1
        if codes[j] == inconclusive and codes[i] != inconclusive and j + 1 < n and codes[j + 1] != inconclusive:
            j += 1
        if codes[j] != codes[i]:
            out.append((i, j))
        i = j
    return out


def bisect(side: Callable[[Array, Array], NDArray[np.bool_]], lo: Array, hi: Array, q: Array,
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


@dataclass
class Changes:
    """The verdict changes found, one entry each: the q row and value, the bracket [a, b] with the
    codes at its ends, the threshold value, its method and tolerance, and the closed forms
    (theorem index, which conditions hold) at the bracket's ends."""

    row: NDArray[np.int64]
    q: Array
    a: Array
    b: Array
    code_a: NDArray[np.int64]
    code_b: NDArray[np.int64]
    value: Array
    method: NDArray[np.str_]
    atol: Array
    theorem_a: NDArray[np.int64]
    theorem_b: NDArray[np.int64]
    holds_a: NDArray[np.bool_]
    holds_b: NDArray[np.bool_]


def skips(lay: Layer, code_a: NDArray[np.int64], code_b: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Changes between two verdicts that are not neighbours in the layer's table (worst to
    best): unstable -> lyapunov_stable skips inconclusive and spectrally_stable."""
    order = {lay.table.code(v): k for k, v in enumerate(lay.table.verdicts)}
    rank = lambda c: np.array([order.get(int(x), -10) for x in c])     # noqa: E731
    return (code_a >= 0) & (code_b >= 0) & (np.abs(rank(code_a) - rank(code_b)) > 1)


def polish_side(lay: Layer, code_a: NDArray[np.int64], code_b: NDArray[np.int64]) -> NDArray[np.int64]:
    """+1 (-1) where only the upper (lower) side's verdict is one the growth rate decides
    (``Layer.polish_from``), so that the threshold is polished from that side; 0 elsewhere."""
    if not lay.polish:
        return np.zeros(code_a.shape, np.int64)
    decided = [lay.table.code(v) for v in lay.polish_from]
    in_a, in_b = np.isin(code_a, decided), np.isin(code_b, decided)
    return np.where(in_b & ~in_a, 1, np.where(in_a & ~in_b, -1, 0))


# Two edges of a band closer than this many tolerances are one threshold: the tolerance's
# own band about a simple crossing (the growth rate within growth_tol of zero).
_BAND_ATOL = 100.0


def split_bands(c: Changes, look: NDArray[np.bool_], evaluate: Callable, build: Build, lay: Layer,
                 tolerances: Tolerances | None, margins: bool = True) -> Changes:
    """Where the change of a bracket (``look``) hides a band of another verdict, the two
    thresholds of the band instead of the one: the end of the lower side's verdict in
    (a, value] and the start of the upper side's in [value, b), each by bisection on the
    verdict and polished by the growth rate (``polish_by_growth``) where that decides.  A
    band wider than _BAND_ATOL tolerances is reported, with its verdict at its middle; a
    narrower one is the tolerance's own, and the change stays one.  ``margins``: whether the
    classification at a band's middle computes the loop margins (``evaluate``'s choice)."""
    k = np.flatnonzero(look)
    q, atol = c.q[k], c.atol[k]
    # Both edges of every band in one bisection (a batch of 2 len(k) points per step, each
    # point's verdict its own): the lower side's region in (a, value], the upper's in [value, b).
    n = len(k)
    edge, how = _edge(evaluate, lay, np.concatenate([c.a[k], c.value[k]]), np.concatenate([c.value[k], c.b[k]]),
                      np.concatenate([q, q]), np.concatenate([c.code_a[k], c.code_b[k]]),
                      np.concatenate([atol, atol]), upper=np.repeat([False, True], n))
    lower, upper = (edge[:n], how[:n]), (edge[n:], how[n:])
    # A margin bisection's root is exactly the edge of the verdict it bounds (the certified
    # side: the margin is linear across it): keep it there.
    if lay.sign_edge is not None:
        exact = c.method[k] == "margin"
        edge_code = lay.table.code(lay.sign_edge)
        for edge, code in ((lower, c.code_a[k]), (upper, c.code_b[k])):
            here = exact & (code == edge_code)
            edge[0][here], edge[1][here] = c.value[k][here], lay.sign_method
    width = upper[0] - lower[0]
    wide = (width > _BAND_ATOL * atol) & ~_tolerance_band(evaluate, lay, c, k, width)
    if not wide.any():
        return c
    k, lower, upper = k[wide], (lower[0][wide], lower[1][wide]), (upper[0][wide], upper[1][wide])
    mid = 0.5 * (lower[0] + upper[0])
    vehicle, motion = build(mid, c.q[k])
    batch = classify(vehicle, motion, tolerances, margins=margins)
    code_mid = layer_status(batch, lay)
    forms = lay.threshold_forms(batch, vehicle)
    # Only a third verdict makes a band (a side's own verdict there would be a second change).
    real = (code_mid >= 0) & (code_mid != c.code_a[k]) & (code_mid != c.code_b[k])
    k, lower, upper, mid, code_mid = k[real], (lower[0][real], lower[1][real]), (upper[0][real], upper[1][real]), \
        mid[real], code_mid[real]
    th_mid, holds_mid = forms.index[real], forms.holds[real]
    keep = np.setdiff1d(np.arange(len(c.value)), k)
    first = Changes(c.row[k], c.q[k], c.a[k], mid, c.code_a[k], code_mid, lower[0], lower[1], c.atol[k],
                     c.theorem_a[k], th_mid, c.holds_a[k], holds_mid)
    second = Changes(c.row[k], c.q[k], mid, c.b[k], code_mid, c.code_b[k], upper[0], upper[1], c.atol[k],
                      th_mid, c.theorem_b[k], holds_mid, c.holds_b[k])
    parts = [_take(c, keep), first, second]
    merged = Changes(*(np.concatenate([getattr(part, f.name) for part in parts]) for f in fields(Changes)))
    order = np.lexsort((merged.value, merged.row))
    return _take(merged, order)


def _tolerance_band(evaluate: Callable, lay: Layer, c: Changes, k: NDArray[np.intp],
                    width: Array) -> NDArray[np.bool_]:
    """Whether the band about each growth root (method "growth-root") is the tolerance's own:
    where the growth rate crosses zero with slope s, |growth| <= growth_tol holds over a
    width of 2 growth_tol / |s| about the root, whatever rtol is; a band at most four times
    that wide (s estimated between the bracket's ends) is that, not a verdict of its own.
    A mode nothing damps, whose growth stays at zero over an interval, makes a wider band."""
    own = np.zeros(len(k), bool)
    root = c.method[k] == "growth-root"
    if not root.any():
        return own
    i = k[root]
    end_a, end_b = _at_both(evaluate, lay, c.a[i], c.b[i], c.q[i])
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.abs(end_a.growth_rate - end_b.growth_rate) / (c.b[i] - c.a[i])
        expected = 2.0 * np.maximum(end_a.growth_tol, end_b.growth_tol) / slope
    own[root] = np.isfinite(expected) & (width[root] <= 4.0 * expected)
    return own


@dataclass
class _Side:
    """A layer's verdict, growth rate and growth tolerance at some points."""

    verdict: NDArray[np.int8]
    growth_rate: Array
    growth_tol: Array


def _at_both(evaluate: Callable, lay: Layer, p1: Array, p2: Array, q: Array) -> tuple[_Side, _Side]:
    """The layer at (p1, q) and at (p2, q): one classification of both sets of points (each
    point's verdict and growth its own), where two calls cost two batches' fixed overhead."""
    n = len(p1)
    layer = evaluate(np.concatenate([p1, p2]), np.concatenate([q, q])).layers[lay.name]
    fields_ = [np.asarray(getattr(layer, name)) for name in ("verdict", "growth_rate", "growth_tol")]
    return _Side(*(f[:n] for f in fields_)), _Side(*(f[n:] for f in fields_))


def _take(c: Changes, index: NDArray[np.intp]) -> Changes:
    return Changes(*(getattr(c, f.name)[index] for f in fields(Changes)))


def _edge(evaluate: Callable, lay: Layer, lo: Array, hi: Array, q: Array, code: NDArray[np.int64], atol: Array,
          upper: NDArray[np.bool_]) -> tuple[Array, NDArray[np.str_]]:
    """Where the region of verdict ``code`` ends inside [lo, hi], for each bracket: the region
    holds at lo (``upper`` False) or at hi (True).  By bisection on the verdict, polished by
    the growth rate where ``code`` is decided by it; also the method ("growth" or "verdict")."""
    def side(p: Array, qq: Array) -> NDArray[np.bool_]:
        status = layer_status(evaluate(p, qq), lay)
        return np.where(upper, status != code, status == code)

    edge = bisect(side, lo, hi, q, atol)
    decided = np.isin(code, [lay.table.code(v) for v in lay.polish_from]) & lay.polish
    if decided.any():
        edge[decided], polished = polish_by_growth(evaluate, lay, edge[decided], q[decided],
                                                    np.where(upper[decided], 1, -1), atol[decided],
                                                    code[decided])
        decided[np.flatnonzero(decided)] = polished
    edge = np.where(np.abs(edge) <= atol, 0.0, edge)          # within its tolerance of zero: zero
    return edge, np.where(decided, "growth", "verdict")


def polish_by_growth(evaluate: Callable, lay: Layer, p0: Array, q: Array, direction: Array, atol: Array,
                      decided: NDArray[np.int64]) -> tuple[Array, NDArray[np.bool_]]:
    """p* from |growth|^k = c (p - p*) through two points on the side of p0 given by
    ``direction``, where the verdict is ``decided`` (one the growth rate decides); p0 where
    they do not bear it out (the root more than 2e3 tolerances away: no simple crossing),
    and where it was polished.

    k is ``lay.polish_power``: 2 where a Hamiltonian spectrum's growth leaves zero like
    sqrt(p - p*).  A forced spectrum's may leave it linearly (a damped mode) or like a
    square root (a mode nothing damps), so there (power 0) k = 1 / alpha, with alpha
    = log2(g2 / g1) read off the two points at 1e3 and 2e3 tolerances, where p* (within the
    tolerance band of p0) is close to p0 by comparison."""
    step = 1e3 * atol * direction
    p1, p2 = p0 + step, p0 + 2.0 * step
    b1, b2 = _at_both(evaluate, lay, p1, p2, q)
    g1, g2 = np.abs(b1.growth_rate), np.abs(b2.growth_rate)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):   # g1 ~ g2: rejected below
        power = np.full(p0.shape, float(lay.polish_power)) if lay.polish_power else 1.0 / np.log2(g2 / g1)
        h1, h2 = g1**power, g2**power
        root = p1 - h1 * (p2 - p1) / (h2 - h1)
    ok = ((b1.verdict == decided) & (b2.verdict == decided) & np.isfinite(root) & (g2 > g1)
          & (np.sign(b1.growth_rate) == np.sign(b2.growth_rate)) & (power > 0.25) & (power < 4.0)
          & (np.abs(root - p0) <= 2e3 * atol))
    return np.where(ok, root, p0), ok
