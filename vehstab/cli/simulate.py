"""``vehstab simulate``: integrate the nonlinear equations from a perturbed steady motion."""

from __future__ import annotations

import math
import sys
import time
from enum import Enum
from pathlib import Path
from typing import Any, List, Optional

import typer

from vehstab.cli.common import CONFIG_HELP, DEBUG_HELP, EXIT_OK, run_guarded
from vehstab.errors import ConfigError

PLOT_SUFFIXES = (".png", ".pdf", ".svg")


class SimulateFormat(str, Enum):
    table = "table"
    json = "json"


MAX_SEED = 2 ** 128 - 1          # numpy's SeedSequence takes any int >= 0; a bound keeps the echo short
PROGRESS_DELAY = 1.0             # s: a run shorter than this shows no progress bar


def _check_plot_path(plot: Optional[Path], config: str) -> None:
    if plot is None:
        return
    if plot.suffix.lower() not in PLOT_SUFFIXES:
        raise ConfigError(f"--plot: unsupported file type (got {plot.name!r}); expected a name ending in "
                          f"{', '.join(PLOT_SUFFIXES)}")
    if not plot.parent.is_dir():
        raise ConfigError(f"--plot: directory does not exist (got {str(plot.parent)!r})")
    from vehstab.cli.outputs import check_outputs

    check_outputs(config, {"--plot": str(plot)})


STEP_EXAMPLE = "e.g. --step psi=10deg or --step z=2"


def parse_steps(texts: Optional[List[str]]) -> dict[str, float]:
    """``--step SIGNAL=VALUE`` options as {signal: step in SI}.

    The angle rule (docs/configuration.md, "Angles"): an angle (phi, theta, psi) is in
    degrees unless its unit is written (``10deg``, ``10°``, ``0.17rad``).  Earlier versions
    read a bare angle in radians, so a bare angle they would have taken (within
    ``STEP_ANGLE_LIMITS`` in rad) is refused rather than silently read anew: the user writes
    the unit.  Other signals are in their SI unit (m, m/s, rad/s), which may be written
    after the number; rates also take ``deg/s``.  Whether the controller can take the step
    is ``simulation.steps.check_steps``'s to say."""
    from vehstab.physics.angles import si_factor, split_number
    from vehstab.physics.control import SIGNAL_UNITS

    steps: dict[str, float] = {}
    for text in texts or []:
        name, sep, value = text.partition("=")
        name = name.strip()
        parts = split_number(value) if sep else None
        if not name or parts is None:
            raise ConfigError(f"--step: expected SIGNAL=VALUE with a number, {STEP_EXAMPLE} (got {text!r})")
        if name in steps:
            raise ConfigError(f"--step: {name} is stepped twice (got {text!r}); give each signal once")
        number, unit = float(parts[0]), parts[1]
        steps[name] = _step_in_si(name, number, unit, text, SIGNAL_UNITS.get(name), si_factor)
    return steps


def _step_in_si(name: str, number: float, unit: str, text: str, si: Optional[str], si_factor: Any) -> float:
    """One step's value in SI (``parse_steps``); an unknown signal passes through for
    ``check_steps`` to name."""
    from vehstab.simulation.settings import STEP_ANGLE_LIMITS

    if si is None:
        return number
    if not unit:
        if si != "rad":
            return number
        if 0 < abs(number) <= STEP_ANGLE_LIMITS[name]:
            raise ConfigError(f"--step {name}: a bare angle is in degrees, but earlier vehstab read it in radians "
                              f"({number:g} rad = {math.degrees(number):.4g} deg), so {number:g} is ambiguous (got "
                              f"{text!r}); write the unit: {name}={number:g}deg or {name}={number:g}rad")
        return math.radians(number)
    factor = si_factor(unit, si) if si in ("rad", "rad/s") else (1.0 if unit == si else None)
    if factor is None:
        accepted = {"rad": "deg, ° or rad", "rad/s": "deg/s, °/s or rad/s"}.get(si, si)
        raise ConfigError(f"--step {name}: unknown unit {unit!r} (got {text!r}); {name} is in {accepted}, "
                          f"{STEP_EXAMPLE}")
    return number * factor


def _check_seed(seed: int) -> None:
    if not 0 <= seed <= MAX_SEED:
        raise ConfigError(f"--seed: must be a whole number between 0 and 2**128 - 1 (got {seed}); "
                          "expected e.g. --seed 0")


class RunProgress:
    """A progress bar on stderr for the run in progress: only on a terminal, not with
    --quiet, and only once a run has lasted PROGRESS_DELAY s (short runs show nothing)."""

    def __init__(self, quiet: bool) -> None:
        self.enabled = not quiet and sys.stderr.isatty()
        self.bar: Any = None
        self.task: Any = None
        self.name = ""
        self.started = 0.0

    def start(self, name: str) -> None:
        self.name, self.started = name, time.monotonic()

    def __call__(self, fraction: float) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            if time.monotonic() - self.started < PROGRESS_DELAY:
                return
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeRemainingColumn

            self.bar = Progress(TextColumn("simulate {task.description}"), BarColumn(), TaskProgressColumn(),
                                TextColumn("ETA"), TimeRemainingColumn(), console=Console(stderr=True),
                                transient=True)
            self.task = self.bar.add_task(self.name, total=1.0)
            self.bar.start()
        self.bar.update(self.task, completed=fraction, description=self.name)

    def stop(self) -> None:
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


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
                   "if unstable, else 50 periods of the slowest time scale, beats included; with --step, "
                   "10 e-folds of the slowest mode the stepped signal shows)."),
    seed: int = typer.Option(0, help="Seed of the random perturbation direction."),
    on_level_set: bool = typer.Option(True, "--on-level-set/--off-level-set",
                                      help="Project the perturbed start back onto the Casimir level set."),
    fmt: SimulateFormat = typer.Option(SimulateFormat.table, "--format", "-f",
                                       help="table for people, json (one document on stdout) for scripts."),
    step: Optional[List[str]] = typer.Option(
        None, "--step", metavar="SIGNAL=VALUE",
        help="Step a set-point of the controller at t = 0 (repeatable), e.g. psi=10deg or z=2: an angle (phi, "
             "theta, psi) in degrees unless its unit is written (10deg, 0.17rad; a bare one of at most pi, which "
             "earlier versions read in rad, is refused), others in SI (m, m/s, rad/s; deg/s accepted); the run then starts on the motion (no perturbation "
             "unless --perturbation is given) and reports the response's settling."),
    plot: Optional[Path] = typer.Option(None, "--plot", metavar="PATH.png",
                                        help="Also save deviation against time as a plot (.png, .pdf, .svg); "
                                             "with a controller, its commands and any stepped signal too."),
    output: Optional[str] = typer.Option(
        None, "--output", "-o", metavar="PATH.csv",
        help="Also write every run's time series there (.csv, .jsonl or .nc): t, the deviation, u v w p q r, "
             "the state, and with a controller its extra states, commands and stepped signals, in SI units "
             "(docs/simulate.md)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar on stderr for a long run."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
) -> None:
    """Integrate the full nonlinear equations from a perturbed steady motion and check its verdict.

    Exit 0 whenever the runs complete, consistent or not; read "consistent" in the output.

    Examples:

      vehstab simulate configs/remus100.yaml -e cruise-1.0

      vehstab simulate configs/remus100.yaml -e rest --plot rest.png

      vehstab simulate configs/remus100.yaml --format json | jq '.runs[] | {name, consistent}'

      vehstab simulate configs/remus100_autopilot.yaml -e cruise-1.0 --step psi=10deg --plot step.png

      vehstab simulate configs/remus100_autopilot.yaml -e cruise-1.0 --step psi=10deg -o step.csv
    """

    def body() -> int:
        from vehstab.cli.analyze import select_motions
        from vehstab.cli.interrupt import Work, track
        from vehstab.config import load_config
        from vehstab.output.json_out import write_json
        from vehstab.output.simulation_out import simulation_document, write_simulation_table
        from vehstab.physics.mass_properties import mass_properties
        from vehstab.simulation import AMPLIFICATION_BOUND, simulate as run_simulation, validate_settings
        from vehstab.physics.scaling import froude_time
        from vehstab.report.result import vehicle_dict
        from vehstab.simulation.integration import PROGRESS
        from vehstab.pipeline.scheduling import at_motion
        from vehstab.simulation.steps import check_steps
        from vehstab.simulation.settings import check_duration

        try:
            validate_settings(perturbation, duration)
        except ConfigError as exc:
            raise ConfigError(f"--{exc.key_path}: {exc.message}") from None
        _check_seed(seed)
        steps = parse_steps(step)
        _check_plot_path(plot, config)
        if output is not None:
            from vehstab.cli.outputs import check_outputs
            from vehstab.output.simulation_series import series_format

            check_outputs(config, {"--plot": None if plot is None else str(plot), "--output": output})
            series_format(output)
        cfg = load_config(config)
        motions = select_motions(cfg, equilibrium, None, None, None)
        try:
            check_duration(duration, float(froude_time(mass_properties(cfg.vehicle))))
            for motion in motions:          # a schedule's gains are the motion's (pipeline.scheduling)
                checked = check_steps(at_motion(cfg.vehicle, motion).control, steps, mass_properties(cfg.vehicle))
            steps = checked
        except ConfigError as exc:
            raise ConfigError(f"--{exc.key_path}: {exc.message}") from None
        work = track(Work(len(motions), "runs", [str(plot) if plot is not None else None, output]))
        progress = RunProgress(quiet)
        token = PROGRESS.set(progress)
        runs = []
        try:
            for m in motions:
                progress.start(m.name)
                try:
                    runs.append(run_simulation(cfg.vehicle, m, perturbation, duration, seed, on_level_set, steps))
                except ConfigError as exc:
                    if exc.source is not None or exc.key_path is None:
                        raise
                    raise ConfigError(f"--{exc.key_path}: {m.name}: {exc.message}") from None
                progress.stop()
                work.done = len(runs)
        finally:
            progress.stop()
            PROGRESS.reset(token)
        document = simulation_document(vehicle_dict(cfg.vehicle, mass_properties(cfg.vehicle)),
                                       [r.to_dict() for r in runs], cfg.notes, cfg.source)
        if plot is not None:
            # Before the data on stdout: a plot that cannot be written leaves stdout empty (exit 2).
            from vehstab.output.simulation_plot import write_simulation_plot

            write_simulation_plot(runs, plot, cfg.vehicle.name, AMPLIFICATION_BOUND)
            work.wrote(str(plot))
        if output is not None:
            from vehstab.output.simulation_series import write_series

            write_series(runs, output)
            work.wrote(output)
        if fmt is SimulateFormat.json:
            write_json(document, sys.stdout)
        else:
            write_simulation_table(document, sys.stdout)
        for written in (plot, output):
            if written is not None:
                typer.echo(f"vehstab: wrote {written}", err=True)
        return EXIT_OK

    run_guarded(body, debug)
