"""The ``vehstab`` command line: one module per command under ``vehstab/cli/``.

Each command parses its arguments, calls the core, picks a writer, and runs inside
``common.run_guarded``, which maps errors to exit codes.  Heavy modules are imported
inside the command bodies so that ``vehstab --help`` and ``analyze`` start fast.
"""

from __future__ import annotations

import sys
from typing import Any

import typer
from typer.core import TyperGroup

try:                                   # recent typer vendors its own copy of click
    from typer._click import exceptions as _click_exceptions
except ImportError:                    # pragma: no cover - older typer depends on click itself
    from click import exceptions as _click_exceptions

_USAGE_ERRORS = (_click_exceptions.UsageError,)
_NO_ARGS = (getattr(_click_exceptions, "NoArgsIsHelpError", _click_exceptions.UsageError),)
_ABORTS = tuple({getattr(typer, "Abort", Exception), getattr(_click_exceptions, "Abort", typer.Exit)} - {typer.Exit})

from vehstab.version import __version__
from vehstab.cli import analyze, boundary, design, linearize, loops, robust, simulate, sweep
from vehstab.cli.common import EXIT_USAGE


class OneLineUsageErrors(TyperGroup):
    """Click prints a usage error as four lines (usage, hint, blank, error); vehstab
    promises one line on stderr for every bad input, so usage errors are reported here."""

    def main(self, *args: Any, standalone_mode: bool = True, **kwargs: Any) -> Any:
        try:
            rv = super().main(*args, standalone_mode=False, **kwargs)
        except _NO_ARGS as exc:
            typer.echo(exc.ctx.get_help() if getattr(exc, "ctx", None) else str(exc))
            sys.exit(0)
        except _USAGE_ERRORS as exc:
            ctx = getattr(exc, "ctx", None)
            where = ctx.command_path if ctx is not None else "vehstab"
            message = " ".join(exc.format_message().split())
            typer.echo(f"vehstab: usage error: {message} (see '{where} --help')", err=True)
            sys.exit(EXIT_USAGE)
        except _ABORTS:
            typer.echo("vehstab: aborted", err=True)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)


app = typer.Typer(cls=OneLineUsageErrors,
    name="vehstab",
    help=("Stability of steady motions of underwater vehicles (Leonard 1997).\n\n"
          "Give it a YAML vehicle and a list of steady motions; for each it says whether the motion "
          "is Lyapunov-stable, spectrally stable, unstable or inconclusive, and why.\n\n"
          "Start with:  vehstab analyze configs/remus100.yaml"),
    no_args_is_help=True, add_completion=False, rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"vehstab {__version__}")
        raise typer.Exit()


@app.callback()
def main(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                      help="Print the version and exit.")) -> None:
    """vehstab command line."""


app.command("analyze")(analyze.analyze)
app.command("validate")(analyze.validate)
app.command("sweep")(sweep.sweep)
app.command("simulate")(simulate.simulate)
app.command("boundary")(boundary.boundary)
app.command("linearize")(linearize.linearize)
app.command("loops")(loops.loops)
app.command("design")(design.design)
app.command("robust")(robust.robust)
