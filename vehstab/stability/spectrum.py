"""Spectrum of the linearisation, with the structural zeros removed exactly.

Every conserved g has grad g(mu_e)^T L = 0 at an equilibrium (differentiate
grad g . f = 0 and use f(mu_e) = 0), so L maps R^n into ker G^T, the tangent space of
the common level set.  With Z an orthonormal basis of ker G^T,

    eig(L) = eig(Z^T L Z)  plus  rank(G) zeros,

and those zeros are structural: they come from the Casimirs and symmetry integrals, not
from the dynamics, and are counted rather than computed.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def restricted_linearisation(jac_scaled: Array, kernel: Array) -> Array:
    """Z^T L Z, shape (N, m, m), for L in scaled coordinates (1/s)."""
    return np.swapaxes(kernel, -1, -2) @ jac_scaled @ kernel


def spectrum(restricted: Array) -> tuple[NDArray[np.complex128], Array, Array]:
    """Eigenvalues (N, m), the largest real part (N,) in 1/s, and ||Z^T L Z||_F (N,),
    the scale of the eigenvalues' round-off (the coordinates of
    ``scaling.balanced_scales`` keep this matrix close to balanced)."""
    if not restricted.shape[-1]:
        return np.zeros(restricted.shape[:-1], complex), np.zeros(restricted.shape[0]), np.zeros(restricted.shape[0])
    eig = _eigvals(restricted)
    return eig, np.max(eig.real, axis=-1), np.linalg.norm(restricted, axis=(-2, -1))


# An eigenvalue whose real part exceeds CONDITIONED_RTOL * kappa * ||Z^T L Z||_F is a
# growth even below ``Tolerances.growth_rtol`` * ||Z^T L Z||_F (``conditioned_growth_tol``).
# kappa ||E|| bounds a simple eigenvalue's error to first order for an error E in the
# matrix; round-off gives ||E|| ~ 1e-16 ||Z^T L Z||_F, so the bound is at most ~2e-6 of
# Re(lambda), and of the distance 2 Re(lambda) to its mirror image -conj(lambda), which
# it would have to meet to reach the imaginary axis (Hamiltonian spectra are symmetric).
# The forced spectrum of the dissipative layer is not symmetric, but the first argument
# alone holds in either direction: a real part beyond the bound is certain in sign
# (``conditioned_tols``; an eigenvalue would have to move by ~1e6 times its first-order
# error bound to cross the imaginary axis).
CONDITIONED_RTOL = 1e-10


def conditioned_growth_tol(restricted: Array, scale: Array, candidate: NDArray[np.bool_]) -> Array:
    """Where the growth tolerance growth_rtol * ||Z^T L Z||_F is the wrong scale: (N,)
    tolerances, NaN except at points (among ``candidate``) with an eigenvalue lambda whose
    real part is beyond CONDITIONED_RTOL * kappa(lambda) * ||Z^T L Z||_F; there the value
    is that bound for the largest such real part.

    kappa = |x| |y| / |y^H x| is lambda's condition number (x, y its right and left
    eigenvectors; Y^H = X^-1).  ||Z^T L Z||_F measures round-off well when the matrix's
    entries are of one size.  Next to the edge of positive definiteness of the kinetic
    energy they are not: the inverse inertia diverges, and with it a roll oscillation
    (|lambda| ~ (l* - l)^-1/2) and ||Z^T L Z||_F ~ (l* - l)^-1, while a yaw divergence
    of 1.4 1/s stays well separated and well conditioned (kappa ~ 1.25), and falls under
    growth_rtol * ||Z^T L Z||_F.  A defective or nearly colliding eigenvalue has a large
    kappa, so this test does not fire there; the Jordan-block round-off that growth_rtol
    is sized for is left to it.
    """
    return conditioned_tols(restricted, scale, candidate)[0]


def conditioned_tols(restricted: Array, scale: Array, candidate: NDArray[np.bool_],
                     growth_tol: Array | None = None) -> tuple[Array, Array]:
    """The conditioned rule of ``conditioned_growth_tol`` in both directions, for a
    spectrum that need not be symmetric (the forced one of ``dissipative``): (growth,
    decay), (N,) each, NaN except at points among ``candidate``.

    With b(lambda) = CONDITIONED_RTOL * kappa(lambda) * ||Z^T L Z||_F, capped at
    ``growth_tol`` (N,) when given (an eigenvalue below -growth_tol already counts as
    decaying, whatever its kappa):

    * ``growth``: where some eigenvalue has Re(lambda) > b(lambda), b of the largest such
      real part (one certain growth makes the point unstable; as ``conditioned_growth_tol``);
    * ``decay``: where every eigenvalue has Re(lambda) < -b(lambda), b of the eigenvalue
      with the largest real part (asymptotic stability needs every one certain).

    Either value t is a tolerance under which the largest real part decides as the
    rule does (growth > t, or growth < -t).
    """
    growth_out = np.full(restricted.shape[0], np.nan)
    decay_out = np.full(restricted.shape[0], np.nan)
    idx = np.flatnonzero(candidate)
    if idx.size == 0:
        return growth_out, decay_out
    try:                                     # all candidates at once; one by one if one fails
        parts = [(idx, *_eig_and_inverse(restricted[idx]))]
    except np.linalg.LinAlgError:
        parts = []
        for i in idx:
            try:
                parts.append((np.array([i]), *_eig_and_inverse(restricted[i:i + 1])))
            except np.linalg.LinAlgError:
                continue
    for where, w, x, y in parts:
        kappa = np.linalg.norm(x, axis=-2) * np.linalg.norm(y, axis=-1)            # (k, m)
        bound = CONDITIONED_RTOL * kappa * scale[where, None]
        if growth_tol is not None:
            bound = np.minimum(bound, growth_tol[where, None])
        valid = np.all(np.isfinite(bound), axis=-1, keepdims=True) & np.all(np.isfinite(w), axis=-1, keepdims=True)
        certain = np.isfinite(bound) & (w.real > bound)
        lead = np.argmax(np.where(certain, w.real, -np.inf), axis=-1)
        found = np.any(certain, axis=-1)
        growth_out[where[found]] = np.take_along_axis(bound, lead[:, None], axis=-1)[found, 0]
        decaying = np.all(valid & (w.real < -bound), axis=-1)
        top = np.argmax(w.real, axis=-1)
        decay_out[where[decaying]] = np.take_along_axis(bound, top[:, None], axis=-1)[decaying, 0]
    return growth_out, decay_out


# A stable verdict needs margin: the largest growth its tolerances cannot see
# (``hidden_growth``) must be at most RATE_RTOL times the motion's own rate rho
# (``scaling.motion_rate``), or the point is inconclusive (ill-conditioned).  A hidden growth
# of 1e-3 rho would take over a thousand of the motion's shortest time scales 1/rho to
# e-fold.  The example motions hide at most 1e-6 to 1.4e-5 rho (growth_rtol times a spectral
# scale of about rho), two orders below; 1e-3 is reached where a nearly singular inertia
# makes the spectrum stiff: at the REMUS cruise 1e-9 (relative) inside the edge of positive
# kinetic energy, ||Z^T L Z||_F = 4.3e10 1/s against rho = 15 1/s.
RATE_RTOL = 1e-3


def hidden_growth(restricted: Array, scale: Array, growth_tol: Array, candidate: NDArray[np.bool_]) -> Array:
    """The largest growth rate (1/s), (N,), that the verdict's tolerances cannot tell from
    zero, at the points of ``candidate`` (NaN elsewhere).

    Each eigenvalue lambda is resolved to t(lambda) = min(growth_tol, CONDITIONED_RTOL
    kappa(lambda) ||Z^T L Z||_F): a real part beyond either bound is certain in sign
    (``conditioned_tols``).  A growth can hide only in an eigenvalue whose real part is
    within its t of zero, so the result is the largest t(lambda) over those (0 where every
    eigenvalue is certain in sign, as at an asymptotically stable point).  A well-conditioned
    eigenvalue is resolved far below growth_tol, a defective one only to growth_tol; where
    the eigenvectors cannot be computed, growth_tol.  ``scale`` is ||Z^T L Z||_F (N,) and
    ``growth_tol`` (N,) the tolerance before the conditioned rule.
    """
    out = np.full(restricted.shape[0], np.nan)
    idx = np.flatnonzero(candidate)
    if idx.size == 0 or restricted.shape[-1] == 0:
        out[idx] = 0.0
        return out
    for part in np.array_split(idx, max(1, idx.size // 4096)):
        try:
            w, x, y = _eig_and_inverse(restricted[part])
        except np.linalg.LinAlgError:
            out[part] = growth_tol[part]
            continue
        kappa = np.linalg.norm(x, axis=-2) * np.linalg.norm(y, axis=-1)
        bound = np.minimum(CONDITIONED_RTOL * kappa * scale[part, None], growth_tol[part, None])
        bound = np.where(np.isfinite(bound) & np.isfinite(w), bound, growth_tol[part, None])
        undecided = np.abs(w.real) <= bound
        out[part] = np.max(np.where(undecided, bound, 0.0), axis=-1)
    return out


def _eig_and_inverse(matrices: Array) -> tuple[NDArray[np.complex128], NDArray[np.complex128], NDArray[np.complex128]]:
    """Eigenvalues, right eigenvectors X and X^-1 (whose rows are the left ones, y^H) of
    stacked matrices; LinAlgError if any of them fails."""
    w, x = np.linalg.eig(matrices)
    return w, x, np.linalg.inv(x)


def _eigvals(matrices: Array) -> NDArray[np.complex128]:
    """Batched eigenvalues; a matrix LAPACK cannot handle gets NaNs instead of failing
    the whole batch (the pipeline then reports that point as failed)."""
    finite = np.all(np.isfinite(matrices), axis=(-2, -1))
    out = np.full(matrices.shape[:-1], np.nan + 0j)
    try:
        out[finite] = np.linalg.eigvals(matrices[finite])
    except np.linalg.LinAlgError:
        for i in np.flatnonzero(finite):
            try:
                out[i] = np.linalg.eigvals(matrices[i])
            except np.linalg.LinAlgError:
                pass
    return out


# Eigenvalues are listed in a canonical order, not LAPACK's (which depends on the BLAS
# kernel): by decreasing real part, then by decreasing imaginary part.  Real parts within
# ORDER_RTOL * max|lambda| of each other count as one for the ordering (the values are not
# changed), and so do an imaginary part and zero: round-off puts an on-axis eigenvalue's
# real part, or a real pair's imaginary part, on either side of zero, and near a defective
# eigenvalue it is of order sqrt(eps) |lambda| ~ 1.5e-8 |lambda|, well below this.
ORDER_RTOL = 1e-6


def canonical_order(eigenvalues: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """``eigenvalues`` (..., m) sorted along the last axis in the canonical order above
    (NaN padding last).  Eigenvalues equal to round-off may come in either order, but they
    are then equal at the accuracy they carry, so the list is."""
    if eigenvalues.shape[-1] < 2:
        return eigenvalues
    return np.take_along_axis(eigenvalues, canonical_indices(eigenvalues), axis=-1)


def canonical_indices(eigenvalues: NDArray[np.complex128]) -> NDArray[np.intp]:
    """The permutation (..., m) that ``canonical_order`` applies, so that eigenvectors can
    follow their eigenvalues."""
    if eigenvalues.shape[-1] < 2:
        return np.broadcast_to(np.arange(eigenvalues.shape[-1]), eigenvalues.shape).copy()
    finite = np.isfinite(eigenvalues)
    size = np.max(np.where(finite, np.abs(eigenvalues), 0.0), axis=-1, keepdims=True)
    floor = ORDER_RTOL * size
    re = np.where(finite, eigenvalues.real, -np.inf)
    im = np.where(finite, np.where(np.abs(eigenvalues.imag) <= floor, 0.0, eigenvalues.imag), -np.inf)
    by_re = np.argsort(-re, axis=-1, kind="stable")
    sorted_re = np.take_along_axis(re, by_re, axis=-1)
    gap = sorted_re[..., :-1] - sorted_re[..., 1:]
    breaks = ~(gap <= floor)                                       # inf - inf is NaN: a break
    group_sorted = np.concatenate([np.zeros(breaks.shape[:-1] + (1,), np.int64), np.cumsum(breaks, axis=-1)], -1)
    group = np.empty_like(group_sorted)
    np.put_along_axis(group, by_re, group_sorted, axis=-1)
    order = np.argsort(-im, axis=-1, kind="stable")                # within a group, by imaginary part
    return np.take_along_axis(order, np.argsort(np.take_along_axis(group, order, axis=-1), axis=-1,
                                                kind="stable"), axis=-1)


def orbit_dimension(mu: Array, rank_tol: float) -> NDArray[np.int64]:
    """Dimension of the coadjoint orbit through mu (Leonard 1997, Appendix A).

    leonard-9: 6 when P and Gamma are independent (generic), 4 when P || Gamma.
    kirchhoff-6: 4 when P != 0, 2 when P = 0 and Pi != 0, 0 at the origin.
    ``mu`` is in scaled coordinates, so ``rank_tol`` is dimensionless.
    """
    pi, p = mu[..., 0:3], mu[..., 3:6]
    if mu.shape[-1] == 9:
        gamma = mu[..., 6:9]
        cross = np.linalg.norm(np.cross(p, gamma), axis=-1)
        return np.where(cross > rank_tol * np.maximum(1.0, np.linalg.norm(p, axis=-1)), 6, 4)
    p_norm = np.linalg.norm(p, axis=-1)
    pi_norm = np.linalg.norm(pi, axis=-1)
    return np.where(p_norm > rank_tol, 4, np.where(pi_norm > rank_tol, 2, 0))


# Relative separation of two roots mu = lambda^2, in units of ||Z^T L Z||_F^2, below which
# ``even_spectrum`` leaves a point to LAPACK: near a collision (Krein or at zero) the roots
# of the characteristic polynomial are ill-conditioned.
CLUSTER_RTOL = 1e-6


def even_spectrum(restricted: Array) -> tuple[NDArray[np.complex128], Array, Array, NDArray[np.bool_]]:
    """The spectrum of a restricted Hamiltonian linearisation A (N, m, m), m = 4, 5 or 6,
    from its characteristic polynomial, which is even (eigenvalues come in pairs +-lambda;
    docs/physics.md, "Stability and the verdicts"): det(lambda I - A) = lambda^(m mod 2) q(lambda^2), q of degree k = m // 2.

    The roots mu_j of q are the eigenvalues of A^2 (each twice, plus a 0 for odd m), so
    the power sums of the mu_j are tr(A^(2i)) / 2, i = 1..k; Newton's identities turn them
    into the coefficients of q, solved in closed form (quadratic, or Cardano).  Costs three
    small matmuls instead of a nonsymmetric eigensolver.

    Returns the eigenvalues (N, m) (+-sqrt(mu_j), then 0 for odd m), the largest real part
    (N,), ||A||_F (N,), and ``clear`` (N,): False where the result may not match LAPACK's
    to the growth tolerance (non-finite, or two roots mu within ``CLUSTER_RTOL``
    ||A||_F^2 of each other); the caller computes those points with ``spectrum``.
    """
    m = restricted.shape[-1]
    k = m // 2
    scale = np.sqrt(np.einsum("nij,nij->n", restricted, restricted))
    b = restricted @ restricted
    s1 = 0.5 * np.einsum("nii->n", b)
    s2 = 0.5 * np.einsum("nij,nji->n", b, b)
    e1, e2 = s1, 0.5 * (s1 * s1 - s2)
    if k == 2:
        mu = _quadratic_roots(e1, e2)
        gap = np.abs(mu[:, 0] - mu[:, 1])
    else:
        s3 = 0.5 * np.einsum("nij,nji->n", b @ b, b)
        e3 = (e2 * s1 - e1 * s2 + s3) / 3.0
        mu = _cubic_roots(-e1, e2, -e3)
        gap = np.minimum(np.minimum(np.abs(mu[:, 0] - mu[:, 1]), np.abs(mu[:, 0] - mu[:, 2])),
                         np.abs(mu[:, 1] - mu[:, 2]))
    lam = np.sqrt(mu)
    parts = [lam, -lam] + ([np.zeros(mu.shape[:-1] + (1,), complex)] if m % 2 else [])
    eig = np.concatenate(parts, axis=-1)
    growth = np.max(np.abs(lam.real), axis=-1)
    clear = np.isfinite(growth) & np.isfinite(scale) & (gap > CLUSTER_RTOL * scale**2)
    return eig, growth, scale, clear


def _quadratic_roots(e1: Array, e2: Array) -> NDArray[np.complex128]:
    """Roots of mu^2 - e1 mu + e2, without cancellation (the larger root first)."""
    root = np.sqrt((0.25 * e1 * e1 - e2).astype(complex))
    big = 0.5 * e1 + np.where(e1 >= 0, 1.0, -1.0) * root
    small = np.where(big != 0, e2 / np.where(big != 0, big, 1.0), 0.0)
    return np.stack([big, small], axis=-1)


def _cubic_roots(a: Array, b: Array, c: Array) -> NDArray[np.complex128]:
    """Roots (N, 3) of mu^3 + a mu^2 + b mu + c by Cardano's formula in complex
    arithmetic, the cube root taken of the larger-magnitude branch (no cancellation)."""
    shift = a / 3.0
    p = b - a * shift
    q = (2.0 * shift * shift - b) * shift + c
    root = np.sqrt((0.25 * q * q + (p / 3.0) ** 3).astype(complex))
    w = -0.5 * q + np.where(q <= 0, 1.0, -1.0) * root
    cube = w ** (1.0 / 3.0)
    turns = np.exp(2j * np.pi / 3.0 * np.arange(3))
    c_k = cube[..., None] * turns
    safe = np.where(c_k != 0, c_k, 1.0)
    t = np.where(c_k != 0, c_k - (p[..., None] / 3.0) / safe, 0.0)
    return t - shift[..., None]
