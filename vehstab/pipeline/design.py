"""LQR design of an autopilot at one steady motion (``vehstab design``; docs/autopilot.md,
"Designing the gains").

A pipeline over the linear model ``linearize --open-loop`` exports (``pipeline.linearize``):
it builds the plant whose states are the signals the law can feed back (u v w p q r, phi
theta in 9-D, psi and z where weighted or integrated, one integrator per ``integrals``
entry), weighs it by Bryson's rule (``pipeline.lqr``), solves, and hands the gains back as a
``Control``: gain[ACTUATOR][SIGNAL] = K[ACTUATOR, SIGNAL], so that command = -sum gain
(signal - steady value), in SI units (rad for an angle).  It owns no verdict: the
closed-loop layer judges the design, servos included (``judge``).

The plant is on the tangent space of |Gamma| = 1, as exported: the Casimir's trivial zero
eigenvalue is not a state, and Q is positive semidefinite on that space.  A servo is a state
the config's law cannot feed back (the law reads signals, not a fin's deflection), so the
design is made on the plant without servos, and the judgement puts them back in the loop:
there Kalman's margins are no longer guaranteed, and the computed ones are reported.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ModelError
from vehstab.physics.control import (CARRIED, INTEGRAL_PREFIX, SIGNALS, STATE_SIGNALS, Control, Gain, is_signal,
                                     signal_unit)
from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.vehicle import Vehicle
from vehstab.pipeline.linearize import LinearSystem, linear_system
from vehstab.pipeline.lqr import Obstruction, bryson, obstructions, regulator

Array = NDArray[np.float64]
# A gain whose share of a command, |K_ij| s_j / u_max_i (s_j the state's size, u_max_i the
# actuator's largest command), is below this times the largest share is round-off of a
# decoupled loop (the stern plane on yaw), and is left out of the config.
ZERO_GAIN_RTOL = 1e-9
GAIN_DIGITS = 10              # significant digits written: identical on every BLAS kernel


@dataclass(frozen=True)
class DesignRequest:
    """What to design for: ``weights`` signal -> largest acceptable deviation (SI: m/s, rad/s,
    rad, m, unit s for an integral), ``efforts`` actuator -> largest command (rad, or the
    torque actuator's unit; an actuator not given uses its ``limit``), ``integrals`` the
    signals whose integral is a state (``int_X``)."""

    weights: dict[str, float] = field(default_factory=dict)
    efforts: dict[str, float] = field(default_factory=dict)
    integrals: tuple[str, ...] = ()


@dataclass
class Design:
    """One LQR design: the plant (``system``, open loop, no servos), Q, R, K, P, the LQR
    closed-loop eigenvalues (1/s), the config's ``control`` with its gains replaced, and
    ``gains`` {actuator: {signal: value}} as written (SI units)."""

    system: LinearSystem
    q: Array
    r: Array
    gain: Array
    riccati: Array
    closed_eigenvalues: NDArray[np.complex128]
    control: Control
    gains: dict[str, dict[str, float]]


def design_states(vehicle: Vehicle, request: DesignRequest) -> tuple[str, ...]:
    """The signals the design feeds back, in ``Control.signals`` order (module docstring)."""
    for signal in request.integrals:
        if signal not in SIGNALS:
            raise ModelError(f"--integral {signal}: not a signal to integrate; expected one of {', '.join(SIGNALS)}")
    bases = set(request.integrals) | {s[len(INTEGRAL_PREFIX):] if s.startswith(INTEGRAL_PREFIX) else s
                                      for s in request.weights}
    nine = float(np.max(np.abs(vehicle.cg_offset))) != 0 or bool(bases & {"phi", "theta", "psi", "z"})
    used = set(STATE_SIGNALS[:6]) | (set(STATE_SIGNALS[6:]) if nine else set())
    used |= {c for c in CARRIED if c in bases}
    used |= {INTEGRAL_PREFIX + s for s in request.integrals}
    return tuple(s for base in SIGNALS for s in (base, INTEGRAL_PREFIX + base) if s in used)


def _check_request(control: Control, states: tuple[str, ...], request: DesignRequest) -> None:
    names = [a.name for a in control.actuators]
    for signal, most in request.weights.items():
        if not is_signal(signal) or signal not in states:
            hint = (f" (add --integral {signal[len(INTEGRAL_PREFIX):]})" if signal.startswith(INTEGRAL_PREFIX)
                    and is_signal(signal) else "")
            raise ModelError(f"--weight {signal}: not a state of the design model{hint}; expected one of its "
                             f"states, {', '.join(states)}")
        _positive(f"--weight {signal}", most, signal_unit(signal))
    for actuator, most in request.efforts.items():
        if actuator not in names:
            raise ModelError(f"--effort {actuator}: no actuator has this name; expected one of "
                             f"{', '.join(names) or '(the config has no actuators)'}")
        _positive(f"--effort {actuator}", most, "rad" if control.actuators[names.index(actuator)].fin is not None
                  else "unit")
    for act in control.actuators:
        if act.name not in request.efforts and act.limit is None:
            raise ModelError(f"--effort {act.name}: actuator {act.name} has no limit to take as its largest "
                             f"command; expected --effort {act.name}=MAX")


def _positive(option: str, value: float, unit: str) -> None:
    if not np.isfinite(value) or value <= 0:
        raise ModelError(f"{option}: the largest acceptable value must be > 0 and finite (got {value:g} {unit}); "
                         "expected a positive number")


def _placeholder(control: Control, states: tuple[str, ...]) -> Control:
    """The config's actuators without servos, each with a unit gain on every design state:
    the control whose open-loop model has exactly those states (the gains leave A and B as
    they are; only their pattern matters)."""
    actuators = tuple(dataclasses.replace(a, servo=None) for a in control.actuators)
    gains = tuple(Gain(j, s, 1.0) for j in range(len(actuators)) for s in states)
    return Control(shaping=control.shaping, actuators=actuators, gains=gains)


def state_scales(vehicle: Vehicle, speed: float, states: list[str], units: dict[str, str]) -> Array:
    """A size for each state: U for a velocity, U/a for a rate, 1 rad for an angle, a for a
    depth, times a/U for an integral (U the motion's speed, or sqrt(g a) at rest; a the
    length scale)."""
    a = float(mass_properties(vehicle).length_scale)
    u = speed if speed > 0 else float(np.sqrt(float(vehicle.gravity) * a))
    base = {"m/s": u, "rad/s": u / a, "rad": 1.0, "m": a}
    out = []
    for name in states:
        unit = units[name]
        out.append(base[unit[:-2]] * a / u if unit.endswith(" s") else base[unit])
    return np.array(out)


def describe(obstruction: Obstruction, states: list[str], actuators: list[str]) -> str:
    """A refusal in words: the mode's eigenvalue, the states it lives in, and why."""
    lam = obstruction.eigenvalue
    kind = "unstable" if lam.real > 0 else "undamped"
    value = f"{lam.real:+.4g} 1/s" if lam.imag == 0 else f"{lam.real:+.4g} ± {abs(lam.imag):.4g}j 1/s"
    shape = obstruction.direction
    top = [states[i] for i in np.argsort(-shape, kind="stable")[:3] if shape[i] >= 0.1 * shape.max()]
    if obstruction.kind == "unreachable":
        return (f"the {kind} mode at {value} (mostly {', '.join(top)}) is reached by no actuator "
                f"({', '.join(actuators)}), so no gain stabilises it; expected a config with an actuator that moves it")
    return (f"the {kind} mode at {value} (mostly {', '.join(top)}) is seen by no weight: LQR would leave it "
            f"as it is; expected a --weight on one of {', '.join(top)}")


def design(vehicle: Vehicle, motion: object, request: DesignRequest) -> Design:
    """The LQR design at one steady motion (module docstring).

    Raises
    ------
    ModelError
        No actuators; a weight on a signal that is not a state of the model, an effort for an
        actuator the config does not have, a MAX <= 0; an unstable or undamped mode that no
        actuator reaches or no weight sees (named); the linearisation's own refusals.
    """
    control = vehicle.control
    if control is None or not control.actuators:
        raise ModelError("design needs actuators, and the config has none; expected control: actuators: [...]")
    states = design_states(vehicle, request)
    _check_request(control, states, request)
    plant = linear_system(dataclasses.replace(vehicle, control=_placeholder(control, states)), motion,
                          closed_loop=False)
    names = [a.name for a in control.actuators]
    q = bryson(np.array([request.weights.get(s, np.inf) for s in plant.states]))
    r = bryson(np.array([request.efforts.get(a.name, a.limit) for a in control.actuators], float))
    speed = float(np.linalg.norm(plant.steady_state[0:3]))
    scales = state_scales(vehicle, speed, plant.states, plant.units)
    problems = obstructions(plant.a, plant.b, q, scales)
    if problems:
        raise ModelError(f"{motion.name}: cannot design: {describe(problems[0], plant.states, names)}")
    try:
        lqr = regulator(plant.a, plant.b, q, r)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ModelError(f"{motion.name}: the Riccati equation has no stabilising solution ({exc}); expected "
                         "other weights") from None
    gains = written_gains(lqr.gain, plant.states, names, scales, 1.0 / np.sqrt(np.diag(r)))
    table = tuple(Gain(names.index(act), signal, value) for act, row in gains.items() for signal, value in row.items())
    return Design(plant, q, r, lqr.gain, lqr.riccati, lqr.closed_eigenvalues,
                  dataclasses.replace(control, gains=table, schedule=None), gains)


def written_gains(k: Array, states: list[str], actuators: list[str], scales: Array,
                  efforts: Array) -> dict[str, dict[str, float]]:
    """K as {actuator: {signal: gain}} without the round-off entries and without empty rows,
    each to ``GAIN_DIGITS`` significant digits.  An entry is round-off where its share of a
    command, |K_ij| s_j / u_max_i (s_j the state's size, u_max_i the actuator's largest
    command), is below ``ZERO_GAIN_RTOL`` of the largest share: a loop decoupled by symmetry
    (the stern plane on yaw), or an actuator the weights do not need."""
    share = np.abs(k) * scales[None, :] / np.asarray(efforts, float)[:, None]
    top = share.max() if share.size else 0.0
    out: dict[str, dict[str, float]] = {}
    for i, actuator in enumerate(actuators):
        row = {states[j]: float(f"{k[i, j]:.{GAIN_DIGITS}g}") for j in range(len(states))
               if top > 0 and share[i, j] > ZERO_GAIN_RTOL * top}
        if row:
            out[actuator] = row
    return out

def judged(vehicle: Vehicle, control: Control, motion: object) -> dict[str, Any]:
    """The closed-loop layer's verdict on ``control`` at ``motion`` (servos as the config has
    them): verdict, growth rate, eigenvalues, modes, margins and notes, as ``analyze``'s JSON."""
    from vehstab.pipeline.analysis import analyze

    block = analyze(dataclasses.replace(vehicle, control=control), [motion])[0].to_dict()["closed_loop"]
    return {key: block.get(key) for key in ("verdict", "growth_rate", "eigenvalues", "modes", "margins", "notes")}


def design_body(vehicle: Vehicle, motion: object, request: DesignRequest) -> tuple[Design, dict[str, Any]]:
    """The design at one motion and its JSON body (docs/json.md, "design")."""
    found = design(vehicle, motion, request)
    plant = found.system
    body = {"equilibrium": motion.name, "speed": float(np.linalg.norm(plant.steady_state[0:3])),
            "states": plant.states, "inputs": plant.inputs, "units": plant.units,
            "weights": dict(request.weights), "efforts": {a.name: float(request.efforts.get(a.name, a.limit))
                                                          for a in vehicle.control.actuators},
            "integrals": list(request.integrals), "Q": found.q.tolist(), "R": found.r.tolist(),
            "K": found.gain.tolist(), "lqr_eigenvalues": [[z.real, z.imag] for z in found.closed_eigenvalues],
            "gains": found.gains, "closed_loop": judged(vehicle, found.control, motion)}
    return found, body
