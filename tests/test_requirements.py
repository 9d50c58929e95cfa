"""``control.requirements``: parsed with positions, checked against the margins, gated by
``--fail-on requirement``, and carried by sweep rows.  The actual values are checked here by
independent means: the slowest decay from the eigenvalues of ``linearize``'s closed loop, and
the gain margin in dB by scaling one loop's gains in the open-loop matrices and watching the
closed loop's eigenvalues cross the axis."""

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
AUTOPILOT = ROOT / "configs" / "remus100_autopilot.yaml"
runner = CliRunner()
REQUIREMENTS = """  requirements:
    all: {gain_margin_db: 6, phase_margin_deg: 45, disk_alpha: 1.5, min_decay_rate: 0.005}
    rudder: {delay_margin_s: 0.15, gain_margin_db: 30}
"""


def _config(tmp_path: Path, block: str = REQUIREMENTS, gains: str | None = None) -> str:
    text = AUTOPILOT.read_text().replace("equilibria:", block + "equilibria:", 1)
    if gains is not None:
        text = text.replace("rudder: {psi: 0.8, r: 4, int_psi: 0.04}", gains)
    path = tmp_path / "req.yaml"
    path.write_text(text)
    return str(path)


def _json(*args: str) -> dict:
    res = runner.invoke(app, list(args))
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def _growth(plant: dict, factors: dict[str, float]) -> float:
    """max Re eig of A - sum_i k_i B_i K_i (the loops' gains scaled by ``factors``)."""
    a, b, k = np.array(plant["A"]), np.array(plant["B"]), np.array(plant["K"])
    for i, name in enumerate(plant["inputs"]):
        a = a - factors.get(name, 1.0) * np.outer(b[:, i], k[i])
    return float(np.linalg.eigvals(a).real.max())


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    config = _config(tmp_path_factory.mktemp("req"))
    return config, _json("analyze", config, "-f", "json")


def test_each_requirement_against_an_independent_computation(analysed) -> None:
    config, doc = analysed
    for r in doc["results"]:
        block = r["closed_loop"]
        checks = {(c["loop"], c["quantity"]): c for c in block["requirements"]}
        margins = {m["actuator"]: m for m in block["margins"]}
        # rudder's own gain margin replaces all's; its delay margin is its own; stern has none
        assert checks[("rudder", "gain_margin_db")]["required"] == 30
        assert checks[("stern", "gain_margin_db")]["required"] == 6
        assert ("stern", "delay_margin_s") not in checks
        closed = _json("linearize", config, "-e", r["name"])
        decay = -np.linalg.eigvals(np.array(closed["A"])).real.max()
        c = checks[(None, "min_decay_rate")]
        assert c["actual"] == pytest.approx(decay, rel=1e-6)
        assert c["passed"] == (decay >= 0.005)
        plant = _json("linearize", config, "-e", r["name"], "--open-loop")
        for loop in ("rudder", "stern"):
            gm = checks[(loop, "gain_margin_db")]
            if gm["actual"] is None:                     # unbounded: stable from x1e-6 to x1e6
                assert gm["passed"]
                assert all(_growth(plant, {loop: k}) < 0 for k in (1.01e-6, 0.1, 10, 0.99e6))
                continue
            edge = 10 ** (-gm["actual"] / 20)            # the binding side here is the lower one
            assert _growth(plant, {loop: edge * (1 + 1e-6)}) < 0 < _growth(plant, {loop: edge * (1 - 1e-6)})
            assert gm["passed"] == (gm["actual"] >= gm["required"])
            pm = checks[(loop, "phase_margin_deg")]
            assert pm["actual"] == margins[loop]["phase_margin"] and pm["passed"] == (pm["actual"] >= 45)
            alpha = checks[(loop, "disk_alpha")]
            assert alpha["actual"] == margins[loop]["disk_margin"]["alpha"]
            assert alpha["passed"] == (alpha["actual"] >= 1.5)
        delay = checks[("rudder", "delay_margin_s")]
        assert delay["actual"] == margins["rudder"]["delay_margin"] and delay["passed"] == (delay["actual"] >= 0.15)


def test_table_column_and_fail_on(analysed, tmp_path: Path) -> None:
    config, doc = analysed
    res = runner.invoke(app, ["analyze", config, "--fail-on", "requirement"], env={"COLUMNS": "220"})
    assert res.exit_code == 1                            # cruise-0.5 decays too slowly
    assert "requirements" in res.stdout and "closed-loop decay 0.0024 1/s < 0.005 1/s" in res.stdout
    res = runner.invoke(app, ["analyze", config, "-e", "cruise-1.0", "--fail-on", "requirement"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["analyze", str(AUTOPILOT), "--fail-on", "requirement"])
    assert res.exit_code == 2 and "states no control.requirements" in res.stderr
    plain = runner.invoke(app, ["analyze", str(AUTOPILOT), "-e", "cruise-1.0", "-f", "json"])
    assert "requirements" not in json.loads(plain.stdout)["results"][0]["closed_loop"]


def test_sweep_rows_carry_the_same_verdicts(analysed) -> None:
    config, doc = analysed
    res = runner.invoke(app, ["sweep", config, "-e", "cruise-1.0", "--grid", "speed=0.5:1.5:3", "-f", "csv"])
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader(io.StringIO(res.stdout)))
    for row, r in zip(rows, doc["results"]):
        checks = r["closed_loop"]["requirements"]
        assert row["requirements_passed"] == ("pass" if all(c["passed"] for c in checks) else "fail")
        for c in checks:
            assert row[f"requirement_{c['loop'] or 'closed_loop'}_{c['quantity']}"] == ("pass" if c["passed"] else "fail")


def test_unstable_closed_loop_fails_every_requirement(tmp_path: Path) -> None:
    config = _config(tmp_path, gains="rudder: {psi: 0.001, r: 0.001}")
    doc = _json("analyze", config, "-e", "cruise-1.0", "-f", "json")
    checks = doc["results"][0]["closed_loop"]["requirements"]
    assert doc["results"][0]["closed_loop"]["verdict"] == "unstable"
    assert checks and not any(c["passed"] for c in checks)
    assert all(c["actual"] is None for c in checks if c["loop"] is not None)


@pytest.mark.parametrize("block, message", [
    ("  requirements:\n    all: {phase_margin: 45}\n", "control.requirements.all.phase_margin: unknown key"),
    ("  requirements:\n    rudr: {phase_margin_deg: 45}\n", "control.requirements.rudr: unknown loop"),
    ("  requirements:\n    rudder: {min_decay_rate: 0.01}\n",
     "control.requirements.rudder.min_decay_rate: min_decay_rate is a requirement on the whole closed loop"),
    ("  requirements:\n    all: {gain_margin_db: -6}\n", "control.requirements.all.gain_margin_db: must be > 0"),
    ("  requirements:\n    all: {delay_margin_s: 0}\n", "control.requirements.all.delay_margin_s: must be > 0"),
    ("  requirements:\n    all: {phase_margin_deg: 200}\n", "at most 180 degrees"),
    ("  requirements: [6, 45]\n", "control.requirements: must be a mapping"),
    # A quantity where a loop belongs (the flat form a new user writes first): said so.
    ("  requirements: {gain_margin_db: 6, phase_margin_deg: 45}\n",
     "control.requirements.gain_margin_db: gain_margin_db is a quantity; requirements are given per loop, or for "
     "all loops under 'all'; expected control.requirements.all.gain_margin_db"),
    ("  requirements: {gain_margin: 6}\n", "(got 'gain_margin'); did you mean all: {gain_margin_db: ...}?"),
])
def test_bad_requirements_exit_2_with_a_position(tmp_path: Path, block: str, message: str) -> None:
    res = runner.invoke(app, ["validate", _config(tmp_path, block)])
    assert res.exit_code == 2
    line = res.stderr.strip()
    assert message in line, line
    assert line.split(":")[1].isdigit() or "req.yaml:" in line           # file:line:col first


def test_requirement_objects_refuse_what_the_config_refuses() -> None:
    from vehstab.errors import ModelError
    from vehstab.physics.control import Requirement

    with pytest.raises(ModelError):
        Requirement("rudder", "min_decay_rate", 0.01)
    with pytest.raises(ModelError):
        Requirement("all", "overshoot", 0.1)
    with pytest.raises(ModelError):
        Requirement("all", "disk_alpha", math.nan)
