"""``vehstab boundary``: the design answer -- where along a parameter the verdict changes."""

from __future__ import annotations

import math
import sys
from enum import Enum
from typing import Any, Optional

import typer

from vehstab.cli.common import CONFIG_HELP, DEBUG_HELP, EXIT_OK, PARAMETER_HELP, run_guarded
from vehstab.cli.common import Layer, choose_layer, layer_help
from vehstab.errors import ConfigError, NumericalError

LAYER_HELP = layer_help("Whose verdict change to solve for")
SOLVE_HELP = f"The parameter to solve for: {PARAMETER_HELP} Table: docs/sweep.md."


BLOCK_POINTS = 20_000           # bracketing points classified at once (sweep.solve.solve's blocks)


class BoundaryFormat(str, Enum):
    table = "table"
    json = "json"
    csv = "csv"


def default_interval(name: str, base: float, semiaxes: tuple[float, float, float],
                     vehicle: Any = None) -> tuple[float, float]:
    """A search interval when --within is not given (``sweep.solve.default_interval``)."""
    from vehstab.sweep.solve import default_interval as interval

    return interval(name, base, semiaxes, vehicle)


def _interval(text: str, name: str) -> tuple[float, float]:
    parts = text.split(":")
    if name == "angle_deg" and len(parts) == 2:          # the angle rule: bare degrees, or its unit written
        from vehstab.sweep.grid import angles_in_degrees

        parts = angles_in_degrees(text, text, lambda m: ConfigError(f"--within {text!r}: {m}")).split(":")
    try:
        lo, hi = (float(x) for x in parts)
    except ValueError:
        raise ConfigError(f"--within {text!r}: expected LO:HI, two numbers with LO < HI (e.g. 0:3)") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
        raise ConfigError(f"--within {text!r}: expected finite LO < HI for {name}")
    return lo, hi


def _parse_as(spec: str, cfg: Any, motion: Any, option: str, shown: str) -> Any:
    """A grid axis parsed (and validated against this config and motion) by the sweep's
    parser, with errors naming ``option`` and the user's text instead of --grid."""
    from vehstab.sweep.grid import parse_axis

    try:
        return parse_axis(spec, cfg, motion)
    except ConfigError as exc:
        raise ConfigError(exc.message.replace(f"--grid {spec!r}", f"{option} {shown!r}", 1)) from None


def boundary(
    config: str = typer.Argument(..., help=CONFIG_HELP, metavar="CONFIG"),
    solve: str = typer.Option(..., "--solve", "-s", metavar="PARAM", help=SOLVE_HELP),
    equilibrium: Optional[str] = typer.Option(None, "--equilibrium", "-e", metavar="NAME",
                                              help="The config's equilibrium; default: each in turn."),
    layer: Optional[Layer] = typer.Option(None, "--layer", help=LAYER_HELP),
    within: Optional[str] = typer.Option(None, "--within", metavar="LO:HI",
                                         help="Search interval of PARAM (default: a wide range, printed)."),
    over: Optional[str] = typer.Option(None, "--over", metavar="PARAM2=START:STOP:NUM",
                                       help="Trace the threshold as a curve over a second parameter."),
    samples: int = typer.Option(201, "--samples", min=3, max=100_000,
                                help="Grid points for bracketing; changes closer than LO..HI/samples can be missed."),
    rtol: float = typer.Option(1e-9, "--rtol", help="Relative tolerance of each threshold."),
    fmt: BoundaryFormat = typer.Option(BoundaryFormat.table, "--format", "-f", help="table, json or csv."),
    plot: Optional[str] = typer.Option(None, "--plot", metavar="PATH.png",
                                       help="Plot the threshold curve (needs --over)."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
) -> None:
    """Find every value of PARAM where the verdict changes: the smallest CG offset, the critical speed, the spin
    that stabilises a motion.  Each threshold comes with the verdicts on either side and, where one of
    Leonard's theorems (or, in the dissipative layer, a Routh-Hurwitz condition) applies, its closed-form value.

    Examples:

      vehstab boundary configs/triaxial_intermediate.yaml -e sway-slow --solve speed

      vehstab boundary configs/rising_spinning.yaml -e rise-fast --solve spin --within 0:100

      vehstab boundary configs/triaxial_intermediate.yaml -e sway-slow --solve cg_offset --within 0.001:0.3
          --over speed=0.2:2:10 --plot critical_cg.png

      vehstab boundary configs/remus100_finned.yaml --solve hydrodynamics.fins.0.area

      vehstab boundary configs/remus100_finned.yaml -e cruise-1.0 --solve hydrodynamics.fins.0.area
          --over speed=0.25:3:12

    With a hydrodynamics key the dissipative verdict is solved for by default: the fin area, damping or
    speed at which the forced system (fins, damping, holding thrust) turns asymptotically stable.

    An edge where the inputs stop making a vehicle (non-physical, no equilibrium) is a threshold like
    any other (exit 0); where the computation failed at some samples, a note counts them and the command
    exits 3 after its output (docs/boundary.md).
    """

    def body() -> int:
        from vehstab.cli.interrupt import Work, track
        from vehstab.config import load_config
        from vehstab.output.boundary_out import MULTI_WRITERS, WRITERS
        from vehstab.sweep.grid import select_motion

        if not (0 < rtol < 1e-2):
            raise ConfigError(f"--rtol must be in (0, 0.01) (got {rtol:g})")
        if plot is not None and over is None:
            raise ConfigError("--plot draws the threshold as a curve over a second parameter; add --over PARAM2=...")
        if plot is not None:
            from vehstab.cli.outputs import check_outputs
            from vehstab.output.maps import check_plot_path

            check_plot_path(plot)
            check_outputs(config, {"--plot": plot})
        cfg = load_config(config)
        chosen_layer = choose_layer(cfg, layer, "--layer")
        every = equilibrium is None and len(cfg.motions) > 1
        if every and plot is not None:
            raise ConfigError(f"--plot draws one equilibrium's curve; {cfg.source} has {len(cfg.motions)}; "
                              "expected --equilibrium NAME with --plot")
        motions = cfg.motions if every else (select_motion(cfg, equilibrium),)
        work = track(Work(len(motions), "equilibria", [plot]))
        docs, failed = [], []
        for m in motions:
            doc, row_failures = _solve(cfg, m, chosen_layer, solve, within, over, samples, rtol)
            docs.append(doc)
            failed += [f"{m.name}: {text}" if every else text for text in row_failures]
            work.done = len(docs)
        doc = docs[0]
        if plot:
            # Before the data on stdout: a plot that cannot be written leaves stdout empty (exit 2).
            from vehstab.output.boundary_plot import plot_threshold_curves

            plot_threshold_curves(doc, plot)
            work.wrote(plot)
        if every:
            MULTI_WRITERS[fmt.value](docs, sys.stdout)
        else:
            WRITERS[fmt.value](docs[0], sys.stdout)
        if fmt is not BoundaryFormat.table:
            for doc in docs:
                for note in doc["notes"]:
                    typer.echo(f"vehstab: {doc['equilibrium'] + ': ' if every else ''}{note}", err=True)
        if failed:
            more = f" ({len(failed) - 1} more such row{'s' if len(failed) > 2 else ''})" if len(failed) > 1 else ""
            raise NumericalError(f"{failed[0]}{more}; the output holds every threshold found")
        return EXIT_OK

    run_guarded(body, debug)


def _solve(cfg: Any, motion: Any, layer: Any, solve: str, within: Optional[str], over: Optional[str],
           samples: int, rtol: float) -> tuple[dict, list[str]]:
    """The boundary document of one equilibrium: parse --solve/--over against it, pick the
    interval, find the thresholds (``sweep.solve``, which ``vehstab.find_thresholds`` shares);
    and where the computation failed at bracketing samples, the sentence of each such row."""
    from vehstab.output.boundary_out import boundary_document
    from vehstab.stability.layers import present_layers
    from vehstab.sweep import solve as solver

    param = solver.solved_parameter(cfg, motion, solve, shown=solve)
    over_axis = None
    if over is not None:
        over_axis = _parse_as(over, cfg, motion, "--over", over)
        if over_axis.name == solve:
            raise ConfigError(f"--over {over!r}: the second parameter must differ from --solve {solve!r}")
    lo, hi = solver.search_interval(cfg, motion, param, _interval(within, solve) if within else None, shown=within)
    rows = solver.solve(cfg, motion, layer.name, param, lo, hi, over_axis, samples, rtol, shown=over,
                        block_points=BLOCK_POINTS)
    doc = boundary_document(cfg, motion, param, lo, hi, over_axis, rows, rtol, samples,
                            layer=layer.name if len(present_layers(cfg.vehicle)) > 1 else None)
    note = solver.coarse_step_note(solve, param, param.value_in(cfg.vehicle, motion), lo, hi, samples,
                                   cfg.vehicle.semiaxes)
    if note:
        doc["notes"].append(note)
    from vehstab.output.boundary_out import failed_note

    failed = [failed_note(f, param, over_axis, q, short=True) for row, q in zip(rows, over_axis.values if over_axis else [None])
              for f in row.failed]
    return doc, failed
