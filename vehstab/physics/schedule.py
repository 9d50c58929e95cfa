"""Gain schedules: an autopilot's gains as functions of the motion's speed (docs/autopilot.md,
"Gain schedules"; the config's ``control.schedule``).

A schedule holds design speeds U_1 < ... < U_n (m/s, the motion's speed |U|) and, for each
(actuator, signal), one gain per speed.  The gain at a speed U is interpolated linearly
between the two design speeds around it and held at the end values outside [U_1, U_n]:

    g(U) = g_k + (g_{k+1} - g_k) (U - U_k) / (U_{k+1} - U_k),   U_k <= U <= U_{k+1}.

``at`` returns the gains at a batch of speeds (``Gain`` values shaped like ``speed``), so a
scheduled controller at a batch of motions is an ordinary batched controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vehstab.physics import checks

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ScheduledGain:
    """One entry of a schedule: ``actuator`` (name or index), ``signal``, ``values`` (n,),
    the gain at each design speed, in the gain's SI unit."""

    actuator: int | str
    signal: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class GainSchedule:
    """``speed`` (n,) increasing design speeds in m/s (n >= 2), ``gains`` the entries."""

    speed: tuple[float, ...]
    gains: tuple[ScheduledGain, ...]

    def __post_init__(self) -> None:
        speed = checks.numbers(self.speed, "speed", "increasing design speeds in m/s, at least 2")
        if speed.ndim != 1 or speed.size < 2 or np.any(np.diff(speed) <= 0) or np.any(speed < 0):
            raise checks.fail("speed", "must be at least 2 increasing speeds >= 0", "e.g. [0.5, 1, 1.5, 2] (m/s)",
                              checks.show(self.speed))
        object.__setattr__(self, "speed", tuple(float(u) for u in speed))
        for k, g in enumerate(self.gains):
            if len(g.values) != speed.size:
                raise checks.fail(f"gains[{k}].values", f"must hold one gain per design speed ({speed.size})",
                                  f"{speed.size} numbers", checks.show(g.values))

    def values_at(self, speed: ArrayLike) -> Array:
        """The scheduled gains at ``speed`` (...,): (..., n_entries), linear between design
        speeds and held outside them (module docstring)."""
        u = np.abs(np.asarray(speed, float))
        table = np.array([g.values for g in self.gains], float).reshape(len(self.gains), -1)
        knots = np.array(self.speed)
        return np.stack([np.interp(u, knots, row) for row in table], axis=-1) if len(table) else \
            np.zeros(u.shape + (0,))

    def held(self, speed: float) -> float | None:
        """The end speed at which the gains are held for ``speed`` beyond the range, else None."""
        u = abs(float(speed))
        if u < self.speed[0]:
            return self.speed[0]
        if u > self.speed[-1]:
            return self.speed[-1]
        return None
