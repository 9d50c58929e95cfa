"""``vehstab design``: LQR gains for the config's actuators, written back into the config."""

from __future__ import annotations

import math
import re
from enum import Enum
from typing import Optional

import typer

from vehstab.cli.common import CONFIG_HELP, DEBUG_HELP, EXIT_OK, run_guarded
from vehstab.errors import ConfigError


class DesignFormat(str, Enum):
    yaml = "yaml"
    json = "json"


_VALUE = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(deg|rad)?\s*$")


def parse_maximum(option: str, text: str, unit_of) -> tuple[str, float]:
    """``NAME=MAX`` -> (NAME, MAX in SI); a ``deg`` suffix on an angle (rad, rad/s, rad s)."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ConfigError(f"{option} {text!r}: expected NAME=MAX, e.g. {option} psi=5deg")
    match = _VALUE.match(value)
    if match is None:
        raise ConfigError(f"{option} {text!r}: MAX must be a number (got {value!r}); expected a number, "
                          "optionally followed by deg or rad")
    number, suffix = float(match.group(1)), match.group(2)
    if not number > 0 or not math.isfinite(number):
        raise ConfigError(f"{option} {text!r}: MAX, the largest acceptable value, must be > 0 "
                          f"(got {value.strip()}); expected e.g. {name}=5deg or {name}=0.5")
    unit = unit_of(name)
    if suffix == "deg":
        if unit is not None and not unit.startswith("rad"):
            raise ConfigError(f"{option} {text!r}: {name} is in {unit}, not an angle; expected MAX in "
                              f"{unit}, without deg")
        number = math.radians(number)
    return name, number


def parse_speeds(text: str) -> list[float]:
    """``START:STOP:NUM`` -> NUM speeds from START to STOP (m/s), NUM >= 2."""
    parts = text.split(":")
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        if len(parts) != 3:
            raise ValueError
    except (ValueError, IndexError):
        raise ConfigError(f"--speeds {text!r}: not three numbers; expected START:STOP:NUM, e.g. 0.5:2:4 "
                          "(m/s)") from None
    if count < 2 or not (math.isfinite(start) and math.isfinite(stop)) or not 0 < start < stop:
        raise ConfigError(f"--speeds {text!r}: the speeds must increase from above 0 (got {start:g}, {stop:g}, "
                          f"{count}); expected 0 < START < STOP and NUM >= 2")
    return [float(f"{x:.12g}") for x in (start + (stop - start) * k / (count - 1) for k in range(count))]


def design(
    config: str = typer.Argument(..., help=CONFIG_HELP, metavar="CONFIG"),
    equilibrium: Optional[str] = typer.Option(None, "--equilibrium", "-e", metavar="NAME",
                                              help="The config's equilibrium to design at (needed when it has "
                                                   "several)."),
    weight: list[str] = typer.Option([], "--weight", "-w", metavar="SIGNAL=MAX",
                                     help="Bryson's rule, Q = 1/MAX^2: the largest acceptable deviation of a "
                                          "state (u v w p q r phi theta psi z, int_X with --integral X), in its SI "
                                          "unit; an angle may take deg (psi=5deg, r=10deg for deg/s). Repeatable; "
                                          "a state without one is not weighted."),
    effort: list[str] = typer.Option([], "--effort", metavar="ACTUATOR=MAX",
                                     help="R = 1/MAX^2: the largest command of an actuator (rad, or deg: "
                                          "rudder=20deg). Default: its limit."),
    integral: list[str] = typer.Option([], "--integral", "-i", metavar="SIGNAL",
                                       help="Add the integrator state int_SIGNAL (integral action). "
                                            "Repeatable."),
    speeds: Optional[str] = typer.Option(None, "--speeds", metavar="START:STOP:NUM",
                                         help="Design at NUM speeds (m/s) of the motion and write a gain "
                                              "schedule, checked between the design speeds too."),
    fmt: DesignFormat = typer.Option(DesignFormat.yaml, "--format", "-f",
                                     help="yaml: the config with control.gains (or control.schedule) replaced; "
                                          "json: Q, R, K, the LQR eigenvalues and the closed-loop verdict, "
                                          "modes and margins."),
    output: Optional[str] = typer.Option(None, "--output", "-o", metavar="PATH", help="Write here (atomically)."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
) -> None:
    """An LQR autopilot for the config's actuators at one steady motion, on the open-loop
    model that 'vehstab linearize --open-loop' exports: K = R^-1 B^T P, gain[ACTUATOR][SIGNAL]
    = K[ACTUATOR, SIGNAL] (command = -sum gain (signal - steady value), SI units).  The
    design is judged by the closed-loop layer (servos in the loop).  Refused (exit 2), with
    the mode named: an unstable or undamped mode no actuator reaches or no weight sees.

    Examples:

      vehstab design remus.yaml -e cruise-1.0 -w psi=5deg -w r=5deg -i psi

      vehstab design remus.yaml -e cruise-1.0 -w psi=5deg -i psi --speeds 0.5:2:4
    """

    def body() -> int:
        from vehstab.cli.outputs import check_outputs
        from vehstab.config import parse_config
        from vehstab.config.yaml_loader import read_source
        from vehstab.output.atomic import open_output
        from vehstab.output import design_out
        from vehstab.physics.control import is_signal, signal_unit
        from vehstab.pipeline.design import DesignRequest
        from vehstab.pipeline.design import design_body
        from vehstab.pipeline.design_schedule import design_over
        from vehstab.sweep.grid import select_motion

        check_outputs(config, {"--output": output})
        text, name = read_source(config)                          # once: '-' is stdin
        cfg = parse_config(text, name)
        motion = select_motion(cfg, equilibrium)
        actuators = {a.name: a for a in (cfg.vehicle.control.actuators if cfg.vehicle.control else ())}
        weights = dict(parse_maximum("--weight", w, lambda s: signal_unit(s) if is_signal(s) else None)
                       for w in weight)
        efforts = dict(parse_maximum("--effort", e, lambda a: "rad" if a in actuators and
                                     actuators[a].fin is not None else None) for e in effort)
        request = DesignRequest(weights, efforts, tuple(dict.fromkeys(integral)))
        if speeds is None:
            found, body_json = design_body(cfg.vehicle, motion, request)
            block = design_out.gains_block(found.gains, "{indent}")
        else:
            schedule, table, body_json = design_over(cfg.vehicle, motion, request, parse_speeds(speeds))
            block = design_out.schedule_block(list(schedule.speed), table, "{indent}")
            _summarise(body_json["check"])
        with open_output(output) as stream:
            if fmt is DesignFormat.json:
                design_out.write_json(design_out.design_document(body_json, cfg.source, cfg.vehicle.name), stream)
            else:
                new, kept = design_out.splice_control(text, block)
                if not kept:
                    typer.echo("vehstab: note: the config's control key is in flow style; the config is written "
                               "anew, without its comments", err=True)
                stream.write(new)
        return EXIT_OK

    run_guarded(body, debug)


def _summarise(check: dict) -> None:
    """The dense check in words, on stderr: the verdicts and each loop's worst margins."""
    bad = check["unstable_speeds"]
    verdict = (f"not asymptotically stable at {', '.join(f'{u:g}' for u in bad)} m/s" if bad
               else "asymptotically stable at every checked speed")
    typer.echo(f"vehstab: schedule checked at {len(check['speeds'])} speeds from {check['speeds'][0]:g} to "
               f"{check['speeds'][-1]:g} m/s: {verdict}", err=True)
    for loop, worst in check["worst_margins"].items():
        parts = []
        if "phase_margin" in worst:
            parts.append(f"phase margin {worst['phase_margin']['value']:.1f} deg at {worst['phase_margin']['speed']:g}")
        if "gain_margin_lower" in worst:
            parts.append(f"lower gain margin x{worst['gain_margin_lower']['value']:.3g} at "
                         f"{worst['gain_margin_lower']['speed']:g}")
        parts.append(f"upper gain margin x{worst['gain_margin_upper']['value']:.3g} at "
                     f"{worst['gain_margin_upper']['speed']:g}" if "gain_margin_upper" in worst else "no upper gain margin")
        if "delay_margin" in worst:
            parts.append(f"delay margin {worst['delay_margin']['value']:.3g} s at {worst['delay_margin']['speed']:g}")
        typer.echo(f"vehstab:   {loop}: worst {'; '.join(parts)} (m/s)", err=True)
