"""Conserved quantities: the Casimirs and the momentum integrals of symmetries.

Every conserved quantity here is a quadratic polynomial g(mu) = 1/2 mu.Q mu + q.mu, so
its gradient is Q mu + q and its Hessian the constant Q.  ``scaled`` gives gradients and
Hessians in the per-component scaled coordinates of the stability tests
(mu = d * mu_scaled, each g divided by its natural size).

Casimirs (physics.md): leonard-9 has P.Gamma, |P|^2, |Gamma|^2; kirchhoff-6 has Pi.P and
|P|^2.  Symmetry integrals: Pi_i when the vehicle is axisymmetric about b_i (m_j = m_k and
I_j = I_k); with l != 0 only b3 qualifies, since gravity breaks the others.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.mass_properties import MassProperties

Array = NDArray[np.float64]

# Relative difference below which two mass or inertia entries count as equal when
# detecting an axis of symmetry.  Documented in the tolerances of every result.
SYMMETRY_RTOL = 1e-9


@dataclass(frozen=True)
class Integral:
    """A conserved quadratic g(mu) = 1/2 mu.Q mu + q.mu on R^n."""

    name: str
    quad: Array      # (n, n)
    lin: Array       # (n,)
    casimir: bool


def _block_pair(n: int, i: int, j: int, weight: float = 1.0) -> Array:
    q = np.zeros((n, n))
    q[3 * i:3 * i + 3, 3 * j:3 * j + 3] += weight * np.eye(3)
    q[3 * j:3 * j + 3, 3 * i:3 * i + 3] += weight * np.eye(3)
    return q


def casimirs(n: int) -> tuple[Integral, ...]:
    """The Casimir functions of the model with state dimension n (6 or 9)."""
    zero = np.zeros(n)
    if n == 6:
        return (Integral("Pi.P", _block_pair(6, 0, 1), zero, True),
                Integral("|P|^2", _block_pair(6, 1, 1), zero, True))
    return (Integral("P.Gamma", _block_pair(9, 1, 2), zero, True),
            Integral("|P|^2", _block_pair(9, 1, 1), zero, True),
            Integral("|Gamma|^2", _block_pair(9, 2, 2), zero, True))


def sub_casimirs(n: int) -> tuple[Integral, ...]:
    """Pi.P and Pi.Gamma (leonard-9): conserved only on the invariant set P || Gamma, so
    never part of a certificate; used for the evidence on that set (stability.leaf)."""
    zero = np.zeros(n)
    return (Integral("Pi.P", _block_pair(9, 0, 1), zero, True),
            Integral("Pi.Gamma", _block_pair(9, 0, 2), zero, True))


def momentum_integral(n: int, axis: int) -> Integral:
    """Pi_(axis+1), conserved when the vehicle is axisymmetric about that axis."""
    lin = np.zeros(n)
    lin[axis] = 1.0
    return Integral(f"Pi{axis + 1}", np.zeros((n, n)), lin, False)


def symmetry_axes(mp: MassProperties, n: int, rtol: float = SYMMETRY_RTOL) -> NDArray[np.bool_]:
    """(..., 3) mask of body axes b_i about which the vehicle is axisymmetric.

    Pi_i is conserved when H is invariant under rotations about b_i, i.e. when the
    generalized inertia G = [[J, D], [D^T, M]] commutes with diag(hat(e_i), hat(e_i)),
    the generator of those rotations (``mass_properties.rotation_asymmetry``, computed
    once per vehicle): every entry of the commutator within ``rtol``
    (``Tolerances.symmetry_rtol``) of its block's scale.  In Leonard's diagonal case this
    is m_j = m_k and I_j = I_k.  In 9-D (l != 0) only b3 counts: gravity's potential
    -m g l Gamma.e3 is invariant about b3 alone.
    """
    out = mp.rotation_asymmetry <= rtol
    if n == 9:
        out = out.copy()
        out[..., :2] = False
    return out


def conserved_set(n: int, axes: tuple[bool, bool, bool]) -> tuple[Integral, ...]:
    """Casimirs plus the momentum integrals of the given symmetry axes."""
    return casimirs(n) + tuple(momentum_integral(n, i) for i in range(3) if axes[i])


def stack(integrals: tuple[Integral, ...]) -> tuple[Array, Array]:
    """Q of shape (K, n, n) and q of shape (K, n)."""
    return np.stack([g.quad for g in integrals]), np.stack([g.lin for g in integrals])


def values(integrals: tuple[Integral, ...], mu: Array) -> Array:
    """g_k(mu), shape (..., K)."""
    quad, lin = stack(integrals)
    return 0.5 * np.einsum("...i,kij,...j->...k", mu, quad, mu) + mu @ lin.T


def gradients(integrals: tuple[Integral, ...], mu: Array) -> Array:
    """Columns grad g_k(mu), shape (..., n, K)."""
    quad, lin = stack(integrals)
    return np.einsum("kij,...j->...ik", quad, mu) + lin.T


def reference_sizes(integrals: tuple[Integral, ...], d: Array) -> Array:
    """The natural size of each g_k at scales d (..., n): max_ij |Q_ij| d_i d_j, or
    max_i |q_i| d_i for a linear one; shape (..., K)."""
    quad, lin = stack(integrals)
    q_size = np.max(np.abs(quad)[None] * (d[..., None, :, None] * d[..., None, None, :]).reshape(
        d.shape[:-1] + (1,) + (d.shape[-1],) * 2), axis=(-2, -1))
    l_size = np.max(np.abs(lin) * d[..., None, :], axis=-1)
    return np.maximum(q_size, l_size)


def scaled(integrals: tuple[Integral, ...], mu: Array, d: Array) -> tuple[Array, Array]:
    """Gradients (..., n, K) of g_k / size_k with respect to mu / d, and the sizes (..., K).

    The Hessian of g_k / size_k in those coordinates is Q_k * outer(d, d) / size_k; callers
    form combinations sum_k c_k Q_k first and multiply by outer(d, d) once.
    """
    sizes = reference_sizes(integrals, d)
    return d[..., :, None] * gradients(integrals, mu) / sizes[..., None, :], sizes
