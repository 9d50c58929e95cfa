"""``vehstab simulate``: integrate the nonlinear equations from a perturbed steady motion."""

from __future__ import annotations

import sys
from enum import Enum
from pathlib import Path
from typing import IO, Any, List, Optional

import typer

from vehstab.cli.common import CONFIG_HELP, DEBUG_HELP, EXIT_OK, run_guarded
from vehstab.errors import ConfigError

PLOT_SUFFIXES = (".png", ".pdf", ".svg")


class SimulateFormat(str, Enum):
    table = "table"
    json = "json"


def simulation_document(vehicle: dict[str, Any], runs: list[dict[str, Any]], notes: tuple[str, ...],
                        source: str) -> dict[str, Any]:
    """The whole run as one JSON-ready dict: ``{"schema_version": 1, "vehicle": ..., "runs": [...]}``."""
    from vehstab import __version__
    from vehstab.simulation import SCHEMA_VERSION
    from vehstab.stability.result import finite_or_none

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


def _check_plot_path(plot: Optional[Path]) -> None:
    if plot is None:
        return
    if plot.suffix.lower() not in PLOT_SUFFIXES:
        raise ConfigError(f"--plot: unsupported file type (got {plot.name!r}); expected a name ending in "
                          f"{', '.join(PLOT_SUFFIXES)}")
    if not plot.parent.is_dir():
        raise ConfigError(f"--plot: directory does not exist (got {str(plot.parent)!r})")


def simulate(
    config: str = typer.Argument(..., help=CONFIG_HELP, metavar="CONFIG"),
    equilibrium: Optional[List[str]] = typer.Option(
        None, "--equilibrium", "-e", metavar="NAME",
        help="Simulate only this equilibrium (repeatable); default: every equilibrium in the file."),
    perturbation: float = typer.Option(1e-3, help="Relative size of the initial perturbation in scaled "
                                                  "coordinates, in (0, 0.1]."),
    duration: Optional[float] = typer.Option(None, help="Length of each run in s; default: from the spectrum "
                                                        "(8 e-folding times if unstable, else 50 periods)."),
    seed: int = typer.Option(0, help="Seed of the random perturbation direction."),
    on_level_set: bool = typer.Option(True, "--on-level-set/--off-level-set",
                                      help="Project the perturbed start back onto the Casimir level set."),
    fmt: SimulateFormat = typer.Option(SimulateFormat.table, "--format", "-f",
                                       help="table for people, json (one document on stdout) for scripts."),
    plot: Optional[Path] = typer.Option(None, "--plot", metavar="PATH.png",
                                        help="Also save deviation against time as a plot (.png, .pdf, .svg)."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
) -> None:
    """Integrate the full nonlinear equations from a perturbed steady motion and check its verdict.

    Exit 0 whenever the runs complete, consistent or not; read "consistent" in the output.

    Examples:

      vehstab simulate configs/remus100.yaml -e cruise-1.0 --perturbation 1e-6

      vehstab simulate configs/remus100.yaml -e rest --plot rest.png

      vehstab simulate configs/remus100.yaml --format json | jq '.runs[] | {name, consistent}'
    """

    def body() -> int:
        from vehstab.cli.analyze import select_motions
        from vehstab.config import load_config
        from vehstab.output.json_out import write_json
        from vehstab.physics.mass_properties import mass_properties
        from vehstab.simulation import AMPLIFICATION_BOUND, simulate as run_simulation, validate_settings
        from vehstab.stability.result import vehicle_dict

        try:
            validate_settings(perturbation, duration)
        except ConfigError as exc:
            raise ConfigError(f"--{exc.key_path}: {exc.message}") from None
        _check_plot_path(plot)
        cfg = load_config(config)
        motions = select_motions(cfg, equilibrium, None, None, None)
        runs = [run_simulation(cfg.vehicle, m, perturbation, duration, seed, on_level_set) for m in motions]
        document = simulation_document(vehicle_dict(cfg.vehicle, mass_properties(cfg.vehicle)),
                                       [r.to_dict() for r in runs], cfg.notes, cfg.source)
        if fmt is SimulateFormat.json:
            write_json(document, sys.stdout)
        else:
            write_simulation_table(document, sys.stdout)
        if plot is not None:
            from vehstab.output.simulation_plot import write_simulation_plot

            write_simulation_plot(runs, plot, cfg.vehicle.name, AMPLIFICATION_BOUND)
            typer.echo(f"vehstab: wrote {plot}", err=True)
        return EXIT_OK

    run_guarded(body, debug)
