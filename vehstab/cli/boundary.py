"""``vehstab boundary``: the design answer -- where along a parameter the verdict changes."""

from __future__ import annotations

import math
import sys
from enum import Enum
from typing import Any, Optional

import numpy as np
import typer

from vehstab.cli.common import CONFIG_HELP, DEBUG_HELP, EXIT_OK, run_guarded
from vehstab.cli.common import Layer, choose_layer, layer_help
from vehstab.errors import ConfigError

LAYER_HELP = layer_help("Whose verdict change to solve for")
SOLVE_HELP = ("The parameter to solve for: speed, spin, angle_deg (oblique), cg_offset, fluid_density, gravity, "
              "semiaxes.0|1|2, inertia.0|1|2 (explicit inertia), mass (numeric mass); with a hydrodynamics key: "
              "hydrodynamics.derivatives.NAME (an SNAME term, e.g. N_r; one the config lacks starts from 0) and "
              "hydrodynamics.fins.N.area|x|lift_slope|deflection_slope (fin N of the config, from 0; deflection_slope for a fin "
              "actuator); with a control key: control.shaping.kinetic.N, control.shaping.potential.linear.N and "
              "control.shaping.potential.quadratic.N (the diagonal entry N of K or W_q, entry N of w; from 0 where the "
              "config gives none) and control.gains.ACTUATOR.SIGNAL (e.g. control.gains.rudder.psi; one the config "
              "lacks starts from 0).")


MAX_OVER_VALUES = 10_000        # each is a whole boundary search (~25 ms at 201 samples)
BLOCK_POINTS = 20_000           # bracketing points classified at once (about 9 kB each)
COARSE_STEP_FACTOR = 1e3        # a step this many default intervals wide gets a warning


class BoundaryFormat(str, Enum):
    table = "table"
    json = "json"
    csv = "csv"


def default_interval(name: str, base: float, semiaxes: tuple[float, float, float],
                     vehicle: Any = None) -> tuple[float, float]:
    """A search interval when --within is not given (printed in every output).

    A hydrodynamic coefficient, a fin's area or lift (or deflection) slope, a gain or a
    shaping entry is searched from 0 (switched off) to 10 times the config's value; a fin's
    position over the hull, -a1..a1.  A shaping entry the config leaves at 0 gets the
    vehicle's own scale (``shaping_interval``); a gain at 0 has none (--within is needed).
    """
    if name.startswith("control.shaping.") and base == 0 and vehicle is not None:
        return shaping_interval(name, vehicle)
    if name.startswith(("hydrodynamics.", "control.")):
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


def shaping_interval(name: str, vehicle: Any) -> tuple[float, float]:
    """The search interval of a shaping entry the config leaves at 0, from the vehicle's scales.

    K_NN: 0..1/min(m_i) (1/kg; a critical K is a difference of inverse masses, e.g.
    1/m1 - 1/m2 for the cruise along b1, and no such difference exceeds 1/min(m_i));
    w_N and W_q,NN: -m g a_min..m g a_min (N m; w3 = -m g l is a CG offset l, searched over
    |l| <= a_min as cg_offset is).
    """
    from dataclasses import replace

    from vehstab.physics.mass_properties import mass_properties

    mp = mass_properties(replace(vehicle, hydrodynamics=None, control=None))
    if ".kinetic." in name:
        return 0.0, float(1.0 / np.min(np.asarray(mp.mass_diag, dtype=float)))
    moment = float(mp.mass) * float(vehicle.gravity) * float(min(vehicle.semiaxes))
    return -moment, moment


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
        from vehstab.cli.interrupt import Work, track
        from vehstab.config import load_config
        from vehstab.output.boundary_out import MULTI_WRITERS, WRITERS
        from vehstab.sweep.grid import select_motion

        if not (0 < rtol < 1e-2):
            raise ConfigError(f"--rtol must be in (0, 0.01) (got {rtol:g})")
        if plot is not None and over is None:
            raise ConfigError("--plot draws the threshold as a curve over a second parameter; add --over PARAM2=...")
        if plot is not None:
            from vehstab.cli.outputs import check_outputs
            from vehstab.output.maps import check_plot_path

            check_plot_path(plot)
            check_outputs(config, {"--plot": plot})
        cfg = load_config(config)
        chosen_layer = choose_layer(cfg, layer, "--layer")
        every = equilibrium is None and len(cfg.motions) > 1
        if every and plot is not None:
            raise ConfigError(f"--plot draws one equilibrium's curve; {cfg.source} has {len(cfg.motions)}; "
                              "expected --equilibrium NAME with --plot")
        motions = cfg.motions if every else (select_motion(cfg, equilibrium),)
        work = track(Work(len(motions), "equilibria", [plot]))
        docs = []
        for m in motions:
            docs.append(_solve(cfg, m, chosen_layer, solve, within, over, samples, rtol))
            work.done = len(docs)
        doc = docs[0]
        if plot:
            # Before the data on stdout: a plot that cannot be written leaves stdout empty (exit 2).
            from vehstab.output.boundary_plot import plot_threshold_curves

            plot_threshold_curves(doc, plot)
            work.wrote(plot)
        if every:
            MULTI_WRITERS[fmt.value](docs, sys.stdout)
        else:
            WRITERS[fmt.value](docs[0], sys.stdout)
        if fmt is not BoundaryFormat.table:
            for doc in docs:
                for note in doc["notes"]:
                    typer.echo(f"vehstab: {doc['equilibrium'] + ': ' if every else ''}{note}", err=True)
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
    lo, hi = _interval(within, solve) if within else default_interval(solve, base, cfg.vehicle.semiaxes, cfg.vehicle)
    if param.positive and lo <= 0:
        raise ConfigError(f"--within: {solve} must stay > 0 (got LO = {lo:g} {param.unit})")
    if param.nonnegative and lo < 0:
        raise ConfigError(f"--within: {solve} must stay >= 0 (got LO = {lo:g} {param.unit})")
    _check_within_bounds(param, lo, hi, within, param.bounds_for(cfg.vehicle))
    q_values = over_axis.values if over_axis else np.array([np.nan])
    if len(q_values) > MAX_OVER_VALUES:
        raise ConfigError(f"--over {over!r}: at most {MAX_OVER_VALUES:,} values (got {len(q_values):,}): each is a "
                          f"whole search of {samples:,} samples and its bisections; expected a coarser curve")

    def build(p: np.ndarray, q: np.ndarray) -> tuple:
        values = {solve: p, **({over_axis.name: q} if over_axis else {})}
        return apply_parameters(cfg.vehicle, motion, values)

    # The curve is solved a block of --over values at a time: the bracketing classifies
    # len(q) x samples points at once, about 9 kB each (100,000 values x 201 samples was
    # 24 GB); a block of BLOCK_POINTS keeps it near 200 MB.  Each value's thresholds do not
    # depend on the others', so the blocks give the same rows.
    block = max(1, BLOCK_POINTS // samples)
    rows = []
    for k in range(0, len(q_values), block):
        rows += thresholds(build, lo, hi, q_values[k:k + block], samples=samples, rtol=rtol, layer=layer.name)
    doc = boundary_document(cfg, motion, param, lo, hi, over_axis, rows, rtol, samples,
                            layer=layer.name if len(present_layers(cfg.vehicle)) > 1 else None)
    note = _coarse_step_note(solve, param, base, lo, hi, samples, cfg.vehicle.semiaxes)
    if note:
        doc["notes"].append(note)
    return doc


def _check_within_bounds(param: Any, lo: float, hi: float, within: Optional[str],
                         bounds: Optional[tuple[float, float]]) -> None:
    """--within must stay where the model is meaningful (``bounds``, the vehicle's), as
    --grid values must."""
    if not bounds:
        return
    fmt = "g" if bounds == param.bounds else ".3g"
    for what, x in (("LO", lo), ("HI", hi)):
        if not bounds[0] <= x <= bounds[1]:
            raise ConfigError(f"--within {within!r}: {param.name} must lie between {bounds[0]:{fmt}} and "
                              f"{bounds[1]:{fmt}} {param.unit}, where the model is meaningful (got {what} = "
                              f"{x:g}); expected an interval within those bounds")


def _coarse_step_note(solve: str, param: Any, base: float, lo: float, hi: float, samples: int,
                      semiaxes: tuple[float, float, float]) -> Optional[str]:
    """A warning when the sample step dwarfs the parameter's natural range (the default
    interval): changes inside one step are merged or missed, and a threshold placed in such
    a step (e.g. 'at 0') may be false."""
    try:
        natural_lo, natural_hi = default_interval(solve, base, semiaxes)
    except ConfigError:
        return None
    step = (hi - lo) / max(samples - 1, 1)
    natural = natural_hi - natural_lo
    if not (natural > 0 and step > COARSE_STEP_FACTOR * natural):
        return None
    return (f"warning: the sample step, {step:.3g} {param.unit}, is {step / natural:.2g} times the whole default "
            f"interval of {solve} ({natural_lo:g} to {natural_hi:g} {param.unit}): verdict changes within a step "
            "are merged or missed, and a threshold placed in one may be false; expected a narrower --within or "
            "more --samples")
