"""Loop-at-a-time margins where commands are delayed: on a frequency grid, refined locally.

With delays T_k on the loops' commands, the loop broken at loop j's command (before its delay
and its servo), the others closed with their own delays, is no longer rational:

    M(s) = C (sI - A_open)^-1 B diag(e^{-s T_k})          (all loops open; u = -C x),
    L_j(s) = M_jj - M_jo (I + M_oo)^-1 M_oj                 (o: the other loops, closed).

With only loop j delayed this is L_j(s) e^{-s T_j}, L_j the delay-free loop: the gain
crossovers (|L_j| = 1) do not move, the phase margin at each drops by w_c T_j (rad), and the
phase crossings (so the gain margins) move.  The state-space kernel (``margins``) cannot hold
e^{-sT}, so here every quantity comes from L_j(jw) itself on a grid: log-spaced from below the
slowest to above the fastest pole of the loop (GRID_LOW, GRID_HIGH times), dense enough that
the delay's phase w T_max moves by at most PHASE_STEP rad between points, and dense beside
every pole's frequency (geometric offsets, POLE_OFFSETS), where |L| and arg L turn within a
band as wide as the pole's damping.  The grid is evaluated from the modal form of the
delay-free closed loop (``scan_response``), which only places the brackets and the peaks; each
is then refined on solves with A_open (``loop_response``).  Each sign change of
log|L| (crossovers) and of Im L / |L| (phase crossings) is refined by the Illinois variant of
regula falsi to BRACKET_RTOL; the disk margin's peak of |1/(1 + L) - 1/2| by nested grids
about the grid's largest local maxima (``_grid_max``).  At w = 0 every e^{-sT} is 1, so the gain factor
there is the delay-free one, 1 - 1/T(0) with T(0) = c (-A_cl)^-1 b.

What the grid cannot see: a crossing narrower than the grid's spacing (two sign changes between
neighbours), and crossings above GRID_HIGH times the fastest pole, where |L| is small and their
gain factors large.  The result marks every such point as ``frequency_grid``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehstab.stability.closed_loop.margins import LoopMargins, assemble

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
GRID_LOW = 1e-3              # the grid starts at this times the slowest non-zero pole
GRID_HIGH = 1e2              # and ends at this times the fastest pole (or 1e2 / T_min)
PER_DECADE = 200             # log-spaced points per decade, at least
PHASE_STEP = 0.05            # the delay's phase w T_max moves at most this (rad) between points
MAX_POINTS = 60000
SCAN_KAPPA = 1e5              # the modal scan of the grid needs every eigenvalue's condition below this
POLE_OFFSETS = (1e-6, 0.2)   # the local grid beside each pole: relative offsets from its frequency
POLE_POINTS = 120            # a side, geometrically spaced (~ 11 % apart)
BRACKET_STEPS = 60
BRACKET_RTOL = 1e-13
PEAK_GRID = 17               # points of each round of a peak's refinement (``_grid_max``)
PEAK_ROUNDS = 8
PEAKS = 4                    # local maxima of the disk margin's function refined
STABLE_RTOL = 1e-10


def frequency_grid(poles: CArray, delays: Array) -> Array:
    """The grid (rad/s) for one point: ``poles`` of the loop (open and closed), ``delays`` (s)."""
    size = np.abs(poles[np.isfinite(poles)])
    size = size[size > 1e-12 * max(size.max(initial=0.0), 1e-300)]
    low = GRID_LOW * (size.min() if size.size else 1.0)
    t_max = float(np.max(delays, initial=0.0))
    high = GRID_HIGH * max(size.max() if size.size else 1.0, 1.0 / t_max if t_max > 0 else 0.0)
    # log-spaced (a ratio e^base between neighbours) up to where the delay's phase would move
    # by more than PHASE_STEP between them, w = PHASE_STEP / (base T_max); above, linear with
    # spacing PHASE_STEP / T_max (a phase step of at most PHASE_STEP, a log step below base)
    base = np.log(10.0) / PER_DECADE
    knee = high if t_max == 0 else min(high, max(low, PHASE_STEP / (base * t_max)))
    grid = np.exp(np.arange(np.log(low), np.log(knee) + base, base))[:MAX_POINTS]
    if knee < high and grid.size < MAX_POINTS:
        spacing = PHASE_STEP / t_max
        grid = np.concatenate([grid, grid[-1] + spacing * np.arange(1, min(MAX_POINTS - grid.size,
                                                                            int((high - grid[-1]) / spacing) + 2))])
    # Beside a lightly damped pole |L| and arg L turn within a band as wide as its damping,
    # which the log grid can step over (the REMUS roll mode at 7.6 rad/s puts two rudder
    # crossovers 0.05 rad/s apart), and the loop's own poles (the others closed, with their
    # delays) are near, not at, those of A_open and A_cl: geometric offsets from each pole's
    # frequency, POLE_OFFSETS relative, POLE_POINTS a side, resolve a band of any such width.
    pair = poles[np.isfinite(poles) & (poles.imag > 0)]
    offsets = np.geomspace(*POLE_OFFSETS, POLE_POINTS)
    local = pair.imag[:, None] * (1.0 + np.concatenate([-offsets, [0.0], offsets])[None, :])
    local = local[(local > low) & (local < high)]
    return np.unique(np.concatenate([grid, local.ravel()]))


def loop_response(a_open: Array, b: Array, c: Array, delays: Array, j: int, w: Array) -> CArray:
    """L_j(jw) (module docstring) at frequencies ``w`` (k,) for one point: ``a_open`` (m, m)
    with every loop open, ``b`` (m, K) the loops' input columns, ``c`` (K, m) their law rows,
    ``delays`` (K,) in s.  Batched over w by one stacked solve."""
    m = a_open.shape[0]
    k = b.shape[1]
    s = 1j * np.asarray(w, float)
    shifted = s[:, None, None] * np.eye(m) - a_open
    with np.errstate(all="ignore"):
        x = np.linalg.solve(shifted, np.broadcast_to(b.astype(complex), (len(s), m, k)))
        return _broken(np.einsum("km,wmj->wkj", c, x) * np.exp(-s[:, None] * delays[None, :])[:, None, :], j)


def _broken(mm: CArray, j: int) -> CArray:
    """L_j = M_jj - M_jo (I + M_oo)^-1 M_oj from M (k, K, K) (module docstring)."""
    k = mm.shape[-1]
    others = [i for i in range(k) if i != j]
    if not others:
        return mm[:, j, j]
    moo = mm[:, others][:, :, others]
    moj = mm[:, others, j]
    mjo = mm[:, j, others]
    y = _solve_small(np.eye(len(others)) + moo, moj[..., None])[..., 0]
    return mm[:, j, j] - np.einsum("wo,wo->w", mjo, y)


def _solve_small(a: CArray, b: CArray) -> CArray:
    """a^-1 b over the leading axis; by its closed form for 1 x 1 and 2 x 2 (the loops of an
    autopilot: thousands of frequencies, where a batched LAPACK call per 2 x 2 costs more than
    the arithmetic), else LAPACK."""
    n = a.shape[-1]
    if n == 1:
        return b / a
    if n == 2:
        det = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
        inverse = np.stack([np.stack([a[:, 1, 1], -a[:, 0, 1]], -1), np.stack([-a[:, 1, 0], a[:, 0, 0]], -1)], -2)
        return inverse @ b / det[:, None, None]
    return np.linalg.solve(a, b)


def scan_response(a_closed: Array, b: Array, c: Array, delays: Array, j: int):
    """L_j for the whole grid, from the modal form of the delay-free closed loop: with
    A_cl = A_open - B C = V diag(q) V^-1 and T(s) = C (sI - A_cl)^-1 B, the open loops are
    C (sI - A_open)^-1 B = T (I - T)^-1 (Woodbury), so M(jw) costs a product of (k, m) by
    (m, K K) instead of k solves of m x m (a grid of ~5,000 frequencies was most of a delay
    sweep's time).  It only places the brackets and the peaks: every crossing and every
    peak is then refined on ``loop_response``.  None where V is too ill-conditioned for it
    (an eigenvalue's condition number above SCAN_KAPPA): the grid is then solved too."""
    q, v = np.linalg.eig(a_closed)
    try:
        left = np.linalg.inv(v)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(left)) or np.max(np.linalg.norm(left, axis=1)) > SCAN_KAPPA:
        return None
    k = b.shape[1]
    residues = ((c.astype(complex) @ v).T[:, :, None] * (left @ b.astype(complex))[:, None, :]).reshape(len(q), k * k)
    eye = np.eye(k)

    def response(w: Array) -> CArray:
        s = 1j * np.asarray(w, float)
        with np.errstate(all="ignore"):
            t = ((1.0 / (s[:, None] - q[None, :])) @ residues).reshape(len(s), k, k)      # sum_i R_i / (s - q_i)
            mm = np.swapaxes(_solve_small(np.swapaxes(eye - t, -1, -2), np.swapaxes(t, -1, -2)), -1, -2)
            return _broken(mm * np.exp(-s[:, None] * delays[None, :])[:, None, :], j)
    return response


def _brackets(f: Array) -> NDArray[np.intp]:
    """The indices i where f changes sign between grid points i and i + 1."""
    ok = np.isfinite(f[:-1]) & np.isfinite(f[1:])
    return np.flatnonzero(ok & (np.sign(f[:-1]) * np.sign(f[1:]) < 0))


def _illinois(fn, lo: Array, hi: Array, f_lo: Array, f_hi: Array) -> Array:
    """Roots of fn in the brackets [lo, hi] (batched; fn maps frequencies to values)."""
    lo, hi, f_lo, f_hi = lo.copy(), hi.copy(), f_lo.copy(), f_hi.copy()
    side = np.zeros(len(lo), int)
    for _ in range(BRACKET_STEPS):
        x = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        x = np.where(np.isfinite(x) & (x > lo) & (x < hi), x, 0.5 * (lo + hi))
        fx = fn(x)
        left = np.sign(fx) == np.sign(f_lo)
        lo, f_lo = np.where(left, x, lo), np.where(left, fx, f_lo)
        hi, f_hi = np.where(left, hi, x), np.where(left, f_hi, fx)
        f_hi = np.where(left & (side == 1), 0.5 * f_hi, f_hi)     # Illinois: halve the stale end
        f_lo = np.where(~left & (side == -1), 0.5 * f_lo, f_lo)
        side = np.where(left, 1, -1)
        if np.all(hi - lo <= BRACKET_RTOL * hi):
            break
    return np.where(np.abs(f_lo) <= np.abs(f_hi), lo, hi)


def _grid_max(fn, lo: Array, hi: Array) -> Array:
    """The maxima of fn on [lo, hi] (batched): PEAK_ROUNDS rounds of a PEAK_GRID-point grid in
    log w, each on the two cells beside the previous round's best, all brackets in one call
    of fn a round.  The interval shrinks by (PEAK_GRID - 1) / 2 a round (4e-8 of its width
    after 8), so the peak's value is exact to second order in that, ~1e-15 relative; a
    golden-section search to the same width took 40 calls of fn on 4 frequencies each."""
    a, b = np.log(lo), np.log(hi)
    best = np.full(len(a), -np.inf)
    steps = np.linspace(0.0, 1.0, PEAK_GRID)
    for _ in range(PEAK_ROUNDS):
        x = a[:, None] + (b - a)[:, None] * steps[None, :]
        f = fn(np.exp(x).ravel()).reshape(x.shape)
        f = np.where(np.isfinite(f), f, -np.inf)
        k = np.argmax(f, axis=1)
        rows = np.arange(len(a))
        best = np.maximum(best, f[rows, k])
        a, b = x[rows, np.maximum(k - 1, 0)], x[rows, np.minimum(k + 1, PEAK_GRID - 1)]
    return best


def point_margins(a_open: Array, a_closed: Array, b: Array, c: Array, delays: Array, j: int,
                  max_factor: float = 1e6) -> dict[str, object]:
    """The margins of loop j at one point (``LoopMargins``' fields, unbatched)."""
    def response(w: Array) -> CArray:
        return loop_response(a_open, b, c, delays, j, w)

    poles = np.concatenate([np.linalg.eigvals(a_open), np.linalg.eigvals(a_closed)])
    w = frequency_grid(poles, delays)
    el = (scan_response(a_closed, b, c, delays, j) or response)(w)
    # gain crossovers: log|L| = 0
    f = np.log(np.abs(el))
    i = _brackets(f)
    w_c = _illinois(lambda x: np.log(np.abs(response(x))), w[i], w[i + 1], f[i], f[i + 1]) if i.size else np.zeros(0)
    l_c = response(w_c)
    pm = 180.0 + np.degrees(np.angle(l_c))
    pm = np.where(pm > 180.0, pm - 360.0, pm)
    # phase crossings: Im L / |L| = 0, gain factor -1 / Re L there; and w = 0
    g = el.imag / np.abs(el)
    i = _brackets(g)
    w_p = _illinois(lambda x: (lambda v: v.imag / np.abs(v))(response(x)), w[i], w[i + 1], g[i], g[i + 1]) \
        if i.size else np.zeros(0)
    with np.errstate(divide="ignore", invalid="ignore"):
        k_p = -1.0 / response(w_p).real
        t0 = -c[j] @ np.linalg.solve(a_closed, b[:, j])
        k0 = 1.0 - 1.0 / t0
    w_p, k_p = np.concatenate([[0.0], w_p]), np.concatenate([[k0], k_p])
    lower = np.isfinite(k_p) & (k_p >= 1.0 / max_factor) & (k_p < 1.0)
    upper = np.isfinite(k_p) & (k_p > 1.0) & (k_p <= max_factor)
    gain = [np.nan, np.nan]
    gain_w = [np.nan, np.nan]
    if lower.any():
        q = np.flatnonzero(lower)[np.argmax(k_p[lower])]
        gain[0], gain_w[0] = k_p[q], w_p[q]
    if upper.any():
        q = np.flatnonzero(upper)[np.argmin(k_p[upper])]
        gain[1], gain_w[1] = k_p[q], w_p[q]
    # disk margin: the peak of |S - 1/2|, S = 1 / (1 + L)

    def level(x: Array) -> Array:
        return np.abs(1.0 / (1.0 + response(x)) - 0.5)

    h = np.abs(1.0 / (1.0 + el) - 0.5)
    # at w = 0, S = 1 - T(0); at infinity L -> 0 and S = 1; the grid's ends and its local
    # maxima from solves (the grid itself may be the modal scan's)
    ends = level(w[[0, -1]])
    peak = max(float(np.nanmax(ends, initial=0.5)), 0.5, abs(0.5 - t0) if np.isfinite(t0) else 0.5)
    inner = np.flatnonzero((h[1:-1] >= h[:-2]) & (h[1:-1] >= h[2:])) + 1
    if inner.size:
        top = inner[np.argsort(-h[inner])[:PEAKS]]
        peak = max(peak, float(np.max(_grid_max(level, w[top - 1], w[top + 1]))))
    return {"crossovers": w_c, "phase_margins": pm, "gain": gain, "gain_w": gain_w, "peak": peak}


def delayed_loop_margins(a_open: Array, a_closed: Array, b: Array, c: Array, delays: Array, j: int,
                         stable: NDArray[np.bool_], *, max_factor: float = 1e6) -> LoopMargins:
    """``LoopMargins`` of loop j at N points, on the frequency grid (module docstring):
    ``a_open``, ``a_closed`` (N, m, m) with every loop open and every loop closed without
    delay, ``b`` (N, m, K), ``c`` (N, K, m), ``delays`` (N, K) in s, ``stable`` (N,) where the
    delayed closed loop is asymptotically stable (elsewhere every margin is NaN)."""
    n = a_open.shape[0]
    rows = [point_margins(a_open[p], a_closed[p], b[p], c[p], delays[p], j, max_factor) if stable[p] else None
            for p in range(n)]
    width = max([len(r["crossovers"]) for r in rows if r is not None], default=0)
    crossovers = np.full((n, width), np.nan)
    phase_margins = np.full((n, width), np.nan)
    gain = np.full((n, 2), np.nan)
    gain_w = np.full((n, 2), np.nan)
    peak = np.full(n, np.nan)
    has_loop = np.zeros(n, bool)
    for p, r in enumerate(rows):
        if r is None:
            continue
        k = len(r["crossovers"])
        crossovers[p, :k], phase_margins[p, :k] = r["crossovers"], r["phase_margins"]
        gain[p], gain_w[p], peak[p] = r["gain"], r["gain_w"], r["peak"]
        has_loop[p] = np.linalg.norm(b[p][:, j]) * np.linalg.norm(c[p][j]) > 0
    with np.errstate(divide="ignore"):
        alpha = 1.0 / peak
    return assemble(gain, gain_w, crossovers, phase_margins, alpha, stable.copy(), has_loop, np.zeros(n, bool),
                    stable.copy())
