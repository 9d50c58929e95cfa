"""Actuator delays (issue 24 item 2): ``delay: T`` per actuator, the command reaching the
actuator T later (docs/physics.md, "Real loops"; docs/autopilot.md, "Delays").

Every number is checked against a second computation done here:

(a) the scalar DDE x_dot = -a x(t - T): its rightmost roots are W_0(-aT)/T (Lambert W, scipy),
    and it is stable iff aT < pi/2;
(b) the delay equation's rightmost roots of the shipped autopilot satisfy det Delta(s) = 0 for
    Delta(s) = sI - A + sum_k b_k K_k e^{-sT_k} built here from linearize's open-loop plant
    (A, B, C and the gains: other coordinates, no restriction, no balancing);
(c) with the rudder alone delayed at 1.5 m/s: stable just below its delay-free delay margin,
    unstable just above, and at T = that margin a root pair at +-j w_c of the delay-free loop;
(d) the margins with delays against L(jw) e^{-jwT} built here from the same plant (the other
    loop closed, and delayed where it is): the phase margin PM - w_c T at unchanged crossovers,
    the gain margins from a dense grid + brentq of its phase crossings, the disk margin from
    its peak of |1/(1 + L) - 1/2| on a dense grid;
and the config's refusals, the parameter for sweep/boundary.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar
from scipy.special import lambertw

import vehstab
from tests.test_reliability import invoke
from tests.test_servos import FINS, assert_refused_at, assert_validate_refuses
from vehstab.config import load_config, parse_config
from vehstab.errors import ModelError
from vehstab.physics.control import Actuator, Servo
from vehstab.pipeline.analysis import classify
from vehstab.stability.closed_loop.delayed import rightmost_roots

ROOT = Path(__file__).resolve().parent.parent
CFG = load_config(ROOT / "configs" / "remus100_autopilot.yaml")
VEHICLE = CFG.vehicle
MOTIONS = {m.name: m for m in CFG.motions}
PLANTS = {name: vehstab.linearize(CFG, name, closed_loop=False) for name in ("cruise-1.0", "cruise-1.5")}


def with_delays(*delays: float, servo: Servo | None = None):
    acts = tuple(dataclasses.replace(a, delay=t, servo=servo) for a, t in zip(VEHICLE.control.actuators, delays))
    return dataclasses.replace(VEHICLE, control=dataclasses.replace(VEHICLE.control, actuators=acts))


def layer_of(vehicle, motion: str = "cruise-1.5"):
    return classify(vehicle, MOTIONS[motion]).layers["closed_loop"]


def law(motion: str) -> np.ndarray:
    return VEHICLE.control.gain_matrix() @ PLANTS[motion].c         # u = -law x


def delta(s: complex, motion: str, delays) -> np.ndarray:
    """Delta(s) = sI - A + sum_k b_k law_k e^{-s T_k}, from linearize's plant (no servo)."""
    p = PLANTS[motion]
    k = law(motion)
    return s * np.eye(p.a.shape[0]) - p.a + sum(np.outer(p.b[:, j], k[j]) * np.exp(-s * t)
                                                 for j, t in enumerate(delays))


def hand_loop(w, loop: int, motion: str, delays, bandwidth: float | None = None) -> np.ndarray:
    """L(jw) of ``loop`` broken at its command (before its delay and servo), the other loop
    closed through its own: law_l (jwI - A + b_o h_o law_o)^-1 b_l h_l, with each actuator's
    h(s) = e^{-sT} W / (s + W) (W / (s + W) = 1 without a servo)."""
    p = PLANTS[motion]
    k = law(motion)
    other = 1 - loop
    out = []
    for x in np.atleast_1d(np.asarray(w, float)):
        s = 1j * x
        h = [np.exp(-s * t) * (1.0 if bandwidth is None else bandwidth / (s + bandwidth)) for t in delays]
        a_o = p.a - np.outer(p.b[:, other], k[other]) * h[other]
        out.append(k[loop] @ np.linalg.solve(s * np.eye(len(a_o)) - a_o, p.b[:, loop]) * h[loop])
    return np.asarray(out)


# --------------------------------------------------------------------------- (a) the scalar DDE

@pytest.mark.parametrize("a, t", [(1.0, 0.5), (1.0, 1.5), (2.0, 0.3), (0.7, 3.0)])
def test_scalar_dde_roots_are_lambert_w(a: float, t: float) -> None:
    found = rightmost_roots(np.zeros((1, 1)), -a * np.ones((1, 1, 1)), np.array([t]), 4)
    assert found.converged
    exact = lambertw(-a * t, 0) / t          # the principal branch holds the rightmost roots
    lead = found.roots[0]
    assert abs(lead.real - exact.real) <= 1e-12 and abs(abs(lead.imag) - abs(exact.imag)) <= 1e-12
    for r in found.roots[np.isfinite(found.roots)]:                 # every root found is one: r + a e^{-rT} = 0
        assert abs(r + a * np.exp(-r * t)) <= 1e-12 * (abs(r) + a)


def test_roots_of_many_systems_are_each_systems_alone() -> None:
    """rightmost_roots_many refines every system's starts together; each system's roots,
    residuals, degree and verdict are bit for bit those of rightmost_roots on it alone: the
    autopilot with one and with both loops delayed (one or two delays), and scalar equations
    (another dimension), one of them unsettled at every degree's tolerance or not."""
    from vehstab.stability.closed_loop.delayed import rightmost_roots_many

    def equation(motion: str, delays: tuple[float, float]):
        p, k = PLANTS[motion], law(motion)
        a0 = p.a - sum(np.outer(p.b[:, j], k[j]) for j, t in enumerate(delays) if t == 0)
        values = sorted({t for t in delays if t > 0})
        return a0, np.stack([-sum(np.outer(p.b[:, j], k[j]) for j, t in enumerate(delays) if t == v)
                             for v in values]), np.array(values)

    systems = [(np.array([[-1.0]]), np.array([[[a]]]), np.array([t])) for a, t in ((-0.5, 1.0), (-2.0, 1.0), (-1.2, 0.4))]
    systems += [equation("cruise-1.5", (0.05, 0.0)), equation("cruise-1.0", (0.1, 0.03)),
                equation("cruise-1.5", (0.2, 0.0))]
    many = rightmost_roots_many(systems, 6)
    for system, found in zip(systems, many):
        alone = rightmost_roots(*system, 6)
        assert np.array_equal(found.roots, alone.roots, equal_nan=True)
        assert np.array_equal(found.residual, alone.residual, equal_nan=True)
        assert (found.converged, found.nodes, found.reason) == (alone.converged, alone.nodes, alone.reason)
    assert {s[1].shape for s in systems} == {(1, 1, 1), (1, 12, 12), (2, 12, 12)}


@pytest.mark.parametrize("offset", [-1e-4, 1e-4])
def test_scalar_dde_is_stable_iff_a_t_below_half_pi(offset: float) -> None:
    t = np.pi / 2 * (1 + offset)
    found = rightmost_roots(np.zeros((1, 1)), -np.ones((1, 1, 1)), np.array([t]), 2)
    assert np.sign(found.roots[0].real) == np.sign(offset)
    at = rightmost_roots(np.zeros((1, 1)), -np.ones((1, 1, 1)), np.array([np.pi / 2]), 2)
    assert abs(at.roots[0].real) <= 1e-13 and abs(abs(at.roots[0].imag) - 1.0) <= 1e-13


# --------------------------------------------------------------------------- (b) the autopilot's roots

@pytest.mark.parametrize("motion, delays", [("cruise-1.5", (0.05, 0.05)), ("cruise-1.0", (0.05, 0.05)),
                                            ("cruise-1.5", (0.1, 0.0))])
def test_the_delayed_autopilot_roots_solve_the_characteristic_equation(motion: str, delays) -> None:
    layer = layer_of(with_delays(*delays), motion)
    assert layer.delay_decision[0].startswith("rightmost characteristic roots")
    roots = layer.spectrum.at(0)
    size = np.linalg.norm(PLANTS[motion].a, 2) + np.linalg.norm(PLANTS[motion].b @ law(motion), 2)
    for r in roots[:6]:
        sigma = np.linalg.svd(delta(complex(r), motion, delays), compute_uv=False)[-1]
        assert sigma <= 1e-9 * (abs(r) + size), (r, sigma)
    assert float(layer.growth_rate[0]) == pytest.approx(roots[0].real, abs=0)


# --------------------------------------------------------------------------- (c) the delay margin

def test_stable_exactly_while_the_delay_is_below_the_delay_margin() -> None:
    free = layer_of(VEHICLE)
    margin = float(free.margins["rudder"].delay_margin[0])
    assert margin == pytest.approx(0.0943, abs=5e-5)                 # docs/physics.md
    words = {}
    for factor in (0.99, 1.01):
        layer = layer_of(with_delays(margin * factor, 0.0))
        words[factor] = layer.table.verdict(layer.verdict[0]).value
    assert words == {0.99: "asymptotically_stable", 1.01: "unstable"}
    # at T = the margin a root pair sits on the axis at the crossover that sets it
    crossovers = free.margins["rudder"].crossovers[0]
    pm = free.margins["rudder"].phase_margins[0]
    w_c = crossovers[np.nanargmin(np.where(pm > 0, np.radians(pm) / crossovers, np.inf))]
    layer = layer_of(with_delays(margin, 0.0))
    roots = layer.spectrum.at(0)
    lead = roots[np.argmin(np.abs(roots - 1j * w_c))]
    assert abs(lead.real) <= 1e-8 * w_c and abs(lead.imag - w_c) <= 1e-8 * w_c, (lead, w_c)


@pytest.mark.parametrize("motion", ["cruise-1.0", "cruise-1.5"])
def test_the_delayed_deciding_mode_is_named_as_without_delay_in_the_limit(motion: str) -> None:
    """The delay equation's mode is named from the null vectors of Delta(s); as T -> 0 they
    are the eigenvectors, so a 1e-7 s delay names the same mode and loop as none."""
    free, tiny = layer_of(VEHICLE, motion), layer_of(with_delays(1e-7, 1e-7), motion)
    assert tiny.delay_decision[0] is not None and free.delay_decision[0] is None
    assert (tiny.mode[0], tiny.mode_loop[0]) == (free.mode[0], free.mode_loop[0])
    assert free.mode[0] == "int_z" and free.mode_loop[0] == "stern"


def test_the_mode_a_rudder_delay_destabilises_is_carried_by_the_rudder_loop() -> None:
    """0.1 s on the rudder at 1.5 m/s (beyond its 0.0943 s delay margin): the growing root is
    a lateral mode the rudder loop carries; the root's participation, checked here from the
    null vectors of Delta(s) built by hand from linearize's plant, is mostly lateral."""
    layer = layer_of(with_delays(0.1, 0.0))
    root = layer.spectrum.at(0)[0]
    assert root.real > 0 and layer.mode_loop[0] == "rudder"
    u, sv, vh = np.linalg.svd(delta(root, "cruise-1.5", (0.1, 0.0)))
    assert sv[-1] <= 1e-8 * sv[0]
    right, left = np.conj(vh[-1]), np.conj(u[:, -1])
    share = np.abs(right * left) / np.abs(right * left).sum()
    names = list(PLANTS["cruise-1.5"].states)
    lateral = sum(share[names.index(x)] for x in ("v", "p", "r", "phi", "psi", "int_psi"))
    assert lateral > 0.9
    assert all(part in ("sway", "roll", "yaw", "heading", "int_psi") for part in layer.mode[0].split("-"))


# --------------------------------------------------------------------------- (d) margins by hand

def hand_margins(loop: int, motion: str, delays, bandwidth: float | None = None) -> dict[str, float]:
    def hand_loop(w, loop, motion, delays):
        return globals()["hand_loop"](w, loop, motion, delays, bandwidth)

    grid = np.logspace(-3, 3, 20_001)      # 0.005 rad/s apart at the roll mode (7.6 rad/s, width 0.04)
    el = hand_loop(grid, loop, motion, delays)
    mag = np.log(np.abs(el))
    cross = np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))
    w_c = np.array([brentq(lambda w: np.log(abs(hand_loop(w, loop, motion, delays)[0])), grid[i], grid[i + 1],
                           xtol=1e-13, rtol=1e-14) for i in cross])
    pm = 180.0 + np.degrees(np.angle(hand_loop(w_c, loop, motion, delays)))
    pm = np.where(pm > 180.0, pm - 360.0, pm)
    phase = el.imag
    turn = np.flatnonzero((np.sign(phase[:-1]) != np.sign(phase[1:])))
    w_p = [brentq(lambda w: hand_loop(w, loop, motion, delays)[0].imag, grid[i], grid[i + 1], xtol=1e-13,
                  rtol=1e-14) for i in turn]
    k = np.array([-1.0 / hand_loop(w, loop, motion, delays)[0].real for w in w_p])
    upper = k[(k > 1) & (k < 1e6)].min(initial=np.inf)
    h = np.abs(1.0 / (1.0 + el) - 0.5)
    top = int(np.argmax(h))
    res = minimize_scalar(lambda x: -abs(1.0 / (1.0 + hand_loop(np.exp(x), loop, motion, delays)[0]) - 0.5),
                          bounds=(np.log(grid[top - 1]), np.log(grid[top + 1])), method="bounded",
                          options={"xatol": 1e-12})
    return {"crossovers": w_c, "pm": float(pm[np.argmin(np.abs(pm))]), "upper": float(upper),
            "alpha": 1.0 / max(-res.fun, h.max(), 0.5),
            "delay": float(np.min(np.where(pm > 0, np.radians(pm) / w_c, np.inf)))}


@pytest.mark.parametrize("motion, bandwidth", [("cruise-1.0", None), ("cruise-1.5", None), ("cruise-1.0", 10.0)])
@pytest.mark.slow
def test_margins_with_delays_match_the_loop_built_by_hand(motion: str, bandwidth: float | None) -> None:
    """With a 10 rad/s servo at cruise-1.0 the rudder loop crosses |L| = 1 three times, two of
    them 0.05 rad/s apart beside the roll mode (7.583, 7.631 rad/s): the grid must see them."""
    delays = (0.05, 0.05)
    layer = layer_of(with_delays(*delays, servo=None if bandwidth is None else Servo(bandwidth)), motion)
    free = layer_of(VEHICLE, motion)
    for loop, name in enumerate(("rudder", "stern")):
        m = layer.margins[name]
        assert bool(m.frequency_grid[0])
        hand = hand_margins(loop, motion, delays, bandwidth)
        found = m.crossovers[0][np.isfinite(m.crossovers[0])]
        np.testing.assert_allclose(found, hand["crossovers"], rtol=1e-9)
        assert float(m.phase_margin[0]) == pytest.approx(hand["pm"], abs=1e-7)
        assert float(m.delay_margin[0]) == pytest.approx(hand["delay"], rel=1e-8)
        assert float(m.gain_upper[0]) == pytest.approx(hand["upper"], rel=1e-8)
        assert float(m.disk_alpha[0]) == pytest.approx(hand["alpha"], rel=1e-6)
        if name == "rudder" and bandwidth is None:
            # the rudder loop alone delayed: the crossovers stay, each margin drops by w_c T
            alone = layer_of(with_delays(0.05, 0.0), motion).margins[name]
            w = free.margins[name].crossovers[0]
            w = w[np.isfinite(w)]
            np.testing.assert_allclose(alone.crossovers[0][np.isfinite(alone.crossovers[0])], w, rtol=1e-9)
            drop = free.margins[name].phase_margins[0][:len(w)] - np.degrees(w * 0.05)
            np.testing.assert_allclose(alone.phase_margins[0][:len(w)], drop, atol=1e-7)


# --------------------------------------------------------------------------- config and API

# FINS (from test_servos): a finned vehicle whose actuator is on line 7

BAD = [
    ("delay-negative", "    - {name: r, fin: rudder, delay: -0.1}\n", (7, 37), "control.actuators[0].delay",
     ("a delay cannot be negative", "(got -0.1)", "in s, >= 0")),
    ("delay-text", "    - {name: r, fin: rudder, delay: fast}\n", (7, 37), "control.actuators[0].delay",
     ("must be a number", "'fast'")),
    ("delay-inf", "    - {name: r, fin: rudder, delay: .inf}\n", (7, 37), "control.actuators[0].delay",
     ("must be finite",)),
    ("rate-without-servo", "    - {name: r, fin: rudder, rate_limit: 60}\n", (7, 30),
     "control.actuators[0].rate_limit", ("has no servo", "servo: {bandwidth: W}")),
    ("rate-zero", "    - {name: r, fin: rudder, servo: {bandwidth: 10}, rate_limit: 0}\n", (7, 66),
     "control.actuators[0].rate_limit", ("must be > 0", "degrees/s")),
]


@pytest.mark.parametrize("case_id, line, position, key, needles", BAD, ids=[c[0] for c in BAD])
def test_bad_delay_is_refused_at_its_key(case_id, line, position, key, needles) -> None:
    assert_refused_at(line, position, key, needles)


def test_bad_delay_exits_2_with_a_positioned_message(tmp_path: Path) -> None:
    assert_validate_refuses(tmp_path, BAD[0])


def test_the_python_api_checks_a_delay_in_the_same_words() -> None:
    with pytest.raises(ModelError, match="delay: must be >= 0|delay: .*negative"):
        Actuator("r", fin=0, delay=-0.1)
    with pytest.raises(ModelError, match="must be a number"):
        Actuator("r", fin=0, delay="fast")
    with pytest.raises(ModelError, match="has no servo"):
        Actuator("r", fin=0, rate_limit=1.0)
    assert not Actuator("r", fin=0).delayed and Actuator("r", fin=0, delay=0.05).delayed


def test_the_delay_reads_back_and_sweeps() -> None:
    from vehstab.config.control_checks import control_document
    from vehstab.sweep.parameters import available_parameters, lookup_parameter

    cfg = parse_config(FINS + "    - {name: r, fin: rudder, delay: 0.05, servo: {bandwidth: 10}, rate_limit: 60}\n")
    act = cfg.vehicle.control.actuators[0]
    assert float(act.delay) == 0.05 and act.rate_limit == pytest.approx(np.radians(60.0), rel=1e-15)
    doc = control_document(cfg.vehicle.control, cfg.vehicle.hydrodynamics)
    assert doc["actuators"][0]["delay"] == 0.05 and doc["actuators"][0]["rate_limit"] == 60.0
    assert "control.actuators.0.delay" in available_parameters(cfg, cfg.motions[0])
    param = lookup_parameter("control.actuators.0.delay")
    assert param.unit == "s" and param.nonnegative and not param.positive


@pytest.mark.slow
def test_a_delay_sweep_is_the_points_one_at_a_time() -> None:
    """The delayed margins refine every point's brackets together (one stacked solve a step),
    each point's as if alone: a sweep's margins are those of its points one at a time, bit
    for bit, with both fins delayed (so both loops have a grid and brackets)."""
    values = [0.0, 0.05, 0.09, 0.1]
    ds = vehstab.sweep_grid(CFG, "cruise-1.5", **{"control.actuators.0.delay": values,
                                                  "control.actuators.1.delay": [0.02]})
    verdicts = np.asarray(ds["closed_loop_verdict"]).ravel()
    fields = {"phase_margin": "phase_margin", "delay_margin": "delay_margin", "disk_margin": "disk_alpha",
              "gain_margin_lower": "gain_lower", "gain_margin_upper": "gain_upper"}
    for i, t in enumerate(values):
        one = layer_of(with_delays(t, 0.02))
        assert one.table.verdict(one.verdict[0]).value == str(verdicts[i]) or int(verdicts[i]) == int(one.verdict[0])
        for loop in ("rudder", "stern"):
            m = one.margins[loop]
            for column, field in fields.items():
                value = float(np.asarray(ds[f"{loop}_{column}"]).ravel()[i])
                expected = np.nan if m is None else float(getattr(m, field)[0])
                assert value == expected or (np.isnan(value) and np.isnan(expected)), (t, loop, column)


# --------------------------------------------------------------------------- linearize --pade

def test_pade_models_approach_the_delay_equations_roots() -> None:
    """The closed loop with each delay as its [N/N] Pade block: the eigenvalue nearest each of
    the delay equation's rightmost roots converges to it as N grows (the error falls by orders)."""
    vehicle = with_delays(0.09, 0.05)
    cfg = dataclasses.replace(CFG, vehicle=vehicle)
    roots = layer_of(vehicle).spectrum.at(0)[:6]
    errors = []
    for order in (1, 2, 4, 8):
        system = vehstab.linearize(cfg, "cruise-1.5", pade=order)
        assert system.states[-2 * order:] == [f"pade_{n}_{k}" for n in ("rudder", "stern") for k in range(1, order + 1)]
        assert all(system.units[s] == "rad" for s in system.states[-2 * order:])
        eig = system.eigenvalues
        errors.append(max(np.min(np.abs(eig - r)) / max(abs(r), 1e-3) for r in roots))
    # 3.6e-5, 2.9e-7, 1.8e-12, then round-off: falls by orders until it reaches round-off
    assert errors[0] > 100 * errors[1] > 1e4 * errors[2] and max(errors[2:]) <= 1e-10, errors
    # the rudder's loop broken at its command through its Pade block: |e^{-jwT} - pade| at w T = 1
    from vehstab.stability.closed_loop.pade import pade_block
    a, b, c, d = pade_block(0.09, 6)
    w = 1.0 / 0.09
    assert abs(c @ np.linalg.solve(1j * w * np.eye(6) - a, b) + d - np.exp(-1j)) <= 1e-10


def test_pade_refuses_a_bad_order_and_changes_nothing_without_delays() -> None:
    with pytest.raises(ModelError, match="pade"):
        vehstab.linearize(CFG, "cruise-1.5", pade=0)
    plain = vehstab.linearize(CFG, "cruise-1.5")
    padded = vehstab.linearize(CFG, "cruise-1.5", pade=4)
    assert plain.states == padded.states and np.array_equal(plain.a, padded.a)
    res = invoke("linearize", str(ROOT / "configs" / "remus100_autopilot.yaml"), "-e", "cruise-1.5", "--pade", "13")
    assert res.exit_code == 2


# --------------------------------------------------------------------------- simulate

@pytest.mark.slow
def test_the_delayed_simulation_grows_at_the_delay_equations_rate() -> None:
    """A 0.1 s rudder delay at 1.5 m/s (beyond its 0.0943 s margin; the delay-free loop decays):
    the nonlinear run with the delayed command (method of steps) from a small perturbation
    grows at the delay equation's rightmost rate, 0.3986 1/s, to within 5 %."""
    from vehstab.simulation import simulate

    vehicle = with_delays(0.1, 0.0)
    sigma = float(layer_of(vehicle).growth_rate[0])
    assert sigma > 0.3
    run = simulate(vehicle, MOTIONS["cruise-1.5"], duration=30.0)      # 12 e-foldings
    assert run.fitted_growth_rate == pytest.approx(sigma, rel=0.05) and run.consistent
    assert any("method of steps" in n for n in run.notes)


@pytest.mark.slow
def test_a_step_reaches_a_delayed_rudder_its_delay_later() -> None:
    """A 10 deg heading step with 0.05 s on the rudder command: nothing turns the vehicle
    until the step arrives (yaw rate exactly 0 for t < T, the state at rest on the motion),
    then it turns; and as T -> 0 the response tends to the undelayed one (T = 0.01 s over the
    first 3 s: within twice the delay's own shift, T max |r_dot|)."""
    from vehstab.simulation import simulate

    def run(delay: float, duration: float):
        return simulate(with_delays(delay, 0.0), MOTIONS["cruise-1.0"], steps={"psi": np.radians(10)},
                        duration=duration)
    delayed, tiny, free = run(0.05, 1.0), run(0.01, 3.0), run(0.0, 3.0)
    t, r = delayed.trajectory.time, delayed.trajectory.velocity[:, 5]
    assert np.all(r[t < 0.05] == 0.0) and abs(r[np.argmin(np.abs(t - 0.1))]) > 1e-3
    assert "method of steps" in delayed.trajectory.integrator
    time, rate = free.trajectory.time, free.trajectory.velocity[:, 5]
    shift = 0.01 * np.max(np.abs(np.gradient(rate, time)))
    at = np.interp(time, tiny.trajectory.time, tiny.trajectory.velocity[:, 5])
    assert np.max(np.abs(at - rate)) <= 2 * shift and shift < 0.1 * np.abs(rate).max()


@pytest.mark.slow
def test_the_rate_limit_clips_the_servo_rate_and_only_in_simulate() -> None:
    """A 5 deg/s rate limit on a 10 rad/s rudder servo: the servo's rate along the run (by
    finite differences of its state) never exceeds it, the run says it was active, and the
    linear verdict and margins are those without it."""
    from vehstab.simulation import simulate

    rate = np.radians(5.0)
    acts = list(VEHICLE.control.actuators)
    acts[0] = dataclasses.replace(acts[0], servo=Servo(10.0), rate_limit=rate)
    vehicle = dataclasses.replace(VEHICLE, control=dataclasses.replace(VEHICLE.control, actuators=tuple(acts)))
    free = dataclasses.replace(vehicle, control=dataclasses.replace(vehicle.control, actuators=(
        dataclasses.replace(acts[0], rate_limit=None), acts[1])))
    one, two = layer_of(vehicle, "cruise-1.0"), layer_of(free, "cruise-1.0")
    assert one.verdict[0] == two.verdict[0]
    assert float(one.margins["rudder"].phase_margin[0]) == float(two.margins["rudder"].phase_margin[0])
    run = simulate(vehicle, MOTIONS["cruise-1.0"], steps={"psi": np.radians(30.0)}, duration=20.0)
    k = 9 + list(vehicle.control.extra_states).index("servo_rudder")
    t, delta = run.trajectory.time, run.trajectory.state[:, k]
    slopes = np.diff(delta) / np.diff(t)
    assert np.max(np.abs(slopes)) <= rate * (1 + 1e-6)
    row = run.closed_loop.summary["commands"][0]
    assert row["rate_limited_fraction"] > 0 and row["rate_limit"] == pytest.approx(5.0)
    assert any(n.startswith("rate-limited: rudder") for n in run.notes)


def test_the_json_says_how_a_delayed_loop_was_decided(tmp_path: Path) -> None:
    import json

    text = (ROOT / "configs" / "remus100_autopilot.yaml").read_text()
    path = tmp_path / "delayed.yaml"
    path.write_text(text.replace("{name: rudder, fin: rudder, limit: 30}",
                                 "{name: rudder, fin: rudder, limit: 30, delay: 0.1}"))
    res = invoke("analyze", str(path), "-e", "cruise-1.5", "--format", "json")
    assert res.exit_code == 0, res.stderr
    block = json.loads(res.stdout)["results"][0]["closed_loop"]
    assert block["delay"]["delays"] == {"rudder": 0.1} and block["delay"]["converged"]
    assert block["verdict"] == "unstable" and block["mode"] == "yaw"        # 0.1 s > the 0.0943 s margin
    lead = complex(*block["eigenvalues"][0])
    sigma = np.linalg.svd(delta(lead, "cruise-1.5", (0.1, 0.0)), compute_uv=False)[-1]
    assert lead.real == pytest.approx(block["growth_rate"], abs=0) and sigma <= 1e-9 * (abs(lead) + 1e3)
    assert any("delayed commands (rudder 0.1 s)" in n for n in block["notes"])
    plain = invoke("analyze", str(ROOT / "configs" / "remus100_autopilot.yaml"), "-e", "cruise-1.5", "--format", "json")
    assert "delay" not in json.loads(plain.stdout)["results"][0]["closed_loop"]


def test_a_collocation_that_does_not_settle_is_inconclusive_with_its_reason(monkeypatch) -> None:
    """One collocation degree only: nothing to compare the rightmost root with, so the delay
    equation is not decided, and the verdict says so rather than trusting it."""
    from vehstab.stability.closed_loop import delayed

    monkeypatch.setattr(delayed, "NODES", (16,))
    layer = layer_of(with_delays(0.05, 0.05))
    assert layer.table.verdict(layer.verdict[0]).value == "inconclusive"
    assert layer.delay_decision[0].startswith("inconclusive: the rightmost characteristic root did not settle")
    assert layer.margins["rudder"] is None or not bool(np.asarray(layer.margins["rudder"].stable)[0])


@pytest.mark.slow
def test_the_delay_boundary_is_the_delay_margin_crossed_at_the_crossover() -> None:
    """boundary --solve control.actuators.0.delay at 1.5 m/s: the threshold is the rudder's
    delay-free delay margin, a Hopf crossing of the delay equation at the rudder's gain
    crossover (the pair's frequency interpolated to the axis between the two sides; read at
    a side, a tenth of a grid step away, it was 17.37 rad/s against 17.404)."""
    import json

    res = invoke("boundary", str(ROOT / "configs" / "remus100_autopilot.yaml"), "-e", "cruise-1.5", "--solve",
                 "control.actuators.0.delay", "--within", "0:0.5", "-f", "json")
    assert res.exit_code == 0, res.stderr
    (t,) = json.loads(res.stdout)["thresholds"]
    margins = layer_of(VEHICLE).margins["rudder"]
    assert t["value"] == pytest.approx(float(margins.delay_margin[0]), rel=1e-8)
    assert t["mechanism"] == "hopf" and [(m["label"], m["loop"]) for m in t["colliding_modes"]] == [("yaw", "rudder")]
    (crossover,) = np.asarray(margins.crossovers[0])[np.isfinite(margins.crossovers[0])]
    assert t["collision_frequency"] == pytest.approx(float(crossover), rel=1e-5)
