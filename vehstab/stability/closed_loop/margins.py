"""Exact, batched margins of a SISO loop given in state space, one loop broken at a time.

Conventions (negative feedback).  With every loop closed the state matrix is A_cl; the broken
loop's actuator has input column b and law row c (command u = -c x).  Opening that loop gives
A0 = A_cl + b c and the loop transfer function L(s) = c (sI - A0)^-1 b; scaling its gain by
k gives the closed loop A0 - k b c (k = 1 is A_cl).

Everything is computed from the closed loop's own transfer function

    T(s) = c (sI - A_cl)^-1 b = L / (1 + L),    S = 1 / (1 + L) = 1 - T,

which is stable wherever the margins mean anything, so it has no pole on the imaginary axis
(L may: an integrator of the open loop is T = 1).  On s = jw:

* |L| = 1  <=>  |T| = |1 - T|  <=>  Re T = 1/2 (gain crossovers), and there
  L = (1/2 + jy) / (1/2 - jy) with y = Im T, so arg L = 2 atan(2y);
* L real  <=>  T real (phase crossings; T = 1 is a pole of L), and there -1/L = 1 - 1/T
  is the gain factor k that puts an eigenvalue of A0 - k b c on the axis at jw;
* S - 1/2 = 1/2 - T, whose peak gives the balanced disk margin.

Two paths compute them.  The modal path (``margins_modal``) works on the partial fractions
of T from the closed loop's eigendecomposition, as m x m real eigenproblems in z = s^2; the
direct path (``margins_direct``) on the 2m x 2m problems of (A_cl, b, c) itself, where the
eigenbasis is too ill-conditioned for partial fractions; ``margins_roots`` has what both
share.

Accuracy: a crossing is a root of the modal T to ~1e-15, and the modal T is that of the
data to ~eps kappa_i ||A_cl|| / |q_i| (the relative error of a pole).  Where that estimate
exceeds REFINE_EST the crossovers and the two phase crossings that give the gain margins
are polished by Newton on T from solves refined in extended precision
(``margins_direct.polish_crossings``), which brings them to ~1e-19 cond(jwI - A_cl).  Against the exact L
of the float64 data (mpmath; tests/test_margins.py, tests/bench/bench_margins.py), |L| - 1
and Im L / |L| at the reported frequencies are ~1e-13 for ordinary loops and below 1e-9
for eigenbases of condition ~1e4.

Everything is batched over the leading axis; the only loops are over the distinct numbers
of seen modes, the relative degrees present, and the level-set iterations of the points
that still need one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehstab.stability.closed_loop.margins_direct import direct_margins, polish_crossings
from vehstab.stability.closed_loop.margins_modal import modal_margins
from vehstab.stability.closed_loop.margins_roots import EPS, Array, CArray, mv, vm
from vehstab.repeats import distinct_values, once_each, same_rows
from vehstab.stability.eigensystem import Eigensystem, eigensystem

# A_cl counts as unstable where its largest real part is >= -STABLE_RTOL ||A_cl||_F.
STABLE_RTOL = 1e-10
# No loop: every residue |t_i| <= LOOP_RTOL kappa_i ||b|| ||c|| (T is round-off).
LOOP_RTOL = 1e3 * EPS
# The modal path is used where every eigenvalue condition number is <= KAPPA_MODAL.
KAPPA_MODAL = 1e5
# The modal form is accurate to ~ eps kappa_i ||A_cl||_F / |q_i| (the relative error of a
# pole); above REFINE_EST, the crossings are polished by Newton on T from refined solves.
REFINE_EST = 1e-10


@dataclass
class LoopMargins:
    """Margins of one broken loop at each of N points (NaN where undefined).

    * ``gain_lower``, ``gain_upper`` (N,): the largest gain factor k in [1/max_factor, 1)
      and the smallest in (1, max_factor] that puts an eigenvalue of A0 - k b c on the
      imaginary axis; ``gain_frequencies`` (N, 2) their frequencies (rad/s).
    * ``crossovers`` (N, K): every gain-crossover frequency w > 0 (|L(jw)| = 1), ascending,
      NaN-padded; ``phase_margins`` (N, K): 180 + arg L(jw) in degrees, in (-180, 180].
    * ``phase_margin`` (N,): the crossover's phase margin that is smallest in magnitude (the
      smallest phase change, of either sign, that closes the loop on -1), with its sign.
    * ``delay_margin`` (N,): min over crossovers with positive phase margin of PM / w (s).
    * ``disk_alpha`` (N,): the balanced disk margin 1 / ||S - 1/2||_inf; ``disk_gain`` (N, 2)
      the gain interval it guarantees, [(1 - a/2)/(1 + a/2), (1 + a/2)/(1 - a/2)], upper
      inf for alpha >= 2 (the lower is then <= 0); ``disk_phase`` (N,) the phase
      +-2 atan(alpha/2) it guarantees (deg).  Seiler, Packard and Gahinet, "An Introduction
      to Disk Margins", IEEE Control Systems 40(5), 2020, skew sigma = 0.
    * ``stable`` (N,): A_cl is asymptotically stable (else every margin is NaN);
      ``has_loop`` (N,): b and c make a loop at all (T is not identically zero).
    * ``modal`` (N,): the point went through the modal path (else the direct one).
    * ``frequency_grid`` (N,): the margins were computed from L(jw) e^{-jwT} on a refined
      frequency grid (a delayed command, ``delay_margins``), not by this exact kernel.
    """

    gain_lower: Array
    gain_upper: Array
    gain_frequencies: Array
    crossovers: Array
    phase_margins: Array
    phase_margin: Array
    delay_margin: Array
    disk_alpha: Array
    disk_gain: Array
    disk_phase: Array
    stable: NDArray[np.bool_]
    has_loop: NDArray[np.bool_]
    modal: NDArray[np.bool_]
    frequency_grid: NDArray[np.bool_]


def _pairs_ok(q: CArray) -> NDArray[np.bool_]:
    """LAPACK's order: each conjugate pair adjacent, positive imaginary part first."""
    first, second = q.imag > 0, q.imag < 0
    ok = np.all(np.roll(first, 1, axis=1) == second, axis=1) & ~first[:, -1]
    ok &= np.all(np.where(second, np.roll(q, 1, axis=1) == np.conj(q), True), axis=1)
    return ok


def loop_margins(a_closed: Array, b: Array, c: Array, *, max_factor: float = 1e6,
                 eig: Eigensystem | None = None) -> LoopMargins:
    """Margins of the loop of input column ``b`` and law row ``c`` (u = -c x), the other loops
    closed, at each of N points: ``a_closed`` (N, m, m) with every loop closed, ``b``, ``c``
    (N, m).  See ``LoopMargins`` and the module's docstring.

    ``eig``: ``eigensystem(a_closed)`` if the caller has it.  Every loop of an autopilot
    is broken from the same closed loop, whose verdict and named modes read the same
    decomposition, which with V^-1 is about half of the kernel's time; LAPACK decomposes
    each matrix on its own, so the result is the same bit for bit."""
    a = np.asarray(a_closed, float)
    b = np.asarray(b, float)
    c = np.asarray(c, float)
    if a.ndim != 3 or a.shape[1] != a.shape[2] or b.shape != a.shape[:2] or c.shape != a.shape[:2]:
        raise ValueError(f"expected a_closed (N, m, m), b and c (N, m); got {a.shape}, {b.shape}, {c.shape}")
    if not max_factor > 1:
        raise ValueError("max_factor must exceed 1")
    n, m = b.shape
    stable = np.zeros(n, bool)
    has_loop = np.zeros(n, bool)
    modal = np.zeros(n, bool)
    results: list[tuple] = []

    finite = np.isfinite(a).all(axis=(1, 2)) & np.isfinite(b).all(axis=1) & np.isfinite(c).all(axis=1)
    idx = np.flatnonzero(finite)
    if m and len(idx):
        system = eigensystem(a[idx]) if eig is None else eig.take(idx)
        scale = np.linalg.norm(a[idx], axis=(1, 2))
        with np.errstate(invalid="ignore"):
            stable[idx] = system.values.real.max(axis=1) < -STABLE_RTOL * scale
        keep = stable[idx]
        idx, system, scale = idx[keep], system.take(np.flatnonzero(keep)), scale[keep]
        q, vecs, invertible = system.values, system.right, system.regular
        left, kappa = system.conditioned                   # a singular V: zero rows (the direct path)
        t = vm(c[idx].astype(complex), vecs) * mv(left, b[idx].astype(complex))
        loop_scale = np.linalg.norm(b[idx], axis=1) * np.linalg.norm(c[idx], axis=1)
        loop = loop_scale > 0
        loop &= ~(invertible & np.all(np.abs(t) <= LOOP_RTOL * kappa * loop_scale[:, None], axis=1))
        has_loop[idx] = loop
        idx, q, t, kappa, loop_scale, scale = idx[loop], q[loop], t[loop], kappa[loop], loop_scale[loop], scale[loop]
        seen = np.abs(t) > LOOP_RTOL * kappa * loop_scale[:, None]
        use_modal = (np.where(seen, kappa, 0).max(axis=1, initial=0) <= KAPPA_MODAL) & _pairs_ok(q) & invertible[loop]
        # The modal path, by the number of modes the loop sees (the size of its problems).
        seen = _pairs_together(q, seen)
        count = seen.sum(axis=1)
        estimate = EPS * scale * np.where(seen, kappa / np.abs(q), 0).max(axis=1)
        for k in distinct_values(count[use_modal]):
            sel = use_modal & (count == k)
            qm, tm = _seen_modes(q[sel], t[sel], seen[sel])
            result = _modal_once(qm, tm)
            rough = estimate[sel] > REFINE_EST
            if rough.any():
                pts = idx[sel][rough]
                rough_result = tuple(x[rough] for x in result)
                for members, states in _coupled_states(a[pts], b[pts], c[pts]):
                    sub = np.ix_(pts[members], states)
                    part = _polish_once(a[np.ix_(pts[members], states, states)], b[sub], c[sub],
                                        tuple(x[members] for x in rough_result), max_factor)
                    results.append((pts[members], part))
                result = tuple(x[~rough] for x in result)
                sel = sel.copy()
                sel[np.flatnonzero(sel)[rough]] = False
            results.append((idx[sel], result))
        if (~use_modal).any():
            sel = idx[~use_modal]
            results.append((sel, direct_margins(a[sel], b[sel], c[sel], q[~use_modal])))
        modal[idx[use_modal]] = True
    return _assemble(n, results, max_factor, stable, has_loop, modal)


def _modal_once(q: CArray, t: CArray) -> tuple[Array, ...]:
    """``modal_margins`` once for each distinct (q, t): a loop's margins are a function of
    its poles and residues alone, and in a gain schedule most repeat (a heading gain leaves
    the depth loop as it was; ``repeats.once_each``)."""
    return once_each(modal_margins, q, t)


def _polish_once(a: Array, b: Array, c: Array, result: tuple[Array, ...], max_factor: float) -> tuple[Array, ...]:
    """``polish_crossings`` once for each distinct loop and crossings to polish (the depth
    loop of a heading-gain schedule, rough at every gain: 41 distinct of a 4,096-point
    block)."""
    return once_each(lambda a, b, c, *found: polish_crossings(a, b, c, found, max_factor), a, b, c, *result)


def _coupled_states(a: Array, b: Array, c: Array) -> list[tuple[NDArray[np.intp], NDArray[np.intp]]]:
    """The points grouped by the states that carry the loop: those on a path from its input
    (b) to its output (c) through the non-zero entries of A.  T(s) = c (sI - A)^-1 b =
    sum_k c A^k b / s^(k+1) is the same function of the subsystem on these states, exactly
    (a path that leaves them never returns to c), and a smaller one to solve: a rudder
    loop at a straight cruise is the lateral plane, 6 of the autopilot's 12 states, and its
    refined solves (inverse, extended-precision products) cost about a quarter.  One
    (members, states) pair per distinct set, grouped as ``eigensystem`` groups its
    patterns; all the states where none is found (no path: T is round-off)."""
    n, m = a.shape[0], a.shape[-1]
    nonzero = np.concatenate([(a != 0).reshape(n, m * m), b != 0, c != 0], axis=1)
    carried = np.zeros((n, m), bool)
    for members in same_rows(np.packbits(nonzero, axis=1)):          # the paths, once a pattern
        carried[members] = _carried(nonzero[members[0]], m)
    return [(members, np.flatnonzero(carried[members[0]]))
            for members in same_rows(np.packbits(carried, axis=1))]


def _carried(nonzero: NDArray[np.bool_], m: int) -> NDArray[np.bool_]:
    """The states on a path from b to c through A, from the flat pattern [A != 0, b != 0,
    c != 0] of one loop; every state where there is none."""
    pattern = nonzero[:m * m].reshape(m, m)
    forward, backward = nonzero[m * m:m * m + m], nonzero[m * m + m:]
    for _ in range(m):
        wider = forward | pattern[:, forward].any(axis=1)
        deeper = backward | pattern[backward].any(axis=0)
        if np.array_equal(wider, forward) and np.array_equal(deeper, backward):
            break
        forward, backward = wider, deeper
    carried = forward & backward
    return carried if carried.any() else np.ones(m, bool)


def _pairs_together(q: CArray, seen: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """``seen`` with each conjugate pair's members both seen if either is."""
    return seen | np.roll(seen, 1, axis=1) & (q.imag < 0) | np.roll(seen, -1, axis=1) & (q.imag > 0)


def _seen_modes(q: CArray, t: CArray, seen: NDArray[np.bool_]) -> tuple[CArray, CArray]:
    """The modes the loop sees (a residue above round-off; ``_pairs_together``), in LAPACK's
    order (so each conjugate pair stays adjacent), at points that see as many.  The others
    are dropped: their share of T is round-off.  An autopilot's loop at a steady cruise sees
    only its plane (a rudder loop, the lateral states), so this about halves m for every
    m x m problem that follows."""
    order = np.argsort(~seen, axis=1, kind="stable")[:, :max(int(seen[0].sum()), 1)]
    return np.take_along_axis(q, order, axis=1), np.where(np.take_along_axis(seen, order, axis=1),
                                                          np.take_along_axis(t, order, axis=1), 0.0)


def _assemble(n: int, results: list[tuple], max_factor: float, stable, has_loop, modal) -> LoopMargins:
    width = max([r[1][0].shape[1] for r in results], default=0)
    crossovers = np.full((n, width), np.nan)
    phase_margins = np.full((n, width), np.nan)
    gain = np.full((n, 2), np.nan)
    gain_w = np.full((n, 2), np.nan)
    peak = np.full(n, np.nan)
    for idx, (w_c, pm_c, w_p, factor, best) in results:
        k = w_c.shape[1]
        crossovers[idx, :k] = w_c
        phase_margins[idx, :k] = pm_c
        factor = np.where(np.isfinite(w_p), factor, np.nan)
        lower = np.isfinite(factor) & (factor >= 1.0 / max_factor) & (factor < 1.0)
        upper = np.isfinite(factor) & (factor > 1.0) & (factor <= max_factor)
        for col, mask, pick in ((0, lower, np.argmax), (1, upper, np.argmin)):
            f = np.where(mask, factor, -np.inf if pick is np.argmax else np.inf)
            j = pick(f, axis=1)
            rows = np.arange(len(idx))
            found = mask.any(axis=1)
            gain[idx, col] = np.where(found, factor[rows, j], np.nan)
            gain_w[idx, col] = np.where(found, w_p[rows, j], np.nan)
        peak[idx] = best
    with np.errstate(divide="ignore"):
        alpha = 1.0 / np.sqrt(peak)
    return assemble(gain, gain_w, crossovers, phase_margins, alpha, stable, has_loop, modal, np.zeros(n, bool))


def assemble(gain: Array, gain_w: Array, crossovers: Array, phase_margins: Array, alpha: Array,
             stable: NDArray[np.bool_], has_loop: NDArray[np.bool_], modal: NDArray[np.bool_],
             grid: NDArray[np.bool_]) -> LoopMargins:
    """``LoopMargins`` from each point's gain margins ``gain`` (N, 2) at ``gain_w``, its
    crossovers (N, K) with their phase margins, and its disk margin ``alpha`` (N,): the phase
    margin (smallest in magnitude), the delay margin (min PM / w over the positive ones) and
    the disk's gain interval and phase (the class docstring), for the exact kernel and the
    delayed loops' frequency grid alike."""
    n, width = len(alpha), crossovers.shape[1]
    with np.errstate(invalid="ignore", divide="ignore"):
        smallest = np.argmin(np.where(np.isfinite(phase_margins), np.abs(phase_margins), np.inf), axis=1) \
            if width else np.zeros(n, int)
        phase_margin = phase_margins[np.arange(n), smallest] if width else np.full(n, np.nan)
        delays = np.where(phase_margins > 0, np.radians(phase_margins) / crossovers, np.inf)
        delay = delays.min(axis=1, initial=np.inf)
        delay = np.where(np.isfinite(delay), delay, np.nan)
        half = alpha / 2
        disk_gain = np.stack([(1 - half) / (1 + half), np.where(alpha < 2, (1 + half) / (1 - half), np.inf)], axis=1)
        disk_gain[~np.isfinite(alpha)] = np.nan
        disk_phase = np.degrees(2 * np.arctan(half))
    return LoopMargins(gain[:, 0], gain[:, 1], gain_w, crossovers, phase_margins, phase_margin, delay, alpha,
                       disk_gain, disk_phase, stable, has_loop, modal, grid)
