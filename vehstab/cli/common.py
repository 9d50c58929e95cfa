"""Shared pieces of the command line: exit codes, error mapping, common option texts.

``run_guarded`` is the only place that ends the process with a non-zero code: every
command body runs inside it, so every error becomes one stderr line and an exit code.
Exit codes: 0 the command ran (whatever the verdicts; also when the reader of stdout went
away), 1 a verdict named by ``--fail-on`` occurred, 2 bad input or usage, or an output the
user's environment refused (``OutputError``), 3 an internal or numerical failure, and
128 + N when signal N (SIGINT 130, SIGHUP 129, SIGTERM 143) interrupted the command.
"""

from __future__ import annotations

import errno
import os
import sys
import traceback
import warnings
from enum import Enum
from typing import Any, Callable, Collection, Iterable, List, Mapping, Optional, TypeVar

import typer

from vehstab.cli import interrupt, streams
from vehstab.errors import ConfigError, ModelError, OutputError, VehstabError

EXIT_OK, EXIT_FAIL_ON, EXIT_USAGE, EXIT_INTERNAL = 0, 1, 2, 3

CONFIG_HELP = "Vehicle YAML file (schema in docs/configuration.md), or - to read standard input."
DEBUG_HELP = "Show the Python traceback of an internal failure."
# The parameters of sweep.parameters, for --grid and --solve.  No word may be longer than
# the 46 columns click gives an option's help at 80: click cuts a longer one wherever the
# line ends ("and h" / "ydrodynamics.fins..."), so a path has a placeholder (FIELD) and its
# choices are listed apart (tests/test_docs.py checks every command's help).
PARAMETER_HELP = ("speed, spin, angle_deg (for the motions that have them; degrees, or with a unit: 0.35rad), cg_offset, fluid_density, gravity, "
                  "semiaxes.0|1|2, inertia.0|1|2 (explicit inertia only), mass (numeric mass only); with a "
                  "hydrodynamics key also hydrodynamics.derivatives.NAME (an SNAME term, e.g. N_r or X_u|u|, quoted "
                  "in a shell) and hydrodynamics.fins.N.FIELD (fin N of the config, from 0; FIELD: area, x, "
                  "lift_slope, or deflection_slope for a fin actuator); with an added_mass key also added_mass.NAME "
                  "(e.g. Y_rdot); with a control key also control.shaping.kinetic.N, "
                  "control.shaping.potential.linear.N, control.shaping.potential.quadratic.N (N: 0, 1 or 2; the "
                  "diagonal entry of K or W_q, the entry of w) and control.gains.ACTUATOR.SIGNAL (e.g. "
                  "control.gains.rudder.psi), or with a control.schedule "
                  "control.schedule.gains.ACTUATOR.SIGNAL.K (the gain at design speed K, from 0). A term, "
                  "entry or fixed gain the config lacks starts from 0.")


FormatT = TypeVar("FormatT", bound=Enum)


def output_format(chosen: Optional[FormatT], output: Optional[str], suffixes: Mapping[str, FormatT],
                  default: FormatT) -> FormatT:
    """The format a command writes: ``--format`` as given, else the one ``--output``'s
    extension names (``suffixes``, e.g. ``{".npz": LinearFormat.npz}``, compared without
    case), else ``default``.

    Raises
    ------
    ConfigError
        ``--format`` names another format than a known extension of ``--output`` (``-f mat
        -o x.npz``): the file would not be what its name says.
    """
    extension = os.path.splitext(output)[1].lower() if output not in (None, "-") else ""
    implied = suffixes.get(extension)
    if chosen is None:
        return implied if implied is not None else default
    if implied is not None and implied is not chosen:
        own = [suffix for suffix, form in suffixes.items() if form is chosen]
        other = f"an --output ending in {own[0]}" if own else "an --output with another extension"
        raise ConfigError(f"--format {chosen.value} contradicts --output {output!r}, whose extension {extension} "
                          f"means {implied.value}; expected --format {implied.value} (or no --format), or {other}")
    return chosen


def fail(message: str, code: int) -> None:
    """Print one line on stderr and exit with ``code``."""
    typer.echo(f"vehstab: {message}", err=True)
    raise typer.Exit(code)


# errnos of a file system that refuses a write: the user's environment, not a bug (exit 2)
ENVIRONMENT_ERRNOS = frozenset(getattr(errno, name) for name in ("ENOSPC", "EDQUOT", "EFBIG", "EROFS", "EIO",
                                                                 "EACCES", "EPERM") if hasattr(errno, name))


def run_guarded(body: Callable[[], int | None], debug: bool) -> None:
    """Run a command body, mapping exceptions to one stderr line and an exit code.

    Also makes the standard streams safe (``streams.prepare_streams``) and turns SIGINT,
    SIGTERM and SIGHUP into one interruption (``interrupt``).

    No floating-point warning reaches stderr: overflow and invalid operations are detected
    in the results (non-finite numbers become errors or nulls with a note), and numpy's or
    scipy's RuntimeWarning (e.g. the integrator's step-size estimate on a diverging run)
    would only be noise beside them.
    """
    streams.prepare_streams()
    interrupt.reset()
    with interrupt.handle_signals(), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            code = body() or EXIT_OK
            sys.stdout.flush()                 # a broken pipe or a full disk shows here, not at exit
        except typer.Exit:
            raise
        except KeyboardInterrupt as exc:
            text, signal_code = interrupt.message(exc)
            if debug:
                traceback.print_exc()
            fail(text, signal_code)
        except (ConfigError, ModelError, OutputError) as exc:
            if debug:
                traceback.print_exc()
            fail(f"error: {exc}", EXIT_USAGE)
        except VehstabError as exc:
            if debug:
                traceback.print_exc()
            fail(f"numerical failure: {exc} (re-run with --debug for the traceback)", EXIT_INTERNAL)
        except (BrokenPipeError, SystemExit) as exc:
            if not streams.is_broken_pipe(exc):
                raise
            streams.discard_stdout()           # the reader went away: not an error
            raise typer.Exit(EXIT_OK)
        except OSError as exc:
            if exc.errno not in ENVIRONMENT_ERRNOS:
                _internal(exc, debug)
            if debug:
                traceback.print_exc()
            if exc.filename:
                fail(f"error: {exc.filename!r}: {exc.strerror or exc}", EXIT_USAGE)
            streams.discard_stdout()           # the rest of a failed stdout would fail again at exit
            fail(f"error: cannot write standard output ({exc.strerror or exc})", EXIT_USAGE)
        except Exception as exc:  # noqa: BLE001 - the last line of defence before the user
            _internal(exc, debug)
        else:
            raise typer.Exit(code)


def _internal(exc: Exception, debug: bool) -> None:
    if debug:
        traceback.print_exc()
    fail(f"internal error: {type(exc).__name__}: {exc} (re-run with --debug for the traceback)", EXIT_INTERNAL)


# --------------------------------------------------------------------------- --layer

def _layer_names() -> list[str]:
    from vehstab.stability.layers import LAYERS

    return list(LAYERS)


# --layer's choices: the registry's layers (stability.layers.LAYERS).
Layer = Enum("Layer", {name: name for name in _layer_names()}, type=str)


def choose_layer(cfg: Any, layer: "Optional[Layer]", option: str) -> Any:
    """The verdict layer to use (a ``stability.protocol.Layer``): the one asked for, or the
    config's default (``layers.default_layer``: the closed loop's when the config has a
    controller, else the forced system's when it has hydrodynamics); a layer the config
    does not have is refused."""
    from vehstab.stability.layers import LAYERS, default_layer, present_layers

    if layer is None:
        return default_layer(cfg.vehicle)
    chosen = LAYERS[layer.value]
    if not chosen.present(cfg.vehicle):
        others = " or ".join(f"--layer {other.name}" for other in present_layers(cfg.vehicle))
        raise ConfigError(f"{option} {chosen.name}: {cfg.source} has no '{chosen.needs}' key, so there is no "
                          f"{chosen.name} verdict; expected {others}, or a config with {chosen.needs}")
    return chosen


def layer_help(what: str) -> str:
    """The help of a command's --layer, starting with what it chooses."""
    return (f"{what}: ideal (Leonard's ideal-fluid model), dissipative (the forced system: damping, fins and the "
            "holding thrust) or closed_loop (the vehicle with its controller). Default: the most complete model "
            "the config has: closed_loop with a control key, else dissipative with a hydrodynamics key, else ideal.")


def points_progress(label: str, quiet: bool, rate: bool = True) -> Any:
    """A rich progress bar over points on stderr (``label``, a bar, done/total, with ``rate``
    the points a second, and the ETA), or None when stderr is not a terminal or --quiet."""
    if quiet or not sys.stderr.isatty():
        return None
    from rich.console import Console
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn,
                               TimeRemainingColumn)
    from rich.text import Text

    class Rate(ProgressColumn):
        def render(self, task: Any) -> Text:
            return Text(f"{task.speed:,.0f} points/s" if task.speed else "… points/s", style="cyan")

    columns = [TextColumn(label), BarColumn(), MofNCompleteColumn(), *([Rate()] if rate else []),
               TextColumn("ETA"), TimeRemainingColumn()]
    return Progress(*columns, console=Console(stderr=True), transient=True,
                    **({"speed_estimate_period": 10.0} if rate else {}))


# --------------------------------------------------------------------------- --fail-on

class FailOn(str, Enum):
    """The words of ``analyze --fail-on`` and ``sweep --fail-on``: a verdict of --layer, or
    ``requirement`` (any of the config's control.requirements failed)."""

    unstable = "unstable"
    inconclusive = "inconclusive"
    spectrally_stable = "spectrally_stable"
    lyapunov_stable = "lyapunov_stable"
    asymptotically_stable = "asymptotically_stable"
    requirement = "requirement"


def fail_on_help(each: str) -> str:
    """The help of a command's --fail-on, for results called ``each`` ("motion", "grid point")."""
    return (f"Exit 1 if any {each} gets this verdict of --layer (repeatable); 'requirement': if any of the "
            f"config's control.requirements fails at any {each} (for CI).")


def checked_fail_on(cfg: Any, fail_on: "Optional[List[FailOn]]") -> frozenset[str]:
    """The words --fail-on asked for; ``requirement`` is refused for a config that states
    no control.requirements (it could never fail, so the gate would be silently open)."""
    wanted = frozenset(f.value for f in (fail_on or []))
    if FailOn.requirement.value in wanted and not (cfg.vehicle.control and cfg.vehicle.control.requirements):
        raise ConfigError(f"--fail-on requirement: {cfg.source} states no control.requirements (got --fail-on "
                          "requirement); expected a config with control: requirements: {all: {phase_margin_deg: "
                          "45}} or similar (docs/autopilot.md)")
    return wanted


def fail_on_matched(wanted: Collection[str], verdicts: Iterable[Optional[str]], requirement_failed: bool) -> bool:
    """Whether --fail-on's gate closes: one of ``verdicts`` (the --layer verdicts that
    occurred) is wanted, or ``requirement`` is and a requirement failed somewhere."""
    return bool(set(wanted) & set(verdicts)) or (FailOn.requirement.value in wanted and requirement_failed)
