"""What a sweep row carries of the closed loop beyond its verdict and growth rate
(docs/sweep.md): the deciding mode's name and loop, and per loop the margins.

A mode's name is written as a word of a codebook fixed by the vehicle (``mode_codebook``), so
that it travels through the sweep's integer-coded columns, its resume files and netCDF (a CF
flag variable whose ``legend`` lists every name): every body label ``modes.mode_names`` can
give (each non-empty set of DOFs, joined in SNAME order), then the groups of the controller's
extra states.  Code -1 is "none" (an error, or a conservative loop, which has no forced
modes).
"""

from __future__ import annotations

from itertools import combinations
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.control import Control
from vehstab.stability.closed_loop.modes import state_group
from vehstab.stability.modes.modes import DOF_NAMES
from vehstab.stability.protocol import Column

Array = NDArray[np.float64]


def mode_codebook(control: Control) -> tuple[str, ...]:
    """Every name a closed-loop mode of this controller can have, in a fixed order."""
    body = ["-".join(DOF_NAMES[k] for k in chosen) for size in range(1, 7) for chosen in combinations(range(6), size)]
    extra = list(dict.fromkeys(state_group(s) for s in control.extra_states))
    return tuple(body + extra)


def _coded(words: tuple[str, ...], field: str) -> Any:
    lookup = {w: k for k, w in enumerate(words)}

    def get(result: Any) -> NDArray[np.int8]:
        names = getattr(result, field)
        if names is None:
            return np.full(len(result.verdict), -1, np.int8)
        return np.array([lookup.get(n, -1) if isinstance(n, str) else -1 for n in names], np.int8)
    return get


def mode_columns(control: Control) -> tuple[Column, ...]:
    """``closed_loop_mode`` and ``closed_loop_mode_loop``: the mode that sets the growth rate
    (the slowest decay, or the growth) and the actuator loop that carries it; none without
    loops (energy shaping alone names no mode: its stable loop is conservative)."""
    if not control.controlled:
        return ()
    names = mode_codebook(control)
    loops = tuple(control.actuators[a].name for a in control.controlled)
    return (Column("closed_loop_mode", "form", _coded(names, "mode"),
                   {"comment": "the closed-loop mode that sets the growth rate (docs/autopilot.md, "
                               "\"Closed-loop modes\")"}, dict(enumerate(names)), "none"),
            Column("closed_loop_mode_loop", "form", _coded(loops, "mode_loop"),
                   {"comment": "the actuator loop that carries closed_loop_mode (the largest share of "
                               "d lambda / d gain scale); none where no loop moves it"}, dict(enumerate(loops)),
                   "none"))


def _margins_field(name: str, field: str) -> Any:
    def get(result: Any) -> Array:
        margins = result.margins.get(name)
        return np.full(len(result.verdict), np.nan) if margins is None else np.asarray(getattr(margins, field))
    return get


def phase_margin_frequency(margins: Any) -> Array:
    """(N,) the crossover whose phase margin is the loop's (the first such, ascending), rad/s."""
    phases, crossings = np.asarray(margins.phase_margins), np.asarray(margins.crossovers)
    margin = np.asarray(margins.phase_margin)
    if crossings.ndim < 2 or crossings.shape[1] == 0:
        return np.full(margin.shape, np.nan)
    at = phases == margin[:, None]
    first = np.argmax(at, axis=-1)
    return np.where(at.any(axis=-1), crossings[np.arange(len(margin)), first], np.nan)


def _frequency(name: str) -> Any:
    def get(result: Any) -> Array:
        margins = result.margins.get(name)
        return np.full(len(result.verdict), np.nan) if margins is None else phase_margin_frequency(margins)
    return get


def loop_margin_columns(name: str) -> tuple[Column, ...]:
    """Beside a loop's gain and phase margins: its delay margin, balanced disk margin and the
    crossover frequency that sets its phase margin."""
    return (Column(f"{name}_delay_margin", "float", _margins_field(name, "delay_margin"),
                   {"long_name": f"delay margin of the {name} loop (min over crossovers of PM / w)", "units": "s"}),
            Column(f"{name}_disk_margin", "float", _margins_field(name, "disk_alpha"),
                   {"long_name": f"balanced disk margin alpha of the {name} loop", "units": "1"}),
            Column(f"{name}_phase_margin_frequency", "float", _frequency(name),
                   {"long_name": f"gain-crossover frequency that sets the {name} loop's phase margin",
                    "units": "rad/s"}))
