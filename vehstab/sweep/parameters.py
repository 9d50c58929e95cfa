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
    speed number K (``sweep.schedule_parameters``);
  - ``control.actuators.N.servo.bandwidth|damping``: the servo of the config's actuator N
    (which must have a servo; damping, a second-order one).
  - ``control.actuators.N.delay``: the command delay T (s, >= 0) of the config's actuator N.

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
from numpy.typing import NDArray

from vehstab.config import DENSITY_RANGE, GRAVITY_RANGE, SEMIAXIS_RANGE, VehicleConfig
from vehstab.config.added_mass import NAME_PATTERN, coefficient_index, coefficient_unit, coefficients
from vehstab.config.control import SIGNAL_LIST, actuator_gain_limit, gain_unit
from vehstab.config.hydro import FIN_POWERS
from vehstab.config.magnitudes import shaping_limit, vehicle_units
from vehstab.physics.control import Control, Gain, Shaping, is_signal, signal_unit
from vehstab.physics.forces import Derivative, Hydrodynamics, parse_term, term_exponents, term_unit
from vehstab.physics.vehicle import Vehicle

Array = NDArray[np.float64]
# Magnitudes beyond which a swept value means nothing for a vehicle in water (a third of the
# speed of light; a hull of 10^6 m, the semiaxes' own bound), well before the arithmetic
# overflows: --grid speed=-1e308:1e308:3 used to give rows of nulls.
SPEED_BOUNDS = (-1e8, 1e8)
SPIN_BOUNDS = (-1e8, 1e8)
CG_OFFSET_BOUNDS = (-SEMIAXIS_RANGE[1], SEMIAXIS_RANGE[1])
Needs = Callable[[VehicleConfig, object], "str | None"]
DERIVATIVE_PREFIX = "hydrodynamics.derivatives."
FIN_PATTERN = re.compile(r"hydrodynamics\.fins\.(\d+)\.(\w+)$")
FIN_FIELDS = {"area": ("area S", "m^2"), "x": ("position x", "m"), "lift_slope": ("lift slope c_Lα", "1/rad"),
              "deflection_slope": ("deflection slope c_Lδ", "1/rad")}


@dataclass(frozen=True)
class Parameter:
    """One sweepable quantity.

    ``field`` names the ``Vehicle`` or motion attribute (``target``); ``component``
    picks an entry of a 3-vector field.  ``needs`` returns why the config and the chosen
    motion do not allow sweeping it (None when they do).  ``positive``: values must be
    > 0; ``nonnegative``: >= 0.
    """

    name: str
    label: str
    unit: str
    target: str
    field: str
    component: int | None = None
    positive: bool = False
    bounds: tuple[float, float] | None = None
    needs: Needs = lambda cfg, motion: None
    nonnegative: bool = False

    def label_for(self, vehicle: Vehicle) -> str:
        """The label, with names the vehicle gives (a fin's) where the parameter has one."""
        return self.label

    def bind(self, vehicle: Vehicle) -> "Parameter":
        """This parameter with what the vehicle decides filled in (a gain's unit); most
        parameters do not depend on it and return themselves."""
        return self

    def bounds_for(self, vehicle: Vehicle) -> tuple[float, float] | None:
        """The range the values must lie in, for this vehicle (``bounds`` by default; a
        coefficient's is set in the vehicle's own units, ``config.magnitudes``)."""
        return self.bounds

    def bounds_phrase(self, bounds: tuple[float, float] | None = None) -> str:
        """The values it may take, as the predicate of a refusal: ``bounds`` (the vehicle's,
        ``bounds_for``; by default its own) with its sign condition, so that a fin's
        deflection slope "must lie between 0 and 1e+06 1/rad", not between -1e+06 and 1e+06."""
        lo, hi = bounds or self.bounds
        fmt = "g" if bounds is None or bounds == self.bounds else ".3g"
        if self.positive and lo <= 0:
            return f"must be > 0 and at most {hi:{fmt}} {self.unit}"
        if self.nonnegative and lo < 0:
            lo = 0.0
        return f"must lie between {lo:{fmt}} and {hi:{fmt}} {self.unit}"

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        """The parameter's value in the config's vehicle or motion (SI)."""
        base = np.asarray(getattr(vehicle if self.target == "vehicle" else motion, self.field), dtype=float)
        return float(base[self.component] if self.component is not None else base)

    def apply(self, fields: dict[str, object], values: Array) -> None:
        """Override ``fields[self.field]`` (the dict of a vehicle or motion) by ``values``."""
        if self.component is None:
            fields[self.field] = values
            return
        base = np.asarray(fields[self.field], dtype=float)
        shape = np.broadcast_shapes(base.shape[:-1], values.shape)
        vec = np.array(np.broadcast_to(base, shape + (3,)))
        vec[..., self.component] = values
        fields[self.field] = vec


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
        Parameter("speed", "speed U", "m/s", "motion", "speed", bounds=SPEED_BOUNDS, needs=_motion_field("speed")),
        Parameter("spin", "spin ω", "rad/s", "motion", "spin", bounds=SPIN_BOUNDS, needs=_motion_field("spin")),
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


CONTROL_PREFIX = "control."
SHAPING_PATTERN = re.compile(r"control\.shaping\.(kinetic|potential\.linear|potential\.quadratic)\.(\w+)$")
SHAPING_PARTS = {"kinetic": ("kinetic shaping K", "1/kg", True), "potential.linear": ("potential shaping w", "N m", False),
                 "potential.quadratic": ("potential shaping W_q", "N m", True)}
GAIN_PREFIX = "control.gains."
_NO_CONTROL = ("the config has no 'control' key; add one (control: {{}} at least, or shaping, actuators and "
               "gains, see docs/configuration.md) to sweep its {what}")


@dataclass(frozen=True)
class ShapingParameter(Parameter):
    """Diagonal entry ``index`` of K or W_q, or entry ``index`` of w (``part``: the
    ``Shaping`` field kinetic, linear or quadratic; ``field`` is ``"control"``)."""

    part: str = "kinetic"
    index: int = 0

    def bounds_for(self, vehicle: Vehicle) -> tuple[float, float]:
        limit = shaping_limit(vehicle_units(vehicle), self.part)
        return -limit, limit

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        shaping = vehicle.control.shaping or Shaping()
        value = np.asarray(getattr(shaping, self.part), dtype=float)
        return float(value[..., self.index] if self.part == "linear" else value[..., self.index, self.index])

    def apply(self, fields: dict[str, object], values: Array) -> None:
        control: Control = fields["control"]
        shaping = control.shaping or Shaping()
        base = np.asarray(getattr(shaping, self.part), dtype=float)
        trailing = 1 if self.part == "linear" else 2
        shape = np.broadcast_shapes(base.shape[:-trailing], values.shape)
        swept = np.array(np.broadcast_to(base, shape + base.shape[-trailing:]))
        if self.part == "linear":
            swept[..., self.index] = values
        else:
            swept[..., self.index, self.index] = values
        fields["control"] = replace(control, shaping=replace(shaping, **{self.part: swept}))


def _shaping(name: str) -> Parameter | None:
    """``control.shaping.kinetic.N`` and ``control.shaping.potential.linear|quadratic.N``."""
    match = SHAPING_PATTERN.match(name)
    if match is None:
        return None
    part, n = match.groups()
    symbol, unit, matrix = SHAPING_PARTS[part]
    if n not in ("0", "1", "2"):
        why = (f"{n!r} is not an entry: N is 0, 1 or 2, the {'diagonal entry K_NN' if matrix else 'component'} "
               f"of {symbol.rsplit(' ', 1)[-1]} (from 0)")
        return Parameter(name, f"{symbol}", unit, "vehicle", "control", needs=lambda cfg, motion: why)
    index = int(n)

    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        return _NO_CONTROL.format(what="shaping") if cfg.vehicle.control is None else None
    label = f"{symbol}{index + 1}{index + 1 if matrix else ''}"
    return ShapingParameter(name, label, unit, "vehicle", "control", needs=needs,
                            part=part.rsplit(".", 1)[-1], index=index)


@dataclass(frozen=True)
class GainParameter(Parameter):
    """The gain of actuator ``actuator`` (a name) on ``signal`` (``field`` is ``"control"``);
    a gain the control does not have is added, starting from 0."""

    actuator: str = ""
    signal: str = ""

    def _index(self, control: Control) -> int:
        return [a.name for a in control.actuators].index(self.actuator)

    def bind(self, vehicle: Vehicle) -> Parameter:
        control = vehicle.control
        names = [] if control is None else [a.name for a in control.actuators]
        if self.actuator not in names:
            return self
        return replace(self, unit=gain_unit(control.actuators[names.index(self.actuator)], self.signal))

    def bounds_for(self, vehicle: Vehicle) -> tuple[float, float] | None:
        control = vehicle.control
        if control is None or self.actuator not in [a.name for a in control.actuators]:
            return None                              # ``needs`` refuses such a parameter
        limit = actuator_gain_limit(vehicle_units(vehicle), control.actuators[self._index(control)], self.signal)
        return -limit, limit

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        control = vehicle.control
        j = self._index(control)
        found = [g for g in control.gains if g.actuator == j and g.signal == self.signal]
        return float(found[0].value) if found else 0.0

    def apply(self, fields: dict[str, object], values: Array) -> None:
        control: Control = fields["control"]
        j = self._index(control)
        swept = Gain(j, self.signal, values)
        kept = tuple(swept if (g.actuator, g.signal) == (j, self.signal) else g for g in control.gains)
        if all((g.actuator, g.signal) != (j, self.signal) for g in control.gains):
            kept += (swept,)
        fields["control"] = replace(control, gains=kept)


def _gain(name: str) -> Parameter | None:
    """``control.gains.ACTUATOR.SIGNAL`` (an actuator's name may hold dots; a signal does not)."""
    if not name.startswith(GAIN_PREFIX):
        return None
    actuator, dot, signal = name[len(GAIN_PREFIX):].rpartition(".")
    if not dot or not actuator:
        why = f"{name!r} names no actuator and signal (a gain is control.gains.ACTUATOR.SIGNAL, e.g. control.gains.rudder.psi)"
        return Parameter(name, name, "", "vehicle", "control", needs=lambda cfg, motion: why)
    if not is_signal(signal):
        return Parameter(name, name, "", "vehicle", "control", needs=lambda cfg, motion: not_a_signal(signal))

    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        control = cfg.vehicle.control
        if control is None:
            return _NO_CONTROL.format(what="gains")
        names = [a.name for a in control.actuators]
        if not names:
            return ("the config's control key has no actuators; add control: actuators: [{name: ..., fin: FIN}] "
                    "(or torque: [a1, a2, a3]) to sweep their gains")
        if actuator not in names:
            return f"the config has no actuator named {actuator!r} (its actuators: {', '.join(names)})"
        if control.schedule is not None:
            return (f"the config schedules its gains over speed (control.schedule), so it has no fixed gain "
                    f"{actuator}.{signal}; sweep control.schedule.gains.{actuator}.{signal}.K instead, "
                    f"{schedule_speeds(control)}")
        return None
    return GainParameter(name, f"{actuator} gain on {signal}", unbound_gain_unit(signal), "vehicle", "control",
                         needs=needs, actuator=actuator, signal=signal)


def schedule_speeds(control: Control) -> str:
    """``K = 0..n-1 at U = U_0, ..., U_n-1 m/s``: the knots a schedule's gains may be swept at."""
    speeds = control.schedule.speed
    return f"K = 0..{len(speeds) - 1} at U = {', '.join(f'{u:g}' for u in speeds)} m/s"


def not_a_signal(signal: str) -> str:
    return f"{signal!r} is not a signal (a signal is {SIGNAL_LIST})"


def unbound_gain_unit(signal: str) -> str:
    """A gain's unit before the config names its actuator's (``GainParameter.bind`` picks one)."""
    below = signal_unit(signal)
    return f"(rad | N m)/{f'({below})' if ' ' in below or '/' in below else below}"


def _schedule_gain(name: str) -> Parameter | None:
    """``control.schedule.gains.ACTUATOR.SIGNAL.K`` (``sweep.schedule_parameters``, imported here
    when asked for: it builds on this module's ``GainParameter``)."""
    from vehstab.sweep.schedule_parameters import schedule_gain

    return schedule_gain(name)


def _actuator_missing(cfg: VehicleConfig, index: int, what: str) -> str | None:
    """Why actuator number ``index`` of ``cfg`` cannot carry ``what`` (no controller, no
    such actuator), or None."""
    control = cfg.vehicle.control
    if control is None:
        return _NO_CONTROL.format(what=what)
    if index >= len(control.actuators):
        return f"the config has {len(control.actuators)} actuator(s), numbered from 0; there is no actuator {index}"
    return None


SERVO_PATTERN = re.compile(r"control\.actuators\.(\d+)\.servo\.(\w+)$")
SERVO_FIELDS = {"bandwidth": ("servo bandwidth W", "rad/s"), "damping": ("servo damping ratio Z", "1")}
SERVO_BOUNDS = {"bandwidth": (0.0, 1e9), "damping": (0.0, 1e6)}      # > 0; far beyond any servo, short of overflow


@dataclass(frozen=True)
class ServoParameter(Parameter):
    """Field ``attribute`` (bandwidth, damping) of the servo of actuator number ``index``
    (``field`` is ``"control"``)."""

    index: int = 0
    attribute: str = "bandwidth"

    def label_for(self, vehicle: Vehicle) -> str:
        return f"{vehicle.control.actuators[self.index].name} {SERVO_FIELDS[self.attribute][0]}"

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        return float(getattr(vehicle.control.actuators[self.index].servo, self.attribute))

    def apply(self, fields: dict[str, object], values: Array) -> None:
        control: Control = fields["control"]
        actuators = list(control.actuators)
        act = actuators[self.index]
        actuators[self.index] = replace(act, servo=replace(act.servo, **{self.attribute: values}))
        fields["control"] = replace(control, actuators=tuple(actuators))


def _servo(name: str) -> Parameter | None:
    """``control.actuators.N.servo.bandwidth|damping`` (None for another prefix)."""
    match = SERVO_PATTERN.match(name)
    if not name.startswith("control.actuators.") or match is None or match.group(2) not in SERVO_FIELDS:
        return None
    index, attribute = int(match.group(1)), match.group(2)
    label, unit = SERVO_FIELDS[attribute]

    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        missing = _actuator_missing(cfg, index, "servos")
        if missing is not None:
            return missing
        act = cfg.vehicle.control.actuators[index]
        if act.servo is None:
            return (f"actuator {index} ({act.name}) has no servo; give it servo: {{bandwidth: W}} in the config to "
                    f"sweep its {attribute}")
        if attribute == "damping" and act.servo.damping is None:
            return (f"actuator {index} ({act.name}) has a first-order servo, which has no damping; give it servo: "
                    "{bandwidth: W, damping: Z} (second order) to sweep its damping")
        return None
    return ServoParameter(name, f"actuator {index} {label}", unit, "vehicle", "control", positive=True,
                          bounds=SERVO_BOUNDS[attribute], needs=needs, index=index, attribute=attribute)


DELAY_PATTERN = re.compile(r"control\.actuators\.(\d+)\.delay$")
DELAY_BOUNDS = (0.0, 1e3)     # s; >= 0, far beyond any actuator's


@dataclass(frozen=True)
class DelayParameter(Parameter):
    """The command delay T (s) of actuator number ``index`` (``field`` is ``"control"``)."""

    index: int = 0

    def label_for(self, vehicle: Vehicle) -> str:
        return f"{vehicle.control.actuators[self.index].name} command delay T"

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        return float(vehicle.control.actuators[self.index].delay)

    def apply(self, fields: dict[str, object], values: Array) -> None:
        control: Control = fields["control"]
        actuators = list(control.actuators)
        actuators[self.index] = replace(actuators[self.index], delay=values)
        fields["control"] = replace(control, actuators=tuple(actuators))


def _delay(name: str) -> Parameter | None:
    """``control.actuators.N.delay`` (None for another name)."""
    match = DELAY_PATTERN.match(name)
    if match is None:
        return None
    index = int(match.group(1))

    def needs(cfg: VehicleConfig, motion: object) -> str | None:
        return _actuator_missing(cfg, index, "delays")
    return DelayParameter(name, f"actuator {index} command delay T", "s", "vehicle", "control", nonnegative=True,
                          bounds=DELAY_BOUNDS, needs=needs, index=index)


PARAMETER_FAMILIES: tuple[Callable[[str], Parameter | None], ...] = (_derivative, _fin, _added_mass, _shaping, _gain,
                                                                     _schedule_gain, _servo, _delay)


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
