"""``vehstab.robustness``: ``vehstab robust`` from Python.  Its result is the command's JSON
document, number for number, on the same samples; its refusals are ``ModelError`` naming
the argument, before any sample is drawn."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

import vehstab
from vehstab import ConfigError, ModelError
from vehstab.cli.app import app

FINNED = vehstab.example("remus100_finned")
AUTOPILOT = vehstab.example("remus100_autopilot")


def _cli(*args: str) -> dict:
    res = CliRunner().invoke(app, ["robust", *args, "-f", "json", "-q"])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def _document(result: vehstab.RobustResult) -> dict:
    return json.loads(json.dumps(result.to_dict(), allow_nan=False))


@pytest.mark.slow
def test_the_result_is_the_commands_json_on_the_same_samples() -> None:
    """64 samples of the rudder's lift slope within 25 % (seed 3): the REMUS cruise is
    unstable for part of the box (docs/fins.md: the rudder is just short of its critical
    size), so the worst case, the probabilities and the sensitivities all carry numbers."""
    spec = "hydrodynamics.fins.0.lift_slope"
    cli = _cli(str(FINNED), "-e", "cruise-1.0", "-u", f"{spec}=±25%", "-n", "64", "--seed", "3")
    result = vehstab.robustness(FINNED, {spec: "±25%"}, "cruise-1.0", samples=64, seed=3)
    assert _document(result) == cli
    assert result.count == 64 and result.counterexample and cli["worst_case"]["verdict"] == "unstable"
    assert 0 < cli["probabilities"]["unstable"]["count"] < 64
    # a (low, high) pair is LOW:HIGH, and 50 samples are rounded up to 64 as the command does
    low, high = result.box.entries[0].low, result.box.entries[0].high
    pair = vehstab.robustness(FINNED, {spec: (low, high)}, "cruise-1.0", samples=50, seed=3)
    cli_pair = _cli(str(FINNED), "-e", "cruise-1.0", "-u", f"{spec}={low!r}:{high!r}", "-n", "50", "--seed", "3")
    assert _document(pair) == cli_pair
    assert pair.count == 64 and cli_pair["samples"]["requested"] == 50
    assert cli_pair["probabilities"] == cli["probabilities"]            # the same box, the same samples


@pytest.mark.slow
def test_a_closed_loop_gain_with_the_layer_and_loop_margins() -> None:
    spec = "control.gains.rudder.psi"
    cli = _cli(str(AUTOPILOT), "-e", "cruise-1.0", "-u", f"{spec}=N(0.8,0.1)", "-n", "16", "--layer", "closed_loop")
    result = vehstab.robustness(AUTOPILOT, {spec: "N(0.8,0.1)"}, "cruise-1.0", "closed_loop", samples=16)
    assert _document(result) == cli
    assert result.layer == "closed_loop" and set(cli["worst_margins"]) == {"rudder", "stern"}
    assert cli["probabilities"]["asymptotically_stable"]["count"] == 16 and not result.counterexample


@pytest.mark.parametrize("uncertain, kwargs, says", [
    ({"hydrodynamics.fins.0.aera": "±25%"}, {}, "uncertain['hydrodynamics.fins.0.aera']: unknown parameter"),
    ({"hydrodynamics.fins.0.area": (0.02, 0.01)}, {}, "uncertain['hydrodynamics.fins.0.area']: LOW must be < HIGH"),
    ({"hydrodynamics.fins.0.area": (0.01,)}, {}, "a (low, high) pair has 2 numbers (got 1)"),
    ({"hydrodynamics.fins.0.area": "N(0.0133,0)"}, {}, "SD must be > 0 (got 0)"),
    (None, {}, "uncertain: nothing is uncertain: give uncertain={PARAM: SPEC}"),
    (["hydrodynamics.fins.0.area=±5%"], {}, "uncertain: expected a mapping {PARAM: SPEC}"),
    ({"hydrodynamics.fins.0.area": "±5%"}, {"samples": 1}, "samples: is out of range (got 1)"),
    ({"hydrodynamics.fins.0.area": "±5%"}, {"seed": -1}, "seed: is out of range (got -1)"),
    ({"hydrodynamics.fins.0.area": "±5%"}, {"layer": "closed_loop"}, "has no 'control' key"),
    ({"hydrodynamics.fins.0.area": "±5%"}, {"equilibrium": "cruse-1.0"}, "did you mean 'cruise-1.0'"),
])
def test_refusals_name_the_argument(uncertain, kwargs, says: str) -> None:
    kwargs = {"equilibrium": "cruise-1.0", **kwargs}
    with pytest.raises(ModelError) as exc:
        vehstab.robustness(FINNED, uncertain, **kwargs)
    assert says in str(exc.value)


def test_the_configs_uncertainty_errors_stay_positioned(tmp_path: Path) -> None:
    path = tmp_path / "u.yaml"
    path.write_text(FINNED.read_text() + "uncertainty:\n  hydrodynamics.fins.0.lift_slope: 4:3\n")
    with pytest.raises(ConfigError, match=r"u\.yaml:\d+:\d+: uncertainty\.hydrodynamics\.fins\.0\.lift_slope: LOW"):
        vehstab.robustness(path, None, "cruise-1.0", samples=4)


@pytest.mark.slow
def test_the_api_pages_robustness_example_prints_what_it_says() -> None:
    """docs/api.md's example: every line it prints is in its comments."""
    import contextlib
    import io
    import re

    page = (Path(__file__).resolve().parent.parent / "docs" / "api.md").read_text()
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", page, re.S) if "vehstab.robustness(" in b]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(block, {"vehstab": vehstab})                                  # noqa: S102 - our own docs
    comments = " ".join(line.split("#", 1)[1].strip() for line in block.splitlines() if "#" in line)
    printed = out.getvalue().strip().splitlines()
    assert len(printed) == 3
    assert all(" ".join(line.split()) in comments for line in printed), printed
