"""vehstab robust on the command line: bad input exits 2 with a positioned message; JSON is
strict; --fail-on gates CI; the answer does not depend on the chunks or the engine."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vehstab.cli.app import app

EXAMPLES = Path(__file__).resolve().parent.parent / "vehstab" / "examples"
FINNED = str(EXAMPLES / "remus100_finned.yaml")
PRESTERO = str(EXAMPLES / "remus100_prestero.yaml")


def run(*args: str):
    return CliRunner().invoke(app, ["robust", *args])


@pytest.mark.parametrize("config, spec, says", [
    (FINNED, "hydrodynamics.fins.0.aera=±25%", "unknown parameter 'hydrodynamics.fins.0.aera'; did you mean"),
    (FINNED, "hydrodynamics.fins.0.area=0.02:0.01", "LOW must be < HIGH (got 0.02:0.01)"),
    (FINNED, "hydrodynamics.derivatives.Y_v=±10%", "which is 0, so the range would be empty"),
    (FINNED, "hydrodynamics.fins.0.area=-0.01:0.02", "must be >= 0 (got LOW = -0.01 m^2)"),
    (FINNED, "hydrodynamics.fins.0.area=N(0.0133,0)", "SD must be > 0 (got 0)"),
    (FINNED, "hydrodynamics.fins.0.area=N(0.0133,-0.001)", "SD must be > 0 (got -0.001)"),
    (FINNED, "speed=1e9:2e9", "speed must lie between"),
    (PRESTERO, "mass=±5%", "the uncertainty box leaves neutral buoyancy: mass 28.96 to 32 kg"),
    (FINNED, "mass=±5%", "cannot sweep 'mass'"),
])
def test_bad_uncertain_exits_2_with_one_line(config: str, spec: str, says: str) -> None:
    result = run(config, "-e", "cruise-1.0", "-u", spec, "-n", "4")
    assert result.exit_code == 2, result.output
    assert says in result.output
    assert result.output.startswith(f"vehstab: error: --uncertain {spec!r}: ") or "uncertainty box" in says
    assert result.output.count("\n") == 1


def test_config_uncertainty_errors_are_positioned(tmp_path: Path) -> None:
    text = Path(FINNED).read_text() + "uncertainty:\n  hydrodynamics.fins.0.area: ±25%\n  hydrodynamics.fins.0.lift_slope: 4:3\n"
    path = tmp_path / "u.yaml"
    path.write_text(text)
    line = text.count("\n")                           # the last line of the file
    result = run(str(path), "-e", "cruise-1.0", "-n", "4")
    assert result.exit_code == 2
    assert result.output.startswith(f"vehstab: error: {path}:{line}:")
    assert "uncertainty.hydrodynamics.fins.0.lift_slope: LOW must be < HIGH (got 4:3)" in result.output


@pytest.mark.slow
def test_config_uncertainty_runs_and_the_option_overrides_it(tmp_path: Path) -> None:
    path = tmp_path / "u.yaml"
    path.write_text(Path(FINNED).read_text() + "uncertainty:\n  hydrodynamics.fins.0.area: 0.0125:0.0135\n")
    doc = json.loads(run(str(path), "-e", "cruise-1.0", "-n", "8", "-f", "json", "-q").output)
    assert [u["spec"] for u in doc["uncertain"]] == ["hydrodynamics.fins.0.area=0.0125:0.0135"]
    doc = json.loads(run(str(path), "-e", "cruise-1.0", "-n", "8", "-f", "json", "-q",
                         "-u", "hydrodynamics.fins.0.area=0.02:0.03").output)
    assert [(u["low"], u["high"]) for u in doc["uncertain"]] == [(0.02, 0.03)]


def _strict(text: str) -> dict:
    def refuse(name: str) -> None:
        raise AssertionError(f"non-finite number {name} in JSON")
    return json.loads(text, parse_constant=refuse)


@pytest.mark.slow
def test_json_and_fail_on() -> None:
    """A box around the REMUS rudder (just short of the critical area, docs/fins.md) has
    unstable samples: --fail-on unstable exits 1; a box of large rudders does not."""
    args = ["-e", "cruise-1.0", "-n", "16", "-f", "json", "-q"]
    bad = run(FINNED, *args, "-u", "hydrodynamics.fins.0.area=±25%", "--fail-on", "unstable")
    assert bad.exit_code == 1
    doc = _strict(bad.output)
    assert doc["schema_version"] == 1 and doc["counterexample"] is True
    assert doc["outcome"].startswith("counterexample: unstable at hydrodynamics.fins.0.area = ")
    total = sum(p["count"] for p in doc["probabilities"].values())
    assert total == doc["samples"]["count"] == 16
    good = run(FINNED, *args, "-u", "hydrodynamics.fins.0.area=0.02:0.03", "--fail-on", "unstable")
    assert good.exit_code == 0, good.output
    doc = _strict(good.output)
    assert doc["counterexample"] is False and "no instability found in 16 samples" in doc["outcome"]
    # P(stable) >= (1 - 0.95)^(1/16): the one-sided Clopper-Pearson bound with every sample stable
    assert f"P(stable) >= {0.05 ** (1 / 16):.4f}" in doc["outcome"]
    assert "robustly stable" not in good.output


@pytest.mark.slow
def test_rounding_is_said_and_the_seed_fixes_the_answer() -> None:
    args = [FINNED, "-e", "cruise-1.0", "-u", "hydrodynamics.fins.0.area=±25%", "-n", "20", "-q", "--seed", "5"]
    a, b = run(*args), run(*args, "--chunk-size", "3")
    assert a.exit_code == 0 and "20 samples rounded up to 32" in a.output
    assert a.output == b.output
    c = run(*args[:-1], "6")
    assert c.output != a.output


@pytest.mark.slow
def test_dask_engine_gives_the_same_answer() -> None:
    args = [FINNED, "-e", "cruise-1.0", "-u", "hydrodynamics.fins.0.area=±25%", "-n", "64", "-q", "-f", "json"]
    a, b = run(*args), run(*args, "--workers", "1", "--chunk-size", "16")
    assert a.exit_code == 0 and b.exit_code == 0, b.output
    assert a.output == b.output


@pytest.mark.slow
def test_plot_is_written(tmp_path: Path) -> None:
    out = tmp_path / "r.png"
    result = run(FINNED, "-e", "cruise-1.0", "-u", "hydrodynamics.fins.0.area=±25%", "-n", "16", "-q", "--plot", str(out))
    assert result.exit_code == 0 and out.stat().st_size > 10_000
    assert run(FINNED, "-e", "cruise-1.0", "-u", "hydrodynamics.fins.0.area=±25%", "--plot", str(tmp_path / "r.txt")
               ).exit_code == 2


def test_fail_on_inconclusive() -> None:
    """At rest nothing damps the finned REMUS linearly (docs/fins.md): every sample is
    inconclusive, which --fail-on inconclusive gates and --fail-on unstable does not."""
    args = [FINNED, "-e", "rest", "-u", "hydrodynamics.fins.0.area=±25%", "-n", "4", "-q", "-f", "json"]
    doc = _strict(run(*args).output)
    assert doc["probabilities"]["inconclusive"]["count"] == 4
    assert doc["outcome"].startswith("no verdict of stability: of 4 samples, 4 inconclusive")
    assert run(*args, "--fail-on", "unstable").exit_code == 0
    assert run(*args, "--fail-on", "inconclusive").exit_code == 1


@pytest.mark.slow
def test_docs_robust_shows_the_output_the_command_gives() -> None:
    """docs/robust.md's two REMUS runs, re-run: their tables are in the page as printed."""
    page = (Path(__file__).resolve().parent.parent / "docs" / "robust.md").read_text()
    text = Path(FINNED).read_text().replace("area: 0.0133    # m^2, upper + lower fin", "area: 0.02", 1)
    drag = "hydrodynamics.derivatives.X_u|u|=±25%"
    first = CliRunner().invoke(app, ["robust", "-", "-e", "cruise-1.0", "-u", "hydrodynamics.fins.0.lift_slope=±25%",
                                     "-u", "hydrodynamics.fins.1.lift_slope=±25%", "-u", drag, "-q"], input=text)
    second = run(FINNED, "-e", "cruise-1.0", "-u", "hydrodynamics.fins.0.area=±25%", "-u",
                 "hydrodynamics.fins.0.lift_slope=±25%", "-u", drag, "--fail-on", "unstable", "-q")
    assert first.exit_code == 0 and second.exit_code == 1
    assert first.output.rstrip() in page and second.output.rstrip() in page
