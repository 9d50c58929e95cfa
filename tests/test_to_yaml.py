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
@pytest.mark.slow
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


def test_delays_rate_limits_schedules_and_requirements_round_trip() -> None:
    """The keys of the real-loop issues (a servo's rate limit, a command delay, a gain
    schedule and requirements) are written back and read to an equal vehicle, whose
    analysis (scheduled gains at 1.25 m/s, delayed verdict, requirement rows) is the same."""
    text = (CONFIGS / "remus100_autopilot.yaml").read_text()
    old_gains = text[text.index("  gains:"):]
    old_gains = old_gains[:old_gains.index("\n", old_gains.index("stern:")) + 1]
    assert "{name: rudder, fin: rudder, limit: 30}" in text
    text = text.replace("{name: rudder, fin: rudder, limit: 30}",
                        "{name: rudder, fin: rudder, limit: 30, delay: 0.05, servo: {bandwidth: 10}, rate_limit: 40}")
    text = text.replace(old_gains, """  schedule:
    speed: [1.0, 1.5]
    gains:
      rudder: {psi: [0.8, 0.6], r: [4, 3], int_psi: [0.04, 0.03]}
      stern: {theta: [5, 4], q: [2, 2], w: [5, 5], z: [-0.5, -0.5], int_z: [-0.005, -0.005]}
  requirements: {all: {phase_margin_deg: 30}, rudder: {delay_margin_s: 0.05}}
""")
    cfg = parse_config(text, "loops.yaml")
    again = parse_config(cfg.to_yaml())
    assert again.vehicle == cfg.vehicle
    rudder = again.vehicle.control.actuators[0]
    assert rudder.delay == 0.05 and rudder.rate_limit == pytest.approx(math.radians(40), rel=1e-12)
    motion = next(m for m in cfg.motions if m.name == "cruise-1.0")
    import dataclasses

    at = dataclasses.replace(motion, name="cruise-1.25", speed=1.25)
    first, second = (vehstab.analyze(c.vehicle, [at])[0].closed_loop for c in (cfg, again))
    assert first == second and first["requirements"] and first["delay"]["decided_by"]
