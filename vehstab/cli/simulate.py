"""``vehstab simulate``: integrate the nonlinear equations from a perturbed steady motion."""

from __future__ import annotations

import sys
from enum import Enum
from pathlib import Path
from typing import List, Optional

import typer

from vehstab.cli.common import CONFIG_HELP, DEBUG_HELP, EXIT_OK, run_guarded
from vehstab.errors import ConfigError

PLOT_SUFFIXES = (".png", ".pdf", ".svg")


class SimulateFormat(str, Enum):
    table = "table"
    json = "json"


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
    perturbation: Optional[float] = typer.Option(
        None, help="Relative size of the initial perturbation in scaled coordinates, in (0, 0.1]; default: "
                   "1e-7 if the motion is unstable (room to fit the growth rate), else 1e-3."),
    duration: Optional[float] = typer.Option(
        None, help="Length of each run in s; default: from the spectrum (to the end of the linear regime "
                   "if unstable, else 50 periods of the slowest time scale, beats included)."),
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

      vehstab simulate configs/remus100.yaml -e cruise-1.0

      vehstab simulate configs/remus100.yaml -e rest --plot rest.png

      vehstab simulate configs/remus100.yaml --format json | jq '.runs[] | {name, consistent}'
    """

    def body() -> int:
        from vehstab.cli.analyze import select_motions
        from vehstab.config import load_config
        from vehstab.output.json_out import write_json
        from vehstab.output.simulation_out import simulation_document, write_simulation_table
        from vehstab.physics.mass_properties import mass_properties
        from vehstab.simulation import AMPLIFICATION_BOUND, simulate as run_simulation, validate_settings
        from vehstab.report.result import vehicle_dict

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
