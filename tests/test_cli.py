"""The command line as a user runs it: exit codes, streams and JSON, in-process and as a subprocess."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vehstab.cli.app import app

ROOT = Path(__file__).resolve().parent.parent
REMUS = str(ROOT / "configs" / "remus100.yaml")
runner = CliRunner()


def run(*args: str, stdin: str | None = None):
    return runner.invoke(app, list(args), input=stdin)


def test_analyze_json_parses_and_has_the_schema() -> None:
    res = run("analyze", REMUS, "--format", "json")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["schema_version"] == 1
    for key in ("name", "semiaxes", "fluid_density", "gravity", "mass", "displaced_mass", "cg_offset", "mgl",
                "added_mass", "added_inertia", "body_inertia", "mass_diag", "inertia_diag"):
        assert key in doc["vehicle"]
    r = doc["results"][0]
    for key in ("name", "family", "axis", "speed", "spin", "model", "state", "verdict", "growth_rate",
                "eigenvalues", "energy_casimir", "theorem", "notes"):
        assert key in r
    assert set(r["energy_casimir"]) >= {"certified", "margin", "definite", "conserved", "note"}
    assert doc["tolerances"]["growth_rtol"] > 0


def test_analyze_table_names_every_motion() -> None:
    res = run("analyze", REMUS)
    assert res.exit_code == 0
    for name in ("rest", "cruise-0.5", "cruise-1.0", "cruise-1.5", "lyapunov_stable", "unstable"):
        assert name in res.stdout


def test_equilibrium_selection_and_unknown_name() -> None:
    res = run("analyze", REMUS, "-f", "json", "-e", "rest")
    assert [r["name"] for r in json.loads(res.stdout)["results"]] == ["rest"]
    bad = run("analyze", REMUS, "-e", "nope")
    assert bad.exit_code == 2
    assert "nope" in bad.stderr and "cruise-0.5" in bad.stderr
    assert bad.stdout == ""


def test_ad_hoc_motion() -> None:
    res = run("analyze", REMUS, "-f", "json", "--axis", "b1", "--speed", "2", "--spin", "0")
    assert res.exit_code == 0
    (r,) = json.loads(res.stdout)["results"]
    assert (r["axis"], r["speed"], r["verdict"]) == ("b1", 2.0, "unstable")


def test_ad_hoc_horizontal_spin_with_cg_offset_is_refused() -> None:
    res = run("analyze", REMUS, "--axis", "b1", "--speed", "1", "--spin", "0.5")
    assert res.exit_code == 2
    assert "not a relative equilibrium" in res.stderr
    assert "Traceback" not in res.output


def test_fail_on_exits_1_only_when_the_verdict_occurs() -> None:
    assert run("analyze", REMUS, "--fail-on", "unstable").exit_code == 1
    assert run("analyze", REMUS, "-e", "rest", "--fail-on", "unstable").exit_code == 0


def test_stdin_config() -> None:
    res = run("analyze", "-", "-f", "json", stdin=Path(REMUS).read_text())
    assert res.exit_code == 0
    assert json.loads(res.stdout)["source"] == "<stdin>"


def test_bad_config_exit_2_with_position(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("semiaxes: [0.8, 0.095, -0.1]\n")
    res = run("analyze", str(bad))
    assert res.exit_code == 2
    assert f"{bad}:1:" in res.stderr and "semiaxes[2]" in res.stderr
    assert res.stdout == ""


def test_validate() -> None:
    res = run("validate", REMUS)
    assert res.exit_code == 0 and "ok" in res.stdout
    assert run("validate", "does-not-exist.yaml").exit_code == 2


@pytest.mark.slow
def test_subprocess_json_and_exit_codes(tmp_path: Path) -> None:
    env = {**os.environ, "NO_COLOR": "1"}
    ok = subprocess.run([sys.executable, "-m", "vehstab", "analyze", REMUS, "--format", "json"],
                        capture_output=True, text=True, env=env, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert [r["verdict"] for r in json.loads(ok.stdout)["results"]] == \
        ["lyapunov_stable", "unstable", "unstable", "unstable"]
    bad = tmp_path / "bad.yaml"
    bad.write_text("semiaxes: [1, 1]\n")
    err = subprocess.run([sys.executable, "-m", "vehstab", "analyze", str(bad)], capture_output=True, text=True,
                         env=env, timeout=120)
    assert err.returncode == 2
    assert err.stdout == ""
    assert len(err.stderr.strip().splitlines()) == 1 and "Traceback" not in err.stderr


@pytest.mark.slow
def test_analyze_imports_no_heavy_optional_modules() -> None:
    """Start-up stays fast: analyze must not import scipy.integrate, matplotlib, xarray or dask."""
    code = ("import sys\nfrom typer.testing import CliRunner\nfrom vehstab.cli.app import app\n"
            f"r = CliRunner().invoke(app, ['analyze', {REMUS!r}, '-f', 'json'])\nassert r.exit_code == 0\n"
            "bad = [m for m in ('scipy.integrate', 'matplotlib', 'xarray', 'dask') if m in sys.modules]\n"
            "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""


@pytest.mark.parametrize("args", [["--help"], ["analyze", "--help"], ["validate", "--help"]])
def test_help(args: list[str]) -> None:
    res = run(*args)
    assert res.exit_code == 0 and "Usage" in res.stdout
