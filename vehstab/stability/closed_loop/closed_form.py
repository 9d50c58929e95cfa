"""Closed forms of the shaped closed loop: Leonard's Theorem 2 with energy shaping.

Translation along a horizontal axis b_k (k = 1 or 2, j the other one) with l != 0,
Gamma = e3, no spin, Leonard's structure of the generalized inertia, and diagonal shaping
K = diag(k1, k2, k3), w = (0, 0, -c), W_q = diag(q1, q2, q3) (docs/physics.md, "Feedback
that keeps the structure").  At the motion the Pi directions are not constrained by the
Casimirs, and minimising them out of the second variation of H_c - sum lambda_i C_i
leaves the Schur complement of A in the inverse inertia, which is M^-1 exactly: the
shaped masses 1/m_i + k_i are exact for the certificate, although C != M^-1 for l != 0.
With the pitch and roll stiffnesses g_p = m g l + c + q_k - q3 and g_r = m g l + c + q_j - q3,
kappa = k_j - k_k, n = 1/m_j - 1/m_k + kappa and P_k = m_k U:

* certificate iff (yaw) kappa > 1/m_k - 1/m_j, (pitch) g_p > P_k^2 (1/m_k + k_k - 1/m3 - k3)
  and (roll) g_r > 0;
* spectrum: pitch s^2 = -A_jj [g_p - P_k^2 (1/m_k + k_k - 1/m3 - k3)], and roll-sway-yaw
  a s^4 + b s^2 + c0 = 0 with a = I3 (m_j I_k - m^2 l^2),
  b = g_r m_j I3 + U^2 [(m_k - m_j)(m_k I_k - m^2 l^2) + m_k^2 kappa (m_j I_k - m^2 l^2)],
  c0 = g_r U^2 m_k^2 m_j n: spectrally stable iff the pitch condition holds and either
  g_r > 0 and n > 0 (then certified) or g_r < 0, n < 0, b > 0 and b^2 > 4 a c0 (a
  gyroscopic window: stable, not certified).

Derived by the verification engineer and checked here on 300 random vehicles, gains and
both axes: certificate and spectral verdict agree everywhere, spectra to 4e-13
(tests/test_closed_loop.py repeats a part of it).  In the protocol of ``closed_form``:
yaw and roll are sufficient, pitch both, and the three conditions of the quartic
(g_r n > 0, b > 0, b^2 > 4 a c0) necessary; they hold automatically where the certificate does.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.control import Shaping
from vehstab.physics.dynamics import velocities
from vehstab.physics.mass_properties import MassProperties
from vehstab.stability.closed_form import ClosedForm, ClosedFormCheck, Condition
from vehstab.stability.ideal.theorems import _component, axial_axis, leonard_structure
from vehstab.stability.verdicts import Verdict

Array = NDArray[np.float64]
_DIAGONAL_RTOL = 1e-12


def _diagonal(m: Array) -> Array:
    """The diagonal of (..., 3, 3) and whether the rest is zero (relative to it)."""
    diag = np.diagonal(m, axis1=-2, axis2=-1)
    off = np.max(np.abs(m - diag[..., None, :] * np.eye(3)), axis=(-2, -1))
    return diag, off <= _DIAGONAL_RTOL * np.maximum(np.max(np.abs(diag), axis=-1), np.finfo(float).tiny)


def shaped_theorem_2(mp: MassProperties, mu: Array, shaping: Shaping, symmetry_rtol: float) -> ClosedFormCheck:
    """The conditions of the module docstring at 9-D equilibria mu (N, 9)."""
    count = mu.shape[0]
    shape = (count,)
    kin, kin_ok = _diagonal(np.broadcast_to(np.asarray(shaping.kinetic, float), shape + (3, 3)))
    quad, quad_ok = _diagonal(np.broadcast_to(np.asarray(shaping.quadratic, float), shape + (3, 3)))
    w = np.broadcast_to(np.asarray(shaping.linear, float), shape + (3,))
    vertical = np.abs(w[:, 0]) + np.abs(w[:, 1]) <= _DIAGONAL_RTOL * np.maximum(np.abs(w[:, 2]), np.finfo(float).tiny)
    axis = axial_axis(mp, mu)
    k = np.where(axis == 1, 1, 0)
    j = 1 - k
    omega, v = velocities(mp, mu)
    no_spin = np.linalg.norm(omega, axis=-1) * mp.length_scale <= 1e-12 * np.linalg.norm(v, axis=-1)
    m_k, m_j, m3 = _component(mp.mass_diag, k), _component(mp.mass_diag, j), mp.mass_diag[:, 2]
    i_k, i3 = _component(mp.inertia_diag, k), mp.inertia_diag[:, 2]
    k_k, k_j, k3 = _component(kin, k), _component(kin, j), kin[:, 2]
    q_k, q_j, q3 = _component(quad, k), _component(quad, j), quad[:, 2]
    speed = _component(v, k)
    p_k = m_k * speed
    applies = ((mp.cg_offset != 0) & ((axis == 0) | (axis == 1)) & (p_k != 0) & no_spin & kin_ok & quad_ok
               & vertical & leonard_structure(mp, symmetry_rtol))
    extra = mp.mgl - w[:, 2]                                   # m g l + c, c = -w3
    g_p, g_r = extra + q_k - q3, extra + q_j - q3
    kappa = k_j - k_k
    n = 1.0 / m_j - 1.0 / m_k + kappa
    ml2 = (mp.mass * mp.cg_offset) ** 2
    a = i3 * (m_j * i_k - ml2)
    b = g_r * m_j * i3 + speed**2 * ((m_k - m_j) * (m_k * i_k - ml2) + m_k**2 * kappa * (m_j * i_k - ml2))
    c0 = g_r * speed**2 * m_k**2 * m_j * n
    moment = mp.mass * mp.gravity * mp.length_scale
    b_scale = np.maximum.reduce([np.abs(g_r * m_j * i3), speed**2 * np.abs((m_k - m_j) * (m_k * i_k - ml2)),
                                 speed**2 * np.abs(m_k**2 * kappa * (m_j * i_k - ml2)), moment * m_j * i3])
    lhs = np.stack([kappa, g_p, g_r, g_r * n, b, b**2], axis=-1)
    rhs = np.stack([1.0 / m_k - 1.0 / m_j, p_k**2 * (1.0 / m_k + k_k - 1.0 / m3 - k3), np.zeros(count),
                    np.zeros(count), np.zeros(count), 4.0 * a * c0], axis=-1)
    scale = np.stack([1.0 / m_k, np.maximum(moment, p_k**2 / m_k), moment, moment / m_k, b_scale, b_scale**2],
                     axis=-1)
    return ClosedFormCheck(applies, lhs, rhs, scale)


SHAPED_THEOREMS: dict[str, ClosedForm] = {form.id: form for form in (
    ClosedForm("shaped-theorem2", (
        Condition("yaw", "k_j - k_k > 1/m_k - 1/m_j (the shaped masses: not the longer horizontal axis)", "sufficient"),
        Condition("pitch", "m g l + c + q_k - q3 > (1/m_k + k_k - 1/m3 - k3) P_k^2 (pitch)"),
        Condition("roll", "m g l + c + q_j - q3 > 0 (roll stiffness)", "sufficient"),
        Condition("roll-yaw", "(m g l + c + q_j - q3)(1/m_j - 1/m_k + k_j - k_k) > 0 (roll-sway-yaw: c0 > 0)",
                  "necessary"),
        Condition("gyroscopic", "b > 0 (roll-sway-yaw quartic)", "necessary"),
        Condition("gyroscopic-discriminant", "b^2 > 4 a c0 (roll-sway-yaw quartic)", "necessary"),
    ), shaped_theorem_2, Verdict.LYAPUNOV_STABLE, Verdict.SPECTRALLY_STABLE),
)}
