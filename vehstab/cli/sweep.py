"""``vehstab sweep``: classify one steady motion over a Cartesian grid of parameters."""

from __future__ import annotations

import sys
import time
from enum import Enum
from typing import Any, List, Optional

import typer

from vehstab.cli.common import (CONFIG_HELP, DEBUG_HELP, EXIT_FAIL_ON, EXIT_OK, PARAMETER_HELP, FailOn, Layer,
                                checked_fail_on, choose_layer, fail_on_help, fail_on_matched, layer_help,
                                output_format, points_progress, run_guarded)
from vehstab.errors import ConfigError, NumericalError

GRID_HELP = ("One axis of the grid (repeatable): PARAM=START:STOP:NUM (inclusive, like linspace, each value the "
             f"decimal it names) or PARAM=v1,v2,...  PARAM: {PARAMETER_HELP} Table: docs/sweep.md.")


MAX_GRIDDED_POINTS = 100_000_000
MAX_SWEEP_POINTS = 1_000_000_000      # sweep.chunks.MAX_SWEEP_POINTS, without importing numpy at start-up
LAYER_HELP = layer_help("Whose verdicts --plot colours and --fail-on checks")


class SweepFormat(str, Enum):
    jsonl = "jsonl"
    csv = "csv"
    netcdf = "netcdf"
    table = "table"


SWEEP_SUFFIXES = {".jsonl": SweepFormat.jsonl, ".csv": SweepFormat.csv, ".nc": SweepFormat.netcdf}


def _summary(counts: dict[str, dict[str, int]], n: int, seconds: float, engine: str, outputs: list[str],
             resumed_from: int = 0) -> str:
    """The closing line: each layer's verdict counts (the first layer's unlabelled)."""
    if resumed_from:
        run = n - resumed_from
        return (f"vehstab: swept {n:,} points, {run:,} of them in this run ({resumed_from:,} before it), in "
                f"{seconds:.2f} s ({run / max(seconds, 1e-9):,.0f} points/s, {engine} engine): "
                + _summary(counts, n, seconds, engine, outputs).split(" engine): ", 1)[1])
    tallies = [", ".join(f"{c:,} {name}" for name, c in words.items() if c) for words in counts.values()]
    parts = "; ".join([tallies[0], *(f"{layer}: {t}" for layer, t in zip(list(counts)[1:], tallies[1:]))])
    where = f"; wrote {', '.join(outputs)}" if outputs else ""
    return (f"vehstab: swept {n:,} points in {seconds:.2f} s ({n / max(seconds, 1e-9):,.0f} points/s, "
            f"{engine} engine): {parts}{where}")


def sweep(
    config: str = typer.Argument(..., help=CONFIG_HELP, metavar="CONFIG"),
    grid: List[str] = typer.Option(..., "--grid", "-g", metavar="PARAM=START:STOP:NUM", help=GRID_HELP),
    equilibrium: Optional[str] = typer.Option(None, "--equilibrium", "-e", metavar="NAME",
                                              help="The config's equilibrium to sweep (needed when it has several)."),
    fmt: Optional[SweepFormat] = typer.Option(None, "--format", "-f",
                                              help="Rows as jsonl or csv, a netcdf grid (needs --output), or a "
                                                   "table. Default: the one --output's extension names (.jsonl, "
                                                   ".csv, .nc), else table on a terminal, else jsonl."),
    output: Optional[str] = typer.Option(None, "--output", "-o", metavar="PATH",
                                         help="Write here (atomically) instead of stdout."),
    resume: bool = typer.Option(False, "--resume",
                                help="Keep the rows of an interrupted --output run beside PATH, and continue such "
                                     "a run of the same command from its last complete chunk (jsonl and csv)."),
    plot: Optional[str] = typer.Option(None, "--plot", metavar="PATH.png|.svg",
                                       help="Also draw a stability map (1 or 2 free parameters)."),
    layer: Optional[Layer] = typer.Option(None, "--layer", help=LAYER_HELP),
    fail_on: Optional[List[FailOn]] = typer.Option(None, "--fail-on", metavar="VERDICT",
                                                   help=fail_on_help("grid point")),
    plot_slice: Optional[List[str]] = typer.Option(None, "--plot-slice", metavar="PARAM=VALUE",
                                                   help="Fix a swept parameter at its nearest grid value for "
                                                        "--plot (repeatable)."),
    workers: Optional[int] = typer.Option(None, "--workers", metavar="N",
                                          help="Run on a local Dask cluster of N worker processes."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", metavar="ADDRESS",
                                            help="Run on an existing Dask cluster, e.g. tcp://host:8786."),
    chunk_size: int = typer.Option(50_000, "--chunk-size", metavar="N",
                                   help="Grid points per chunk (bounds memory: about 10 kB a point)."),
    allow_large: bool = typer.Option(False, "--allow-large",
                                     help=f"Run a grid of more than {MAX_SWEEP_POINTS:,} points (refused otherwise, "
                                          "with the time it would take)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar and no summary line on stderr."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
) -> None:
    """Sweep one steady motion over a grid of parameters; one row (or grid cell) per point.

    Examples:

      vehstab sweep configs/triaxial_intermediate.yaml -e sway-slow --grid speed=0:2:201

      vehstab sweep configs/triaxial_intermediate.yaml -e sway-slow --grid cg_offset=0.005:0.1:96
      --grid speed=0:2:101 --format netcdf -o map.nc --plot map.png

      vehstab sweep configs/remus100.yaml -e cruise-1.0 --grid speed=0:3:1000000 -f csv -o remus.csv
      --workers 4

      vehstab sweep configs/remus100_finned.yaml -e cruise-1.0 --grid hydrodynamics.fins.0.area=0:0.03:61
      --grid speed=0.1:3:59 --plot fin_map.png

      vehstab sweep configs/remus100_autopilot.yaml -e cruise-0.5 --grid speed=0.3:0.6:7
      --grid control.gains.rudder.psi=0.2,0.8,3 -f csv

      vehstab sweep configs/remus100_autopilot.yaml -e cruise-1.0 --grid speed=0.6:1.5:10 -o rows.csv
      --fail-on unstable --fail-on inconclusive

    With a hydrodynamics key, each row also gets dissipative_verdict and dissipative_growth_rate
    (1/s), the verdict of the forced system; without it the rows are exactly Leonard's. With a
    control key, closed_loop_verdict and closed_loop_growth_rate, closed_loop_mode (the named
    mode that sets the growth: depth, int_z, heading, sway-yaw, ...) and closed_loop_mode_loop
    (the actuator loop that carries it), and per loop its gain, phase, delay and disk margins
    and the crossover frequency that sets the phase margin (docs/sweep.md).

    A point that fails for its inputs (non-physical inertia, no equilibrium) is a row with
    its error, and one stderr line counts them (exit 0); a computation that fails at a valid
    point exits 3 once every output is written. Else a --fail-on verdict exits 1 (docs/sweep.md).
    """

    def body() -> int:
        from vehstab.cli.interrupt import Work, track
        from vehstab.config import load_config
        from vehstab.stability.ideal.tolerances import Tolerances
        from vehstab.stability.layers import present_layers
        from vehstab.sweep.chunks import check_sweep_size
        from vehstab.sweep.engine import GriddedResult, chunk_bounds, open_engine, run_chunk
        from vehstab.sweep.failures import FailureTally, RequirementTally
        from vehstab.sweep.grid import build_grid

        cfg = load_config(config)
        sweep_grid = build_grid(cfg, grid, equilibrium)
        map_layer = choose_layer(cfg, layer, "--layer")
        wanted = checked_fail_on(cfg, fail_on)
        default = SweepFormat.table if sys.stdout.isatty() and output is None else SweepFormat.jsonl
        form = output_format(fmt, output, SWEEP_SUFFIXES, default)
        plan = _plan_outputs(config, sweep_grid, form, output, plot, plot_slice or [], resume)
        tol = Tolerances()
        n_workers = cap_workers(workers)
        check_sweep_size(sweep_grid.size, lambda n: run_chunk(sweep_grid, tol, 0, n), n_workers or 1, allow_large)
        chunk_bounds(sweep_grid.size, chunk_size)         # checks --chunk-size before any work
        work = track(Work(sweep_grid.size, "points", [output, plot]))
        gridded = GriddedResult(sweep_grid) if form is SweepFormat.netcdf or plot else None
        counts: dict[str, dict[str, int]] = {}
        resumable = _resumable(output, sweep_grid, form, tol, quiet) if resume else None
        tally = FailureTally(present_layers(cfg.vehicle))
        requirements = RequirementTally()
        t0 = time.perf_counter()
        with open_engine(n_workers, scheduler) as engine:
            _stream(engine, sweep_grid, tol, chunk_size, form, output, gridded, counts, quiet, work, resumable,
                    tally, requirements)
        outputs = [output] if output not in (None, "-") else []
        if form is SweepFormat.netcdf:
            from vehstab.output.netcdf import sweep_dataset, write_netcdf

            write_netcdf(sweep_dataset(gridded, tol, cfg.source), output)
        for path in outputs:
            work.wrote(path)
        if plot:
            from vehstab.output.maps import plot_map
            from vehstab.sweep.overlays import map_overlay

            plot_map(gridded, plan, map_overlay(gridded, plan, map_layer), plot, map_layer)
            outputs.append(plot)
            work.wrote(plot)
        if output not in (None, "-") and not resume:
            from vehstab.output.resume import discard_stale

            discard_stale(output)
        if not quiet:
            typer.echo(_summary(counts, sweep_grid.size, time.perf_counter() - t0, engine.name, outputs,
                                resumable.first if resumable is not None else 0), err=True)
        if tally.numerical:
            raise NumericalError(f"{failure_text(tally, sweep_grid)}; every output was written, with null "
                                 "where a verdict failed")
        if tally.failures and not quiet:
            typer.echo(f"vehstab: {failure_text(tally, sweep_grid)}; their rows hold the error and no verdict",
                       err=True)
        occurred = [word for word, n in counts.get(map_layer.name, {}).items() if n]
        return EXIT_FAIL_ON if fail_on_matched(wanted, occurred, requirements.failed > 0) else EXIT_OK

    run_guarded(body, debug)


def failure_text(tally: Any, sweep_grid: Any) -> str:
    """``N of M points failed: LABEL at K points, first at PARAM=V, ...[: why]; ...`` of a
    ``sweep.failures.FailureTally``, each way of failing with its first point."""
    from vehstab.output.rows import grid_value_text

    parts = []
    for f in tally.failures:
        values = sweep_grid.values_at(f.first, f.first + 1)
        where = ", ".join(f"{name}={grid_value_text(float(v[0]))}" for name, v in values.items())
        why = (f.message[len(f.label):] if f.message.startswith(f.label) else f": {f.message}") if f.message else ""
        parts.append(f"{f.label} at {f.count:,} point{'s' if f.count != 1 else ''}, first at {where}{why}")
    return f"{tally.points:,} of {sweep_grid.size:,} points failed: " + "; ".join(parts)


def _plan_outputs(config: str, sweep_grid: Any, form: SweepFormat, output: Optional[str], plot: Optional[str],
                  slices: list[str], resume: bool = False) -> Any:
    """Check every output request before the sweep runs (so a bad one costs nothing)."""
    from vehstab.cli.outputs import check_outputs

    if resume:
        _check_resume(form, output, plot)
    if plot:
        from vehstab.output.maps import check_plot_path

        check_plot_path(plot)
    check_outputs(config, {"--output": output, "--plot": plot})
    if (form is SweepFormat.netcdf or plot) and sweep_grid.size > MAX_GRIDDED_POINTS:
        raise ConfigError(f"--format netcdf and --plot hold the whole grid in memory (about 26 bytes a point); "
                          f"{sweep_grid.size:,} points is more than {MAX_GRIDDED_POINTS:,}: use jsonl or csv, "
                          "or a coarser grid")
    if form is SweepFormat.netcdf:
        if output in (None, "-"):
            raise ConfigError("--format netcdf writes a binary file: give --output PATH.nc")
        from vehstab.output.netcdf import require_xarray

        require_xarray()
    if slices and not plot:
        raise ConfigError("--plot-slice only applies with --plot PATH.png")
    if not plot:
        return None
    from vehstab.sweep.overlays import plan_plot

    return plan_plot(sweep_grid, slices)


def _check_resume(form: SweepFormat, output: Optional[str], plot: Optional[str]) -> None:
    """--resume needs a row file that can be continued (docs/sweep.md, "Interrupting and resuming")."""
    import os

    from vehstab.output.atomic import resolve
    from vehstab.output.resume import RESUMABLE_FORMATS

    if output in (None, "-"):
        raise ConfigError("--resume continues an interrupted --output file; expected --output PATH")
    if form.value not in RESUMABLE_FORMATS:
        raise ConfigError(f"--resume works with --format jsonl or csv (got {form.value}): a netCDF file and a table "
                          "are built at the end from results held in memory, which an interrupted run does not "
                          "keep; expected jsonl or csv, or no --resume (the run then starts over)")
    if plot:
        raise ConfigError("--resume cannot be combined with --plot: the map needs every point's result in memory, "
                          "which an interrupted run does not keep; expected --resume without --plot")
    target = resolve(output)
    if os.path.exists(target) and not os.path.isfile(target):
        raise ConfigError(f"--resume needs --output to be a regular file (got {output!r}); expected a file name")


def _resumable(output: str, sweep_grid: Any, form: SweepFormat, tol: Any, quiet: bool) -> Any:
    from vehstab.output.resume import ResumableOutput, run_fingerprint
    from vehstab.stability.layers import present_layers
    from vehstab.sweep.failures import FailureTally

    layers = present_layers(sweep_grid.vehicle)
    words = {layer.name: {*layer.table.words.values(), "error"} for layer in layers}
    resumable = ResumableOutput(output, run_fingerprint(sweep_grid, form.value, tol.to_dict()), sweep_grid.size,
                                form.value, words, FailureTally.labels(layers))
    resumable.open()
    if not quiet:
        what = (f"resuming {output} at point {resumable.done:,} of {sweep_grid.size:,}" if resumable.resumed else
                f"no interrupted run of {output} to resume; starting at the first point")
        typer.echo(f"vehstab: {what}", err=True)
    return resumable


def cap_workers(workers: Optional[int]) -> Optional[int]:
    """--workers, at most the CPUs this process may use: a process per worker beyond
    that only adds start-up time (1,000 of them never finish starting on 2 cores)."""
    import os

    if workers is None or workers < 1:
        return workers
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cpus = os.cpu_count() or 1
    if workers <= cpus:
        return workers
    typer.echo(f"vehstab: --workers {workers}: this machine lets vehstab use {cpus} CPU{'s' if cpus > 1 else ''}; "
               f"starting {cpus} worker{'s' if cpus > 1 else ''} (use --scheduler for a larger cluster)", err=True)
    return cpus


def _stream(engine: Any, sweep_grid: Any, tol: Any, chunk_size: int, form: SweepFormat, output: Optional[str],
            gridded: Any, counts: dict[str, dict[str, int]], quiet: bool, work: Any, resumable: Any,
            failures: Any, requirements: Any) -> None:
    """Run the chunks, feeding each to the row writer and/or the gridded result as it arrives;
    ``counts`` tallies each layer's verdicts (layer name -> verdict word -> points),
    ``failures`` (a ``sweep.failures.FailureTally``) the failed points and ``requirements``
    (a ``RequirementTally``) the points that failed a requirement.  ``work`` counts the
    points done, for the line an interruption prints; ``resumable`` (``sweep --resume``)
    writes the rows beside the output and starts where they end, with the three tallies of
    the points before it, and saves them with the rows at each checkpoint."""
    import numpy as np

    from vehstab.output.atomic import open_output
    from vehstab.output.rows import ROW_WRITERS, RowSchema
    from vehstab.stability.layers import present_layers
    from vehstab.sweep.engine import chunk_bounds

    layers = present_layers(sweep_grid.vehicle)
    schema = RowSchema.of(layers, sweep_grid.vehicle)
    first = resumable.done if resumable is not None else 0
    progress = points_progress("sweep", quiet)
    task = progress.add_task("sweep", total=sweep_grid.size, completed=first) if progress else None
    words = {layer.name: {**dict(sorted(layer.table.words.items(), reverse=True)), -1: "error"} for layer in layers}
    counts.update({name: {word: 0 for word in table.values()} for name, table in words.items()})
    if resumable is not None:
        for name, tally in resumable.counts.items():
            counts.setdefault(name, {}).update(tally)
        failures.restore(resumable.failures)
        requirements.failed = resumable.requirements_failed
    if work is not None:
        work.done = first

    def consume(write: Any) -> None:
        for chunk in engine.run(sweep_grid, tol, chunk_bounds(sweep_grid.size, chunk_size, first)):
            if write is not None:
                write(chunk)
            if gridded is not None:
                gridded.add(chunk)
            failures.add(chunk)
            requirements.add(chunk)
            for layer in layers:
                for code, n in zip(*np.unique(chunk.columns[layer.verdict_column], return_counts=True)):
                    counts[layer.name][words[layer.name][int(code)]] += int(n)
            if work is not None:
                work.done = chunk.stop
            if resumable is not None:
                resumable.advance(chunk.stop, counts, failures.state(), requirements.failed)
            if progress:
                progress.update(task, advance=len(chunk))

    if progress:
        progress.start()
    try:
        if form is SweepFormat.netcdf:
            consume(None)
            return
        if resumable is not None:
            _consume_resumable(resumable, form, sweep_grid, schema, consume, work)
            return
        with open_output(output) as stream:
            writer = ROW_WRITERS[form.value](stream, sweep_grid.names, sweep_grid.size, schema)
            consume(writer.write)
            writer.close()
    finally:
        if progress:
            progress.stop()


def _consume_resumable(resumable: Any, form: SweepFormat, sweep_grid: Any, schema: Any, consume: Any,
                       work: Any) -> None:
    """``consume`` into the partial rows of a resumable output; on any failure or
    interruption the rows of the last complete chunk and their state are kept."""
    import io

    from vehstab.output.resume_state import NO_FAILURES
    from vehstab.output.rows import ROW_WRITERS

    # A continued run must not write the CSV header again: the writer starts on a scratch stream.
    start = io.StringIO() if resumable.resumed else resumable.stream
    writer = ROW_WRITERS[form.value](start, sweep_grid.names, sweep_grid.size, schema)
    writer.stream = resumable.stream
    try:
        if not resumable.resumed:
            resumable.advance(0, {}, NO_FAILURES, 0)
            resumable.checkpoint()
        consume(writer.write)
        writer.close()
    except BaseException:
        resumable.keep()
        if work is not None:
            work.done = resumable.recorded_points
            work.note = (f"the rows of {work.done:,} points are kept beside {resumable.path}; "
                         "run the same command again with --resume to continue")
        raise
    resumable.finish()
