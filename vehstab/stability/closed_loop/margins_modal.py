"""The modal path of ``margins``: the margins from the partial fractions of T.

With A_cl = V diag(q) V^-1 (the closed loop's one ``eigensystem``), T(s) = sum t_i/(s - q_i)
with t_i = (c V)_i (V^-1 b)_i, and with z = s^2 = -w^2 and zeta_i = q_i^2 (never on the
negative real axis, since Re q_i < 0):

    Re T(jw)       = sum t_i q_i / (z - zeta_i)                        (= R(z))
    Im T(jw) / w   = sum t_i / (z - zeta_i)                            (= J(z))
    |1/2 - T(jw)|^2 = 1/4 + sum q_i t_i (2 T(-q_i) - 1) / (z - zeta_i)  (= D(z)),

the even and odd parts of T in partial fractions (T(-q_i) is the residue factor of T(s)T(-s)).
Each is d + sum w_i / (z - zeta_i), a real rational function of z with a real m x m
realisation (Z, b_z, c_z, d) in which every conjugate pair of poles is a 2 x 2 block.  Its
roots are the eigenvalues of Z - b_z c_z / d, or for J (d = 0) the zeros of a strictly
proper SISO system (``margins_roots.zeros_strict``: relative degree, the basis of
ker [c; cA; ...; cA^(r-1)] and the zero dynamics).  So the gain crossovers, the phase
crossings and each level set of |S - 1/2| are the real non-positive eigenvalues of an m x m
real matrix, not of a 2m x 2m Hamiltonian: half the size, an eighth of the flops.  Every
candidate (real, or a near-real pair, which is split into its two real neighbours) is then
refined by Newton's method on the scalar function in z (``_newton_z``) and kept only if it
converges to a root; the roots are therefore exact roots of the modal T to round-off.
``margins.loop_margins`` first drops the modes whose residue is round-off (states the loop
cannot see: at a steady cruise a rudder loop does not see the vertical plane), which shrinks
every m x m problem to the modes that matter.

The disk margin is the Bruinsma-Steinbuch level-set iteration on D(z): a lower bound (D at
w = 0 and at infinity, and the local maxima polished by Newton in log w from the best
points of a coarse log grid and the poles' frequencies), then the level set of
D = bound (1 + LEVEL_RTOL) (m x m, as above): no crossing certifies the bound; otherwise
the maxima polished from the geometric means of consecutive crossings raise the bound and
the test repeats.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehstab.stability.closed_loop.margins_roots import (EPS, LEVEL_ITERATIONS, LEVEL_RTOL, NEWTON_STEPS, Array,
                                                         CArray, compact, crossover_phase_margin, deduplicate,
                                                         near_axis_starts, zeros_strict)

# A Newton iterate is a root where |f| <= ROOT_RTOL times the sum of the magnitudes of f's terms.
ROOT_RTOL = 1e-11
# Steps of the disk margin's polish (each start stops at POLISH_DONE).  With 8 a start on a
# servo's roll resonance could stop short of the peak by ~1e-10 in D, which the level set's
# own polish used to make up; it polishes only above the level now, and 10 reach the peak.
POLISH_STEPS = 10
POLISH_STRIDE = 0.5           # the largest step of the polish in log w
POLISH_DONE = 1e-9            # a concave Newton step this small in log w ends that start's polish
POLISH_STARTS = 3             # polished starts for the disk margin's first lower bound
COARSE_GRID = 12              # log-spaced frequencies for it, from min|q|/10 to 10 max|q|, and every |q|


@dataclass
class _Modal:
    """Partial fractions of T at P points: poles q, residues t (conjugate-symmetric), zeta = q^2,
    the real realisation (Z, b_z) shared by every function of z, the masks of each conjugate
    pair's first and second member and of the real poles, and the half form (one column per
    real pole or pair, ``zeta_half``, in which a function of z is Re sum w / (z - zeta))."""

    q: CArray
    t: CArray
    zeta: CArray
    z_matrix: Array
    b_z: Array
    first: NDArray[np.bool_]
    second: NDArray[np.bool_]
    real: NDArray[np.bool_]
    scale: Array                  # max |zeta|
    order: NDArray[np.intp]       # columns of the half form
    factor: Array                 # 2 for a pair, 1 for a real pole, 0 for padding
    zeta_half: CArray

    def symmetric(self, w: CArray) -> CArray:
        """w with each pair's second member replaced by the conjugate of its first."""
        shifted = np.roll(np.conj(w), 1, axis=1)
        w = np.where(self.second, shifted, w)
        return np.where(self.real, w.real + 0j, w)

    def c_z(self, w: CArray) -> Array:
        """The output row of the real realisation of sum w_i / (z - zeta_i)."""
        shifted = np.roll(w, 1, axis=1)
        return np.where(self.real, w.real, np.where(self.first, 2 * w.real, 2 * shifted.imag))

    def half(self, w: CArray) -> CArray:
        """Weights of the half form: Re sum half(w) / (z - zeta_half) = sum w / (z - zeta)."""
        return np.take_along_axis(w, self.order, axis=1) * self.factor

    def sub(self, idx: NDArray[np.intp]) -> "_Modal":
        return _Modal(*(getattr(self, f)[idx] for f in self.__dataclass_fields__))


# Padding pole of the half form: off the real axis, so z - zeta never vanishes (its weight is 0).
_PAD = 1.0 + 1.0j


def _modal_form(q: CArray, t: CArray) -> _Modal:
    zeta = q * q
    first, second, real = q.imag > 0, q.imag < 0, q.imag == 0
    p, m = q.shape
    z = np.zeros((p, m, m))
    idx = np.arange(m)
    z[:, idx, idx] = zeta.real
    pf, jf = np.nonzero(first)
    z[pf, jf, jf + 1] = zeta.imag[pf, jf]
    z[pf, jf + 1, jf] = -zeta.imag[pf, jf]
    kept = ~second
    order = np.argsort(~kept, axis=1, kind="stable")
    width = int(kept.sum(axis=1).max(initial=0))
    order = order[:, :width]
    factor = np.take_along_axis(np.where(first, 2.0, 1.0) * kept, order, axis=1)
    zeta_half = np.where(factor > 0, np.take_along_axis(zeta, order, axis=1), _PAD)
    modal = _Modal(q, t, zeta, z, kept.astype(float), first, second, real, np.max(np.abs(zeta), axis=1),
                   order, factor, zeta_half)
    modal.t = modal.symmetric(t)
    return modal


def _rational(z: Array, zeta: CArray, w: CArray, d: Array, order: int = 1,
              size: bool = False) -> tuple[list[Array], Array | None]:
    """f = d + Re sum_i w_i / (z - zeta_i) at F real z (F,), with zeta, w (F, h) and d (F,)
    (a half form), its derivatives up to ``order`` and, if asked, the sum of the magnitudes
    of its terms (the scale of its round-off).  The sums over the h terms are h - 1 vector
    adds of their real parts, in order (``_real_sum``)."""
    inv = _reciprocal(z[:, None] - zeta)
    power = inv * w
    out = [d + _real_sum(power)]
    scale = np.abs(d) + np.abs(power).sum(axis=1) if size else None
    factor = 1.0
    for k in range(1, order + 1):
        power *= inv
        factor *= -k
        out.append(factor * _real_sum(power))
    return out, scale


def _reciprocal(diff: CArray) -> CArray:
    """1/diff as conj(diff) times 1/|diff|^2.  Every diff here is z - zeta with zeta off the
    non-positive axis, never 0 nor near the square root of the smallest double; numpy's
    complex division guards against an overflow these magnitudes cannot reach, at about ten
    times the cost of a product."""
    return np.conj(diff) * (1.0 / (diff.real * diff.real + diff.imag * diff.imag))


def _real_sum(x: CArray) -> Array:
    """The sum over the last axis of the real parts of x (..., h), as h - 1 vector adds (numpy's
    reduction over a short last axis costs several times the adds)."""
    re = x.real
    if not re.shape[-1]:
        return np.zeros(re.shape[:-1])
    out = re[..., 0].copy()
    for j in range(1, re.shape[-1]):
        out += re[..., j]
    return out


def _flat(z: Array, d: Array | float) -> tuple[NDArray[np.intp], NDArray[np.intp], Array, Array]:
    """The finite entries of z (P, K): their rows, columns and values, and d per entry."""
    rows, cols = np.nonzero(np.isfinite(z))
    d = np.broadcast_to(np.asarray(d, float), (z.shape[0],))[rows]
    return rows, cols, z[rows, cols], d


def _newton_z(z: Array, zeta: CArray, w: CArray, d: Array | float) -> Array:
    """Newton's method on f(z) = d + Re sum w_i / (z - zeta_i) (half form, per row of z) from
    each finite z; the roots z <= 0 it converges to (|f| within ROOT_RTOL of its terms), NaN
    elsewhere.  An iterate whose step falls to round-off stops early."""
    rows, cols, x, dd = _flat(z, d)
    live = np.arange(len(x))
    with np.errstate(all="ignore"):
        for _ in range(NEWTON_STEPS):
            if not len(live):
                break
            r = rows[live]
            (f, df), _ = _rational(x[live], zeta[r], w[r], dd[live])
            step = f / df
            good = np.isfinite(step)
            x[live[good]] -= step[good]
            live = live[good & (np.abs(step) > 4 * EPS * np.abs(x[live]))]
        (f,), size = _rational(x, zeta[rows], w[rows], dd, order=0, size=True)
    out = np.full(z.shape, np.nan)
    root = (np.abs(f) <= ROOT_RTOL * size) & (x <= 0)
    out[rows[root], cols[root]] = x[root]
    return out


def _real_roots_modal(modal: _Modal, mu: CArray, w: CArray, d: Array | float) -> Array:
    """The refined non-positive real roots z of d + sum w / (z - zeta) (w in full form) from
    eigenvalues mu, deduplicated, (P, K) NaN-padded."""
    (starts,) = compact(near_axis_starts(mu, modal.scale, axis="real"))
    roots = _newton_z(starts, modal.zeta_half, modal.half(w), d)
    (roots,) = deduplicate(roots)
    return roots


def _polish_max(w: Array, modal: _Modal, v: CArray) -> Array:
    """From each finite w > 0 (rad/s), Newton steps on dD/dx = 0 in x = log w, D = 1/4 +
    Re sum v / (z - zeta_half) at z = -w^2 (half form, per row of w), a step of POLISH_STRIDE
    uphill where D is not concave in x; the largest D met, per row (-inf for a row with no
    start).  log w, not z: the structure of D is spread over decades of w."""
    rows, _, x, dd = _flat(np.where(w > 0, w, np.nan), 0.25)
    x = np.log(x)
    best = np.full(len(x), -np.inf)
    live = np.arange(len(x))                      # the starts still moving
    with np.errstate(all="ignore"):
        for step in range(POLISH_STEPS + 1):
            zeta = modal.zeta_half[rows[live]]
            z = -np.exp(2 * x[live])
            (f, d1, d2), _ = _rational(z, zeta, v[rows[live]], dd[live], order=2)
            best[live] = np.maximum(best[live], np.where(np.isfinite(f), f, -np.inf))
            if step == POLISH_STEPS:
                break
            g1 = 2 * z * d1                                # dD/dx
            g2 = 4 * z * z * d2 + 4 * z * d1               # d2D/dx2
            newton = -g1 / g2
            # No step wider than the nearest pole's structure: |z - zeta| / |z| ~ 2 |jw - q| / w,
            # the width in x of a resonance of q (a lightly damped roll mode's is ~1e-3; a
            # stride of POLISH_STRIDE stepped over its peak).
            near = np.min((z[:, None] - zeta.real) ** 2 + zeta.imag ** 2, axis=1)      # min |z - zeta|^2
            stride = np.minimum(POLISH_STRIDE, 0.25 * np.sqrt(near) / np.abs(z))
            concave = (g2 < 0) & np.isfinite(newton)
            move = np.where(concave, np.clip(newton, -stride, stride), stride * np.sign(g1))
            move = np.where(np.isfinite(move), move, 0.0)
            x[live] += move
            # A Newton step below POLISH_DONE in x changes D by ~ its square: that start is done.
            live = live[~(concave & (np.abs(move) <= POLISH_DONE))]
            if not live.size:
                break
    out = np.full(w.shape[0], -np.inf)
    np.maximum.at(out, rows, best)
    return out


def _evaluate(z: Array, modal: _Modal, w: CArray) -> Array:
    """Re sum w / (z - zeta_half) (half form) at the finite entries of z (P, K); NaN elsewhere."""
    rows, cols, x, dd = _flat(z, 0.0)
    (f,), _ = _rational(x, modal.zeta_half[rows], w[rows], dd, order=0)
    out = np.full(z.shape, np.nan)
    out[rows, cols] = f
    return out


def modal_margins(q: CArray, t: CArray) -> tuple[Array, Array, Array, Array, Array]:
    """Gain crossovers w_c and their phase margins, phase crossings w_p (w = 0 first) and the
    gain factor k = -1/L = 1 - 1/T there, and max |1/2 - T|^2, at P points, from the partial
    fractions of T."""
    modal = _modal_form(q, t)
    qs, ts = modal.q, modal.t
    p, m = q.shape

    # T(-q_i), for the residues of T(s) T(-s).
    t_minus = np.sum(ts[:, None, :] / (-qs[:, :, None] - qs[:, None, :]), axis=2)
    w_r, w_j = ts * qs, ts
    w_d = modal.symmetric(qs * ts * (2 * t_minus - 1))
    half_r, half_j, half_d = modal.half(w_r), modal.half(w_j), modal.half(w_d)

    # Disk margin: a lower bound, D at w = 0 and at infinity (1/4), and the maxima polished
    # from the best POLISH_STARTS of each pole's frequency and a coarse log grid.
    (at_zero,), _ = _rational(np.zeros(p), modal.zeta_half, half_d, np.full(p, 0.25), order=0)
    span = np.abs(qs)
    grid = np.exp(np.linspace(np.log(span.min(axis=1) / 10), np.log(span.max(axis=1) * 10), COARSE_GRID, axis=1))
    starts = np.concatenate([grid, span], axis=1)
    values = _real_sum(_reciprocal(-(starts ** 2)[:, :, None] - modal.zeta_half[:, None, :]) * half_d[:, None, :])
    pick = np.argsort(-values, axis=1)[:, :POLISH_STARTS]
    best = np.maximum(np.maximum(_polish_max(np.take_along_axis(starts, pick, axis=1), modal, half_d), at_zero), 0.25)

    # Gain crossovers and the first level set in one stacked eigenvalue call.
    c_r, c_d = modal.c_z(w_r), modal.c_z(w_d)
    level = best * (1 + LEVEL_RTOL)
    mats = np.concatenate([modal.z_matrix + 2 * modal.b_z[:, :, None] * c_r[:, None, :],
                           modal.z_matrix - modal.b_z[:, :, None] * c_d[:, None, :]
                           / (0.25 - level)[:, None, None]])
    mu = np.linalg.eigvals(mats)
    mu_r, mu_d = mu[:p], mu[p:]

    z_c = _real_roots_modal(modal, mu_r, w_r, -0.5)
    with np.errstate(invalid="ignore"):
        w_c = np.sqrt(-z_c)
    w_c = np.where(w_c > 0, w_c, np.nan)
    w_c, pm_c = deduplicate(w_c, crossover_phase_margin(w_c * _evaluate(z_c, modal, half_j)))

    # Phase crossings: w = 0 and the roots of J.
    z_p = _real_roots_modal(modal, zeros_strict(modal.z_matrix, modal.b_z, modal.c_z(w_j)), w_j, 0.0)
    z_p = np.concatenate([np.zeros((p, 1)), np.where(z_p < 0, z_p, np.nan)], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        w_p = np.sqrt(-z_p) + 0.0                       # + 0.0: w = +0, not -0
        k_p = 1.0 - 1.0 / _evaluate(z_p, modal, half_r)
    w_p, k_p = deduplicate(w_p, np.where(np.isfinite(w_p), k_p, np.nan))

    best = _level_set_modal(modal, half_d, c_d, best, mu_d)
    return w_c, pm_c, w_p, k_p, best


def _level_set_modal(modal: _Modal, half_d: CArray, c_d: Array, best: Array, mu: CArray) -> Array:
    """Bruinsma-Steinbuch on D(z): raise ``best`` until the level best (1 + LEVEL_RTOL) has no
    crossing on z <= 0.  ``mu`` holds the first level set's eigenvalues."""
    active = np.arange(len(best))
    for _ in range(LEVEL_ITERATIONS):
        z = near_axis_starts(mu, modal.scale[active], axis="real")
        (z,) = compact(np.where(np.isfinite(z), np.minimum(z, 0.0), np.nan))
        crossing = np.isfinite(z).any(axis=1)
        active, z = active[crossing], z[crossing]
        if not len(active):
            break
        # Candidate maxima: from the geometric mean of the frequencies of consecutive
        # crossings (Bruinsma-Steinbuch), and below the lowest one.  D - level keeps its
        # sign between crossings, so only a start above the level is polished.  The first
        # level's crossings are mostly the tangency at the maximum already found (the
        # level, best (1 + LEVEL_RTOL), splits that double root into a near-axis pair), and
        # D at their mean is below the level.  On the REMUS schedule's sweep about half the
        # loops have first-level crossings, and 2 % of those (5 % with servos) a start above
        # it: the rest were polished for nothing.  A region above the level narrower than
        # the crossings' error (~1e-8 relative for a near-double root) exceeds it by ~1e-16.
        with np.errstate(invalid="ignore"):
            w = np.sort(np.sqrt(-z), axis=1)
        mid = np.concatenate([np.sqrt(w[:, 1:] * w[:, :-1]), w[:, :1] / 4], axis=1)
        sub = modal.sub(active)
        above = 0.25 + _evaluate(-(mid ** 2), sub, half_d[active]) > (best[active] * (1 + LEVEL_RTOL))[:, None]
        new = _polish_max(np.where(above, mid, np.nan), sub, half_d[active])
        grew = new > best[active] * (1 + 0.5 * LEVEL_RTOL)
        best[active] = np.maximum(best[active], new)
        active = active[grew]
        if not len(active):
            break
        level = best[active] * (1 + LEVEL_RTOL)
        sub = modal.sub(active)
        mu = np.linalg.eigvals(sub.z_matrix - sub.b_z[:, :, None] * c_d[active][:, None, :]
                               / (0.25 - level)[:, None, None])
    return best
