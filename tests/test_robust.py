"""vehstab robust: samples on the sweep engine, probabilities, the worst case, sensitivities.

Every number is checked against a second computation built here: the dense sweep grid for
the probability, ``analyze`` of a config carrying the worst case's values for the worst
case, central differences of ``analyze``'s growth rate for the sensitivities.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from vehstab.config import parse_config
from vehstab.robust import build_box, robust_analysis
from vehstab.robust.run import proportion_interval, run_samples
from vehstab.robust.sampling import SobolPoints, sample_count
from vehstab.robust.search import evaluate
from vehstab.robust.sensitivity import growth_sensitivity
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.layers import LAYERS
from vehstab.sweep.engine import run_chunk
from vehstab.sweep.grid import build_grid, select_motion
from vehstab.sweep.scattered import ScatteredPoints

EXAMPLES = Path(__file__).resolve().parent.parent / "vehstab" / "examples"
FINNED = (EXAMPLES / "remus100_finned.yaml").read_text()
AUTOPILOT = (EXAMPLES / "remus100_autopilot.yaml").read_text()
DISSIPATIVE = LAYERS["dissipative"]
CLOSED = LAYERS["closed_loop"]


def _finned(text: str = FINNED):
    cfg = parse_config(text, "finned.yaml")
    return cfg, select_motion(cfg, "cruise-1.0")


def test_sample_count_is_a_power_of_two() -> None:
    assert [sample_count(n) for n in (2, 3, 1000, 1024, 1025)] == [2, 4, 1024, 1024, 2048]


@pytest.mark.slow
def test_samples_do_not_depend_on_the_chunks() -> None:
    cfg, motion = _finned()
    box = build_box(cfg, motion, ["hydrodynamics.fins.0.area=±25%", "hydrodynamics.fins.0.lift_slope=N(3.12,0.3)"])
    points = SobolPoints(cfg.vehicle, motion, box, 256, seed=7)
    whole = points.values_at(0, 256)
    parts = [points.values_at(s, min(s + 37, 256)) for s in range(0, 256, 37)]
    for name in box.names:
        assert np.array_equal(whole[name], np.concatenate([p[name] for p in parts]))
    a = run_samples(points, DISSIPATIVE, Tolerances(), chunk_size=50)
    b = run_samples(points, DISSIPATIVE, Tolerances(), chunk_size=256)
    assert np.array_equal(a.codes, b.codes) and np.array_equal(a.growth, b.growth)
    # the uniform marginal fills its box; the normal is cut at 4 SD and has the stated mean
    assert whole[box.names[0]].min() >= 0.0133 * 0.75 and whole[box.names[0]].max() <= 0.0133 * 1.25
    assert abs(whole[box.names[1]].mean() - 3.12) < 0.02


def test_scattered_points_are_grid_points() -> None:
    """The scattered mode runs the grid's kernel: the same values give bit-identical rows."""
    cfg, motion = _finned()
    grid = build_grid(cfg, ["hydrodynamics.fins.0.area=0.01:0.02:5", "speed=0.5:1.5:3"], "cruise-1.0")
    rows = grid.values_at(0, grid.size)
    listed = ScatteredPoints(cfg.vehicle, motion, grid.names, np.stack([rows[n] for n in grid.names], axis=-1))
    a, b = run_chunk(grid, Tolerances(), 0, grid.size), run_chunk(listed, Tolerances(), 0, listed.size)
    for name in a.columns:
        assert np.array_equal(a.columns[name], b.columns[name], equal_nan=True), name


@pytest.mark.slow
def test_probability_agrees_with_a_dense_grid() -> None:
    """P(unstable) from 1,024 samples of a uniform box contains the dense grid's fraction."""
    cfg, motion = _finned()
    box = build_box(cfg, motion, ["hydrodynamics.fins.0.area=0.01:0.02", "hydrodynamics.fins.0.lift_slope=2.5:3.5"])
    samples = run_samples(SobolPoints(cfg.vehicle, motion, box, 1024, seed=3), DISSIPATIVE, Tolerances())
    k = int(np.count_nonzero(samples.codes == 0))
    lo, hi = proportion_interval(k, 1024)
    # 200 x 200 cell centres: the midpoint rule for the box's unstable fraction
    grid = build_grid(cfg, ["hydrodynamics.fins.0.area=0.010025:0.019975:200",
                            "hydrodynamics.fins.0.lift_slope=2.5025:3.4975:200"], "cruise-1.0")
    chunk = run_chunk(grid, Tolerances(), 0, grid.size)
    fraction = float(np.mean(chunk.columns["dissipative_verdict"] == 0))
    assert 0.05 < fraction < 0.95                       # a box with both verdicts
    assert lo <= fraction <= hi, (k / 1024, lo, hi, fraction)


def _with_values(text: str, values: dict[str, float]) -> str:
    """The config text with the rudder's area and lift slope replaced (the first fin's)."""
    head, fins = text.split("  fins:", 1)
    rudder, rest = fins.split("    - name: elevator", 1)
    for key, field in (("hydrodynamics.fins.0.area", "area"), ("hydrodynamics.fins.0.lift_slope", "lift_slope")):
        if key in values:
            rudder = re.sub(rf"{field}: [0-9.e-]+", f"{field}: {values[key]!r}", rudder)
    return head + "  fins:" + rudder + "    - name: elevator" + rest


@pytest.mark.slow
def test_small_unstable_corner_is_found_by_the_search_and_reanalyses() -> None:
    """A 0.02 m^2 rudder (docs/fins.md) is stable; the box's unstable region is the corner of
    small area and lift slope (area x slope below the critical product), a tiny share of
    the box: the samples miss it, the search finds it, and the worst case put in a config
    is unstable with the reported growth rate under ``analyze``."""
    text = FINNED.replace("area: 0.0133    # m^2, upper + lower fin", "area: 0.02    # m^2", 1)
    cfg, motion = _finned(text)
    specs = ["hydrodynamics.fins.0.area=0.0135:0.04", "hydrodynamics.fins.0.lift_slope=3.0:8.0"]
    box = build_box(cfg, motion, specs)
    grid = build_grid(cfg, ["hydrodynamics.fins.0.area=0.0135:0.04:301",
                            "hydrodynamics.fins.0.lift_slope=3.0:8.0:301"], "cruise-1.0")
    share = float(np.mean(run_chunk(grid, Tolerances(), 0, grid.size).columns["dissipative_verdict"] == 0))
    assert 0 < share < 0.002                            # far less than 1 % of the box
    result = robust_analysis(cfg.vehicle, motion, box, DISSIPATIVE, 128, seed=0)
    assert result.unstable_count == 0                   # the samples alone miss the corner
    assert result.worst.verdict == "unstable" and result.worst.growth > 0
    assert result.worst.values["hydrodynamics.fins.0.area"] * result.worst.values["hydrodynamics.fins.0.lift_slope"] \
        < 0.0135 * 3.0 * 1.06
    import vehstab

    again = parse_config(_with_values(text, result.worst.values), "worst.yaml")
    res = vehstab.analyze(again.vehicle, [select_motion(again, "cruise-1.0")])[0]
    assert res.layer("dissipative").verdict.value == "unstable"
    assert res.layer("dissipative").growth_rate == pytest.approx(result.worst.growth, rel=1e-9, abs=1e-12)
    assert "counterexample" in result.sentence()


def _fd_growth(cfg, motion, box, k: int, layer, h: float) -> float:
    p = box.nominal
    rows = np.array([p, p])
    rows[0, k] += h
    rows[1, k] -= h
    g = np.asarray(evaluate(cfg.vehicle, motion, box, rows, Tolerances()).columns[layer.growth_column])
    return float((g[0] - g[1]) / (2 * h))


@pytest.mark.parametrize("text, specs, layer", [
    (FINNED, ["hydrodynamics.fins.0.area=±25%", "hydrodynamics.fins.0.lift_slope=±25%", "cg_offset=±25%",
              "speed=±20%"], DISSIPATIVE),
    (AUTOPILOT.replace("stern: {theta: 5, q: 2, w: 5, z: -0.5, int_z: -0.005}", "stern: {theta: 0.5, q: 0.2}"),
     ["control.gains.rudder.psi=±50%", "control.gains.stern.theta=±50%", "hydrodynamics.fins.1.lift_slope=±25%"],
     CLOSED),
])
def test_sensitivities_equal_central_differences_of_analyze(text, specs, layer) -> None:
    cfg = parse_config(text, "x.yaml")
    motion = select_motion(cfg, "cruise-1.0")
    box = build_box(cfg, motion, specs)
    sens = growth_sensitivity(cfg.vehicle, motion, box, layer)
    assert sens.why is None
    g0 = float(evaluate(cfg.vehicle, motion, box, box.nominal[None], Tolerances()).columns[layer.growth_column][0])
    assert sens.eigenvalue.real == pytest.approx(g0, rel=1e-9, abs=1e-12)
    for k, e in enumerate(box.entries):
        # growth is smooth here; a step of 1e-4 of the value keeps truncation (h^2) and rounding (eps/h) small
        h = 1e-4 * abs(e.nominal)
        fd = _fd_growth(cfg, motion, box, k, layer, h)
        assert sens.growth[k] == pytest.approx(fd, rel=1e-5, abs=1e-7 * abs(g0) / abs(e.nominal)), e.name
    assert np.any(np.abs(sens.growth) > 1e-6)           # not a vacuous comparison of zeros


def test_a_parameter_the_deciding_mode_does_not_feel_has_derivative_zero() -> None:
    """At the shipped autopilot's 1 m/s cruise the slowest mode is the stern loop's depth
    integrator; the longitudinal and lateral dynamics of an axial motion decouple, so the
    rudder's gain and lift slope do not move it: the derivative is 0 (not round-off such as
    1e-31), and the lateral parameters' central differences of analyze agree."""
    cfg = parse_config(AUTOPILOT, "x.yaml")
    motion = select_motion(cfg, "cruise-1.0")
    box = build_box(cfg, motion, ["control.gains.rudder.psi=±50%", "hydrodynamics.fins.0.lift_slope=±25%",
                                  "control.gains.stern.z=±50%"])
    sens = growth_sensitivity(cfg.vehicle, motion, box, CLOSED)
    assert sens.growth[0] == 0.0 and sens.growth[1] == 0.0
    assert _fd_growth(cfg, motion, box, 0, CLOSED, 1e-3) == pytest.approx(0.0, abs=1e-12)
    fd = _fd_growth(cfg, motion, box, 2, CLOSED, 1e-5)
    assert sens.growth[2] != 0.0 and sens.growth[2] == pytest.approx(fd, rel=1e-5)


def test_a_repeated_deciding_eigenvalue_is_said() -> None:
    from vehstab.robust.sensitivity import deciding_mode

    lam, _, _, why = deciding_mode(np.diag([-1.0, 0.5, 0.5]))
    assert lam == 0.5 and why is not None and "repeated" in why
    lam, v, w, why = deciding_mode(np.array([[0.0, 1.0], [-4.0, -0.2]]))
    assert why is None and lam.imag > 0 and lam.real == pytest.approx(-0.1)


@pytest.mark.slow
def test_margin_search_finds_a_smaller_margin_that_analyze_confirms() -> None:
    """The autopilot's rudder loop over a gain box: the search ends at a phase, a gain and a
    disk margin no larger than the samples' smallest, and ``analyze`` of a config carrying those
    gains gives the same margins (its closed_loop block, the independent route)."""
    import math

    import vehstab

    specs = ["control.gains.rudder.psi=±50%", "control.gains.rudder.r=±50%"]
    cfg = parse_config(AUTOPILOT, "ap.yaml")
    motion = select_motion(cfg, "cruise-1.0")
    result = robust_analysis(cfg.vehicle, motion, build_box(cfg, motion, specs), CLOSED, 32, seed=1)
    margins = result.worst_margins()["rudder"]
    for key in ("gain_margin_db", "phase_margin_deg", "disk_margin"):
        found = margins[key]["search"]
        assert found["value"] <= margins[key]["value"] + 1e-12, key
        psi, r = found["parameters"]["control.gains.rudder.psi"], found["parameters"]["control.gains.rudder.r"]
        text = AUTOPILOT.replace("rudder: {psi: 0.8, r: 4,", f"rudder: {{psi: {psi!r}, r: {r!r},")
        again = parse_config(text, "worst.yaml")
        block = vehstab.analyze(again.vehicle, [select_motion(again, "cruise-1.0")])[0].closed_loop
        loop = next(m for m in block["margins"] if m["actuator"] == "rudder")
        if key == "phase_margin_deg":
            assert loop["phase_margin"] == pytest.approx(found["value"], rel=1e-9)
        elif key == "disk_margin":
            assert loop["disk_margin"]["alpha"] == pytest.approx(found["value"], rel=1e-9)
        else:
            lower, upper = loop["gain_margin"]["lower"], loop["gain_margin"]["upper"]
            db = min(20 * math.log10(upper) if upper else math.inf, -20 * math.log10(lower) if lower else math.inf)
            assert db == pytest.approx(found["value"], rel=1e-9)
    assert margins["gain_margin_db"]["search"]["value"] < margins["gain_margin_db"]["value"] - 0.1   # it did move


def test_margin_derivatives_equal_central_differences_of_analyze() -> None:
    """The exact (implicit) derivatives of the autopilot's phase and gain margins against
    central differences of the margins ``analyze`` reports in its closed_loop block, for
    gains, a fin's lift slope and the speed."""
    import vehstab
    from vehstab.robust.margin_sensitivity import margin_derivatives

    cfg = parse_config(AUTOPILOT, "ap.yaml")
    motion = select_motion(cfg, "cruise-1.0")
    specs = ["control.gains.rudder.psi=±50%", "hydrodynamics.fins.0.lift_slope=±25%", "control.gains.stern.theta=±50%",
             "speed=±20%"]
    box = build_box(cfg, motion, specs)
    exact = margin_derivatives(cfg.vehicle, motion, box, np.array([1e-6 * abs(e.nominal) for e in box.entries]))
    assert set(exact) == {"rudder_phase_margin", "rudder_gain_margin_lower", "stern_phase_margin"}

    def margins_at(values: np.ndarray) -> dict[str, float]:
        from vehstab.sweep.grid import apply_parameters

        v, m = apply_parameters(cfg.vehicle, motion, dict(zip(box.names, map(np.asarray, values))))
        block = vehstab.analyze(v, [m])[0].closed_loop
        out = {}
        for loop in block["margins"]:
            out[f"{loop['actuator']}_phase_margin"] = loop["phase_margin"]
            out[f"{loop['actuator']}_gain_margin_lower"] = loop["gain_margin"]["lower"]
        return out

    checked = 0
    for k, e in enumerate(box.entries):
        h = 1e-4 * abs(e.nominal)
        up, down = box.nominal.copy(), box.nominal.copy()
        up[k] += h
        down[k] -= h
        hi, lo = margins_at(up), margins_at(down)
        for column, derivative in exact.items():
            fd = (hi[column] - lo[column]) / (2 * h)
            assert derivative[k] == pytest.approx(fd, rel=1e-5, abs=1e-8 * max(1.0, abs(hi[column]))), (column, e.name)
            checked += abs(fd) > 1e-3
    assert checked >= 6                                 # most pairs move: not a comparison of zeros
