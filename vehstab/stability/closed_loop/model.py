"""The closed loop's linear model at a batch of steady motions (docs/physics.md, "Actuators
and autopilots").

State x = (delta mu, e): the deviation of the reduced state mu = (Pi, P[, Gamma]) and the
extra states ``Control.extra_states`` (heading, depth, integrators, servos).  With the loops
broken at the actuators' commands (the plant):

    delta mu_dot = L delta mu + B_mu delta u,   e_dot = R x,   y = C x,

where L = D(Lambda grad H) + the force Jacobian (``dynamics.force_rows``, hydrodynamics
with its holding thrust) + dT/dmu (the shaping torque, in the Pi rows), B_mu the force per
unit command of each actuator at nu_e (``control.actuator_forces``), R the linearised
heading and depth rates and the integrated signals, and C the signals the gains use.  An
actuator with a servo (``Control.servos``) moves its force column from B to the columns of
its deflection delta, and its command drives the servo block instead (docs/physics.md,
"Servos"): first order delta_dot = W (u - delta), second order delta_ddot =
W^2 (u - delta) - 2 Z W delta_dot; so u stays the input, and a loop broken at u (the
margins) has the servo inside it.  The
law delta u = -G y closes it: A_closed = A_open - B G C.  Every command is zero at the
motion, so the motion stays the closed loop's equilibrium, and the thrust that holds it is
the forced system's.

The model is 9-D unless l = 0 and nothing in the controller depends on Gamma (then the 6-D
(Pi, P) system, as the dissipative layer uses).  With 9 dimensions |Gamma|^2 stays
conserved: ``restricted`` works on Z = diag(I6, Q, I_k), Q spanning Gamma's normal plane,
in balanced coordinates (the state's ``scaling.balanced_scales``; 1 rad for heading and
the angles, a (the length scale) for depth, the signal's scale times tau for an integrator).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics
from vehstab.physics.control import CARRIED, INTEGRAL_PREFIX, SERVO_PREFIX, SERVO_RATE_SUFFIX, STATE_SIGNALS, Control
from vehstab.physics.feedback import actuator_forces, carried_jacobian, shaping_torque_jacobian, state_signal_jacobian
from vehstab.physics.forces import SNAME_TO_BODY, Hydrodynamics
from vehstab.physics.mass_properties import MassProperties
from vehstab.physics.scaling import balanced_scales, force_rate, froude_time, motion_rate
from vehstab.stability.dissipative.layer import holding_forces, sphere_tangent_basis

Array = NDArray[np.float64]
_SIGNAL_SCALE = {"u": "speed", "v": "speed", "w": "speed", "p": "rate", "q": "rate", "r": "rate", "phi": "angle",
                 "theta": "angle", "psi": "angle", "z": "length"}


def model_dim(cg_offset: Array, control: Control) -> NDArray[np.int64]:
    """9 where l != 0 or the controller depends on Gamma, else 6."""
    return np.where((np.asarray(cg_offset) == 0) & (not control.uses_attitude), 6, 9)


@dataclass
class LinearModel:
    """The closed loop's linear model at N points of one dimension n (module docstring).

    ``a_open`` (N, s, s), ``b`` (N, s, n_actuators), ``c`` (N, n_signals, s), ``gains``
    (N, n_actuators, n_signals), s = n + len(extra); ``thrust`` (N, 6) the holding
    (X, Y, Z, K, M, N); ``scales`` (N, s) the balanced scales of x; ``rate`` (N,) the rate
    the verdict's ill-conditioning test compares with.
    """

    n: int
    extra: tuple[str, ...]
    signals: tuple[str, ...]
    a_open: Array
    b: Array
    c: Array
    gains: Array
    thrust: Array
    scales: Array
    gamma: Array | None          # Gamma_e (N, 3) in 9-D, for the restriction
    rate: Array                  # (N,) the motion's and its forces' own rate, 1/s (``scaling``)
    # tangent() and restricted_loop(k), made once (read-only): the verdict, the margins and
    # the modes each restrict with them.
    _made: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def _once(self, key: object, make: Callable[[], Any]) -> Any:
        if key not in self._made:
            value = make()
            for array in value if isinstance(value, tuple) else (value,):
                array.flags.writeable = False
            self._made[key] = value
        return self._made[key]

    @property
    def a_closed(self) -> Array:
        return self.a_open - self.b @ self.gains @ self.c

    def tangent(self) -> Array:
        """Z (N, s, s - 1) in 9-D (orthonormal basis of ker(0, 0, Gamma^T, 0)), identity in 6-D."""
        return self._once("tangent", self._tangent)

    def _tangent(self) -> Array:
        s = self.a_open.shape[-1]
        count = self.a_open.shape[0]
        if self.n == 6:
            return np.broadcast_to(np.eye(s), (count, s, s))
        z = np.zeros((count, s, s - 1))
        z[:, 0:6, 0:6] = np.eye(6)
        z[:, 6:9, 6:8] = sphere_tangent_basis(self.gamma)
        z[:, 9:, 8:] = np.eye(s - 9)
        return z

    def restricted(self, matrix: Array) -> Array:
        """Z^T D^-1 matrix D Z: a state matrix in balanced coordinates on the tangent space."""
        z = self.tangent()
        balanced = matrix * self.scales[:, None, :] / self.scales[:, :, None]
        return np.swapaxes(z, -1, -2) @ balanced @ z

    def restricted_input(self, column: Array) -> Array:
        """Z^T D^-1 b for input columns b (N, s) or (N, s, k), as ``restricted`` maps A."""
        z = self.tangent()
        if column.ndim == 2:
            return np.einsum("nsj,ns->nj", z, column / self.scales)
        return np.swapaxes(z, -1, -2) @ (column / self.scales[:, :, None])

    def restricted_output(self, row: Array) -> Array:
        """c D Z for output rows c (N, s): the same map on the other side.  With
        n = (0, 0, Gamma^T, 0) a left null vector of A and of B (nothing changes |Gamma|),
        c (sI - A)^-1 b = c D Z (sI - A_r)^-1 Z^T D^-1 b: the restricted loop is the loop."""
        return np.einsum("ns,nsj->nj", row * self.scales, self.tangent())

    def restricted_loop(self, actuator: int) -> tuple[Array, Array]:
        """(b, c) of the loop of ``actuator`` broken at its command, restricted: its input
        column (N, m) and its law row c = G_a C (N, m), u_a = -c x (the margins', the modes'
        and the delayed loops' one loop)."""
        return self._once(("loop", actuator), lambda: (
            self.restricted_input(self.b[:, :, actuator]),
            self.restricted_output(np.einsum("ns,nsx->nx", self.gains[:, actuator, :], self.c))))


def extra_scales(mp: MassProperties, extra: tuple[str, ...]) -> Array:
    """The balanced scales of the extra states (..., k): 1 rad for heading, a for depth, an
    integrator's signal scale times tau, 1 (rad, or unit command) for a servo's deflection and
    1/tau for its rate (module docstring)."""
    tau, a = froude_time(mp), mp.length_scale
    units = {"speed": a / tau, "rate": 1.0 / tau, "angle": np.ones_like(a), "length": a}
    cols = []
    for name in extra:
        if name.startswith(SERVO_PREFIX):
            cols.append(units["rate" if name.endswith(SERVO_RATE_SUFFIX) else "angle"])
            continue
        integral = name.startswith(INTEGRAL_PREFIX)
        base = name[len(INTEGRAL_PREFIX):] if integral else name
        cols.append(units[_SIGNAL_SCALE[base]] * (tau if integral else 1.0))
    return np.stack(cols, axis=-1) if cols else np.zeros(a.shape + (0,))


def linear_model(mp: MassProperties, mu: Array, control: Control, hydro: Hydrodynamics | None,
                 rho: Array, nu: Array | None = None) -> LinearModel:
    """The closed loop's linear model at N equilibria mu (N, n) of one dimension; ``nu`` (N, 6)
    the motions' own velocities (``dissipative.smoothness.points_nu``), else rebuilt from mu."""
    count, n = mu.shape
    extra, signals = control.extra_states, control.signals
    s = n + len(extra)
    a_open = np.zeros((count, s, s))
    a_open[:, :n, :n] = dynamics.jacobian(mp, mu)
    nu = dynamics.sname_velocities(mp, mu) if nu is None else nu
    thrust = np.zeros((count, 6))
    rate = motion_rate(mp, *dynamics.velocities(mp, mu))
    if hydro is not None:
        thrust, d_f = holding_forces(mp, hydro, rho, mu, nu)
        a_open[:, 0:6, 0:6] += dynamics.force_rows(mp, d_f)
        rate = np.maximum(rate, force_rate(mp, d_f))
    if control.shaping is not None:
        a_open[:, 0:3, :n] += shaping_torque_jacobian(control.shaping, mu)
    b = np.zeros((count, s, len(control.actuators)))
    _actuator_blocks(a_open, b, actuator_forces(control, hydro, rho, nu)[:, SNAME_TO_BODY, :], control, n)
    if n == 9:
        state_rows = state_signal_jacobian(mp, mu)                     # (N, 8, 9)
        carried_rows = carried_jacobian(mp, mu)                        # (N, 2, 9)
    else:
        state_rows = np.zeros((count, 8, 6))
        state_rows[:, 0:6, :] = dynamics.velocity_jacobian(mp)
        carried_rows = np.zeros((count, 2, 6))

    def row(signal: str) -> Array:
        """d(signal)/dx, (N, s)."""
        out = np.zeros((count, s))
        if signal in STATE_SIGNALS:
            out[:, :n] = state_rows[:, STATE_SIGNALS.index(signal), :]
        else:
            out[:, n + extra.index(signal)] = 1.0
        return out

    for j, name in enumerate(extra):                                  # e_dot = R x
        if name.startswith(SERVO_PREFIX):
            continue                                                  # set by _actuator_blocks
        if name in CARRIED:
            a_open[:, n + j, :n] = carried_rows[:, CARRIED.index(name), :]
        else:
            a_open[:, n + j, :] = row(name[len(INTEGRAL_PREFIX):])
    c = np.stack([row(signal) for signal in signals], axis=1) if signals else np.zeros((count, 0, s))
    d, _ = balanced_scales(mp, n)
    scales = np.concatenate([d, extra_scales(mp, extra)], axis=-1)
    gains = control.gain_matrix((count,))
    scales = _servo_scales(scales, a_open, gains @ c, control, n)
    return LinearModel(n, extra, signals, a_open, b, c, gains, thrust, scales,
                       mu[:, 6:9] if n == 9 else None, rate)


def _servo_scales(scales: Array, a_open: Array, law: Array, control: Control, n: int) -> Array:
    """``scales`` (N, s) with each servo's states balanced: the deflection's scale
    s_d with s_d^2 = W |G_j C D| / |F_j / D| (D the other states' scales, F_j the force
    column, G_j C the law's row), so that the servo's row, W G_j C D / s_d, and its column,
    F_j s_d / D, are of one size; a rate's scale is W s_d.  Otherwise the law's row grows
    like W |G_j C D|, and with it ||A||_F, the size the verdict's tolerances are relative
    to; balanced, ||A||_F grows only like W itself (the servo's own pole).  So the REMUS
    autopilot keeps its verdict up to W ~ 1e5 rad/s; at 1e6 the tolerance, growth_rtol
    ||A||_F, exceeds its slowest decay and the verdict is inconclusive (tests/test_servos.py).
    Where either side is zero (no loop, no lift at rest), the scale stays the unit one of
    ``extra_scales``."""
    count = a_open.shape[0]
    columns = control.servo_columns()
    if not columns:
        return scales
    scales = np.array(np.broadcast_to(scales, (count, a_open.shape[-1])))
    for j, k in columns.items():
        servo = control.actuators[j].servo
        w = np.broadcast_to(np.asarray(servo.bandwidth, float), (count,))
        i = n + k
        other = np.ones(scales.shape[-1], bool)
        other[n + k:n + k + servo.order] = False
        row = np.linalg.norm(law[:, j, :] * np.where(other, scales, 0.0), axis=-1)
        column = np.linalg.norm(a_open[:, :, i] / scales * other, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            s_d = np.sqrt(w * row / column)
        s_d = np.where(np.isfinite(s_d) & (s_d > 0), s_d, scales[:, i])
        scales[:, i] = s_d
        if servo.order == 2:
            scales[:, i + 1] = w * s_d
    return scales


def _actuator_blocks(a_open: Array, b: Array, forces: Array, control: Control, n: int) -> None:
    """Each actuator's force per unit deflection ``forces`` (N, 6, n_actuators), body order:
    into B where it follows its command at once, else into A's columns of its servo's
    deflection, with the servo block in A and its command column in B (module docstring)."""
    count = a_open.shape[0]
    columns = control.servo_columns()
    for j, act in enumerate(control.actuators):
        if j not in columns:
            b[:, 0:6, j] = forces[:, :, j]
            continue
        i = n + columns[j]
        w = np.broadcast_to(np.asarray(act.servo.bandwidth, float), (count,))
        a_open[:, 0:6, i] = forces[:, :, j]
        if act.servo.damping is None:                                 # delta_dot = W (u - delta)
            a_open[:, i, i] = -w
            b[:, i, j] = w
        else:                                                         # delta_ddot = W^2 (u - delta) - 2 Z W delta_dot
            z = np.broadcast_to(np.asarray(act.servo.damping, float), (count,))
            a_open[:, i, i + 1] = 1.0
            a_open[:, i + 1, i] = -w * w
            a_open[:, i + 1, i + 1] = -2.0 * z * w
            b[:, i + 1, j] = w * w
