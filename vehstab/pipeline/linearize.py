"""The linear model of a steady motion in the coordinates control engineers use
(``vehstab linearize``).

States: the deviations of the body velocities (u v w p q r, m/s and rad/s), of roll and
pitch (phi, theta, rad; 9-D models only), then heading psi (rad) and depth z (m) where the
law uses them, and one integrator per integrated signal.  Inputs: the actuators (rad for a
fin's deflection, units of command for a torque actuator).  Outputs: the signals the gains
use.  The closed loop (the default) is A - B G C of the open loop (``open_loop``: the loops
broken at the actuators; the shaping torque, a law on the state, stays in A).  The law as a
state feedback is u = -K (x - x_e), K = G C (actuators x states); x_e holds the steady values
of the states (the motion's velocities and attitude; 0 for heading, depth and the
integrators, whose set-point is where the motion starts) and u_e = 0 (every command is zero
at the motion).

The model is the closed-loop layer's (``stability.closed_loop.model``) on the tangent space
of |Gamma| = 1, mapped to these coordinates by x_eng = T Z zeta, T = blockdiag(dnu/d(Pi, P),
d(phi, theta)/dGamma, I): the same eigenvalues as the layer's spectrum.

Servos: an actuator with a servo adds its deflection (and rate) to the states, after the
integrators (``servo_NAME``, ``servo_NAME_rate``); its input is then the command, which drives
the servo, and the servo stays part of the plant in the open loop.

Delays: the linear model has no delay (a delayed loop is not rational).  With ``pade`` N,
each delayed actuator's command passes through the [N/N] Pade approximant of e^{-sT}
(``stability.closed_loop.pade``) before it reaches the vehicle (or its servo): N states
``pade_NAME_1..N`` per delayed actuator, appended last, in the command's unit; the input
stays the command.  Without ``pade`` the model is the delay-free one, and a note says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ModelError
from vehstab.physics import dynamics
from vehstab.physics.control import Control, signal_unit
from vehstab.physics.feedback import attitude, state_signal_jacobian
from vehstab.physics.forces import VELOCITY_NAMES, kinks
from vehstab.physics.vehicle import Vehicle
from vehstab.pipeline.analysis import build_points
from vehstab.pipeline.scheduling import at_motion
from vehstab.stability.closed_loop.model import linear_model, model_dim
from vehstab.stability.dissipative.smoothness import points_nu
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.spectrum import canonical_order

Array = NDArray[np.float64]


@dataclass
class LinearSystem:
    """x_dot = A x + B u, y = C x + D u at one steady motion (module docstring; SI units).

    ``gain`` K (actuators x states): the law u = -K (x - x_e), None without actuators;
    ``steady_state`` x_e (states,) and ``steady_input`` u_e (inputs,): the steady values, in
    the states' and inputs' ``units``.
    """

    name: str
    closed_loop: bool
    states: list[str]
    inputs: list[str]
    outputs: list[str]
    a: Array
    b: Array
    c: Array
    d: Array
    units: dict[str, str] = field(default_factory=dict)
    gain: Array | None = None
    steady_state: Array | None = None
    steady_input: Array | None = None

    @property
    def eigenvalues(self) -> NDArray[np.complex128]:
        """The eigenvalues of A (1/s), in the canonical order (``stability.spectrum``)."""
        return canonical_order(np.linalg.eigvals(self.a))

    def to_dict(self) -> dict[str, Any]:
        """Names, units, the matrices, K (where there is a law), x_e, u_e and the eigenvalues
        as [re, im] pairs: plain lists, the one source of every export (``output.linear_out``)."""
        out: dict[str, Any] = {
            "equilibrium": self.name, "loop": "closed" if self.closed_loop else "open", "states": self.states,
            "inputs": self.inputs, "outputs": self.outputs, "units": self.units, "A": self.a.tolist(),
            "B": self.b.tolist(), "C": self.c.tolist(), "D": self.d.tolist()}
        if self.gain is not None:
            out["K"] = self.gain.tolist()
        x_e, u_e = self.steady_state, self.steady_input
        out["x_e"] = (np.zeros(len(self.states)) if x_e is None else x_e).tolist()
        out["u_e"] = (np.zeros(len(self.inputs)) if u_e is None else u_e).tolist()
        out["eigenvalues"] = [[z.real, z.imag] for z in self.eigenvalues]
        return out

    def to_statespace(self) -> Any:
        """A python-control ``StateSpace`` with named signals (python-control is optional)."""
        try:
            import control
        except ImportError:
            raise ModelError("to_statespace needs python-control, which is not installed (pip install control); "
                             "the matrices are .a, .b, .c, .d") from None
        return control.ss(self.a, self.b, self.c, self.d, states=self.states, inputs=self.inputs or None,
                          outputs=self.outputs or None, name=self.name.replace(".", "_"))   # '.' is not allowed


def linear_system(vehicle: Vehicle, motion: object, closed_loop: bool = True,
                  tolerances: Tolerances | None = None, pade: int | None = None) -> LinearSystem:
    """The linear model of one (unbatched) steady motion (module docstring).

    Raises
    ------
    ModelError
        A batched vehicle or motion, a motion that has no verdict (its error), or one where
        the forces are not differentiable (a fin at u = 0 with cross-flow: no linearisation).
    """
    if vehicle.batch_shape() != ():
        raise ModelError(f"linearize takes a single vehicle (got batch shape {vehicle.batch_shape()})")
    vehicle = at_motion(vehicle, motion)
    tol = tolerances or Tolerances()
    with np.errstate(all="ignore"):
        points = build_points(vehicle, motion, tol)
    if len(points) != 1:
        raise ModelError(f"linearize takes a single motion (got a batch of {len(points)})")
    if not points.ok[0]:
        raise ModelError(f"{motion.name}: {points.error(0)}")
    control = vehicle.control or Control()
    n = int(model_dim(points.mp.cg_offset, control)[0])
    mu = points.state[:, :n].copy()
    if n == 9 and not np.all(np.isfinite(mu[:, 6:9])):
        mu[:, 6:9] = [0.0, 0.0, 1.0]
    rho = np.array([float(vehicle.fluid_density)])
    velocities = points_nu(points)
    if vehicle.hydrodynamics is not None:
        kinked, terms = kinks(vehicle.hydrodynamics, rho, velocities)
        if kinked[0]:
            raise ModelError(f"{motion.name}: the forces are not differentiable at this motion "
                             f"({'; '.join(term for term, _, mask in terms if np.any(mask))}), so it has no "
                             "linearisation to export; analyze gives its one-sided ones and the verdict they decide")
    model = linear_model(points.mp, mu, control, vehicle.hydrodynamics, rho, velocities)
    z = model.tangent()[0]                                           # (s, m): x_mu = Z zeta
    s = z.shape[0]
    t = np.zeros((s - (1 if n == 9 else 0), s))                      # x_eng = T x_mu
    if n == 9:
        rows = state_signal_jacobian(points.mp, mu)[0]               # u v w p q r phi theta
        t[0:8, 0:9] = rows
    else:
        t[0:6, 0:6] = dynamics.velocity_jacobian(points.mp)[0]
    t[t.shape[0] - len(model.extra):, n:] = np.eye(len(model.extra))
    tz = t @ z
    inverse = np.linalg.inv(tz)
    delayed = pade is not None and any(act.delayed for act in control.actuators)
    a_mu = model.a_closed[0] if closed_loop and not delayed else model.a_open[0]
    a = tz @ (z.T @ a_mu @ z) @ inverse
    b = tz @ (z.T @ model.b[0])
    c = model.c[0] @ z @ inverse
    states = list(VELOCITY_NAMES) + (["phi", "theta"] if n == 9 else []) + list(model.extra)
    inputs = [act.name for act in control.actuators]
    extra_units = control.extra_state_units()
    units = {name: extra_units[name] if name in extra_units else signal_unit(name) for name in states}
    units.update({act.name: "rad" if act.fin is not None else "1" for act in control.actuators})
    steady = _steady_state(mu[0], velocities[0], len(states))
    if delayed:
        a, b, c, states, steady = _with_pade(control, a, b, c, states, units, steady, pade)
    gain = model.gains[0] @ c if control.actuators else None
    if closed_loop and delayed and gain is not None:
        a = a - b @ gain                                             # A - B G C of the augmented plant
    return LinearSystem(motion.name, closed_loop, states, inputs, list(model.signals), a, b, c,
                        np.zeros((c.shape[0], b.shape[1])), units, gain, steady, np.zeros(len(inputs)))


def _with_pade(control: Control, a: Array, b: Array, c: Array, states: list[str], units: dict[str, str],
               steady: Array, order: int) -> tuple[Array, Array, Array, list[str], Array]:
    """The open loop with each delayed actuator's command through its Pade block (module
    docstring): x_dot = A x + b_j (c_p z_j + d_p u_j), z_j_dot = A_p z_j + b_p u_j."""
    from vehstab.stability.closed_loop.pade import pade_block

    for j, act in enumerate(control.actuators):
        delay = float(act.delay)
        if delay <= 0:
            continue
        a_p, b_p, c_p, d_p = pade_block(delay, order)
        m = a.shape[0]
        grown = np.zeros((m + order, m + order))
        grown[:m, :m] = a
        grown[:m, m:] = np.outer(b[:, j], c_p)
        grown[m:, m:] = a_p
        inputs = np.zeros((m + order, b.shape[1]))
        inputs[:m] = b
        inputs[:m, j] = b[:, j] * d_p
        inputs[m:, j] = b_p
        a, b = grown, inputs
        c = np.concatenate([c, np.zeros((c.shape[0], order))], axis=1)
        names = [f"pade_{act.name}_{k + 1}" for k in range(order)]
        states = states + names
        units.update({name: "rad" if act.fin is not None else "1" for name in names})
        steady = np.concatenate([steady, np.zeros(order)])
    return a, b, c, states, steady


def _steady_state(mu: Array, nu: Array, count: int) -> Array:
    """x_e: the motion's u v w p q r (``nu``, SNAME order), its roll and pitch in 9-D, and 0 for
    heading, depth and the integrators (module docstring)."""
    steady = np.zeros(count)
    steady[0:6] = nu
    if mu.shape[-1] == 9:
        steady[6:8] = attitude(mu)
    return steady + 0.0                                              # no -0.0 in the exports
