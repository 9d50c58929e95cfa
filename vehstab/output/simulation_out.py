"""Writers for ``vehstab simulate``: the JSON document and the per-run tables."""

from __future__ import annotations

from typing import IO, Any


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
    from rich.console import Console
    from rich.table import Table

    from vehstab.output.table import VERDICT_STYLE

    console = Console(file=stream, highlight=False, soft_wrap=False, width=None if stream.isatty() else 120)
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
        t.add_row("max amplification", _g(r["max_amplification"]))
        if "thrust" in r:
            t.add_row("holding thrust, torque", f"({', '.join(_g(x) for x in r['thrust'])}) N, "
                                                f"({', '.join(_g(x) for x in r['torque'])}) N m (body-fixed)")
        t.add_row("energy drift", _g(r["energy_drift"], ".2e"))
        cas = ", ".join(f"{k} {_g(v, '.2e')}" for k, v in r["casimir_drifts"].items())
        t.add_row("Casimir drift", f"{_g(r['max_casimir_drift'], '.2e')} ({cas})")
        where = "on" if r["on_level_set"] else "off"
        t.add_row("start", f"perturbation {_g(r['perturbation'])} {where} the Casimir level set, seed {r['seed']}; "
                           f"scaled deviation {_g(r['initial_deviation'], '.3g')}")
        t.add_row("time", f"{_g(r['final_time'])} s of {_g(r['duration'])} s"
                          + (" (stopped early)" if r["stopped_early"] else ""))
        if r["notes"]:
            t.add_row("notes", "\n".join(f"• {n}" for n in r["notes"]))
        console.print(t)
