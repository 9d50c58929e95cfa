"""The sweep's fast path of the dissipative layer: the forced spectrum of a motion in a
plane of symmetry, from two small characteristic polynomials.

The general path (``dissipative._analyse_model``) hands the restricted forced
linearisation Z^T L Z (8 x 8 in 9-D, 6 x 6 in 6-D) to LAPACK's nonsymmetric eigensolver,
whose per-matrix overhead dominates a sweep.  Most vehicles are symmetric about their x-z
plane and most swept motions (a cruise along b1; anything with Pi1 = Pi3 = P2 = Gamma2 = 0)
lie in it.  The reflection y -> -y maps polar vectors (P, Gamma) by (x, y, z) -> (x, -y, z)
and axial ones (Pi) by (x, y, z) -> (-x, y, -z), and L commutes with it, so in the order

    even: Pi2, P1, P3, (Gamma's in-plane tangent)     odd: Pi1, Pi3, P2, (out-of-plane tangent)

Z^T L Z is block diagonal: two 4 x 4 blocks (two 3 x 3 in 6-D; ``sphere_tangent_basis``
then has one tangent in the plane and one normal to it, whichever axis it starts from).

Nothing here assumes the symmetry: the computed matrix is permuted and its off-block
entries are tested.  Where they are all below ``SPLIT_RTOL`` ||Z^T L Z||_F (the round-off
of a cancellation, such as Omega2 ~ 1e-17 rad/s at a cruise; REMUS gives exact zeros),
zeroing them is a backward perturbation of the size of LAPACK's own backward error, and
to first order it moves no eigenvalue at all (it only couples the blocks), so the blocks'
eigenvalues are as good as the whole matrix's.

Each block's eigenvalues are the roots of its characteristic polynomial (coefficients as
sums of principal minors, ``characteristic_coefficients``; roots in closed form, Cardano or
Ferrari, then polished by Newton's method).  A root is trusted only through an a-posteriori
enclosure (``enclosure_radii``) that also covers the rounding of the coefficients and an
eigensolver's backward error, so it bounds the distance to LAPACK's answer on the full
matrix.  ``decided`` marks the points that split, whose enclosures are disjoint and
smaller than growth_tol / BAND, and whose growth rate is a factor BAND away from the
thresholds +-growth_tol; the caller sends every other point through the general path,
unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehstab.stability.ideal.fast import BAND
from vehstab.stability.spectrum import CONDITIONED_RTOL

Array = NDArray[np.float64]
EPS = np.finfo(float).eps

# Off-block entries at or below SPLIT_RTOL ||Z^T L Z||_F count as round-off zeros.
SPLIT_RTOL = 16 * EPS
NEWTON_STEPS = 1

# Safety factor on the rounding of a sum of products of up to 4 entries (each product
# and the sums that follow it are <= 13 operations deep; twice that, rounded up).
ROUNDING = 32 * EPS

# Rows and columns of Z^T L Z, even block then odd block.  In 9-D the tangent columns 6, 7
# follow, in the order that ``split_order`` finds.
_EVEN, _ODD = [1, 3, 5], [0, 2, 4]


@dataclass
class SplitSpectrum:
    """Per-point results (shapes (N,) unless stated)."""

    eigenvalues: NDArray[np.complex128]   # (N, m): the even block's, then the odd block's
    growth_rate: Array
    split: NDArray[np.bool_]              # the off-block entries are round-off
    decided: NDArray[np.bool_]            # the result is trusted; else use the general path


def split_order(kernel: Array | None) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Row/column orders (V, m) of Z^T L Z that put the even block first, and the index
    (N,) of each point's order: in 6-D one order; in 9-D two, the first where the odd
    tangent of Q (the one with the larger y component) is column 7, the second where it
    is column 6.  A wrong guess (Gamma off the plane) only means that the matrix does not
    split.
    """
    if kernel is None:
        return np.array([_EVEN + _ODD]), np.zeros(0, np.intp)
    variant = (np.abs(kernel[:, 1, 0]) > np.abs(kernel[:, 1, 1])).astype(np.intp)
    return np.array([_EVEN + [6] + _ODD + [7], _EVEN + [7] + _ODD + [6]]), variant


def split_blocks(restricted: Array, order: NDArray[np.intp], scale: Array) -> tuple[Array, NDArray[np.bool_]]:
    """The entries a[i, j] (k, k, 2N) of the even blocks (points 0..N-1), then of the odd
    blocks (N..2N-1), of Z^T L Z (N, m, m), m = 2k, rows and columns in ``order`` (m,);
    component-major, so that each entry is one contiguous array.  And whether every
    off-block entry is at most ``SPLIT_RTOL`` times ``scale`` (= ||Z^T L Z||_F) (N,)."""
    m = restricted.shape[-1]
    k = m // 2
    flat = (order[:, None] * m + order[None, :]).reshape(-1)                              # one gather
    by_entry = np.ascontiguousarray(restricted.reshape(-1, m * m)[:, flat].T).reshape(m, m, -1)   # (m, m, N)
    off = np.maximum(np.max(np.abs(by_entry[:k, k:]), axis=(0, 1)), np.max(np.abs(by_entry[k:, :k]), axis=(0, 1)))
    return np.concatenate([by_entry[:k, :k], by_entry[k:, k:]], axis=-1), off <= SPLIT_RTOL * scale


def _minor2(a, r: tuple[int, int], c: tuple[int, int]):
    return a[r[0]][c[0]] * a[r[1]][c[1]] - a[r[0]][c[1]] * a[r[1]][c[0]]


def characteristic_coefficients(a: Array) -> tuple[Array, Array]:
    """Coefficients (k + 1, M), highest first (monic), of det(lambda I - A) for the blocks
    a[i, j] (k, k, M), k = 3 or 4, and bounds (k + 1, M) on their rounding errors.

    (-1)^j c_j = e_j is the sum of the j x j principal minors: 2 x 2 ones directly, 3 x 3
    ones by the first row, the 4 x 4 determinant by Laplace's expansion along rows 0, 1.
    Each minor is a sum of products of entries, so its rounding is at most ``ROUNDING``
    times its permanent in |A|, which is at most the product of the rows' absolute sums
    r_i (one entry of each row per product): |error of e_j| <= ROUNDING e_j(r).  Row sums
    follow a badly balanced block (a slender body's roll inertia makes one entry ~50 where
    the eigenvalues are ~0.01-8) much better than a bound in ||A||_F^j.
    """
    k = a.shape[0]
    rows = np.sum(np.abs(a), axis=1)                                     # (k, M)
    e1 = sum(a[i][i] for i in range(k))
    pairs = [(i, j) for i in range(k) for j in range(i + 1, k)]
    m2 = {(i, j): _minor2(a, (i, j), (i, j)) for i, j in pairs}
    e2 = sum(m2.values())

    def minor3(i: int, j: int, l: int):
        return (a[i][i] * m2[(j, l)] - a[i][j] * _minor2(a, (j, l), (i, l))
                + a[i][l] * _minor2(a, (j, l), (i, j)))

    triples = [(i, j, l) for i in range(k) for j in range(i + 1, k) for l in range(j + 1, k)]
    e3 = sum(minor3(*t) for t in triples)
    e = [np.ones_like(e1), e1, e2, e3]
    if k == 4:
        top = {c: _minor2(a, (0, 1), c) for c in pairs}
        bottom = {c: _minor2(a, (2, 3), c) for c in pairs}
        e.append(top[(0, 1)] * bottom[(2, 3)] - top[(0, 2)] * bottom[(1, 3)] + top[(0, 3)] * bottom[(1, 2)]
                 + top[(1, 2)] * bottom[(0, 3)] - top[(1, 3)] * bottom[(0, 2)] + top[(2, 3)] * bottom[(0, 1)])
    bound = [np.ones_like(e1)] + [np.zeros_like(e1)] * k                # e_j(r), one row at a time
    for i in range(k):
        for j in range(i + 1, 0, -1):
            bound[j] = bound[j] + bound[j - 1] * rows[i]
    coeffs = np.stack([(-1) ** j * e[j] for j in range(k + 1)])
    errors = ROUNDING * np.stack(bound)
    return coeffs, errors


def _largest_cubic_root(b: Array, c: Array, d: Array) -> tuple[Array, Array, Array, Array]:
    """The roots of the real cubic x^3 + b x^2 + c x + d in real arithmetic: its largest
    real root x1 (M,), and the other two as x2, x3 (real, where ``three`` (M,) is True) or
    as re +- i im (x2 = re, x3 = im, where it is False).

    With x = t - b / 3, t^3 + P t + Q: one real root (Cardano, the cube root taken of the
    larger branch, so without cancellation) when (Q / 2)^2 + (P / 3)^3 > 0, else three
    (Viete's trigonometric form).  Accuracy is not assumed: the enclosures judge it.
    """
    shift = b / 3.0
    big_p = c - b * shift
    big_q = (2.0 * shift * shift - c) * shift + d
    disc = 0.25 * big_q * big_q + (big_p / 3.0) ** 3
    three = disc <= 0
    u = np.cbrt(-0.5 * big_q - np.where(big_q >= 0, 1.0, -1.0) * np.sqrt(np.where(three, 0.0, disc)))
    v = np.where(u != 0, -big_p / (3.0 * np.where(u != 0, u, 1.0)), 0.0)
    rho = np.sqrt(np.maximum(-big_p / 3.0, 0.0))
    cos3 = np.clip(np.where(rho > 0, -0.5 * big_q / np.where(rho > 0, rho, 1.0) ** 3, 1.0), -1.0, 1.0)
    theta = np.arccos(cos3) / 3.0
    x1 = np.where(three, 2.0 * rho * np.cos(theta), u + v) - shift
    x2 = np.where(three, 2.0 * rho * np.cos(theta - 2.0 * np.pi / 3.0) - shift, -0.5 * (u + v) - shift)
    x3 = np.where(three, 2.0 * rho * np.cos(theta + 2.0 * np.pi / 3.0) - shift, 0.5 * np.sqrt(3.0) * np.abs(u - v))
    return x1, x2, x3, three


def _quadratic(half_b: Array, c: Array) -> tuple[Array, Array]:
    """Roots of y^2 + 2 half_b y + c as complex (M,) pairs: real ones without cancellation."""
    disc = half_b * half_b - c
    real = disc >= 0
    root = np.sqrt(np.abs(disc))
    big = -half_b - np.where(half_b >= 0, 1.0, -1.0) * root
    small = np.where(big != 0, c / np.where(big != 0, big, 1.0), 0.0)
    first = np.where(real, big, -half_b) + 1j * np.where(real, 0.0, root)
    second = np.where(real, small, -half_b) - 1j * np.where(real, 0.0, root)
    return first, second


def polynomial_roots(coeffs: Array) -> NDArray[np.complex128]:
    """Roots (k, M) of the monic real cubics or quartics ``coeffs`` (k + 1, M), in closed
    form in real arithmetic, then polished by ``NEWTON_STEPS`` Newton steps.

    Quartic (Ferrari): with lambda = y - a3 / 4 it is y^4 + p y^2 + q y + r; the resolvent
    m^3 + p m^2 + (p^2 / 4 - r) m - q^2 / 8 has a real root m >= 0 (it is -q^2 / 8 <= 0 at
    0), the largest is taken, and the quartic factors into y^2 -+ s y + p / 2 + m +- q / (2 s)
    with s = sqrt(2 m).  At s ~ 0 (q ~ 0) this loses accuracy, and the enclosure falls back.
    """
    k = coeffs.shape[0] - 1
    if k == 3:
        x1, x2, x3, three = _largest_cubic_root(coeffs[1], coeffs[2], coeffs[3])
        return _newton(coeffs, np.stack([x1 + 0j, np.where(three, x2, x2 + 1j * x3),
                                         np.where(three, x3, x2 - 1j * x3)]))
    shift = coeffs[1] / 4.0
    p = coeffs[2] - 6.0 * shift**2
    q = coeffs[3] - 2.0 * coeffs[2] * shift + 8.0 * shift**3
    r = coeffs[4] - coeffs[3] * shift + coeffs[2] * shift**2 - 3.0 * shift**4
    m = np.maximum(_largest_cubic_root(p, 0.25 * p * p - r, -0.125 * q * q)[0], 0.0)
    s = np.sqrt(2.0 * m)
    half = np.where(s > 0, q / (2.0 * np.where(s > 0, s, 1.0)), np.nan)
    roots = []
    for sign in (1.0, -1.0):
        roots += _quadratic(-0.5 * sign * s, 0.5 * p + m + sign * half)
    return _newton(coeffs, np.stack(roots) - shift)


def _newton(coeffs: Array, z: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """``NEWTON_STEPS`` Newton steps on every root z (k, M) of ``coeffs`` (k + 1, M); a
    step where p' = 0 leaves NaN, which the enclosure turns into a fallback."""
    for _ in range(NEWTON_STEPS):
        value, slope = np.ones_like(z), np.zeros_like(z)
        for c in coeffs[1:]:
            slope = slope * z + value
            value = value * z + c
        with np.errstate(all="ignore"):
            z = z - value / slope
    return z


def enclosure_radii(coeffs: Array, errors: Array, roots: NDArray[np.complex128]) -> tuple[Array, NDArray[np.bool_]]:
    """Radii (k, M) of disks about the computed roots z_j (k, M), each holding exactly one
    eigenvalue of the block, and whether the disks are pairwise disjoint (M,) (where they
    are not, the radii mean nothing); ``errors`` bound the coefficients' rounding
    (``characteristic_coefficients``).

    Weierstrass' inclusion theorem (Braess and Hadeler): for a monic p of degree k and
    distinct z_j, every root of p lies in a disk |z - z_j| <= k |p(z_j)| / prod_(i != j)
    |z_j - z_i|, and a disk disjoint from the others holds exactly one.  Here p is the
    exact characteristic polynomial: |p(z_j)| <= |fl(p)(z_j)| + sum_i (err_i + ROUNDING
    |c_i|) |z_j|^(k - i), the coefficients' errors plus Horner's rounding.
    """
    k = roots.shape[0]
    value = np.ones_like(roots)
    az = np.abs(roots)
    slack = np.zeros_like(az)
    for i in range(1, k + 1):
        value = value * roots + coeffs[i]
        slack = slack * az + (errors[i] + ROUNDING * np.abs(coeffs[i]))
    pairs = [(i, j) for i in range(k) for j in range(i + 1, k)]
    gap = {pair: np.abs(roots[pair[0]] - roots[pair[1]]) for pair in pairs}
    radii = np.empty_like(az)
    with np.errstate(all="ignore"):
        for j in range(k):
            prod = np.ones_like(az[0])
            for i in range(k):
                if i != j:
                    prod = prod * gap[(min(i, j), max(i, j))]
            radii[j] = k * (np.abs(value[j]) + slack[j]) / prod
    apart = np.all(np.isfinite(radii), axis=0)
    for i, j in pairs:
        apart &= radii[i] + radii[j] < gap[(i, j)]
    return radii, apart


def split_spectrum(restricted: Array, kernel: Array | None, scale: Array, growth_tol: Array) -> SplitSpectrum:
    """Eigenvalues and growth rate of Z^T L Z (N, m, m) where it splits into the even and
    odd blocks (module docstring); ``kernel`` is Q of Z = diag(I6, Q) (None in 6-D),
    ``scale`` = ||Z^T L Z||_F and ``growth_tol`` the general path's tolerance (N,).

    ``decided`` is False where the matrix does not split, a root is not enclosed tightly
    (radius above growth_tol / BAND, or overlapping disks: near a multiple eigenvalue), the
    growth rate is within a factor BAND of +-growth_tol, or it is below growth_tol / BAND
    but not surely within CONDITIONED_RTOL * scale / BAND of 0 (there the general path's
    conditioned rule, ``spectrum.conditioned_tols``, may decide).  Elsewhere the exact largest
    real part is within growth_tol / BAND of ``growth_rate`` and more than
    (BAND - 1 / BAND) growth_tol (or less than 2 growth_tol / BAND) from the thresholds;
    LAPACK's answer on the general path, accurate to round-off of ||Z^T L Z||_F (the
    premise of ``DissipativeTolerances.growth_rtol``), then gives the same verdict and a
    growth rate within growth_tol.
    """
    orders, variant = split_order(kernel)
    if len(orders) == 1 or np.all(variant == variant[0]):
        return _split_spectrum(restricted, orders[variant[0] if variant.size else 0], scale, growth_tol)
    out = SplitSpectrum(np.empty(restricted.shape[:-1], complex), np.empty(scale.shape),
                        np.zeros(scale.shape, bool), np.zeros(scale.shape, bool))
    for v in range(len(orders)):
        idx = np.flatnonzero(variant == v)
        part = _split_spectrum(restricted[idx], orders[v], scale[idx], growth_tol[idx])
        for name in ("eigenvalues", "growth_rate", "split", "decided"):
            getattr(out, name)[idx] = getattr(part, name)
    return out


def _split_spectrum(restricted: Array, order: NDArray[np.intp], scale: Array, growth_tol: Array) -> SplitSpectrum:
    """``split_spectrum`` for points that share one block order."""
    n = restricted.shape[0]
    a, split = split_blocks(restricted, order, scale)
    coeffs, errors = characteristic_coefficients(a)
    roots = polynomial_roots(coeffs)
    radii, apart = enclosure_radii(coeffs, errors, roots)
    eig = np.concatenate([roots[:, :n].T, roots[:, n:].T], axis=-1)
    growth = np.max(eig.real, axis=-1)
    radius = np.maximum(np.max(radii[:, :n], axis=0), np.max(radii[:, n:], axis=0))
    tight = apart[:n] & apart[n:] & (radius <= growth_tol / BAND)
    # Within growth_tol of 0 the general path may still find a real part certain in sign by
    # its conditioning (``spectrum.conditioned_tols``), which never happens within
    # CONDITIONED_RTOL * scale of 0: only points surely that close count as inconclusive here.
    near_zero = (np.abs(growth) <= growth_tol / BAND) & (np.abs(growth) + radius <= CONDITIONED_RTOL * scale / BAND)
    far = (np.abs(growth) >= BAND * growth_tol) | near_zero
    decided = split & tight & far & np.isfinite(growth) & np.isfinite(growth_tol)
    return SplitSpectrum(eig, growth, split, decided)
