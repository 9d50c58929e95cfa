"""A scheduled controller at a motion: the schedule's gains at the motion's speed
(``physics.schedule``), the one place every command resolves a ``control.schedule``
(``classify``, ``analyze``, ``linear_system``, ``simulate``)."""

from __future__ import annotations

import dataclasses

import numpy as np

from vehstab.errors import ModelError
from vehstab.physics.control import scheduled
from vehstab.physics.vehicle import Vehicle


def motion_speed(motion: object) -> np.ndarray:
    """|U| of a motion (m/s, shaped like its speed field); ModelError for a motion given by
    its state, which has no speed parameter to schedule on."""
    if not hasattr(motion, "speed"):
        raise ModelError(f"{getattr(motion, 'name', motion)}: a gain schedule needs a motion with a speed (axial or "
                         "oblique), and this one is given by its state; expected control.gains for it")
    return np.abs(np.asarray(motion.speed, float))


def at_motion(vehicle: Vehicle, motion: object) -> Vehicle:
    """``vehicle`` with its control's schedule resolved at the motion's speed (itself when
    there is no schedule)."""
    control = vehicle.control
    if control is None or control.schedule is None:
        return vehicle
    speed = motion_speed(motion)
    return dataclasses.replace(vehicle, control=scheduled(control, speed if speed.ndim else float(speed)))
