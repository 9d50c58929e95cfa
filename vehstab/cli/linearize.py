"""``vehstab linearize``: the linear model of one steady motion, open or closed loop."""

from __future__ import annotations

import sys
from enum import Enum
from typing import Optional

import typer

from vehstab.cli.common import CONFIG_HELP, DEBUG_HELP, EXIT_OK, output_format, run_guarded
from vehstab.errors import ConfigError


class LinearFormat(str, Enum):
    json = "json"
    npz = "npz"
    mat = "mat"


LINEAR_SUFFIXES = {".json": LinearFormat.json, ".npz": LinearFormat.npz, ".mat": LinearFormat.mat}


def linearize(
    config: str = typer.Argument(..., help=CONFIG_HELP, metavar="CONFIG"),
    equilibrium: Optional[str] = typer.Option(None, "--equilibrium", "-e", metavar="NAME",
                                              help="The config's equilibrium (needed when it has several)."),
    open_loop: bool = typer.Option(False, "--open-loop", help="The loops broken at the actuators (the plant), "
                                                              "instead of the closed loop A - B G C."),
    fmt: Optional[LinearFormat] = typer.Option(None, "--format", "-f",
                                               help="json (stdout or --output), npz or mat (need --output). "
                                                    "Default: the one --output's extension names (.json, .npz, "
                                                    ".mat), else json."),
    output: Optional[str] = typer.Option(None, "--output", "-o", metavar="PATH", help="Write here (atomically)."),
    pade: Optional[int] = typer.Option(None, "--pade", metavar="N", min=1, max=12,
                                       help="Each actuator's delay (control.actuators[].delay) as its [N/N] Pade "
                                            "approximant, N states pade_NAME_1..N appended, so that the model is "
                                            "rational (1-12; 6 is accurate to ~1e-9 up to w T = 2). Without it "
                                            "the model has no delay."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
) -> None:
    """The linear model x_dot = A x + B u, y = C x + D u of one steady motion, in the
    coordinates control engineers use: deviations of u v w p q r (and phi theta in 9-D),
    psi and z where the law uses them, and its integrators; inputs the actuators, outputs
    the signals the gains use.  The closed loop's eigenvalues are the closed-loop verdict's
    spectrum.

    Examples:

      vehstab linearize configs/remus100_autopilot.yaml -e cruise-1.0

      vehstab linearize configs/remus100_autopilot.yaml -e cruise-1.0 --open-loop -o remus.mat

      vehstab linearize delayed.yaml -e cruise-1.5 --pade 6
    """

    def body() -> int:
        from vehstab.cli.outputs import check_outputs
        from vehstab.config import load_config
        from vehstab.output.linear_out import linear_document, write_json, write_mat, write_npz
        from vehstab.pipeline.linearize import linear_system
        from vehstab.sweep.grid import select_motion

        form = output_format(fmt, output, LINEAR_SUFFIXES, LinearFormat.json)
        if form is not LinearFormat.json and output in (None, "-"):
            raise ConfigError(f"--format {form.value} writes a binary file: give --output PATH.{form.value}")
        check_outputs(config, {"--output": output})
        cfg = load_config(config)
        motion = select_motion(cfg, equilibrium)
        system = linear_system(cfg.vehicle, motion, closed_loop=not open_loop, pade=pade)
        delayed = [a.name for a in (cfg.vehicle.control.actuators if cfg.vehicle.control else ()) if a.delayed]
        if delayed and pade is None:
            print(f"vehstab: note: {', '.join(delayed)} delayed: this model has no delay; --pade N appends a Pade "
                  "approximant of each", file=sys.stderr)
        document = linear_document(system, cfg.source, cfg.vehicle.name)
        if form is LinearFormat.json:
            if output in (None, "-"):
                write_json(document, sys.stdout)
            else:
                from vehstab.output.atomic import open_output

                with open_output(output) as stream:
                    write_json(document, stream)
        else:
            (write_npz if form is LinearFormat.npz else write_mat)(document, output)
        return EXIT_OK

    run_guarded(body, debug)
