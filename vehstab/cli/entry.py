"""The ``vehstab`` command's entry point (and ``python -m vehstab``'s).

The cyclic garbage collector is off while the command line's modules load, and what they
made is then frozen: importing numpy, typer and vehstab makes ~46,000 tracked objects that
live as long as the process and are no garbage, and every full collection walked them all
again.  On a 10^4-point autopilot sweep this was 0.035 of its 2.0 CPU s (medians of 9
runs, alternated).  Collection is back on before any command runs, so nothing a command
makes is kept longer than before.
"""

from __future__ import annotations

import gc


def main() -> None:
    gc.disable()
    try:
        from vehstab.cli.app import app
    finally:
        gc.freeze()
        gc.enable()
    app(prog_name="vehstab")
