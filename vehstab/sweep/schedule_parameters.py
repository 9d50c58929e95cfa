"""The sweepable gains of a gain schedule: ``control.schedule.gains.ACTUATOR.SIGNAL.K``, the
gain of the schedule's entry (ACTUATOR, SIGNAL) at design speed number K (from 0, at
U_K = ``schedule.speed[K]``), in the gain's SI unit (``physics.schedule``).

The swept value replaces that one knot: the motion's gain is then interpolated between the
knots around its speed as ever, so the knot enters with weight 1 at U_K, (U_{K+1} - u) /
(U_{K+1} - U_K) between it and the next, and not at all beyond its neighbours.  Its unit and
bounds are those of the fixed gain of the same actuator and signal (``GainParameter``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from vehstab.config import VehicleConfig
from vehstab.physics.control import Control, is_signal
from vehstab.physics.vehicle import Vehicle
from vehstab.sweep.parameters import (_NO_CONTROL, GainParameter, Needs, Parameter, not_a_signal, schedule_speeds,
                                      unbound_gain_unit)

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
