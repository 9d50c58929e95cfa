"""A scheduled gain as a sweep parameter: ``control.schedule.gains.ACTUATOR.SIGNAL.K``.

The config is the REMUS 100 autopilot with the gain schedule ``vehstab design`` computes
(``design configs/remus100_autopilot.yaml -e cruise-1.0 -w psi=5deg -w r=5deg -w theta=5deg
-w z=0.5 -w int_psi=1 -w int_z=2 -i psi -i z --speeds 0.5:2:4``), design speeds 0.5, 1, 1.5
and 2 m/s, with motions at a design speed (1.0), between two (1.2) and beyond them (2.5).
A swept knot must give what a config with the interpolated gains written by hand gives.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import vehstab
from vehstab.cli.app import app
from vehstab.config import parse_config
from vehstab.physics.control import broadcast_control, scheduled, take_control
from vehstab.physics.schedule import GainSchedule, ScheduledGain
from vehstab.pipeline.scheduling import at_motion
from vehstab.sweep.grid import apply_parameters, available_parameters

ROOT = Path(__file__).resolve().parents[1]
AUTOPILOT = ROOT / "configs" / "remus100_autopilot.yaml"
SPEEDS = (0.5, 1.0, 1.5, 2.0)
GAINS = {
    "rudder": {"v": [-1.864598693, -0.9339982376, -0.6254133544, -0.4708864509],
               "p": [0.01560160769, 0.002921611257, 0.0008557625079, 0.0003924339722],
               "r": [6.765306893, 5.90651155, 5.813316671, 5.811227962],
               "phi": [0.04904964808, 0.02422278708, 0.009352399018, 0.004319536985],
               "psi": [6.667864893, 6.54796299, 6.523036898, 6.514099887],
               "int_psi": [0.5235987756, 0.5235987756, 0.5235987756, 0.5235987756]},
    "stern": {"u": [0.09201078247, 0.01748162793, 0.01054419697, 0.007576718299],
              "w": [-12.42321848, -2.063099226, -1.017044369, -0.6366177884],
              "q": [5.983400651, 2.534857423, 1.648684339, 1.217260176],
              "theta": [8.789854035, 7.994122666, 7.876730007, 7.771170252],
              "z": [-5.638055005, -2.502760003, -2.02836539, -1.80040234],
              "int_z": [-0.2617993878, -0.2617993878, -0.2617993878, -0.2617993878]},
}
PSI_1 = "control.schedule.gains.rudder.psi.1"
MARGINS = ("gain_margin_lower", "phase_margin", "delay_margin", "disk_margin", "phase_margin_frequency")
runner = CliRunner()


def _flow(mapping: dict[str, object]) -> str:
    return "{" + ", ".join(f"{k}: {v!r}" for k, v in mapping.items()) + "}"


def config_text(control_block: str) -> str:
    """The autopilot config with its gains replaced by ``control_block`` and motions at
    1.2 and 2.5 m/s added."""
    text = AUTOPILOT.read_text()
    start = text.index("  gains:")
    end = text.index("\n", text.index("stern:", start)) + 1
    text = text[:start] + control_block + text[end:]
    for u in (1.2, 2.5):
        text += f"  - name: cruise-{u}\n    family: axial\n    axis: b1\n    speed: {u}\n"
    return text


def scheduled_text(gains: dict[str, dict[str, list[float]]] = GAINS) -> str:
    rows = "".join(f"      {a}: {_flow(g)}\n" for a, g in gains.items())
    return config_text(f"  schedule:\n    speed: {list(SPEEDS)}\n    gains:\n{rows}")


def fixed_text(gains: dict[str, dict[str, float]]) -> str:
    return config_text("  gains:\n" + "".join(f"    {a}: {_flow(g)}\n" for a, g in gains.items()))


@pytest.fixture(scope="module")
def schedule_cfg():
    return parse_config(scheduled_text(), "S.yaml")


def fixed_at(speed: float, psi: float | None = None, knot: int = 1) -> vehstab.config.VehicleConfig:
    """The hand-written fixed-gain config: each scheduled gain interpolated at ``speed`` by
    np.interp, with rudder.psi's knot ``knot`` set to ``psi``."""
    out = {}
    for actuator, entries in GAINS.items():
        out[actuator] = {}
        for signal, values in entries.items():
            values = list(values)
            if (actuator, signal) == ("rudder", "psi") and psi is not None:
                values[knot] = psi
            out[actuator][signal] = float(np.interp(speed, SPEEDS, values))
    return parse_config(fixed_text(out), "fixed.yaml")


def motion(cfg, name: str):
    return next(m for m in cfg.motions if m.name == name)


def closed_loop(cfg, name: str) -> dict:
    return vehstab.analyze(cfg.vehicle, [motion(cfg, name)])[0].closed_loop


def assert_point_is(ds, i: int, expected: dict) -> None:
    """Row ``i`` of a sweep against the closed-loop result of a hand-written config."""
    meanings = ds["closed_loop_verdict"].attrs["flag_meanings"].split()
    codes = list(ds["closed_loop_verdict"].attrs["flag_values"])
    assert meanings[codes.index(int(ds["closed_loop_verdict"].values[i]))] == expected["verdict"]
    mode = ds["closed_loop_mode"]
    legend = dict(item.split(": ", 1) for item in mode.attrs["legend"].split(", "))
    assert legend[str(int(mode.values[i]))] == expected["mode"]          # heading, roll, ... as by hand
    assert float(ds["closed_loop_growth_rate"].values[i]) == pytest.approx(expected["growth_rate"], abs=1e-12, rel=0)
    for loop in expected["margins"]:
        values = {"gain_margin_lower": loop["gain_margin"]["lower"], "phase_margin": loop["phase_margin"],
                  "delay_margin": loop["delay_margin"], "disk_margin": loop["disk_margin"]["alpha"],
                  "phase_margin_frequency": loop["phase_margin_frequency"]}
        for key in MARGINS:
            got = float(ds[f"{loop['actuator']}_{key}"].values[i])
            if values[key] is None:
                assert np.isnan(got), (loop["actuator"], key)
            else:
                assert got == pytest.approx(values[key], rel=1e-9, abs=1e-12), (loop["actuator"], key)


# --------------------------------------------------------------------------- the interpolation

def test_an_unbatched_schedule_interpolates_bit_for_bit_as_np_interp() -> None:
    rng = np.random.default_rng(7)
    for _ in range(50):
        n = int(rng.integers(2, 7))
        knots = np.cumsum(rng.uniform(0.05, 1.0, n))
        table = rng.normal(size=(3, n)) * 10.0 ** rng.uniform(-4, 4, (3, 1))
        schedule = GainSchedule(tuple(knots), tuple(ScheduledGain(k, "psi", tuple(row)) for k, row in enumerate(table)))
        u = np.concatenate([rng.uniform(-2 * knots[-1], 2 * knots[-1], 100), knots, -knots,
                            np.nextafter(knots, 0), np.nextafter(knots, 10)])
        expected = np.stack([np.interp(np.abs(u), knots, row) for row in table], axis=-1)
        assert np.array_equal(schedule.values_at(u), expected)
        assert np.array_equal(schedule.values_at(float(u[0])), expected[0])


def test_a_batched_knot_interpolates_each_point_as_its_own_schedule() -> None:
    knots, values = (0.5, 1.0, 1.5, 2.0), (6.7, 6.5, 6.4, 6.3)
    swept = np.array([0.5, 3.0, 9.0])
    batched = GainSchedule(knots, (ScheduledGain(0, "psi", (values[0], swept, *values[2:])),
                                   ScheduledGain(0, "r", (4.0, 3.0, 2.0, 1.0))))
    assert batched.batch_shape() == (3,)
    for u in (0.3, 0.5, 0.8, 1.0, 1.2, 1.5, 1.7, 2.0, 2.6):
        got = batched.values_at(u)
        assert got.shape == (3, 2)
        for i, x in enumerate(swept):
            one = GainSchedule(knots, (ScheduledGain(0, "psi", (values[0], x, *values[2:])),
                                       ScheduledGain(0, "r", (4.0, 3.0, 2.0, 1.0))))
            assert np.array_equal(got[i], one.values_at(u))
    speeds = np.array([0.8, 1.2, 2.6])                     # a batch of speeds against the batch of knots
    assert np.array_equal(batched.values_at(speeds)[:, 0],
                          [np.interp(u, knots, (values[0], x, *values[2:])) for u, x in zip(speeds, swept)])


def test_a_batched_schedule_is_mapped_like_every_other_batched_field(schedule_cfg) -> None:
    cfg = schedule_cfg
    swept = np.array([2.0, 6.0, 12.0])
    vehicle, _ = apply_parameters(cfg.vehicle, motion(cfg, "cruise-1.2"), {PSI_1: swept})
    control = vehicle.control
    assert control.batch_shape() == (3,) and vehicle.batch_shape() == (3,)
    flat = broadcast_control(control, (3,))
    one = take_control(flat, np.array([1]))
    psi = next(g for g in one.schedule.gains if g.signal == "psi")
    assert np.array_equal(np.asarray(psi.values[1]), [6.0]) and np.array_equal(np.asarray(psi.values[0]), [6.667864893])
    gains = scheduled(control, 1.2).gains
    assert all(np.shape(g.value) == (3,) for g in gains)
    with pytest.raises(vehstab.ModelError, match="batched vehicle"):
        vehicle.to_yaml()                                  # a batch is no config, as for any batched field


# --------------------------------------------------------------------------- the physics

@pytest.mark.slow
def test_a_knot_swept_at_its_design_speed_is_the_gain_written_by_hand(schedule_cfg) -> None:
    swept = [0.02, 2.0, 6.54796299, 12.0]           # unstable in the heading mode at 0.02
    ds = vehstab.sweep_grid(schedule_cfg, "cruise-1.0", **{PSI_1: swept})
    for i, x in enumerate(swept):
        assert_point_is(ds, i, closed_loop(fixed_at(1.0, x), "cruise-1.0"))


@pytest.mark.slow
def test_between_design_speeds_the_knot_enters_with_its_weight(schedule_cfg) -> None:
    u, swept = 1.2, [0.02, 2.0, 12.0]
    weight = (SPEEDS[2] - u) / (SPEEDS[2] - SPEEDS[1])          # 0.6 at 1.2 m/s
    here = motion(schedule_cfg, "cruise-1.2")
    vehicle, point = apply_parameters(schedule_cfg.vehicle, here, {PSI_1: np.array(swept)})
    control = at_motion(vehicle, point).control
    psi = next(g for g in control.gains if control.actuators[g.actuator].name == "rudder" and g.signal == "psi")
    by_formula = weight * np.array(swept) + (1 - weight) * GAINS["rudder"]["psi"][2]
    np.testing.assert_allclose(psi.value, by_formula, rtol=1e-15, atol=0)
    ds = vehstab.sweep_grid(schedule_cfg, "cruise-1.2", **{PSI_1: swept})
    for i, x in enumerate(swept):
        assert_point_is(ds, i, closed_loop(fixed_at(u, x), "cruise-1.2"))


def test_beyond_the_design_speeds_an_interior_knot_changes_nothing(schedule_cfg) -> None:
    ds = vehstab.sweep_grid(schedule_cfg, "cruise-2.5", **{PSI_1: [0.5, 6.5, 30.0]})
    rates = ds["closed_loop_growth_rate"].values
    assert np.all(rates == rates[0])
    assert rates[0] == pytest.approx(closed_loop(schedule_cfg, "cruise-2.5")["growth_rate"], abs=1e-12, rel=0)
    held = vehstab.sweep_grid(schedule_cfg, "cruise-2.5", **{"control.schedule.gains.rudder.psi.3": [0.5, 30.0]})
    assert held["closed_loop_growth_rate"].values[0] != held["closed_loop_growth_rate"].values[1]   # the end knot does


@pytest.mark.slow
def test_boundary_solves_a_knot_where_a_sweep_changes_verdict(tmp_path, monkeypatch) -> None:
    """find_thresholds solves the knot; the boundary command, given the same config and
    interval, reaches the same solve (tests/shared_solves.py: asserted a repeat) and writes it."""
    from shared_solves import share_solves

    repeats = share_solves(monkeypatch)
    path = tmp_path / "S.yaml"
    path.write_text(scheduled_text())
    found = vehstab.find_thresholds(str(path), PSI_1, within=(0.0, 1.0), equilibrium="cruise-1.0")
    assert len(found) == 1
    t = found[0]
    assert (t.below.value, t.above.value) == ("unstable", "asymptotically_stable")
    ds = vehstab.sweep_grid(str(path), "cruise-1.0", **{PSI_1: [t.value * 0.999, t.value * 1.001]})
    assert list(ds["closed_loop_verdict"].values) == [0, 4]            # unstable, asymptotically_stable
    rates = ds["closed_loop_growth_rate"].values                       # a Hopf crossing: +-3.2e-6 1/s
    assert rates[0] > 0 > rates[1]
    by_hand = vehstab.find_thresholds(fixed_text({a: {s: v[1] for s, v in g.items()} for a, g in GAINS.items()}),
                                      "control.gains.rudder.psi", within=(0.0, 1.0), equilibrium="cruise-1.0")
    assert t.value == pytest.approx(by_hand[0].value, rel=1e-8)
    res = runner.invoke(app, ["boundary", str(path), "-e", "cruise-1.0", "--solve", PSI_1, "--within", "0:1",
                              "-f", "json"])
    assert res.exit_code == 0, res.output
    (row,) = json.loads(res.stdout)["thresholds"]
    assert row["value"] == t.value and (row["below"], row["above"]) == ("unstable", "asymptotically_stable")
    assert repeats == [False, False, True]         # the scheduled knot, the fixed gain, the command's


# --------------------------------------------------------------------------- refusals

@pytest.mark.parametrize("config, name, message", [
    ("fixed", PSI_1, "the config has no gain schedule (control.schedule): its gains are fixed; sweep "
                     "control.gains.rudder.psi instead"),
    ("scheduled", "control.schedule.gains.rudder.psi.4",
     "K = 4 is none of the gain schedule's 4 design speeds (K = 0..3 at U = 0.5, 1, 1.5, 2 m/s)"),
    ("scheduled", "control.schedule.gains.rudder.w.1", "the gain schedule has no entry rudder.w (its entries: "
                                                       "rudder.v, rudder.p, rudder.r"),
    ("scheduled", "control.schedule.gains.fin.psi.1", "the config has no actuator named 'fin'"),
    ("scheduled", "control.schedule.gains.rudder.psi", "'control.schedule.gains.rudder.psi' names no actuator, "
                                                       "signal and design speed (a scheduled gain is "
                                                       "control.schedule.gains.ACTUATOR.SIGNAL.K"),
    ("scheduled", "control.gains.rudder.psi",
     "the config schedules its gains over speed (control.schedule), so it has no fixed gain rudder.psi; sweep "
     "control.schedule.gains.rudder.psi.K instead, K = 0..3 at U = 0.5, 1, 1.5, 2 m/s"),
])
def test_a_refusal_exits_2_and_says_why(tmp_path, config: str, name: str, message: str) -> None:
    path = tmp_path / "S.yaml"
    path.write_text(scheduled_text() if config == "scheduled" else AUTOPILOT.read_text())
    res = runner.invoke(app, ["sweep", str(path), "-e", "cruise-1.0", "--grid", f"{name}=0.5:2:3", "-q"])
    assert res.exit_code == 2 and res.stdout == ""
    assert res.stderr.startswith(f"vehstab: error: --grid '{name}=0.5:2:3': cannot sweep {name!r}: {message}"), \
        res.stderr
    solved = runner.invoke(app, ["boundary", str(path), "-e", "cruise-1.0", "--solve", name, "--within", "0:1"])
    assert solved.exit_code == 2 and message in solved.stderr, solved.stderr


def test_the_knots_are_listed_as_sweepable(schedule_cfg) -> None:
    names = available_parameters(schedule_cfg, motion(schedule_cfg, "cruise-1.0"))
    assert [n for n in names if n.startswith("control.schedule.gains.rudder.psi.")] == \
        [f"control.schedule.gains.rudder.psi.{k}" for k in range(4)]
    assert not any(n.startswith("control.gains.") for n in names)
