"""What ``sweep`` and ``boundary`` exit with: ``--fail-on`` (analyze's words and meaning,
exit 1 after every output is written), points that fail for their inputs (exit 0, one
stderr line counting them), and computations that fail at valid points (exit 3 with the
output kept, as ``analyze`` does for a failed layer)."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vehstab.cli.app import app

ROOT = Path(__file__).resolve().parent.parent
TRIAXIAL = str(ROOT / "configs" / "triaxial_intermediate.yaml")
REMUS = str(ROOT / "configs" / "remus100.yaml")
AUTOPILOT = ROOT / "configs" / "remus100_autopilot.yaml"
runner = CliRunner()


def sweep(*args: str):
    return runner.invoke(app, ["sweep", *args])


def rows(res) -> list[dict]:
    return list(csv.DictReader(io.StringIO(res.stdout)))


# --------------------------------------------------------------------------- --fail-on VERDICT

def test_fail_on_exits_1_when_a_row_has_the_verdict_and_writes_every_row(tmp_path: Path) -> None:
    """Theorem 2: the sway of the triaxial body is stable below about 0.98 m/s, unstable above.
    A grid that crosses it exits 1 with --fail-on unstable (0 without), after writing the file."""
    out = tmp_path / "rows.csv"
    res = sweep(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:2:3", "-o", str(out), "--fail-on", "unstable", "-q")
    assert res.exit_code == 1, res.output
    written = list(csv.DictReader(out.open()))
    assert [r["verdict"] for r in written] == ["lyapunov_stable", "unstable", "unstable"]
    plain = sweep(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:2:3", "-f", "csv", "-q")
    assert plain.exit_code == 0 and [r["verdict"] for r in rows(plain)] == [r["verdict"] for r in written]
    below = sweep(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:0.9:4", "-f", "csv", "-q", "--fail-on", "unstable")
    assert below.exit_code == 0 and {r["verdict"] for r in rows(below)} == {"lyapunov_stable"}
    both = sweep(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:0.9:4", "-f", "csv", "-q",
                 "--fail-on", "inconclusive", "--fail-on", "lyapunov_stable")
    assert both.exit_code == 1                            # repeatable: any of the words


def test_fail_on_checks_the_verdict_of_layer() -> None:
    """The autopilot at 0.5 and 1 m/s: the ideal fluid is unstable (Munk moment), the closed
    loop asymptotically stable; --fail-on follows the closed loop unless --layer says otherwise."""
    args = [str(AUTOPILOT), "-e", "cruise-1.0", "--grid", "speed=0.5,1.0", "-f", "csv", "-q", "--fail-on", "unstable"]
    res = sweep(*args)
    assert res.exit_code == 0, res.output
    assert [(r["verdict"], r["closed_loop_verdict"]) for r in rows(res)] == [("unstable", "asymptotically_stable")] * 2
    assert sweep(*args, "--layer", "ideal").exit_code == 1
    assert sweep(*args, "--layer", "dissipative").exit_code == 1


def test_fail_on_refusals_exit_2_before_any_work() -> None:
    res = sweep(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:2:3", "--fail-on", "requirement")
    assert res.exit_code == 2 and res.stdout == ""
    assert "--fail-on requirement:" in res.stderr and "states no control.requirements" in res.stderr
    res = sweep(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:2:3", "--fail-on", "stable")
    assert res.exit_code == 2 and "'stable' is not one of" in res.stderr and res.stdout == ""
    res = sweep(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:2:3", "--fail-on", "unstable", "--layer", "closed_loop")
    assert res.exit_code == 2 and "has no 'control' key" in res.stderr


def test_fail_on_requirement_at_some_row(tmp_path: Path) -> None:
    """The requirements of docs/autopilot.md: met at 1 m/s only (0.5 m/s decays too slowly,
    1.5 m/s has 0.094 s of rudder delay margin): exit 1 over 0.5..1.5, 0 at 1 m/s alone."""
    text = AUTOPILOT.read_text().replace("equilibria:", "  requirements:\n    all: {gain_margin_db: 6, "
                                         "phase_margin_deg: 45, disk_alpha: 1.5, min_decay_rate: 0.005}\n"
                                         "    rudder: {delay_margin_s: 0.15}\nequilibria:", 1)
    config = tmp_path / "req.yaml"
    config.write_text(text)
    res = sweep(str(config), "-e", "cruise-1.0", "--grid", "speed=0.5:1.5:3", "-f", "csv", "-q",
                "--fail-on", "requirement")
    assert res.exit_code == 1, res.output
    assert [r["requirements_passed"] for r in rows(res)] == ["fail", "pass", "fail"]
    assert {r["closed_loop_verdict"] for r in rows(res)} == {"asymptotically_stable"}   # the verdicts pass
    assert sweep(str(config), "-e", "cruise-1.0", "--grid", "speed=0.5:1.5:3", "-f", "csv", "-q",
                 "--fail-on", "unstable").exit_code == 0
    res = sweep(str(config), "-e", "cruise-1.0", "--grid", "speed=1.0", "-f", "csv", "-q", "--fail-on", "requirement")
    assert res.exit_code == 0 and rows(res)[0]["requirements_passed"] == "pass"


# --------------------------------------------------------------------------- failed points

def test_points_that_fail_for_their_inputs_exit_0_and_are_counted_on_stderr() -> None:
    """REMUS 100 with inertia: uniform: above l = 0.0839 m the body inertia cannot carry the
    CG offset, (m l)^2 >= I1 m2, so cg_offset = 0.1 is no vehicle at all; its rows say so."""
    res = sweep(REMUS, "-e", "cruise-1.0", "--grid", "speed=0.5,1", "--grid", "cg_offset=0.02,0.1", "-f", "csv")
    assert res.exit_code == 0, res.output
    got = rows(res)
    assert [r["verdict"] or None for r in got] == ["unstable", None, "unstable", None]
    assert all(r["error"].startswith("non-physical") for r in got[1::2])
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith("vehstab: 2 of 4 points failed: non-physical: kinetic energy not positive definite at "
                           "2 points, first at speed=0.5, cg_offset=0.1: (m l)^2 >= I1 m2")
    assert line.endswith("their rows hold the error and no verdict")
    quiet = sweep(REMUS, "-e", "cruise-1.0", "--grid", "speed=0.5,1", "--grid", "cg_offset=0.02,0.1", "-f", "csv",
                  "-q", "--fail-on", "unstable")
    assert quiet.exit_code == 1 and quiet.stderr == "" and quiet.stdout == res.stdout


def _unbounded_gains(monkeypatch: pytest.MonkeyPatch) -> None:
    """Lift the bound on gains (1e6), as test_control_config does, so that psi = 1e300 gets
    past the grid's checks and the closed loop's linear algebra fails there alone."""
    import vehstab.config.magnitudes as magnitudes

    monkeypatch.setattr(magnitudes, "COEFFICIENT_RANGE", math.inf)


def test_a_layer_that_fails_at_some_rows_exits_3_after_every_row(monkeypatch: pytest.MonkeyPatch,
                                                                 tmp_path: Path) -> None:
    _unbounded_gains(monkeypatch)
    out = tmp_path / "psi.jsonl"
    res = sweep(str(AUTOPILOT), "-e", "cruise-1.0", "--grid", "control.gains.rudder.psi=0.8,1e300,2", "-o", str(out),
                "--fail-on", "unstable")
    assert res.exit_code == 3, res.output
    got = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["closed_loop_verdict"] for r in got] == ["asymptotically_stable", None, "asymptotically_stable"]
    assert [r["verdict"] for r in got] == ["unstable"] * 3 and got[1]["dissipative_verdict"] == "unstable"
    assert got[1]["error"] is None                         # the point is valid: the closed loop alone failed
    assert got[1]["closed_loop_growth_rate"] is None       # no rate where the verdict failed (it read 0.0)
    last = res.stderr.strip().splitlines()[-1]
    assert last.startswith("vehstab: numerical failure: 1 of 3 points failed: the closed_loop layer's computation "
                           "failed at 1 point, first at control.gains.rudder.psi=1e+300 (its closed_loop_verdict is "
                           "null; the other layers' verdicts are kept)")
    assert "every output was written" in last and "--debug" in last
    assert "closed_loop: 2 asymptotically_stable, 1 error" in res.stderr      # the summary line came first


def test_a_point_whose_computation_raises_exits_3(monkeypatch: pytest.MonkeyPatch) -> None:
    """The engine isolates a point at which classify raises (its row has the exception);
    that is a failed computation, not an answer: exit 3, naming the point."""
    from test_sweep import fail_at_speed

    fail_at_speed(monkeypatch, 0.7)
    res = sweep(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0.1,0.4,0.7,1.0", "-f", "csv")
    assert res.exit_code == 3, res.output
    assert [r["verdict"] or None for r in rows(res)] == ["lyapunov_stable", "lyapunov_stable", None, "unstable"]
    assert ("1 of 4 points failed: computation failed at 1 point, first at speed=0.7: LinAlgError: eigenvalues did "
            "not converge") in res.stderr


@pytest.mark.slow
def test_boundary_exits_3_where_the_layer_failed_at_samples(monkeypatch: pytest.MonkeyPatch) -> None:
    """The closed loop fails from psi ~ 5e298 on: the threshold's far side says
    "computation failed" (it said nothing), a note counts the samples, and the exit is 3."""
    _unbounded_gains(monkeypatch)
    res = runner.invoke(app, ["boundary", str(AUTOPILOT), "-e", "cruise-1.0", "--solve", "control.gains.rudder.psi",
                              "--within", "0:1e300", "--samples", "21", "-f", "json"])
    assert res.exit_code == 3, res.output
    doc = json.loads(res.stdout)
    assert [(t["below"], t["above"], t["above_error"]) for t in doc["thresholds"]] == [
        ("unstable", None, "computation failed")]
    assert doc["notes"][0].startswith("the closed_loop layer's computation failed at 20 of 21 samples of "
                                      "control.gains.rudder.psi, the first at 5e+298 rad/rad")
    assert "numerical failure: the closed_loop layer's computation failed at 20 of 21 samples" in res.stderr


def test_boundary_into_a_non_physical_region_is_an_answer_exit_0() -> None:
    res = runner.invoke(app, ["boundary", REMUS, "-e", "cruise-1.0", "--solve", "cg_offset", "--within", "0.01:0.2",
                              "--samples", "21", "-f", "json"])
    assert res.exit_code == 0, res.output
    (t,) = json.loads(res.stdout)["thresholds"]
    assert t["below"] == "unstable" and t["above_error"] == "non-physical: kinetic energy not positive definite"
    assert t["value"] == pytest.approx(0.08387379727810623, rel=1e-8)        # sqrt(min(I1 m2, I2 m1)) / m


def test_the_tally_counts_a_point_once_and_tells_inputs_from_computations() -> None:
    """One chunk of 5 points: a non-physical point (every layer null), a point whose two
    forced layers failed alone, one whose closed loop failed alone, an exception's point
    (error code of a failed computation), and a clean one."""
    from vehstab.config import load_config
    from vehstab.stability.layers import present_layers
    from vehstab.stability.results import NONFINITE_RESULT_ERROR, NONPHYSICAL_ERROR
    from vehstab.sweep.engine import ChunkResult
    from vehstab.sweep.failures import FailureTally

    layers = present_layers(load_config(str(AUTOPILOT)).vehicle)
    verdicts = {"ideal": [-1, 0, 0, -1, 0], "dissipative": [-1, -1, 0, -1, 0], "closed_loop": [-1, -1, -1, -1, 4]}
    columns = {layer.verdict_column: np.array(verdicts[layer.name], np.int8) for layer in layers}
    codes = np.array([NONPHYSICAL_ERROR, -1, -1, NONFINITE_RESULT_ERROR, -1], np.int8)
    tally = FailureTally(layers)
    tally.add(ChunkResult(10, 15, {}, columns, {0: "non-physical: ...", 3: "LinAlgError: x"}, codes))
    assert tally.points == 4
    found = {f.label: (f.numerical, f.count, f.first) for f in tally.failures}
    assert found == {"non-physical: kinetic energy not positive definite": (False, 1, 10),
                     "computation failed": (True, 1, 13),
                     "the dissipative layer's computation failed": (True, 1, 11),
                     "the closed_loop layer's computation failed": (True, 2, 11)}
    assert {f.label for f in tally.numerical} == {label for label, (numerical, _, _) in found.items() if numerical}
