"""Actuator dynamics (issue 24 item 1): a servo per actuator, first order
delta_dot = W (delta_cmd - delta) or second order delta_ddot = W^2 (delta_cmd - delta) - 2 Z W delta_dot,
as states of the closed loop (docs/physics.md, "Real loops").

Every number is checked against a second computation done here:

(a) the margins of each loop broken at its command, BEFORE its servo, against the loop
    transfer function built by hand from ``linearize``'s open-loop plant (A, B, C of the
    servo-less vehicle), L(jw) = K (jwI - A_o)^-1 B W / (jw + W) with the other loop closed
    through its own servo, its gain crossovers found by a grid and brentq;
(b) the limit W -> infinity: W = 1e6 rad/s gives today's margins;
(c) the closed-loop eigenvalues: the layer's and ``linearize``'s against those of the
    augmented matrix [[A, B], [-W G C, -W I]] built by hand (and its second-order analogue);
(d) the shipped REMUS autopilot at cruise-1.0 with a 10 rad/s first-order servo on both fins:
    the rudder's phase margin falls from 93.64 to 50.21 deg and the stern's from 77.84 to
    48.31 deg (docs/physics.md's independent python-control values: 50.21, 48.31), and the
    stern servo's bandwidth below which the loop is lost, 1.02 rad/s;
and the simulation's servo (the nonlinear closed loop differentiated is the model), its
clipped output, the sweep parameters and the refusals of bad input.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import vehstab
from tests.test_reliability import assert_refused, invoke
from vehstab.config import load_config, parse_config
from vehstab.errors import ConfigError, ModelError
from vehstab.physics.control import Actuator, Servo
from vehstab.physics.equilibria import AxialMotion, axial_state
from vehstab.physics.feedback import ClosedLoop, Setpoint, signal_values
from vehstab.physics.mass_properties import mass_properties
from vehstab.pipeline.analysis import classify
from vehstab.stability.closed_loop.model import linear_model
from vehstab.stability.dissipative.layer import holding_forces

ROOT = Path(__file__).resolve().parent.parent
CFG = load_config(ROOT / "configs" / "remus100_autopilot.yaml")
VEHICLE = CFG.vehicle
CRUISE = next(m for m in CFG.motions if m.name == "cruise-1.0")


def with_servos(*servos: Servo | None, vehicle=VEHICLE):
    """The autopilot vehicle with these servos on its actuators (rudder, stern)."""
    acts = tuple(dataclasses.replace(a, servo=s) for a, s in zip(vehicle.control.actuators, servos))
    return dataclasses.replace(vehicle, control=dataclasses.replace(vehicle.control, actuators=acts))


def layer_of(vehicle, motion=CRUISE):
    return classify(vehicle, motion).layers["closed_loop"]


# The servo-less plant in linearize's coordinates: x_dot = A x + B u, y = C x, u = -G y.
PLANT = vehstab.linearize(CFG, "cruise-1.0", closed_loop=False)
LAW = VEHICLE.control.gain_matrix() @ PLANT.c            # u = -LAW x


def servo_block(bandwidth: float, damping: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_s, b_s, c_s) of a servo from command to deflection: W/(s + W) or
    W^2/(s^2 + 2 Z W s + W^2)."""
    if damping is None:
        return np.array([[-bandwidth]]), np.array([bandwidth]), np.array([1.0])
    return (np.array([[0.0, 1.0], [-bandwidth**2, -2 * damping * bandwidth]]), np.array([0.0, bandwidth**2]),
            np.array([1.0, 0.0]))


def servo_gain(s: np.ndarray, bandwidth: float, damping: float | None) -> np.ndarray:
    return bandwidth / (s + bandwidth) if damping is None else bandwidth**2 / (s**2 + 2 * damping * bandwidth * s
                                                                                + bandwidth**2)


def hand_loop(w: np.ndarray, loop: int, bandwidth: float, damping: float | None = None) -> np.ndarray:
    """L(jw) of actuator ``loop`` broken at its command, the other closed through its own
    servo: K (jwI - A_o)^-1 B W / (jw + W) (or the second-order servo's W^2 / (...)),
    A_o the plant with the other loop closed through its servo."""
    other = 1 - loop
    a, n = PLANT.a, PLANT.a.shape[0]
    a_s, b_s, c_s = servo_block(bandwidth, damping)
    k = len(b_s)
    a_o = np.zeros((n + k, n + k))
    a_o[:n, :n], a_o[n:, n:] = a, a_s
    a_o[:n, n:] = np.outer(PLANT.b[:, other], c_s)              # the other fin's force from its deflection
    a_o[n:, :n] = -np.outer(b_s, LAW[other])                     # its servo driven by its law
    b = np.concatenate([PLANT.b[:, loop], np.zeros(k)])
    gain = np.concatenate([LAW[loop], np.zeros(k)])
    s = 1j * np.atleast_1d(np.asarray(w, float))
    x = np.linalg.solve(s[:, None, None] * np.eye(n + k) - a_o, np.broadcast_to(b, (len(s), n + k))[..., None]
                        .astype(complex))[..., 0]
    return (x @ gain) * servo_gain(s, bandwidth, damping)


def hand_phase_margin(loop: int, bandwidth: float, damping: float | None = None) -> tuple[float, np.ndarray]:
    """The phase margin of smallest magnitude over the gain crossovers (|L| = 1, from sign
    changes on a dense log grid refined by brentq), and the crossovers."""
    grid = np.logspace(-4, 3, 100_001)
    mag = np.abs(hand_loop(grid, loop, bandwidth, damping)) - 1.0
    cross = np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))
    roots = np.array([brentq(lambda w: abs(hand_loop(w, loop, bandwidth, damping)[0]) - 1.0, grid[i], grid[i + 1],
                             xtol=1e-14, rtol=1e-15) for i in cross])
    pm = 180.0 + np.degrees(np.angle(hand_loop(roots, loop, bandwidth, damping)))
    pm = np.where(pm > 180.0, pm - 360.0, pm)
    return float(pm[np.argmin(np.abs(pm))]), roots


# --------------------------------------------------------------------------- (a) margins by hand

@pytest.mark.slow
@pytest.mark.parametrize("bandwidth, damping", [(5.0, None), (10.0, None), (12.0, 0.7)])
def test_margins_with_a_servo_match_the_loop_built_by_hand(bandwidth: float, damping: float | None) -> None:
    """Each loop broken at its command (before its servo): vehstab's phase margin and
    crossovers against L(jw) = K (jwI - A)^-1 B W/(jw + W) of linearize's open-loop plant
    (and W^2/((jw)^2 + 2 Z W jw + W^2) for a second-order servo)."""
    layer = layer_of(with_servos(Servo(bandwidth, damping), Servo(bandwidth, damping)))
    for loop, name in enumerate(("rudder", "stern")):
        pm, crossovers = hand_phase_margin(loop, bandwidth, damping)
        margins = layer.margins[name]
        assert abs(float(margins.phase_margin[0]) - pm) <= 1e-6, (name, margins.phase_margin, pm)
        found = margins.crossovers[0][np.isfinite(margins.crossovers[0])]
        np.testing.assert_allclose(found, crossovers, rtol=1e-9, atol=0)


# --------------------------------------------------------------------------- (b) W -> infinity

def fast_margins(bandwidth: float) -> dict[str, object]:
    """The margins kernel on the layer's own broken loops of the model with a servo of
    ``bandwidth`` on both fins (without the verdict, which a 1e6 rad/s servo makes
    inconclusive: the tolerances are relative to ||A||_F >= W)."""
    from vehstab.pipeline.analysis import build_points
    from vehstab.stability.closed_loop.layer import loop_states
    from vehstab.stability.closed_loop.margins import loop_margins
    from vehstab.stability.dissipative.smoothness import points_nu
    from vehstab.stability.ideal.tolerances import Tolerances

    vehicle = with_servos(Servo(bandwidth), Servo(bandwidth))
    points = build_points(vehicle, CRUISE, Tolerances())
    mu = loop_states(points, np.array([9]))[:, :9]
    model = linear_model(points.mp, mu, vehicle.control, vehicle.hydrodynamics,
                         np.array([float(vehicle.fluid_density)]), points_nu(points))
    a = model.restricted(model.a_closed)
    out = {}
    for j, name in enumerate(("rudder", "stern")):
        b = model.restricted_input(model.b[:, :, j])
        c = model.restricted_output(np.einsum("ns,nsx->nx", model.gains[:, j, :], model.c))
        out[name] = loop_margins(a, b, c)
    return out


MARGIN_FIELDS = ("phase_margin", "delay_margin", "disk_alpha", "gain_lower")


def assert_close_margins(ideal, fast, rtol: float) -> None:
    for field in MARGIN_FIELDS:
        x, y = float(np.asarray(getattr(ideal, field))[0]), float(np.asarray(getattr(fast, field))[0])
        assert np.isnan(x) == np.isnan(y), field
        if np.isfinite(x):
            assert abs(y - x) <= rtol * abs(x), (field, x, y)


def test_a_very_fast_servo_recovers_the_ideal_margins() -> None:
    """W = 1e6 rad/s: every margin within 1e-4 (relative) of the loop without servo, and
    the phase margins fall by the servo's lag at the crossover, atan(w_c / W) (~4e-4 deg).
    Through the layer at W = 1e5 rad/s, where the verdict still decides (at 1e6 it is
    inconclusive: its tolerance, 1e-7 ||A||_F, exceeds the slowest decay, 0.0124 1/s)."""
    ideal = layer_of(VEHICLE)
    kernel = fast_margins(1e6)
    layer = layer_of(with_servos(Servo(1e5), Servo(1e5)))
    assert layer.verdict_at(0).value == ideal.verdict_at(0).value == "asymptotically_stable"
    assert layer_of(with_servos(Servo(1e6), Servo(1e6))).verdict_at(0).value == "inconclusive"
    for name in ("rudder", "stern"):
        a = ideal.margins[name]
        assert_close_margins(a, kernel[name], 1e-4)
        assert_close_margins(a, layer.margins[name], 1e-4)
        w_c = float(a.crossovers[0][np.nanargmin(np.abs(a.phase_margins[0]))])
        lag = np.degrees(np.arctan(w_c / 1e6))
        assert float(a.phase_margin[0] - kernel[name].phase_margin[0]) == pytest.approx(lag, rel=0.05)


# --------------------------------------------------------------------------- (c) eigenvalues by hand

def sorted_eig(z: np.ndarray) -> np.ndarray:
    z = np.asarray(z)
    return z[np.lexsort((np.round(z.imag, 9), np.round(z.real, 9)))]


@pytest.mark.parametrize("damping", [None, 0.6])
def test_closed_loop_eigenvalues_are_those_of_the_augmented_matrix(damping: float | None) -> None:
    """The layer's spectrum and linearize's closed loop, with a servo on both fins, against
    the augmented matrix built by hand from the servo-less open-loop plant (A, B, C, G):
    first order [[A, B], [-W G C, -W I]]; second order with (delta, delta_dot) per fin."""
    w = 8.0
    vehicle = with_servos(Servo(w, damping), Servo(w, damping))
    a, b, law = PLANT.a, PLANT.b, LAW
    n, m = a.shape[0], b.shape[1]
    if damping is None:
        aug = np.block([[a, b], [-w * law, -w * np.eye(m)]])
    else:
        zero = np.zeros((m, m))
        aug = np.block([[a, b, np.zeros((n, m))], [np.zeros((m, n)), zero, np.eye(m)],
                        [-w * w * law, -w * w * np.eye(m), -2 * damping * w * np.eye(m)]])
    expected = sorted_eig(np.linalg.eigvals(aug))
    layer = layer_of(vehicle)
    got = sorted_eig(layer.spectrum.at(0))
    assert len(got) == n + m * (1 if damping is None else 2)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    system = vehstab.linearize(vehicle, CRUISE)
    np.testing.assert_allclose(sorted_eig(system.eigenvalues), expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    servo_names = (["servo_rudder", "servo_stern"] if damping is None else
                   ["servo_rudder", "servo_rudder_rate", "servo_stern", "servo_stern_rate"])
    assert system.states[-len(servo_names):] == servo_names
    assert vehicle.control.extra_states[-len(servo_names):] == tuple(servo_names)


def test_open_loop_linearize_keeps_the_servo_with_the_command_as_input() -> None:
    """--open-loop: the servo is part of the plant; B drives the servo (W in its row), the
    fin's force moves to the servo state's column, and closing u = -G C x gives the closed loop."""
    w = 10.0
    vehicle = with_servos(Servo(w), Servo(w))
    open_ = vehstab.linearize(vehicle, CRUISE, closed_loop=False)
    n = PLANT.a.shape[0]
    np.testing.assert_allclose(open_.a[:n, :n], PLANT.a, atol=1e-12 * np.abs(PLANT.a).max())
    np.testing.assert_allclose(open_.a[:n, n:], PLANT.b, atol=1e-12 * np.abs(PLANT.b).max())
    np.testing.assert_allclose(open_.b, np.vstack([np.zeros_like(PLANT.b), w * np.eye(2)]), atol=1e-12)
    closed = vehstab.linearize(vehicle, CRUISE)
    gains = vehicle.control.gain_matrix()
    np.testing.assert_allclose(closed.a, open_.a - open_.b @ gains @ open_.c, atol=1e-9 * np.abs(closed.a).max())
    assert open_.units["servo_rudder"] == "rad"


# --------------------------------------------------------------------------- (d) the shipped autopilot

def test_the_shipped_autopilot_with_a_10_rad_s_servo() -> None:
    """cruise-1.0, a 10 rad/s first-order servo on both fins: the rudder loop's phase margin
    falls from 93.6378 to 50.2146 deg and the stern's from 77.8371 to 48.3098 deg
    (docs/physics.md: 50.21 and 48.31 from python-control on the augmented model); the slow
    modes barely move (growth -0.01242 1/s with or without the servo)."""
    ideal, lagged = layer_of(VEHICLE), layer_of(with_servos(Servo(10.0), Servo(10.0)))
    assert float(ideal.margins["rudder"].phase_margin[0]) == pytest.approx(93.6377941, abs=1e-6)
    assert float(ideal.margins["stern"].phase_margin[0]) == pytest.approx(77.8370902, abs=1e-6)
    assert float(lagged.margins["rudder"].phase_margin[0]) == pytest.approx(50.2146323, abs=1e-6)
    assert float(lagged.margins["stern"].phase_margin[0]) == pytest.approx(48.3098143, abs=1e-6)
    assert float(lagged.margins["rudder"].delay_margin[0]) == pytest.approx(0.1148494, abs=1e-6)
    assert float(lagged.growth_rate[0]) == pytest.approx(float(ideal.growth_rate[0]), abs=1e-6)


@pytest.mark.parametrize("motion, bandwidth, rudder, stern", [
    ("cruise-1.0", 5.0, 40.51, 32.21), ("cruise-1.5", 10.0, 47.33, 39.37), ("cruise-1.5", 5.0, 37.51, 25.11)])
def test_the_autopilot_margins_with_servos_match_the_independent_table(motion: str, bandwidth: float, rudder: float,
                                                                      stern: float) -> None:
    """docs/physics.md's table (python-control on the augmented model, both fins with the
    same first-order servo), to the two decimals it gives."""
    layer = layer_of(with_servos(Servo(bandwidth), Servo(bandwidth)), next(m for m in CFG.motions if m.name == motion))
    assert float(layer.margins["rudder"].phase_margin[0]) == pytest.approx(rudder, abs=0.006)
    assert float(layer.margins["stern"].phase_margin[0]) == pytest.approx(stern, abs=0.006)


@pytest.mark.slow
def test_the_stern_servo_bandwidth_below_which_the_loop_is_lost() -> None:
    """boundary on control.actuators.1.servo.bandwidth (rudder servo at 10 rad/s): the
    closed loop is lost below W = 1.022 rad/s (docs/physics.md: about 1.02), and the growth
    rate changes sign there."""
    cfg = dataclasses.replace(CFG, vehicle=with_servos(Servo(10.0), Servo(10.0)))
    found = vehstab.find_thresholds(cfg, "control.actuators.1.servo.bandwidth", within=(0.2, 10.0),
                                    equilibrium="cruise-1.0")
    values = [t.value for t in found]
    assert len(values) == 1 and values[0] == pytest.approx(1.0224411, abs=1e-6)
    for w, sign in ((values[0] * 0.99, 1), (values[0] * 1.01, -1)):
        assert np.sign(layer_of(with_servos(Servo(10.0), Servo(w))).growth_rate[0]) == sign


@pytest.mark.slow
def test_a_bandwidth_sweep_is_the_points_one_at_a_time() -> None:
    cfg = dataclasses.replace(CFG, vehicle=with_servos(Servo(10.0), Servo(10.0)))
    ds = vehstab.sweep_grid(cfg, "cruise-1.0", **{"control.actuators.0.servo.bandwidth": [3.0, 10.0, 30.0]})
    column = np.asarray(ds["rudder_phase_margin"]).ravel()
    for w, value in zip((3.0, 10.0, 30.0), column):
        one = layer_of(with_servos(Servo(w), Servo(10.0)))
        assert value == pytest.approx(float(one.margins["rudder"].phase_margin[0]), abs=1e-9)


# --------------------------------------------------------------------------- simulate's servo

def test_the_simulated_servo_is_the_linear_models_servo() -> None:
    """Central differences of the nonlinear closed loop that simulate integrates (the servo
    state driven by the command, its deflection driving the fin) equal the model's A_closed,
    for a first- and a second-order servo, and the motion is its equilibrium."""
    vehicle = with_servos(Servo(10.0), Servo(6.0, 0.7))
    control = vehicle.control
    mp = mass_properties(vehicle)
    mu = axial_state(mp, AxialMotion("c", 0, 1.0))
    rho = np.atleast_1d(np.asarray(vehicle.fluid_density, float))
    thrust, _ = holding_forces(mp, vehicle.hydrodynamics, rho, mu[None, :])
    k = len(control.extra_states)
    setpoint = Setpoint(mu, signal_values(mp, mu, np.zeros(k), control))
    loop = ClosedLoop(mp, control, vehicle.hydrodynamics, float(vehicle.fluid_density), thrust[0], setpoint)

    def field(x: np.ndarray) -> np.ndarray:
        a, b, _ = loop.rates(x[:9], x[9:])
        return np.concatenate([a, b])

    x0 = np.concatenate([mu, np.zeros(k)])
    assert np.abs(field(x0)).max() <= 1e-12
    h = 1e-7
    jac = np.stack([(field(x0 + h * e) - field(x0 - h * e)) / (2 * h) for e in np.eye(9 + k)], axis=-1)
    model = linear_model(mp, mu[None, :], control, vehicle.hydrodynamics, rho)
    np.testing.assert_allclose(model.a_closed[0], jac, rtol=0, atol=1e-7 * np.abs(jac).max())


def test_the_servo_output_is_clipped_at_the_limit() -> None:
    """With saturate, a servo deflection beyond the actuator's limit applies the limit, and
    the servo is driven by the clipped command."""
    vehicle = with_servos(Servo(10.0), None)
    control = vehicle.control
    mp = mass_properties(vehicle)
    mu = axial_state(mp, AxialMotion("c", 0, 1.0))
    k = len(control.extra_states)
    setpoint = Setpoint(mu, signal_values(mp, mu, np.zeros(k), control))
    loop = ClosedLoop(mp, control, vehicle.hydrodynamics, float(vehicle.fluid_density), np.zeros(6),
                      setpoint, saturate=True)
    extra = np.zeros(k)
    extra[control.servo_columns()[0]] = 1.0                      # 57 deg, beyond the 30 deg limit
    values = loop.values(mu, extra)
    applied = loop.applied(values, loop.law(values))
    assert applied[0] == pytest.approx(np.radians(30)) and applied[1] == loop.law(values)[1]
    heading = mu.copy()
    extra = np.zeros(k)
    extra[list(control.extra_states).index("psi")] = -3.0        # -172 deg (the law wraps the heading error to
    #                                                               (-180, 180] deg): 0.8 x 3 rad, beyond the limit
    _, rates, command = loop.rates(heading, extra)
    assert command[0] == pytest.approx(np.radians(30))
    assert rates[control.servo_columns()[0]] == pytest.approx(10.0 * np.radians(30))


@pytest.mark.slow
def test_a_heading_step_through_lagging_fins_settles_and_the_fin_lags_its_demand() -> None:
    """simulate --step psi=10deg with a 10 rad/s second-order servo (Z = 0.7) on the rudder:
    the heading settles on its new set-point (integral action), and the fin's peak deflection
    is below the law's peak demand, the step's kick filtered by the servo; the run's extra
    states end with the servo's.  Over 100 s (the default is 120.6 s): psi is within 1e-3 of
    the step from about 90 s on, so the final error is still checked to 0.01 deg."""
    vehicle = with_servos(Servo(10.0, 0.7), Servo(10.0))
    run = vehstab.simulate(vehicle, CRUISE, steps={"psi": np.radians(10)}, duration=100.0)
    assert run.consistent, run.note if hasattr(run, "note") else run
    summary = run.closed_loop.summary
    assert summary["extra_states"][-3:] == ["servo_rudder", "servo_rudder_rate", "servo_stern"]
    rudder = summary["commands"][0]
    assert rudder["peak_command"] < 0.9 * rudder["peak_demand"]
    assert summary["steps"][0]["settled"] and abs(summary["steps"][0]["final_error"]) < 0.01


# --------------------------------------------------------------------------- input

FINS = ("semiaxes: [0.8, 0.095, 0.095]\nhydrodynamics:\n  fins:\n"
        "    - {name: rudder, plane: vertical, area: 0.0133, x: -0.6827, lift_slope: 3.12}\n"
        "control:\n  actuators:\n")                                       # the actuator on line 7

BAD = [
    ("bandwidth-zero", "    - {name: r, fin: rudder, servo: {bandwidth: 0}}\n", (7, 49),
     "control.actuators[0].servo.bandwidth", ("must be > 0", "(got 0)", "rad/s")),
    ("bandwidth-negative", "    - {name: r, fin: rudder, servo: {bandwidth: -3}}\n", (7, 49),
     "control.actuators[0].servo.bandwidth", ("must be > 0", "(got -3)")),
    ("bandwidth-nan", "    - {name: r, fin: rudder, servo: {bandwidth: .nan}}\n", (7, 49),
     "control.actuators[0].servo.bandwidth", ("must be finite",)),
    ("bandwidth-inf", "    - {name: r, fin: rudder, servo: {bandwidth: .inf}}\n", (7, 49),
     "control.actuators[0].servo.bandwidth", ("must be finite",)),
    ("bandwidth-missing", "    - {name: r, fin: rudder, servo: {damping: 0.7}}\n", (7, 37),
     "control.actuators[0].servo.bandwidth", ("required key 'bandwidth' is missing",)),
    ("damping-zero", "    - {name: r, fin: rudder, servo: {bandwidth: 10, damping: 0}}\n", (7, 62),
     "control.actuators[0].servo.damping", ("must be > 0", "(got 0)")),
    ("damping-negative", "    - {name: r, fin: rudder, servo: {bandwidth: 10, damping: -0.5}}\n", (7, 62),
     "control.actuators[0].servo.damping", ("must be > 0",)),
    ("unknown-key", "    - {name: r, fin: rudder, servo: {bandwith: 10}}\n", (7, 38),
     "control.actuators[0].servo.bandwith", ("unknown key", "did you mean 'bandwidth'?")),
    ("not-a-mapping", "    - {name: r, fin: rudder, servo: 10}\n", (7, 37), "control.actuators[0].servo",
     ("must be a mapping", "{bandwidth: W}")),
    ("state-names-clash", "    - {name: a, fin: rudder, servo: {bandwidth: 10, damping: 0.7}}\n"
     "    - {name: a_rate, torque: [0, 0, 1], servo: {bandwidth: 10}}\n", (8, 14), "control.actuators[1].name",
     ("its servo's state servo_a_rate is already a state of the servo of control.actuators[0]",)),
]


def assert_refused_at(line: str, position: tuple[int, int], key: str, needles: tuple[str, ...]) -> None:
    """``FINS`` with the actuator ``line`` is a ConfigError at ``key``, line and column
    ``position``, whose message holds every needle (shared with test_delays)."""
    with pytest.raises(ConfigError) as info:
        parse_config(FINS + line, "v.yaml")
    err = info.value
    assert (err.key_path, (err.line, err.column)) == (key, position), str(err)
    for needle in needles:
        assert needle in err.message, (needle, err.message)


def assert_validate_refuses(tmp_path: Path, case: tuple) -> None:
    """``vehstab validate`` of that file exits 2 with the positioned message."""
    _, line, (row, column), key, needles = case
    path = tmp_path / "vehicle.yaml"
    path.write_text(FINS + line, encoding="utf-8")
    assert_refused(invoke("validate", str(path)), f"{path}:{row}:{column}", key, needles)


@pytest.mark.parametrize("case_id, line, position, key, needles", BAD, ids=[c[0] for c in BAD])
def test_bad_servo_is_refused_at_its_key(case_id: str, line: str, position: tuple[int, int], key: str,
                                         needles: tuple[str, ...]) -> None:
    assert_refused_at(line, position, key, needles)


def test_bad_servo_exits_2_with_a_positioned_message(tmp_path: Path) -> None:
    assert_validate_refuses(tmp_path, BAD[0])


def test_the_python_api_checks_a_servo_in_the_same_words() -> None:
    for kwargs, says in (({"bandwidth": 0.0}, "bandwidth: must be > 0"), ({"bandwidth": np.nan}, "must be finite"),
                         ({"bandwidth": 5.0, "damping": 0.0}, "damping: must be > 0"),
                         ({"bandwidth": "fast"}, "must be a number")):
        with pytest.raises(ModelError) as info:
            Servo(**kwargs)
        assert says in str(info.value), (kwargs, str(info.value))
    with pytest.raises(ModelError, match="servo"):
        Actuator("r", fin=0, servo=10.0)
    with pytest.raises(ModelError, match="servo_a_rate is already a state"):
        vehstab.Control(actuators=(Actuator("a", fin=0, servo=Servo(5.0, 0.5)),
                                   Actuator("a_rate", torque=(0, 0, 1), servo=Servo(5.0))))
    servo = Servo(10.0, 0.7)
    assert servo.order == 2 and Servo(10.0).order == 1
    assert vehstab.Servo is Servo


def test_the_servo_reads_back_and_sweeps() -> None:
    """parse -> control_document -> parse keeps the servo; the sweep parameters exist only
    where the config has the servo (damping only for a second-order one)."""
    from vehstab.config.control_checks import control_document
    from vehstab.sweep.parameters import available_parameters, lookup_parameter

    text = FINS + "    - {name: r, fin: rudder, servo: {bandwidth: 12, damping: 0.8}}\n  gains:\n    r: {r: 1}\n"
    cfg = parse_config(text)
    control = cfg.vehicle.control
    assert control.actuators[0].servo == Servo(12.0, 0.8)
    assert control.extra_states == ("servo_r", "servo_r_rate")
    doc = control_document(control, cfg.vehicle.hydrodynamics)
    assert doc["actuators"][0]["servo"] == {"bandwidth": 12.0, "damping": 0.8}
    motion = cfg.motions[0]
    names = available_parameters(cfg, motion)
    assert "control.actuators.0.servo.bandwidth" in names and "control.actuators.0.servo.damping" in names
    first = parse_config(FINS + "    - {name: r, fin: rudder, servo: {bandwidth: 12}}\n")
    param = lookup_parameter("control.actuators.0.servo.damping")
    assert "first-order servo" in param.needs(first, first.motions[0])
    assert "no actuator 3" in lookup_parameter("control.actuators.3.servo.bandwidth").needs(first, first.motions[0])
    assert param.positive and lookup_parameter("control.actuators.0.servo.bandwidth").unit == "rad/s"


def test_a_mode_that_lives_in_a_servo_is_named_after_its_actuator() -> None:
    from vehstab.stability.closed_loop.modes import state_group

    assert state_group("servo_rudder") == state_group("servo_rudder_rate") == "servo rudder"
    assert state_group("int_psi") == "int_psi" and state_group("psi") == "heading" and state_group("z") == "depth"


def test_a_fin_given_by_name_keeps_its_servo() -> None:
    """The Vehicle resolves a fin's name to its index (``resolve_fins``) without dropping the servo."""
    acts = tuple(dataclasses.replace(a, fin=VEHICLE.hydrodynamics.fins[a.fin].name, servo=Servo(10.0))
                 for a in VEHICLE.control.actuators)
    vehicle = dataclasses.replace(VEHICLE, control=dataclasses.replace(VEHICLE.control, actuators=acts))
    assert [a.fin for a in vehicle.control.actuators] == [0, 1]
    assert all(a.servo == Servo(10.0) for a in vehicle.control.actuators)
    assert float(layer_of(vehicle).margins["rudder"].phase_margin[0]) == pytest.approx(50.2146323, abs=1e-6)
