"""Gain schedules: an autopilot's gains as functions of the motion's speed (docs/autopilot.md,
"Gain schedules"; the config's ``control.schedule``).

A schedule holds design speeds U_1 < ... < U_n (m/s, the motion's speed |U|) and, for each
(actuator, signal), one gain per speed.  The gain at a speed U is interpolated linearly
between the two design speeds around it and held at the end values outside [U_1, U_n]:

    g(U) = g_k + (g_{k+1} - g_k) (U - U_k) / (U_{k+1} - U_k),   U_k <= U <= U_{k+1}.

``values_at`` returns the gains at a batch of speeds (``Gain`` values shaped like ``speed``), so a
scheduled controller at a batch of motions is an ordinary batched controller.  A gain at one
design speed may itself be an array over a batch (a sweep of it, ``control.schedule.gains.
ACTUATOR.SIGNAL.K``): each point then interpolates its own values, broadcast with ``speed``.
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
    the gain at each design speed, in the gain's SI unit (each a float, or an array over a
    batch)."""

    actuator: int | str
    signal: str
    values: tuple[ArrayLike, ...]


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

    def batch_shape(self) -> tuple[int, ...]:
        return np.broadcast_shapes(*(np.shape(v) for g in self.gains for v in g.values))

    def values_at(self, speed: ArrayLike) -> Array:
        """The scheduled gains at ``speed`` (...,): (..., n_entries), the batch shape that of
        ``speed`` broadcast with the gains' (module docstring).

        The formula and its order are ``np.interp``'s, so that the result is bit for bit the
        same: with U_k <= u < U_{k+1}, g = (g_{k+1} - g_k) / (U_{k+1} - U_k) (u - U_k) + g_k,
        and exactly g_1 for u <= U_1, g_n for u >= U_n.
        """
        u = np.abs(np.asarray(speed, float))
        if not self.gains:
            return np.zeros(u.shape + (0,))
        values = [np.asarray(v, float) for g in self.gains for v in g.values]
        shape = np.broadcast_shapes(u.shape, *(v.shape for v in values))
        n = len(self.speed)
        table = np.stack([np.broadcast_to(v, shape) for v in values], axis=-1).reshape(shape + (len(self.gains), n))
        knots = np.array(self.speed)
        k = np.broadcast_to(np.clip(np.searchsorted(knots, u, side="right") - 1, 0, n - 2), shape)[..., None, None]
        low, high = np.take_along_axis(table, k, -1)[..., 0], np.take_along_axis(table, k + 1, -1)[..., 0]
        at = np.broadcast_to(u, shape)[..., None]
        slope = (high - low) / (knots[k[..., 0] + 1] - knots[k[..., 0]])
        inside = slope * (at - knots[k[..., 0]]) + low
        return np.where(at <= knots[0], table[..., 0], np.where(at >= knots[-1], table[..., -1], inside))

    def held(self, speed: float) -> float | None:
        """The end speed at which the gains are held for ``speed`` beyond the range, else None."""
        u = abs(float(speed))
        if u < self.speed[0]:
            return self.speed[0]
        if u > self.speed[-1]:
            return self.speed[-1]
        return None
