"""Closed-form cross-check of the dissipative verdict: Routh-Hurwitz for a cruise.

With coincident centres (l = 0), a cruise along b1 at speed U (Omega = 0, v = U e1), a
diagonal generalized inertia (M = diag(m_i), J = diag(I_i)) and forces whose Jacobian
dF/dnu at nu_e = (U, 0, 0, 0, 0, 0) does not couple the groups {u}, {v, r}, {w, q}, {p},
the linearisation of the 6-D system splits (physics.md, "Beyond the ideal fluid"):

    m1 u_dot = X_u' u,                      I1 p_dot = K_p' p,
    m2 v_dot = Y_v' v + (Y_r' - m1 U) r,    I3 r_dot = ((m1 - m2) U + N_v') v + N_r' r,
    m3 w_dot = Z_w' w + (Z_q' + m1 U) q,    I2 q_dot = ((m3 - m1) U + M_w') w + M_q' q,

where X_u' = dX/du at nu_e etc. include every SNAME term and the fins (the ideal-fluid
parts come from P x Omega and Pi x Omega + P x v: the Munk moment (m1 - m2) U v).  Each
scalar equation is stable iff its coefficient is < 0; each 2x2 iff (Routh-Hurwitz)
trace < 0 and det > 0:

    -(m2 N_r' + I3 Y_v') > 0,   Y_v' N_r' > (Y_r' - m1 U)(N_v' + (m1 - m2) U),
    -(m3 M_q' + I2 Z_w') > 0,   Z_w' M_q' > (Z_q' + m1 U)(M_w' + (m3 - m1) U).

With Y_r' = N_v' = 0 the sway-yaw one is physics.md's Y_v N_r > m1 (m2 - m1) U^2.
Conditions carry ids, so that notes and plots look them up by id.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics
from vehstab.physics.mass_properties import MassProperties
from vehstab.stability.scaling import froude_time

Array = NDArray[np.float64]

# Codes shared with ``dissipative.DISSIPATIVE_CODES`` (unstable 0, inconclusive 1, stable 2).
_UNSTABLE, _INCONCLUSIVE, _STABLE = 0, 1, 2


@dataclass(frozen=True)
class Condition:
    """One condition lhs > rhs of a closed form: its id and its display text."""

    id: str
    expr: str


@dataclass(frozen=True)
class ClosedFormCheck:
    """A closed form over N points: where it applies, and each condition's sides."""

    applies: NDArray[np.bool_]
    lhs: Array            # (N, c)
    rhs: Array            # (N, c)
    scale: Array          # (N, c), the natural size of each condition's terms


@dataclass(frozen=True)
class ClosedForm:
    """A registered closed form: its conditions and the function that evaluates them."""

    conditions: tuple[Condition, ...]
    check: Callable[..., ClosedFormCheck]

    def __call__(self, mp: MassProperties, mu: Array, dnu: Array, structure_rtol: float) -> ClosedFormCheck:
        return self.check(mp, mu, dnu, structure_rtol)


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


def cruise_b1(mp: MassProperties, mu: Array, dnu: Array, structure_rtol: float) -> ClosedFormCheck:
    """Routh-Hurwitz for a cruise along b1 with l = 0 (module docstring); ``mu`` (N, n),
    ``dnu`` = dF/dnu (N, 6, 6) at the equilibria.  Evaluated only where l = 0 and the
    motion is a translation along b1, so that a 9-D batch costs nothing here."""
    n = mu.shape[0]
    lhs, rhs, scale = np.full((n, 6), np.nan), np.full((n, 6), np.nan), np.full((n, 6), np.nan)
    applies = np.zeros(n, bool)
    omega, v = dynamics.velocities(mp, mu)
    u = v[:, 0]
    off = np.abs(v[:, 1]) + np.abs(v[:, 2]) + np.sum(np.abs(omega), axis=-1) * mp.length_scale
    idx = np.flatnonzero((mp.cg_offset == 0) & (u != 0) & (off <= 1e-12 * np.abs(u)))
    if idx.size == 0:
        return ClosedFormCheck(applies, lhs, rhs, scale)
    mp, dnu, u = mp.take(idx), dnu[idx], u[idx]
    applies[idx] = _decoupled(mp, dnu, structure_rtol)
    with np.errstate(divide="ignore", invalid="ignore"):
        m1, m2, m3 = np.moveaxis(1.0 / np.diagonal(mp.inv_c, axis1=-2, axis2=-1), -1, 0)
        i1, i2, i3 = np.moveaxis(1.0 / np.diagonal(mp.inv_a, axis1=-2, axis2=-1), -1, 0)
    f = lambda row, col: dnu[:, "XYZKMN".index(row), "uvwpqr".index(col)]      # noqa: E731
    zero = np.zeros(idx.size)
    lhs[idx] = np.stack([-f("X", "u"), -f("K", "p"), -(m2 * f("N", "r") + i3 * f("Y", "v")),
                         f("Y", "v") * f("N", "r"), -(m3 * f("M", "q") + i2 * f("Z", "w")),
                         f("Z", "w") * f("M", "q")], axis=-1)
    rhs[idx] = np.stack([zero, zero, zero, (f("Y", "r") - m1 * u) * (f("N", "v") + (m1 - m2) * u), zero,
                         (f("Z", "q") + m1 * u) * (f("M", "w") + (m3 - m1) * u)], axis=-1)
    tau = froude_time(mp)
    scale[idx] = np.stack([m1 / tau, i1 / tau, m2 * i3 / tau, m2 * i3 / tau**2, m3 * i2 / tau, m3 * i2 / tau**2],
                          axis=-1)
    return ClosedFormCheck(applies, lhs, rhs, scale)


CLOSED_FORMS: dict[str, ClosedForm] = {
    "routh-hurwitz-cruise-b1": ClosedForm(CRUISE_B1_CONDITIONS, cruise_b1),
}


def closed_form_verdicts(check: ClosedFormCheck, rtol: float) -> tuple[NDArray[np.int8], NDArray[np.bool_]]:
    """Verdict codes and, per condition, whether it holds strictly.

    Any condition strictly false: unstable (a real root crosses, or a pair with positive
    real part); all strictly true: asymptotically stable; else (an equality)
    inconclusive.
    """
    size = np.maximum(np.maximum(np.abs(check.lhs), np.abs(check.rhs)), np.abs(check.scale))
    with np.errstate(invalid="ignore"):
        equal = np.abs(check.lhs - check.rhs) <= rtol * size
    holds = (check.lhs > check.rhs) & ~equal
    fails = (check.lhs < check.rhs) & ~equal
    codes = np.full(check.applies.shape, _INCONCLUSIVE, dtype=np.int8)
    codes[np.all(holds, axis=-1)] = _STABLE
    codes[np.any(fails, axis=-1)] = _UNSTABLE
    return codes, holds
