"""The Python API as a notebook meets it (issue 23 item 7): type hints that resolve, a
``dir(vehstab)`` of public names, constructors that take the config's spelling (fin and
actuator names, a diagonal as three numbers) and reprs that show it."""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import numpy as np
import pytest

import vehstab
from vehstab import (Actuator, AxialMotion, Control, Gain, ModelError, ObliqueMotion, Shaping, analyze,
                     load_config)

ROOT = Path(__file__).resolve().parent.parent
AUTOPILOT = ROOT / "configs" / "remus100_autopilot.yaml"


@pytest.mark.parametrize("name", ["analyze", "classify", "simulate", "linearize", "find_thresholds", "example",
                                  "sweep_grid", "robustness"])
def test_type_hints_resolve(name: str) -> None:
    hints = typing.get_type_hints(getattr(vehstab, name))
    assert "return" in hints
    if name != "sweep_grid":              # xarray.Dataset for a type checker, Any at run time (optional)
        assert hints["return"] is not typing.Any


def test_analyze_returns_stability_results_and_sweep_grid_a_dataset() -> None:
    assert typing.get_type_hints(vehstab.analyze)["return"] == list[vehstab.StabilityResult]
    annotations = vehstab.sweep_grid.__annotations__
    assert annotations["return"] == "Dataset" and "VehicleConfig" in annotations["config"]


def test_dir_lists_public_names_not_helpers() -> None:
    names = dir(vehstab)
    assert not {"Any", "annotations", "import_module"} & set(names)
    assert {"analyze", "Vehicle", "sweep_grid", "__version__"} <= set(names)


def test_constructors_take_the_configs_names_and_diagonals() -> None:
    """Actuator(fin="rudder"), Gain("rudder", ...) and Shaping(kinetic=[k1, k2, k3]) build
    the controller the YAML describes, and analyse the same."""
    cfg = load_config(AUTOPILOT)
    by_name = Control(actuators=(Actuator("rudder", fin="rudder", limit=np.radians(30)),
                                 Actuator("stern", fin="elevator", limit=np.radians(30))),
                      gains=tuple(Gain(g_act, sig, val) for g_act, sig, val in (
                          ("rudder", "psi", 0.8), ("rudder", "r", 4.0), ("rudder", "int_psi", 0.04),
                          ("stern", "theta", 5.0), ("stern", "q", 2.0), ("stern", "w", 5.0), ("stern", "z", -0.5),
                          ("stern", "int_z", -0.005))))
    vehicle = dataclasses.replace(cfg.vehicle, control=by_name)
    assert [a.fin for a in vehicle.control.actuators] == [0, 1]
    assert {(g.actuator, g.signal) for g in vehicle.control.gains} == {(g.actuator, g.signal)
                                                                        for g in cfg.vehicle.control.gains}
    (mine,) = analyze(vehicle, [cfg.motions[1]])
    (theirs,) = analyze(cfg.vehicle, [cfg.motions[1]])
    assert mine.layer("closed_loop").growth_rate == pytest.approx(theirs.layer("closed_loop").growth_rate, rel=1e-12)
    assert np.array_equal(Shaping(kinetic=[0, .02, .02]).kinetic, np.diag([0, .02, .02]))
    shaped = load_config(ROOT / "configs" / "remus100_shaped.yaml").vehicle.control.shaping
    assert np.array_equal(Shaping(kinetic=np.diag(shaped.kinetic)).kinetic, shaped.kinetic)


@pytest.mark.parametrize("build, message", [
    (lambda v: dataclasses.replace(v, control=Control(actuators=(Actuator("x", fin="rud"),))),
     "control.actuators[0].fin: no hydrodynamics fin has this name (got 'rud'); expected the name of a fin of "
     "hydrodynamics.fins (the fins are rudder, elevator), or a torque actuator"),
    (lambda v: Control(actuators=(Actuator("x", fin="rudder"),), gains=(Gain("y", "psi", 1.0),)),
     "gains[0].actuator: no actuator has this name (got 'y'); expected one of x"),
    (lambda v: Gain(True, "psi", 1.0), "actuator: must be the name or index of an actuator (got true)"),
])
def test_a_name_that_does_not_resolve_is_refused(build, message: str) -> None:
    vehicle = load_config(AUTOPILOT).vehicle
    with pytest.raises(ModelError) as info:
        build(vehicle)
    assert str(info.value).startswith(message), str(info.value)


def test_motion_reprs_spell_axes_as_the_config_does() -> None:
    assert repr(AxialMotion("c", "b1", speed=1.0)) == "AxialMotion(name='c', axis='b1', speed=1.0, spin=0.0)"
    assert "axis=['b1', 'b3']" in repr(AxialMotion("c", np.array([0, 2])))
    assert repr(ObliqueMotion("g", 1, speed=1.0, branch=-1)) == ("ObliqueMotion(name='g', plane='b2b3', speed=1.0, "
                                                                  "angle_deg=0.0, branch='inverted')")
    assert AxialMotion("c", "b1") == AxialMotion("c", 0)
