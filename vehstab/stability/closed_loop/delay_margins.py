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
is then refined on solves with A_open (``responses``: every point's brackets at once, each
point's as if alone).  Each sign change of
log|L| (crossovers) and of Im L / |L| (phase crossings) is refined by the Illinois variant of
regula falsi to BRACKET_RTOL; the disk margin's peak of |1/(1 + L) - 1/2| by nested grids
about the grid's largest local maxima (``_grid_max``).  At w = 0 every e^{-sT} is 1, so the gain factor
there is the delay-free one, 1 - 1/T(0) with T(0) = c (-A_cl)^-1 b.

What the grid cannot see: a crossing narrower than the grid's spacing (two sign changes between
neighbours), and crossings above GRID_HIGH times the fastest pole, where |L| is small and their
gain factors large.  The result marks every such point as ``frequency_grid``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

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
    ``delays`` (K,) in s."""
    w = np.asarray(w, float)
    return responses(a_open[None], b[None], c[None], delays[None], j, np.zeros(len(w), np.intp), w)


def responses(a_open: Array, b: Array, c: Array, delays: Array, j: int, owner: NDArray[np.intp],
              w: Array) -> CArray:
    """L_j(jw_i) at the point owner_i of N (``loop_response``'s arrays with a leading axis N)
    for each i: one stacked solve for every (point, frequency) pair, each matrix on its own."""
    m = a_open.shape[-1]
    s = 1j * np.asarray(w, float)
    shifted = s[:, None, None] * np.eye(m) - a_open[owner]
    with np.errstate(all="ignore"):
        x = np.linalg.solve(shifted, b[owner].astype(complex))
        return _broken(np.einsum("lkm,lmj->lkj", c[owner], x) * np.exp(-s[:, None] * delays[owner])[:, None, :], j)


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


def _illinois(fn, lo: Array, hi: Array, f_lo: Array, f_hi: Array,
              owner: NDArray[np.intp] | None = None) -> Array:
    """Roots of fn in the brackets [lo, hi] (batched; fn maps the brackets ``live`` and their
    frequencies to values).  The brackets of one point (``owner``; None: all one point) are
    refined together until every one of them is within BRACKET_RTOL, as if that point were
    alone: its roots do not depend on the other points of the batch."""
    lo, hi, f_lo, f_hi = lo.copy(), hi.copy(), f_lo.copy(), f_hi.copy()
    owner = np.zeros(len(lo), np.intp) if owner is None else owner
    side = np.zeros(len(lo), int)
    live = np.arange(len(lo))
    for _ in range(BRACKET_STEPS):
        if not live.size:
            break
        l, h, fl, fh = lo[live], hi[live], f_lo[live], f_hi[live]
        x = (l * fh - h * fl) / (fh - fl)
        x = np.where(np.isfinite(x) & (x > l) & (x < h), x, 0.5 * (l + h))
        fx = fn(live, x)
        left = np.sign(fx) == np.sign(fl)
        lo[live], f_lo[live] = np.where(left, x, l), np.where(left, fx, fl)
        hi[live], f_hi[live] = np.where(left, h, x), np.where(left, fh, fx)
        f_hi[live] = np.where(left & (side[live] == 1), 0.5 * f_hi[live], f_hi[live])   # Illinois: halve the stale end
        f_lo[live] = np.where(~left & (side[live] == -1), 0.5 * f_lo[live], f_lo[live])
        side[live] = np.where(left, 1, -1)
        open_ = hi[live] - lo[live] > BRACKET_RTOL * hi[live]
        live = live[np.isin(owner[live], owner[live][open_])]
    return np.where(np.abs(f_lo) <= np.abs(f_hi), lo, hi)


def _grid_max(fn, lo: Array, hi: Array) -> Array:
    """The maxima of fn on [lo, hi] (batched): PEAK_ROUNDS rounds of a PEAK_GRID-point grid in
    log w, each on the two cells beside the previous round's best, all brackets in one call
    of fn a round (fn maps a (brackets, PEAK_GRID) array of frequencies to values).  The
    interval shrinks by (PEAK_GRID - 1) / 2 a round (4e-8 of its width
    after 8), so the peak's value is exact to second order in that, ~1e-15 relative; a
    golden-section search to the same width took 40 calls of fn on 4 frequencies each."""
    a, b = np.log(lo), np.log(hi)
    best = np.full(len(a), -np.inf)
    steps = np.linspace(0.0, 1.0, PEAK_GRID)
    for _ in range(PEAK_ROUNDS):
        x = a[:, None] + (b - a)[:, None] * steps[None, :]
        f = fn(np.exp(x))
        f = np.where(np.isfinite(f), f, -np.inf)
        k = np.argmax(f, axis=1)
        rows = np.arange(len(a))
        best = np.maximum(best, f[rows, k])
        a, b = x[rows, np.maximum(k - 1, 0)], x[rows, np.minimum(k + 1, PEAK_GRID - 1)]
    return best


@dataclass
class _Scan:
    """What the grid of each point gives: its brackets (the point of each, its ends and the
    function's values there) of the gain crossovers (``gain``) and the phase crossings
    (``phase``), the cells about its largest local maxima of the disk margin's function
    (``peaks``: point, lower and upper frequency), the grid's two ends (``ends``: point,
    frequency) and T(0) of each point."""

    gain: list = field(default_factory=list)
    phase: list = field(default_factory=list)
    peaks: list = field(default_factory=list)
    ends: list = field(default_factory=list)
    t0: dict = field(default_factory=dict)

    def add(self, p: int, w: Array, el: CArray, t0: complex) -> None:
        f = np.log(np.abs(el))
        i = _brackets(f)
        self.gain.append((np.full(i.size, p), w[i], w[i + 1], f[i], f[i + 1]))
        g = el.imag / np.abs(el)
        i = _brackets(g)
        self.phase.append((np.full(i.size, p), w[i], w[i + 1], g[i], g[i + 1]))
        h = np.abs(1.0 / (1.0 + el) - 0.5)
        inner = np.flatnonzero((h[1:-1] >= h[:-2]) & (h[1:-1] >= h[2:])) + 1
        top = inner[np.argsort(-h[inner])[:PEAKS]]
        self.peaks.append((np.full(top.size, p), w[top - 1], w[top + 1]))
        self.ends.append((np.full(2, p), w[[0, -1]]))
        self.t0[p] = t0


def _stacked(parts: list, width: int) -> list[Array]:
    return [np.concatenate([part[k] for part in parts]) if parts else np.zeros(0) for k in range(width)]


def delayed_loop_margins(a_open: Array, a_closed: Array, b: Array, c: Array, delays: Array, j: int,
                         stable: NDArray[np.bool_], *, max_factor: float = 1e6) -> LoopMargins:
    """``LoopMargins`` of loop j at N points, on the frequency grid (module docstring):
    ``a_open``, ``a_closed`` (N, m, m) with every loop open and every loop closed without
    delay, ``b`` (N, m, K), ``c`` (N, K, m), ``delays`` (N, K) in s, ``stable`` (N,) where the
    delayed closed loop is asymptotically stable (elsewhere every margin is NaN).

    Each point's grid and its brackets are its own; the refinements of every point's
    brackets run together (one stacked solve a step for all of them), each point's as if
    alone."""
    n = a_open.shape[0]

    def response(owner: NDArray[np.intp], w: Array) -> CArray:
        return responses(a_open, b, c, delays, j, owner, w)

    scan = _Scan()
    for p in np.flatnonzero(stable).tolist():
        poles = np.concatenate([np.linalg.eigvals(a_open[p]), np.linalg.eigvals(a_closed[p])])
        w = frequency_grid(poles, delays[p])
        modal = scan_response(a_closed[p], b[p], c[p], delays[p], j)
        el = modal(w) if modal is not None else response(np.full(len(w), p), w)
        with np.errstate(divide="ignore", invalid="ignore"):
            t0 = -c[p][j] @ np.linalg.solve(a_closed[p], b[p][:, j])
        scan.add(p, w, el, t0)

    # gain crossovers: log|L| = 0, and the phase margin there
    own_c, lo, hi, f_lo, f_hi = _stacked(scan.gain, 5)
    own_c = own_c.astype(np.intp)
    w_c = _illinois(lambda live, x: np.log(np.abs(response(own_c[live], x))), lo, hi, f_lo, f_hi, own_c)
    pm = 180.0 + np.degrees(np.angle(response(own_c, w_c)))
    pm = np.where(pm > 180.0, pm - 360.0, pm)
    # phase crossings: Im L / |L| = 0, the gain factor -1 / Re L there; and w = 0
    own_p, lo, hi, g_lo, g_hi = _stacked(scan.phase, 5)
    own_p = own_p.astype(np.intp)
    w_p = _illinois(lambda live, x: (lambda v: v.imag / np.abs(v))(response(own_p[live], x)), lo, hi, g_lo, g_hi,
                    own_p)
    with np.errstate(divide="ignore", invalid="ignore"):
        k_p = -1.0 / response(own_p, w_p).real

    # disk margin: the peak of |S - 1/2|, S = 1 / (1 + L): at w = 0, S = 1 - T(0); at infinity
    # L -> 0 and S = 1; the grid's ends and its local maxima from solves (the grid itself may
    # be the modal scan's)
    def level(owner: NDArray[np.intp], x: Array) -> Array:
        return np.abs(1.0 / (1.0 + response(owner, x)) - 0.5)

    own_e, w_e = _stacked(scan.ends, 2)
    ends = level(own_e.astype(np.intp), w_e)
    own_k, lo, hi = _stacked(scan.peaks, 3)
    own_k = own_k.astype(np.intp)
    tops = _grid_max(lambda x: level(np.repeat(own_k, x.shape[1]), x.ravel()).reshape(x.shape), lo, hi) \
        if own_k.size else np.zeros(0)

    crossovers, phase_margins = _per_point(n, own_c, w_c, pm)
    gain = np.full((n, 2), np.nan)
    gain_w = np.full((n, 2), np.nan)
    peak = np.full(n, np.nan)
    has_loop = np.zeros(n, bool)
    for p, t0 in scan.t0.items():
        with np.errstate(divide="ignore", invalid="ignore"):
            k0 = 1.0 - 1.0 / t0
        mine = own_p == p
        gain[p], gain_w[p] = _gain_pair(np.concatenate([[k0], k_p[mine]]), np.concatenate([[0.0], w_p[mine]]),
                                        max_factor)
        value = max(float(np.nanmax(ends[own_e == p], initial=0.5)), 0.5, abs(0.5 - t0) if np.isfinite(t0) else 0.5)
        if (own_k == p).any():
            value = max(value, float(np.max(tops[own_k == p])))
        peak[p] = value
        has_loop[p] = np.linalg.norm(b[p][:, j]) * np.linalg.norm(c[p][j]) > 0
    with np.errstate(divide="ignore"):
        alpha = 1.0 / peak
    return assemble(gain, gain_w, crossovers, phase_margins, alpha, stable.copy(), has_loop, np.zeros(n, bool),
                    stable.copy())


def _gain_pair(factors: Array, at: Array, max_factor: float) -> tuple[list[float], list[float]]:
    """The gain margins (the largest factor in [1/max_factor, 1), the smallest in
    (1, max_factor]; NaN where none) and their frequencies, of one point's phase crossings."""
    gain, gain_w = [np.nan, np.nan], [np.nan, np.nan]
    lower = np.isfinite(factors) & (factors >= 1.0 / max_factor) & (factors < 1.0)
    upper = np.isfinite(factors) & (factors > 1.0) & (factors <= max_factor)
    if lower.any():
        q = np.flatnonzero(lower)[np.argmax(factors[lower])]
        gain[0], gain_w[0] = factors[q], at[q]
    if upper.any():
        q = np.flatnonzero(upper)[np.argmin(factors[upper])]
        gain[1], gain_w[1] = factors[q], at[q]
    return gain, gain_w


def _per_point(n: int, owner: NDArray[np.intp], w: Array, value: Array) -> tuple[Array, Array]:
    """(n, K) arrays of each point's ``w`` and ``value`` in their order, NaN-padded."""
    counts = np.bincount(owner, minlength=n)
    width = int(counts.max(initial=0))
    out_w, out_v = np.full((n, width), np.nan), np.full((n, width), np.nan)
    order = np.argsort(owner, kind="stable")
    column = np.arange(len(owner)) - np.repeat(np.cumsum(counts) - counts, counts)
    out_w[owner[order], column] = w[order]
    out_v[owner[order], column] = value[order]
    return out_w, out_v
