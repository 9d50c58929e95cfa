"""Set-point steps of a closed-loop run: which signals can step and by how much, where the
linear loop settles, and the summary of each stepped signal's response
(``simulation.closed_loop``'s step run).

A step is bounded in the signal's unit (docs/simulate.md): an angle by its own range
(``STEP_ANGLE_LIMITS``), any other signal by ``STEP_MAX_SCALES`` of the closed-loop model's
scale of it (``signal_scale``); and from below by ``STEP_FLOOR_FACTOR`` x the integrator's
tolerance floor at the motion (``check_step_resolution``), under which round-off, not the
loop, would make the response.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, NamedTuple

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ConfigError
from vehstab.physics.control import INTEGRAL_PREFIX, SIGNAL_UNITS, SIGNALS, Control, signal_unit
from vehstab.physics.mass_properties import MassProperties
from vehstab.simulation.forced import forced_plan
from vehstab.simulation.settings import (EXCITED_RTOL, MAX_DURATION_FROUDE, MAX_PERTURBATION, RTOL,
                                         STEP_ANGLE_LIMITS, STEP_BAND, STEP_EFOLDS, STEP_FLOOR_FACTOR,
                                         STEP_MAX_SCALES, STEP_TAIL)
from vehstab.stability.closed_loop.model import LinearModel, extra_scales

Array = NDArray[np.float64]
ANGLES = ("phi", "theta", "psi")


def step_signals(control: Control | None) -> tuple[str, ...]:
    """The signals whose set-point can step: those the gains use, directly or integrated."""
    if control is None:
        return ()
    used = set(control.signals)
    return tuple(s for s in SIGNALS if s in used or INTEGRAL_PREFIX + s in used)


def check_steps(control: Control | None, steps: Mapping[str, float] | None,
                mp: MassProperties | None = None) -> dict[str, float]:
    """The steps as {signal: float}; ConfigError (key_path "step") for a step the controller
    cannot take: no controller, an unknown signal, an integrator's state, a signal no gain
    uses, or a value that is not finite and nonzero; with the vehicle's ``mp``, also a step
    beyond ``step_limit`` in the signal's unit."""
    if not steps:
        return {}
    if control is None:
        raise ConfigError("the vehicle has no controller (no control key), so there is no set-point to step",
                          key_path="step")
    usable = step_signals(control)
    accepted = (f"steps are accepted on {', '.join(usable)}" if usable else
                "the controller has no gains (energy shaping alone), so no set-point can step")
    out = {}
    for name, value in steps.items():
        if name.startswith(INTEGRAL_PREFIX):
            raise ConfigError(f"{name} is an integrator's state, not a set-point; step "
                              f"{name[len(INTEGRAL_PREFIX):]} instead ({accepted})", key_path="step")
        if name not in SIGNALS:
            raise ConfigError(f"unknown signal {name!r}; expected one of {', '.join(SIGNALS)} ({accepted})",
                              key_path="step")
        if name not in usable:
            raise ConfigError(f"no gain of the controller uses {name} (nor {INTEGRAL_PREFIX}{name}); {accepted}",
                              key_path="step")
        if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value != 0.0):
            raise ConfigError(f"the step of {name} must be finite and nonzero (got {value!r})", key_path="step")
        if mp is not None:
            limit, why = step_limit(mp, name)
            if abs(value) > limit:
                meant = (f"; if {value:g} was meant in degrees, it is {math.radians(value):.4g} rad: write "
                         f"'{value:g}deg' (Python) or {name}={value:g}deg (--step)" if SIGNAL_UNITS[name] == "rad" and abs(math.radians(value)) <= limit else "")
                raise ConfigError(f"the step of {name} is too large (got {_shown(name, float(value))}){meant}; "
                                  f"expected at most {_shown(name, limit)} in magnitude: {why}", key_path="step")
        out[name] = float(value)
    return out


def signal_scale(mp: MassProperties, name: str) -> float:
    """The closed-loop model's scale of a signal in its SI unit (1 rad, the length a, a/tau
    for a speed, 1/tau for a rate; ``stability.closed_loop.model.extra_scales``)."""
    return float(np.asarray(extra_scales(mp, (name,))).reshape(-1)[0])


def step_limit(mp: MassProperties, name: str) -> tuple[float, str]:
    """The largest |step| of a signal (SI) and why: an angle's own range (``STEP_ANGLE_LIMITS``),
    else ``STEP_MAX_SCALES`` of the signal's scale (``signal_scale``) for this vehicle."""
    if name in STEP_ANGLE_LIMITS:
        return STEP_ANGLE_LIMITS[name], ("a larger turn reaches the same attitude the other way" if name != "theta"
                                         else "the range of a pitch angle")
    kind = "depth" if name == "z" else "speed" if name in ("u", "v", "w") else "rate"
    factor = STEP_MAX_SCALES[kind]
    scale = signal_scale(mp, name)
    what = {"depth": "the length scale a", "speed": "the speed scale a/tau",
            "rate": "the rate scale 1/tau"}[kind]
    return factor * scale, f"{factor:g} x {what} ({scale:.4g} {SIGNAL_UNITS[name]} for this vehicle)"


def check_step_resolution(steps: Mapping[str, float], mp: MassProperties, reference: float) -> None:
    """ConfigError (key_path "step") for a step too small to resolve: below
    STEP_FLOOR_FACTOR x RTOL x ``reference`` (max(1, |x_e|_d), the scale of the integrator's
    relative error on the whole state) x the signal's scale, round-off would swamp it."""
    for name, value in steps.items():
        floor = STEP_FLOOR_FACTOR * RTOL * reference * signal_scale(mp, name)
        if abs(value) < floor:
            raise ConfigError(f"the step of {name} is too small to resolve (got {_shown(name, float(value))}): "
                              "round-off would swamp its response; expected at least "
                              f"{_shown(name, floor)} in magnitude, {STEP_FLOOR_FACTOR:g} x the integrator's "
                              "tolerance floor at this motion", key_path="step")


def _shown(name: str, value: float) -> str:
    """A step in its SI unit, and in degrees for an angle."""
    unit = SIGNAL_UNITS[name]
    text = f"{value:.4g} {unit}"
    if unit == "rad":
        text += f" ({math.degrees(value):.4g} deg)"
    elif unit == "rad/s":
        text += f" ({math.degrees(value):.4g} deg/s)"
    return text


def step_input(model: LinearModel, steps: Mapping[str, float]) -> Array:
    """f (s,) of the stepped linear loop x_dot = A_closed x + f: the law's B G r (r the
    steps of the signals it uses) and -r_X in the row of each integrator int_X."""
    r = np.array([steps.get(s, 0.0) for s in model.signals])
    f = model.b[0] @ (model.gains[0] @ r)
    for j, name in enumerate(model.extra):
        if name.startswith(INTEGRAL_PREFIX):
            f[model.n + j] -= steps.get(name[len(INTEGRAL_PREFIX):], 0.0)
    return f


class StepTarget(NamedTuple):
    """Where the linear stepped loop settles: dx_ss (s,) SI, from the motion; and the decay
    rates (1/s, > 0 where stable) of the modes each stepped signal shows."""

    dx: Array
    rates: dict[str, Array]


def signal_row(model: LinearModel, name: str) -> Array:
    """d(signal)/dx (s,) of a signal the law uses, or integrates (the integrator's rate row)."""
    if name in model.signals:
        return model.c[0, model.signals.index(name)]
    return model.a_open[0, model.n + model.extra.index(INTEGRAL_PREFIX + name)]


def step_target(model: LinearModel, steps: Mapping[str, float]) -> StepTarget:
    """Solve A_closed dx + f = 0 on |Gamma| = 1's tangent space, in balanced coordinates
    (least squares, should A be singular), and write the response x(t) - x_ss =
    D Z exp(A_r t) zeta_0 (zeta_0 = -zeta_ss: the run starts on the motion) in A_r's
    eigenvectors: a mode shows in a signal when its share there exceeds EXCITED_RTOL x
    the largest."""
    z, d = model.tangent()[0], model.scales[0]
    a = model.restricted(model.a_closed)[0]
    rhs = z.T @ (step_input(model, steps) / d)
    zeta = -np.linalg.lstsq(a, rhs, rcond=None)[0]
    lam, vec = np.linalg.eig(a)
    coef = np.linalg.lstsq(vec, (-zeta).astype(complex), rcond=None)[0]
    rates = {}
    for name in steps:
        share = np.abs(coef) * np.abs((signal_row(model, name) * d) @ z @ vec)
        rates[name] = -lam.real[share > EXCITED_RTOL * share.max()] if share.max() > 0 else np.zeros(0)
    return StepTarget(d * (z @ zeta), rates)


def display(name: str, value: float) -> float:
    """A signal's value as the closed_loop block shows it: angles in degrees, else SI."""
    return math.degrees(value) if name in ANGLES else value


def display_unit(name: str) -> str:
    return "deg" if name in ANGLES else signal_unit(name)


def step_summary(name: str, time: Array, response: Array, target: float, step: float, integral: bool,
                 peak_commands: dict[str, float]) -> tuple[dict[str, Any], bool, str]:
    """A stepped signal's response: its final error (to the new set-point), overshoot (%),
    2 % settling time and the peak commands of the actuators whose gains use it; whether it
    settled, and the sentence that says so (module docstring).

    The response settles onto its reference, the new set-point with integral action on the
    signal and its final value without: it has settled when it stays within STEP_BAND x
    |step| of it over the last STEP_TAIL of the run; the settling time is the first sample
    after its last excursion from that band.  The overshoot is the largest excursion beyond
    the reference, as a percentage of the reference's distance from the start (None where
    that distance is within the band: the signal comes back to its start).
    """
    reference = target if integral else float(response[-1])
    band = STEP_BAND * abs(step)
    error = response - reference
    tail = time >= (1.0 - STEP_TAIL) * time[-1]
    settled = bool(np.all(np.abs(error[tail]) <= band))
    outside = np.flatnonzero(np.abs(error) > band)
    settling = (None if not settled else 0.0 if outside.size == 0 else float(time[min(outside[-1] + 1, time.size - 1)]))
    travel = reference - float(response[0])
    # A signal that returns to where it started (no integral action on it, e.g. theta under
    # a pitch-rate loop) has no travel to overshoot: a percentage of ~0 would be noise.
    overshoot = (100.0 * max(0.0, float(np.max(np.sign(travel) * error))) / abs(travel)
                 if abs(travel) > band else None)
    final_error = float(response[-1]) - target
    unit = display_unit(name)
    summary = {"signal": name, "unit": unit, "step": display(name, step), "target": display(name, target),
               "integral_action": integral, "final_error": display(name, final_error),
               "overshoot_percent": overshoot, "settling_time": settling, "settled": settled,
               "steady_offset": None if integral else display(name, final_error),
               "peak_command": peak_commands}
    percent = 100.0 * abs(final_error) / abs(step)
    error_text = f"{display(name, final_error):.3g} {unit} ({percent:.3g}% of the step)"
    if not settled:
        return summary, False, (f"{name} has not settled within {STEP_BAND:.0%} of the step over the last "
                                f"{STEP_TAIL:.0%} of the run (final error {error_text}); a longer --duration may "
                                "show it settle")
    when = f"within {STEP_BAND:.0%} from t = {settling:.4g} s"
    if integral:
        return summary, True, (f"{name} settles on its new set-point, as integral action requires: final error "
                               f"{error_text}, {when}")
    return summary, True, (f"{name} settles {when} at a steady offset of {error_text} from its set-point: without "
                           f"integral action on {name} a proportional loop leaves one (not an inconsistency)")


def step_duration(target: StepTarget, verdict: str, eig: NDArray[np.complex128], sigma: float, zero_tol: float,
                   tau: float, relative: float) -> tuple[float, str]:
    """STEP_EFOLDS e-folds of the slowest mode the stepped signals show, for an
    asymptotically stable loop; the forced run's default otherwise; capped at
    MAX_DURATION_FROUDE Froude times."""
    cap = MAX_DURATION_FROUDE * tau
    shown = np.concatenate(list(target.rates.values())) if target.rates else np.zeros(0)
    shown = shown[shown > 0]
    if verdict == "asymptotically_stable" and shown.size:
        slowest = float(shown.min())
        t = STEP_EFOLDS / slowest
        why = (f"{STEP_EFOLDS:g} e-folds of the slowest mode the stepped signal shows, {slowest:.4g} 1/s "
               f"(time constant {1 / slowest:.4g} s)")
    else:
        _, t, why = forced_plan(eig, sigma, zero_tol, verdict, tau, min(max(relative, 1e-12), MAX_PERTURBATION))
    if t > cap:
        return cap, f"{why} would be {t:.3g} s; capped at {MAX_DURATION_FROUDE:g} Froude times"
    return t, why
