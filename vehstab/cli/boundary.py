"""``vehstab boundary``: the design answer -- where along a parameter the verdict changes."""

from __future__ import annotations

import math
import sys
from enum import Enum
from typing import Any, Optional

import numpy as np
import typer

from vehstab.cli.common import CONFIG_HELP, DEBUG_HELP, EXIT_OK, run_guarded
from vehstab.cli.sweep import Layer, choose_layer
from vehstab.errors import ConfigError

LAYER_HELP = ("Whose verdict change to solve for: ideal (Leonard's ideal-fluid model) or dissipative (the "
              "forced system: damping, fins and the holding thrust). Default: dissipative when the config has a "
              "hydrodynamics key, else ideal.")
SOLVE_HELP = ("The parameter to solve for: speed, spin, angle_deg (oblique), cg_offset, fluid_density, gravity, "
              "semiaxes.0|1|2, inertia.0|1|2 (explicit inertia), mass (numeric mass); with a hydrodynamics key: "
              "hydrodynamics.derivatives.NAME (an SNAME term, e.g. N_r; one the config lacks starts from 0) and "
              "hydrodynamics.fins.N.area|x|lift_slope (fin N of the config, from 0).")


class BoundaryFormat(str, Enum):
    table = "table"
    json = "json"
    csv = "csv"


def default_interval(name: str, base: float, semiaxes: tuple[float, float, float]) -> tuple[float, float]:
    """A search interval when --within is not given (printed in every output).

    A hydrodynamic coefficient or a fin's area or lift slope is searched from 0 (the term
    switched off) to 10 times the config's value; a fin's position over the hull, -a1..a1.
    """
    if name.startswith("hydrodynamics."):
        if name.endswith(".x"):
            return -float(semiaxes[0]), float(semiaxes[0])
        if base == 0:
            raise ConfigError(f"--solve {name}: the config's value is 0, so there is no default search interval; "
                              "expected --within LO:HI")
        return (0.0, 10.0 * base) if base > 0 else (10.0 * base, 0.0)
    if name == "speed":
        return 0.0, max(5.0, 4.0 * abs(base))
    if name == "spin":
        return 0.0, max(100.0, 4.0 * abs(base))
    if name == "angle_deg":
        return -89.0, 89.0
    if name == "cg_offset":
        return -0.5 * min(semiaxes), 1.0 * min(semiaxes)
    if base == 0:        # e.g. an added-mass coupling that the config leaves at zero: no scale to go by
        raise ConfigError(f"--solve {name}: its value in the config is 0, so there is no default interval; "
                          "expected --within LO:HI")
    # A signed parameter (an added-mass coefficient is usually negative) keeps its sign.
    return tuple(sorted((base / 10.0, base * 10.0)))


def _interval(text: str, name: str) -> tuple[float, float]:
    parts = text.split(":")
    try:
        lo, hi = (float(x) for x in parts)
    except ValueError:
        raise ConfigError(f"--within {text!r}: expected LO:HI, two numbers with LO < HI (e.g. 0:3)") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
        raise ConfigError(f"--within {text!r}: expected finite LO < HI for {name}")
    return lo, hi


def _parse_as(spec: str, cfg: Any, motion: Any, option: str, shown: str) -> Any:
    """A grid axis parsed (and validated against this config and motion) by the sweep's
    parser, with errors naming ``option`` and the user's text instead of --grid."""
    from vehstab.sweep.grid import parse_axis

    try:
        return parse_axis(spec, cfg, motion)
    except ConfigError as exc:
        raise ConfigError(exc.message.replace(f"--grid {spec!r}", f"{option} {shown!r}", 1)) from None


def boundary(
    config: str = typer.Argument(..., help=CONFIG_HELP, metavar="CONFIG"),
    solve: str = typer.Option(..., "--solve", "-s", metavar="PARAM", help=SOLVE_HELP),
    equilibrium: Optional[str] = typer.Option(None, "--equilibrium", "-e", metavar="NAME",
                                              help="The config's equilibrium; default: each in turn."),
    layer: Optional[Layer] = typer.Option(None, "--layer", help=LAYER_HELP),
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
    Leonard's theorems (or, in the dissipative layer, a Routh-Hurwitz condition) applies, its closed-form value.

    Examples:

      vehstab boundary configs/triaxial_intermediate.yaml -e sway-slow --solve speed

      vehstab boundary configs/rising_spinning.yaml -e rise-fast --solve spin --within 0:100

      vehstab boundary configs/triaxial_intermediate.yaml -e sway-slow --solve cg_offset --within 0.001:0.3
          --over speed=0.2:2:10 --plot critical_cg.png

      vehstab boundary configs/remus100_finned.yaml --solve hydrodynamics.fins.0.area

      vehstab boundary configs/remus100_finned.yaml -e cruise-1.0 --solve hydrodynamics.fins.0.area
          --over speed=0.25:3:12

    With a hydrodynamics key the dissipative verdict is solved for by default: the fin area, damping or
    speed at which the forced system (fins, damping, holding thrust) turns asymptotically stable.
    """

    def body() -> int:
        from vehstab.config import load_config
        from vehstab.output.boundary_out import MULTI_WRITERS, WRITERS
        from vehstab.sweep.grid import select_motion

        if not (0 < rtol < 1e-2):
            raise ConfigError(f"--rtol must be in (0, 0.01) (got {rtol:g})")
        if plot is not None and over is None:
            raise ConfigError("--plot draws the threshold as a curve over a second parameter; add --over PARAM2=...")
        cfg = load_config(config)
        chosen_layer = choose_layer(cfg, layer, "--layer")
        every = equilibrium is None and len(cfg.motions) > 1
        if every and plot is not None:
            raise ConfigError(f"--plot draws one equilibrium's curve; {cfg.source} has {len(cfg.motions)}; "
                              "expected --equilibrium NAME with --plot")
        motions = cfg.motions if every else (select_motion(cfg, equilibrium),)
        docs = [_solve(cfg, m, chosen_layer, solve, within, over, samples, rtol) for m in motions]
        if every:
            MULTI_WRITERS[fmt.value](docs, sys.stdout)
        else:
            WRITERS[fmt.value](docs[0], sys.stdout)
        if fmt is not BoundaryFormat.table:
            for doc in docs:
                for note in doc["notes"]:
                    typer.echo(f"vehstab: {doc['equilibrium'] + ': ' if every else ''}{note}", err=True)
        doc = docs[0]
        if plot:
            from vehstab.output.boundary_plot import plot_threshold_curves

            plot_threshold_curves(doc, plot)
        return EXIT_OK

    run_guarded(body, debug)


def _solve(cfg: Any, motion: Any, layer: Any, solve: str, within: Optional[str], over: Optional[str],
           samples: int, rtol: float) -> dict:
    """The boundary document of one equilibrium: parse --solve/--over against it, pick the
    interval, find the thresholds."""
    from vehstab.output.boundary_out import boundary_document
    from vehstab.pipeline.boundary import thresholds
    from vehstab.stability.layers import present_layers
    from vehstab.sweep.grid import apply_parameters

    param = _parse_as(f"{solve}=1", cfg, motion, "--solve", solve).parameter
    over_axis = None
    if over is not None:
        over_axis = _parse_as(over, cfg, motion, "--over", over)
        if over_axis.name == solve:
            raise ConfigError(f"--over {over!r}: the second parameter must differ from --solve {solve!r}")
    base = param.value_in(cfg.vehicle, motion)
    lo, hi = _interval(within, solve) if within else default_interval(solve, base, cfg.vehicle.semiaxes)
    if param.positive and lo <= 0:
        raise ConfigError(f"--within: {solve} must stay > 0 (got LO = {lo:g} {param.unit})")
    if param.nonnegative and lo < 0:
        raise ConfigError(f"--within: {solve} must stay >= 0 (got LO = {lo:g} {param.unit})")
    bounds = param.bounds_for(cfg.vehicle)
    if bounds and (lo < bounds[0] or hi > bounds[1]):
        raise ConfigError(f"--within: {solve} must lie between {bounds[0]:.3g} and {bounds[1]:.3g} {param.unit}, "
                          f"where the model is meaningful (got {lo:g} to {hi:g})")
    q_values = over_axis.values if over_axis else np.array([np.nan])

    def build(p: np.ndarray, q: np.ndarray) -> tuple:
        values = {solve: p, **({over_axis.name: q} if over_axis else {})}
        return apply_parameters(cfg.vehicle, motion, values)

    rows = thresholds(build, lo, hi, q_values, samples=samples, rtol=rtol, layer=layer.name)
    return boundary_document(cfg, motion, param, lo, hi, over_axis, rows, rtol, samples,
                             layer=layer.name if len(present_layers(cfg.vehicle)) > 1 else None)
