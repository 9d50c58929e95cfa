"""``vehstab boundary``: the design answer -- where along a parameter the verdict changes."""

from __future__ import annotations

import csv
import json
import math
import sys
from enum import Enum
from typing import Any, Optional

import numpy as np
import typer

from vehstab.cli.common import CONFIG_HELP, DEBUG_HELP, EXIT_OK, run_guarded
from vehstab.errors import ConfigError

SOLVE_HELP = ("The parameter to solve for: speed, spin, angle_deg (oblique), cg_offset, fluid_density, gravity, "
              "semiaxes.0|1|2, inertia.0|1|2 (explicit inertia), mass (numeric mass).")


class BoundaryFormat(str, Enum):
    table = "table"
    json = "json"
    csv = "csv"


def default_interval(name: str, base: float, semiaxes: tuple[float, float, float]) -> tuple[float, float]:
    """A search interval when --within is not given (printed in every output)."""
    if name == "speed":
        return 0.0, max(5.0, 4.0 * abs(base))
    if name == "spin":
        return 0.0, max(100.0, 4.0 * abs(base))
    if name == "angle_deg":
        return -89.0, 89.0
    if name == "cg_offset":
        return -0.5 * min(semiaxes), 1.0 * min(semiaxes)
    return base / 10.0, base * 10.0


def _interval(text: str, name: str) -> tuple[float, float]:
    parts = text.split(":")
    try:
        lo, hi = (float(x) for x in parts)
    except ValueError:
        raise ConfigError(f"--within {text!r}: expected LO:HI, two numbers with LO < HI (e.g. 0:3)") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
        raise ConfigError(f"--within {text!r}: expected finite LO < HI for {name}")
    return lo, hi


def _base_value(vehicle: Any, motion: Any, name: str) -> float:
    from vehstab.sweep.grid import PARAMETERS

    p = PARAMETERS[name]
    source = vehicle if p.target == "vehicle" else motion
    value = np.asarray(getattr(source, p.field), dtype=float)
    return float(value[p.component] if p.component is not None else value)


def _parse_as(spec: str, cfg: Any, motion: Any, option: str, shown: str) -> Any:
    """A grid axis parsed (and validated against this config and motion) by the sweep's
    parser, with errors naming ``option`` and the user's text instead of --grid."""
    from vehstab.sweep.grid import parse_axis

    try:
        return parse_axis(spec, cfg, motion)
    except ConfigError as exc:
        raise ConfigError(exc.message.replace(f"--grid {spec!r}", f"{option} {shown!r}", 1)) from None


def _document(cfg: Any, motion: Any, param: Any, lo: float, hi: float, over: Any, rows: list, rtol: float,
              samples: int) -> dict[str, Any]:
    from vehstab import __version__
    from vehstab.stability.result import SCHEMA_VERSION, finite_or_none

    lists = [[t.to_dict() for t in row] for row in rows]
    notes = []
    if not any(lists):
        notes.append(f"no verdict change of {param.name} in [{lo:g}, {hi:g}] {param.unit}"
                     + (f" at any {over.name} on the grid" if over else ""))
    return finite_or_none({
        "schema_version": SCHEMA_VERSION, "vehstab_version": __version__, "source": cfg.source,
        "vehicle": cfg.vehicle.name, "equilibrium": motion.name, "family": motion.family,
        "parameter": {"name": param.name, "unit": param.unit, "within": [lo, hi]},
        "over": None if over is None else {"name": over.name, "unit": over.parameter.unit,
                                           "values": over.values.tolist()},
        "settings": {"rtol": rtol, "samples": samples},
        "thresholds": lists if over is not None else lists[0],
        "notes": notes,
    })


def _write_csv(doc: dict[str, Any], stream: Any) -> None:
    fields = ["value", "below", "above", "closed_form", "difference", "theorem", "condition", "method"]
    over = doc["over"]
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(([over["name"]] if over else []) + fields)
    rows = zip(over["values"], doc["thresholds"]) if over else [(None, doc["thresholds"])]
    for q, thresholds in rows:
        for t in thresholds:
            writer.writerow(([q] if over else []) + ["" if t[f] is None else t[f] for f in fields])


def _write_table(doc: dict[str, Any], stream: Any) -> None:
    from rich.console import Console
    from rich.table import Table

    from vehstab.output.table import VERDICT_STYLE

    p = doc["parameter"]
    console = Console(file=stream, highlight=False, width=None if stream.isatty() else 160)
    title = (f"{doc['vehicle'] or 'vehicle'} / {doc['equilibrium']}: thresholds of {p['name']} ({p['unit']}) "
             f"in [{p['within'][0]:g}, {p['within'][1]:g}]")
    t = Table(title=title, title_justify="left")
    over = doc["over"]
    if over:
        t.add_column(f"{over['name']} ({over['unit']})", justify="right")
    for col in ("threshold", "below → above", "closed form", "difference", "condition"):
        t.add_column(col, justify="right" if col in ("threshold", "closed form", "difference") else "left")
    rows = zip(over["values"], doc["thresholds"]) if over else [(None, doc["thresholds"])]
    for q, thresholds in rows:
        for th in thresholds:
            below = f"[{VERDICT_STYLE.get(th['below'], 'red')}]{th['below'] or 'no equilibrium'}[/]"
            above = f"[{VERDICT_STYLE.get(th['above'], 'red')}]{th['above'] or 'no equilibrium'}[/]"
            cells = [f"{th['value']:.10g}", f"{below} → {above}",
                     "—" if th["closed_form"] is None else f"{th['closed_form']:.10g}",
                     "—" if th["difference"] is None else f"{th['difference']:.2e}",
                     th["condition"] or "—"]
            t.add_row(*([f"{q:g}"] if over else []), *cells)
    console.print(t)
    for note in doc["notes"]:
        console.print(f"note: {note}")


WRITERS = {BoundaryFormat.table: _write_table, BoundaryFormat.csv: _write_csv,
           BoundaryFormat.json: lambda doc, stream: stream.write(json.dumps(doc, indent=2, allow_nan=False) + "\n")}


def boundary(
    config: str = typer.Argument(..., help=CONFIG_HELP, metavar="CONFIG"),
    solve: str = typer.Option(..., "--solve", "-s", metavar="PARAM", help=SOLVE_HELP),
    equilibrium: Optional[str] = typer.Option(None, "--equilibrium", "-e", metavar="NAME",
                                              help="The config's equilibrium (needed when it has several)."),
    within: Optional[str] = typer.Option(None, "--within", metavar="LO:HI",
                                         help="Search interval of PARAM (default: a wide range, printed)."),
    over: Optional[str] = typer.Option(None, "--over", metavar="PARAM2=START:STOP:NUM",
                                       help="Trace the threshold as a curve over a second parameter."),
    samples: int = typer.Option(201, "--samples", min=3, max=100_000,
                                help="Grid points for bracketing; changes closer than LO..HI/samples can be missed."),
    rtol: float = typer.Option(1e-9, "--rtol", help="Relative tolerance of each threshold."),
    fmt: BoundaryFormat = typer.Option(BoundaryFormat.table, "--format", "-f", help="table, json or csv."),
    plot: Optional[str] = typer.Option(None, "--plot", metavar="PATH.png",
                                       help="Plot the threshold curve (needs --over)."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
) -> None:
    """Find every value of PARAM where the verdict changes: the smallest CG offset, the critical speed, the spin
    that stabilises a motion.  Each threshold comes with the verdicts on either side and, where one of
    Leonard's theorems applies, its closed-form value.

    Examples:

      vehstab boundary configs/triaxial_intermediate.yaml -e sway-slow --solve speed

      vehstab boundary configs/rising_spinning.yaml -e rise-fast --solve spin --within 0:100

      vehstab boundary configs/triaxial_intermediate.yaml -e sway-slow --solve cg_offset --within 0.001:0.3
          --over speed=0.2:2:10 --plot critical_cg.png
    """

    def body() -> int:
        from vehstab.boundary import thresholds
        from vehstab.config import load_config
        from vehstab.sweep.grid import apply_parameters, select_motion

        if not (0 < rtol < 1e-2):
            raise ConfigError(f"--rtol must be in (0, 0.01) (got {rtol:g})")
        if plot is not None and over is None:
            raise ConfigError("--plot draws the threshold as a curve over a second parameter; add --over PARAM2=...")
        cfg = load_config(config)
        motion = select_motion(cfg, equilibrium)
        param = _parse_as(f"{solve}=1", cfg, motion, "--solve", solve).parameter
        over_axis = None
        if over is not None:
            over_axis = _parse_as(over, cfg, motion, "--over", over)
            if over_axis.name == solve:
                raise ConfigError(f"--over {over!r}: the second parameter must differ from --solve {solve!r}")
        base = _base_value(cfg.vehicle, motion, solve)
        lo, hi = _interval(within, solve) if within else default_interval(solve, base, cfg.vehicle.semiaxes)
        if param.positive and lo <= 0:
            raise ConfigError(f"--within: {solve} must stay > 0 (got LO = {lo:g} {param.unit})")
        q_values = over_axis.values if over_axis else np.array([np.nan])

        def build(p: np.ndarray, q: np.ndarray) -> tuple:
            values = {solve: p, **({over_axis.name: q} if over_axis else {})}
            return apply_parameters(cfg.vehicle, motion, values)

        rows = thresholds(build, lo, hi, q_values, samples=samples, rtol=rtol)
        doc = _document(cfg, motion, param, lo, hi, over_axis, rows, rtol, samples)
        WRITERS[fmt](doc, sys.stdout)
        if fmt is not BoundaryFormat.table:
            for note in doc["notes"]:
                typer.echo(f"vehstab: {note}", err=True)
        if plot:
            from vehstab.output.boundary_plot import plot_threshold_curves

            plot_threshold_curves(doc, plot)
        return EXIT_OK

    run_guarded(body, debug)
