"""The optional ``control`` key (issues 16 and 17): what it builds, every refusal, and its
sweep and boundary parameters.

Refusals go through ``parse_config`` (key path, line, column and the message's content),
and a handful through ``vehstab validate`` (exit 2, one positioned stderr line, the contract
of test_reliability.py).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from tests.test_reliability import assert_refused, invoke
from vehstab.cli.boundary import default_interval
from vehstab.config import parse_config
from vehstab.config.control_checks import control_document, describe_control
from vehstab.errors import ConfigError
from vehstab.physics.control import Actuator, Control, Gain, Shaping
from vehstab.physics.mass_properties import mass_properties
from vehstab.sweep.grid import build_grid
from vehstab.sweep.parameters import available_parameters, lookup_parameter

FINS = ("semiaxes: [0.8, 0.095, 0.095]\nhydrodynamics:\n  fins:\n"
        "    - {name: rudder, plane: vertical, area: 0.0133, x: -0.6827, lift_slope: 3.12}\n"
        "    - {name: elevator, plane: horizontal, area: 0.0133, x: -0.6827, lift_slope: 3.12}\n")   # control: line 6
BARE = "semiaxes: [0.8, 0.095, 0.095]\n"                                                             # control: line 2
ACTS = "  actuators:\n    - {name: rudder, fin: rudder}\n    - {name: rotor, torque: [0, 0, 1]}\n"     # gains: line 10
ROTOR = "control:\n  actuators:\n    - {name: rotor, torque: [0, 0, 1]}\n  gains:\n    rotor: "     # after BARE: line 6
SIGNALS = "u, v, w, p, q, r, phi, theta, psi, z, or int_"
# issue 27's reproducer: l = 0, damping, roll and pitch torques reading phi and theta       # gains: line 9
ROLL_PITCH_AT_L0 = ("fluid_density: 1000\nsemiaxes: [1.1, .2, .2]\nhydrodynamics:\n  derivatives: {X_u|u|: -12, "
                    "K_p: -3, Y_v: -275, Z_w: -100, M_q: -67, N_r: -67}\ncontrol:\n  actuators:\n"
                    "    - {name: roll, torque: [1, 0, 0]}\n    - {name: pitch, torque: [0, 1, 0]}\n  gains:\n"
                    "    roll: {phi: 143, p: 4.7}\n    pitch: {theta: 50, q: 10}\n")

CASES = [
    # id, text, (line, column), key path, what the message must say
    ("unknown-key", FINS + "control:\n  shapeing: {}\n", (7, 3), "control.shapeing",
     ("unknown key", "did you mean 'shaping'?", "shaping, actuators, gains")),
    ("not-a-mapping", FINS + "control: 3\n", (6, 10), "control", ("must be a mapping", "(got 3)", "{} for no controller")),
    ("null", FINS + "control:\n", (6, 9), "control", ("must be a mapping", "(got an empty value)")),
    ("unknown-shaping-key", FINS + "control:\n  shaping:\n    kinetik: [0, 1, 1]\n", (8, 5), "control.shaping.kinetik",
     ("unknown key", "did you mean 'kinetic'?")),
    ("unknown-potential-key", FINS + "control:\n  shaping:\n    potential:\n      linar: [0, 0, 1]\n", (9, 7),
     "control.shaping.potential.linar", ("unknown key", "did you mean 'linear'?", "linear, quadratic")),
    ("kinetic-two-numbers", FINS + "control:\n  shaping:\n    kinetic: [0, 1]\n", (8, 14), "control.shaping.kinetic",
     ("must be 3 numbers or a 3x3 list", "(got a list of 2 items)", "diagonal of K", "1/kg")),
    ("kinetic-short-row", FINS + "control:\n  shaping:\n    kinetic: [[0, 0, 0], [0, 1], [0, 0, 1]]\n", (8, 26),
     "control.shaping.kinetic[1]", ("must be a row of 3 numbers", "(got a list of 2 items)")),
    ("kinetic-not-symmetric", FINS + "control:\n  shaping:\n    kinetic: [[0, 0.1, 0], [0.2, 1, 0], [0, 0, 1]]\n",
     (8, 29), "control.shaping.kinetic[1][0]",
     ("K must be symmetric", "kinetic[0][1] = 0.1 and kinetic[1][0] = 0.2", "kinetic[1][0]: 0.1 as well")),
    ("quadratic-not-symmetric", FINS + "control:\n  shaping:\n    potential:\n      quadratic: "
     "[[1, 0, 0], [0, 1, 0.3], [0, 0, 1]]\n", (9, 47), "control.shaping.potential.quadratic[2][1]",
     ("W_q must be symmetric", "quadratic[1][2] = 0.3 and quadratic[2][1] = 0")),
    ("quadratic-wrong-shape", FINS + "control:\n  shaping:\n    potential:\n      quadratic: 4\n", (9, 18),
     "control.shaping.potential.quadratic", ("must be 3 numbers or a 3x3 list", "(got 4)", "W_q", "N m")),
    ("linear-two-numbers", FINS + "control:\n  shaping:\n    potential:\n      linear: [0, 1]\n", (9, 15),
     "control.shaping.potential.linear", ("exactly 3 numbers", "(got a list of 2 items)", "N m")),
    ("kinetic-nan", FINS + "control:\n  shaping:\n    kinetic: [0, .nan, 1]\n", (8, 18), "control.shaping.kinetic[1]",
     ("must be finite", "(got .nan)", "1/kg")),
    ("kinetic-inf", FINS + "control:\n  shaping:\n    kinetic: [0, .inf, 1]\n", (8, 18), "control.shaping.kinetic[1]",
     ("must be finite",)),
    ("kinetic-boolean", FINS + "control:\n  shaping:\n    kinetic: [0, yes, 1]\n", (8, 18), "control.shaping.kinetic[1]",
     ("not a boolean",)),
    ("linear-text", FINS + "control:\n  shaping:\n    potential:\n      linear: [0, 0, deep]\n", (9, 22),
     "control.shaping.potential.linear[2]", ("must be a number", "(got 'deep')")),
    ("fin-and-torque", FINS + "control:\n  actuators:\n    - {name: r, fin: rudder, torque: [0, 0, 1]}\n", (8, 30),
     "control.actuators[0].torque", ("has both fin and torque", "exactly one of fin: FIN")),
    ("neither", FINS + "control:\n  actuators:\n    - {name: r, limit: 3}\n", (8, 7), "control.actuators[0]",
     ("has neither fin nor torque", "torque: [a1, a2, a3]")),
    ("unknown-fin", FINS + "control:\n  actuators:\n    - {name: r, fin: rudr}\n", (8, 22), "control.actuators[0].fin",
     ("no hydrodynamics fin has this name", "(got 'rudr')", "did you mean 'rudder'?", "rudder, elevator")),
    ("fin-without-hydrodynamics", BARE + "control:\n  actuators:\n    - {name: r, fin: rudder}\n", (4, 22),
     "control.actuators[0].fin", ("fin actuators need the hydrodynamics key's fins", "no 'hydrodynamics' key")),
    ("fin-without-fins", BARE + "hydrodynamics: {derivatives: {N_r: -1}}\ncontrol:\n  actuators:\n"
     "    - {name: r, fin: rudder}\n", (5, 22), "control.actuators[0].fin", ("the hydrodynamics key has no fins",)),
    ("fin-twice", FINS + "control:\n  actuators:\n    - {name: a, fin: rudder}\n    - {name: b, fin: rudder}\n", (9, 22),
     "control.actuators[1].fin", ("already the actuator at control.actuators[0]",)),
    ("zero-torque-axis", FINS + "control:\n  actuators:\n    - {name: r, torque: [0, 0, 0]}\n", (8, 25),
     "control.actuators[0].torque", ("zero torque axis", "(got [0, 0, 0])", "non-zero axis")),
    ("fin-limit-zero", FINS + "control:\n  actuators:\n    - {name: r, fin: rudder, limit: 0}\n", (8, 37),
     "control.actuators[0].limit", ("must be > 0", "(got 0)", "degrees")),
    ("torque-limit-negative", FINS + "control:\n  actuators:\n    - {name: r, torque: [0, 0, 1], limit: -2}\n", (8, 43),
     "control.actuators[0].limit", ("must be > 0", "(got -2)", "N m")),
    ("fin-limit-beyond-90", FINS + "control:\n  actuators:\n    - {name: r, fin: rudder, limit: 120}\n", (8, 37),
     "control.actuators[0].limit", ("beyond 90 degrees", "(got 120)")),
    ("duplicate-actuator", FINS + "control:\n  actuators:\n    - {name: r, fin: rudder}\n    - {name: r, torque: [0, 0, 1]}\n",
     (9, 14), "control.actuators[1].name", ("duplicate actuator name", "control.actuators[0]")),
    ("actuator-key", FINS + "control:\n  actuators:\n    - {name: a, fin: rudder, limt: 3}\n", (8, 30),
     "control.actuators[0].limt", ("unknown key", "did you mean 'limit'?")),
    ("gains-unknown-actuator", FINS + "control:\n" + ACTS + "  gains:\n    ruder: {psi: 1}\n", (11, 5),
     "control.gains.ruder", ("no actuator has this name", "did you mean 'rudder'?", "rudder, rotor")),
    ("gains-without-actuators", FINS + "control:\n  gains:\n    rudder: {psi: 1}\n", (8, 5), "control.gains.rudder",
     ("the control key has no actuators",)),
    ("unknown-signal", FINS + "control:\n" + ACTS + "  gains:\n    rudder: {yaw: 1}\n", (11, 14),
     "control.gains.rudder.yaw", ("unknown signal", "(got 'yaw')", SIGNALS)),
    ("near-miss-signal", FINS + "control:\n" + ACTS + "  gains:\n    rudder: {int_ps: 1}\n", (11, 14),
     "control.gains.rudder.int_ps", ("unknown signal", "did you mean 'int_psi'?")),
    ("gain-text", FINS + "control:\n" + ACTS + "  gains:\n    rudder: {psi: high}\n", (11, 19),
     "control.gains.rudder.psi", ("must be a number", "(got 'high')", "rad/rad")),
    ("gain-boolean", FINS + "control:\n" + ACTS + "  gains:\n    rudder: {psi: true}\n", (11, 19),
     "control.gains.rudder.psi", ("not a boolean",)),
    ("gain-nan", FINS + "control:\n" + ACTS + "  gains:\n    rotor: {r: .nan}\n", (11, 16), "control.gains.rotor.r",
     ("must be finite", "N m/(rad/s)")),
    ("gains-not-a-mapping", FINS + "control:\n" + ACTS + "  gains:\n    rudder: 0.8\n", (11, 13), "control.gains.rudder",
     ("must be a mapping of signals to gains",)),
    ("deflection-slope-negative", BARE + "hydrodynamics:\n  fins:\n    - {name: rudder, plane: vertical, area: 0.0133, "
     "x: -0.6827, lift_slope: 3.12, deflection_slope: -1}\n", (4, 101), "hydrodynamics.fins[0].deflection_slope",
     ("must be >= 0", "(got -1)")),
    # motions the controller cannot hold
    ("shaping-torque-oblique", BARE + "cg_offset: 0.01\ncontrol:\n  shaping:\n    kinetic: [0, 0.01, 0.03]\nequilibria:\n"
     "  - {name: glide, family: oblique, plane: b1b3, speed: 0.3, angle_deg: 0.5}\n", (5, 14), "control.shaping.kinetic",
     ("shaping torque", "does not vanish at equilibrium 'glide'", "(got T = (0, -0.04531, 0) N m)",
      "must be an eigenvector of K")),
    ("shaping-torque-coupling", BARE + "control:\n  shaping:\n    kinetic: [[0, 0.01, 0], [0.01, 0, 0], [0, 0, 0]]\n"
     "equilibria:\n  - {name: cruise, axis: b1, speed: 1}\n", (4, 14), "control.shaping.kinetic",
     ("'cruise'", "P_e = (31.84, 0, 0) kg m/s must be an eigenvector of K", "K P_e = (0, 0.3184, 0) m/s")),
    ("shaping-torque-potential", BARE + "cg_offset: 0.01\ncontrol:\n  shaping:\n    potential:\n      linear: [0.5, 0, -1]\n"
     "equilibria:\n  - {name: cruise, axis: b1, speed: 1}\n", (6, 7), "control.shaping.potential",
     ("(got T = (0, 0.5, 0) N m)", "w + W_q Gamma_e = (0.5, 0, -1) N m must be parallel to Gamma_e = (0, 0, 1)")),
    ("heading-undefined", BARE + ROTOR + "{psi: 1}\nequilibria:\n  - {name: dive, family: state, omega: [0, 0, 0], "
     "velocity: [1, 0, 0], gravity_direction: [1, 0, 0]}\n", (6, 13), "control.gains.rotor.psi",
     ("'dive', where b1 points along gravity", "heading psi", "(got Gamma_e = (1, 0, 0))", "body rates p, q, r")),
    ("roll-undefined", BARE + ROTOR + "{int_phi: 1}\nequilibria:\n  - {name: dive, family: state, omega: [0, 0, 0], "
     "velocity: [1, 0, 0], gravity_direction: [-1, 0, 0]}\n", (6, 13), "control.gains.rotor.int_phi",
     ("a gain on int_phi", "b1 points along gravity")),
    ("heading-turns", BARE + ROTOR + "{int_psi: 1}\nequilibria:\n  - {name: spin, axis: b3, speed: 0.5, spin: 1}\n",
     (6, 13), "control.gains.rotor.int_psi",
     ("'spin', whose heading turns", "(got psi_dot = 1 rad/s)", "no equilibrium", "yaw rate r")),
    ("depth-changes", BARE + ROTOR + "{z: 1}\nequilibria:\n  - {name: rise, axis: b3, speed: -0.5}\n", (6, 13),
     "control.gains.rotor.z", ("'rise', whose depth changes", "(got z_dot = -0.5 m/s)", "no z or int_z gain")),
    ("depth-changes-default-set", BARE + ROTOR + "{int_z: 1}\n", (6, 13), "control.gains.rotor.int_z",
     ("'heave'", "(got z_dot = 1 m/s)", "in the default set of motions")),
    # issue 27: gains and shaping entries within 1e6 in the vehicle's own units (as coefficients)
    ("gain-beyond-range", FINS + "control:\n" + ACTS + "  gains:\n    rudder: {psi: 1e300}\n", (11, 19),
     "control.gains.rudder.psi", ("outside the range where the model is meaningful", "(got 1e300)",
                                  "|value| <= 1e+06 rad/rad")),
    ("gain-beyond-range-negative", FINS + "control:\n" + ACTS + "  gains:\n    rudder: {psi: -1e20}\n", (11, 19),
     "control.gains.rudder.psi", ("(got -1e20)", "|value| <= 1e+06 rad/rad")),
    ("torque-gain-beyond-range", BARE + "control:\n  actuators:\n    - {name: rotor, torque: [0, 0, 1000]}\n"
     "  gains:\n    rotor: {r: 1e6}\n", (6, 16), "control.gains.rotor.r", ("(got 1e6)", "|value| <= 6.95e+04 N m/(rad/s)")),
    ("kinetic-beyond-range", FINS + "control:\n  shaping:\n    kinetic: [0, 1e10, 0]\n", (8, 18),
     "control.shaping.kinetic[1]", ("(got 1e10)", "1/kg")),
    ("linear-beyond-range", FINS + "control:\n  shaping:\n    potential:\n      linear: [0, 0, -1e15]\n", (9, 22),
     "control.shaping.potential.linear[2]", ("(got -1e15)", "|value| <= 2.43e+08 N m")),
    # issue 27: at l = 0, a horizontal spin turns Gamma (Gamma_dot = Gamma x Omega); a law or a
    # potential that reads Gamma has no steady value there, as gravity has none at l != 0
    ("attitude-turns-roll-gain", ROLL_PITCH_AT_L0 + "equilibria:\n  - {name: spin, family: axial, axis: b1, speed: 0.5, "
     "spin: 0.62}\n", (13, 61), "equilibria[0].spin",
     ("spin about horizontal axis b1 with control.gains.roll.phi", "not a relative equilibrium of the closed loop",
      "Gamma_dot = Gamma x Omega", "(got 0.62 rad/s)", "feed back p, q, r")),
    ("attitude-turns-shaping", BARE + "control:\n  shaping:\n    potential: {linear: [0, 0, -2]}\nequilibria:\n"
     "  - {name: spin, axis: b1, speed: 0.5, spin: 1}\n", (6, 46), "equilibria[0].spin",
     ("with control.shaping.potential", "not a relative equilibrium of the closed loop")),
    ("attitude-turns-state", ROLL_PITCH_AT_L0 + "equilibria:\n  - {name: spin, family: state, omega: [0.62, 0, 0], "
     "velocity: [0.5, 0, 0]}\n", (10, 12), "control.gains.roll.phi",
     ("equilibrium 'spin' with control.gains.roll.phi", "(got Gamma_dot = (0, 0.62, 0) rad/s)",
      "Omega is parallel to Gamma")),
]


@pytest.mark.parametrize("case_id, text, position, key, needles", CASES, ids=[c[0] for c in CASES])
def test_bad_control_is_refused_at_its_key(case_id: str, text: str, position: tuple[int, int], key: str,
                                           needles: tuple[str, ...]) -> None:
    with pytest.raises(ConfigError) as info:
        parse_config(text, "v.yaml")
    err = info.value
    assert (err.key_path, (err.line, err.column)) == (key, position), str(err)
    assert "; expected " in err.message or "? expected " in err.message, err.message
    for needle in needles:
        assert needle in err.message, (needle, err.message)


@pytest.mark.parametrize("case_id", ["unknown-fin", "kinetic-not-symmetric", "unknown-signal", "heading-undefined",
                                     "gain-text", "depth-changes", "attitude-turns-roll-gain"])
def test_refusals_through_the_cli(tmp_path: Path, case_id: str) -> None:
    _, text, (line, column), key, needles = next(c for c in CASES if c[0] == case_id)
    path = tmp_path / "vehicle.yaml"
    path.write_text(text, encoding="utf-8")
    assert_refused(invoke("validate", str(path)), f"{path}:{line}:{column}", key, needles)


VALID = FINS.replace("lift_slope: 3.12}\n    - {name: elevator", "lift_slope: 3.12, deflection_slope: 2.9}\n"
                     "    - {name: elevator", 1) + """control:
  shaping:
    kinetic: [0, 0.02, 0.02]
    potential:
      linear: [0, 0, -1.5]
      quadratic: [[1, 0.5, 0], [0.5, 2, 0], [0, 0, 3]]
  actuators:
    - {name: rudder, fin: rudder, limit: 30}
    - {name: stern, fin: elevator}
    - {name: rotor, torque: [0, 0, 1], limit: 2}
  gains:
    rudder: {psi: 0.8, r: 4, int_psi: 0.04}
    stern: {theta: 5, q: 2}
equilibria:
  - {name: cruise, axis: b1, speed: 1}
"""


def test_a_valid_control_builds_the_model() -> None:
    cfg = parse_config(VALID)
    assert cfg.vehicle.hydrodynamics.fins[0].deflection_slope == 2.9
    assert cfg.vehicle.hydrodynamics.fins[1].deflection_slope is None
    control = cfg.vehicle.control
    np.testing.assert_array_equal(control.shaping.kinetic, np.diag([0.0, 0.02, 0.02]))
    np.testing.assert_array_equal(control.shaping.linear, [0.0, 0.0, -1.5])
    np.testing.assert_array_equal(control.shaping.quadratic, [[1, 0.5, 0], [0.5, 2, 0], [0, 0, 3]])
    assert control.actuators == (Actuator("rudder", fin=0, limit=math.radians(30)), Actuator("stern", fin=1),
                                 Actuator("rotor", torque=(0.0, 0.0, 1.0), limit=2.0))
    assert control.gains == (Gain(0, "psi", 0.8), Gain(0, "r", 4.0), Gain(0, "int_psi", 0.04),
                             Gain(1, "theta", 5.0), Gain(1, "q", 2.0))
    assert control.extra_states == ("psi", "int_psi")


def test_empty_control_is_a_controller_with_nothing_in_it() -> None:
    assert parse_config(BARE).vehicle.control is None
    assert parse_config(BARE + "control: {}\n").vehicle.control == Control()
    assert parse_config(BARE + "control: {shaping: {}}\n").vehicle.control == Control(shaping=Shaping())


def test_validate_prints_the_controller(tmp_path: Path) -> None:
    path = tmp_path / "vehicle.yaml"
    path.write_text(VALID, encoding="utf-8")
    res = invoke("validate", str(path))
    assert res.exit_code == 0, res.stderr
    lines = res.stdout.splitlines()
    assert len(lines) == 3 and "deflection slope 2.9/rad" in lines[1]
    assert lines[2] == (f"{path}: control: shaping K = diag(0, 0.02, 0.02) 1/kg, w = (0, 0, -1.5) N m, "
                        "W_q = [[1, 0.5, 0], [0.5, 2, 0], [0, 0, 3]] N m; actuators rudder (fin rudder, limit 30 deg), "
                        "stern (fin elevator), rotor (torque (0, 0, 1) N m per unit command, limit 2 N m); "
                        "gains rudder: psi 0.8, r 4, int_psi 0.04; stern: theta 5, q 2")


def test_the_document_reads_back_to_the_same_controller() -> None:
    """What a netCDF sweep stores as its config parses back to the same Control and fins."""
    from vehstab.output.netcdf import config_yaml

    cfg = parse_config(VALID)
    again = parse_config(config_yaml(build_grid(cfg, ["speed=0.5,1"], "cruise")))
    assert again.vehicle.control == cfg.vehicle.control
    assert again.vehicle.hydrodynamics == cfg.vehicle.hydrodynamics
    assert "limit 30 deg" in describe_control(again.vehicle.control, again.vehicle.hydrodynamics)
    assert control_document(Control(), None) == {}


def test_sweep_parameters_set_the_right_entries() -> None:
    cfg = parse_config(VALID)
    specs = ["control.shaping.kinetic.1=0:0.03:3", "control.shaping.potential.linear.2=-2,-1",
             "control.shaping.potential.quadratic.0=0,4", "control.gains.rudder.psi=0.5,1",
             "control.gains.rotor.p=1,2", "hydrodynamics.fins.0.deflection_slope=1,2"]
    grid = build_grid(cfg, specs, "cruise")
    vehicle, _ = grid.batch(0, grid.size)
    assert vehicle.batch_shape() == (96,)
    shaping, control = vehicle.control.shaping, vehicle.control
    k = np.asarray(shaping.kinetic).reshape(3, 2, 2, 2, 2, 2, 3, 3)
    np.testing.assert_array_equal(k[:, 0, 0, 0, 0, 0, 1, 1], [0.0, 0.015, 0.03])
    np.testing.assert_array_equal(k[..., 2, 2], 0.02)                        # the rest of K is kept
    np.testing.assert_array_equal(k[..., 0, 1], 0.0)
    linear = np.asarray(shaping.linear).reshape(3, 2, -1, 3)
    np.testing.assert_array_equal(linear[0, :, 0, 2], [-2, -1])
    np.testing.assert_array_equal(linear[..., :2], 0.0)
    quad = np.asarray(shaping.quadratic).reshape(3, 2, 2, -1, 3, 3)
    np.testing.assert_array_equal(quad[0, 0, :, 0, 0, 0], [0, 4])
    np.testing.assert_array_equal(quad[..., 0, 1], 0.5)                      # off-diagonal kept
    gains = {(g.actuator, g.signal): g.value for g in control.gains}
    assert np.shape(gains[(0, "psi")]) == (96,) and gains[(0, "r")] == 4.0
    assert np.shape(gains[(2, "p")]) == (96,)                                # not in the config: added
    assert set(np.unique(gains[(2, "p")])) == {1.0, 2.0}
    assert np.shape(vehicle.hydrodynamics.fins[0].deflection_slope) == (96,)
    units = [axis.parameter.unit for axis in grid.axes]
    assert units == ["1/kg", "N m", "N m", "rad/rad", "N m/(rad/s)", "1/rad"]
    assert lookup_parameter("control.gains.rotor.p").value_in(cfg.vehicle, None) == 0.0
    assert lookup_parameter("hydrodynamics.fins.1.deflection_slope").value_in(cfg.vehicle, None) == 3.12


def test_sweep_parameters_need_the_keys() -> None:
    plain = parse_config(FINS)
    motion = plain.motions[0]
    assert not any(n.startswith("control.") or n.endswith("deflection_slope")
                   for n in available_parameters(plain, motion))
    needs = {name: lookup_parameter(name).needs(plain, motion) for name in
             ("control.shaping.kinetic.0", "control.gains.rudder.psi", "hydrodynamics.fins.0.deflection_slope")}
    assert all("the config has no 'control' key" in needs[n] for n in list(needs)[:2])
    assert "fin 0 (rudder) is not an actuator" in needs["hydrodynamics.fins.0.deflection_slope"]
    cfg = parse_config(VALID)
    for spec, needle in [("control.gains.rudr.psi=0,1", "no actuator named 'rudr' (its actuators: rudder, stern, rotor)"),
                         ("control.gains.rudder.yaw=0,1", "'yaw' is not a signal"),
                         ("control.shaping.kinetic.3=0,1", "N is 0, 1 or 2")]:
        with pytest.raises(ConfigError, match=re.escape(needle)):
            build_grid(cfg, [spec], "cruise")


def test_a_grid_the_controller_cannot_hold_is_refused() -> None:
    cfg = parse_config(BARE + "control:\n  actuators:\n    - {name: rotor, torque: [0, 0, 1]}\n"
                       "equilibria:\n  - {name: rise, axis: b3, speed: 0.5}\n")
    build_grid(cfg, ["control.gains.rotor.r=0,1"])
    # (spin 1, psi 0) is no problem: a zero gain is no gain (issue 27); (spin 1, psi 1) is
    with pytest.raises(ConfigError, match=r"spin = 1, control.gains.rotor.psi = 1\).*heading turns"):
        build_grid(cfg, ["spin=0,1", "control.gains.rotor.psi=0,1"])
    with pytest.raises(ConfigError, match=r"depth changes"):
        build_grid(cfg, ["control.gains.rotor.int_z=0,1"])


def test_default_search_intervals() -> None:
    """A configured gain or shaping entry: 0..10x; a shaping entry at 0: the vehicle's scale
    (1/min m_i for K, which holds the REMUS cruise's 1/m1 - 1/m2; m g a_min for w and W_q)."""
    cfg = parse_config(VALID)
    v = cfg.vehicle
    assert default_interval("control.gains.rudder.psi", 0.8, v.semiaxes, v) == (0.0, 8.0)
    assert default_interval("control.shaping.potential.linear.2", -1.5, v.semiaxes, v) == (-15.0, 0.0)
    mp = mass_properties(v)
    lo, hi = default_interval("control.shaping.kinetic.0", 0.0, v.semiaxes, v)
    assert lo == 0.0 and hi == pytest.approx(1 / float(np.min(mp.mass_diag)))
    assert lo < 1 / mp.mass_diag[0] - 1 / mp.mass_diag[1] < hi
    moment = float(mp.mass) * 9.81 * 0.095
    assert default_interval("control.shaping.potential.linear.0", 0.0, v.semiaxes, v) == pytest.approx((-moment, moment))
    with pytest.raises(ConfigError, match="--within LO:HI"):
        default_interval("control.gains.rotor.p", 0.0, v.semiaxes, v)


def test_a_turning_attitude_is_refused_only_where_gamma_is_read() -> None:
    """Issue 27: Gamma_dot = Gamma x Omega != 0 is no equilibrium of a loop that reads Gamma,
    at l = 0 as at l != 0 (the API and a grid refuse it too); a spin about Gamma (b3), or a
    law on the body rates alone, keeps the motion an equilibrium and is analysed."""
    from vehstab.errors import ModelError
    from vehstab.physics.control import Control
    from vehstab.physics.equilibria import AxialMotion
    from vehstab.pipeline.analysis import classify

    spin_b3 = parse_config(ROLL_PITCH_AT_L0 + "equilibria:\n  - {name: s, axis: b3, speed: 0.5, spin: 0.62}\n")
    assert classify(spin_b3.vehicle, spin_b3.motions[0]).layers["closed_loop"].verdict[0] >= 0
    rates = ROLL_PITCH_AT_L0.replace("phi: 143, ", "").replace("theta: 50, ", "")
    spin_b1 = parse_config(rates + "equilibria:\n  - {name: s, axis: b1, speed: 0.5, spin: 0.62}\n")
    assert spin_b1.vehicle.control.attitude_readers == ()
    assert classify(spin_b1.vehicle, spin_b1.motions[0]).layers["closed_loop"].verdict[0] >= 0
    vehicle = spin_b3.vehicle
    with pytest.raises(ModelError, match=r"control.gains.roll.phi .*Gamma_dot = Gamma x Omega"):
        classify(vehicle, AxialMotion("s", 0, 0.5, 0.62))
    with pytest.raises(ConfigError, match=r"spin = 1\b.*control.gains.roll.phi.*closed loop"):
        build_grid(parse_config(ROLL_PITCH_AT_L0 + "equilibria:\n  - {name: s, axis: b1, speed: 0.5}\n"),
                   ["spin=0,1"])
    # A cruise at l != 0: Omega recovered from the momenta is round-off (1e-17 rad/s), no turning.
    autopilot = parse_config((Path(__file__).parents[1] / "configs" / "remus100_autopilot.yaml").read_text())
    assert autopilot.vehicle.control.attitude_readers and len(autopilot.motions) == 3
    zero = Control(vehicle.control.shaping, vehicle.control.actuators,
                   tuple(Gain(g.actuator, g.signal, 0.0 if g.signal in ("phi", "theta") else g.value)
                         for g in vehicle.control.gains))
    assert zero.attitude_readers == ()                     # a zero gain reads nothing


AUTOPILOT = (Path(__file__).parents[1] / "configs" / "remus100_autopilot.yaml").read_text()


def _autopilot(tmp_path: Path, psi: str) -> str:
    path = tmp_path / "ap.yaml"
    path.write_text(AUTOPILOT.replace("rudder: {psi: 0.8,", f"rudder: {{psi: {psi},"), encoding="utf-8")
    return str(path)


def test_an_absurd_gain_is_refused_and_the_bound_is_analysable(tmp_path: Path) -> None:
    """Issue 27: psi = 1e300 gave a null closed-loop verdict with exit 0, psi = -1e20 (growth
    1.4e10 1/s) 'inconclusive'; both are now refused at the key (exit 2), and at the bound,
    psi = -1e6 rad/rad, positive feedback is found unstable (--fail-on unstable exits 1)."""
    import json

    for psi in ("1e300", "-1e20"):
        assert_refused(invoke("analyze", _autopilot(tmp_path, psi)), None, "control.gains.rudder.psi",
                       (f"(got {psi})", "|value| <= 1e+06 rad/rad"))
    res = invoke("analyze", _autopilot(tmp_path, "-1e6"), "-e", "cruise-1.0", "-f", "json", "--fail-on", "unstable")
    assert res.exit_code == 1, res.output
    loop = json.loads(res.stdout)["results"][0]["closed_loop"]
    assert loop["verdict"] == "unstable" and loop["growth_rate"] > 1e3


def test_a_failed_closed_loop_exits_3_and_does_not_blame_the_ideal_layer(tmp_path: Path, monkeypatch) -> None:
    """Issue 27: a closed-loop computation that fails (here psi = 1e300 with the bound lifted)
    exits 3 with a message naming the layer and the point, not 0 with a note blaming the
    ideal layer; the output keeps the other verdicts and a null growth rate."""
    import json

    import vehstab.config.magnitudes as magnitudes

    monkeypatch.setattr(magnitudes, "COEFFICIENT_RANGE", math.inf)
    res = invoke("analyze", _autopilot(tmp_path, "1e300"), "-e", "cruise-1.0", "-f", "json")
    assert res.exit_code == 3, res.output
    assert "the closed-loop layer failed at 'cruise-1.0'" in res.stderr and "--debug" in res.stderr
    (row,) = json.loads(res.stdout)["results"]
    assert row["verdict"] == "unstable" and row["dissipative"]["verdict"] == "unstable"
    assert row["closed_loop"]["verdict"] is None and row["closed_loop"]["growth_rate"] is None
    assert "ideal-fluid layer did not fail" in row["closed_loop"]["notes"][0]
