"""The sweepable parameters as the docs, ``--help`` and the refusals state them (issue 23 §8).

* docs/sweep.md's (and docs/configuration.md's) parameter table names every parameter the
  code accepts for the example configs, and every name in it is one the code accepts;
* no word of any command's ``--help`` is cut across lines ("h" / "ydrodynamics...");
* a bound says what the parameter takes (a deflection slope is >= 0) and names what the
  user typed (START or STOP of a range, an item of a list).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from vehstab.cli.app import app
from vehstab.config import load_config
from vehstab.sweep.parameters import available_parameters, lookup_parameter

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = sorted((ROOT / "configs").glob("*.yaml"))
AUTOPILOT = str(ROOT / "configs" / "remus100_autopilot.yaml")
runner = CliRunner()
PLACEHOLDERS = {"N": r"\d+", "NAME": r"\S+", "ACTUATOR": r"\S+", "SIGNAL": r"\w+", "K": r"\d+"}
EXAMPLES = {"N": "0", "NAME": "Y_rdot", "ACTUATOR": "rudder", "SIGNAL": "psi", "K": "0"}


def table_names(page: str) -> list[str]:
    """The PARAM column of a page's parameter table, ``.x`` expanded from the name before it."""
    names: list[str] = []
    for line in (ROOT / "docs" / page).read_text().splitlines():
        cells = line.split(" | ")
        if not line.startswith("| `") or len(cells) < 3:
            continue
        for token in re.findall(r"`([^`]+)`", cells[0]):
            token = token.replace("\\|", "|")
            if token.startswith(".") and names:
                token = names[-1].rsplit(".", 1)[0] + token
            names.append(token)
    return names


def pattern(name: str) -> re.Pattern[str]:
    parts = [PLACEHOLDERS.get(part, re.escape(part)) for part in name.split(".")]
    return re.compile(r"\.".join(parts) + "$")


@pytest.mark.parametrize("page", ["sweep.md", "configuration.md"])
def test_the_table_names_every_parameter_the_code_accepts(page: str) -> None:
    names = [n for n in table_names(page) if "." in n or lookup_parameter(n) is not None]
    patterns = [pattern(n) for n in names]
    for family in ("hydrodynamics.derivatives.NAME", "hydrodynamics.fins.N.deflection_slope", "added_mass.NAME",
                   "control.shaping.kinetic.N", "control.shaping.potential.quadratic.N",
                   "control.gains.ACTUATOR.SIGNAL"):
        assert family in names, (page, family)
    missing = []
    for path in CONFIGS:
        cfg = load_config(path)
        for motion in cfg.motions:
            missing += [n for n in available_parameters(cfg, motion) if not any(p.match(n) for p in patterns)]
    assert sorted(set(missing)) == [], page
    for name in names:                          # and nothing the code does not know
        concrete = ".".join(EXAMPLES.get(part, part) for part in name.split("."))
        if name.startswith("hydrodynamics.derivatives."):
            concrete = "hydrodynamics.derivatives.Y_v"
        assert lookup_parameter(concrete) is not None, (page, name)


@pytest.mark.parametrize("columns", ["80", "120"])
def test_no_word_of_any_help_is_cut(columns: str) -> None:
    group = typer.main.get_command(app)
    for name, command in group.commands.items():
        res = runner.invoke(app, [name, "--help"], env={"COLUMNS": columns})
        assert res.exit_code == 0, res.output
        lines = res.stdout.splitlines()
        texts = [command.help or ""] + [getattr(p, "help", None) or "" for p in command.params]
        cut = [word for text in texts for word in text.split() if not any(word in line for line in lines)]
        assert cut == [], (name, cut)
    grid = runner.invoke(app, ["sweep", "--help"], env={"COLUMNS": "80"}).stdout
    for family in ("hydrodynamics.fins.N.FIELD", "added_mass.NAME", "control.gains.ACTUATOR.SIGNAL", "angle_deg"):
        assert family in grid


@pytest.mark.parametrize("spec, message", [
    ("hydrodynamics.fins.0.deflection_slope=0:1e7:3",
     "hydrodynamics.fins.0.deflection_slope must lie between 0 and 1e+06 1/rad, where the model is meaningful "
     "(got STOP = 1e+07)"),
    ("hydrodynamics.fins.0.deflection_slope=1,2e7",
     "hydrodynamics.fins.0.deflection_slope must lie between 0 and 1e+06 1/rad, where the model is meaningful "
     "(got value 2 of the list = 2e+07)"),
    ("hydrodynamics.fins.0.area=2e9:0:3", "hydrodynamics.fins.0.area must lie between 0 and 6.4e+05 m^2, where "
                                          "the model is meaningful (got START = 2e+09)"),
    ("hydrodynamics.fins.0.x=-1e9:0:5", "hydrodynamics.fins.0.x must lie between -8e+05 and 8e+05 m, where the "
                                        "model is meaningful (got START = -1e+09)"),
    ("speed=0:1e9:3", "speed must lie between -1e+08 and 1e+08 m/s, where the model is meaningful (got STOP = 1e+09)"),
])
def test_a_bound_says_what_is_accepted_and_what_was_typed(spec: str, message: str) -> None:
    res = runner.invoke(app, ["sweep", AUTOPILOT, "-e", "cruise-1.0", "--grid", spec, "-q"])
    assert res.exit_code == 2 and res.stdout == ""
    assert res.stderr.startswith(f"vehstab: error: --grid {spec!r}: {message}; expected values within those "
                                 "bounds"), res.stderr


def test_boundary_says_the_same_bound() -> None:
    res = runner.invoke(app, ["boundary", AUTOPILOT, "-e", "cruise-1.0", "--solve",
                              "hydrodynamics.fins.0.deflection_slope", "--within", "0:1e7"])
    assert res.exit_code == 2
    assert "must lie between 0 and 1e+06 1/rad, where the model is meaningful (got HI = 1e+07)" in res.stderr
