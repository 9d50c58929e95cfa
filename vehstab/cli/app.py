"""The ``vehstab`` command line: one module per command under ``vehstab/cli/``.

Each command parses its arguments, calls the core, picks a writer, and runs inside
``common.run_guarded``, which maps errors to exit codes.  Heavy modules are imported
inside the command bodies so that ``vehstab --help`` and ``analyze`` start fast.
"""

from __future__ import annotations

import typer

from vehstab import __version__
from vehstab.cli import analyze, boundary
from vehstab.cli import sweep
from vehstab.cli import simulate

app = typer.Typer(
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
