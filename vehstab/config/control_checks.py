"""What the ``control`` key asks of each motion, and the key read back as text.

* ``control_problems``: why a controller cannot hold a motion as its equilibrium (the
  shaping torque does not vanish there; a gain on an Euler angle where b1 points along
  gravity; a heading gain where the heading turns, a depth gain where the depth changes).
  The config refuses such a motion at the key that causes it (``check_control_motions``),
  and a sweep refuses a grid that reaches one (``sweep.grid``).
* ``describe_control``: the line ``vehstab validate`` prints;
* ``control_document``: a ``Control`` as the config's ``control`` mapping (what
  ``parse_control`` reads back), for the config a netCDF sweep stores.
"""

from __future__ import annotations

import math
import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from vehstab.config.checker import Checker
from vehstab.config.control import EQUILIBRIUM_RTOL, EULER_ANGLES
from vehstab.errors import ModelError
from vehstab.physics.config_document import control_document
from vehstab.physics.control import INTEGRAL_PREFIX, Control, Shaping, scheduled
from vehstab.physics.feedback import carried_rates, heading_defined
from vehstab.physics import checks
from vehstab.physics.dynamics import attitude_turns, cross, velocities
from vehstab.physics.equilibria import FAMILIES
from vehstab.physics.forces import Hydrodynamics
from vehstab.physics.mass_properties import mass_properties


@dataclass(frozen=True)
class Problem:
    """Why a controller cannot hold a motion: at config key ``path`` (the key itself when
    ``key``), ``what`` is wrong (``got``), and what would be ``expected``."""

    path: str
    what: str
    got: str
    expected: str
    key: bool = False


def _vector(x: Any, scale: float) -> str:
    """(a, b, c) with %.4g entries, round-off below EQUILIBRIUM_RTOL * scale shown as 0."""
    x = np.asarray(x, dtype=float)
    return "(" + ", ".join("0" if abs(v) <= EQUILIBRIUM_RTOL * scale else f"{v:.4g}" for v in x) + ")"


def _base(signal: str) -> str:
    return signal[len(INTEGRAL_PREFIX):] if signal.startswith(INTEGRAL_PREFIX) else signal


def shaping_problem(shaping: Shaping, mu: np.ndarray, name: str) -> Problem | None:
    """The shaping torque T = P x K P + Gamma x (w + W_q Gamma) at the motion state ``mu``
    (9,), if it does not vanish beyond round-off (relative to |P||K P| + |Gamma||w + W_q Gamma|)."""
    p, gamma = mu[3:6], mu[6:9]
    kp = np.asarray(shaping.kinetic, dtype=float) @ p
    grad_w = np.asarray(shaping.linear, dtype=float) + np.asarray(shaping.quadratic, dtype=float) @ gamma
    kinetic, potential = cross(p, kp), cross(gamma, grad_w)
    scale = float(np.linalg.norm(p) * np.linalg.norm(kp) + np.linalg.norm(gamma) * np.linalg.norm(grad_w))
    torque = kinetic + potential
    if not np.linalg.norm(torque) > EQUILIBRIUM_RTOL * scale:
        return None
    fixes = []
    if np.linalg.norm(kinetic) > EQUILIBRIUM_RTOL * scale:
        fixes.append(f"P_e = {_vector(p, np.linalg.norm(p))} kg m/s must be an eigenvector of K (now K P_e = "
                     f"{_vector(kp, np.linalg.norm(kp))} m/s; a diagonal K keeps a motion along a body axis)")
    if np.linalg.norm(potential) > EQUILIBRIUM_RTOL * scale:
        fixes.append(f"w + W_q Gamma_e = {_vector(grad_w, np.linalg.norm(grad_w))} N m must be parallel to "
                     f"Gamma_e = {_vector(gamma, 1.0)}")
    part = "kinetic" if np.linalg.norm(kinetic) >= np.linalg.norm(potential) else "potential"
    return Problem(f"control.shaping.{part}",
                   f"the shaping torque T = P x K P + Gamma x (w + W_q Gamma) does not vanish at equilibrium "
                   f"{name!r}, so the closed loop does not keep that motion",
                   f"T = {_vector(torque, scale)} N m",
                   "shaping under which the motion stays an equilibrium: " + "; and ".join(fixes))


def gain_problems(control: Control, mp: Any, mu: np.ndarray, name: str) -> list[Problem]:
    """Gains that have no steady value to regulate to at the motion state ``mu`` (9,):
    psi_dot and z_dot (``carried_rates``) count as non-zero beyond EQUILIBRIUM_RTOL times
    |Omega| / sqrt(Gamma2^2 + Gamma3^2) (the largest psi_dot can be) and |v|."""
    out = []
    omega, v = (float(np.linalg.norm(x)) for x in velocities(mp, mu))
    for gain in control.gains:
        if not np.any(np.asarray(gain.value) != 0):
            continue                                   # a zero gain is no gain: it regulates nothing
        base, act = _base(gain.signal), control.actuators[gain.actuator].name
        path = f"control.gains.{act}.{gain.signal}"
        if base in EULER_ANGLES and not bool(heading_defined(mu)):
            out.append(Problem(path, f"a gain on {gain.signal} at equilibrium {name!r}, where b1 points along gravity: "
                               "the heading psi and the roll phi are undefined there and the pitch theta is not "
                               "differentiable", f"Gamma_e = {_vector(mu[6:9], 1.0)}",
                               "no phi, theta or psi gains (nor their integrals) for this motion: feed back the "
                               "body rates p, q, r instead, or remove the motion", key=True))
            continue
        if base not in ("psi", "z"):
            continue
        psi_dot, z_dot = (float(x) for x in carried_rates(mp, mu))
        if base == "psi" and abs(psi_dot) > EQUILIBRIUM_RTOL * omega / math.sqrt(mu[7] ** 2 + mu[8] ** 2):
            out.append(Problem(path, f"a gain on {gain.signal} at equilibrium {name!r}, whose heading turns: psi has "
                               "no steady value, so the closed loop has no equilibrium", f"psi_dot = {psi_dot:.4g} rad/s",
                               "no psi or int_psi gain at a turning motion: feed back the yaw rate r instead, or "
                               "remove the motion from this config", key=True))
        if base == "z" and abs(z_dot) > EQUILIBRIUM_RTOL * v:
            out.append(Problem(path, f"a gain on {gain.signal} at equilibrium {name!r}, whose depth changes (a rise "
                               "or a dive): z has no steady value, so the closed loop has no equilibrium",
                               f"z_dot = {z_dot:.4g} m/s", "no z or int_z gain at a motion that changes depth: feed "
                               "back the heave velocity w or the pitch theta instead, or remove the motion", key=True))
    return out


def attitude_problem(control: Control, mp: Any, mu: np.ndarray, name: str) -> Problem | None:
    """A law or potential that reads Gamma at a motion whose attitude turns (Gamma_dot =
    Gamma x Omega != 0, ``dynamics.attitude_turns``): Gamma has no steady value there."""
    readers = control.attitude_readers
    omega, v = velocities(mp, mu)
    if not readers or not bool(attitude_turns(omega, mu[6:9], np.linalg.norm(v) / float(mp.length_scale))):
        return None
    what, expected = checks.turning_attitude(readers[0], f"equilibrium {name!r}")
    return Problem(f"control.{readers[0]}", what, f"Gamma_dot = {_vector(cross(mu[6:9], omega), np.linalg.norm(omega))} "
                   "rad/s", expected.replace("spin: 0, or axis: b3", "a motion whose Omega is parallel to Gamma"),
                   key=True)


def control_problems(vehicle: Any, motion: Any) -> list[Problem]:
    """Every reason the vehicle's controller cannot hold ``motion`` (a scalar vehicle and
    motion); empty when it can, or when the motion is no equilibrium at all (the analysis
    reports that)."""
    control: Control | None = vehicle.control
    if control is None or (control.shaping is None and not control.gains):
        return []
    with np.errstate(all="ignore"):          # an overflow in extreme (validated) inputs: no problem found
        mp = mass_properties(vehicle)
        try:
            mu = np.asarray(FAMILIES[motion.family].build(mp, motion), dtype=float)
        except ModelError:
            return []
        if mu.shape != (9,) or not np.all(np.isfinite(mu)):
            return []
        turning = attitude_problem(control, mp, mu, motion.name)
        out = [] if turning is None else [turning]
        if control.shaping is not None:
            found = shaping_problem(control.shaping, mu, motion.name)
            out += [found] if found is not None else []
        return out + gain_problems(control, mp, mu, motion.name)


def check_control_motions(vehicle: Any, motions: tuple[object, ...], chk: Checker, defaults: bool = False) -> None:
    """Refuse, at the control key that causes it, a motion the controller cannot hold
    (``defaults``: the motions are the default set, which the config does not list)."""
    for motion in motions:
        here = vehicle
        if vehicle.control is not None and vehicle.control.schedule is not None and hasattr(motion, "speed"):
            here = dataclasses.replace(vehicle, control=scheduled(vehicle.control, abs(float(motion.speed))))
        for problem in control_problems(here, motion):
            listed = (f" ({motion.name!r} is in the default set of motions: list the ones to analyse under "
                      "equilibria)") if defaults else ""
            raise chk.fail(problem.path, problem.what, problem.expected + listed, key=problem.key, got=problem.got)


# --------------------------------------------------------------------------- read back

def _matrix_text(m: Any) -> str:
    m = np.asarray(m, dtype=float)
    if np.all(m == np.diag(np.diag(m))):
        return "diag(" + ", ".join(f"{x:g}" for x in np.diag(m)) + ")"
    return "[" + ", ".join("[" + ", ".join(f"{x:g}" for x in row) + "]" for row in m) + "]"


def describe_control(control: Control, hydro: Hydrodynamics | None) -> str:
    """One line for ``vehstab validate``: the shaping, every actuator, every gain."""
    shaping = control.shaping
    if shaping is None:
        text = "no shaping"
    else:
        parts = [f"K = {_matrix_text(shaping.kinetic)} 1/kg" if np.any(np.asarray(shaping.kinetic) != 0) else "",
                 "w = (" + ", ".join(f"{float(x):g}" for x in np.asarray(shaping.linear)) + ") N m"
                 if np.any(np.asarray(shaping.linear) != 0) else "",
                 f"W_q = {_matrix_text(shaping.quadratic)} N m" if np.any(np.asarray(shaping.quadratic) != 0) else ""]
        text = "shaping " + (", ".join(p for p in parts if p) or "0")
    actuators = []
    for a in control.actuators:
        if a.fin is not None:
            what = f"fin {hydro.fins[a.fin].name}"
            limit = f", limit {math.degrees(float(a.limit)):g} deg" if a.limit is not None else ""
        else:
            what = "torque (" + ", ".join(f"{float(x):g}" for x in np.asarray(a.torque)) + ") N m per unit command"
            limit = f", limit {float(a.limit):g} N m" if a.limit is not None else ""
        if a.servo is not None:
            limit += f", servo {float(a.servo.bandwidth):g} rad/s" + (
                "" if a.servo.damping is None else f" damping {float(a.servo.damping):g}")
        if a.delayed:
            limit += f", delay {float(a.delay):g} s"
        if a.rate_limit is not None:
            limit += (f", rate limit {math.degrees(float(a.rate_limit)):g} deg/s" if a.fin is not None
                      else f", rate limit {float(a.rate_limit):g} N m/s")
        actuators.append(f"{a.name} ({what}{limit})")
    text += "; " + ("actuators " + ", ".join(actuators) if actuators else "no actuators")
    laws = []
    schedule = control.schedule
    for j in control.controlled:
        if schedule is None:
            terms = ", ".join(f"{g.signal} {float(g.value):g}" for g in control.gains if g.actuator == j)
        else:
            terms = ", ".join(f"{g.signal} [{', '.join(f'{x:g}' for x in g.values)}]" for g in schedule.gains
                              if g.actuator == j)
        laws.append(f"{control.actuators[j].name}: {terms}")
    head = ("gains scheduled at " + ", ".join(f"{u:g}" for u in schedule.speed) + " m/s: ") if schedule else "gains "
    return "control: " + text + "; " + (head + "; ".join(laws) if laws else "no gains")


__all__ = ["Problem", "check_control_motions", "control_document", "control_problems", "describe_control"]
