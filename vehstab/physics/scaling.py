"""Scaled, dimensionless coordinates for the stability tests.

Eigenvalues do not depend on coordinates, but tolerances, ranks and definiteness margins
need numbers of comparable size.  With the vehicle's mass m, its largest semiaxis a and
the Froude time tau = sqrt(a / g), the state is scaled by

    Pi_ref = m a^2 / tau,   P_ref = m a / tau,   Gamma_ref = 1,

and energies by E_ref = m a^2 / tau^2.  Under the Froude scaling of lengths by s (speed
by sqrt(s), spin by 1/sqrt(s), g fixed) the scaled state is unchanged, so every
dimensionless margin is too.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics, integrals
from vehstab.physics.control import Shaping
from vehstab.physics.feedback import shaping_gradient, shaping_hessian, shaping_torque_jacobian
from vehstab.physics.mass_properties import MassProperties

Array = NDArray[np.float64]


def froude_time(mp: MassProperties) -> Array:
    """tau = sqrt(a / g), in s."""
    return np.sqrt(mp.length_scale / mp.gravity)


def state_scales(mp: MassProperties, n: int) -> tuple[Array, Array]:
    """Per-coordinate scales d (..., n) and the energy scale E_ref (...), SI units."""
    tau = froude_time(mp)
    a, m = mp.length_scale, mp.mass
    blocks = [m * a**2 / tau, m * a / tau, np.ones_like(m)][: n // 3]
    d = np.repeat(np.stack(blocks, axis=-1), 3, axis=-1)
    return d, m * a**2 / tau**2


def balanced_scales(mp: MassProperties, n: int) -> tuple[Array, Array]:
    """Per-component scales for the stability tests, d (..., n), and E_ref = m g a (...).

    Pi_i,ref = sqrt(I_i E_ref), P_i,ref = sqrt(m_i E_ref), Gamma_ref = 1: every direction
    of the kinetic energy then has the same size (the Hessian of H has entries ~1).  The
    block scales of ``state_scales`` leave a slender body's roll entries a factor
    (a_max/a_min)^2 too large; that non-normality swamps the growth tolerance and hides
    real growth (a 1:1e3 needle's yaw instability).  Unlike ``state_scales`` these differ
    within a block, so the conserved quantities must be transformed with them
    (``vehstab.physics.integrals.scaled``).  Froude scaling leaves them invariant too.
    """
    energy = mp.mass * mp.gravity * mp.length_scale
    blocks = [np.sqrt(mp.inertia_diag * energy[..., None]), np.sqrt(mp.mass_diag * energy[..., None]),
              np.ones_like(mp.mass_diag)][: n // 3]
    return np.concatenate(blocks, axis=-1), energy


def scaled_pieces(mp: MassProperties, mu: Array, group: tuple, shaping: Shaping | None = None) -> dict:
    """Everything the stability tests need at a batch (N, n) sharing a conserved set, in
    the balanced coordinates of ``balanced_scales``: scales ``d``, ``e_ref`` and ``dd`` =
    d d^T; the Jacobian ``jac``, ``grad_h`` and ``hess_h`` of H; the conserved gradients'
    sizes, Hessians ``quad`` and SVD ``u, s, vt`` (``integrals.scaled``).  One copy for
    the pipeline's general path and the per-point modes.

    With ``shaping`` (``control.Shaping``), H is the shaped Hamiltonian H_c = H + V + W and
    the Jacobian that of the physical field plus the shaping torque (docs/physics.md,
    "Feedback that keeps the structure"): the same bracket and Casimirs."""
    n = mu.shape[-1]
    d, e_ref = balanced_scales(mp, n)
    dd = d[:, :, None] * d[:, None, :]
    grads, sizes = integrals.scaled(group, mu, d)                     # (N, n, K), (N, K)
    u, s, vt = np.linalg.svd(grads, full_matrices=True)
    jac, grad, hess = dynamics.jacobian(mp, mu), dynamics.gradient(mp, mu), dynamics.hessian(mp, n)
    if shaping is not None:
        jac[..., 0:3, :] += shaping_torque_jacobian(shaping, mu)
        grad = grad + shaping_gradient(shaping, mu)
        hess = hess + shaping_hessian(shaping, n, hess.shape[:-2])
    return dict(d=d, e_ref=e_ref, dd=dd, sizes=sizes, quad=integrals.stack(group)[0], u=u, s=s, vt=vt,
                jac=jac * d[:, None, :] / d[:, :, None], grad_h=grad * d / e_ref[:, None],
                hess_h=hess * dd / e_ref[:, None, None])
