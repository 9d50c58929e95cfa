"""``vehstab robust``: how likely a steady motion is stable when its coefficients are uncertain,
the worst case in the box, and which coefficient matters most."""

from __future__ import annotations

import sys
import time
from enum import Enum
from typing import List, Optional

import typer

from vehstab.cli.common import (CONFIG_HELP, DEBUG_HELP, EXIT_FAIL_ON, EXIT_OK, PARAMETER_HELP, Layer, choose_layer,
                                layer_help, points_progress, run_guarded)

UNCERTAIN_HELP = ("An uncertain parameter (repeatable): PARAM=LOW:HIGH (uniform), PARAM=±P% (uniform within P % "
                  "of the config's value; +-P% too) or PARAM=N(MEAN,SD) (normal, truncated to the model's valid "
                  "range and to MEAN ± 4 SD). Adds to (and overrides by name) the config's uncertainty: key. PARAM: "
                  f"{PARAMETER_HELP} Also control.actuators.N.servo.bandwidth|damping.")


class RobustFormat(str, Enum):
    table = "table"
    json = "json"


class RobustFailOn(str, Enum):
    unstable = "unstable"
    inconclusive = "inconclusive"


def robust(
    config: str = typer.Argument(..., help=CONFIG_HELP, metavar="CONFIG"),
    uncertain: Optional[List[str]] = typer.Option(None, "--uncertain", "-u", metavar="PARAM=SPEC", help=UNCERTAIN_HELP),
    equilibrium: Optional[str] = typer.Option(None, "--equilibrium", "-e", metavar="NAME",
                                              help="The config's equilibrium to analyse (needed when it has several)."),
    samples: int = typer.Option(4096, "--samples", "-n", metavar="N",
                                help="Scrambled Sobol samples (rounded up to a power of 2, and said)."),
    seed: int = typer.Option(0, "--seed", metavar="S", help="Seed of the scrambling: the same seed, the same samples "
                                                             "and the same answer on every machine."),
    layer: Optional[Layer] = typer.Option(None, "--layer", help=layer_help("Whose verdict is sampled")),
    fmt: RobustFormat = typer.Option(RobustFormat.table, "--format", "-f", help="A table, or JSON (docs/json.md)."),
    plot: Optional[str] = typer.Option(None, "--plot", metavar="PATH.png|.svg",
                                       help="Also draw the tornado and the distribution of the growth rate."),
    fail_on: Optional[RobustFailOn] = typer.Option(None, "--fail-on", metavar="OUTCOME",
                                                   help="Exit 1 when any sample or the worst case is unstable "
                                                        "(unstable), or unstable or inconclusive (inconclusive): a "
                                                        "CI gate."),
    workers: Optional[int] = typer.Option(None, "--workers", metavar="N",
                                          help="Run the samples on a local Dask cluster of N worker processes."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", metavar="ADDRESS",
                                            help="Run the samples on an existing Dask cluster, e.g. tcp://host:8786."),
    chunk_size: int = typer.Option(50_000, "--chunk-size", metavar="N", help="Samples per chunk (bounds memory)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar and no summary line on stderr."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
) -> None:
    """Probability of each verdict over uncertain parameters, the worst case, and the sensitivities.

    Samples the box with scrambled Sobol points on the sweep's engine, reports each verdict's
    probability with a 95 % interval, searches locally from the worst samples for the largest
    growth rate (re-analysed there: a counterexample you can put in a config and analyze), and
    ranks the parameters by the exact derivative of the growth rate and by the effect of their
    ranges (a tornado).  A run that finds no instability is evidence, not a proof.

    Examples:

      vehstab robust configs/remus100_finned.yaml -e cruise-1.0 -u hydrodynamics.fins.0.lift_slope=±25%
      -u hydrodynamics.fins.1.lift_slope=±25% -u 'hydrodynamics.derivatives.X_u|u|=±25%'

      vehstab robust configs/remus100_autopilot.yaml -e cruise-1.0 -u 'control.gains.rudder.psi=N(0.8,0.1)'
      --samples 65536 --workers 2 -f json --fail-on unstable
    """

    def body() -> int:
        from vehstab.config import load_config
        from vehstab.robust import build_box, robust_analysis, sample_count
        from vehstab.sweep.chunks import ChunkBounds
        from vehstab.sweep.engine import open_engine
        from vehstab.sweep.grid import select_motion

        cfg = load_config(config)
        motion = select_motion(cfg, equilibrium)
        box = build_box(cfg, motion, uncertain or [])
        chosen = choose_layer(cfg, layer, "--layer")
        count = sample_count(samples)
        ChunkBounds(count, chunk_size)                       # checks --chunk-size before any work
        if plot:
            from vehstab.cli.outputs import check_outputs
            from vehstab.output.maps import check_plot_path

            check_plot_path(plot)
            check_outputs(config, {"--plot": plot})
        from vehstab.cli.sweep import cap_workers

        progress = points_progress("robust", quiet, rate=False)
        task = progress.add_task("robust", total=count) if progress else None
        t0 = time.perf_counter()
        with open_engine(cap_workers(workers), scheduler) as engine:
            if progress:
                progress.start()
            try:
                result = robust_analysis(cfg.vehicle, motion, box, chosen, count, seed, engine, chunk_size, samples,
                                         (lambda n: progress.update(task, advance=n)) if progress else None)
            finally:
                if progress:
                    progress.stop()
        doc = result.to_dict()
        from vehstab.output.robust_out import write_robust

        write_robust(doc, fmt.value, sys.stdout)
        sys.stdout.flush()                                   # the data before the summary line
        if plot:
            from vehstab.output.robust_plot import plot_robust

            plot_robust(doc, result.samples.growth, plot)
        if not quiet:
            extra = f"; wrote {plot}" if plot else ""
            typer.echo(f"vehstab: {count:,} samples in {time.perf_counter() - t0:.2f} s ({engine.name} engine){extra}",
                       err=True)
        failed = fail_on is not None and (result.counterexample or (
            fail_on is RobustFailOn.inconclusive and result.stable_count < result.count))
        return EXIT_FAIL_ON if failed else EXIT_OK

    run_guarded(body, debug)
