"""Issue 23 §7: ``Vehicle.to_yaml()``.  A vehicle (built in Python or loaded) is written
back as config YAML that ``vehstab`` loads to an equal vehicle, for every example config,
and the analysis of the written config equals the original's.  Units follow the config's
rules: a fin's limit in degrees."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vehstab
from vehstab.config import load_config, parse_config
from vehstab.physics.config_document import fin_limit_value

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
EXAMPLES = sorted(p.name for p in CONFIGS.glob("*.yaml"))


@pytest.mark.parametrize("name", EXAMPLES)
def test_every_example_round_trips_to_an_equal_config(name: str) -> None:
    cfg = load_config(CONFIGS / name)
    again = parse_config(cfg.to_yaml())
    assert again.vehicle == cfg.vehicle
    assert again.motions == cfg.motions
    assert parse_config(again.to_yaml()).vehicle == cfg.vehicle      # and the text is a fixed point
    assert again.to_yaml() == cfg.to_yaml()


@pytest.mark.parametrize("name", EXAMPLES)
def test_the_round_tripped_config_analyses_the_same(name: str) -> None:
    cfg = load_config(CONFIGS / name)
    again = parse_config(cfg.to_yaml())
    first = [r.to_dict() for r in vehstab.analyze(cfg.vehicle, list(cfg.motions))]
    second = [r.to_dict() for r in vehstab.analyze(again.vehicle, list(again.motions))]
    for a, b in zip(first, second, strict=True):
        a.pop("source", None), b.pop("source", None)
    assert first == second


def test_a_vehicle_built_in_python_round_trips_in_the_configs_units() -> None:
    hydro = vehstab.Hydrodynamics(derivatives=[vehstab.Derivative("X_u|u|", -1.62)],
                                  fins=[vehstab.Fin("rudder", "vertical", 0.0133, -0.6827, 3.12)])
    control = vehstab.Control(actuators=[vehstab.Actuator("rudder", fin="rudder", limit="25deg"),
                                         vehstab.Actuator("tiny", torque=[0, 0, 1], limit=2.0)],
                              gains=[vehstab.Gain("rudder", "psi", 0.8), vehstab.Gain("tiny", "r", 1e-5)])
    vehicle = vehstab.Vehicle(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02,
                              hydrodynamics=hydro, control=control, name="built: in Python")
    motions = [vehstab.AxialMotion("cruise", "b1", 1.0), vehstab.ObliqueMotion("glide", "b1b3", 0.5, 20.0)]
    text = vehicle.to_yaml(motions)
    assert "limit: 25.0" in text                  # degrees, as the YAML takes them
    cfg = parse_config(text)
    assert cfg.vehicle == vehicle and list(cfg.motions) == motions
    assert parse_config(vehicle.to_yaml()).vehicle == vehicle          # no motions: the default set


@settings(max_examples=200, deadline=None)
@given(limit=st.floats(min_value=1e-6, max_value=math.pi / 2))
def test_a_fin_limit_reads_back_to_the_same_radians(limit: float) -> None:
    from vehstab.config import parse_config as parse

    written = fin_limit_value(limit)
    text = ("semiaxes: [0.8, 0.095, 0.095]\nhydrodynamics:\n  fins:\n    - {name: rudder, plane: vertical, "
            f"area: 0.0133, x: -0.6827, lift_slope: 3.12}}\ncontrol:\n  actuators:\n    - {{name: r, fin: rudder, "
            f"limit: {written}}}\n")
    assert parse(text).vehicle.control.actuators[0].limit == limit


def test_a_batched_vehicle_is_refused() -> None:
    with pytest.raises(vehstab.ModelError, match="batched vehicle"):
        vehstab.Vehicle(semiaxes=np.array([[0.8, 0.1, 0.1], [0.9, 0.1, 0.1]])).to_yaml()
