"""``vehstab analyze`` and ``vehstab validate``."""

from __future__ import annotations

import math
import sys
from enum import Enum
from typing import List, Optional

import typer

from vehstab.cli.common import (CONFIG_HELP, DEBUG_HELP, EXIT_FAIL_ON, EXIT_OK, FailOn, Layer, checked_fail_on,
                                choose_layer, fail_on_help, fail_on_matched, layer_help, run_guarded)
from vehstab.errors import ConfigError, NumericalError


class AnalyzeFormat(str, Enum):
    table = "table"
    json = "json"


def _flag_number(value: Optional[float], flag: str, unit: str) -> float:
    if value is None:
        return 0.0
    if not math.isfinite(value):
        raise ConfigError(f"{flag}: must be finite (got {value}); expected a number in {unit}")
    return float(value)


def select_motions(config, names: Optional[List[str]], axis: Optional[str], speed: Optional[float],
                   spin: Optional[float]) -> tuple:
    """The motions to analyse: an ad-hoc one from flags, the named ones, or all."""
    from vehstab.physics.equilibria import AXIS_NAMES, AxialMotion

    if axis is not None or speed is not None or spin is not None:
        if names:
            raise ConfigError("--equilibrium: cannot be combined with the ad-hoc --axis/--speed/--spin flags "
                              f"(got --equilibrium {names[0]!r}); expected either --equilibrium NAME or the ad-hoc flags")
        axis = "b1" if axis is None else axis
        if axis not in AXIS_NAMES:
            raise ConfigError(f"--axis: unknown axis (got {axis!r}); expected one of {', '.join(AXIS_NAMES)}")
        u = _flag_number(speed, "--speed", "m/s")
        w = _flag_number(spin, "--spin", "rad/s")
        if config.vehicle.cg_offset != 0 and axis != "b3" and w != 0:
            raise ConfigError(f"--spin: spin about horizontal axis {axis} with cg_offset != 0 is not a relative "
                              f"equilibrium (got {w:g} rad/s); expected --spin 0, or --axis b3")
        return (AxialMotion(name="ad-hoc", axis=AXIS_NAMES.index(axis), speed=u, spin=w),)
    if not names:
        return config.motions
    by_name = {m.name: m for m in config.motions}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise ConfigError(f"--equilibrium: no equilibrium named {unknown[0]!r} in {config.source}; "
                          f"expected one of {', '.join(repr(n) for n in by_name)}")
    return tuple(by_name[n] for n in names)


def analyze(
    config: str = typer.Argument(..., help=CONFIG_HELP, metavar="CONFIG"),
    fmt: AnalyzeFormat = typer.Option(AnalyzeFormat.table, "--format", "-f",
                                      help="table for people, json (one document on stdout) for scripts."),
    equilibrium: Optional[List[str]] = typer.Option(None, "--equilibrium", "-e", metavar="NAME",
                                                    help="Analyse only this equilibrium (repeatable)."),
    axis: Optional[str] = typer.Option(None, help="Ad-hoc axial motion instead of the file's: b1, b2 or b3."),
    speed: Optional[float] = typer.Option(None, help="Ad-hoc motion: speed along the axis, m/s."),
    spin: Optional[float] = typer.Option(None, help="Ad-hoc motion: spin about the axis, rad/s."),
    fail_on: Optional[List[FailOn]] = typer.Option(None, "--fail-on", metavar="VERDICT", help=fail_on_help("motion")),
    layer: Optional[Layer] = typer.Option(None, "--layer", help=layer_help("Whose verdict --fail-on checks")),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
) -> None:
    """Classify each steady motion of a vehicle: verdict, growth rate, margin and why.

    Examples:

      vehstab analyze configs/remus100.yaml

      vehstab analyze configs/remus100.yaml --format json | jq '.results[].verdict'

      vehstab analyze configs/remus100.yaml --axis b1 --speed 2

      cat vehicle.yaml | vehstab analyze - --fail-on unstable

      vehstab analyze autopilot.yaml --fail-on requirement

      vehstab analyze configs/remus100_autopilot.yaml --format json | jq '.results[].closed_loop.modes[0]'

    With a control key the table adds the closed loop's verdict, its slowest named modes
    ("Closed-loop modes": which state and which loop each lives in, its damping, period and
    time constant) and each loop's margins, and checks the config's requirements (docs/autopilot.md).
    """

    def body() -> int:
        from vehstab.pipeline.analysis import analyze as run_analysis
        from vehstab.config import load_config
        from vehstab.output.json_out import analysis_document, write_json
        from vehstab.physics.mass_properties import mass_properties
        from vehstab.report.result import vehicle_dict
        from vehstab.stability.ideal.tolerances import Tolerances

        from vehstab.cli.interrupt import Work, track

        cfg = load_config(config)
        wanted = checked_fail_on(cfg, fail_on)
        gate = choose_layer(cfg, layer, "--layer")
        motions = select_motions(cfg, equilibrium, axis, speed, spin)
        work = track(Work(len(motions), "equilibria"))       # for the line an interruption prints
        tol = Tolerances()
        results = run_analysis(cfg.vehicle, motions, tol)
        work.done = len(motions)
        document = analysis_document(vehicle_dict(cfg.vehicle, mass_properties(cfg.vehicle)), results,
                                     tol.to_dict(), cfg.notes, cfg.source)
        if fmt is AnalyzeFormat.json:
            write_json(document, sys.stdout)
        else:
            from vehstab.output.table import write_table
            write_table(document, sys.stdout)
        failed = layer_failures(document["results"])
        if failed:
            raise NumericalError(f"{failed[0]}; the output holds every other verdict"
                                 + (f" ({len(failed) - 1} more such failure{'s' if len(failed) > 2 else ''})"
                                    if len(failed) > 1 else ""))
        gated = [r["verdict"] if gate.name == "ideal" else (r.get(gate.name) or {}).get("verdict")
                 for r in document["results"]]
        missed = any(not c["passed"] for r in document["results"]
                     for c in (r.get("closed_loop") or {}).get("requirements", []))
        return EXIT_FAIL_ON if fail_on_matched(wanted, gated, missed) else EXIT_OK

    run_guarded(body, debug)


LAYER_BLOCKS = {"dissipative": "dissipative", "closed_loop": "closed-loop"}


def layer_failures(results: List[dict]) -> List[str]:
    """Where a computation failed: a layer's at a point the ideal layer analysed (a verdict of
    null beside a verdict, issue 27), or the point's own (its linearisation or spectrum not
    finite: a speed of 1e200 overflows ||A||).  Neither may pass as a successful run (exit
    3, as ``sweep`` exits for the same points); a point that failed for its inputs (no
    equilibrium, non-physical) is an answer, and its error says why."""
    from vehstab.stability.results import ERRORS, NONFINITE_RESULT_ERROR

    out = []
    for r in results:
        if r.get("verdict") is None:
            if r.get("error") == ERRORS[NONFINITE_RESULT_ERROR]:
                out.append(f"the computation failed at {r.get('name')!r}: {r['error']}")
            continue
        for key, title in LAYER_BLOCKS.items():
            block = r.get(key)
            if block is not None and block.get("verdict") is None:
                why = (block.get("notes") or ["computation failed"])[0]
                out.append(f"the {title} layer failed at {r.get('name')!r}: {why}")
    return out


def validate(
    config: str = typer.Argument(..., help=CONFIG_HELP, metavar="CONFIG"),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
) -> None:
    """Check a config without analysing it: exit 0 and a one-line summary, or exit 2 and the error."""

    def body() -> int:
        from vehstab.config import load_config

        cfg = load_config(config)
        names = ", ".join(m.name for m in cfg.motions)
        added = "" if cfg.vehicle.added_mass is None else "; added mass: SNAME coefficients from the config"
        typer.echo(f"{cfg.source}: ok: {cfg.vehicle.name or 'unnamed vehicle'}; "
                   f"{len(cfg.motions)} equilibria ({names}){added}")
        if cfg.vehicle.hydrodynamics is not None:
            from vehstab.config.hydro import describe_hydrodynamics

            typer.echo(f"{cfg.source}: {describe_hydrodynamics(cfg.vehicle.hydrodynamics)}")
        if cfg.vehicle.control is not None:
            from vehstab.config.control_checks import describe_control

            typer.echo(f"{cfg.source}: {describe_control(cfg.vehicle.control, cfg.vehicle.hydrodynamics)}")
        for note in cfg.notes:
            typer.echo(f"note: {note}", err=True)
        return EXIT_OK

    run_guarded(body, debug)
