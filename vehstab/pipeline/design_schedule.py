"""A gain schedule by LQR (``vehstab design --speeds``): one design per speed
(``pipeline.design``), the gains as a ``physics.schedule.GainSchedule``, and the scheduled
controller checked by the closed-loop layer densely over the whole range, between the design
speeds too (``CHECKS_BETWEEN`` speeds inside each interval): the verdict at each checked
speed and the worst margins of each loop over all of them."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from vehstab.errors import ModelError
from vehstab.physics.control import INTEGRAL_PREFIX, SIGNALS
from vehstab.physics.schedule import GainSchedule, ScheduledGain
from vehstab.physics.vehicle import Vehicle
from vehstab.pipeline.design import DesignRequest, design_body

CHECKS_BETWEEN = 4            # speeds checked strictly inside each interval of design speeds
_SIGNAL_ORDER = [s for base in SIGNALS for s in (base, INTEGRAL_PREFIX + base)]


def at_speed(motion: object, speed: Any, name: str | None = None) -> object:
    """``motion`` at another speed (its direction kept: a negative speed stays negative)."""
    sign = -1.0 if float(np.min(np.asarray(getattr(motion, "speed", 1.0)))) < 0 else 1.0
    return dataclasses.replace(motion, name=name or motion.name, speed=sign * np.asarray(speed, float)
                               if np.ndim(speed) else sign * float(speed))


def schedule_of(speeds: list[float], tables: list[dict[str, dict[str, float]]],
                actuators: list[str]) -> dict[str, dict[str, list[float]]]:
    """The designs' gains as {actuator: {signal: [one per speed]}} (0 where a design has none)."""
    out: dict[str, dict[str, list[float]]] = {}
    for actuator in actuators:
        signals = {s for table in tables for s in table.get(actuator, {})}
        if signals:
            out[actuator] = {s: [table.get(actuator, {}).get(s, 0.0) for table in tables]
                             for s in sorted(signals, key=_SIGNAL_ORDER.index)}
    return out


def checked_speeds(speeds: list[float]) -> list[float]:
    """The design speeds and ``CHECKS_BETWEEN`` evenly spaced speeds inside each interval."""
    out = [speeds[0]]
    for lo, hi in zip(speeds[:-1], speeds[1:]):
        out += [lo + (hi - lo) * k / (CHECKS_BETWEEN + 1) for k in range(1, CHECKS_BETWEEN + 2)]
    return [float(f"{u:.12g}") for u in out]


def worst_margins(speeds: list[float], blocks: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per loop, over the checked speeds: the smallest phase margin, delay margin and disk
    alpha, the largest lower and smallest upper gain margin, each with its speed."""
    loops: dict[str, dict[str, Any]] = {}
    rules = {"phase_margin": (min, lambda m: m["phase_margin"]), "delay_margin": (min, lambda m: m["delay_margin"]),
             "disk_alpha": (min, lambda m: (m.get("disk_margin") or {}).get("alpha")),
             "gain_margin_lower": (max, lambda m: m["gain_margin"]["lower"]),
             "gain_margin_upper": (min, lambda m: m["gain_margin"]["upper"])}
    for speed, block in zip(speeds, blocks):
        for margin in block.get("margins") or []:
            loop = loops.setdefault(margin["actuator"], {})
            for key, (pick, read) in rules.items():
                value = read(margin)
                if value is None:
                    continue
                old = loop.get(key)
                if old is None or pick(value, old["value"]) != old["value"]:
                    loop[key] = {"value": value, "speed": speed}
    return loops


def design_over(vehicle: Vehicle, motion: object, request: DesignRequest,
                speeds: list[float]) -> tuple[GainSchedule, dict[str, dict[str, list[float]]], dict[str, Any]]:
    """One design per speed, the schedule, and the dense check (module docstring)."""
    if not hasattr(motion, "speed"):
        raise ModelError(f"--speeds: {motion.name} is given by its state and has no speed to vary; expected an "
                         "axial or oblique motion")
    control = vehicle.control
    names = [a.name for a in control.actuators] if control is not None else []
    bodies = [design_body(vehicle, at_speed(motion, u, f"{motion.name}@{u:g}"), request)[1] for u in speeds]
    table = schedule_of(speeds, [b["gains"] for b in bodies], names)
    schedule = GainSchedule(tuple(speeds), tuple(ScheduledGain(a, s, tuple(v)) for a, row in table.items()
                                                 for s, v in row.items()))
    scheduled = dataclasses.replace(vehicle, control=dataclasses.replace(control, gains=(), schedule=schedule))
    dense = checked_speeds(speeds)
    from vehstab.pipeline.analysis import analyze

    results = analyze(scheduled, [at_speed(motion, np.array(dense))])
    blocks = [r.to_dict()["closed_loop"] for r in results]
    check = {"speeds": dense, "verdicts": [b["verdict"] for b in blocks],
             "growth_rates": [b["growth_rate"] for b in blocks],
             "unstable_speeds": [u for u, b in zip(dense, blocks) if b["verdict"] != "asymptotically_stable"],
             "worst_margins": worst_margins(dense, blocks)}
    body = {"equilibrium": motion.name, "speeds": speeds, "designs": bodies,
            "schedule": {"speed": speeds, "gains": table}, "check": check}
    return schedule, table, body
