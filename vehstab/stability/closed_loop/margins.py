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

The modal path.  With A_cl = V diag(q) V^-1 (one ``eig`` per point), T(s) = sum t_i/(s - q_i)
with t_i = (c V)_i (V^-1 b)_i, and with z = s^2 = -w^2 and zeta_i = q_i^2 (never on the
negative real axis, since Re q_i < 0):

    Re T(jw)       = sum t_i q_i / (z - zeta_i)                        (= R(z))
    Im T(jw) / w   = sum t_i / (z - zeta_i)                            (= J(z))
    |1/2 - T(jw)|^2 = 1/4 + sum q_i t_i (2 T(-q_i) - 1) / (z - zeta_i)  (= D(z)),

the even and odd parts of T in partial fractions (T(-q_i) is the residue factor of T(s)T(-s)).
Each is d + sum w_i / (z - zeta_i), a real rational function of z with a real m x m
realisation (Z, b_z, c_z, d) in which every conjugate pair of poles is a 2 x 2 block.  Its
roots are the eigenvalues of Z - b_z c_z / d (``_zeros_proper``), or for J (d = 0) the
zeros of a strictly proper SISO system (``_zeros_strict``: relative degree, the basis of
ker [c; cA; ...; cA^(r-1)] and the zero dynamics).  So the gain crossovers, the phase
crossings and each level set of |S - 1/2| are the real non-positive eigenvalues of an m x m
real matrix, not of a 2m x 2m Hamiltonian: half the size, an eighth of the flops.  Every
candidate (real, or a near-real pair, which is split into its two real neighbours) is then
refined by Newton's method on the scalar function in z (``_newton_z``) and kept only if it
converges to a root; the roots are therefore exact roots of the modal T to round-off.
Modes whose residue is round-off (states the loop cannot see: at a steady cruise a rudder
loop does not see the vertical plane) are dropped first (``_seen_modes``), which shrinks
every m x m problem to the modes that matter.

The disk margin is the Bruinsma-Steinbuch level-set iteration on D(z): a lower bound (D at
w = 0 and at infinity, and the local maxima polished by Newton in log w from the best
points of a coarse log grid and the poles' frequencies), then the level set of
D = bound (1 + LEVEL_RTOL) (m x m, as above): no crossing certifies the bound; otherwise
the maxima polished from the geometric means of consecutive crossings raise the bound and
the test repeats.

The direct path.  Where V is ill-conditioned (a nearly defective A_cl: the condition
number of a seen eigenvalue above KAPPA_MODAL) the modal T is not to be trusted, and the
same quantities come from the 2m x 2m problems of (A_cl, b, c) itself: the zeros of
T(s) + T(-s) - 1 and of T(s) - T(-s), the Hamiltonian of (A_cl, b, -c, 1/2) for the level
sets, with every root refined by Newton on L(jw) evaluated by linear solves with A0.

Accuracy: a crossing is a root of the modal T to ~1e-15, and the modal T is that of the
data to ~eps kappa_i ||A_cl|| / |q_i| (the relative error of a pole).  Where that estimate
exceeds REFINE_EST the crossovers and the two phase crossings that give the gain margins
are polished by Newton on T from solves refined in extended precision
(``_polish_crossings``), which brings them to ~1e-19 cond(jwI - A_cl).  Against the exact L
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

from vehstab.stability.eigensystem import Eigensystem, batched_inverse, eigensystem, same_rows

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
EPS = np.finfo(float).eps

# A_cl counts as unstable where its largest real part is >= -STABLE_RTOL ||A_cl||_F.
STABLE_RTOL = 1e-10
# No loop: every residue |t_i| <= LOOP_RTOL kappa_i ||b|| ||c|| (T is round-off).
LOOP_RTOL = 1e3 * EPS
# The modal path is used where every eigenvalue condition number is <= KAPPA_MODAL.
KAPPA_MODAL = 1e5
# A Markov parameter |c A^k b| <= MARKOV_RTOL ||c A^k|| ||b|| counts as zero.
MARKOV_RTOL = 1e-11
# Candidates: eigenvalues within CANDIDATE_RTOL (relative) of the non-positive real axis
# (of the imaginary axis in the direct path); Newton decides which are roots.
CANDIDATE_RTOL = 1e-4
# The 2m x 2m problems of the direct path lose the symmetry of their spectra (s, -conj s) to
# round-off, which moves an imaginary eigenvalue off the axis by ~ eps kappa ||H||: a wider band.
CANDIDATE_RTOL_DIRECT = 1e-2
# A Newton iterate is a root where |f| <= ROOT_RTOL times the sum of the magnitudes of f's terms.
ROOT_RTOL = 1e-11
# The direct path evaluates L by solves whose round-off near a lightly damped pole of A0 can
# reach ~1e-10 of |L|^2: its roots are accepted at this looser level.
ROOT_RTOL_DIRECT = 1e-8
NEWTON_STEPS = 10
# Two refined roots closer than DUPLICATE_RTOL (relative) are one.
DUPLICATE_RTOL = 1e-9
# The direct path's Newton on L(jw) settles anywhere on a crossing flattened by round-off.
DUPLICATE_RTOL_DIRECT = 1e-7
# The level-set test of the disk margin is at max D found * (1 + LEVEL_RTOL).
LEVEL_RTOL = 1e-9
LEVEL_ITERATIONS = 30
# Steps of the disk margin's polish (each start stops at POLISH_DONE).  With 8 a start on a
# servo's roll resonance could stop short of the peak by ~1e-10 in D, which the level set's
# own polish used to make up; it polishes only above the level now, and 10 reach the peak.
POLISH_STEPS = 10
# The modal form is accurate to ~ eps kappa_i ||A_cl||_F / |q_i| (the relative error of a
# pole); above REFINE_EST, the crossings are polished by Newton on T from refined solves.
REFINE_EST = 1e-10
REFINE_STEPS = 1
REFINE_NEWTON = 2
# A first Newton step of the polish at most LINEAR_STEP w is taken with T extrapolated
# (``_refined_newton``): no second solve.
LINEAR_STEP = 1e-8
REFINE_RTOL = 1e-9
POLISH_STRIDE = 0.5           # the largest step of the polish in log w
POLISH_DONE = 1e-9            # a concave Newton step this small in log w ends that start's polish
POLISH_STARTS = 3             # polished starts for the disk margin's first lower bound
COARSE_GRID = 12              # log-spaced frequencies for it, from min|q|/10 to 10 max|q|, and every |q|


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


# --------------------------------------------------------------------------- small helpers

def _mv(a: Array, x: Array) -> Array:
    """Batched matrix-vector product (P, n, n) @ (P, n)."""
    return np.einsum("pij,pj->pi", a, x)


def _vm(x: Array, a: Array) -> Array:
    """Batched row-vector-matrix product (P, n) @ (P, n, n)."""
    return np.einsum("pi,pij->pj", x, a)


def _compact(key: Array, *others: Array) -> tuple[Array, ...]:
    """Rows of ``key`` sorted ascending with NaN last, and ``others`` in the same order (NaN
    beside a NaN key); the columns trimmed to the largest count of finite keys."""
    order = np.argsort(key, axis=1)
    key = np.take_along_axis(key, order, axis=1)
    others = tuple(np.where(np.isfinite(key), np.take_along_axis(o, order, axis=1), np.nan) for o in others)
    width = int(np.isfinite(key).sum(axis=1).max(initial=0))
    return (key[:, :width],) + tuple(o[:, :width] for o in others)


def _deduplicate(key: Array, *others: Array, rtol: float = DUPLICATE_RTOL) -> tuple[Array, ...]:
    """``_compact`` after removing keys within ``rtol`` of the previous one (and the entries
    of ``others`` beside them)."""
    key, *others = _compact(key, *others)
    if key.shape[1] > 1:
        prev = key[:, :-1]
        dup = np.zeros(key.shape, bool)
        with np.errstate(invalid="ignore"):
            dup[:, 1:] = np.abs(key[:, 1:] - prev) <= rtol * np.maximum(np.abs(key[:, 1:]),
                                                                                   np.abs(prev))
        key = np.where(dup, np.nan, key)
        others = [np.where(dup, np.nan, o) for o in others]
    return _compact(key, *others)


def _near_axis_starts(mu: CArray, scale: Array, *, axis: str, rtol: float = CANDIDATE_RTOL) -> Array:
    """Starting points on the axis from eigenvalues: for axis 'real' the non-positive real
    axis of z, for 'imag' the non-negative imaginary axis of s (returned as w = Im s).  An
    eigenvalue within CANDIDATE_RTOL of the axis gives its projection; a near-axis
    conjugate pair (a nearly double root, split by round-off) also gives the projection
    +- its distance, the two real roots it may stand for.  (P, 3 n) with NaN."""
    if axis == "imag":
        mu = -1j * mu                     # s = jw  ->  w on the real axis
        along, off = mu.real, mu.imag
        ok = along >= -rtol * np.abs(mu) - EPS * scale[:, None]
    else:
        along, off = mu.real, mu.imag
        ok = along <= rtol * np.abs(mu) + EPS * scale[:, None]
    near = ok & (np.abs(off) <= rtol * (np.abs(mu) + EPS * scale[:, None]))
    spread = np.abs(off)
    starts = np.concatenate([along, along - spread, along + spread], axis=1)
    keep = np.concatenate([near, near & (spread > 0), near & (spread > 0)], axis=1)
    return np.where(keep, starts, np.nan)


# --------------------------------------------------------------------------- zeros of SISO systems

def _zeros_proper(a: Array, b: Array, c: Array, d: Array) -> CArray:
    """The zeros of d + c (sI - A)^-1 b (d != 0): eig(A - b c / d).  (P, n)."""
    return np.linalg.eigvals(a - b[:, :, None] * c[:, None, :] / d[:, None, None])


def _zeros_strict(a: Array, b: Array, c: Array) -> CArray:
    """The invariant zeros of c (sI - A)^-1 b, (P, n) NaN-padded.

    With relative degree r (c A^k b = 0 for k < r - 1, MARKOV_RTOL), the zero dynamics keep
    y = y' = ... = y^(r-1) = 0: x in K = ker [c; cA; ...; cA^(r-1)] and u = -c A^r x / (c A^(r-1) b),
    so the zeros are eig(V^T (A - b c A^r / (c A^(r-1) b)) V) for an orthonormal basis V of K
    (n - r of them).  A T that is zero to round-off has none.
    """
    p, n = b.shape
    out = np.full((p, n), np.nan + 0j)
    rows = [c]
    degree = np.zeros(p, int)
    nb = np.linalg.norm(b, axis=1)
    for k in range(n):
        h = np.sum(rows[k] * b, axis=1)
        new = (degree == 0) & (np.abs(h) > MARKOV_RTOL * np.linalg.norm(rows[k], axis=1) * nb)
        degree[new] = k + 1
        rows.append(_vm(rows[k], a))
        if np.all(degree > 0):
            break
    for r in np.unique(degree[degree > 0]):
        sel = degree == r
        if r >= n:
            continue                                  # relative degree n: no finite zero
        obs = np.stack(rows[:r], axis=1)[sel]         # (S, r, n)
        q, _ = np.linalg.qr(np.swapaxes(obs, 1, 2), mode="complete")
        basis = q[:, :, r:]
        h = np.sum(rows[r - 1][sel] * b[sel], axis=1)
        az = a[sel] - b[sel][:, :, None] * rows[r][sel][:, None, :] / h[:, None, None]
        out[np.flatnonzero(sel)[:, None], np.arange(n - r)] = np.linalg.eigvals(np.swapaxes(basis, 1, 2) @ az @ basis)
    return out


# --------------------------------------------------------------------------- the modal path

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


def _pairs_ok(q: CArray) -> NDArray[np.bool_]:
    """LAPACK's order: each conjugate pair adjacent, positive imaginary part first."""
    first, second = q.imag > 0, q.imag < 0
    ok = np.all(np.roll(first, 1, axis=1) == second, axis=1) & ~first[:, -1]
    ok &= np.all(np.where(second, np.roll(q, 1, axis=1) == np.conj(q), True), axis=1)
    return ok


def _rational(z: Array, zeta: CArray, w: CArray, d: Array, order: int = 1,
              size: bool = False) -> tuple[list[Array], Array | None]:
    """f = d + Re sum_i w_i / (z - zeta_i) at F real z (F,), with zeta, w (F, h) and d (F,)
    (a half form), its derivatives up to ``order`` and, if asked, the sum of the magnitudes
    of its terms (the scale of its round-off)."""
    inv = 1.0 / (z[:, None] - zeta)
    power = inv * w
    out = [d + power.sum(axis=1).real]
    for k in range(1, order + 1):
        power = power * inv
        out.append((-1) ** k * float(np.prod(np.arange(1, k + 1))) * power.sum(axis=1).real)
    scale = np.abs(d) + np.abs(inv * w).sum(axis=1) if size else None
    return out, scale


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
    (starts,) = _compact(_near_axis_starts(mu, modal.scale, axis="real"))
    roots = _newton_z(starts, modal.zeta_half, modal.half(w), d)
    (roots,) = _deduplicate(roots)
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


def _phase_margin(y: Array) -> Array:
    """180 + arg L in degrees, in (-180, 180], at a crossover where T = 1/2 + j y."""
    with np.errstate(invalid="ignore"):
        pm = 180.0 + np.degrees(2 * np.arctan(2 * y))
    return np.where(pm > 180.0, pm - 360.0, pm)


def _modal_margins(q: CArray, t: CArray) -> tuple[Array, Array, Array, Array, Array]:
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
    inv = 1.0 / (-(starts ** 2)[:, :, None] - modal.zeta_half[:, None, :])
    values = (inv @ half_d[:, :, None])[..., 0].real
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
    w_c, pm_c = _deduplicate(w_c, _phase_margin(w_c * _evaluate(z_c, modal, half_j)))

    # Phase crossings: w = 0 and the roots of J.
    z_p = _real_roots_modal(modal, _zeros_strict(modal.z_matrix, modal.b_z, modal.c_z(w_j)), w_j, 0.0)
    z_p = np.concatenate([np.zeros((p, 1)), np.where(z_p < 0, z_p, np.nan)], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        w_p = np.sqrt(-z_p) + 0.0                       # + 0.0: w = +0, not -0
        k_p = 1.0 - 1.0 / _evaluate(z_p, modal, half_r)
    w_p, k_p = _deduplicate(w_p, np.where(np.isfinite(w_p), k_p, np.nan))

    best = _level_set_modal(modal, half_d, c_d, best, mu_d)
    return w_c, pm_c, w_p, k_p, best


def _level_set_modal(modal: _Modal, half_d: CArray, c_d: Array, best: Array, mu: CArray) -> Array:
    """Bruinsma-Steinbuch on D(z): raise ``best`` until the level best (1 + LEVEL_RTOL) has no
    crossing on z <= 0.  ``mu`` holds the first level set's eigenvalues."""
    active = np.arange(len(best))
    for _ in range(LEVEL_ITERATIONS):
        z = _near_axis_starts(mu, modal.scale[active], axis="real")
        (z,) = _compact(np.where(np.isfinite(z), np.minimum(z, 0.0), np.nan))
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


# --------------------------------------------------------------------------- the direct path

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


def _polish_crossings(a: Array, b: Array, c: Array, result: tuple, max_factor: float) -> tuple:
    """For points whose modal form is accurate only to ~eps kappa ||A|| / |q| (above
    REFINE_EST): Newton on T from refined solves (``_refined_newton``) at each gain crossover
    and at the two phase crossings that give the gain margins, then the phase margins and
    gain factors from that T.  A crossing that does not converge keeps its modal value."""
    w_c, pm_c, w_p, k_p, best = result
    x, t, good = _refined_newton(a, b, c, w_c, "gain")
    w_c, pm_c = _deduplicate(np.where(good, x, w_c), np.where(good, _phase_margin(t.imag), pm_c))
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
    w_p, k_p = _deduplicate(w_p, k_p)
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


def _direct_margins(a: Array, b: Array, c: Array, q: CArray) -> tuple[Array, Array, Array, Array, Array]:
    """As ``_modal_margins``, from the 2m x 2m problems of (A_cl, b, c) and linear solves."""
    p, m = b.shape
    a0 = a + b[:, :, None] * c[:, None, :]
    scale = np.linalg.norm(a, axis=(1, 2))
    a2 = np.zeros((p, 2 * m, 2 * m))
    a2[:, :m, :m], a2[:, m:, m:] = a, -a
    b2 = np.concatenate([b, b], axis=1)

    # Gain crossovers: T(s) + T(-s) = 1, T(-s) = (-A, b, -c, 0).
    mu = _zeros_proper(a2, b2, np.concatenate([c, -c], axis=1), np.full(p, -1.0))
    (starts,) = _compact(_near_axis_starts(mu, scale, axis="imag", rtol=CANDIDATE_RTOL_DIRECT))
    (w_c,) = _deduplicate(_newton_w(a0, b, c, starts, "gain"), rtol=DUPLICATE_RTOL_DIRECT)
    el, _ = _transfer_refined(a0, b, c, w_c)
    pm = 180.0 + np.degrees(np.angle(el))
    pm_c = np.where(np.isfinite(w_c), np.where(pm > 180.0, pm - 360.0, pm), np.nan)

    # Phase crossings: w = 0 and the zeros of T(s) - T(-s) off the origin.
    mu = _zeros_strict(a2, b2, np.concatenate([c, c], axis=1))
    (starts,) = _compact(_near_axis_starts(mu, scale, axis="imag", rtol=CANDIDATE_RTOL_DIRECT))
    w_p = _newton_w(a0, b, c, starts, "phase")
    w_p = np.where(w_p > 1e-8 * scale[:, None], w_p, np.nan)
    t0 = -np.sum(c * np.linalg.solve(a, b[:, :, None])[..., 0], axis=1)     # T(0), finite
    el, _ = _transfer_refined(a0, b, c, w_p)
    with np.errstate(invalid="ignore", divide="ignore"):
        k_p = np.concatenate([(1.0 - 1.0 / t0)[:, None], -1.0 / el.real], axis=1)
    w_p = np.concatenate([np.zeros((p, 1)), w_p], axis=1)
    w_p, k_p = _deduplicate(w_p, np.where(np.isfinite(w_p), k_p, np.nan), rtol=DUPLICATE_RTOL_DIRECT)

    # Disk margin: Bruinsma-Steinbuch with the Hamiltonian of G = 1/2 - T = (A, b, -c, 1/2).
    def peak(w: Array) -> Array:
        t, _ = _transfer(a[active], b[active], c[active], w)
        return np.max(np.where(np.isfinite(w), np.abs(0.5 - t) ** 2, -np.inf), axis=1, initial=-np.inf)

    active = np.arange(p)
    best = np.maximum(peak(np.concatenate([np.zeros((p, 1)), np.abs(q.imag), np.abs(q)], axis=1)), 0.25)
    for _ in range(LEVEL_ITERATIONS):
        level = best[active] * (1 + LEVEL_RTOL)
        mu = np.linalg.eigvals(_level_matrix(a[active], b[active], -c[active], 0.5, level))
        (w,) = _compact(_near_axis_starts(mu, scale[active], axis="imag", rtol=CANDIDATE_RTOL_DIRECT))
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


# --------------------------------------------------------------------------- the interface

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
        idx, system = idx[keep], system.take(np.flatnonzero(keep))
        q, vecs, invertible = system.values, system.right, system.regular
        left = np.where(invertible[:, None, None], system.left, 0.0)   # a singular V: the direct path
        kappa = np.where(invertible[:, None], np.linalg.norm(left, axis=2), np.inf)   # |v_i| = 1
        t = _vm(c[idx].astype(complex), vecs) * _mv(left, b[idx].astype(complex))
        loop_scale = np.linalg.norm(b[idx], axis=1) * np.linalg.norm(c[idx], axis=1)
        loop = loop_scale > 0
        loop &= ~(invertible & np.all(np.abs(t) <= LOOP_RTOL * kappa * loop_scale[:, None], axis=1))
        has_loop[idx] = loop
        idx, q, t, kappa, loop_scale = idx[loop], q[loop], t[loop], kappa[loop], loop_scale[loop]
        seen = np.abs(t) > LOOP_RTOL * kappa * loop_scale[:, None]
        use_modal = (np.where(seen, kappa, 0).max(axis=1, initial=0) <= KAPPA_MODAL) & _pairs_ok(q) & invertible[loop]
        # The modal path, by the number of modes the loop sees (the size of its problems).
        seen = _pairs_together(q, seen)
        count = seen.sum(axis=1)
        estimate = EPS * np.linalg.norm(a[idx], axis=(1, 2)) * np.where(seen, kappa / np.abs(q), 0).max(axis=1)
        for k in np.unique(count[use_modal]):
            sel = use_modal & (count == k)
            qm, tm = _seen_modes(q[sel], t[sel], seen[sel])
            result = _modal_margins(qm, tm)
            rough = estimate[sel] > REFINE_EST
            if rough.any():
                pts = idx[sel][rough]
                rough_result = tuple(x[rough] for x in result)
                for members, states in _coupled_states(a[pts], b[pts], c[pts]):
                    sub = np.ix_(pts[members], states)
                    part = _polish_crossings(a[np.ix_(pts[members], states, states)], b[sub], c[sub],
                                             tuple(x[members] for x in rough_result), max_factor)
                    results.append((pts[members], part))
                result = tuple(x[~rough] for x in result)
                sel = sel.copy()
                sel[np.flatnonzero(sel)[rough]] = False
            results.append((idx[sel], result))
        if (~use_modal).any():
            sel = idx[~use_modal]
            results.append((sel, _direct_margins(a[sel], b[sel], c[sel], q[~use_modal])))
        modal[idx[use_modal]] = True
    return _assemble(n, results, max_factor, stable, has_loop, modal)


def _coupled_states(a: Array, b: Array, c: Array) -> list[tuple[NDArray[np.intp], NDArray[np.intp]]]:
    """The points grouped by the states that carry the loop: those on a path from its input
    (b) to its output (c) through the non-zero entries of A.  T(s) = c (sI - A)^-1 b =
    sum_k c A^k b / s^(k+1) is the same function of the subsystem on these states, exactly
    (a path that leaves them never returns to c), and a smaller one to solve: a rudder
    loop at a straight cruise is the lateral plane, 6 of the autopilot's 12 states, and its
    refined solves (inverse, extended-precision products) cost about a quarter.  One
    (members, states) pair per distinct set, grouped as ``eigensystem`` groups its
    patterns; all the states where none is found (no path: T is round-off)."""
    pattern = a != 0
    forward, backward = b != 0, c != 0
    for _ in range(a.shape[-1]):
        wider = forward | (pattern @ forward[:, :, None])[..., 0]
        deeper = backward | (np.swapaxes(pattern, 1, 2) @ backward[:, :, None])[..., 0]
        if np.array_equal(wider, forward) and np.array_equal(deeper, backward):
            break
        forward, backward = wider, deeper
    carried = forward & backward
    carried[~carried.any(axis=1)] = True
    return [(members, np.flatnonzero(carried[members[0]]))
            for members in same_rows(np.packbits(carried, axis=1))]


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
