"""What a controller does (``physics.control`` says what it is): the shaping torque and its
derivatives, the actuators' forces per unit command, the signals of the law and their
derivatives, and the nonlinear closed loop.  Batched over leading axes; SI units (angles in
rad).  docs/physics.md, "Feedback that keeps the structure" and "Actuators and autopilots".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vehstab.physics.control import HEADING_RTOL, INTEGRAL_PREFIX, STATE_SIGNALS, Control, Shaping
from vehstab.physics.dynamics import cross, velocities
from vehstab.physics.forces import Hydrodynamics, fin_gain
from vehstab.physics.mass_properties import MassProperties, hat

Array = NDArray[np.float64]


# --------------------------------------------------------------------------- energy shaping

def _mv(m: Array, x: Array) -> Array:
    return np.einsum("...ij,...j->...i", np.asarray(m, float), x)


def shaping_gradient(shaping: Shaping, mu: Array) -> Array:
    """grad (V + W) = (0, K P, w + W_q Gamma) (the last block only in 9-D), (..., n)."""
    p = mu[..., 3:6]
    parts = [np.zeros_like(p), _mv(shaping.kinetic, p)]
    if mu.shape[-1] == 9:
        parts.append(np.broadcast_to(np.asarray(shaping.linear, float), p.shape) + _mv(shaping.quadratic, mu[..., 6:9]))
    return np.concatenate(parts, axis=-1)


def shaping_hessian(shaping: Shaping, n: int, shape: tuple[int, ...]) -> Array:
    """Hess (V + W) = blockdiag(0, K, W_q) (the last block only in 9-D), (shape, n, n)."""
    out = np.zeros(shape + (n, n))
    out[..., 3:6, 3:6] = np.asarray(shaping.kinetic, float)
    if n == 9:
        out[..., 6:9, 6:9] = np.asarray(shaping.quadratic, float)
    return out


def shaping_torque(shaping: Shaping, mu: Array) -> Array:
    """T = P x K P + Gamma x (w + W_q Gamma), (..., 3), N m (Gamma's term only in 9-D)."""
    grad = shaping_gradient(shaping, mu)
    torque = cross(mu[..., 3:6], grad[..., 3:6])
    if mu.shape[-1] == 9:
        torque = torque + cross(mu[..., 6:9], grad[..., 6:9])
    return torque


def shaping_torque_jacobian(shaping: Shaping, mu: Array) -> Array:
    """dT/dmu, (..., 3, n): dT/dP = P^ K - (K P)^, dT/dGamma = Gamma^ W_q - (w + W_q Gamma)^
    (d(a x b) = a^ db - b^ da), dT/dPi = 0."""
    n = mu.shape[-1]
    grad = shaping_gradient(shaping, mu)
    k = np.asarray(shaping.kinetic, float)
    out = np.zeros(np.broadcast_shapes(mu.shape[:-1], k.shape[:-2]) + (3, n))
    out[..., :, 3:6] = hat(mu[..., 3:6]) @ k - hat(grad[..., 3:6])
    if n == 9:
        out[..., :, 6:9] = hat(mu[..., 6:9]) @ np.asarray(shaping.quadratic, float) - hat(grad[..., 6:9])
    return out


# --------------------------------------------------------------------------- actuators

def actuator_forces(control: Control, hydro: Hydrodynamics | None, rho: ArrayLike, nu: Array) -> Array:
    """The body force and moment (X, Y, Z, K, M, N) per unit command of each actuator at the
    velocities nu, (..., 6, n_actuators), in N (m) per rad or per unit command."""
    nu = np.asarray(nu, float)
    out = np.zeros(nu.shape[:-1] + (6, len(control.actuators)))
    for j, act in enumerate(control.actuators):
        if act.fin is None:
            out[..., 3:6, j] = np.asarray(act.torque, float)
            continue
        fin = hydro.fins[act.fin]
        k = fin_gain(fin, rho, deflection=True)
        x = np.asarray(fin.x, float)
        lift = k * nu[..., 0] * np.abs(nu[..., 0])
        if fin.plane == "vertical":            # Y = -k u|u| delta, N = x Y
            out[..., 1, j], out[..., 5, j] = -lift, -x * lift
        else:                                   # Z = +k u|u| delta, M = -x Z
            out[..., 2, j], out[..., 4, j] = lift, -x * lift
    return out


# --------------------------------------------------------------------------- signals

def attitude(mu: Array) -> tuple[Array, Array]:
    """Roll phi = atan2(Gamma2, Gamma3) and pitch theta = -asin(Gamma1), rad (Gamma: the
    downward vertical in the body frame)."""
    gamma = mu[..., 6:9]
    norm = np.linalg.norm(gamma, axis=-1)
    return np.arctan2(gamma[..., 1], gamma[..., 2]), -np.arcsin(np.clip(gamma[..., 0] / norm, -1.0, 1.0))


def heading_defined(mu: Array) -> NDArray[np.bool_]:
    """Where the heading exists: b1 not along gravity (Gamma2^2 + Gamma3^2 > HEADING_RTOL |Gamma|^2)."""
    gamma = mu[..., 6:9]
    return gamma[..., 1] ** 2 + gamma[..., 2] ** 2 > HEADING_RTOL * np.sum(gamma**2, axis=-1)


def carried_rates(mp: MassProperties, mu: Array) -> tuple[Array, Array]:
    """psi_dot = (q Gamma2 + r Gamma3) / (Gamma2^2 + Gamma3^2) (rad/s) and z_dot = Gamma.v
    (m/s, positive down)."""
    omega, v = velocities(mp, mu)
    gamma = mu[..., 6:9]
    horizontal = gamma[..., 1] ** 2 + gamma[..., 2] ** 2
    psi_dot = (omega[..., 1] * gamma[..., 1] + omega[..., 2] * gamma[..., 2]) / horizontal
    return psi_dot, np.sum(gamma * v, axis=-1)


def state_signal_jacobian(mp: MassProperties, mu: Array) -> Array:
    """d(u, v, w, p, q, r, phi, theta)/dmu at 9-D states mu, (..., 8, 9): the velocities
    through dnu/d(Pi, P), the angles through Gamma
    (dphi = (Gamma3 dGamma2 - Gamma2 dGamma3) / (Gamma2^2 + Gamma3^2),
    dtheta = -dGamma1 / sqrt(|Gamma|^2 - Gamma1^2) on |Gamma| = 1)."""
    from vehstab.physics.dynamics import velocity_jacobian

    gamma = mu[..., 6:9]
    out = np.zeros(np.broadcast_shapes(mu.shape[:-1], mp.batch_shape) + (8, 9))
    out[..., 0:6, 0:6] = velocity_jacobian(mp)
    horizontal = gamma[..., 1] ** 2 + gamma[..., 2] ** 2
    out[..., 6, 7], out[..., 6, 8] = gamma[..., 2] / horizontal, -gamma[..., 1] / horizontal
    out[..., 7, 6] = -1.0 / np.sqrt(horizontal)
    return out


def carried_jacobian(mp: MassProperties, mu: Array) -> Array:
    """d(psi_dot, z_dot)/dmu at 9-D states, (..., 2, 9), from ``carried_rates``."""
    from vehstab.physics.dynamics import velocity_jacobian

    omega, v = velocities(mp, mu)
    gamma = mu[..., 6:9]
    g2, g3 = gamma[..., 1], gamma[..., 2]
    horizontal = g2**2 + g3**2
    num = omega[..., 1] * g2 + omega[..., 2] * g3
    dnu = velocity_jacobian(mp)                          # rows u v w p q r, columns (Pi, P)
    out = np.zeros(np.broadcast_shapes(mu.shape[:-1], mp.batch_shape) + (2, 9))
    out[..., 0, 0:6] = (g2[..., None] * dnu[..., 4, :] + g3[..., None] * dnu[..., 5, :]) / horizontal[..., None]
    out[..., 0, 7] = omega[..., 1] / horizontal - 2.0 * num * g2 / horizontal**2
    out[..., 0, 8] = omega[..., 2] / horizontal - 2.0 * num * g3 / horizontal**2
    out[..., 1, 0:6] = np.einsum("...i,...ij->...j", gamma, dnu[..., 0:3, :])
    out[..., 1, 6:9] = v
    return out


# --------------------------------------------------------------------------- the nonlinear closed loop

@dataclass(frozen=True)
class Setpoint:
    """Where the law holds a motion: the steady state mu_e (n,) and the signals' steady
    values y_e (``Control.signals``; an integral's is 0, psi's and z's the start's)."""

    mu: Array
    values: Array


def signal_values(mp: MassProperties, mu: Array, extra: Array, control: Control) -> Array:
    """The signals of the law (``Control.signals``) at state mu (..., n) and extra states
    (..., k) (``Control.extra_states``), SI units (..., n_signals)."""
    omega, v = velocities(mp, mu)
    nu = np.concatenate([v, omega], axis=-1)
    phi, theta = attitude(mu) if mu.shape[-1] == 9 else (np.zeros(mu.shape[:-1]),) * 2
    state = {**{name: nu[..., k] for k, name in enumerate(STATE_SIGNALS[:6])}, "phi": phi, "theta": theta}
    names = control.extra_states
    cols = [state[s] if s in state else extra[..., names.index(s)] for s in control.signals]
    return np.stack(cols, axis=-1) if cols else np.zeros(mu.shape[:-1] + (0,))


def commands(mp: MassProperties, mu: Array, extra: Array, control: Control, setpoint: Setpoint,
             offset: Array | None = None, saturate: bool = False) -> Array:
    """The actuator commands -G (y - y_e - offset) (rad for fins, N m per unit for
    torques), clipped to each actuator's ``limit`` with ``saturate``; ``offset`` (n_signals,)
    steps a set-point."""
    y = signal_values(mp, mu, extra, control) - setpoint.values
    if offset is not None:
        y = y - offset
    u = -np.einsum("...as,...s->...a", control.gain_matrix(), y)
    if saturate:
        limits = np.array([np.inf if a.limit is None else a.limit for a in control.actuators])
        u = np.clip(u, -limits, limits)
    return u


def closed_loop_rates(mp: MassProperties, mu: Array, extra: Array, control: Control, hydro: Hydrodynamics | None,
                      rho: ArrayLike, thrust: ArrayLike, setpoint: Setpoint, offset: Array | None = None,
                      saturate: bool = False) -> tuple[Array, Array, Array]:
    """The nonlinear closed loop: (mu_dot, extra_dot, commands) of the physical vehicle
    (``dynamics.vector_field`` with its hydrodynamics and holding thrust), the shaping torque
    computed from the state, and the actuators driven by the law (module docstring).  This
    is the physical field plus the torque law, not the shaped Hamiltonian: the two agree
    (tests/test_closed_loop.py), which checks the equivalence."""
    from vehstab.physics.dynamics import Forcing, vector_field

    n = mu.shape[-1]
    forcing = None if hydro is None else Forcing(hydro, rho, thrust)
    mu_dot = vector_field(mp, mu, forcing)
    if control.shaping is not None:
        mu_dot = mu_dot.copy()
        mu_dot[..., 0:3] += shaping_torque(control.shaping, mu)
    u = commands(mp, mu, extra, control, setpoint, offset, saturate)
    if control.actuators:
        omega, v = velocities(mp, mu)
        forces = np.einsum("...fa,...a->...f", actuator_forces(control, hydro, rho, np.concatenate([v, omega], -1)), u)
        from vehstab.physics.forces import SNAME_TO_BODY

        mu_dot = mu_dot.copy()
        mu_dot[..., 0:6] += forces[..., SNAME_TO_BODY]
    names = control.extra_states
    rates = []
    if names:
        psi_dot, z_dot = carried_rates(mp, mu) if n == 9 else (np.zeros(mu.shape[:-1]),) * 2
        y = signal_values(mp, mu, extra, control) - setpoint.values
        for name in names:
            if name == "psi":
                rates.append(psi_dot)
            elif name == "z":
                rates.append(z_dot)
            else:
                rates.append(y[..., control.signals.index(name[len(INTEGRAL_PREFIX):])])
    extra_dot = np.stack(rates, axis=-1) if rates else np.zeros(mu.shape[:-1] + (0,))
    return mu_dot, extra_dot, u
