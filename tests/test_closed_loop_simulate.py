"""``vehstab simulate`` of the closed loop: the physical vehicle with its controller.

The checks are physics: what the shaped ideal loop conserves (H_c and the Casimirs, not H),
that a certified loop stays bounded while the bare vehicle grows at Leonard's rate, that an
unstable shaped loop grows at the layer's rate (0.811399059 1/s at K22 = 0.01 1/kg, from
an independent computation), that a heading step settles on the new heading and saturates
the rudder when it is large, and that a tiny step follows the linear model's response.

Tests that classify the autopilot config need the layer's loop margins
(``vehstab.stability.closed_loop.margins``, delivered separately); they are skipped until it
exists.  The autopilot's step responses are also checked through the physics directly.
"""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from vehstab.config import load_config
from vehstab.physics import dynamics
from vehstab.physics.control import Actuator, Control, Gain, Shaping
from vehstab.physics.equilibria import AxialMotion, axial_state
from vehstab.physics.feedback import (ClosedLoop, Setpoint, actuator_forces, closed_loop_rates, shaping_torque,
                                      signal_values)
from vehstab.physics.forces import SNAME_TO_BODY
from vehstab.physics.mass_properties import mass_properties
from vehstab.stability.dissipative.layer import holding_forces

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
AUTOPILOT_CFG = load_config(CONFIGS / "remus100_autopilot.yaml")
AUTOPILOT = AUTOPILOT_CFG.vehicle
SHAPED_CFG = load_config(CONFIGS / "remus100_shaped.yaml")
SHAPED = SHAPED_CFG.vehicle
NO_MARGINS = importlib.util.find_spec("vehstab.stability.closed_loop.margins") is None
needs_margins = pytest.mark.skipif(NO_MARGINS, reason="classifying the autopilot needs "
                                   "vehstab.stability.closed_loop.margins, delivered separately")


def motion(cfg, name: str):
    return next(m for m in cfg.motions if m.name == name)


def loop_at(vehicle, speed: float, offset=None, saturate: bool = False):
    """The autopilot's ClosedLoop at the cruise, and the state there (mu_e, extras at 0)."""
    mp = mass_properties(vehicle)
    mu = axial_state(mp, AxialMotion("c", 0, speed))
    rho = np.asarray(vehicle.fluid_density, float)
    thrust, _ = holding_forces(mp, vehicle.hydrodynamics, np.atleast_1d(rho), mu[None, :])
    control = vehicle.control
    k = len(control.extra_states)
    setpoint = Setpoint(mu, signal_values(mp, mu, np.zeros(k), control))
    return ClosedLoop(mp, control, vehicle.hydrodynamics, rho, thrust[0], setpoint, offset, saturate), mu, k


# --------------------------------------------------------------------------- the law itself

def test_prepared_loop_is_the_physical_field_plus_the_law() -> None:
    """ClosedLoop.rates is, at random states, the literal sum: the physical forced field,
    the shaping torque, and actuator_forces(nu) times the clipped law -G (y - y_e - offset);
    extra rates psi_dot, z_dot and the integrators' errors to their stepped set-points."""
    rng = np.random.default_rng(11)
    control = dataclasses.replace(AUTOPILOT.control, shaping=Shaping(np.diag([0.0, 0.01, 0.02]), (0.1, 0.0, -0.5)))
    vehicle = dataclasses.replace(AUTOPILOT, control=control)
    offset = rng.normal(size=len(control.signals)) * 0.3
    loop, mu_e, k = loop_at(vehicle, 1.0, offset, saturate=True)
    mp = loop.mp
    signals = control.signals
    for _ in range(20):
        mu = mu_e + rng.normal(size=9) * np.array([0.3, 0.3, 0.3, 3, 3, 3, 0.1, 0.1, 0.1])
        mu[6:9] /= np.linalg.norm(mu[6:9])
        extra = rng.normal(size=k)
        mu_dot, extra_dot, u = loop.rates(mu, extra)
        y = signal_values(mp, mu, extra, control) - loop.reference
        law = np.clip(-control.gain_matrix() @ y, -np.radians(30), np.radians(30))
        nu = dynamics.sname_velocities(mp, mu)
        want = dynamics.vector_field(mp, mu, dynamics.Forcing(vehicle.hydrodynamics, vehicle.fluid_density,
                                                              loop.forcing.thrust))
        want[0:3] += shaping_torque(control.shaping, mu)
        want[0:6] += (actuator_forces(control, vehicle.hydrodynamics, vehicle.fluid_density, nu) @ law)[SNAME_TO_BODY]
        np.testing.assert_allclose(u, law, rtol=0, atol=1e-15)
        np.testing.assert_allclose(mu_dot, want, rtol=0, atol=1e-12 * np.abs(want).max())
        omega, v = dynamics.velocities(mp, mu)
        g = mu[6:9]
        psi_dot = (omega[1] * g[1] + omega[2] * g[2]) / (g[1] ** 2 + g[2] ** 2)
        full = signal_values(mp, mu, extra, control)
        errors = [full[signals.index(b)] - loop.reference[signals.index(b)] for b in ("psi", "z")]
        np.testing.assert_allclose(extra_dot, [psi_dot, g @ v, *errors], rtol=0, atol=1e-13)
    batched = closed_loop_rates(mp, np.stack([mu_e, mu]), np.zeros((2, k)), control, vehicle.hydrodynamics,
                                vehicle.fluid_density, loop.forcing.thrust, Setpoint(mu_e, loop.reference - offset),
                                offset, saturate=True)
    np.testing.assert_allclose(batched[0][1], loop.rates(mu, np.zeros(k))[0], rtol=0, atol=1e-13)


def test_an_integrator_integrates_the_error_to_the_stepped_set_point() -> None:
    """With a heading step the integrator of psi integrates psi - (psi_e + step): the
    stepped motion (psi at its new set-point, every other state at the cruise) is an
    equilibrium of the closed loop with integral action, and the unstepped one is not."""
    step = np.radians(10)
    control = AUTOPILOT.control
    offset = np.zeros(len(control.signals))
    offset[control.signals.index("psi")] = step
    loop, mu_e, k = loop_at(AUTOPILOT, 1.0, offset)
    extra = np.zeros(k)
    extra[control.extra_states.index("psi")] = step
    mu_dot, extra_dot, u = loop.rates(mu_e, extra)
    assert np.abs(mu_dot).max() < 1e-12 and np.abs(extra_dot).max() < 1e-15 and np.abs(u).max() < 1e-15
    _, extra_dot, u = loop.rates(mu_e, np.zeros(k))
    assert extra_dot[control.extra_states.index("int_psi")] == pytest.approx(-step, rel=1e-14)
    assert u[0] == pytest.approx(0.8 * step, rel=1e-14)          # the rudder turns to the new heading
    # A step given by name is the same step.
    by_name, _, _ = loop_at(AUTOPILOT, 1.0, {"psi": step})
    np.testing.assert_array_equal(by_name.rates(mu_e, np.zeros(k))[1], extra_dot)


def test_an_integral_only_gain_integrates_its_signal() -> None:
    """A gain on int_theta alone: the integrator integrates theta - theta_e (theta is not a
    signal of the law), and a step on theta by name moves its set-point."""
    control = Control(None, (Actuator("stern", fin=1),), (Gain(0, "int_theta", 0.1),))
    vehicle = dataclasses.replace(AUTOPILOT, control=control)
    loop, mu_e, k = loop_at(vehicle, 1.0, {"theta": 0.05})
    assert control.extra_states == ("int_theta",)
    mu = mu_e.copy()
    mu[6:9] = [-np.sin(0.02), 0.0, np.cos(0.02)]                 # pitched up by 0.02 rad
    assert loop.rates(mu, np.zeros(1))[1][0] == pytest.approx(0.02 - 0.05, rel=1e-12)
