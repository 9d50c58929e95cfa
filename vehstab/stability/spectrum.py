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
