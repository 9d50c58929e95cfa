"""What a controller does (``physics.control`` says what it is): the shaping torque and its
derivatives, the actuators' forces per unit command, the signals of the law and their
derivatives, and the nonlinear closed loop.  Batched over leading axes; SI units (angles in
rad).  docs/physics.md, "Feedback that keeps the structure" and "Actuators and autopilots".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vehstab.physics.control import CARRIED, HEADING_RTOL, INTEGRAL_PREFIX, STATE_SIGNALS, Control, Shaping
from vehstab.physics.dynamics import Forcing, cross, vector_field, velocities
from vehstab.physics.forces import SNAME_TO_BODY, Hydrodynamics, components, fin_gain, stacked
from vehstab.physics.mass_properties import MassProperties, hat

Array = NDArray[np.float64]


# --------------------------------------------------------------------------- energy shaping


def heading_error(error: Array) -> Array:
    """A heading error (rad) wrapped to (-pi, pi]: a heading 350 deg past its set-point is
    10 deg short of it, and the law turns the short way.  The identity near 0, so the
    linearisation (and every margin) is unchanged."""
    return np.pi - np.mod(np.pi - error, 2.0 * np.pi)

def _mv(m: Array, x: Array) -> Array:
    """m x over the last axes: einsum on a batch of states, ``ndarray.dot`` on one (a
    simulation's call, where einsum's overhead doubles the cost; ``dynamics._mv`` says why)."""
    if x.ndim >= 2:
        return np.einsum("...ij,...j->...i", np.asarray(m, float), x)
    return np.asarray(m, float).dot(x)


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


def shaping_energy(shaping: Shaping, mu: Array) -> Array:
    """V + W = 1/2 P.K P + w.Gamma + 1/2 Gamma.W_q Gamma (J; W only in 9-D), (...): with H
    the shaped Hamiltonian H_c = H + V + W that the conservative closed loop conserves."""
    p = mu[..., 3:6]
    out = 0.5 * np.sum(p * _mv(shaping.kinetic, p), axis=-1)
    if mu.shape[-1] == 9:
        gamma = mu[..., 6:9]
        out = out + np.sum(gamma * (np.asarray(shaping.linear, float) + 0.5 * _mv(shaping.quadratic, gamma)), axis=-1)
    return out


def shaping_torque(shaping: Shaping, mu: Array) -> Array:
    """T = P x K P + Gamma x (w + W_q Gamma), (..., 3), N m (Gamma's term only in 9-D): the
    gradient's blocks (``shaping_gradient``) crossed with P and Gamma, without assembling it
    (a simulation calls this once per step of the field)."""
    p = mu[..., 3:6]
    torque = cross(p, _mv(shaping.kinetic, p))
    if mu.shape[-1] == 9:
        gamma = mu[..., 6:9]
        torque = torque + cross(gamma, np.asarray(shaping.linear, float) + _mv(shaping.quadratic, gamma))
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
    angles = _angles(mu[..., 6:9])
    return angles[..., 0], angles[..., 1]


def _angles(gamma: Array) -> Array:
    """(phi, theta) of ``attitude`` at the vertical Gamma, (..., 2): the closed loop's
    columns of them, on the components (theta by Gamma1 / |Gamma|, clipped to [-1, 1])."""
    g1, g2, g3 = components(gamma)
    sine = np.minimum(np.maximum(g1 / np.sqrt(g1 * g1 + g2 * g2 + g3 * g3), -1.0), 1.0)
    return stacked([np.arctan2(g2, g3), -np.arcsin(sine)], gamma.shape[:-1])


def heading_defined(mu: Array) -> NDArray[np.bool_]:
    """Where the heading exists: b1 not along gravity (Gamma2^2 + Gamma3^2 > HEADING_RTOL |Gamma|^2)."""
    gamma = mu[..., 6:9]
    return gamma[..., 1] ** 2 + gamma[..., 2] ** 2 > HEADING_RTOL * np.sum(gamma**2, axis=-1)


def carried_rates(mp: MassProperties, mu: Array) -> tuple[Array, Array]:
    """psi_dot = (q Gamma2 + r Gamma3) / (Gamma2^2 + Gamma3^2) (rad/s) and z_dot = Gamma.v
    (m/s, positive down)."""
    omega, v = velocities(mp, mu)
    return _carried(omega, v, mu[..., 6:9])


def _carried(omega: Array, v: Array, gamma: Array) -> tuple[Array, Array]:
    """``carried_rates`` at the velocities (Omega, v) and the vertical Gamma."""
    (_, q, r), (_, g2, g3) = components(omega), components(gamma)
    horizontal = g2 ** 2 + g3 ** 2
    return (q * g2 + r * g3) / horizontal, np.add.reduce(gamma * v, axis=-1)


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


def _column(signal: str, extra: tuple[str, ...]) -> int:
    """Where a signal's value sits in ``ClosedLoop.values``: (u v w p q r phi theta, extra states)."""
    return STATE_SIGNALS.index(signal) if signal in STATE_SIGNALS else len(STATE_SIGNALS) + extra.index(signal)


class ClosedLoop:
    """The nonlinear closed loop of one controller held at one set-point, prepared once for
    the many evaluations of a simulation (~10^5, on a single state, where numpy's per-call
    overhead dominates): the signals' places, the gains, limits and references, and the
    actuators' forces per unit command are bound here; ``rates`` is ``closed_loop_rates``.

    The law is u = -G (y - y_e - offset), clipped to each actuator's ``limit`` with
    ``saturate``: ``offset`` (n_signals,) steps the set-points, or a mapping {signal: step}
    names the steps (of signals the law uses, or integrates).  An integrator int_X
    integrates X's error to its set-point, X - X_e - offset_X (the offset of X, where the
    law uses X), so that a loop with integral action settles on a stepped set-point.  X_e is
    X's value in ``setpoint.values`` where the law uses X itself, else X at ``setpoint.mu``
    (0 for psi and z, whose set-point is the start).

    An actuator with a servo (``Control.servos``) applies its servo's deflection delta, an
    extra state, not the command: the servo is driven by the command (clipped at the limit
    with ``saturate``: it cannot be told to go beyond it), and its output deflection is
    clipped at the limit as well (a second-order servo can overshoot its command).

    A fin's force per unit deflection is k u|u| times a constant column and a torque
    actuator's is constant (``actuator_forces``), so both are taken from
    ``actuator_forces`` once, at u = 1 and at rest.  Batched over leading axes of the
    states (and of ``mp``, ``rho`` and ``thrust``); the control itself is a single one.
    """

    def __init__(self, mp: MassProperties, control: Control, hydro: Hydrodynamics | None, rho: ArrayLike,
                 thrust: ArrayLike, setpoint: Setpoint, offset: Array | Mapping[str, float] | None = None,
                 saturate: bool = False) -> None:
        signals, extra = control.signals, control.extra_states
        self.mp, self.control, self.shaping, self.saturate = mp, control, control.shaping, saturate
        self.forcing = None if hydro is None else Forcing(hydro, rho, thrust)
        self.names = STATE_SIGNALS + extra                  # the columns of ``values``
        self.extra = extra
        steps: dict[str, Any] = {}
        if isinstance(offset, Mapping):
            steps = dict(offset)
            offset = np.array([float(steps.get(s, 0.0)) for s in signals])
        elif offset is not None:
            offset = np.asarray(offset, dtype=float)
            steps = {s: offset[..., i] for i, s in enumerate(signals)}
        else:
            offset = np.zeros(len(signals))
        self.columns = np.array([_column(s, extra) for s in signals], dtype=np.intp)
        self.reference = np.asarray(setpoint.values, dtype=float) + offset
        # The heading error is an angle: the law turns the short way ((-180, 180] deg).
        self.headings = np.array([s == "psi" for s in signals], dtype=bool)
        self.gain = control.gain_matrix()
        self.limits = np.array([np.inf if a.limit is None else float(a.limit) for a in control.actuators])
        self.carried = tuple(s for s in extra if s in CARRIED)
        bases = [s[len(INTEGRAL_PREFIX):] for s in extra if s.startswith(INTEGRAL_PREFIX)]
        self.integrated = np.array([_column(b, extra) for b in bases], dtype=np.intp)
        self.integrated_headings = np.array([b == "psi" for b in bases], dtype=bool)
        self.angles = bool({"phi", "theta"} & (set(signals) | set(bases)))
        at_rest = None
        if any(b not in signals and b in STATE_SIGNALS for b in bases):
            omega, v = velocities(mp, np.asarray(setpoint.mu, dtype=float))
            at_rest = self._values(np.asarray(setpoint.mu, dtype=float), np.zeros(len(extra)), omega, v)
        refs = []
        for b in bases:
            if b in signals:
                refs.append(self.reference[..., signals.index(b)])
            else:
                steady = at_rest[..., STATE_SIGNALS.index(b)] if b in STATE_SIGNALS else np.zeros(())
                refs.append(steady + np.asarray(steps.get(b, 0.0), dtype=float))
        self.integrated_reference = np.stack(np.broadcast_arrays(*refs), axis=-1) if refs else np.zeros(0)
        columns = control.servo_columns()
        self.servo_actuators = np.array(sorted(columns), dtype=np.intp)
        self.servo_columns = np.array([len(STATE_SIGNALS) + columns[a] for a in sorted(columns)], dtype=np.intp)
        self.servos = tuple((a, columns[a], control.actuators[a].servo) for a in sorted(columns))
        self.rate_limits = {a: float(control.actuators[a].rate_limit) for a in sorted(columns)
                            if control.actuators[a].rate_limit is not None}
        # Without actuators or extra states the law does nothing: rates skips it.
        self.active = bool(control.actuators or extra)
        self.n = int(np.shape(setpoint.mu)[-1])
        # The law as its ~10^5 calls take it, each a few array operations: the errors of the
        # law's signals and of the integrators in one gather, then u = y (-G)^T.
        self.error_columns = np.concatenate([self.columns, self.integrated])
        lead = np.broadcast_shapes(self.reference.shape[:-1], self.integrated_reference.shape[:-1])
        self.error_reference = np.concatenate([np.broadcast_to(r, lead + r.shape[-1:]) for r in
                                               (self.reference, self.integrated_reference)], axis=-1)
        self.error_headings = np.concatenate([self.headings, self.integrated_headings])
        self.wraps = bool(self.error_headings.any())
        self.minus_gain_t = -self.gain.T
        self.torques = any(a.fin is None for a in control.actuators)
        self.b_fin = self.b_torque = None
        if control.actuators and (hydro is not None or all(a.fin is None for a in control.actuators)):
            unit = np.zeros(6)
            unit[0] = 1.0
            still = actuator_forces(control, hydro, rho, np.zeros(6))[..., SNAME_TO_BODY, :]
            self.b_torque = still
            self.b_fin = actuator_forces(control, hydro, rho, unit)[..., SNAME_TO_BODY, :] - still

    def _values(self, mu: Array, extra: Array, omega: Array, v: Array) -> Array:
        lead = v.shape[:-1]
        angles = _angles(mu[..., 6:9]) if self.angles else np.zeros(lead + (2,))
        extra = np.asarray(extra, dtype=float)
        return np.concatenate([v, omega, *(x if x.shape[:-1] == lead else np.broadcast_to(x, lead + x.shape[-1:])
                                           for x in (angles, extra))], axis=-1)

    def values(self, mu: Array, extra: Array) -> Array:
        """Every signal the law can use, (..., 8 + k) in the order of ``names``: u v w p q r
        (SNAME), phi and theta (rad; 0 in 6-D), then the extra states."""
        omega, v = velocities(self.mp, mu)
        return self._values(mu, extra, omega, v)

    def law(self, values: Array, saturate: bool | None = None) -> Array:
        """The commands -G (y - y_e - offset) at signal ``values`` (``values``), clipped at
        the limits with ``saturate`` (None: the loop's own setting), (..., n_actuators)."""
        return self._command(self._errors(values), saturate)

    def _errors(self, values: Array) -> Array:
        """y - y_e - offset of the law's signals, then each integrator's error (its rate),
        (..., n_signals + n_integrators), heading errors wrapped (``heading_error``)."""
        error = values.take(self.error_columns, axis=-1) - self.error_reference
        return np.where(self.error_headings, heading_error(error), error) if self.wraps else error

    def _command(self, errors: Array, saturate: bool | None = None) -> Array:
        """The law's commands from ``_errors``, clipped with ``saturate`` as ``law``'s."""
        u = errors[..., :self.columns.size].dot(self.minus_gain_t)
        clip = self.saturate if saturate is None else saturate
        return np.minimum(np.maximum(u, -self.limits), self.limits) if clip else u

    def applied(self, values: Array, u: Array, saturate: bool | None = None) -> Array:
        """What the actuators apply, (..., n_actuators): the command ``u``, or for an actuator
        with a servo its deflection (in ``values``), clipped at the limit with ``saturate``."""
        if not self.servos:
            return u
        shape = values.shape[:-1] + u.shape[-1:]
        out = u.copy() if u.shape == shape else np.array(np.broadcast_to(u, np.broadcast_shapes(u.shape, shape)))
        delta = values.take(self.servo_columns, axis=-1)
        clip = self.saturate if saturate is None else saturate
        if clip:
            limit = self.limits[self.servo_actuators]
            delta = np.minimum(np.maximum(delta, -limit), limit)
        out[..., self.servo_actuators] = delta
        return out

    def _servo_rates(self, extra: Array, u: Array) -> list[Array]:
        """The servos' state rates, as components (``forces.components``): W (u - delta), or
        delta_dot and W^2 (u - delta) - 2 Z W delta_dot.  With a ``rate_limit`` R and
        ``saturate``, delta_dot is clipped to [-R, R] (a second-order servo's rate state stops
        growing outward at the bound, so it does not wind up)."""
        states, commands = components(extra), components(u)
        parts = []
        for a, k, servo in self.servos:
            w, delta = float(servo.bandwidth), states[k]
            bound = self.rate_limits.get(a) if self.saturate else None
            if servo.damping is None:
                rate = w * (commands[a] - delta)
                parts.append(rate if bound is None else np.minimum(np.maximum(rate, -bound), bound))
            else:
                rate = states[k + 1]
                accel = w * w * (commands[a] - delta) - 2.0 * float(servo.damping) * w * rate
                if bound is not None:
                    accel = np.where((abs(rate) >= bound) & (np.sign(accel) == np.sign(rate)), 0.0, accel)
                    rate = np.minimum(np.maximum(rate, -bound), bound)
                parts += [rate, accel]
        return parts

    def servo_rates(self, mu: Array, extra: Array) -> Array:
        """Each servo's deflection rate delta_dot before any rate limit, (..., n_servos) in the
        order of ``servos`` (the simulation's record of when a rate limit was active)."""
        u = self.law(self.values(mu, extra))
        out = []
        for a, k, servo in self.servos:
            out.append(float(servo.bandwidth) * (u[..., a] - extra[..., k]) if servo.damping is None
                       else extra[..., k + 1])
        return np.stack(out, axis=-1) if out else np.zeros(np.shape(mu)[:-1] + (0,))

    def commands(self, mu: Array, extra: Array) -> Array:
        """The actuator commands (..., n_actuators): rad for fins, N m per unit for torques."""
        return self.law(self.values(mu, extra))

    def rates(self, mu: Array, extra: Array, delayed: Mapping[int, Array] | None = None) -> tuple[Array, Array, Array]:
        """(mu_dot, extra_dot, commands) at states mu (..., n) and extra states (..., k);
        ``delayed``: actuator index -> the command it receives now (its law's command of T
        ago, for an actuator with a delay), in place of the law's present one."""
        x_dot, u = self._rates(mu, extra, delayed)
        n = np.shape(mu)[-1]
        return x_dot[..., :n], x_dot[..., n:], u

    def state_rates(self, x: Array, delayed: Mapping[int, Array] | None = None) -> tuple[Array, Array]:
        """(x_dot, commands) of x = (mu, extra) (..., n + k): ``rates`` without splitting x_dot,
        the right-hand side a simulation integrates."""
        return self._rates(x[..., :self.n], x[..., self.n:], delayed)

    def _rates(self, mu: Array, extra: Array, delayed: Mapping[int, Array] | None) -> tuple[Array, Array]:
        omega, v = velocities(self.mp, mu)
        mu_dot = vector_field(self.mp, mu, self.forcing, (omega, v))        # a new array
        if self.shaping is not None:
            mu_dot[..., 0:3] += shaping_torque(self.shaping, mu)
        lead = mu_dot.shape[:-1]
        if not self.active:
            return mu_dot, np.zeros(lead + (0,))
        values = self._values(mu, extra, omega, v)
        errors = self._errors(values)
        u = self._command(errors)
        if delayed:
            u = np.array(u)
            for j, command in delayed.items():
                u[..., j] = command
        if self.control.actuators:
            if self.b_fin is None:
                raise ValueError("a fin actuator needs the hydrodynamics its fin belongs to")
            act = self.applied(values, u)
            speed = components(v)[0]
            force = (speed * abs(speed))[..., None] * _mv(self.b_fin, act)
            mu_dot[..., 0:6] += force + _mv(self.b_torque, act) if self.torques else force
        if not self.extra:
            return mu_dot, u
        parts = [mu_dot]
        if self.carried:
            psi_dot, z_dot = _carried(omega, v, mu[..., 6:9])
            parts.append(stacked([{"psi": psi_dot, "z": z_dot}[c] for c in self.carried], lead))
        if self.integrated.size:
            parts.append(errors[..., self.columns.size:])
        if self.servos:
            parts.append(stacked(self._servo_rates(np.asarray(extra, dtype=float), u), lead))
        return np.concatenate([p if p.shape[:-1] == lead else np.broadcast_to(p, lead + p.shape[-1:])
                               for p in parts], axis=-1), u


def commands(mp: MassProperties, mu: Array, extra: Array, control: Control, setpoint: Setpoint,
             offset: Array | None = None, saturate: bool = False) -> Array:
    """The actuator commands -G (y - y_e - offset) (rad for fins, N m per unit for
    torques), clipped to each actuator's ``limit`` with ``saturate``; ``offset`` (n_signals,)
    steps a set-point."""
    return ClosedLoop(mp, control, None, 0.0, 0.0, setpoint, offset, saturate).commands(mu, extra)


def closed_loop_rates(mp: MassProperties, mu: Array, extra: Array, control: Control, hydro: Hydrodynamics | None,
                      rho: ArrayLike, thrust: ArrayLike, setpoint: Setpoint, offset: Array | None = None,
                      saturate: bool = False) -> tuple[Array, Array, Array]:
    """The nonlinear closed loop: (mu_dot, extra_dot, commands) of the physical vehicle
    (``dynamics.vector_field`` with its hydrodynamics and holding thrust), the shaping torque
    computed from the state, and the actuators driven by the law (module docstring;
    ``ClosedLoop`` for the set-point, its steps and the integrators).  This is the physical
    field plus the torque law, not the shaped Hamiltonian: the two agree
    (tests/test_closed_loop.py), which checks the equivalence."""
    return ClosedLoop(mp, control, hydro, rho, thrust, setpoint, offset, saturate).rates(mu, extra)
