"""The direct path of ``margins``, and the extended-precision polish of the modal one.

The direct path.  Where V is ill-conditioned (a nearly defective A_cl: the condition number
of a seen eigenvalue above ``margins.KAPPA_MODAL``) the modal T is not to be trusted, and the
same quantities come from the 2m x 2m problems of (A_cl, b, c) itself: the zeros of
T(s) + T(-s) - 1 and of T(s) - T(-s), the Hamiltonian of (A_cl, b, -c, 1/2) for the level
sets, with every root refined by Newton on L(jw) evaluated by linear solves with A0.

The polish.  The modal T is that of the data to ~eps kappa_i ||A_cl|| / |q_i| (the relative
error of a pole).  Where that estimate exceeds ``margins.REFINE_EST``, ``polish_crossings``
takes the crossovers and the two phase crossings that give the gain margins through Newton
on T from solves refined in extended precision (``_transfer_refined``), to ~1e-19
cond(jwI - A_cl).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehstab.stability.closed_loop.margins_roots import (LEVEL_ITERATIONS, LEVEL_RTOL, NEWTON_STEPS, Array, CArray,
                                                         compact, crossover_phase_margin, deduplicate,
                                                         near_axis_starts, zeros_proper, zeros_strict)
from vehstab.stability.eigensystem import batched_inverse

# The 2m x 2m problems of the direct path lose the symmetry of their spectra (s, -conj s) to
# round-off, which moves an imaginary eigenvalue off the axis by ~ eps kappa ||H||: a wider band.
CANDIDATE_RTOL_DIRECT = 1e-2
# The direct path evaluates L by solves whose round-off near a lightly damped pole of A0 can
# reach ~1e-10 of |L|^2: its roots are accepted at this looser level.
ROOT_RTOL_DIRECT = 1e-8
# The direct path's Newton on L(jw) settles anywhere on a crossing flattened by round-off.
DUPLICATE_RTOL_DIRECT = 1e-7
REFINE_STEPS = 1
REFINE_NEWTON = 2
# A first Newton step of the polish at most LINEAR_STEP w is taken with T extrapolated
# (``_refined_newton``): no second solve.
LINEAR_STEP = 1e-8
REFINE_RTOL = 1e-9


def _shifted(a: Array, w: Array) -> tuple[CArray, NDArray[np.bool_]]:
    """jw I - A at the frequencies w (P, K), (P, K, m, m), and where w is present (finite).

    An absent frequency (NaN: no crossing) gets the identity, not s = 0: an open loop's
    integrators (a heading, a depth) put poles there, and one singular matrix made the
    whole batch's solve fail (issue 27, a rudder gain on u)."""
    live = np.isfinite(w)
    m = a.shape[-1]
    mat = 1j * np.where(live, w, 0.0)[:, :, None, None] * np.eye(m) - a[:, None, :, :]
    return np.where(live[:, :, None, None], mat, np.eye(m)), live


def _inverse_or_nan(mat: CArray) -> CArray:
    """mat^-1 over the leading axes; NaN where mat is singular (a pole on the axis at a
    present frequency), so that the others keep their values."""
    flat = mat.reshape((-1,) + mat.shape[-2:])
    inv, ok = batched_inverse(flat)
    inv[~ok] = np.nan
    return inv.reshape(mat.shape)


def _transfer(a: Array, b: Array, c: Array, w: Array) -> tuple[CArray, CArray]:
    """T(jw) and dT/ds at s = jw, w (P, K) real (NaN allowed: NaN out)."""
    p, k = w.shape
    m = b.shape[1]
    mat, live = _shifted(a, w)
    inv = _inverse_or_nan(mat)
    rhs = np.broadcast_to(b[:, None, :, None], (p, k, m, 1)).astype(complex)
    x = inv @ rhs
    y = inv @ x
    t = np.einsum("pj,pkj->pk", c, x[..., 0])
    dt = -np.einsum("pj,pkj->pk", c, y[..., 0])
    return np.where(live, t, np.nan), np.where(live, dt, np.nan)


def _transfer_refined(a: Array, b: Array, c: Array, w: Array) -> tuple[CArray, CArray]:
    """As ``_transfer``, T refined by REFINE_STEPS steps of iterative refinement with the
    residual in extended precision (np.longdouble: 80-bit on x86; where it is only double,
    the refinement does nothing and T is a plain solve's): T to ~1e-19 cond(jwI - A).  One
    inverse serves every solve (its backward error is a solve's times cond, which the
    refinement removes).

    Only the present frequencies are computed: the columns of w are NaN-padded to the
    largest count of crossings in the batch (a rudder loop's three crossovers beside the
    others' one), and the padding's identity matrices cost as much in ``inv`` and in the
    extended-precision products (no BLAS for long doubles) as the real ones, about 2/3 of
    the polish at a REMUS gain schedule.  Each matrix is inverted and multiplied on its own,
    so the values are those of the padded computation (to the last bits of a sum's order)."""
    p, k = w.shape
    m = b.shape[1]
    t = np.full((p, k), np.nan + 0j)
    dt = np.full((p, k), np.nan + 0j)
    rows, cols = np.nonzero(np.isfinite(w))
    if not rows.size:
        return t, dt
    mat = 1j * w[rows, cols][:, None, None, None] * np.eye(m) - a[rows][:, None, :, :]    # (L, 1, m, m)
    inv = _inverse_or_nan(mat)
    rhs = np.broadcast_to(b[rows][:, None, :, None], mat.shape[:2] + (m, 1)).astype(complex)
    x = inv @ rhs
    wide = mat.astype(np.clongdouble)
    xl = x.astype(np.clongdouble)
    for _ in range(REFINE_STEPS):
        xl = xl + inv @ (rhs - wide @ xl).astype(complex)
    t[rows, cols] = np.einsum("pj,pkj->pk", c[rows].astype(np.longdouble), xl[..., 0]).astype(complex)[:, 0]
    dt[rows, cols] = -np.einsum("pj,pkj->pk", c[rows], (inv @ x)[..., 0])[:, 0]
    return t, dt


def _refined_newton(a: Array, b: Array, c: Array, w: Array, kind: str) -> tuple[Array, CArray, Array]:
    """Newton on Re T(jw) - 1/2 (kind 'gain') or Im T(jw) ('phase') from each finite w > 0, T
    from ``_transfer_refined``: the iterates, T there (at w = 0 too), and where they converged
    (to REFINE_RTOL of |T|).

    The modal roots are close to the refined ones (on a REMUS gain schedule the polish moves
    them by at most 6e-13 relative), so the first step is tiny: where it is at most LINEAR_STEP w, T at the new iterate is T + step dT/dw, exact to
    second order in the step (~LINEAR_STEP^2 times T's curvature (w / |jw - q|)^2 near a pole,
    far below REFINE_RTOL), and that iterate is the root to the same order.  One refined solve
    a crossing instead of three; the rest (a step above LINEAR_STEP w) iterate REFINE_NEWTON
    times, each with fresh solves, and are checked at the last."""
    x = w.copy()
    live = np.isfinite(x) & (x > 0)
    with np.errstate(all="ignore"):
        t, dt = _transfer_refined(a, b, c, x)
        f, df = (t.real - 0.5, -dt.imag) if kind == "gain" else (t.imag, dt.real)
        step = np.where(live, f / df, 0.0)
        linear = live & np.isfinite(step) & (np.abs(step) <= LINEAR_STEP * x)
        x = np.where(linear, x - step, x)
        t = np.where(linear, t - 1j * dt * step, t)              # dT/dw = j dT/ds
        rest = live & ~linear
        rows = np.flatnonzero(rest.any(axis=1))
        if rows.size:
            start = np.where(rest[rows], x[rows], np.nan)
            x_rest, t_rest = _newton_refined_steps(a[rows], b[rows], c[rows], start, kind)
            x[rows] = np.where(rest[rows], x_rest, x[rows])
            t[rows] = np.where(rest[rows], t_rest, t[rows])
    f = t.real - 0.5 if kind == "gain" else t.imag
    return x, t, live & (np.abs(f) <= REFINE_RTOL * np.abs(t))


def _newton_refined_steps(a: Array, b: Array, c: Array, w: Array, kind: str) -> tuple[Array, CArray]:
    """REFINE_NEWTON Newton steps of ``_refined_newton`` from w (NaN: none), with T refined
    afresh at each iterate and at the last."""
    x = w.copy()
    live = np.isfinite(x)
    for _ in range(REFINE_NEWTON):
        t, dt = _transfer_refined(a, b, c, x)
        f, df = (t.real - 0.5, -dt.imag) if kind == "gain" else (t.imag, dt.real)
        step = np.where(live, f / df, 0.0)
        x = np.where(np.isfinite(step) & (np.abs(step) < 1e-3 * x), x - step, x)
    t, _ = _transfer_refined(a, b, c, x)
    return x, t


def polish_crossings(a: Array, b: Array, c: Array, result: tuple, max_factor: float) -> tuple:
    """For points whose modal form is accurate only to ~eps kappa ||A|| / |q| (above
    REFINE_EST): Newton on T from refined solves (``_refined_newton``) at each gain crossover
    and at the two phase crossings that give the gain margins, then the phase margins and
    gain factors from that T.  A crossing that does not converge keeps its modal value."""
    w_c, pm_c, w_p, k_p, best = result
    x, t, good = _refined_newton(a, b, c, w_c, "gain")
    w_c, pm_c = deduplicate(np.where(good, x, w_c), np.where(good, crossover_phase_margin(t.imag), pm_c))
    with np.errstate(invalid="ignore"):
        lower = (k_p >= 1.0 / max_factor) & (k_p < 1.0)
        upper = (k_p > 1.0) & (k_p <= max_factor)
    cols = np.stack([np.argmax(np.where(lower, k_p, -np.inf), axis=1),
                     np.argmin(np.where(upper, k_p, np.inf), axis=1)], axis=1)
    has = np.stack([lower.any(axis=1), upper.any(axis=1)], axis=1)
    w2 = np.where(has, np.take_along_axis(w_p, cols, axis=1), np.nan)
    x, t, good = _refined_newton(a, b, c, w2, "phase")
    keep = has & (good | (w2 == 0))
    with np.errstate(divide="ignore", invalid="ignore"):
        k2 = 1.0 - 1.0 / t.real
    rows = np.arange(len(w_p))[:, None]
    w_p, k_p = w_p.copy(), k_p.copy()
    w_p[rows, cols] = np.where(keep, x, w_p[rows, cols])
    k_p[rows, cols] = np.where(keep, k2, k_p[rows, cols])
    w_p, k_p = deduplicate(w_p, k_p)
    return w_c, pm_c, w_p, k_p, best


def _newton_w(a0: Array, b: Array, c: Array, w: Array, kind: str) -> Array:
    """Newton on |L(jw)|^2 - 1 (kind 'gain') or Im L(jw) (kind 'phase') from each finite w,
    L by refined solves with the open loop A0; the roots w > 0 it converges to, NaN elsewhere.
    (L, not T: near a crossover with L ~ -1, T = L / (1 + L) is huge and its real part is
    lost in its round-off.)"""
    ok = np.isfinite(w)
    with np.errstate(all="ignore"):
        for _ in range(NEWTON_STEPS):
            el, dl = _transfer_refined(a0, b, c, w)
            dl = 1j * dl                                   # d/dw
            f, df = (np.abs(el) ** 2 - 1, 2 * (np.conj(el) * dl).real) if kind == "gain" else (el.imag, dl.imag)
            step = f / df
            w = np.where(ok & np.isfinite(step), w - step, w)
        el, _ = _transfer_refined(a0, b, c, w)
        f, size = (np.abs(el) ** 2 - 1, np.abs(el) ** 2 + 1) if kind == "gain" else (el.imag, np.abs(el))
    return np.where(ok & (np.abs(f) <= ROOT_RTOL_DIRECT * size) & (w > 0), w, np.nan)


def _level_matrix(a: Array, b: Array, c: Array, dg: float, gamma2: Array) -> Array:
    """The 2m x 2m matrix whose eigenvalues s solve G(s) G(-s) = gamma^2 for G = (A, b, c, dg):
    G(s) drives G(-s) = (-A, b, -c, dg) and the loop closes on w = gamma^2 u."""
    delta = (gamma2 - dg * dg)[:, None, None]
    bc = b[:, :, None] * c[:, None, :]
    top = np.concatenate([a + dg * bc / delta, -bc / delta], axis=2)
    bottom = np.concatenate([bc + dg * dg * bc / delta, -a - dg * bc / delta], axis=2)
    return np.concatenate([top, bottom], axis=1)


def direct_margins(a: Array, b: Array, c: Array, q: CArray) -> tuple[Array, Array, Array, Array, Array]:
    """As ``modal_margins``, from the 2m x 2m problems of (A_cl, b, c) and linear solves."""
    p, m = b.shape
    a0 = a + b[:, :, None] * c[:, None, :]
    scale = np.linalg.norm(a, axis=(1, 2))
    a2 = np.zeros((p, 2 * m, 2 * m))
    a2[:, :m, :m], a2[:, m:, m:] = a, -a
    b2 = np.concatenate([b, b], axis=1)

    # Gain crossovers: T(s) + T(-s) = 1, T(-s) = (-A, b, -c, 0).
    mu = zeros_proper(a2, b2, np.concatenate([c, -c], axis=1), np.full(p, -1.0))
    (starts,) = compact(near_axis_starts(mu, scale, axis="imag", rtol=CANDIDATE_RTOL_DIRECT))
    (w_c,) = deduplicate(_newton_w(a0, b, c, starts, "gain"), rtol=DUPLICATE_RTOL_DIRECT)
    el, _ = _transfer_refined(a0, b, c, w_c)
    pm = 180.0 + np.degrees(np.angle(el))
    pm_c = np.where(np.isfinite(w_c), np.where(pm > 180.0, pm - 360.0, pm), np.nan)

    # Phase crossings: w = 0 and the zeros of T(s) - T(-s) off the origin.
    mu = zeros_strict(a2, b2, np.concatenate([c, c], axis=1))
    (starts,) = compact(near_axis_starts(mu, scale, axis="imag", rtol=CANDIDATE_RTOL_DIRECT))
    w_p = _newton_w(a0, b, c, starts, "phase")
    w_p = np.where(w_p > 1e-8 * scale[:, None], w_p, np.nan)
    t0 = -np.sum(c * np.linalg.solve(a, b[:, :, None])[..., 0], axis=1)     # T(0), finite
    el, _ = _transfer_refined(a0, b, c, w_p)
    with np.errstate(invalid="ignore", divide="ignore"):
        k_p = np.concatenate([(1.0 - 1.0 / t0)[:, None], -1.0 / el.real], axis=1)
    w_p = np.concatenate([np.zeros((p, 1)), w_p], axis=1)
    w_p, k_p = deduplicate(w_p, np.where(np.isfinite(w_p), k_p, np.nan), rtol=DUPLICATE_RTOL_DIRECT)

    # Disk margin: Bruinsma-Steinbuch with the Hamiltonian of G = 1/2 - T = (A, b, -c, 1/2).
    def peak(w: Array) -> Array:
        t, _ = _transfer(a[active], b[active], c[active], w)
        return np.max(np.where(np.isfinite(w), np.abs(0.5 - t) ** 2, -np.inf), axis=1, initial=-np.inf)

    active = np.arange(p)
    best = np.maximum(peak(np.concatenate([np.zeros((p, 1)), np.abs(q.imag), np.abs(q)], axis=1)), 0.25)
    for _ in range(LEVEL_ITERATIONS):
        level = best[active] * (1 + LEVEL_RTOL)
        mu = np.linalg.eigvals(_level_matrix(a[active], b[active], -c[active], 0.5, level))
        (w,) = compact(near_axis_starts(mu, scale[active], axis="imag", rtol=CANDIDATE_RTOL_DIRECT))
        crossing = np.isfinite(w).any(axis=1)
        active, w = active[crossing], w[crossing]
        if not len(active):
            break
        edges = np.sort(np.where(np.isfinite(w), np.maximum(w, 0.0), np.inf), axis=1)
        edges = np.concatenate([np.zeros((len(active), 1)), edges], axis=1)
        mid = 0.5 * (edges[:, 1:] + edges[:, :-1])
        new = peak(np.where(np.isfinite(mid), mid, np.nan))
        grew = new > best[active] * (1 + 0.5 * LEVEL_RTOL)
        best[active] = np.maximum(best[active], new)
        active = active[grew]
        if not len(active):
            break
    return w_c, pm_c, w_p, k_p, best
