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


def motion_rate(mp: MassProperties, omega: Array, v: Array) -> Array:
    """The motion's own rate rho (1/s), (...): the largest of

    * |v| / a, the time a body length takes to pass (a the largest semiaxis),
    * |Omega|, the spin, and
    * sqrt(|m g l| / min(I1, I2)), the pendulum frequency of the CG offset about the
      horizontal axis with the smaller inertia (I_i the diagonal of J: body plus added
      inertia).

    These are the rates the steady motion imposes on its perturbations, read off the
    motion and the diagonal of the generalized inertia alone, never its inverse.  So they
    do not notice a nearly singular inertia: next to the edge of positive kinetic energy
    the effective roll inertia I1 - (m l)^2 / m2 tends to 0 and the linearisation gains a
    roll mode of ~(l* - l)^-1/2 rad/s, which sets ||Z^T L Z||_F and every tolerance scaled
    by it, while rho stays at the motion's own scale.  The verdict layers compare what
    their tolerances could hide with rho (``stability.spectrum.RATE_RTOL``).
    """
    a = mp.length_scale
    translation = np.sqrt(np.sum(v * v, axis=-1)) / a
    spin = np.sqrt(np.sum(omega * omega, axis=-1))
    with np.errstate(divide="ignore", invalid="ignore"):
        pendulum = np.sqrt(np.abs(mp.mgl) / np.min(mp.inertia_diag[..., 0:2], axis=-1))
    return np.maximum(np.maximum(translation, spin), np.where(mp.mgl != 0, pendulum, 0.0))


def force_rate(mp: MassProperties, d_f: Array) -> Array:
    """The rate scale (1/s), (...), of the forces beyond the ideal fluid: ||W||_F with
    W_ij = (dF/dnu)_ij / sqrt(g_i g_j), g the diagonal of the generalized inertia in SNAME
    order (m1, m2, m3, I1, I2, I3): the damping rates -X_u / m1, -N_r / I3, ... and the
    fins' |u| k / m_i, with their couplings.  With ``motion_rate``, the forced system's own
    rate."""
    g = np.concatenate([mp.mass_diag, mp.inertia_diag], axis=-1)
    root = np.sqrt(g)
    w = d_f / (root[..., :, None] * root[..., None, :])
    return np.sqrt(np.einsum("...ij,...ij->...", w, w))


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
