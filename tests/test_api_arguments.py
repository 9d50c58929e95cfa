"""The Python API's arguments (issue 27 section 3 item 12): every argument of the wrong
kind, shape or size is a ``ModelError`` that names it and says what is accepted
(``vehstab.pipeline.arguments``), never a raw TypeError, AttributeError,
UnboundLocalError or numpy error, and never a numpy warning."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import vehstab
from vehstab import AxialMotion, ModelError, StateMotion, Vehicle, analyze, classify, load_config

ROOT = Path(__file__).resolve().parent.parent
AUTOPILOT = ROOT / "configs" / "remus100_autopilot.yaml"


@pytest.fixture(scope="module")
def autopilot():
    return load_config(AUTOPILOT)


def _refused(call) -> str:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ModelError) as info:
            call()
    return str(info.value)


CASES = {
    # name: (call on the autopilot config, the message's start, a word of what is accepted)
    "empty speed": (lambda c: analyze(c.vehicle, [AxialMotion("s", "b1", speed=np.array([]))]),
                    "motions[0].speed: is an empty array", "at least one value"),
    "empty speed, classify": (lambda c: classify(c.vehicle, AxialMotion("s", "b1", speed=np.array([]))),
                              "motion.speed: is an empty array", "at least one value"),
    "shapes that do not broadcast": (
        lambda c: analyze(c.vehicle, [AxialMotion("s", "b1", speed=np.ones(3), spin=np.ones(2))]),
        "motions[0].spin: has a shape that does not broadcast with motions[0].speed's (got shape (2,) against (3,))",
        "broadcast"),
    "vehicle against motion": (
        lambda c: classify(Vehicle(semiaxes=(1, .5, .3), cg_offset=np.array([.01, .02])),
                           AxialMotion("s", "b1", speed=np.ones(3))),
        "motion.speed: has a shape that does not broadcast with vehicle.cg_offset's", "broadcast"),
    "state motion vectors": (
        lambda c: classify(c.vehicle, StateMotion("x", omega=np.zeros((2, 3)), velocity=np.ones((3, 3)))),
        "motion.velocity: has a shape that does not broadcast", "broadcast"),
    "motions None": (lambda c: analyze(c.vehicle, None), "motions: missing value", "a list of motions"),
    "one motion": (lambda c: analyze(c.vehicle, c.motions[0]),
                   "motions: must be a list of motions, not one motion (got an AxialMotion)", "[motion]"),
    "a motion's name": (lambda c: analyze(c.vehicle, "cruise-1.0"),
                        "motions: must be a list of motion objects, not a name (got 'cruise-1.0')",
                        "load_config(path).motions"),
    "a None motion": (lambda c: analyze(c.vehicle, [c.motions[0], None]), "motions[1]: missing value",
                      "AxialMotion"),
    "classify a name": (lambda c: classify(c.vehicle, "cruise-1.0"), "motion: must be a motion object, not a name",
                        "AxialMotion"),
    "a dict vehicle": (lambda c: analyze({"semiaxes": [1, .2, .2]}, c.motions), "vehicle: must be a Vehicle (got a "
                       "dict)", "load_config(path).vehicle"),
    "classify a dict vehicle": (lambda c: classify({}, c.motions[0]), "vehicle: must be a Vehicle", "Vehicle"),
    "empty tolerances": (lambda c: analyze(c.vehicle, c.motions, tolerances={}),
                         "tolerances: must be a Tolerances (got a dict)", "None for the defaults"),
    "dict tolerances": (lambda c: classify(c.vehicle, c.motions[0], tolerances={"growth_rtol": 1e-6}),
                        "tolerances: must be a Tolerances", "Tolerances("),
    "dissipative tolerances": (lambda c: classify(c.vehicle, c.motions[0], dissipative_tolerances={}),
                               "dissipative_tolerances: must be a DissipativeTolerances", "None for the defaults"),
    "steps as pairs": (lambda c: vehstab.simulate(c, "cruise-1.0", steps=[("psi", .1)]),
                       "steps: must be a mapping {signal: step} (got a list of 1 item)", "{'psi'"),
    "a boolean step": (lambda c: vehstab.simulate(c, "cruise-1.0", steps={"psi": True}),
                       "steps.psi: must be a number, not a boolean", "SI unit"),
    "a text step": (lambda c: vehstab.simulate(c, "cruise-1.0", steps={"psi": "10 parsecs"}),
                    "steps.psi: not an angle with its unit (got '10 parsecs')", "e.g. '10deg'"),
    "an overflowing step": (lambda c: vehstab.simulate(c, "cruise-1.0", steps={"psi": 1e300}),
                            "steps: the step of psi is too large (got 1e+300 rad", "at most 3.142 rad (180 deg)"),
    "a step round-off swamps": (lambda c: vehstab.simulate(c, "cruise-1.0", steps={"psi": 1e-300}),
                                "steps: the step of psi is too small to resolve", "at least 1.065e-08 rad"),
    "on_level_set as text": (lambda c: vehstab.simulate(c, "cruise-1.0", on_level_set="no"),
                             "on_level_set: must be True or False (got 'no')", "True or False"),
    "a boolean seed": (lambda c: vehstab.simulate(c, "cruise-1.0", seed=True), "seed: must be a whole number",
                       ">= 0"),
    "closed_loop as text": (lambda c: vehstab.linearize(c, "cruise-1.0", closed_loop="no"),
                            "closed_loop: must be True or False", "True or False"),
    "boolean samples": (lambda c: vehstab.find_thresholds(c, "speed", equilibrium="cruise-1.0", samples=True),
                        "samples: must be a whole number (got true)", "from 3 to 100,000"),
    "boolean rtol": (lambda c: vehstab.find_thresholds(c, "speed", equilibrium="cruise-1.0", rtol=True),
                     "rtol: must be a number, not a boolean", "(0, 0.01)"),
    "boolean interval": (lambda c: vehstab.find_thresholds(c, "speed", within=(False, True),
                                                           equilibrium="cruise-1.0"),
                         "within[0]: must be a number, not a boolean", "lo < hi"),
    "interval of three": (lambda c: vehstab.find_thresholds(c, "speed", within=(0, 1, 2), equilibrium="cruise-1.0"),
                          "within: must be a pair of numbers", "(lo, hi)"),
    "boolean axis": (lambda c: vehstab.sweep_grid(c, "cruise-1.0", speed=[0.5, True]),
                     "speed: must be a number, not a boolean", "in m/s"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_argument_is_a_model_error_naming_it(case: str, autopilot) -> None:
    call, start, accepted = CASES[case]
    message = _refused(lambda: call(autopilot))
    assert message.startswith(start), message
    assert "expected" in message and accepted in message, message


def test_good_arguments_still_pass(autopilot) -> None:
    """A tuple or a generator of motions is a list of them; a 1-element axis broadcasts."""
    assert len(analyze(autopilot.vehicle, tuple(autopilot.motions))) == 3
    assert len(analyze(autopilot.vehicle, (m for m in autopilot.motions))) == 3
    assert analyze(autopilot.vehicle, []) == []
    batch = classify(autopilot.vehicle, AxialMotion("s", "b1", speed=np.ones(3), spin=np.zeros(1)))
    assert batch.shape == (3,)
