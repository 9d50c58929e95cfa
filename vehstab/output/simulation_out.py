"""Writers for ``vehstab simulate``: the JSON document and the per-run tables."""

from __future__ import annotations

import math
from typing import IO, Any

from vehstab.physics.control import signal_unit
from vehstab.physics.forces import VELOCITY_NAMES


def simulation_document(vehicle: dict[str, Any], runs: list[dict[str, Any]], notes: tuple[str, ...],
                        source: str) -> dict[str, Any]:
    """The whole run as one JSON-ready dict: ``{"schema_version": 1, "vehicle": ..., "runs": [...]}``."""
    from vehstab.version import __version__
    from vehstab.simulation import SCHEMA_VERSION
    from vehstab.report.result import finite_or_none

    return finite_or_none({"schema_version": SCHEMA_VERSION, "vehstab_version": __version__, "source": source,
                           "vehicle": vehicle, "notes": list(notes), "runs": runs})


def _g(x: Any, fmt: str = ".4g") -> str:
    return "—" if x is None else format(x, fmt)


def write_simulation_table(document: dict[str, Any], stream: IO[str]) -> None:
    """One small rich table per run."""
    from rich.table import Table

    from vehstab.output.console import console_width, table_console
    from vehstab.output.table import VERDICT_STYLE

    console = table_console(stream, console_width(stream, 120), soft_wrap=False)
    console.print(f"[bold]Vehicle:[/bold] {document['vehicle'].get('name') or '(unnamed)'}")
    for note in document["notes"]:
        console.print(f"[dim]note: {note}[/dim]")
    for r in document["runs"]:
        t = Table(title=f"{r['name']} ({r['model']})", title_justify="left", show_header=False)
        t.add_column("quantity", style="bold")
        t.add_column("value", overflow="fold")
        style = VERDICT_STYLE.get(r["verdict"], "red")
        t.add_row("verdict", f"[{style}]{r['verdict']}[/]")
        mark = "[bold green]yes[/]" if r["consistent"] else "[bold red]NO[/]"
        t.add_row("consistent", f"{mark}: {r['consistency_note']}")
        t.add_row("growth rate: spectral, fitted",
                  f"{_g(r['spectral_growth_rate'])} 1/s, {_g(r['fitted_growth_rate'])} 1/s")
        peaks = _peaks(r.get("peak_deviation") or {}, (r.get("closed_loop") or {}).get("extra_state_units") or {})
        if peaks:
            t.add_row("peak deviation", peaks)
        t.add_row("max amplification", f"{_g(r['max_amplification'])} (of the scaled deviation)")
        if "thrust" in r:
            t.add_row("holding thrust, torque", f"({', '.join(_g(x) for x in r['thrust'])}) N, "
                                                f"({', '.join(_g(x) for x in r['torque'])}) N m (body-fixed)")
        loop = r.get("closed_loop")
        shaped = loop is not None and loop["energy"] != "H"
        t.add_row("energy drift (H_c)" if shaped else "energy drift", _g(r["energy_drift"], ".2e"))
        if shaped:
            t.add_row("H change (not conserved)", f"{_g(loop['hamiltonian_drift'], '.2e')} (the shaping torque's work)")
        cas = ", ".join(f"{k} {_g(v, '.2e')}" for k, v in r["casimir_drifts"].items())
        t.add_row("Casimir drift", f"{_g(r['max_casimir_drift'], '.2e')} ({cas})")
        if loop is not None:
            _closed_loop_rows(t, loop)
        where = "on" if r["on_level_set"] else "off"
        if loop is not None and loop["steps"] and not r["perturbation"]:
            t.add_row("start", f"on the motion, the set-point stepped; scaled deviation from where the linear loop "
                               f"settles {_g(r['initial_deviation'], '.3g')}")
        else:
            t.add_row("start", f"perturbation {_g(r['perturbation'])} {where} the Casimir level set, seed "
                               f"{r['seed']}; scaled deviation {_g(r['initial_deviation'], '.3g')}")
        t.add_row("time", f"{_g(r['final_time'])} s of {_g(r['duration'])} s"
                          + (" (stopped early)" if r["stopped_early"] else ""))
        if r["notes"]:
            t.add_row("notes", "\n".join(f"• {n}" for n in r["notes"]))
        console.print(t)


def _peaks(peaks: dict[str, float], units: dict[str, str]) -> str:
    """The peak |x(t) - x_e| of each velocity and extra state (``units``: the extra states'
    SI units), angles in deg, those above 1e-12 of the largest velocity one (the rest are
    round-off of a decoupled plane)."""
    units = {**{name: signal_unit(name) for name in VELOCITY_NAMES}, **units}
    scale = max((peaks.get(name, 0.0) for name in VELOCITY_NAMES), default=0.0)
    parts = []
    for name, value in peaks.items():
        unit = units.get(name, "")
        if "rad" in unit:
            unit, value = unit.replace("rad", "deg"), math.degrees(value)
        if value > 1e-12 * scale:
            parts.append(f"{name} {_g(value, '.3g')}{' ' + unit if unit else ''}")
    return ", ".join(parts)


def _closed_loop_rows(t: Any, loop: dict[str, Any]) -> None:
    """The closed loop's rows: its case, extra states, commands, shaping torque and steps."""
    extra = ", ".join(loop["extra_states"]) or "none"
    t.add_row("closed loop", f"{loop['case']}; extra states: {extra}")
    for c in loop["commands"]:
        unit, limit = c["unit"], c["limit"]
        bound = "no limit" if limit is None else f"limit {_g(limit)} {unit}"
        demand = "" if c["peak_demand"] == c["peak_command"] else f" (the law asked {_g(c['peak_demand'])} {unit})"
        t.add_row(f"command {c['actuator']}", f"peak {_g(c['peak_command'])} {unit}{demand}, {bound}, saturated "
                                             f"{_g(100 * c['saturated_fraction'], '.3g')}% of the run")
    if loop["shaping_torque_peak"] is not None:
        t.add_row("shaping torque", f"peak |T| {_g(loop['shaping_torque_peak'])} N m")
    for s in loop["steps"]:
        unit = s["unit"]
        settling = "not settled" if s["settling_time"] is None else f"{_g(s['settling_time'])} s"
        offset = "" if s["integral_action"] else " (no integral action: a steady offset)"
        peaks = ", ".join(f"{name} {_g(v)} {'N m' if _torque(loop, name) else 'deg'}"
                          for name, v in s["peak_command"].items())
        t.add_row(f"step {s['signal']}", f"{_g(s['step'])} {unit}: final error {_g(s['final_error'], '.3g')} "
                                         f"{unit}{offset}, overshoot {_g(s['overshoot_percent'], '.3g')}%, 2% "
                                         f"settling {settling}; peak command {peaks or '—'}")


def _torque(loop: dict[str, Any], actuator: str) -> bool:
    return any(c["actuator"] == actuator and c["kind"] == "torque" for c in loop["commands"])
