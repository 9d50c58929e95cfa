"""LQR design (``vehstab design``, issue 25) and gain schedules (``control.schedule``).

Every number is checked against a second computation built here:

(a) K against the stabilising solution of the Riccati equation found independently, from
    the stable invariant subspace of the Hamiltonian matrix [[A, -B R^-1 B^T], [-Q, -A^T]]
    (P = X2 X1^-1), the CARE residual, and the LQR eigenvalues against eig(A - B K);
(b) the gains written into the config: ``linearize``'s closed loop of the designed config
    has the LQR's eigenvalues (so signs, units and the signal mapping are right);
(c) Kalman's guarantee over random weights: every loop broken at its command has phase
    margin >= 60 deg, lower gain margin <= 1/2 and no upper gain margin;
(d) with a servo the guarantee is gone, and the design's margins are the computed ones: the
    phase margin against the loop transfer function of the servo-augmented plant built here;
(e) a schedule: the verdict, spectrum and margins at a speed between the design speeds equal
    an analysis with the interpolated gains written out by hand, and beyond the last design
    speed those of the end gains (with a note); linearize and simulate use them too;
(f) the refusals: the yaw instability of the REMUS cruise with only a stern plane, a weight
    that leaves an unstable mode unseen, unknown signals and actuators, MAX <= 0.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from tests.test_reliability import assert_refused, invoke
from vehstab.config import load_config, parse_config
from vehstab.physics.control import Servo
from vehstab.pipeline.analysis import analyze
from vehstab.pipeline.design import DesignRequest, design, judged
from vehstab.pipeline.linearize import linear_system
from vehstab.stability.spectrum import canonical_order

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "configs" / "remus100_autopilot.yaml"
CFG = load_config(CONFIG)
VEHICLE = CFG.vehicle
CRUISE = {m.name: m for m in CFG.motions}
REQUEST = DesignRequest(weights={"psi": math.radians(5), "r": math.radians(5), "theta": math.radians(5), "z": 0.5,
                                 "int_psi": 1.0, "int_z": 2.0}, integrals=("psi", "z"))
WEIGHTS = ["-w", "psi=5deg", "-w", "r=5deg", "-w", "theta=5deg", "-w", "z=0.5", "-i", "psi", "-i", "z",
           "-w", "int_psi=1", "-w", "int_z=2"]


def hamiltonian_riccati(a, b, q, r):
    """P from the stable invariant subspace of the Hamiltonian matrix (Laub's method, with
    numpy's eig, not scipy's Schur-based CARE solver)."""
    n = a.shape[0]
    h = np.block([[a, -b @ np.linalg.solve(r, b.T)], [-q, -a.T]])
    w, v = np.linalg.eig(h)
    stable = v[:, w.real < 0]
    assert stable.shape[1] == n
    p = np.real(stable[n:] @ np.linalg.inv(stable[:n]))
    return 0.5 * (p + p.T)


def gain_matrix(gains, states, actuators):
    """The written gains {actuator: {signal: g}} as a matrix over ``states``."""
    k = np.zeros((len(actuators), len(states)))
    for i, act in enumerate(actuators):
        for signal, value in gains.get(act, {}).items():
            k[i, states.index(signal)] = value
    return k


@pytest.mark.parametrize("name", ["cruise-0.5", "cruise-1.0", "cruise-1.5"])
def test_gain_is_the_riccati_solution(name):
    d = design(VEHICLE, CRUISE[name], REQUEST)
    a, b, q, r = d.system.a, d.system.b, d.q, d.r
    p = hamiltonian_riccati(a, b, q, r)
    k = np.linalg.solve(r, b.T @ p)
    np.testing.assert_allclose(d.gain, k, rtol=0, atol=1e-8 * np.abs(k).max())
    np.testing.assert_allclose(d.riccati, p, rtol=0, atol=1e-8 * np.abs(p).max())
    residual = a.T @ d.riccati + d.riccati @ a - d.riccati @ b @ np.linalg.solve(r, b.T) @ d.riccati + q
    assert np.abs(residual).max() <= 1e-9 * (np.abs(a).max() * np.abs(d.riccati).max() + np.abs(q).max())
    closed = canonical_order(np.linalg.eigvals(a - b @ k))
    np.testing.assert_allclose(d.closed_eigenvalues, closed, rtol=0, atol=1e-9 * np.abs(closed).max())
    assert np.all(closed.real < 0)
    assert np.all(np.linalg.eigvalsh(d.q) >= 0) and np.all(np.linalg.eigvalsh(d.r) > 0)
    # Bryson's rule in the signal's SI unit: psi at 5 degrees is 1/(5 pi/180)^2 rad^-2
    assert d.q[d.system.states.index("psi")] [d.system.states.index("psi")] == pytest.approx(1 / math.radians(5) ** 2)
    assert d.r[0, 0] == pytest.approx(1 / math.radians(30) ** 2)              # the rudder's limit


def test_written_gains_close_the_lqr_loop():
    """The config's law with the designed gains is the LQR's loop: linearize's closed loop of
    the designed config has its eigenvalues, and the analysis decays at its slowest."""
    d = design(VEHICLE, CRUISE["cruise-1.0"], REQUEST)
    designed = dataclasses.replace(VEHICLE, control=d.control)
    closed = linear_system(designed, CRUISE["cruise-1.0"], closed_loop=True)
    exported = linear_system(designed, CRUISE["cruise-1.0"], closed_loop=False)   # linearize --open-loop
    assert exported.states == d.system.states
    np.testing.assert_allclose(exported.a, d.system.a, rtol=0, atol=1e-12 * np.abs(d.system.a).max())
    np.testing.assert_allclose(exported.b, d.system.b, rtol=0, atol=1e-12 * np.abs(d.system.b).max())
    np.testing.assert_allclose(exported.gain, d.gain, rtol=0, atol=1e-9 * np.abs(d.gain).max())
    lqr = d.closed_eigenvalues
    np.testing.assert_allclose(canonical_order(np.linalg.eigvals(closed.a)), lqr, rtol=0, atol=1e-7 * np.abs(lqr).max())
    k = gain_matrix(d.gains, d.system.states, d.system.inputs)
    np.testing.assert_allclose(k, d.gain, rtol=0, atol=1e-9 * np.abs(d.gain).max())  # only round-off left out
    block = judged(VEHICLE, d.control, CRUISE["cruise-1.0"])
    assert block["verdict"] == "asymptotically_stable"
    assert block["growth_rate"] == pytest.approx(lqr.real.max(), rel=1e-7)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(-1.5, 1.5), min_size=8, max_size=8), st.floats(-1, 1), st.floats(-1, 1),
       st.sampled_from(["cruise-0.5", "cruise-1.0", "cruise-1.5"]))
@pytest.mark.slow
def test_kalman_margins(logs, rudder, stern, name):
    """Full-state feedback, diagonal R, no servo: PM >= 60 deg, GM in [1/2, inf) per loop."""
    base = {"psi": math.radians(5), "r": math.radians(5), "theta": math.radians(5), "z": 0.5, "v": 0.2, "w": 0.2,
            "q": math.radians(5), "phi": math.radians(10)}
    weights = {s: m * 10.0 ** x for (s, m), x in zip(base.items(), logs)}
    efforts = {"rudder": math.radians(30) * 10.0 ** rudder, "stern": math.radians(30) * 10.0 ** stern}
    d = design(VEHICLE, CRUISE[name], DesignRequest(weights, efforts))
    block = judged(VEHICLE, d.control, CRUISE[name])
    assert block["verdict"] == "asymptotically_stable"
    for margin in block["margins"]:
        assert margin["phase_margin"] >= 60.0 - 1e-6, margin
        assert margin["gain_margin"]["lower"] is None or margin["gain_margin"]["lower"] <= 0.5 + 1e-9, margin
        assert margin["gain_margin"]["upper"] is None, margin


def servo_loop_phase_margin(a, b, k, bandwidth, loop):
    """The phase margin of loop ``loop`` broken at its command, before its servo, with the
    other loop closed through its own servo: from L(jw) on a log grid and brentq."""
    n, m = b.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = a, b
    aug[n:, n:] = -bandwidth * np.eye(m)
    feedback = np.zeros((m, n + m))
    feedback[:, :n] = k
    other = 1 - loop
    aug[n + other] -= bandwidth * feedback[other]                     # delta_dot = W (-K x - delta)
    column = np.zeros(n + m)
    column[n + loop] = bandwidth

    def gain(w):
        return feedback[loop] @ np.linalg.solve(1j * w * np.eye(n + m) - aug, column)

    grid = np.logspace(-3, 3, 4000)
    mag = np.array([abs(gain(w)) for w in grid]) - 1.0
    roots = [brentq(lambda w: abs(gain(w)) - 1.0, grid[i], grid[i + 1], xtol=1e-14)
             for i in np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))]
    return min(abs(180.0 + math.degrees(np.angle(gain(w)))) for w in roots)


def test_servo_margins_are_computed():
    """A 10 rad/s servo on both fins: the same design (on the plant the law can feed back),
    judged with the servo in the loop; its phase margins are the hand-built loop's, and the
    stern loop falls below Kalman's 60 deg."""
    d = design(VEHICLE, CRUISE["cruise-1.0"], REQUEST)
    acts = tuple(dataclasses.replace(a, servo=Servo(10.0)) for a in VEHICLE.control.actuators)
    servo_vehicle = dataclasses.replace(VEHICLE, control=dataclasses.replace(VEHICLE.control, actuators=acts))
    again = design(servo_vehicle, CRUISE["cruise-1.0"], REQUEST)
    np.testing.assert_array_equal(again.gain, d.gain)
    block = judged(servo_vehicle, again.control, CRUISE["cruise-1.0"])
    k = gain_matrix(d.gains, d.system.states, d.system.inputs)
    for j, margin in enumerate(block["margins"]):
        hand = servo_loop_phase_margin(d.system.a, d.system.b, k, 10.0, j)
        assert margin["phase_margin"] == pytest.approx(hand, abs=1e-6)
    assert min(m["phase_margin"] for m in block["margins"]) < 60.0


# --------------------------------------------------------------------------- refusals

def test_refuses_the_yaw_instability_with_only_a_stern_plane(tmp_path):
    text = CONFIG.read_text()
    text = re.sub(r"\n    - \{name: rudder, fin: rudder.*", "", text)
    text = re.sub(r"\n    rudder: \{psi.*", "", text)
    path = tmp_path / "stern_only.yaml"
    path.write_text(text)
    # the yaw divergence the independent analysis finds: the dissipative layer's growth rate
    growth = analyze(load_config(path).vehicle, [CRUISE["cruise-1.0"]])[0].to_dict()["dissipative"]["growth_rate"]
    message = assert_refused(invoke("design", str(path), "-e", "cruise-1.0", "-w", "theta=5deg", "-w", "z=0.5"))
    assert "reached by no actuator (stern)" in message and f"{growth:+.4g} 1/s" in message
    assert "mostly v, r" in message


@pytest.mark.parametrize("args, needle", [
    (["-w", "theta=5deg"], "seen by no weight"),
    (["-w", "theta=-5deg"], "must be > 0"),
    (["-w", "r=0"], "must be > 0"),
    (["-w", "bogus=1"], "not a state of the design model"),
    (["-w", "int_z=1"], "add --integral z"),
    (["-w", "w=2deg"], "not an angle"),
    (["--effort", "bow=1"], "no actuator has this name"),
    (["--effort", "rudder=0deg", "-w", "r=1"], "must be > 0"),
    (["-i", "int_z"], "not a signal to integrate"),
    (["--speeds", "2:1:3", "-w", "r=1"], "START < STOP"),
])
def test_refusals(args, needle):
    message = assert_refused(invoke("design", str(CONFIG), "-e", "cruise-1.0", *args))
    assert needle in message


# --------------------------------------------------------------------------- the YAML

def test_yaml_keeps_the_config_and_replaces_the_gains():
    res = invoke("design", str(CONFIG), "-e", "cruise-1.0", *WEIGHTS)
    assert res.exit_code == 0, res.stderr
    original, written = CONFIG.read_text().splitlines(), res.stdout.splitlines()
    start = original.index("  gains:")
    assert written[:start + 1] == original[:start + 1]                # comments and layout kept
    assert written[start + 3:] == original[start + 3:]
    d = design(VEHICLE, CRUISE["cruise-1.0"], REQUEST)
    assert yaml.safe_load(res.stdout)["control"]["gains"] == d.gains
    assert parse_config(res.stdout).vehicle.control.gains == d.control.gains


def test_json_document():
    import json

    res = invoke("design", str(CONFIG), "-e", "cruise-1.0", *WEIGHTS, "-f", "json")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    d = design(VEHICLE, CRUISE["cruise-1.0"], REQUEST)
    assert doc["schema_version"] == 1 and doc["states"] == d.system.states
    np.testing.assert_array_equal(np.array(doc["K"]), d.gain)
    np.testing.assert_array_equal(np.array(doc["Q"]), d.q)
    lqr = np.array([complex(*z) for z in doc["lqr_eigenvalues"]])
    loop = np.array([complex(*z) for z in doc["closed_loop"]["eigenvalues"]])
    np.testing.assert_allclose(loop, lqr, rtol=0, atol=1e-7 * np.abs(lqr).max())
    assert doc["closed_loop"]["verdict"] == "asymptotically_stable"
    assert [m["actuator"] for m in doc["closed_loop"]["margins"]] == ["rudder", "stern"]


# --------------------------------------------------------------------------- schedules

SCHEDULED = CONFIG.read_text().replace(
    "  gains:\n    rudder: {psi: 0.8, r: 4, int_psi: 0.04}", "  schedule:\n    speed: [0.5, 1.0, 2.0]\n    gains:\n"
    "      rudder: {psi: [1.2, 0.8, 0.5], r: [6, 4, 2], int_psi: [0.05, 0.04, 0.02]}").replace(
    "\n    stern: {theta: 5, q: 2, w: 5, z: -0.5, int_z: -0.005}",
    "\n      stern: {theta: [6, 5, 3], q: [3, 2, 1], w: [8, 5, 2], z: [-0.8, -0.5, -0.3], int_z: [-0.01, -0.005, -0.002]}")
SCHEDULE = {"rudder": {"psi": [1.2, 0.8, 0.5], "r": [6, 4, 2], "int_psi": [0.05, 0.04, 0.02]},
            "stern": {"theta": [6, 5, 3], "q": [3, 2, 1], "w": [8, 5, 2], "z": [-0.8, -0.5, -0.3],
                      "int_z": [-0.01, -0.005, -0.002]}}
SPEEDS = [0.5, 1.0, 2.0]


def by_hand(speed):
    """The config with the schedule's gains at ``speed`` written out, interpolated here."""
    k = max(i for i in range(len(SPEEDS) - 1) if SPEEDS[i] <= min(speed, SPEEDS[-1])) if speed >= SPEEDS[0] else 0
    t = min(max((speed - SPEEDS[k]) / (SPEEDS[k + 1] - SPEEDS[k]), 0.0), 1.0)
    rows = "".join(f"\n    {act}: {{" + ", ".join(f"{s}: {v[k] + t * (v[k + 1] - v[k])!r}" for s, v in row.items()) + "}"
                   for act, row in SCHEDULE.items())
    text = CONFIG.read_text()
    start, stop = text.index("  gains:\n"), text.index("equilibria:")
    return parse_config(text[:start] + "  gains:" + rows + "\n" + text[stop:])


def motion_at(speed):
    return dataclasses.replace(CRUISE["cruise-1.0"], name=f"at-{speed}", speed=speed)


@pytest.mark.parametrize("speed", [0.8, 1.37, 2.6])
def test_schedule_between_and_beyond_design_speeds(speed):
    scheduled = parse_config(SCHEDULED)
    got = analyze(scheduled.vehicle, [motion_at(speed)])[0].to_dict()["closed_loop"]
    want = analyze(by_hand(speed).vehicle, [motion_at(speed)])[0].to_dict()["closed_loop"]
    assert got["verdict"] == want["verdict"]
    np.testing.assert_allclose(got["eigenvalues"], want["eigenvalues"], rtol=0, atol=1e-12)
    for a, b in zip(got["margins"], want["margins"]):
        assert a["phase_margin"] == pytest.approx(b["phase_margin"], abs=1e-9)
    closed = linear_system(scheduled.vehicle, motion_at(speed))
    np.testing.assert_allclose(closed.a, linear_system(by_hand(speed).vehicle, motion_at(speed)).a, rtol=0,
                               atol=1e-12)


def test_schedule_in_a_batch_and_the_held_note():
    """A batch of motions at several speeds (analyze batches them): each at its own gains;
    the motion beyond the schedule gets a note."""
    text = SCHEDULED.replace("speed: 1.5\n", "speed: 2.5\n")
    cfg = parse_config(text)
    results = analyze(cfg.vehicle, cfg.motions)
    for motion, result in zip(cfg.motions, results):
        want = analyze(by_hand(motion.speed).vehicle, [motion])[0].to_dict()["closed_loop"]
        assert result.to_dict()["closed_loop"]["growth_rate"] == pytest.approx(want["growth_rate"], abs=1e-13)
    assert any("cruise-1.5: speed 2.5 m/s is outside the gain schedule's 0.5 to 2 m/s" in n for n in cfg.notes)


@pytest.mark.slow
def test_sweep_and_simulate_use_the_schedule(tmp_path):
    import csv

    path = tmp_path / "scheduled.yaml"
    path.write_text(SCHEDULED)
    out = tmp_path / "rows.csv"
    res = invoke("sweep", str(path), "-e", "cruise-1.0", "--grid", "speed=0.6:1.8:3", "-f", "csv", "-o", str(out))
    assert res.exit_code == 0, res.stderr
    rows = list(csv.DictReader(out.open()))
    for row in rows:
        u = float(row["speed"])
        want = analyze(by_hand(u).vehicle, [motion_at(u)])[0].to_dict()["closed_loop"]
        assert float(row["closed_loop_growth_rate"]) == pytest.approx(want["growth_rate"], rel=1e-9)
        assert float(row["rudder_phase_margin"]) == pytest.approx(want["margins"][0]["phase_margin"], rel=1e-9)
    import vehstab

    got = vehstab.simulate(parse_config(SCHEDULED).vehicle, motion_at(1.37), duration=5.0, seed=3)
    want = vehstab.simulate(by_hand(1.37).vehicle, motion_at(1.37), duration=5.0, seed=3)
    assert got.spectral_growth_rate == pytest.approx(want.spectral_growth_rate, abs=1e-13)
    np.testing.assert_allclose(got.trajectory.state, want.trajectory.state, rtol=0, atol=1e-9)


@pytest.mark.parametrize("edit, where, needle", [
    (lambda t: t.replace("  schedule:", "  gains: {}\n  schedule:"), "control.schedule", "beside fixed gains"),
    (lambda t: t.replace("speed: [0.5, 1.0, 2.0]", "speed: [0.5, 0.4, 2.0]"), "control.schedule.speed[1]",
     "increasing"),
    (lambda t: t.replace("psi: [1.2, 0.8, 0.5]", "psi: [1.2, 0.8]"), "control.schedule.gains.rudder.psi",
     "one per design speed"),
    (lambda t: t.replace("psi: [1.2, 0.8, 0.5]", "psy: [1.2, 0.8, 0.5]"), "control.schedule.gains.rudder.psy",
     "unknown signal"),
    (lambda t: t.replace("      stern: {", "      bow: {"), "control.schedule.gains.bow", "no actuator"),
])
def test_schedule_refusals(tmp_path, edit, where, needle):
    path = tmp_path / "bad.yaml"
    path.write_text(edit(SCHEDULED))
    message = assert_refused(invoke("analyze", str(path)))
    assert re.match(rf"{re.escape(str(path))}:\d+:\d+: {re.escape(where)}: ", message), message
    assert needle in message


@pytest.mark.slow
def test_design_speeds_writes_the_schedule_of_single_designs():
    res = invoke("design", str(CONFIG), "-e", "cruise-1.0", *WEIGHTS, "--speeds", "0.5:1.5:3")
    assert res.exit_code == 0, res.stderr
    schedule = yaml.safe_load(res.stdout)["control"]["schedule"]
    assert schedule["speed"] == [0.5, 1.0, 1.5]
    for k, name in enumerate(["cruise-0.5", "cruise-1.0", "cruise-1.5"]):
        gains = design(VEHICLE, CRUISE[name], REQUEST).gains
        for act, row in schedule["gains"].items():
            for signal, values in row.items():
                assert values[k] == gains.get(act, {}).get(signal, 0.0)
    assert "asymptotically stable at every checked speed" in res.stderr
    # between design points: the written schedule's verdict is the hand-interpolated one
    cfg = parse_config(res.stdout)
    assert analyze(cfg.vehicle, [motion_at(0.7)])[0].to_dict()["closed_loop"]["verdict"] == "asymptotically_stable"


@pytest.mark.slow
def test_boundary_solves_along_the_schedule(tmp_path):
    """boundary --solve speed moves along the schedule: on either side of the threshold it
    finds, the hand-interpolated (here: held) gains give the two verdicts it reports."""
    import csv
    import io

    path = tmp_path / "scheduled.yaml"
    path.write_text(SCHEDULED)
    res = invoke("boundary", str(path), "-e", "cruise-1.0", "--solve", "speed", "--within", "0.3:3", "-f", "csv")
    assert res.exit_code == 0, res.stderr
    row = next(csv.DictReader(io.StringIO(res.stdout)))
    value = float(row["value"])
    for speed, verdict in ((value * (1 - 1e-4), row["below"]), (value * (1 + 1e-4), row["above"])):
        got = analyze(by_hand(speed).vehicle, [motion_at(speed)])[0].to_dict()["closed_loop"]["verdict"]
        assert got == verdict


def test_validate_reads_the_schedule_back(tmp_path):
    path = tmp_path / "scheduled.yaml"
    path.write_text(SCHEDULED)
    res = invoke("validate", str(path))
    assert res.exit_code == 0, res.stderr
    assert "gains scheduled at 0.5, 1, 2 m/s: rudder: psi [1.2, 0.8, 0.5], r [6, 4, 2]" in res.stdout


def test_an_actuator_the_weights_do_not_need_is_left_out():
    """Only lateral weights: the stern plane's row of K is round-off (the lateral and the
    longitudinal dynamics decouple at an axial cruise), so no stern gains are written; the
    rudder's are K's own."""
    request = DesignRequest({"r": math.radians(5), "v": 0.1, "psi": math.radians(5)})
    d = design(VEHICLE, CRUISE["cruise-1.0"], request)
    p = hamiltonian_riccati(d.system.a, d.system.b, d.q, d.r)
    k = np.linalg.solve(d.r, d.system.b.T @ p)
    assert np.abs(k[1]).max() <= 1e-9 * np.abs(k[0]).max()
    assert list(d.gains) == ["rudder"]
    for signal, value in d.gains["rudder"].items():
        assert value == pytest.approx(k[0, d.system.states.index(signal)], rel=1e-8)


def test_design_reads_standard_input():
    res = invoke("design", "-", "-e", "cruise-1.0", "-w", "r=5deg", "-w", "psi=5deg", stdin=CONFIG.read_text())
    assert res.exit_code == 0, res.stderr
    d = design(VEHICLE, CRUISE["cruise-1.0"], DesignRequest({"r": math.radians(5), "psi": math.radians(5)}))
    assert yaml.safe_load(res.stdout)["control"]["gains"] == d.gains
