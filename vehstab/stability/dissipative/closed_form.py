"""Closed-form cross-check of the dissipative verdict: Routh-Hurwitz for a cruise.

With coincident centres (l = 0), a cruise along b1 at speed U (Omega = 0, v = U e1), a
diagonal generalized inertia (M = diag(m_i), J = diag(I_i)) and forces whose Jacobian
dF/dnu at nu_e = (U, 0, 0, 0, 0, 0) does not couple the groups {u}, {v, r}, {w, q}, {p},
the linearisation of the 6-D system splits (docs/physics.md, "Hydrodynamic forces, fins and thrust"):

    m1 u_dot = X_u' u,                      I1 p_dot = K_p' p,
    m2 v_dot = Y_v' v + (Y_r' - m1 U) r,    I3 r_dot = ((m1 - m2) U + N_v') v + N_r' r,
    m3 w_dot = Z_w' w + (Z_q' + m1 U) q,    I2 q_dot = ((m3 - m1) U + M_w') w + M_q' q,

where X_u' = dX/du at nu_e etc. include every SNAME term and the fins (the ideal-fluid
parts come from P x Omega and Pi x Omega + P x v: the Munk moment (m1 - m2) U v).  Each
scalar equation is stable iff its coefficient is < 0; each 2x2 iff (Routh-Hurwitz)
trace < 0 and det > 0:

    -(m2 N_r' + I3 Y_v') > 0,   Y_v' N_r' > (Y_r' - m1 U)(N_v' + (m1 - m2) U),
    -(m3 M_q' + I2 Z_w') > 0,   Z_w' M_q' > (Z_q' + m1 U)(M_w' + (m3 - m1) U).

With Y_r' = N_v' = 0 the sway-yaw one is docs/physics.md's Y_v N_r > m1 (m2 - m1) U^2.
Conditions carry ids, so that notes and plots look them up by id.

Thresholds: a real root through zero (``THRESHOLD_FORMS``)
-----------------------------------------------------------
Routh-Hurwitz's last coefficient is a_n = det(-L): where it changes sign, a real
eigenvalue of the forced linearisation passes through zero.  For a translation along
+-b1 (Omega_e = 0, v_e = U e1, U != 0) that determinant factors under much weaker
hypotheses than the split above, l != 0 included; ``cruise_b1_zero_root`` is that factor,
a condition for ``vehstab boundary`` to solve for a threshold, not a verdict.

At lambda = 0 the linear equations are the steady ones.  With l != 0 (9-D) Gamma_e = +-e3
(the equilibrium's m g l Gamma x e3 = 0), so Gamma_dot = Gamma_e x dOmega = 0 forces
dp = dq = 0: dOmega = dr e3.  Gravity's moment m g l e3 x dGamma has no N component and
reaches only the K and M rows, where it fixes dGamma1, dGamma2 (m g l != 0): the roll
and pitch rows, the p and q columns, J, and the K_*, M_* derivatives drop out.  With
(Pi, P) = G (Omega, v), P_e = G[P, v] v_e = m1 U e1 when G[P2, u] = 0 (m_i = G's
diagonal), Pi_e x e3 dr has no N component, and dP2 = G[P2, r] dr + m2 dv when also
G[P2, w] = 0.  The X, Y, Z, N rows in (u, v, w, r) are then, with d = G[P2, r]
(= -Y_rdot, an added-mass coupling; 0 for Leonard's ellipsoid):

    X: X_u' du + X_w' dw + (...) dv + (...) dr,        Y: Y_v' dv + (Y_r' - m1 U) dr,
    Z: Z_u' du + Z_w' dw + (...) dv + (...) dr,        N: (N_v' + (m1 - m2) U) dv + (N_r' - d U) dr,

so long as dF/dnu has no Y_u', Y_w', N_u', N_w' (block triangular).  Hence

    det(-L) = c (m g l)^2 (X_u' Z_w' - X_w' Z_u') D,
    D = Y_v' (N_r' - d U) - (Y_r' - m1 U)(N_v' + (m1 - m2) U),   c != 0 (from det G),

and where the {u, w} factor is not zero, D changes sign exactly where a real root
crosses.  With d = 0 this is the sway-yaw-stiffness condition of the split, with the same
expression (``_sway_yaw_stiffness``); with l = 0 the split above applies instead (Gamma
drops out, roll and heave-pitch enter det(-L)), and this form does not.

A fin in the vertical plane adds the rank-one -K w w^T (w = (1, x), K = 1/2 rho S c_La
|U|) to the sway-yaw block, so D is affine in K (matrix determinant lemma; K^2 cancels):
D = D_0 - K w^T adj(A_0) w, with A_0 the block without that fin.  Fins alone (every other
entry of the block zero): D_0 = m1 (m1 - m2) U^2, w^T adj(A_0) w = U (m2 x - d), so

    S* = 2 m1 (m2 - m1) / (rho c_La (m2 |x| + d))        (x < 0, U > 0),

independent of U and of l; with d = 0 docs/fins.md's 2 m1 (m2 - m1) / (rho c_La |x| m2).
Any derivative's value, and a fin's area or lift slope, enters D affinely as well.  A fin
in the horizontal plane has no such threshold at l != 0: (w, q) feel gravity's pitch
stiffness, the determinant's factor X_u' Z_w' does not change sign with the elevator, and
its threshold is a Hopf crossing (a complex pair), which the last coefficient does not see.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics
from vehstab.physics.forces import FORCE_NAMES, VELOCITY_NAMES
from vehstab.physics.mass_properties import MassProperties
from vehstab.physics.scaling import froude_time
from vehstab.stability.closed_form import ClosedForm, ClosedFormCheck, Condition
from vehstab.stability.verdicts import Verdict

Array = NDArray[np.float64]


CRUISE_B1_CONDITIONS = (
    Condition("surge-damping", "-X_u' > 0 (surge)"),
    Condition("roll-damping", "-K_p' > 0 (roll)"),
    Condition("sway-yaw-damping", "-(m2 N_r' + I3 Y_v') > 0 (sway-yaw trace)"),
    Condition("sway-yaw-stiffness", "Y_v' N_r' > (Y_r' - m1 U)(N_v' + (m1 - m2) U) (sway-yaw determinant)"),
    Condition("heave-pitch-damping", "-(m3 M_q' + I2 Z_w') > 0 (heave-pitch trace)"),
    Condition("heave-pitch-stiffness", "Z_w' M_q' > (Z_q' + m1 U)(M_w' + (m3 - m1) U) (heave-pitch determinant)"),
)
# The decoupled groups of nu = (u, v, w, p, q, r): surge, roll, sway-yaw, heave-pitch.
_GROUPS = np.array([0, 2, 3, 1, 3, 2])
_FORCE_LENGTHS = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])    # N = kg m/s^2, N m = kg m^2/s^2
_SPEED_LENGTHS = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])    # m/s, rad/s


def _off_diagonal(m: Array) -> Array:
    return np.max(np.abs(m - np.eye(3) * np.diagonal(m, axis1=-2, axis2=-1)[..., None, :]), axis=(-2, -1))


def _decoupled(mp: MassProperties, dnu: Array, rtol: float) -> NDArray[np.bool_]:
    """Diagonal inverse inertia (B = 0, A and C diagonal) and dF/dnu within _GROUPS,
    compared in Froude units (forces by m a / tau^2, moments by m a^2 / tau^2, speeds by
    a / tau, rates by 1 / tau)."""
    a_diag = np.diagonal(mp.inv_a, axis1=-2, axis2=-1)
    c_diag = np.diagonal(mp.inv_c, axis1=-2, axis2=-1)
    diagonal = (_off_diagonal(mp.inv_a) <= rtol * np.max(a_diag, axis=-1)) & \
               (_off_diagonal(mp.inv_c) <= rtol * np.max(c_diag, axis=-1)) & \
               (np.max(np.abs(mp.inv_b), axis=(-2, -1)) <= rtol * np.sqrt(np.max(a_diag, -1) * np.max(c_diag, -1)))
    tau, a, m = froude_time(mp), mp.length_scale, mp.mass
    force = m[:, None] * a[:, None] ** _FORCE_LENGTHS / tau[:, None] ** 2
    speed = a[:, None] ** _SPEED_LENGTHS / tau[:, None]
    scaled = dnu * speed[:, None, :] / force[:, :, None]
    outside = _GROUPS[:, None] != _GROUPS[None, :]
    coupling = np.max(np.abs(np.where(outside, scaled, 0.0)), axis=(-2, -1))
    return diagonal & (coupling <= rtol * np.maximum(np.max(np.abs(scaled), axis=(-2, -1)), 1.0))


def _translation_b1(mp: MassProperties, mu: Array) -> tuple[NDArray[np.bool_], Array]:
    """Where the motion is a translation along b1 (u != 0, v, w and a Omega within 1e-12 |u|),
    and u."""
    omega, v = dynamics.velocities(mp, mu)
    u = v[:, 0]
    off = np.abs(v[:, 1]) + np.abs(v[:, 2]) + np.sum(np.abs(omega), axis=-1) * mp.length_scale
    return (u != 0) & (off <= 1e-12 * np.abs(u)), u


def _sway_yaw_stiffness(f: Callable[[str, str], Array], m1: Array, m2: Array, u: Array,
                        d: Array | float = 0.0) -> tuple[Array, Array]:
    """lhs, rhs of Y_v' (N_r' - d U) > (Y_r' - m1 U)(N_v' + (m1 - m2) U): the sway-yaw
    determinant, with ``f(row, col)`` = dF/dnu and d = G[P2, r] (0 in the split)."""
    return f("Y", "v") * (f("N", "r") - d * u), (f("Y", "r") - m1 * u) * (f("N", "v") + (m1 - m2) * u)


def _entry(dnu: Array) -> Callable[[str, str], Array]:
    return lambda row, col: dnu[:, FORCE_NAMES.index(row), VELOCITY_NAMES.index(col)]


def cruise_b1(mp: MassProperties, mu: Array, dnu: Array, structure_rtol: float) -> ClosedFormCheck:
    """Routh-Hurwitz for a cruise along b1 with l = 0 (module docstring); ``mu`` (N, n),
    ``dnu`` = dF/dnu (N, 6, 6) at the equilibria.  Evaluated only where l = 0 and the
    motion is a translation along b1, so that a 9-D batch costs nothing here."""
    n = mu.shape[0]
    lhs, rhs, scale = np.full((n, 6), np.nan), np.full((n, 6), np.nan), np.full((n, 6), np.nan)
    applies = np.zeros(n, bool)
    along, u = _translation_b1(mp, mu)
    idx = np.flatnonzero((mp.cg_offset == 0) & along)
    if idx.size == 0:
        return ClosedFormCheck(applies, lhs, rhs, scale)
    mp, dnu, u = mp.take(idx), dnu[idx], u[idx]
    applies[idx] = _decoupled(mp, dnu, structure_rtol)
    with np.errstate(divide="ignore", invalid="ignore"):
        m1, m2, m3 = np.moveaxis(1.0 / np.diagonal(mp.inv_c, axis1=-2, axis2=-1), -1, 0)
        i1, i2, i3 = np.moveaxis(1.0 / np.diagonal(mp.inv_a, axis1=-2, axis2=-1), -1, 0)
    f = _entry(dnu)
    zero = np.zeros(idx.size)
    sy_lhs, sy_rhs = _sway_yaw_stiffness(f, m1, m2, u)
    lhs[idx] = np.stack([-f("X", "u"), -f("K", "p"), -(m2 * f("N", "r") + i3 * f("Y", "v")),
                         sy_lhs, -(m3 * f("M", "q") + i2 * f("Z", "w")),
                         f("Z", "w") * f("M", "q")], axis=-1)
    rhs[idx] = np.stack([zero, zero, zero, sy_rhs, zero,
                         (f("Z", "q") + m1 * u) * (f("M", "w") + (m3 - m1) * u)], axis=-1)
    tau = froude_time(mp)
    scale[idx] = np.stack([m1 / tau, i1 / tau, m2 * i3 / tau, m2 * i3 / tau**2, m3 * i2 / tau, m3 * i2 / tau**2],
                          axis=-1)
    return ClosedFormCheck(applies, lhs, rhs, scale)


def _routh_hurwitz(form_id: str, conditions: tuple[Condition, ...], check) -> ClosedForm:
    # All conditions holding proves asymptotic stability; any failing, instability.
    return ClosedForm(form_id, conditions, check, Verdict.ASYMPTOTICALLY_STABLE)


CLOSED_FORMS: dict[str, ClosedForm] = {
    "routh-hurwitz-cruise-b1": _routh_hurwitz("routh-hurwitz-cruise-b1", CRUISE_B1_CONDITIONS, cruise_b1),
}

ZERO_ROOT_CONDITIONS = (
    Condition("sway-yaw-stiffness",
              "Y_v' (N_r' - d U) > (Y_r' - m1 U)(N_v' + (m1 - m2) U) (det(-L))"),
)
_P2, _R, _U, _W = 4, 2, 3, 5          # rows and columns of G in (Omega, v) order: P2; Omega3, v1, v3


def cruise_b1_zero_root(mp: MassProperties, mu: Array, dnu: Array, structure_rtol: float) -> ClosedFormCheck:
    """The sway-yaw factor D of det(-L) for a cruise along +-b1 with l != 0 (module
    docstring, "Thresholds"): where it changes sign a real root of the forced
    linearisation passes through zero.  Applies at 9-D points (m g l != 0) that translate
    along b1 with Gamma = +-e3, G[P2, u] = G[P2, w] = 0, dF/dnu without Y_u', Y_w', N_u',
    N_w' and a nonzero X_u' Z_w' - X_w' Z_u' (all in Froude units, to structure_rtol);
    the p, q columns, J and the K, M rows may be anything."""
    n = mu.shape[0]
    lhs, rhs, scale = np.full((n, 1), np.nan), np.full((n, 1), np.nan), np.full((n, 1), np.nan)
    applies = np.zeros(n, bool)
    if mu.shape[-1] != 9:
        return ClosedFormCheck(applies, lhs, rhs, scale)
    along, u = _translation_b1(mp, mu)
    gamma = mu[:, 6:9]
    vertical = np.abs(gamma[:, 0]) + np.abs(gamma[:, 1]) <= structure_rtol * np.abs(gamma[:, 2])
    idx = np.flatnonzero(along & vertical & (mp.mgl != 0) & np.isfinite(mp.mgl))
    if idx.size == 0:
        return ClosedFormCheck(applies, lhs, rhs, scale)
    mp, dnu, u = mp.take(idx), dnu[idx], u[idx]
    g = mp.inertia_matrix
    m1, m2, i3, d = g[:, _U, _U], g[:, _P2, _P2], g[:, _R, _R], g[:, _P2, _R]
    tau, a = froude_time(mp), mp.length_scale
    f = _entry(dnu)
    inertia_ok = np.maximum(np.abs(g[:, _P2, _U]), np.abs(g[:, _P2, _W])) <= structure_rtol * m2
    # Y_u', Y_w' (force per speed) in m / tau; N_u', N_w' (moment per speed) in m a / tau.
    unit = mp.mass / tau
    scaled = np.stack([f("X", "u"), f("X", "w"), f("Z", "u"), f("Z", "w"), f("Y", "v"), f("Y", "u"), f("Y", "w"),
                       f("N", "u") / a, f("N", "w") / a], axis=-1) / unit[:, None]
    size = np.maximum(np.max(np.abs(scaled), axis=-1), 1.0)
    forces_ok = np.max(np.abs(scaled[:, 5:]), axis=-1) <= structure_rtol * size
    det_uw = scaled[:, 0] * scaled[:, 3] - scaled[:, 1] * scaled[:, 2]
    uw_ok = np.abs(det_uw) > structure_rtol * np.maximum(np.abs(scaled[:, 0] * scaled[:, 3]),
                                                        np.abs(scaled[:, 1] * scaled[:, 2]))
    applies[idx] = inertia_ok & forces_ok & uw_ok & np.isfinite(det_uw)
    sy_lhs, sy_rhs = _sway_yaw_stiffness(f, m1, m2, u, d)
    lhs[idx, 0], rhs[idx, 0], scale[idx, 0] = sy_lhs, sy_rhs, m2 * i3 / tau**2
    return ClosedFormCheck(applies, lhs, rhs, scale)


# Conditions whose sign change is a threshold, not a verdict: ``vehstab boundary`` solves
# for their roots where no form of ``CLOSED_FORMS`` applies; ``analyze`` does not use them.
THRESHOLD_FORMS: dict[str, ClosedForm] = {
    "zero-root-cruise-b1": _routh_hurwitz("zero-root-cruise-b1", ZERO_ROOT_CONDITIONS, cruise_b1_zero_root),
}
