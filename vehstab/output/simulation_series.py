"""The time series of ``vehstab simulate -o FILE``: every sample of every run, SI units.

Columns (docs/simulate.md, "Time series"), in this order, those a run has:

* ``run``, the motion's name (CSV and JSONL; in netCDF each run is a group of that name);
* ``t`` (s) and ``deviation``, the scaled distance |mu - mu_e|_d that the verdict reads;
* ``u v w`` (m/s) and ``p q r`` (rad/s), the body velocities;
* ``Pi1 Pi2 Pi3`` (kg m^2/s), ``P1 P2 P3`` (kg m/s) and, in the 9-D model, ``Gamma1 Gamma2
  Gamma3``: the state the equations are written in;
* with a controller: its extra states (``psi`` rad, ``z`` m, ``int_psi`` rad s, ...), then
  per actuator the applied ``command_NAME`` and the law's ``demand_NAME`` before clipping
  (rad for a fin, the torque actuator's unit of command otherwise), and per stepped
  signal its ``response_SIGNAL`` and ``target_SIGNAL``.
"""

from __future__ import annotations

import csv
import json
import math
import os
from typing import IO, Any, Sequence

import numpy as np

from vehstab.errors import ConfigError
from vehstab.output.atomic import atomic_path, open_output
from vehstab.physics.control import signal_unit
from vehstab.simulation.result import SimulationResult

Column = tuple[str, str, np.ndarray]
SUFFIXES = {".csv": "csv", ".jsonl": "jsonl", ".nc": "netcdf"}
_VELOCITY = (("u", "m/s"), ("v", "m/s"), ("w", "m/s"), ("p", "rad/s"), ("q", "rad/s"), ("r", "rad/s"))
_STATE = (("Pi", "kg m^2/s"), ("P", "kg m/s"), ("Gamma", "1"))


def series_format(path: str) -> str:
    """The format ``path``'s extension names; ConfigError for any other."""
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in SUFFIXES:
        raise ConfigError(f"--output: unsupported file type (got {os.path.basename(path)!r}); expected a name "
                          f"ending in {', '.join(SUFFIXES)} for the time series")
    return SUFFIXES[suffix]


def series_columns(run: SimulationResult) -> list[Column]:
    """(name, unit, values (K,)) of every column of ``run`` (module docstring)."""
    traj = run.trajectory
    if traj is None:
        return []
    cols: list[Column] = [("t", "s", traj.time), ("deviation", "1", traj.deviation)]
    if traj.velocity is not None:
        cols += [(name, unit, traj.velocity[:, k]) for k, (name, unit) in enumerate(_VELOCITY)]
    n = 9 if run.model == "leonard-9" else 6
    for block, (name, unit) in enumerate(_STATE[:n // 3]):
        cols += [(f"{name}{i + 1}", unit, traj.state[:, 3 * block + i]) for i in range(3)]
    loop = run.closed_loop
    if loop is not None:
        extra, units = loop.summary.get("extra_states") or [], loop.summary.get("extra_state_units") or {}
        cols += [(name, units.get(name, ""), traj.state[:, n + k]) for k, name in enumerate(extra)]
        for k, (name, kind, _) in enumerate(loop.actuators):
            unit = "rad" if kind == "fin" else "1"
            if loop.commands is not None:
                cols.append((f"command_{name}", unit, loop.commands[:, k]))
            if loop.demand is not None:
                cols.append((f"demand_{name}", unit, loop.demand[:, k]))
        for signal, response in loop.responses.items():
            cols.append((f"response_{signal}", signal_unit(signal), response))
            cols.append((f"target_{signal}", signal_unit(signal), np.full(len(traj.time), loop.targets[signal])))
    return cols


def _number(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _rows(runs: Sequence[SimulationResult]) -> tuple[list[str], list[list[Any]]]:
    """One header over every run's columns (a column a run lacks is empty there) and the rows."""
    names: list[str] = []
    per_run = []
    for run in runs:
        cols = series_columns(run)
        per_run.append((run.name, cols))
        names += [name for name, _, _ in cols if name not in names]
    rows = []
    for name, cols in per_run:
        by_name = {c: values for c, _, values in cols}
        length = len(cols[0][2]) if cols else 0
        for i in range(length):
            rows.append([name, *(_number(float(by_name[c][i])) if c in by_name else None for c in names)])
    return ["run", *names], rows


def _write_csv(runs: Sequence[SimulationResult], stream: IO[str]) -> None:
    header, rows = _rows(runs)
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(header)
    writer.writerows([["" if v is None else v for v in row] for row in rows])


def _write_jsonl(runs: Sequence[SimulationResult], stream: IO[str]) -> None:
    header, rows = _rows(runs)
    for row in rows:
        stream.write(json.dumps(dict(zip(header, row)), allow_nan=False) + "\n")


def _write_netcdf(runs: Sequence[SimulationResult], path: str) -> None:
    import xarray as xr

    with atomic_path(path) as tmp:
        mode = "w"
        for run in runs:
            cols = series_columns(run)
            time = cols[0][2]
            data = {name: ("t", values, {"units": unit}) for name, unit, values in cols[1:]}
            ds = xr.Dataset(data, coords={"t": ("t", time, {"units": "s"})},
                            attrs={"run": run.name, "model": run.model, "verdict": run.verdict or "",
                                   "consistent": int(run.consistent)})
            ds.to_netcdf(tmp, mode=mode, group=run.name, engine="netcdf4")
            mode = "a"


def write_series(runs: Sequence[SimulationResult], path: str) -> None:
    """Every sample of ``runs`` to ``path``, in the format its extension names."""
    form = series_format(path)
    if form == "netcdf":
        _write_netcdf(runs, path)
        return
    with open_output(path) as stream:
        (_write_csv if form == "csv" else _write_jsonl)(runs, stream)
