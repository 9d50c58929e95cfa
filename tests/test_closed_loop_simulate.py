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
from vehstab.simulation import simulate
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


def test_the_heading_error_turns_the_short_way() -> None:
    """Used to: a heading 350 deg past its set-point was a 350 deg error (the rudder hard
    over the long way round).  The law and int_psi see the error wrapped to (-180, 180]:
    350 deg past is 10 deg short, and a heading 10 deg off gives the same commands either
    way it is written; near 0 the law is unchanged, so the linearisation is too."""
    closed, mu_e, k = loop_at(AUTOPILOT, 1.0)
    psi = closed.names.index("psi")
    base = closed.values(mu_e[None, :], np.zeros((1, k)))
    turned = base.copy()
    turned[0, psi] += np.radians(350)
    short = base.copy()
    short[0, psi] -= np.radians(10)
    np.testing.assert_allclose(closed.law(turned), closed.law(short), rtol=1e-12, atol=1e-15)
    assert closed.law(short)[0, 0] == pytest.approx(0.8 * np.radians(10), rel=1e-12)   # K_psi x 10 deg, rudder
    extra_t = np.zeros((1, k))
    extra_t[0, closed.extra.index("psi")] = np.radians(350)
    extra_s = np.zeros((1, k))
    extra_s[0, closed.extra.index("psi")] = -np.radians(10)
    i = closed.extra.index("int_psi")
    rate_t = closed.rates(mu_e[None, :], extra_t)[1][0, i]
    rate_s = closed.rates(mu_e[None, :], extra_s)[1][0, i]
    assert rate_t == pytest.approx(rate_s, rel=1e-12) and rate_s == pytest.approx(-np.radians(10), rel=1e-12)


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


def test_shaping_energy_is_the_potential_of_the_shaping_gradient() -> None:
    """grad (V + W) by central differences of shaping_energy is shaping_gradient."""
    from vehstab.physics.feedback import shaping_energy, shaping_gradient

    rng = np.random.default_rng(5)
    k, q = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    s = Shaping(k + k.T, rng.normal(size=3), q + q.T)
    mu = rng.normal(size=9)
    h = 1e-6
    grad = [(shaping_energy(s, mu + h * e) - shaping_energy(s, mu - h * e)) / (2 * h) for e in np.eye(9)]
    np.testing.assert_allclose(grad, shaping_gradient(s, mu), rtol=0, atol=1e-8)


# --------------------------------------------------------------------------- runs through the physics

def direct_run(vehicle, speed: float, steps: dict, duration: float, samples: int = 3000):
    """Integrate the autopilot's closed loop from the cruise with set-point ``steps`` the way
    the simulation does (its integrate, field and summaries), without classifying the
    motion (which needs the loop margins)."""
    from vehstab.physics.scaling import state_scales
    from vehstab.simulation import integrate
    from vehstab.simulation.closed_loop import command_summary, state_field
    from vehstab.stability.closed_loop.model import extra_scales

    closed, mu_e, k = loop_at(vehicle, speed, steps, saturate=True)
    x_e = np.concatenate([mu_e, np.zeros(k)])
    scales = np.concatenate([state_scales(closed.mp, 9)[0], extra_scales(closed.mp, closed.extra)])
    traj = integrate(closed.mp, x_e, x_e, scales, duration, samples, np.inf, field=state_field(closed))
    rows = command_summary(closed, vehicle.control, traj.time, traj.state, 9)[0]
    values = closed.values(traj.state[:, :9], traj.state[:, 9:])
    return closed, traj, values, {r["actuator"]: r for r in rows}


@pytest.fixture(scope="module")
def heading_step_run():
    """simulate's 10 deg heading step of the autopilot at 1 m/s over its default duration
    (120.8 s, 10 e-folds of the slowest mode psi shows), one run for the tests of it."""
    return simulate(AUTOPILOT, motion(AUTOPILOT_CFG, "cruise-1.0"), steps={"psi": np.radians(10)})


@pytest.mark.slow
@needs_margins
@pytest.mark.xdist_group("heading_step")
def test_a_heading_step_settles_on_the_new_heading_with_integral_action(heading_step_run) -> None:
    """psi steps by 10 deg at 1 m/s: psi settles on 10 deg (int_psi drives the error to 0),
    the rudder never reaches its 30 deg limit, and the vertical plane stays put.  Summarised
    here from the run's own psi(t) (``step_summary``), not from the run's summary."""
    from vehstab.simulation.steps import step_summary

    step = np.radians(10)
    run = heading_step_run
    time, psi = run.trajectory.time, run.closed_loop.responses["psi"]
    extra = run.closed_loop.summary["extra_states"]
    n = run.trajectory.state.shape[1] - len(extra)                   # the extra states follow mu
    np.testing.assert_array_equal(psi, run.trajectory.state[:, n + extra.index("psi")])
    summary, settled, note = step_summary("psi", time, psi, step, step, True, {})
    assert settled and "settles on its new set-point" in note
    assert abs(psi[-1] - step) < 1e-3 * step                         # final error -> 0
    assert 5 < summary["overshoot_percent"] < 30 and 20 < summary["settling_time"] < 120
    rows = {r["actuator"]: r for r in run.closed_loop.summary["commands"]}
    assert rows["rudder"]["saturated_fraction"] == 0.0
    assert rows["rudder"]["peak_command"] == pytest.approx(0.8 * 10)   # the first command: K_psi x the step, deg
    z = run.trajectory.state[:, n + extra.index("z")]
    assert np.abs(z).max() < 1e-3                                    # depth held within a millimetre


@pytest.mark.slow
def test_without_integral_action_a_step_leaves_a_steady_offset() -> None:
    """A pitch step of 2 deg on the autopilot at 1 m/s: theta has no integrator, and the
    depth loop (with int_z) brings the vehicle back level, so theta settles at an offset of
    about the whole step.  Reported as a steady offset, and consistent."""
    from vehstab.simulation.steps import step_summary

    step = np.radians(2)
    closed, traj, values, _ = direct_run(AUTOPILOT, 1.0, {"theta": step}, 600.0, samples=6000)
    theta = values[:, closed.names.index("theta")]
    summary, settled, note = step_summary("theta", traj.time, theta, step, step, False, {})
    assert settled and "steady offset" in note and "not an inconsistency" in note
    assert summary["steady_offset"] == pytest.approx(-2.0, abs=0.05)          # deg: back to level
    assert abs(values[-1, closed.names.index("z")]) < 1e-3                    # at its depth


@pytest.mark.slow
def test_a_tiny_heading_step_follows_the_linear_model() -> None:
    """psi(t) after a 1e-4 rad step equals the linear closed loop's step response,
    x(t) = int_0^t exp(A (t - s)) f ds with f = B G r - r e_int_psi (the law's and the
    integrator's parts of the step), from expm of the augmented matrix [[A, f], [0, 0]],
    to 1e-3 of the step."""
    from scipy.linalg import expm

    from vehstab.stability.closed_loop.model import linear_model

    step = 1e-4
    closed, traj, values, _ = direct_run(AUTOPILOT, 1.0, {"psi": step}, 60.0, samples=601)
    vehicle = dataclasses.replace(AUTOPILOT, cg_offset=np.array([AUTOPILOT.cg_offset]))
    mp = mass_properties(vehicle)
    mu = axial_state(mp, AxialMotion("c", 0, 1.0))
    model = linear_model(mp, mu, AUTOPILOT.control, AUTOPILOT.hydrodynamics, np.array([AUTOPILOT.fluid_density]))
    a = model.a_closed[0]
    r = np.array([step if s == "psi" else 0.0 for s in model.signals])
    f = model.b[0] @ model.gains[0] @ r
    f[9 + model.extra.index("int_psi")] -= step
    aug = np.zeros((a.shape[0] + 1,) * 2)
    aug[:-1, :-1], aug[:-1, -1] = a, f
    psi_index = 9 + model.extra.index("psi")
    linear = np.array([expm(aug * t)[psi_index, -1] for t in traj.time])
    nonlinear = values[:, closed.names.index("psi")]
    assert np.abs(linear).max() > 1.1 * step                                     # it overshoots
    np.testing.assert_allclose(nonlinear, linear, rtol=0, atol=1e-3 * step)


# --------------------------------------------------------------------------- simulate, end to end

@pytest.fixture(scope="module")
def shaped_cruise_run():
    """remus100_shaped's certified cruise at 1 m/s over 100 s, one run for the tests of it."""
    return simulate(SHAPED, motion(SHAPED_CFG, "cruise-1.0"), duration=100.0)


@pytest.mark.slow
@pytest.mark.xdist_group("shaped_cruise")
def test_the_shaped_ideal_loop_conserves_h_c_and_the_casimirs_not_h(shaped_cruise_run) -> None:
    """remus100_shaped at 1 m/s: the run (physical field + shaping torque) keeps
    H_c = H + 1/2 P.K P and the Casimirs to round-off over 100 s, while H changes by the
    torque's work; energy_drift is H_c's, checked here from the trajectory itself."""
    run = shaped_cruise_run
    assert run.layer == "closed_loop" and run.verdict == "lyapunov_stable" and run.consistent
    block = run.to_dict()["closed_loop"]
    assert block["case"] == "conservative" and block["energy"] == "H_c = H + V + W" and block["extra_states"] == []
    mp = mass_properties(SHAPED)
    states = run.trajectory.state
    p = states[:, 3:6]
    h = dynamics.hamiltonian(mp, states)
    h_c = h + 0.5 * np.einsum("ki,ij,kj->k", p, np.diag([0.0, 0.02, 0.02]), p)
    tau = np.sqrt(0.8 / 9.81)
    e_ref = max(abs(h_c[0]), float(mp.mass) * 0.8**2 / tau**2)
    assert np.max(np.abs(h_c - h_c[0])) / e_ref < 1e-10
    assert run.energy_drift < 1e-10 and run.max_casimir_drift < 1e-10
    assert np.max(np.abs(h - h[0])) / e_ref > 1e4 * max(run.energy_drift, 1e-16)     # H is not conserved
    assert block["hamiltonian_drift"] == pytest.approx(np.max(np.abs(h - h[0])) / e_ref, rel=1e-9)
    assert block["shaping_torque_peak"] > 0 and block["commands"] == [] and block["steps"] == []


@pytest.mark.slow
@pytest.mark.xdist_group("shaped_cruise")
def test_the_certified_shaped_cruise_stays_bounded_where_the_bare_vehicle_grows(shaped_cruise_run) -> None:
    """The same REMUS at 1 m/s: with K = diag(0, 0.02, 0.02) the run stays within the
    amplification bound (lyapunov_stable); without the controller the cruise grows at
    Leonard's yaw rate, 1.4207 1/s, and the run fits it."""
    from vehstab.simulation import AMPLIFICATION_BOUND

    cruise = motion(SHAPED_CFG, "cruise-1.0")
    shaped = shaped_cruise_run
    assert shaped.final_time == pytest.approx(100.0)
    assert shaped.verdict == "lyapunov_stable" and shaped.consistent
    assert shaped.max_amplification < AMPLIFICATION_BOUND and not shaped.stopped_early
    bare = simulate(dataclasses.replace(SHAPED, control=None), cruise)
    assert bare.layer == "ideal" and bare.verdict == "unstable" and bare.consistent
    assert bare.spectral_growth_rate == pytest.approx(1.4207, rel=1e-4)
    assert bare.fitted_growth_rate == pytest.approx(1.4207, rel=0.02)


@pytest.mark.slow
def test_an_unstable_shaped_loop_grows_at_the_layers_rate() -> None:
    """K22 = 0.01 1/kg (below 1/m1 - 1/m2 = 0.01484) on remus100_shaped at 1 m/s: the
    closed loop grows at 0.811399059 1/s (independent), and the run, from the default 1e-7
    start, fits that rate."""
    control = Control(Shaping(np.diag([0.0, 0.01, 0.02])))
    run = simulate(dataclasses.replace(SHAPED, control=control), motion(SHAPED_CFG, "cruise-1.0"))
    assert run.layer == "closed_loop" and run.verdict == "unstable" and run.consistent, run.consistency_note
    assert run.spectral_growth_rate == pytest.approx(0.811399059, rel=1e-8)
    assert run.fitted_growth_rate == pytest.approx(0.811399059, rel=0.02)
    assert run.energy_drift < 1e-10 and run.max_casimir_drift < 1e-10


@pytest.mark.slow
@needs_margins
@pytest.mark.xdist_group("heading_step")
def test_simulate_a_heading_step_of_the_autopilot_end_to_end(heading_step_run) -> None:
    """simulate with a 10 deg heading step: the closed-loop verdict, the step's summary
    (settled on the new heading), the commands, strict JSON."""
    import json

    run = heading_step_run
    assert run.layer == "closed_loop" and run.verdict == "asymptotically_stable" and run.consistent
    assert run.perturbation == 0.0 and run.initial_deviation == pytest.approx(np.radians(10), rel=1e-9)
    doc = run.to_dict()
    json.dumps(doc, allow_nan=False)
    block = doc["closed_loop"]
    assert block["extra_states"] == ["psi", "z", "int_psi", "int_z"] and block["case"] == "forced"
    (step,) = block["steps"]
    assert step["signal"] == "psi" and step["unit"] == "deg" and step["integral_action"] and step["settled"]
    assert abs(step["final_error"]) < 1e-2 and step["peak_command"]["rudder"] == pytest.approx(8.0)
    rudder = next(c for c in block["commands"] if c["actuator"] == "rudder")
    assert rudder["unit"] == "deg" and rudder["limit"] == pytest.approx(30) and rudder["saturated_fraction"] == 0


# --------------------------------------------------------------------------- the command line

def cli(*args: str):
    from typer.testing import CliRunner

    from vehstab.cli.app import app

    return CliRunner().invoke(app, list(args))


@pytest.mark.parametrize("config, step, says", [
    ("remus100_autopilot.yaml", "phi=5deg", "no gain of the controller uses phi (nor int_phi); steps are accepted "
                                            "on w, q, r, theta, psi, z"),
    ("remus100_autopilot.yaml", "int_psi=1", "int_psi is an integrator's state, not a set-point; step psi instead"),
    ("remus100_autopilot.yaml", "yaw=1", "unknown signal 'yaw'"),
    ("remus100_autopilot.yaml", "psi", "expected SIGNAL=VALUE with a number"),
    ("remus100_autopilot.yaml", "z=2deg", "--step z: unknown unit 'deg'"),
    ("remus100_autopilot.yaml", "psi=0", "the step of psi must be finite and nonzero"),
    # issue 27 §3.10 and issue 23 item 1: steps are bounded in the signal's unit
    ("remus100_autopilot.yaml", "psi=1e200rad", "the step of psi is too large (got 1e+200 rad (5.73e+201 deg)); "
                                             "expected at most 3.142 rad (180 deg) in magnitude"),
    ("remus100_autopilot.yaml", "psi=10rad", "if 10 was meant in degrees, it is 0.1745 rad"),
    ("remus100_autopilot.yaml", "psi=200", "expected at most 3.142 rad (180 deg) in magnitude"),
    # issue 23 item 1: a bare angle is in degrees; one that earlier versions read in rad is refused
    ("remus100_autopilot.yaml", "psi=2", "a bare angle is in degrees, but earlier vehstab read it in radians "
                                         "(2 rad = 114.6 deg), so 2 is ambiguous (got 'psi=2'); write the unit: "
                                         "psi=2deg or psi=2rad"),
    ("remus100_autopilot.yaml", "theta=-1.5", "theta=-1.5deg or theta=-1.5rad"),
    ("remus100_autopilot.yaml", "psi=3furlongs", "--step psi: unknown unit 'furlongs'"),
    ("remus100_autopilot.yaml", "r=5deg", "--step r: unknown unit 'deg'"),
    ("remus100_autopilot.yaml", "theta=100deg", "expected at most 1.571 rad (90 deg) in magnitude"),
    ("remus100_autopilot.yaml", "w=1e9", "expected at most 28.01 m/s in magnitude: 10 x the speed scale a/tau"),
    ("remus100_autopilot.yaml", "z=1e5", "expected at most 8000 m in magnitude"),
    ("remus100_autopilot.yaml", "psi=1e-300rad", "cruise-1.0: the step of psi is too small to resolve (got 1e-300 rad"),
    ("remus100_autopilot.yaml", "w=1e-9", "expected at least 2.984e-08 m/s in magnitude"),
    ("remus100_shaped.yaml", "psi=10deg", "the controller has no gains (energy shaping alone)"),
    ("remus100.yaml", "psi=10deg", "the vehicle has no controller"),
])
def test_a_step_the_controller_cannot_take_is_refused_in_one_line(config: str, step: str, says: str) -> None:
    result = cli("simulate", str(CONFIGS / config), "-e", "cruise-1.0", "--step", step)
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and says in lines[0] and lines[0].startswith("vehstab: ") and "--step" in lines[0]


def test_step_values_take_si_units_and_degrees() -> None:
    from vehstab.cli.simulate import parse_steps

    got = parse_steps(["psi=10deg", "z=2", "r=0.5deg/s", "u=0.1m/s", "theta=-0.01 rad"])
    assert got == {"psi": pytest.approx(np.radians(10)), "z": 2.0, "r": pytest.approx(np.radians(0.5)), "u": 0.1,
                   "theta": -0.01}
    with pytest.raises(Exception, match="stepped twice"):
        parse_steps(["z=1", "z=2"])


@pytest.fixture(scope="module")
def large_step(tmp_path_factory: pytest.TempPathFactory):
    """One ``vehstab simulate --step psi=90deg --duration 100 -f json --plot`` through the
    command line, shared by the tests of the large step: the CLI's result, its plot, and the
    SimulationResult the command computed (recorded on its way to the JSON, so that its
    trajectory is checked without a second run of the same physics)."""
    import vehstab.simulation as simulation

    real, runs = simulation.simulate, []

    def recording(*args, **kwargs):
        runs.append(real(*args, **kwargs))
        return runs[-1]

    plot = tmp_path_factory.mktemp("large_step") / "step.png"
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(simulation, "simulate", recording)
        result = cli("simulate", str(CONFIGS / "remus100_autopilot.yaml"), "-e", "cruise-1.0", "--step", "psi=90deg",
                     "--duration", "100", "-f", "json", "--plot", str(plot))
    return result, plot, runs


@pytest.mark.slow
@needs_margins
@pytest.mark.xdist_group("large_step")
def test_a_large_heading_step_saturates_the_rudder_at_its_limit(large_step) -> None:
    """psi steps by 90 deg: the law asks 0.8 x 90 = 72 deg of rudder, the simulation
    clips it at the 30 deg limit for a while, and the heading still settles on 90 deg
    (within 1e-3 of the step by t = 100 s).  Checked on the run's own series: the law's
    demand and the applied command at every sample, and psi(t) summarised here."""
    from vehstab.simulation.steps import step_summary

    result, _, runs = large_step
    assert result.exit_code == 0, result.output
    (run,) = runs
    step = np.radians(90)
    loop = run.closed_loop
    j = [a[0] for a in loop.actuators].index("rudder")
    assert np.degrees(np.abs(loop.demand[:, j]).max()) == pytest.approx(72.0, rel=1e-9)
    assert np.degrees(np.abs(loop.commands[:, j]).max()) == pytest.approx(30.0, rel=1e-12)
    saturated = np.abs(loop.demand[:, j]) > np.radians(30)
    assert saturated.any() and not saturated.all()
    rudder = next(c for c in loop.summary["commands"] if c["actuator"] == "rudder")
    assert rudder["saturated_fraction"] > 0
    psi = loop.responses["psi"]
    _, settled, _ = step_summary("psi", run.trajectory.time, psi, step, step, True, {})
    assert settled and abs(psi[-1] - step) < 1e-3 * step
    assert np.abs(loop.commands[:, j]).max() <= np.radians(30) * (1 + 1e-15)
    np.testing.assert_array_equal(loop.commands[~saturated, j], loop.demand[~saturated, j])


@pytest.mark.slow
@needs_margins
@pytest.mark.xdist_group("large_step")
def test_cli_a_large_heading_step_reports_the_saturated_rudder(large_step) -> None:
    """--step psi=90deg: the rudder is clipped at 30 deg, the report says for how long and
    that the linear verdict assumes no saturation; the plot gains the commands and the
    heading panels."""
    import json

    from vehstab.output.simulation_out import write_simulation_table

    result, plot, _ = large_step
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    (run,) = doc["runs"]
    rudder = next(c for c in run["closed_loop"]["commands"] if c["actuator"] == "rudder")
    assert rudder["peak_command"] == pytest.approx(30.0) and rudder["peak_demand"] == pytest.approx(72.0)
    assert rudder["saturated_fraction"] > 0 and run["consistent"]
    assert any("assumes no saturation" in n for n in run["notes"])
    assert plot.stat().st_size > 10_000
    import io

    out = io.StringIO()
    write_simulation_table(doc, out)
    text = out.getvalue()
    assert "command rudder" in text and "the law asked 72 deg" in text and "step psi" in text


def test_a_signal_that_comes_back_has_no_overshoot() -> None:
    """Without integral action a signal may return to where it started (a 2 deg pitch step
    under the depth loop): its overshoot used to be divided by ~0 (711,118 %).  Checked on
    closed-form responses: 1 - e^-t (1 + t), no overshoot; 1 - e^(-t/2) cos t, whose peak is at
    tan t = -1/2, t* = pi - atan(1/2), overshooting by e^(-t*/2) 2/sqrt(5) = 23.44 %; and a
    pulse that returns to 0."""
    from vehstab.simulation.steps import step_summary

    t = np.linspace(0.0, 40.0, 40001)
    plain, _, _ = step_summary("z", t, 1.0 - np.exp(-t) * (1.0 + t), 1.0, 1.0, True, {})
    assert plain["overshoot_percent"] == 0.0
    ringing, _, _ = step_summary("z", t, 1.0 - np.exp(-0.5 * t) * np.cos(t), 1.0, 1.0, True, {})
    peak = np.pi - np.arctan(0.5)
    assert ringing["overshoot_percent"] == pytest.approx(100.0 * np.exp(-peak / 2) * 2 / np.sqrt(5), rel=1e-6)
    back, _, _ = step_summary("theta", t, np.radians(2.0) * t * np.exp(-t), np.radians(2.0), np.radians(2.0),
                              False, {})
    assert back["overshoot_percent"] is None and back["steady_offset"] == pytest.approx(-2.0, abs=1e-9)
