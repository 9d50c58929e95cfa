"""The controller's sweepable quantities (``sweep.parameters`` looks names up here too):

* ``control.shaping.kinetic.N``, ``control.shaping.potential.linear.N`` and
  ``control.shaping.potential.quadratic.N``: the diagonal entry N of K or W_q (the rest of
  the matrix kept), or entry N of w; shaping the config does not give starts from 0;
* ``control.gains.ACTUATOR.SIGNAL``: one gain of the law; a gain the config does not give
  starts from 0 (a config that schedules its gains has none: it is refused);
* ``control.schedule.gains.ACTUATOR.SIGNAL.K``: the gain of a schedule's entry at design speed
  number K (below);
* ``control.actuators.N.servo.bandwidth|damping``: the servo of the config's actuator N
  (which must have a servo; damping, a second-order one);
* ``control.actuators.N.delay``: the command delay T (s, >= 0) of the config's actuator N.

Scheduled gains.  The gain of the schedule's entry (ACTUATOR, SIGNAL) at design speed number
K (from 0, at U_K = ``schedule.speed[K]``), in the gain's SI unit (``physics.schedule``).  The
swept value replaces that one knot: the motion's gain is then interpolated between the knots
around its speed as ever, so the knot enters with weight 1 at U_K, (U_{K+1} - u) /
(U_{K+1} - U_K) between it and the next, and not at all beyond its neighbours.  Its unit and
bounds are those of the fixed gain of the same actuator and signal (``GainParameter``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np

from vehstab.config import VehicleConfig
from vehstab.config.control import SIGNAL_LIST, actuator_gain_limit, gain_unit
from vehstab.config.magnitudes import shaping_limit, vehicle_units
from vehstab.physics.control import Control, Gain, Shaping, is_signal, signal_unit
from vehstab.physics.vehicle import Vehicle
from vehstab.sweep.parameter import Array, Needs, Parameter


CONTROL_PREFIX = "control."
SHAPING_PATTERN = re.compile(r"control\.shaping\.(kinetic|potential\.linear|potential\.quadratic)\.(\w+)$")
SHAPING_PARTS = {"kinetic": ("kinetic shaping K", "1/kg", True), "potential.linear": ("potential shaping w", "N m", False),
                 "potential.quadratic": ("potential shaping W_q", "N m", True)}
GAIN_PREFIX = "control.gains."
_NO_CONTROL = ("the config has no 'control' key; add one (control: {{}} at least, or shaping, actuators and "
               "gains, see docs/configuration.md) to sweep its {what}")


@dataclass(frozen=True)
class ShapingParameter(Parameter):
    """Diagonal entry ``index`` of K or W_q, or entry ``index`` of w (``part``: the
    ``Shaping`` field kinetic, linear or quadratic; ``field`` is ``"control"``)."""

    part: str = "kinetic"
    index: int = 0

    def bounds_for(self, vehicle: Vehicle) -> tuple[float, float]:
        limit = shaping_limit(vehicle_units(vehicle), self.part)
        return -limit, limit

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        shaping = vehicle.control.shaping or Shaping()
        value = np.asarray(getattr(shaping, self.part), dtype=float)
        return float(value[..., self.index] if self.part == "linear" else value[..., self.index, self.index])

    def apply(self, fields: dict[str, object], values: Array) -> None:
        control: Control = fields["control"]
        shaping = control.shaping or Shaping()
        base = np.asarray(getattr(shaping, self.part), dtype=float)
        trailing = 1 if self.part == "linear" else 2
        shape = np.broadcast_shapes(base.shape[:-trailing], values.shape)
        swept = np.array(np.broadcast_to(base, shape + base.shape[-trailing:]))
        if self.part == "linear":
            swept[..., self.index] = values
        else:
            swept[..., self.index, self.index] = values
        fields["control"] = replace(control, shaping=replace(shaping, **{self.part: swept}))


def _shaping(name: str) -> Parameter | None:
    """``control.shaping.kinetic.N`` and ``control.shaping.potential.linear|quadratic.N``."""
    match = SHAPING_PATTERN.match(name)
    if match is None:
        return None
    part, n = match.groups()
    symbol, unit, matrix = SHAPING_PARTS[part]
    if n not in ("0", "1", "2"):
        why = (f"{n!r} is not an entry: N is 0, 1 or 2, the {'diagonal entry K_NN' if matrix else 'component'} "
               f"of {symbol.rsplit(' ', 1)[-1]} (from 0)")
        return Parameter(name, f"{symbol}", unit, "vehicle", "control", needs=lambda cfg, motion: why)
    index = int(n)

    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        return _NO_CONTROL.format(what="shaping") if cfg.vehicle.control is None else None
    label = f"{symbol}{index + 1}{index + 1 if matrix else ''}"
    return ShapingParameter(name, label, unit, "vehicle", "control", needs=needs,
                            part=part.rsplit(".", 1)[-1], index=index)


@dataclass(frozen=True)
class GainParameter(Parameter):
    """The gain of actuator ``actuator`` (a name) on ``signal`` (``field`` is ``"control"``);
    a gain the control does not have is added, starting from 0."""

    actuator: str = ""
    signal: str = ""

    def _index(self, control: Control) -> int:
        return [a.name for a in control.actuators].index(self.actuator)

    def bind(self, vehicle: Vehicle) -> Parameter:
        control = vehicle.control
        names = [] if control is None else [a.name for a in control.actuators]
        if self.actuator not in names:
            return self
        return replace(self, unit=gain_unit(control.actuators[names.index(self.actuator)], self.signal))

    def bounds_for(self, vehicle: Vehicle) -> tuple[float, float] | None:
        control = vehicle.control
        if control is None or self.actuator not in [a.name for a in control.actuators]:
            return None                              # ``needs`` refuses such a parameter
        limit = actuator_gain_limit(vehicle_units(vehicle), control.actuators[self._index(control)], self.signal)
        return -limit, limit

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        control = vehicle.control
        j = self._index(control)
        found = [g for g in control.gains if g.actuator == j and g.signal == self.signal]
        return float(found[0].value) if found else 0.0

    def apply(self, fields: dict[str, object], values: Array) -> None:
        control: Control = fields["control"]
        j = self._index(control)
        swept = Gain(j, self.signal, values)
        kept = tuple(swept if (g.actuator, g.signal) == (j, self.signal) else g for g in control.gains)
        if all((g.actuator, g.signal) != (j, self.signal) for g in control.gains):
            kept += (swept,)
        fields["control"] = replace(control, gains=kept)


def _gain(name: str) -> Parameter | None:
    """``control.gains.ACTUATOR.SIGNAL`` (an actuator's name may hold dots; a signal does not)."""
    if not name.startswith(GAIN_PREFIX):
        return None
    actuator, dot, signal = name[len(GAIN_PREFIX):].rpartition(".")
    if not dot or not actuator:
        why = f"{name!r} names no actuator and signal (a gain is control.gains.ACTUATOR.SIGNAL, e.g. control.gains.rudder.psi)"
        return Parameter(name, name, "", "vehicle", "control", needs=lambda cfg, motion: why)
    if not is_signal(signal):
        return Parameter(name, name, "", "vehicle", "control", needs=lambda cfg, motion: not_a_signal(signal))

    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        control = cfg.vehicle.control
        if control is None:
            return _NO_CONTROL.format(what="gains")
        names = [a.name for a in control.actuators]
        if not names:
            return ("the config's control key has no actuators; add control: actuators: [{name: ..., fin: FIN}] "
                    "(or torque: [a1, a2, a3]) to sweep their gains")
        if actuator not in names:
            return f"the config has no actuator named {actuator!r} (its actuators: {', '.join(names)})"
        if control.schedule is not None:
            return (f"the config schedules its gains over speed (control.schedule), so it has no fixed gain "
                    f"{actuator}.{signal}; sweep control.schedule.gains.{actuator}.{signal}.K instead, "
                    f"{schedule_speeds(control)}")
        return None
    return GainParameter(name, f"{actuator} gain on {signal}", unbound_gain_unit(signal), "vehicle", "control",
                         needs=needs, actuator=actuator, signal=signal)


def schedule_speeds(control: Control) -> str:
    """``K = 0..n-1 at U = U_0, ..., U_n-1 m/s``: the knots a schedule's gains may be swept at."""
    speeds = control.schedule.speed
    return f"K = 0..{len(speeds) - 1} at U = {', '.join(f'{u:g}' for u in speeds)} m/s"


def not_a_signal(signal: str) -> str:
    return f"{signal!r} is not a signal (a signal is {SIGNAL_LIST})"


def unbound_gain_unit(signal: str) -> str:
    """A gain's unit before the config names its actuator's (``GainParameter.bind`` picks one)."""
    below = signal_unit(signal)
    return f"(rad | N m)/{f'({below})' if ' ' in below or '/' in below else below}"


def _actuator_missing(cfg: VehicleConfig, index: int, what: str) -> str | None:
    """Why actuator number ``index`` of ``cfg`` cannot carry ``what`` (no controller, no
    such actuator), or None."""
    control = cfg.vehicle.control
    if control is None:
        return _NO_CONTROL.format(what=what)
    if index >= len(control.actuators):
        return f"the config has {len(control.actuators)} actuator(s), numbered from 0; there is no actuator {index}"
    return None


SERVO_PATTERN = re.compile(r"control\.actuators\.(\d+)\.servo\.(\w+)$")
SERVO_FIELDS = {"bandwidth": ("servo bandwidth W", "rad/s"), "damping": ("servo damping ratio Z", "1")}
SERVO_BOUNDS = {"bandwidth": (0.0, 1e9), "damping": (0.0, 1e6)}      # > 0; far beyond any servo, short of overflow


@dataclass(frozen=True)
class ServoParameter(Parameter):
    """Field ``attribute`` (bandwidth, damping) of the servo of actuator number ``index``
    (``field`` is ``"control"``)."""

    index: int = 0
    attribute: str = "bandwidth"

    def label_for(self, vehicle: Vehicle) -> str:
        return f"{vehicle.control.actuators[self.index].name} {SERVO_FIELDS[self.attribute][0]}"

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        return float(getattr(vehicle.control.actuators[self.index].servo, self.attribute))

    def apply(self, fields: dict[str, object], values: Array) -> None:
        control: Control = fields["control"]
        actuators = list(control.actuators)
        act = actuators[self.index]
        actuators[self.index] = replace(act, servo=replace(act.servo, **{self.attribute: values}))
        fields["control"] = replace(control, actuators=tuple(actuators))


def _servo(name: str) -> Parameter | None:
    """``control.actuators.N.servo.bandwidth|damping`` (None for another prefix)."""
    match = SERVO_PATTERN.match(name)
    if not name.startswith("control.actuators.") or match is None or match.group(2) not in SERVO_FIELDS:
        return None
    index, attribute = int(match.group(1)), match.group(2)
    label, unit = SERVO_FIELDS[attribute]

    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        missing = _actuator_missing(cfg, index, "servos")
        if missing is not None:
            return missing
        act = cfg.vehicle.control.actuators[index]
        if act.servo is None:
            return (f"actuator {index} ({act.name}) has no servo; give it servo: {{bandwidth: W}} in the config to "
                    f"sweep its {attribute}")
        if attribute == "damping" and act.servo.damping is None:
            return (f"actuator {index} ({act.name}) has a first-order servo, which has no damping; give it servo: "
                    "{bandwidth: W, damping: Z} (second order) to sweep its damping")
        return None
    return ServoParameter(name, f"actuator {index} {label}", unit, "vehicle", "control", positive=True,
                          bounds=SERVO_BOUNDS[attribute], needs=needs, index=index, attribute=attribute)


DELAY_PATTERN = re.compile(r"control\.actuators\.(\d+)\.delay$")
DELAY_BOUNDS = (0.0, 1e3)     # s; >= 0, far beyond any actuator's


@dataclass(frozen=True)
class DelayParameter(Parameter):
    """The command delay T (s) of actuator number ``index`` (``field`` is ``"control"``)."""

    index: int = 0

    def label_for(self, vehicle: Vehicle) -> str:
        return f"{vehicle.control.actuators[self.index].name} command delay T"

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        return float(vehicle.control.actuators[self.index].delay)

    def apply(self, fields: dict[str, object], values: Array) -> None:
        control: Control = fields["control"]
        actuators = list(control.actuators)
        actuators[self.index] = replace(actuators[self.index], delay=values)
        fields["control"] = replace(control, actuators=tuple(actuators))


def _delay(name: str) -> Parameter | None:
    """``control.actuators.N.delay`` (None for another name)."""
    match = DELAY_PATTERN.match(name)
    if match is None:
        return None
    index = int(match.group(1))

    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        return _actuator_missing(cfg, index, "delays")
    return DelayParameter(name, f"actuator {index} command delay T", "s", "vehicle", "control", nonnegative=True,
                          bounds=DELAY_BOUNDS, needs=needs, index=index)


SCHEDULE_PREFIX = "control.schedule.gains."
SCHEDULE_FORM = "control.schedule.gains.ACTUATOR.SIGNAL.K"


def schedule_entries(control: Control) -> list[str]:
    """The schedule's entries as ACTUATOR.SIGNAL, in the schedule's order."""
    return [f"{control.actuators[g.actuator].name}.{g.signal}" for g in control.schedule.gains]


@dataclass(frozen=True)
class ScheduleGainParameter(GainParameter):
    """The gain of actuator ``actuator`` on ``signal`` at design speed number ``knot`` of the
    control's schedule (``field`` is ``"control"``; unit and bounds: ``GainParameter``'s)."""

    knot: int = 0

    def _entry(self, control: Control) -> int:
        j = self._index(control)
        return [(g.actuator, g.signal) for g in control.schedule.gains].index((j, self.signal))

    def label_for(self, vehicle: Vehicle) -> str:
        return f"{self.label} at U_{self.knot} = {vehicle.control.schedule.speed[self.knot]:g} m/s"

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        control = vehicle.control
        return float(control.schedule.gains[self._entry(control)].values[self.knot])

    def apply(self, fields: dict[str, object], values: np.ndarray) -> None:
        control: Control = fields["control"]
        entries = list(control.schedule.gains)
        i = self._entry(control)
        knots = list(entries[i].values)
        knots[self.knot] = values
        entries[i] = replace(entries[i], values=tuple(knots))
        fields["control"] = replace(control, schedule=replace(control.schedule, gains=tuple(entries)))


def _schedule_needs(actuator: str, signal: str, knot: int) -> Needs:
    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        control = cfg.vehicle.control
        if control is None:
            return _NO_CONTROL.format(what="gain schedule")
        if control.schedule is None:
            return ("the config has no gain schedule (control.schedule): its gains are fixed; sweep "
                    f"control.gains.{actuator}.{signal} instead, or give control.schedule: {{speed: [...], gains: ...}}")
        names = [a.name for a in control.actuators]
        if actuator not in names:
            return f"the config has no actuator named {actuator!r} (its actuators: {', '.join(names)})"
        entries = schedule_entries(control)
        if f"{actuator}.{signal}" not in entries:
            return (f"the gain schedule has no entry {actuator}.{signal} (its entries: {', '.join(entries)}); "
                    "a scheduled gain is swept only where the schedule gives it")
        if knot >= len(control.schedule.speed):
            return (f"K = {knot} is none of the gain schedule's {len(control.schedule.speed)} design speeds "
                    f"({schedule_speeds(control)})")
        return None
    return needs


def schedule_gain(name: str) -> Parameter | None:
    """``control.schedule.gains.ACTUATOR.SIGNAL.K`` (None for another prefix; an actuator's
    name may hold dots, a signal and K do not)."""
    if not name.startswith(SCHEDULE_PREFIX):
        return None
    head, _, knot = name[len(SCHEDULE_PREFIX):].rpartition(".")
    actuator, dot, signal = head.rpartition(".")
    if not dot or not actuator or not knot.isdigit():
        why = (f"{name!r} names no actuator, signal and design speed (a scheduled gain is {SCHEDULE_FORM}, K the "
               "number of the design speed from 0, e.g. control.schedule.gains.rudder.psi.0)")
        return Parameter(name, name, "", "vehicle", "control", needs=lambda cfg, motion: why)
    if not is_signal(signal):
        return Parameter(name, name, "", "vehicle", "control", needs=lambda cfg, motion: not_a_signal(signal))
    return ScheduleGainParameter(name, f"{actuator} gain on {signal}", unbound_gain_unit(signal), "vehicle", "control",
                                 needs=_schedule_needs(actuator, signal, int(knot)), actuator=actuator,
                                 signal=signal, knot=int(knot))
