"""``vehstab loops``: each autopilot loop's frequency response at one steady motion."""

from __future__ import annotations

import sys
from enum import Enum
from typing import List, Optional

import typer

from vehstab.cli.common import CONFIG_HELP, DEBUG_HELP, EXIT_OK, run_guarded
from vehstab.errors import ConfigError


class LoopsFormat(str, Enum):
    table = "table"
    json = "json"


def loops(
    config: str = typer.Argument(..., help=CONFIG_HELP, metavar="CONFIG"),
    equilibrium: Optional[str] = typer.Option(None, "--equilibrium", "-e", metavar="NAME",
                                              help="The config's equilibrium (needed when it has several)."),
    loop: Optional[List[str]] = typer.Option(None, "--loop", metavar="ACTUATOR",
                                             help="Only this actuator's loop (repeatable). Default: every "
                                                  "actuator with gains."),
    fmt: LoopsFormat = typer.Option(LoopsFormat.table, "--format", "-f",
                                    help="table: the marks of each loop (crossovers, phase crossings, disk "
                                         "and delay margins); json: the whole response (frequency grid, L, "
                                         "|S|, |T| and the marks) on stdout."),
    plot: Optional[str] = typer.Option(None, "--plot", metavar="PATH.png|.svg|.pdf",
                                       help="Also draw Bode (|L|, |S|, |T|, arg L) and Nyquist (unit circle, "
                                            "-1, the disk margin's disk) per loop, every mark at the value "
                                            "analyze reports. Needs matplotlib (pip install 'vehstab[plot]')."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
) -> None:
    """Frequency responses of each loop broken at its command, the others closed: the
    loop L, the sensitivity S = 1/(1+L) and T = L/(1+L) over a log grid that covers every
    crossover and mode frequency (dense near them), with the gain crossovers, the phase
    crossings of the gain margins and the disk margin marked at the values analyze
    reports (docs/autopilot.md, "Frequency responses").  The closed loop must be
    asymptotically stable at the motion (else no loop has margins).

    Examples:

      vehstab loops configs/remus100_autopilot.yaml -e cruise-1.0

      vehstab loops autopilot.yaml -e cruise-1.0 --plot loops.png

      vehstab loops autopilot.yaml -e cruise-1.0 --loop rudder -f json
    """

    def body() -> int:
        from vehstab.cli.outputs import check_outputs
        from vehstab.config import load_config
        from vehstab.errors import ModelError
        from vehstab.output.loops_out import loops_document, write_loops_json, write_marks_table
        from vehstab.pipeline.loops import loop_responses
        from vehstab.sweep.grid import select_motion

        if plot is not None:
            from vehstab.output.maps import check_plot_path

            check_plot_path(plot)
            check_outputs(config, {"--plot": plot})
        cfg = load_config(config)
        motion = select_motion(cfg, equilibrium)
        control = cfg.vehicle.control
        names = [control.actuators[j].name for j in control.controlled] if control is not None else []
        if not names:
            raise ConfigError(f"{cfg.source}: no loop to draw: loops needs control.actuators with control.gains")
        for name in loop or []:
            if name not in names:
                raise ConfigError(f"--loop: no loop named {name!r} (got {name!r}); expected one of {', '.join(names)}")
        try:
            responses = loop_responses(cfg.vehicle, motion, list(dict.fromkeys(loop)) if loop else None)
        except ModelError as exc:
            raise ConfigError(str(exc)) from None
        document = loops_document(responses, cfg.source, motion.name)
        if fmt is LoopsFormat.json:
            write_loops_json(document, sys.stdout)
        else:
            write_marks_table(document, sys.stdout)
        if plot is not None:
            from vehstab.output.loops_plot import write_loops_plot

            write_loops_plot(document, plot, cfg.vehicle.name)
            typer.echo(f"vehstab: wrote {plot}", err=True)
        return EXIT_OK

    run_guarded(body, debug)
