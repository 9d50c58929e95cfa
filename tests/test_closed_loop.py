"""The closed-loop layer against independent computations.

Reference numbers marked "independent" come from a second implementation written from
scratch (its own Lamb coefficients, complex-step Jacobians, exact energy-Casimir Hessians),
not from vehstab; the others are identities and closed forms checked here.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from vehstab.config import load_config
from vehstab.physics import dynamics
from vehstab.physics.control import Actuator, Control, Gain, Shaping
from vehstab.physics.feedback import Setpoint, closed_loop_rates, shaping_gradient, shaping_torque, signal_values
from vehstab.physics.equilibria import AxialMotion, axial_state
from vehstab.physics.forces import Derivative, Hydrodynamics, fin_gain
from vehstab.physics.mass_properties import mass_properties
from vehstab.pipeline.analysis import analyze, classify
from vehstab.stability.closed_loop.model import linear_model
from vehstab.stability.dissipative.layer import holding_forces

ROOT = Path(__file__).resolve().parent.parent
REMUS = load_config(ROOT / "configs" / "remus100.yaml").vehicle
FINNED = load_config(ROOT / "configs" / "remus100_finned.yaml").vehicle
SPEEDS = np.array([0.5, 1.0, 1.5])
CRUISE = AxialMotion("cruise", 0, SPEEDS)


def shaped(vehicle, k2: float, k3: float | None = None, **potential) -> object:
    k3 = k2 if k3 is None else k3
    return dataclasses.replace(vehicle, control=Control(Shaping(np.diag([0.0, k2, k3]), **potential)))


def closed(vehicle, motion=CRUISE):
    return classify(vehicle, motion).layers["closed_loop"]


def test_the_shaped_loop_is_lie_poisson_with_the_shaped_hamiltonian() -> None:
    """Physical field + T(mu) = Lambda(mu) grad H_c at random states and gains, and
    Lambda grad C = 0 for the Casimirs (the bracket and Casimirs are unchanged)."""
    rng = np.random.default_rng(7)
    mp = mass_properties(REMUS)
    for _ in range(50):
        k, q = rng.normal(size=(3, 3)) * 0.05, rng.normal(size=(3, 3))
        s = Shaping(k + k.T, rng.normal(size=3), q + q.T)
        mu = rng.normal(size=9) * np.array([1, 1, 1, 30, 30, 30, 1, 1, 1])
        physical = dynamics.vector_field(mp, mu)
        physical[0:3] += shaping_torque(s, mu)
        lie_poisson = dynamics.poisson_tensor(mu) @ (dynamics.gradient(mp, mu) + shaping_gradient(s, mu))
        np.testing.assert_allclose(physical, lie_poisson, rtol=0, atol=1e-12 * np.abs(lie_poisson).max())


def test_kinetic_shaping_certifies_the_remus_cruise_above_the_mass_difference() -> None:
    """K = diag(0, k, k): certified for k > 1/m1 - 1/m2 at every speed, unstable below
    (independent: 0.01484121071248 1/kg; growth 0.405984047, 0.811399059, 1.215711388 1/s
    at k = 0.01, and a second real pair 0.817589700 1/s at 1.5 m/s)."""
    m1, m2, _ = mass_properties(REMUS).mass_diag
    critical = 1 / m1 - 1 / m2
    assert critical == pytest.approx(0.01484121071248, rel=1e-11)
    below, above = closed(shaped(REMUS, critical * (1 - 1e-6))), closed(shaped(REMUS, critical * (1 + 1e-6)))
    assert [v.value for v in map(below.verdict_at, range(3))] == ["unstable"] * 3
    assert [v.value for v in map(above.verdict_at, range(3))] == ["lyapunov_stable"] * 3
    assert np.all(above.certificate.margin > 0) and np.all(below.certificate.margin < 0)
    at = closed(shaped(REMUS, 0.01))
    np.testing.assert_allclose(at.growth_rate, [0.405984047, 0.811399059, 1.215711388], rtol=1e-8)
    real = np.sort(at.spectrum.at(2).real)[::-1]
    assert real[1] == pytest.approx(0.817589700, rel=1e-8)


@pytest.mark.slow
def test_shaped_theorem_2_agrees_with_the_numerics_on_random_loops() -> None:
    """The closed form (shaped masses, pitch and roll stiffnesses, the roll-sway-yaw
    quartic) and the spectrum-plus-certificate verdict agree on random bottom- and
    top-heavy vehicles, both horizontal axes, diagonal K and W (the gyroscopic window
    included: spectrally stable, not certified)."""
    rng = np.random.default_rng(3)
    agree, window = 0, 0
    for trial in range(60):
        a = np.sort(rng.uniform(0.1, 1.0, 3))[::-1] if trial % 2 else rng.uniform(0.1, 1.0, 3)
        vehicle = dataclasses.replace(REMUS, semiaxes=tuple(a), cg_offset=float(rng.uniform(0.005, 0.05)))
        mp = mass_properties(vehicle)
        m = mp.mass_diag
        axis = int(rng.integers(0, 2))
        k_j = 1 / m[axis] - 1 / m[1 - axis] + rng.normal() * 0.01
        kin = np.zeros(3)
        kin[1 - axis] = k_j
        c = float(mp.mgl) * rng.uniform(-1.5, 0.5)
        q = rng.normal(size=3) * float(mp.mgl) * 0.2
        v = dataclasses.replace(vehicle, control=Control(Shaping(np.diag(kin), (0.0, 0.0, -c), np.diag(q))))
        layer = closed(v, AxialMotion("m", axis, float(rng.uniform(0.1, 2.0))))
        if layer.closed_form.index[0] < 0 or layer.verdict[0] < 0:
            continue
        agree += int(layer.closed_form.verdict[0] == layer.verdict[0])
        window += int(layer.verdict_at(0).value == "spectrally_stable")
        assert layer.closed_form.verdict[0] == layer.verdict[0], (trial, layer.verdict_at(0),
                                                                  layer.table.verdict(layer.closed_form.verdict[0]))
    assert agree >= 40


def test_shaping_with_fins_stabilises_the_finned_cruise_from_a_small_gain() -> None:
    """With the REMUS fins and drag, the shaped cruise is asymptotically stable from
    k* = 0.0009767736493 1/kg (independent) at every speed, a real root through zero, and
    loses stability again in a window of larger k (independent: +0.00499854 1/s at k = 0.2,
    1.5 m/s) although the shaped ideal fluid certifies it there."""
    below, above = closed(shaped(FINNED, 0.000976)), closed(shaped(FINNED, 0.0009776))
    assert [below.verdict_at(i).value for i in range(3)] == ["unstable"] * 3
    assert [above.verdict_at(i).value for i in range(3)] == ["asymptotically_stable"] * 3
    window = closed(shaped(FINNED, 0.2))
    assert window.verdict_at(2).value == "unstable" and window.growth_rate[2] == pytest.approx(0.00499854, rel=1e-5)
    assert window.certificate.certified(2, 1e-10)


def test_synthetic_bottom_heaviness_certifies_a_top_heavy_hull_at_rest() -> None:
    """w = (0, 0, -c) adds c to m g l: certified once c > |m g l| = 3.044 N m."""
    top = load_config(ROOT / "configs" / "top_heavy.yaml").vehicle
    mgl = float(mass_properties(top).mgl)
    assert mgl == pytest.approx(-3.043982666126, rel=1e-11)
    rest = AxialMotion("rest", 0, 0.0)
    for c, want in ((-mgl * (1 - 1e-6), "unstable"), (-mgl * (1 + 1e-6), "lyapunov_stable")):
        layer = closed(dataclasses.replace(top, control=Control(Shaping(linear=(0.0, 0.0, -c)))), rest)
        assert layer.verdict_at(0).value == want


def test_damping_can_destabilise_a_certified_shaped_loop() -> None:
    """K = diag(0, 0.3, 0.3) certifies the REMUS cruise at 1 m/s in the ideal fluid; sway
    damping alone (Y_v < 0: it dissipates H, needs no thrust) makes it grow at
    3.63476e-4 1/s (Y_v = -1) and 3.61576e-3 1/s (Y_v = -10) (independent), because it
    does not dissipate H_c: the layer reports a positive rate and says so."""
    for yv, growth in ((-1.0, 3.63476e-4), (-10.0, 3.61576e-3)):
        v = dataclasses.replace(shaped(REMUS, 0.3), hydrodynamics=Hydrodynamics((Derivative("Y_v", yv),)))
        (result,) = analyze(v, [AxialMotion("cruise", 0, 1.0)])
        block = result.closed_loop
        assert block["verdict"] == "unstable" and block["growth_rate"] == pytest.approx(growth, rel=1e-4)
        assert block["certificate"]["certified"] and not block["dissipation"]["decreases_energy"]
        assert any("destabilises a closed loop that the shaped ideal fluid certifies" in n for n in block["notes"])


AUTOPILOT = Control(None, (Actuator("rudder", fin=0, limit=np.radians(30)), Actuator("stern", fin=1,
                                                                                    limit=np.radians(30))),
                    (Gain(0, "psi", 0.8), Gain(0, "r", 4.0), Gain(0, "int_psi", 0.04), Gain(1, "theta", 5.0),
                     Gain(1, "q", 2.0), Gain(1, "w", 5.0), Gain(1, "z", -0.5), Gain(1, "int_z", -0.005)))


def test_autopilot_closed_loop_spectrum() -> None:
    """The finned REMUS with heading and pitch-depth loops: asymptotically stable, slowest
    decay -0.002403829 (a complex pair), -0.012421344, -0.011023159 1/s (independent)."""
    layer = closed(dataclasses.replace(FINNED, control=AUTOPILOT))
    assert [layer.verdict_at(i).value for i in range(3)] == ["asymptotically_stable"] * 3
    np.testing.assert_allclose(layer.growth_rate, [-0.002403829, -0.012421344, -0.011023159], rtol=1e-6)
    assert layer.spectrum.count.tolist() == [12, 12, 12]       # 8 on |Gamma| = 1, psi, z, two integrators


def nonlinear_closed_loop(vehicle, control, speed: float):
    """The nonlinear closed loop (``feedback.closed_loop_rates``: the vehicle with its fins,
    drag and holding thrust, the actuators driven by ``control``'s law) at the axial cruise
    along b1 at ``speed``: its field x -> x_dot on x = (Pi, P, Gamma, extra states), the
    motion x0, and the batch-of-one mass properties and state."""
    vehicle = dataclasses.replace(vehicle, control=control, cg_offset=np.array([vehicle.cg_offset]))
    mp = mass_properties(vehicle)
    mu = axial_state(mp, AxialMotion("c", 0, speed))
    rho = np.array([vehicle.fluid_density])
    thrust, _ = holding_forces(mp, vehicle.hydrodynamics, rho, mu)
    k = len(control.extra_states)
    setpoint = Setpoint(mu[0], signal_values(mp, mu, np.zeros((1, k)), control)[0])

    def field(x: np.ndarray) -> np.ndarray:
        a, b, _ = closed_loop_rates(mp, x[None, :9], x[None, 9:], control, vehicle.hydrodynamics, rho, thrust,
                                    setpoint)
        return np.concatenate([a[0], b[0]])

    return field, np.concatenate([mu[0], np.zeros(k)]), mp, mu


def central_jacobian(fun, at: np.ndarray, h: float = 1e-7) -> np.ndarray:
    """d fun / dx at ``at`` by central differences of step h, columns by coordinate."""
    return np.stack([(fun(at + h * e) - fun(at - h * e)) / (2 * h) for e in np.eye(len(at))], axis=-1)


@pytest.mark.parametrize("speed", [0.5, 1.5])
def test_linear_model_is_the_nonlinear_closed_loop_differentiated(speed: float) -> None:
    """A_closed of the model equals central differences of the nonlinear closed loop (the
    physical field with its fins, drag and holding thrust, the actuators driven by the law,
    heading, depth and integrators) at the motion, and the motion is its equilibrium."""
    field, x0, mp, mu = nonlinear_closed_loop(FINNED, AUTOPILOT, speed)
    assert np.abs(field(x0)).max() <= 1e-12
    model = linear_model(mp, mu, AUTOPILOT, FINNED.hydrodynamics, np.array([FINNED.fluid_density]))
    jac = central_jacobian(field, x0)
    np.testing.assert_allclose(model.a_closed[0], jac, rtol=0, atol=1e-7 * np.abs(jac).max())


def test_fin_deflection_sign_convention() -> None:
    """A positive deflection of an aft rudder yaws the nose to starboard (N > 0), of an aft
    stern plane pitches it up (M > 0), with lift k u|u| per radian, k = 1/2 rho S c."""
    from vehstab.physics.feedback import actuator_forces

    hydro = FINNED.hydrodynamics
    forces = actuator_forces(AUTOPILOT, hydro, FINNED.fluid_density, np.array([1.0, 0, 0, 0, 0, 0]))
    rudder, stern = forces[:, 0], forces[:, 1]
    k = fin_gain(hydro.fins[0], FINNED.fluid_density, deflection=True)
    assert rudder[1] == pytest.approx(-k) and rudder[5] > 0 and stern[2] == pytest.approx(k) and stern[4] > 0
    assert hydro.fins[0].x < 0 and hydro.fins[1].x < 0


def test_autopilot_loop_margins_match_an_independent_computation() -> None:
    """Loop-at-a-time margins of the autopilot (each loop broken at its actuator, the other
    closed), against a second implementation (complex-step Jacobians, a dense frequency
    grid polished by Newton, python-control's margin() on its own state space): the rudder
    loop's lower gain margin, phase margin, delay margin and disk margin, the stern loop's
    phase and disk margins (it has no gain margin), and the rudder's three crossovers at
    1 m/s."""
    layer = closed(dataclasses.replace(FINNED, control=AUTOPILOT))
    rudder, stern = layer.margins["rudder"], layer.margins["stern"]
    np.testing.assert_allclose(rudder.gain_lower, [0.0668324615, 0.0252255506, 0.0145103874], rtol=1e-8)
    assert np.all(np.isnan(rudder.gain_upper)) and np.all(np.isnan(stern.gain_lower))
    assert np.all(np.isnan(stern.gain_upper))
    np.testing.assert_allclose(rudder.phase_margin, [97.708064, 93.6377941, 94.0552534], rtol=1e-7)
    np.testing.assert_allclose(rudder.delay_margin, [0.950378141, 0.208075087, 0.0943215058], rtol=1e-7)
    np.testing.assert_allclose(rudder.disk_alpha, [1.569229593, 1.831835220, 1.906331859], rtol=1e-8)
    np.testing.assert_allclose(stern.phase_margin, [60.544971, 77.8370902, 84.6377102], rtol=1e-7)
    np.testing.assert_allclose(stern.disk_alpha, [1.156449800, 1.534952690, 1.742871367], rtol=1e-8)
    crossings = rudder.crossovers[1][np.isfinite(rudder.crossovers[1])]
    np.testing.assert_allclose(crossings, [7.401622901, 7.568908893, 7.854317580], rtol=1e-8)


def test_a_gain_margin_is_where_the_closed_loop_loses_stability() -> None:
    """The rudder loop's lower gain margin k*: scaling every rudder gain by k* puts the
    closed loop's slowest eigenvalue on the imaginary axis, and the loop is unstable below."""
    layer = closed(dataclasses.replace(FINNED, control=AUTOPILOT))
    k_star = layer.margins["rudder"].gain_lower
    for i, speed in enumerate(SPEEDS):
        rates = []
        for factor in (0.999, 1.001):
            gains = tuple(dataclasses.replace(g, value=g.value * k_star[i] * factor) if g.actuator == 0 else g
                          for g in AUTOPILOT.gains)
            scaled = dataclasses.replace(AUTOPILOT, gains=gains)
            at = closed(dataclasses.replace(FINNED, control=scaled), AxialMotion("c", 0, speed))
            rates.append(float(at.growth_rate[0]))
        assert rates[0] > 0 > rates[1], (speed, rates)


# --------------------------------------------------------------------------- issue 27, item 6

RATES_ONLY = (ROOT / "configs" / "remus100_autopilot.yaml").read_text().replace(
    "rudder: {psi: 0.8, r: 4, int_psi: 0.04}", "rudder: {r: 4}").replace(
    "stern: {theta: 5, q: 2, w: 5, z: -0.5, int_z: -0.005}", "stern: {q: 2}")


def test_a_zero_gain_is_no_gain(tmp_path: Path) -> None:
    """Rudder {r: 4}, stern {q: 2} is asymptotically stable at 1 m/s; a psi (or int_z) gain
    of 0 is the same controller: it carried a heading state whose zero eigenvalue made the
    sweep's psi = 0 point inconclusive and boundary report a threshold at 2.7e-8.  Now the
    answer at a zero gain is bit for bit the answer without it, batched or not."""
    import json

    from tests.test_reliability import invoke
    from vehstab.config import parse_config

    docs = []
    for text in (RATES_ONLY, RATES_ONLY.replace("rudder: {r: 4}", "rudder: {r: 4, psi: 0, int_z: 0}")):
        path = tmp_path / "v.yaml"
        path.write_text(text, encoding="utf-8")
        res = invoke("analyze", str(path), "-e", "cruise-1.0", "-f", "json")
        assert res.exit_code == 0, res.output
        docs.append(json.loads(res.stdout)["results"])
    assert docs[0] == docs[1]
    assert docs[0][0]["closed_loop"]["verdict"] == "asymptotically_stable"
    cfg = parse_config(RATES_ONLY)
    control = cfg.vehicle.control
    swept = dataclasses.replace(cfg.vehicle, control=Control(control.shaping, control.actuators,
                                                             control.gains + (Gain(0, "psi", np.array([0.0, 0.5])),)))
    one, many = classify(cfg.vehicle, cfg.motions[1]), classify(swept, cfg.motions[1])
    loop, loops = one.layers["closed_loop"], many.layers["closed_loop"]
    assert loops.verdict[0] == loop.verdict[0] == loops.verdict[1]
    assert loops.growth_rate[0] == loop.growth_rate[0]
    path.write_text(RATES_ONLY, encoding="utf-8")
    res = invoke("boundary", str(path), "-e", "cruise-1.0", "--solve", "control.gains.rudder.psi", "--within", "0:1")
    assert res.exit_code == 0 and "no closed_loop verdict change" in res.output, res.output


# --------------------------------------------------------------------------- issue 27, item 9

GIMBAL = """
fluid_density: 1000
semiaxes: [1.1, .2, .2]
hydrodynamics:
  derivatives: {X_u|u|: -12, K_p: -3, Y_v: -275, Z_w: -100, M_q: -67, N_r: -67}
control:
  actuators:
    - {name: roll, torque: [1, 0, 0]}
    - {name: pitch, torque: [0, 1, 0]}
    - {name: yaw, torque: [0, 0, 1]}
  gains:
    roll: {phi: 143, p: 4.7}
    pitch: {theta: 50, q: 10}
    yaw: {psi: 20, r: 10}
equilibria:
  - {name: dive, family: state, omega: [0, 0, 0], velocity: [0.5, 0, 0], gravity_direction: [GAMMA]}
"""


@pytest.mark.parametrize("h, verdict", [(1e-4, "inconclusive"), (1e-7, "inconclusive"), (0.05, "asymptotically_stable")])
def test_next_to_gimbal_lock_the_verdict_says_so(h: float, verdict: str) -> None:
    """Issue 27: l = 0, torque actuators with phi/theta/psi gains, b1 0.0057 deg from the
    vertical (h = Gamma3 = 1e-4): 'asymptotically stable' with no warning, while simulate
    diverged.  The law's angles are ill-conditioned there (d(phi, theta)/dGamma ~ 1/h), so
    below h = 0.01 the verdict is inconclusive and says why; the refusal starts only where
    psi_dot has no correct digit (h^2 <= eps), not at h^2 = 1e-9; at 2.9 deg it is decided."""
    from vehstab.config import parse_config

    gamma = f"{float(np.sqrt(1 - h * h))!r}, 0, {h!r}"
    cfg = parse_config(GIMBAL.replace("GAMMA", gamma))
    (r,) = analyze(cfg.vehicle, list(cfg.motions))
    block = r.closed_loop
    assert block["verdict"] == verdict
    if verdict == "inconclusive":
        assert block["near_gimbal_lock"]["distance"] == pytest.approx(h, rel=1e-9)
        assert "gimbal lock" in block["notes"][0] and "feed back the body rates" in block["notes"][0]
    else:
        assert "near_gimbal_lock" not in block


def test_gimbal_lock_itself_is_refused() -> None:
    from vehstab.config import parse_config
    from vehstab.errors import ConfigError

    with pytest.raises(ConfigError, match="b1 points along gravity"):
        parse_config(GIMBAL.replace("GAMMA", "1, 0, 1e-9"))
