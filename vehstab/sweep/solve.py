"""Thresholds of one parameter of a config's motion: what ``vehstab boundary`` and
``vehstab.find_thresholds`` share.

``pipeline.boundary.thresholds`` finds the verdict changes of a parameter p in [lo, hi]
given a function that builds the vehicle and motion at values of p.  This module binds it
to a config: the parameter by its sweep name (``sweep.parameters``, checked against the
config and the motion as ``--grid`` checks it), the search interval (a default one, or the
caller's, kept where the model is meaningful), the builder (``grid.apply_parameters``) and
the blocks a traced curve is solved in.  The command line and the Python API differ only in
how they name their options in a refusal (``Options``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ConfigError
from vehstab.sweep.grid import GridAxis, apply_parameters, sweepable
from vehstab.sweep.parameters import Parameter

Array = NDArray[np.float64]
MAX_OVER_VALUES = 10_000        # each is a whole boundary search (~25 ms at 201 samples)
BLOCK_POINTS = 20_000           # bracketing points classified at once (about 9 kB each)
COARSE_STEP_FACTOR = 1e3        # a step this many default intervals wide gets a warning


@dataclass(frozen=True)
class Options:
    """How a caller names its options in a refusal, and the error it raises: the command
    line's ``--solve``/``--within LO:HI`` and ``ConfigError``, or the API's."""

    solve: str = "--solve"
    within: str = "--within"
    within_syntax: str = "--within LO:HI"
    error: Callable[[str], Exception] = ConfigError


CLI = Options()


def default_interval(name: str, base: float, semiaxes: tuple[float, float, float],
                     vehicle: Any = None, options: Options = CLI) -> tuple[float, float]:
    """A search interval when none is given (printed in every output).

    A hydrodynamic coefficient, a fin's area or lift (or deflection) slope, a gain or a
    shaping entry is searched from 0 (switched off) to 10 times the config's value; a fin's
    position over the hull, -a1..a1.  A shaping entry the config leaves at 0 gets the
    vehicle's own scale (``shaping_interval``); a gain at 0 has none (an interval is needed).
    A servo's bandwidth or damping, which must stay > 0, is searched over two decades either
    side of the config's value; a command delay from 0 to ten times the config's.
    """
    if name.startswith("control.actuators.") and name.endswith(".delay"):
        if base > 0:
            return 0.0, 10.0 * base              # a delay: from none to ten times the config's
        raise options.error(f"{options.solve} {name}: the config's delay is 0, so there is no default search "
                            f"interval; expected {options.within_syntax}, e.g. --within 0:0.5")
    if name.startswith("control.actuators.") and base > 0:
        return base / 100.0, base * 100.0        # a servo's bandwidth or damping: > 0, two decades either way
    if name.startswith("control.shaping.") and base == 0 and vehicle is not None:
        return shaping_interval(name, vehicle)
    if name.startswith(("hydrodynamics.", "control.")):
        if name.endswith(".x"):
            return -float(semiaxes[0]), float(semiaxes[0])
        if base == 0:
            raise options.error(f"{options.solve} {name}: the config's value is 0, so there is no default search "
                                f"interval; expected {options.within_syntax}")
        return (0.0, 10.0 * base) if base > 0 else (10.0 * base, 0.0)
    if name == "speed":
        return 0.0, max(5.0, 4.0 * abs(base))
    if name == "spin":
        return 0.0, max(100.0, 4.0 * abs(base))
    if name == "angle_deg":
        return -89.0, 89.0
    if name == "cg_offset":
        return -0.5 * min(semiaxes), 1.0 * min(semiaxes)
    band = _valid_band(name, base, vehicle)
    if band is not None:
        return band
    if base == 0:        # e.g. an added-mass coupling that the config leaves at zero: no scale to go by
        raise options.error(f"{options.solve} {name}: its value in the config is 0, so there is no default interval; "
                            f"expected {options.within_syntax}")
    # A signed parameter (an added-mass coefficient is usually negative) keeps its sign.
    return tuple(sorted((base / 10.0, base * 10.0)))


def _valid_band(name: str, base: float, vehicle: Any) -> tuple[float, float] | None:
    """Where a vehicle stays a valid model input as ``name`` varies alone, for the parameters
    that a relation between fields bounds (``physics.checks``): a numeric mass within the
    neutral-buoyancy tolerance of the displaced mass (which the semiaxes and the density
    set too), a moment of inertia within the triangle inequality; intersected with base/10
    .. 10 base.  None for any other parameter, or without the vehicle."""
    if vehicle is None:
        return None
    from vehstab.physics.checks import MASS_TOLERANCE, displaced_mass

    wide = (base / 10.0, base * 10.0)
    if vehicle.mass is not None and (name == "mass" or name == "fluid_density" or name.startswith("semiaxes.")):
        ratio = float(vehicle.mass) / float(displaced_mass(vehicle.semiaxes, vehicle.fluid_density))
        if name == "mass":                         # m / m_displaced within the tolerance
            band = (base / ratio * (1 - MASS_TOLERANCE), base / ratio * (1 + MASS_TOLERANCE))
        else:                                      # the displaced mass is proportional to it
            band = (base * ratio / (1 + MASS_TOLERANCE), base * ratio / (1 - MASS_TOLERANCE))
        return max(band[0], wide[0]), min(band[1], wide[1])
    if name.startswith("inertia.") and vehicle.inertia is not None:
        k = int(name.rsplit(".", 1)[1])
        i, j = (x for x in range(3) if x != k)
        moments = [float(x) for x in vehicle.inertia]
        return max(abs(moments[i] - moments[j]), wide[0]), min(moments[i] + moments[j], wide[1])
    return None


def shaping_interval(name: str, vehicle: Any) -> tuple[float, float]:
    """The search interval of a shaping entry the config leaves at 0, from the vehicle's scales.

    K_NN: 0..1/min(m_i) (1/kg; a critical K is a difference of inverse masses, e.g.
    1/m1 - 1/m2 for the cruise along b1, and no such difference exceeds 1/min(m_i));
    w_N and W_q,NN: -m g a_min..m g a_min (N m; w3 = -m g l is a CG offset l, searched over
    |l| <= a_min as cg_offset is).
    """
    from vehstab.physics.mass_properties import mass_properties

    mp = mass_properties(replace(vehicle, hydrodynamics=None, control=None))
    if ".kinetic." in name:
        return 0.0, float(1.0 / np.min(np.asarray(mp.mass_diag, dtype=float)))
    moment = float(mp.mass) * float(vehicle.gravity) * float(min(vehicle.semiaxes))
    return -moment, moment


def solved_parameter(cfg: Any, motion: Any, name: str, options: Options = CLI, shown: str | None = None) -> Parameter:
    """The parameter to solve for, if this config and motion let it vary (the sweep's rules,
    with the refusal naming ``options.solve`` and ``shown``, the caller's text)."""
    spec = f"{name}=1"
    return sweepable(name, cfg, motion, spec,
                     lambda message: options.error(f"{options.solve} {(shown or name)!r}: {message}"))


def search_interval(cfg: Any, motion: Any, param: Parameter, within: tuple[float, float] | None,
                    options: Options = CLI, shown: str | None = None) -> tuple[float, float]:
    """``within`` (checked) or the default interval of ``param`` at the config's value."""
    base = param.value_in(cfg.vehicle, motion)
    if within is None:
        lo, hi = default_interval(param.name, base, cfg.vehicle.semiaxes, cfg.vehicle, options)
    else:
        lo, hi = within
    if param.positive and lo <= 0:
        raise options.error(f"{options.within}: {param.name} must stay > 0 (got LO = {lo:g} {param.unit})")
    if param.nonnegative and lo < 0:
        raise options.error(f"{options.within}: {param.name} must stay >= 0 (got LO = {lo:g} {param.unit})")
    bounds = param.bounds_for(cfg.vehicle)         # a coefficient's: in the vehicle's own units
    if bounds:
        for what, x in (("LO", lo), ("HI", hi)):
            if not bounds[0] <= x <= bounds[1]:
                raise options.error(
                    f"{options.within} {shown!r}: {param.name} {param.bounds_phrase(bounds)}, where the model is "
                    f"meaningful (got {what} = {x:g}); expected an interval within those bounds")
    _check_ends(cfg, motion, param, lo, hi, options)
    return lo, hi


def _check_ends(cfg: Any, motion: Any, param: Parameter, lo: float, hi: float, options: Options) -> None:
    """Refuse an interval at whose ends the vehicle or the motion is not a valid model input
    (a mass that leaves neutral buoyancy, moments that break the triangle inequality): the
    constructors' own refusal, said before any work."""
    from vehstab.errors import ModelError

    for x in (lo, hi):
        try:
            apply_parameters(cfg.vehicle, motion, {param.name: np.asarray(x)})
        except ModelError as exc:
            raise options.error(f"{options.within}: at {param.name} = {x:g} {param.unit} the model input is not "
                                f"valid ({exc}); expected an interval where it is") from None


def solve(cfg: Any, motion: Any, layer: str, param: Parameter, lo: float, hi: float, over_axis: GridAxis | None,
          samples: int, rtol: float, options: Options = CLI, shown: str | None = None,
          block_points: int = BLOCK_POINTS, margins: bool = False) -> list[list[Any]]:
    """Every verdict change of ``param`` in [lo, hi] for ``motion``, in ``layer``: one list of
    ``pipeline.boundary.Threshold`` per value of the second parameter (``over_axis``; one list
    without it).  The classifications leave out the closed loop's loop margins unless
    ``margins`` (a threshold is a change of verdict, and no verdict reads them)."""
    from vehstab.pipeline.boundary import thresholds

    q_values = over_axis.values if over_axis else np.array([np.nan])
    if len(q_values) > MAX_OVER_VALUES:
        raise options.error(f"--over {shown!r}: at most {MAX_OVER_VALUES:,} values (got {len(q_values):,}): each is a "
                            f"whole search of {samples:,} samples and its bisections; expected a coarser curve")
    name = param.name

    def build(p: np.ndarray, q: np.ndarray) -> tuple:
        values = {name: p, **({over_axis.name: q} if over_axis else {})}
        return apply_parameters(cfg.vehicle, motion, values)

    # The curve is solved a block of --over values at a time: the bracketing classifies
    # len(q) x samples points at once, about 9 kB each (100,000 values x 201 samples was
    # 24 GB); a block of BLOCK_POINTS keeps it near 200 MB.  Each value's thresholds do not
    # depend on the others', so the blocks give the same rows.
    block = max(1, block_points // samples)
    resolution = end_resolution(cfg, motion, param, lo, hi)
    rows: list[list[Any]] = []
    for k in range(0, len(q_values), block):
        rows += thresholds(build, lo, hi, q_values[k:k + block], samples=samples, rtol=rtol, layer=layer,
                           resolution=resolution, margins=margins)
    return rows


def end_resolution(cfg: Any, motion: Any, param: Parameter, lo: float, hi: float) -> float:
    """How close to an end of --within a change is that end (``pipeline.boundary``'s
    ``resolution``): END_RTOL of the parameter's natural range (its default interval), not
    of --within's span, which may be 1e8 times wider; the span's where there is none."""
    from vehstab.pipeline.boundary import END_RTOL

    try:
        natural_lo, natural_hi = default_interval(param.name, param.value_in(cfg.vehicle, motion),
                                                  cfg.vehicle.semiaxes)
    except ConfigError:
        return END_RTOL * (hi - lo)
    natural = natural_hi - natural_lo
    return END_RTOL * min(natural, hi - lo) if natural > 0 else END_RTOL * (hi - lo)


def coarse_step_note(name: str, param: Parameter, base: float, lo: float, hi: float, samples: int,
                     semiaxes: tuple[float, float, float]) -> str | None:
    """A warning when the sample step dwarfs the parameter's natural range (the default
    interval): changes inside one step are merged or missed, and a threshold placed in such
    a step (e.g. 'at 0') may be false."""
    try:
        natural_lo, natural_hi = default_interval(name, base, semiaxes)
    except ConfigError:
        return None
    step = (hi - lo) / max(samples - 1, 1)
    natural = natural_hi - natural_lo
    if not (natural > 0 and step > COARSE_STEP_FACTOR * natural):
        return None
    return (f"warning: the sample step, {step:.3g} {param.unit}, is {step / natural:.2g} times the whole default "
            f"interval of {name} ({natural_lo:g} to {natural_hi:g} {param.unit}): verdict changes within a step "
            "are merged or missed, and a threshold placed in one may be false; expected a narrower --within or "
            "more --samples")
