"""Issue 23 item 1: one angle-unit rule across YAML, CLI and API (docs/configuration.md,
"Angles"): what a person types is in degrees unless its unit is written; the Python API is
SI (radians), except a field named ``_deg``; an explicit unit (deg, °, rad) is accepted
wherever an angle is taken; a bare angle that is almost surely in the other unit is refused.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tests.test_reliability import assert_refused, invoke
from vehstab.config import load_config, parse_config
from vehstab.errors import ConfigError, ModelError
from vehstab.physics.angles import angle_text, si_factor
from vehstab.physics.control import Actuator
from vehstab.physics.equilibria import ObliqueMotion

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
FIN = ("semiaxes: [0.8, 0.095, 0.095]\nhydrodynamics:\n  fins:\n"
       "    - {name: rudder, plane: vertical, area: 0.0133, x: -0.6827, lift_slope: 3.12}\n"
       "control:\n  actuators:\n    - {name: rudder, fin: rudder, limit: LIMIT}\n")         # limit: line 7


def _limit(text: str) -> float:
    return float(parse_config(FIN.replace("LIMIT", text)).vehicle.control.actuators[0].limit)


def test_angle_text_reads_every_spelling() -> None:
    assert angle_text("30deg") == pytest.approx(math.radians(30), abs=1e-15)
    assert angle_text("30 °") == angle_text("30°") == angle_text("30 degrees") == angle_text("30deg")
    assert angle_text("0.5rad") == 0.5 and angle_text("-1e-1 rad") == -0.1
    assert angle_text("5deg/s", "rad/s") == pytest.approx(math.radians(5), abs=1e-15)
    assert angle_text("30") is None and angle_text("30 furlongs") is None and angle_text("deg") is None
    assert si_factor("rad", "rad/s") is None and si_factor("deg/s", "rad") is None


@pytest.mark.parametrize("text, radians", [("30", math.radians(30)), ("30deg", math.radians(30)),
                                           ("30°", math.radians(30)), ("0.5rad", 0.5), ("1deg", math.radians(1))])
def test_yaml_fin_limit_is_degrees_unless_its_unit_is_written(text: str, radians: float) -> None:
    assert _limit(text) == pytest.approx(radians, rel=1e-15)


@pytest.mark.parametrize("text", ["0.5", "1.5", "0.05"])
def test_yaml_fin_limit_that_looks_like_radians_is_refused(text: str) -> None:
    with pytest.raises(ConfigError) as info:
        _limit(text)
    err = info.value
    assert (err.line, err.key_path) == (7, "control.actuators[0].limit")
    assert f"(got {text})" in err.message and f"{text}rad" in err.message and f"{text}deg" in err.message
    assert "looks like a limit in radians" in err.message


def test_yaml_fin_limit_refusals_through_the_cli(tmp_path: Path) -> None:
    path = tmp_path / "fin.yaml"
    path.write_text(FIN.replace("LIMIT", "0.5"))
    message = assert_refused(invoke("validate", str(path)), f"{path}:7:42", "control.actuators[0].limit")
    assert "0.5rad" in message
    path.write_text(FIN.replace("LIMIT", "30 parsecs"))
    assert "10deg, 10° or 0.17rad" in assert_refused(invoke("validate", str(path)), f"{path}:7:42")


def test_yaml_angle_deg_takes_a_written_unit() -> None:
    text = (CONFIGS / "oblique_glide.yaml").read_text()
    cfg = load_config(CONFIGS / "oblique_glide.yaml")
    rad = parse_config(text.replace("angle_deg: 20", f"angle_deg: {math.radians(20)!r}rad"))
    deg = parse_config(text.replace("angle_deg: 20", "angle_deg: 20°"))
    for other in (rad, deg):
        angles = [getattr(m, "angle_deg", None) for m in other.motions]
        assert angles == pytest.approx([getattr(m, "angle_deg", None) for m in cfg.motions], abs=1e-12)
    with pytest.raises(ConfigError, match="angle_deg: not an angle"):
        parse_config(text.replace("angle_deg: 20", "angle_deg: 20 gradians", 1))


def test_api_actuator_limit_is_radians_and_takes_a_written_unit() -> None:
    assert Actuator("r", fin="rudder", limit="30deg").limit == pytest.approx(math.radians(30), rel=1e-15)
    assert Actuator("r", fin="rudder", limit="0.5rad").limit == 0.5
    assert Actuator("r", fin="rudder", limit=0.5).limit == 0.5
    with pytest.raises(ModelError) as info:
        Actuator("r", fin="rudder", limit=30)
    assert "limit='30deg'" in str(info.value) and "(got 30)" in str(info.value)
    with pytest.raises(ModelError, match="not an angle"):
        Actuator("r", fin="rudder", limit="30 parsecs")


def test_api_angle_deg_takes_a_written_unit() -> None:
    assert ObliqueMotion("o", "b1b3", 1.0, "0.5rad").angle_deg == pytest.approx(math.degrees(0.5), rel=1e-15)
    assert ObliqueMotion("o", "b1b3", 1.0, "20°").angle_deg == 20.0


def test_the_round_trip_of_the_shipped_autopilot_keeps_its_meaning() -> None:
    """configs/remus100_autopilot.yaml says limit: 30 (degrees): 30 degrees it stays."""
    cfg = load_config(CONFIGS / "remus100_autopilot.yaml")
    assert [a.limit for a in cfg.vehicle.control.actuators if a.fin is not None] == [math.radians(30)] * 2


def test_cli_step_bare_angle_is_degrees() -> None:
    from vehstab.cli.simulate import parse_steps

    got = parse_steps(["psi=10", "theta=-45", "phi=10°"])
    assert got == {"psi": pytest.approx(math.radians(10)), "theta": pytest.approx(math.radians(-45)),
                   "phi": pytest.approx(math.radians(10))}
    assert parse_steps(["psi=0.17rad"]) == {"psi": 0.17}


@pytest.mark.slow
def test_cli_step_in_degrees_runs_the_same_step_as_the_api_in_radians() -> None:
    import json

    import vehstab

    res = invoke("simulate", str(CONFIGS / "remus100_autopilot.yaml"), "-e", "cruise-1.0", "--step", "psi=10",
                 "--duration", "20", "-f", "json")
    assert res.exit_code == 0, res.output
    cli_step = json.loads(res.stdout)["runs"][0]["closed_loop"]["steps"][0]
    api = vehstab.simulate(CONFIGS / "remus100_autopilot.yaml", "cruise-1.0", duration=20,
                           steps={"psi": np.radians(10)}).to_dict()["closed_loop"]["steps"][0]
    text = vehstab.simulate(CONFIGS / "remus100_autopilot.yaml", "cruise-1.0", duration=20,
                            steps={"psi": "10deg"}).to_dict()["closed_loop"]["steps"][0]
    assert cli_step["step"] == pytest.approx(10.0, rel=1e-12)
    assert cli_step["overshoot_percent"] == pytest.approx(api["overshoot_percent"], rel=1e-9)
    assert text["overshoot_percent"] == pytest.approx(api["overshoot_percent"], rel=1e-9)
    assert cli_step["peak_command"]["rudder"] < 30          # 10 degrees does not saturate the rudder


def test_api_steps_refuse_a_text_that_is_not_an_angle() -> None:
    import vehstab

    with pytest.raises(ModelError, match=r"steps.psi: not an angle with its unit \(got '10 furlongs'\)"):
        vehstab.simulate(CONFIGS / "remus100_autopilot.yaml", "cruise-1.0", steps={"psi": "10 furlongs"})
    with pytest.raises(ModelError, match=r"write '10deg' \(Python\)"):
        vehstab.simulate(CONFIGS / "remus100_autopilot.yaml", "cruise-1.0", steps={"psi": 10})


def test_sweep_and_boundary_angle_values_take_a_written_unit() -> None:
    from vehstab.cli.boundary import _interval
    from vehstab.sweep.grid import build_grid

    cfg = load_config(CONFIGS / "oblique_glide.yaml")
    bare = build_grid(cfg, ["angle_deg=0:30:4"], "glide-20").axes[0].values
    written = build_grid(cfg, ["angle_deg=0deg:30°:4"], "glide-20").axes[0].values
    assert np.array_equal(bare, written) and bare.tolist() == [0.0, 10.0, 20.0, 30.0]
    rad = build_grid(cfg, [f"angle_deg=0,{math.radians(20)!r}rad"], "glide-20").axes[0].values
    assert rad == pytest.approx([0.0, 20.0], abs=1e-12)
    with pytest.raises(ConfigError, match="unknown unit 'parsec'"):
        build_grid(cfg, ["angle_deg=0:3parsec:3"], "glide-20")
    assert _interval("0deg:0.5rad", "angle_deg") == pytest.approx((0.0, math.degrees(0.5)))
    assert _interval("0:40", "angle_deg") == (0.0, 40.0)
