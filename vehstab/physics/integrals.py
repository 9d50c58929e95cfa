"""Conserved quantities: the Casimirs and the momentum integrals of symmetries.

Every conserved quantity here is a quadratic polynomial g(mu) = 1/2 mu.Q mu + q.mu, so
its gradient is Q mu + q and its Hessian the constant Q.  ``scaled`` gives gradients and
Hessians in the per-component scaled coordinates of the stability tests
(mu = d * mu_scaled, each g divided by its natural size).

Casimirs (docs/physics.md, "Casimirs and symmetry integrals"): leonard-9 has P.Gamma,
|P|^2, |Gamma|^2; kirchhoff-6 has Pi.P and |P|^2.  Symmetry integrals: Pi_i when the vehicle is axisymmetric about b_i (m_j = m_k and
I_j = I_k); with l != 0 only b3 qualifies, since gravity breaks the others.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.dynamics import cross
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


def sparse_gradients(integrals: tuple[Integral, ...], mu: Array) -> Array:
    """``gradients`` (Q_k mu + q_k) over the nonzero entries of Q_k only, (..., n, K):
    the same numbers (up to the sign of a zero) without the dense (K, n, n) contraction."""
    out = np.zeros(mu.shape + (len(integrals),))
    for k, g in enumerate(integrals):
        rows, cols = np.nonzero(g.quad)
        for r, c in zip(rows.tolist(), cols.tolist()):
            out[..., r, k] += g.quad[r, c] * mu[..., c]
        out[..., k] += g.lin
    return out


def reference_sizes(integrals: tuple[Integral, ...], d: Array) -> Array:
    """The natural size of each g_k at scales d (..., n): max_ij |Q_ij| d_i d_j, or
    max_i |q_i| d_i for a linear one; shape (..., K).

    Only the nonzero entries of Q_k and q_k are visited (the products are >= 0, so the
    zeros never decide the maximum): the same numbers, bit for bit, as the maximum over
    the whole (n, n) array, without an (N, K, n, n) temporary.  A non-finite scale gives
    NaN, as 0 * inf does in the dense form.
    """
    out = np.zeros(d.shape[:-1] + (len(integrals),))
    for k, g in enumerate(integrals):
        rows, cols = np.nonzero(g.quad)
        if rows.size:
            out[..., k] = np.max(np.abs(g.quad[rows, cols]) * (d[..., rows] * d[..., cols]), axis=-1)
        (lin,) = np.nonzero(g.lin)
        if lin.size:
            out[..., k] = np.maximum(out[..., k], np.max(np.abs(g.lin[lin]) * d[..., lin], axis=-1))
    return np.where(np.all(np.isfinite(d), axis=-1)[..., None], out, np.nan)


def hessian_norms(integrals: tuple[Integral, ...], d: Array) -> Array:
    """||Q_k * outer(d, d)||_F over the nonzero entries of Q_k, shape (..., K): the
    Frobenius norm of each Hessian in the coordinates mu / d."""
    out = np.zeros(d.shape[:-1] + (len(integrals),))
    for k, g in enumerate(integrals):
        rows, cols = np.nonzero(g.quad)
        if rows.size:
            out[..., k] = np.sqrt(np.sum((g.quad[rows, cols] * (d[..., rows] * d[..., cols])) ** 2, axis=-1))
    return out


def dense_reference_sizes(integrals: tuple[Integral, ...], d: Array) -> Array:
    """``reference_sizes`` over the whole dense (n, n) arrays: its definition, kept for
    the test that shows the sparse form gives the same numbers."""
    quad, lin = stack(integrals)
    q_size = np.max(np.abs(quad)[None] * (d[..., None, :, None] * d[..., None, None, :]).reshape(
        d.shape[:-1] + (1,) + (d.shape[-1],) * 2), axis=(-2, -1))
    l_size = np.max(np.abs(lin) * d[..., None, :], axis=-1)
    return np.maximum(q_size, l_size)


def _unit(x: Array) -> Array:
    return x / np.sqrt(np.einsum("...i,...i->...", x, x))[..., None]


def has_closed_kernel(integrals: tuple[Integral, ...]) -> bool:
    """Whether ``closed_kernel`` applies: leonard-9's Casimirs plus momentum integrals."""
    names = [g.name for g in integrals]
    return names[:3] == ["P.Gamma", "|P|^2", "|Gamma|^2"] and all(n.startswith("Pi") for n in names[3:])


def closed_kernel(integrals: tuple[Integral, ...], mu: Array, d: Array) -> Array:
    """Orthonormal basis (..., 9, 9 - K) of ker G^T for leonard-9's conserved set, in the
    coordinates mu / d, in closed form (no SVD); valid where P is not parallel to Gamma.

    The scaled gradients span (0, d_P*Gamma, d_G*P), (0, d_P*P, 0), (0, 0, d_G*Gamma) and
    e_i in the Pi block for each momentum integral Pi_i.  Writing p = d_P*P, g = d_P*Gamma
    (P block) and p' = d_G*P, g' = d_G*Gamma (Gamma block), the complement is spanned by
    the Pi axes without a momentum integral, (0, x, 0) with x = p x g, (0, 0, y) with
    y = g' x p', and (0, a u, b w) with u = x x p (the part of g normal to p),
    w = y x g' (the part of p' normal to g') and (a, b) ~ (w.p', -u.g): orthogonal to
    every gradient and to each other, by construction.  It spans the same space as the
    trailing left singular vectors of G (``vehstab.pipeline.analysis``'s general path).
    """
    pi_axes = [i for i in range(3) if f"Pi{i + 1}" not in {g.name for g in integrals[3:]}]
    m = len(pi_axes) + 3
    z = np.zeros(mu.shape[:-1] + (9, m))
    for col, axis in enumerate(pi_axes):
        z[..., axis, col] = 1.0
    z[..., 3:9, m - 3:] = casimir_kernel_block(mu, d)
    return z


def casimir_kernel_block(mu: Array, d: Array) -> Array:
    """The (P, Gamma) block Z' (..., 6, 3) of ``closed_kernel``: columns (x, 0), (0, y)
    and (a u, b w)."""
    d_p, d_g = d[..., 3:6], d[..., 6:9]
    p, g = d_p * mu[..., 3:6], d_p * mu[..., 6:9]
    p2, g2 = d_g * mu[..., 3:6], d_g * mu[..., 6:9]
    x = _unit(cross(p, g))
    y = _unit(cross(g2, p2))
    u = _unit(cross(x, p))
    w = _unit(cross(y, g2))
    ab = _unit(np.stack([np.einsum("...i,...i->...", w, p2), -np.einsum("...i,...i->...", u, g)], axis=-1))
    z = np.zeros(mu.shape[:-1] + (6, 3))
    z[..., 0:3, 0] = x
    z[..., 3:6, 1] = y
    z[..., 0:3, 2] = ab[..., :1] * u
    z[..., 3:6, 2] = ab[..., 1:] * w
    return z


def scaled(integrals: tuple[Integral, ...], mu: Array, d: Array) -> tuple[Array, Array]:
    """Gradients (..., n, K) of g_k / size_k with respect to mu / d, and the sizes (..., K).

    The Hessian of g_k / size_k in those coordinates is Q_k * outer(d, d) / size_k; callers
    form combinations sum_k c_k Q_k first and multiply by outer(d, d) once.
    """
    sizes = reference_sizes(integrals, d)
    return d[..., :, None] * gradients(integrals, mu) / sizes[..., None, :], sizes
