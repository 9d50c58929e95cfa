"""The sweepable quantities: name -> where the value lives, its unit, what is physical.

Two kinds of entry:

* ``PARAMETERS``: fixed names (``speed``, ``cg_offset``, ``semiaxes.0``, ...), each a field
  (or a component of a 3-vector field) of the ``Vehicle`` or of the motion;
* ``PARAMETER_FAMILIES``: names with a variable part, resolved on demand by
  ``lookup_parameter``:

  - ``hydrodynamics.derivatives.NAME``: the SNAME coefficient NAME (``Y_v``,
    ``X_u|u|``, ...); a NAME the config does not give starts from 0 (the term is added);
  - ``hydrodynamics.fins.N.area|x|lift_slope|deflection_slope``: a field of the config's
    fin N (a deflection slope the config does not give starts from the lift slope);
  - ``added_mass.NAME``: the SNAME added-mass coefficient NAME (``Y_rdot``, ...) of the
    config's ``added_mass``; one entry of the symmetric matrix has two names (Y_rdot,
    N_vdot), and either sets both;
  - ``control.shaping.kinetic.N``, ``control.shaping.potential.linear.N`` and
    ``control.shaping.potential.quadratic.N``: the diagonal entry N of K or W_q (the rest
    of the matrix kept), or entry N of w; shaping the config does not give starts from 0;
  - ``control.gains.ACTUATOR.SIGNAL``: one gain of the law; a gain the config does not give
    starts from 0 (a config that schedules its gains has none: it is refused);
  - ``control.schedule.gains.ACTUATOR.SIGNAL.K``: the gain of a schedule's entry at design
    speed number K;
  - ``control.actuators.N.servo.bandwidth|damping``: the servo of the config's actuator N
    (which must have a servo; damping, a second-order one).
  - ``control.actuators.N.delay``: the command delay T (s, >= 0) of the config's actuator N.

  (the ``control.`` families are in ``sweep.control_parameters``; ``Parameter`` itself in
  ``sweep.parameter``).

Values become arrays in the ``Vehicle``'s fields (or the ``Derivative``/``Fin`` fields of
its ``Hydrodynamics``, the ``Shaping`` and ``Gain`` fields of its ``Control``), which
broadcast over the batch: the core never sees a loop.  A parameter whose unit depends on the
config (a gain's, on its actuator) is ``bind``-ed to the vehicle once the config is known.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from vehstab.config import DENSITY_RANGE, GRAVITY_RANGE, SEMIAXIS_RANGE, VehicleConfig
from vehstab.config.added_mass import NAME_PATTERN, coefficient_index, coefficient_unit, coefficients
from vehstab.config.hydro import FIN_POWERS
from vehstab.config.magnitudes import vehicle_units
from vehstab.physics import checks
from vehstab.physics.forces import Derivative, Hydrodynamics, parse_term, term_exponents, term_unit
from vehstab.physics.vehicle import Vehicle
from vehstab.sweep.control_parameters import (GAIN_PREFIX, SERVO_FIELDS, SHAPING_PARTS, _delay, _gain, _servo,
                                              _shaping, schedule_gain)
from vehstab.sweep.parameter import Array, Needs, Parameter

# Magnitudes beyond which a swept value means nothing for a vehicle in water (a motion's
# speed and spin: the config's own ``checks.SPEED_BOUNDS``, ``SPIN_BOUNDS``; a hull of 10^6 m,
# the semiaxes' own bound), well before the arithmetic overflows: --grid speed=-1e308:1e308:3
# used to give rows of nulls.
CG_OFFSET_BOUNDS = (-SEMIAXIS_RANGE[1], SEMIAXIS_RANGE[1])
DERIVATIVE_PREFIX = "hydrodynamics.derivatives."
FIN_PATTERN = re.compile(r"hydrodynamics\.fins\.(\d+)\.(\w+)$")
FIN_FIELDS = {"area": ("area S", "m^2"), "x": ("position x", "m"), "lift_slope": ("lift slope c_Lα", "1/rad"),
              "deflection_slope": ("deflection slope c_Lδ", "1/rad")}


@dataclass(frozen=True)
class DerivativeParameter(Parameter):
    """The coefficient of SNAME term ``term`` (``field`` is ``"hydrodynamics"``)."""

    term: str = ""

    def bounds_for(self, vehicle: Vehicle) -> tuple[float, float]:
        limit = vehicle_units(vehicle).limit(1, *term_exponents(self.term))
        return -limit, limit

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        hydro = vehicle.hydrodynamics
        terms = [] if hydro is None else [d for d in hydro.derivatives if d.name == self.term]
        return float(terms[0].value) if terms else 0.0

    def apply(self, fields: dict[str, object], values: Array) -> None:
        hydro: Hydrodynamics = fields["hydrodynamics"]
        swept = Derivative(self.term, values)
        kept = tuple(swept if d.name == self.term else d for d in hydro.derivatives)
        if all(d.name != self.term for d in hydro.derivatives):
            kept += (swept,)
        fields["hydrodynamics"] = replace(hydro, derivatives=kept)


@dataclass(frozen=True)
class FinParameter(Parameter):
    """Field ``attribute`` (area, x, lift_slope) of fin number ``index``."""

    index: int = 0
    attribute: str = "area"

    def label_for(self, vehicle: Vehicle) -> str:
        fin = vehicle.hydrodynamics.fins[self.index]
        return f"{fin.name} ({fin.plane} fin {self.index}) {FIN_FIELDS[self.attribute][0]}"

    def bounds_for(self, vehicle: Vehicle) -> tuple[float, float]:
        limit = vehicle_units(vehicle).limit(0, FIN_POWERS[self.attribute], 0)
        return -limit, limit

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        fin = vehicle.hydrodynamics.fins[self.index]
        if self.attribute == "deflection_slope" and fin.deflection_slope is None:
            return float(fin.lift_slope)           # an all-moving fin's c_Ld is its c_La
        return float(getattr(fin, self.attribute))

    def apply(self, fields: dict[str, object], values: Array) -> None:
        hydro: Hydrodynamics = fields["hydrodynamics"]
        fins = list(hydro.fins)
        fins[self.index] = replace(fins[self.index], **{self.attribute: values})
        fields["hydrodynamics"] = replace(hydro, fins=tuple(fins))


def _explicit_inertia(cfg: VehicleConfig, motion: object) -> str | None:
    return None if cfg.vehicle.inertia is not None else (
        "the config's inertia is 'uniform' (it follows the semiaxes and mass); give "
        "inertia: [I1, I2, I3] in the config to sweep it")


def _numeric_mass(cfg: VehicleConfig, motion: object) -> str | None:
    return None if cfg.vehicle.mass is not None else (
        "the config's mass is 'neutral' (it follows the semiaxes and density); give a numeric "
        "mass in the config to sweep it")


def _motion_field(field: str) -> Needs:
    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        if field in motion.parameters():
            return None
        return (f"equilibrium {motion.name!r} is of family {motion.family!r}, which has no {field} "
                f"(its parameters: {', '.join(motion.parameters())})")
    return needs


def _registry() -> dict[str, Parameter]:
    params = [
        Parameter("speed", "speed U", "m/s", "motion", "speed", bounds=checks.SPEED_BOUNDS, needs=_motion_field("speed")),
        Parameter("spin", "spin ω", "rad/s", "motion", "spin", bounds=checks.SPIN_BOUNDS, needs=_motion_field("spin")),
        Parameter("angle_deg", "angle θ", "degrees", "motion", "angle_deg", bounds=(-360.0, 360.0),
                  needs=_motion_field("angle_deg")),
        Parameter("cg_offset", "CG offset l", "m", "vehicle", "cg_offset", bounds=CG_OFFSET_BOUNDS),
        Parameter("fluid_density", "fluid density ρ", "kg/m^3", "vehicle", "fluid_density",
                  positive=True, bounds=DENSITY_RANGE),
        Parameter("gravity", "gravity g", "m/s^2", "vehicle", "gravity", positive=True,
                  bounds=GRAVITY_RANGE),
    ]
    params += [Parameter(f"semiaxes.{k}", f"semiaxis a{k + 1}", "m", "vehicle", "semiaxes", k,
                         positive=True, bounds=SEMIAXIS_RANGE) for k in range(3)]
    params += [Parameter(f"inertia.{k}", f"body inertia I{k + 1}", "kg m^2", "vehicle", "inertia", k,
                         positive=True, needs=_explicit_inertia) for k in range(3)]
    params.append(Parameter("mass", "mass m", "kg", "vehicle", "mass", positive=True,
                            needs=_numeric_mass))
    return {p.name: p for p in params}


PARAMETERS: dict[str, Parameter] = _registry()

_NO_HYDRO = ("the config has no 'hydrodynamics' key; add one (derivatives and/or fins, see "
             "docs/configuration.md) to sweep its terms")


def _derivative(name: str) -> Parameter | None:
    """``hydrodynamics.derivatives.NAME`` (None for another prefix)."""
    if not name.startswith(DERIVATIVE_PREFIX):
        return None
    term = name[len(DERIVATIVE_PREFIX):]
    try:
        parse_term(term)
    except ValueError as exc:
        what, _, accepted = str(exc).partition("; expected ")
        why = f"{term!r} is not an SNAME derivative name ({what}; a name is {accepted or 'e.g. Y_v'})"
        return Parameter(name, term, "", "vehicle", "hydrodynamics", needs=lambda cfg, motion: why)

    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        return _NO_HYDRO if cfg.vehicle.hydrodynamics is None else None
    return DerivativeParameter(name, f"{term}", term_unit(term), "vehicle", "hydrodynamics", needs=needs, term=term)


def _fin(name: str) -> Parameter | None:
    """``hydrodynamics.fins.N.FIELD`` (None for another prefix)."""
    match = FIN_PATTERN.match(name)
    if not name.startswith("hydrodynamics.fins.") or match is None or match.group(2) not in FIN_FIELDS:
        return None
    index, attribute = int(match.group(1)), match.group(2)
    label, unit = FIN_FIELDS[attribute]

    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        hydro = cfg.vehicle.hydrodynamics
        if hydro is None:
            return _NO_HYDRO
        if index >= len(hydro.fins):
            return f"the config has {len(hydro.fins)} fin(s), numbered from 0; there is no fin {index}"
        if attribute == "deflection_slope" and index not in _fin_actuators(cfg.vehicle):
            return (f"fin {index} ({hydro.fins[index].name}) is not an actuator, and its deflection slope acts only "
                    f"through one: add control: actuators: [{{name: ..., fin: {hydro.fins[index].name}}}] to sweep it")
        return None
    return FinParameter(name, f"fin {index} {label}", unit, "vehicle", "hydrodynamics", needs=needs,
                        nonnegative=attribute != "x", index=index, attribute=attribute)


ADDED_MASS_PREFIX = "added_mass."


@dataclass(frozen=True)
class AddedMassParameter(Parameter):
    """SNAME coefficient ``entry`` = (row, column) of the symmetric added-mass matrix
    (``field`` is ``"added_mass"``, M_A = -coefficient): a value sets (i, j) and (j, i)."""

    entry: tuple[int, int] = (0, 0)

    def bounds_for(self, vehicle: Vehicle) -> tuple[float, float]:
        limit = vehicle_units(vehicle).limit(1, (self.entry[0] >= 3) + (self.entry[1] >= 3), 0)
        return -limit, limit

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        return float(-np.asarray(vehicle.added_mass, dtype=float)[self.entry])

    def apply(self, fields: dict[str, object], values: Array) -> None:
        base = np.asarray(fields["added_mass"], dtype=float)
        shape = np.broadcast_shapes(base.shape[:-2], values.shape)
        matrix = np.array(np.broadcast_to(base, shape + (6, 6)))
        i, j = self.entry
        matrix[..., i, j] = matrix[..., j, i] = -values
        fields["added_mass"] = matrix


def _added_mass(name: str) -> Parameter | None:
    """``added_mass.NAME`` (None for another prefix)."""
    if not name.startswith(ADDED_MASS_PREFIX):
        return None
    coefficient = name[len(ADDED_MASS_PREFIX):]
    entry = coefficient_index(coefficient)
    if entry is None:
        why = f"{coefficient!r} is not an SNAME added-mass coefficient (a name is {NAME_PATTERN}, e.g. Y_rdot)"
        return Parameter(name, coefficient, "", "vehicle", "added_mass", needs=lambda cfg, motion: why)

    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        return None if cfg.vehicle.added_mass is not None else (
            "the config has no added_mass (Lamb's ellipsoid values follow the semiaxes); give "
            "added_mass: {X_udot: ..., ...} in the config to sweep its SNAME coefficients")
    return AddedMassParameter(name, f"added mass {coefficient}", coefficient_unit(*entry), "vehicle", "added_mass",
                              needs=needs, entry=entry)


def same_quantity(a: str, b: str) -> bool:
    """Whether two parameter names set the same number (Y_rdot and N_vdot are one entry)."""
    pa, pb = lookup_parameter(a), lookup_parameter(b)
    ea, eb = getattr(pa, "entry", None), getattr(pb, "entry", None)
    return a == b or (ea is not None and eb is not None and sorted(ea) == sorted(eb))


def _fin_actuators(vehicle: Vehicle) -> set[int]:
    control = vehicle.control
    return set() if control is None else {a.fin for a in control.actuators if a.fin is not None}


PARAMETER_FAMILIES: tuple[Callable[[str], Parameter | None], ...] = (_derivative, _fin, _added_mass, _shaping, _gain,
                                                                     schedule_gain, _servo, _delay)


def lookup_parameter(name: str) -> Parameter | None:
    """The parameter called ``name``: a fixed one, or one of a family (None if unknown)."""
    if name in PARAMETERS:
        return PARAMETERS[name]
    for family in PARAMETER_FAMILIES:
        found = family(name)
        if found is not None:
            return found
    return None


def available_parameters(cfg: VehicleConfig, motion: object) -> list[str]:
    """The names this config and motion allow sweeping: the fixed ones in registry order,
    then each configured derivative, each fin's fields, the added-mass coefficients, the
    shaping entries, the configured gains and every knot of a gain schedule."""
    names = [name for name, p in PARAMETERS.items() if p.needs(cfg, motion) is None]
    hydro = cfg.vehicle.hydrodynamics
    if hydro is not None:
        names += [DERIVATIVE_PREFIX + d.name for d in hydro.derivatives]
        actuated = _fin_actuators(cfg.vehicle)
        names += [f"hydrodynamics.fins.{i}.{field}" for i in range(len(hydro.fins)) for field in FIN_FIELDS
                  if field != "deflection_slope" or i in actuated]
    if cfg.vehicle.added_mass is not None:
        # The config's coefficients; any other added_mass.NAME is accepted as well (it starts from 0).
        names += [ADDED_MASS_PREFIX + n for n in coefficients(cfg.vehicle.added_mass)]
    control = cfg.vehicle.control
    if control is not None:
        # Every shaping entry (from 0 where the config gives none) and the configured gains; any other
        # control.gains.ACTUATOR.SIGNAL of a configured actuator is accepted as well (it starts from 0).
        names += [f"control.shaping.{part}.{k}" for part in SHAPING_PARTS for k in range(3)]
        names += [f"{GAIN_PREFIX}{control.actuators[g.actuator].name}.{g.signal}" for g in control.gains]
        if control.schedule is not None:
            names += [f"control.schedule.gains.{control.actuators[g.actuator].name}.{g.signal}.{k}"
                      for g in control.schedule.gains for k in range(len(control.schedule.speed))]
        names += [f"control.actuators.{i}.servo.{field}" for i, a in enumerate(control.actuators)
                  if a.servo is not None for field in SERVO_FIELDS
                  if field == "bandwidth" or a.servo.damping is not None]
        names += [f"control.actuators.{i}.delay" for i in range(len(control.actuators))]
    return names
