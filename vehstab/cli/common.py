"""Shared pieces of the command line: exit codes, error mapping, common option texts.

``run_guarded`` is the only place that ends the process with a non-zero code: every
command body runs inside it, so every error becomes one stderr line and an exit code.
Exit codes: 0 the command ran (whatever the verdicts), 1 a verdict named by
``--fail-on`` occurred, 2 bad input or usage, 3 an internal or numerical failure.
"""

from __future__ import annotations

import sys
import traceback
import warnings
from typing import Callable

import typer

from vehstab.errors import ConfigError, ModelError, VehstabError

EXIT_OK, EXIT_FAIL_ON, EXIT_USAGE, EXIT_INTERNAL = 0, 1, 2, 3

CONFIG_HELP = "Vehicle YAML file (schema in docs/configuration.md), or - to read standard input."
DEBUG_HELP = "Show the Python traceback of an internal failure."


def fail(message: str, code: int) -> None:
    """Print one line on stderr and exit with ``code``."""
    typer.echo(f"vehstab: {message}", err=True)
    raise typer.Exit(code)


def run_guarded(body: Callable[[], int | None], debug: bool) -> None:
    """Run a command body, mapping exceptions to one stderr line and an exit code.

    No floating-point warning reaches stderr: overflow and invalid operations are detected
    in the results (non-finite numbers become errors or nulls with a note), and numpy's or
    scipy's RuntimeWarning (e.g. the integrator's step-size estimate on a diverging run)
    would only be noise beside them.
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            code = body() or EXIT_OK
    except typer.Exit:
        raise
    except (ConfigError, ModelError) as exc:
        if debug:
            traceback.print_exc()
        fail(f"error: {exc}", EXIT_USAGE)
    except VehstabError as exc:
        if debug:
            traceback.print_exc()
        fail(f"numerical failure: {exc} (re-run with --debug for the traceback)", EXIT_INTERNAL)
    except BrokenPipeError:
        sys.stderr.close()
        raise typer.Exit(EXIT_OK)
    except Exception as exc:  # noqa: BLE001 - the last line of defence before the user
        if debug:
            traceback.print_exc()
        fail(f"internal error: {type(exc).__name__}: {exc} (re-run with --debug for the traceback)",
             EXIT_INTERNAL)
    else:
        raise typer.Exit(code)
