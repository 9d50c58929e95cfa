"""Sweep grids: ``--grid PARAM=START:STOP:NUM`` specs -> a Cartesian grid over one motion.

``sweep.parameters`` holds the registry of sweepable quantities (name -> unit, where it
lives in ``Vehicle``, its ``Hydrodynamics`` or the motion, what values are physical).  A ``SweepGrid`` is the config's
vehicle and one of its motions plus the swept axes; ``batch(start, stop)`` turns flat
C-order indices into a ``Vehicle`` and a motion (e.g. ``AxialMotion``) with array fields,
which is all the engine hands to ``classify``.  Every refusal is a ``ConfigError`` (exit 2).
"""

from __future__ import annotations

import difflib
import itertools
import math
import re
from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from vehstab.config import MASS_TOLERANCE, VehicleConfig
from vehstab.config.control_checks import control_problems
from vehstab.errors import ConfigError, non_ascii_note
from vehstab.physics.equilibria import AXIS_NAMES, PLANE_NAMES, AxialMotion
from vehstab.physics.vehicle import Vehicle
from vehstab.pipeline.scheduling import at_motion
from vehstab.sweep.parameters import PARAMETERS, Parameter, available_parameters, lookup_parameter, same_quantity

__all__ = ["PARAMETERS", "Parameter", "GridAxis", "SweepGrid", "apply_parameters", "available_parameters",
           "build_grid", "checked_axis", "grid_of", "lookup_parameter", "parse_axis", "select_motion", "sweepable"]

Array = NDArray[np.float64]
MAX_AXIS_POINTS = 100_000_000
GRID_SYNTAX = "PARAM=START:STOP:NUM (inclusive, like linspace) or PARAM=v1,v2,..."
Bad = Callable[[str], Exception]          # a message -> the error to raise (``--grid``'s, or the API's)


@dataclass(frozen=True)
class GridAxis:
    """One swept parameter and its values (SI units, distinct, in the order given);
    ``bound``: the parameter bound to the config's vehicle (``Parameter.bind``)."""

    name: str
    values: Array
    spec: str
    bound: Parameter | None = None

    @property
    def parameter(self) -> Parameter:
        if self.bound is not None:
            return self.bound
        found = lookup_parameter(self.name)
        assert found is not None, self.name        # parse_axis only builds known names
        return found


def _bad(spec: str, message: str) -> ConfigError:
    return ConfigError(f"--grid {spec!r}: {message}")


def finite_number(text: str, what: str, fail: Bad, syntax: str) -> float:
    """``text`` as a finite float; else ``fail(message)`` raised, the message naming ``what``
    and the value typed (and, for a text that is no number, the ``syntax`` expected)."""
    try:
        x = float(text)
    except ValueError:
        raise fail(f"{what} is not a number (got {text.strip()!r}); expected {syntax}") from None
    if not math.isfinite(x):
        raise fail(f"{what} must be finite (got {text.strip()!r})")
    return x


def _number(text: str, spec: str, what: str) -> float:
    return finite_number(text, what, lambda message: _bad(spec, message), GRID_SYNTAX)


def _exact(text: str) -> Fraction:
    """The number exactly as typed (``0.1`` is 1/10, not the double nearest it)."""
    try:
        return Fraction(text.strip())
    except ValueError:                       # a form float() reads and Fraction does not
        return Fraction(float(text))


EXACT_INTEGER = 2 ** 53                      # integers below this are exact doubles


def decimal_range(start: Fraction, stop: Fraction, num: int) -> Array:
    """``num`` values from ``start`` to ``stop`` inclusive, each the double nearest the exact
    value start + k (stop - start) / (num - 1) (docs/sweep.md, "Grid values").

    ``np.linspace`` rounds the step before scaling it, so ``0.1:0.5:5`` gives
    0.30000000000000004; here the k-th value is the ratio of two exact integers N_k / C,
    divided once (IEEE division is correctly rounded, and so is Python's int division),
    which is the double nearest 3/10: 0.3.
    """
    if num == 1:
        return np.array([float(start)])
    q = math.lcm(start.denominator, stop.denominator)
    a, b = start.numerator * (q // start.denominator), stop.numerator * (q // stop.denominator)
    offset, step, scale = a * (num - 1), b - a, q * (num - 1)      # value k = (offset + k step) / scale
    g = math.gcd(math.gcd(offset, step), scale)
    offset, step, scale = offset // g, step // g, scale // g
    if max(abs(offset), abs(offset + (num - 1) * step), scale) < EXACT_INTEGER:
        k = np.arange(num, dtype=np.int64)
        return (offset + k * step).astype(np.float64) / float(scale)
    return np.fromiter(((offset + k * step) / scale for k in range(num)), dtype=np.float64, count=num)


def _count(text: str, spec: str) -> int:
    try:
        n = int(text.strip())
    except ValueError:
        raise _bad(spec, f"NUM must be a whole number >= 1 (got {text.strip()!r})") from None
    if not 1 <= n <= MAX_AXIS_POINTS:
        raise _bad(spec, f"NUM must be between 1 and {MAX_AXIS_POINTS:,} (got {n})")
    return n


def angles_in_degrees(spec: str, rhs: str, bad: Bad | None = None) -> str:
    """The values of an angle parameter (bare: degrees, the angle rule of docs/configuration.md)
    with any written unit (``20deg``, ``20°``, ``0.35rad``) turned into degrees; a range's NUM
    is left alone.  A degree value keeps its digits, so that the range stays exact."""
    from vehstab.physics.angles import si_factor, split_number

    sep = ":" if ":" in rhs else ","
    fields = rhs.split(sep)
    for i, field in enumerate(fields[:2] if sep == ":" else fields):
        parts = split_number(field)
        if parts is None or not parts[1]:
            continue
        factor = si_factor(parts[1], "rad")
        if factor is None:
            raise (bad or (lambda m: _bad(spec, m)))(f"unknown unit {parts[1]!r} (got {field.strip()!r}); an angle is in degrees, or "
                             "written with its unit: 20deg, 20° or 0.35rad")
        fields[i] = parts[0] if factor != 1.0 else repr(math.degrees(float(parts[0])))
    return sep.join(fields)


def _values(spec: str, rhs: str, p: Parameter | None = None, bounds: tuple[float, float] | None = None) -> Array:
    """The values of ``START:STOP:NUM`` or ``v1,v2,...`` (a range's ends checked against
    ``bounds``, the vehicle's ``p.bounds_for``, before the values are spaced: a refusal
    names START or STOP, the numbers the user typed)."""
    if p is not None and p.unit == "degrees":
        rhs = angles_in_degrees(spec, rhs)
    if ":" in rhs:
        parts = rhs.split(":")
        if len(parts) != 3:
            raise _bad(spec, f"a range has exactly three fields START:STOP:NUM (got {len(parts)}); "
                             f"expected {GRID_SYNTAX}")
        start, stop = _number(parts[0], spec, "START"), _number(parts[1], spec, "STOP")
        num = _count(parts[2], spec)
        if num > 1 and start == stop:
            raise _bad(spec, f"START and STOP are both {start:g}, so the {num} values would "
                             "coincide; expected START != STOP, or NUM = 1")
        if p is not None and bounds:
            for what, x in (("START", start), ("STOP", stop)):
                wrong_sign = (p.positive and x <= 0) or (p.nonnegative and x < 0)   # said below, more plainly
                if not wrong_sign and not bounds[0] <= x <= bounds[1]:
                    raise _bad(spec, _out_of_bounds_text(p, f"{what} = {x:g}", bounds))
        if not math.isfinite(stop - start):
            raise _bad(spec, f"STOP - START overflows (got {start:g} to {stop:g}), so the values cannot be "
                             "spaced; expected a range of representable width")
        return decimal_range(_exact(parts[0]), _exact(parts[1]), num)
    items = rhs.split(",")
    if not rhs.strip() or any(not s.strip() for s in items):
        raise _bad(spec, f"empty value in the list; expected {GRID_SYNTAX}")
    values = np.array([_number(s, spec, "value") for s in items])
    if len(np.unique(values)) != len(values):
        raise _bad(spec, "values must be distinct (a repeated value would repeat grid points)")
    return values


def _unknown(name: str, spec: str, cfg: VehicleConfig, motion: object, bad: Bad | None = None) -> Exception:
    bad = bad or (lambda message: _bad(spec, message))
    valid = available_parameters(cfg, motion)
    known = lookup_parameter(name)
    if known is not None:
        return bad(f"cannot sweep {name!r}: {known.needs(cfg, motion)}; expected one of {compact_names(valid)}")
    close = difflib.get_close_matches(name, valid, n=1, cutoff=0.6)
    hint = non_ascii_note(name) + (f"did you mean {close[0]!r}? " if close else "")
    return bad(f"unknown parameter {name!r}; {hint}expected one of {compact_names(valid)}")


_INDEXED = re.compile(r"^(.*)\.(\d+)$")


def compact_names(names: list[str]) -> str:
    """``names`` joined by commas, each run of names that differ only in a last index 0, 1,
    ..., n written once as ``PREFIX.0..n`` (``semiaxes.0..2``; a schedule's
    ``control.schedule.gains.rudder.psi.0..3``): the list a refusal shows stays readable."""
    runs: dict[str, list[int]] = {}          # a plain name, or an indexed run's "PREFIX.", in order
    for name in names:
        m = _INDEXED.match(name)
        runs.setdefault(name if m is None else m.group(1) + ".", []).extend([] if m is None else [int(m.group(2))])
    text = []
    for key, index in runs.items():
        if not index:
            text.append(key)
        elif len(index) > 1 and index == list(range(len(index))):
            text.append(f"{key}0..{len(index) - 1}")
        else:
            text.extend(f"{key}{k}" for k in index)
    return ", ".join(text)


def sweepable(name: str, cfg: VehicleConfig, motion: object, spec: str = "", bad: Bad | None = None) -> Parameter:
    """The parameter ``name``, bound to the config's vehicle, if this config and motion let it
    be swept (else ``bad``'s error: unknown, with a suggestion, or why it is not available)."""
    p = lookup_parameter(name)
    if p is None or p.needs(cfg, motion) is not None:
        raise _unknown(name, spec, cfg, motion, bad)
    return p.bind(cfg.vehicle)


def parse_axis(spec: str, cfg: VehicleConfig, motion: object) -> GridAxis:
    """Parse one ``--grid`` value against the config and motion (which decide what may be swept)."""
    name, sep, rhs = spec.partition("=")
    name = name.strip()
    if not sep or not name:
        raise _bad(spec, f"expected {GRID_SYNTAX}, e.g. speed=0:2:21; valid PARAM names: "
                         f"{', '.join(available_parameters(cfg, motion))}")
    p = sweepable(name, cfg, motion, spec)
    bounds = p.bounds_for(cfg.vehicle)
    values = _values(spec, rhs, p, bounds)
    return checked_axis(name, values, spec, p, lambda message: _bad(spec, message), bounds)


def checked_axis(name: str, values: Array, spec: str, p: Parameter, bad: Bad,
                 bounds: tuple[float, float] | None) -> GridAxis:
    """An axis of ``values`` of parameter ``p``, refused (by ``bad``) where a value is not
    physical for it or lies outside ``bounds`` (``Parameter.bounds_for`` the vehicle;
    ``--grid`` and ``vehstab.sweep_grid`` say the same)."""
    if p.positive and np.any(values <= 0):
        raise bad(f"{name} must be > 0 (got {values.min():g} {p.unit})")
    if p.nonnegative and np.any(values < 0):
        raise bad(f"{name} must be >= 0 (got {values.min():g} {p.unit}); expected values >= 0 "
                  "(0 switches the term off)")
    if bounds and (values.min() < bounds[0] or values.max() > bounds[1]):
        k = int(np.flatnonzero((values < bounds[0]) | (values > bounds[1]))[0])
        raise bad(_out_of_bounds_text(p, f"value {k + 1} of the list = {values[k]:g}", bounds))
    return GridAxis(name, values, spec, p)


def _out_of_bounds_text(p: Parameter, got: str, bounds: tuple[float, float] | None = None) -> str:
    """``bounds``: the vehicle's (``Parameter.bounds_for``), by default the parameter's own."""
    return (f"{p.name} {p.bounds_phrase(bounds)}, where the model is meaningful (got {got}); expected values "
            "within those bounds")


def select_motion(cfg: VehicleConfig, name: str | None) -> object:
    """The equilibrium to sweep: the named one, or the config's only one."""
    names = ", ".join(repr(m.name) for m in cfg.motions)
    if name is None:
        if len(cfg.motions) == 1:
            return cfg.motions[0]
        raise ConfigError(f"{cfg.source} has {len(cfg.motions)} equilibria; choose one with "
                          f"--equilibrium NAME, one of {names}")
    for motion in cfg.motions:
        if motion.name == name:
            return motion
    raise ConfigError(f"--equilibrium: no equilibrium named {name!r} in {cfg.source}; "
                      f"expected one of {names}")


@dataclass(frozen=True)
class SweepGrid:
    """The config's vehicle and motion, with ``axes`` swept on a C-ordered Cartesian grid."""

    vehicle: Vehicle
    motion: object
    axes: tuple[GridAxis, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes)

    @property
    def size(self) -> int:
        return math.prod(self.shape)          # a Python int: int64 would wrap for 3 axes of 10^8

    def values_at(self, start: int, stop: int) -> dict[str, Array]:
        """Parameter values of flat C-order grid points ``start <= i < stop``."""
        index = np.unravel_index(np.arange(start, stop), self.shape)
        return {a.name: a.values[i] for a, i in zip(self.axes, index)}

    def batch(self, start: int, stop: int) -> tuple[Vehicle, object]:
        """Vehicle and motion whose array fields hold grid points ``start..stop-1``."""
        return apply_parameters(self.vehicle, self.motion, self.values_at(start, stop))

    def describe_motion(self) -> str:
        """The motion in words, with "swept" in place of the value of what the grid sweeps.

        A motion's name often carries a value (``cruise-1.0``), so where the grid sweeps one
        of the motion's own parameters the name is given as where the motion comes from,
        not as the motion: "along b1, U swept, ω = 0 rad/s, l = 0.02 m (from the config's
        cruise-1.0)".
        """
        m, swept = self.motion, set(self.names)
        params = {**m.parameters(), "cg_offset": self.vehicle.cg_offset}
        values = [f"{sym} swept" if key in swept else f"{sym} = {params[key]:g} {unit}" for key, sym, unit in
                  (("speed", "U", "m/s"), ("spin", "ω", "rad/s"), ("angle_deg", "θ", "°"),
                   ("cg_offset", "l", "m")) if key in params]
        where = {"axial": lambda: f"along {AXIS_NAMES[int(m.axis)]}",
                 "oblique": lambda: f"oblique in plane {PLANE_NAMES[int(m.plane)]}"}.get(m.family, lambda: m.family)
        text = ", ".join([where(), *values])
        if swept & set(m.parameters()):
            return f"{text} (from the config's {m.name})"
        return f"{m.name}: {text}"


def apply_parameters(vehicle: Vehicle, motion: object, values: dict[str, Array]) -> tuple[Vehicle, object]:
    """``vehicle`` and ``motion`` with the named parameters overridden by (array) values."""
    fields = {"vehicle": {k: getattr(vehicle, k) for k in ("semiaxes", "fluid_density", "gravity",
                                                            "mass", "cg_offset", "inertia", "hydrodynamics",
                                                            "added_mass", "control")},
              "motion": dict(motion.parameters())}
    for name, vals in values.items():
        p = lookup_parameter(name)
        p.apply(fields[p.target], np.asarray(vals, dtype=float))
    return replace(vehicle, **fields["vehicle"]), replace(motion, **fields["motion"])


def _extremes(grid_axes: dict[str, GridAxis], vehicle: Vehicle, name: str) -> tuple[float, float]:
    """Smallest and largest value parameter ``name`` takes on the grid."""
    if name in grid_axes:
        v = grid_axes[name].values
        return float(v.min()), float(v.max())
    x = PARAMETERS[name].value_in(vehicle, None)
    return x, x


def _check_combinations(cfg: VehicleConfig, motion: object, axes: dict[str, GridAxis]) -> None:
    """Refuse grids containing points that are not valid model inputs (before any work)."""
    v = cfg.vehicle
    spins = axes["spin"].values if "spin" in axes else np.array([getattr(motion, "spin", 0.0)])
    cgs = axes["cg_offset"].values if "cg_offset" in axes else np.array([v.cg_offset])
    if isinstance(motion, AxialMotion) and int(motion.axis) != 2 and np.any(spins != 0) and np.any(cgs != 0):
        raise ConfigError(
            f"the grid combines spin != 0 with cg_offset != 0 on horizontal axis "
            f"{AXIS_NAMES[int(motion.axis)]}: not a relative equilibrium (gravity's moment would turn "
            "the body); sweep spin only with cg_offset 0, or use an equilibrium along b3")
    if v.mass is not None:
        (m_lo, m_hi) = _extremes(axes, v, "mass")
        lo = [_extremes(axes, v, f"semiaxes.{k}")[0] for k in range(3)]
        hi = [_extremes(axes, v, f"semiaxes.{k}")[1] for k in range(3)]
        rho = _extremes(axes, v, "fluid_density")
        d_lo = rho[0] * 4.0 / 3.0 * math.pi * lo[0] * lo[1] * lo[2]
        d_hi = rho[1] * 4.0 / 3.0 * math.pi * hi[0] * hi[1] * hi[2]
        if m_hi > d_lo * (1 + MASS_TOLERANCE) or m_lo < d_hi * (1 - MASS_TOLERANCE):
            raise ConfigError(
                f"the grid leaves neutral buoyancy: mass {m_lo:.4g} to {m_hi:.4g} kg against displaced "
                f"mass {d_lo:.4g} to {d_hi:.4g} kg; expected every mass within {MASS_TOLERANCE * 100:g} % "
                "of every displaced mass on the grid (or mass: neutral in the config)")
    if v.inertia is not None:
        ext = [_extremes(axes, v, f"inertia.{k}") for k in range(3)]
        for i, j, k in ((0, 1, 2), (1, 2, 0), (0, 2, 1)):
            if ext[i][0] + ext[j][0] < ext[k][1] * (1 - 1e-9):
                raise ConfigError(
                    f"the grid violates the triangle inequality I{i + 1} + I{j + 1} >= I{k + 1} "
                    f"({ext[i][0]:g} + {ext[j][0]:g} < {ext[k][1]:g} kg m^2); expected principal "
                    "moments of a physical body at every grid point")


MAX_CHECKED_CORNERS = 256


def _check_control(cfg: VehicleConfig, motion: object, axes: dict[str, GridAxis]) -> None:
    """Refuse a grid at whose corners the controller cannot hold the motion (the shaping
    torque does not vanish, a heading gain where the heading turns, ...; config.control_checks).
    The corners are where a sweep reaches such points first: they are the extremes of every
    swept gain, shaping entry, speed and spin (at most MAX_CHECKED_CORNERS of them); a
    schedule's gains are those at the corner's speed."""
    if cfg.vehicle.control is None:
        return
    names = list(axes)
    ends = [sorted({float(axes[n].values.min()), float(axes[n].values.max())}) for n in names]
    for corner in itertools.islice(itertools.product(*ends), MAX_CHECKED_CORNERS):
        values = {n: np.asarray(x) for n, x in zip(names, corner)}
        with np.errstate(all="ignore"):
            vehicle, point = apply_parameters(cfg.vehicle, motion, values)
            problems = control_problems(at_motion(vehicle, point) if hasattr(point, "speed") else vehicle, point)
        if problems:
            p = problems[0]
            where = ", ".join(f"{n} = {x:g}" for n, x in zip(names, corner))
            raise ConfigError(f"the grid reaches points where the controller cannot hold {motion.name!r} ({where}): "
                              f"{p.path}: {p.what} (got {p.got}); expected {p.expected}, or a grid without such points")


def build_grid(cfg: VehicleConfig, specs: Sequence[str], equilibrium: str | None = None) -> SweepGrid:
    """Parse the ``--grid`` specs and check the whole grid against the config.

    Raises
    ------
    ConfigError
        Unknown or unavailable parameter, bad range or list, repeated axis, physically
        invalid values, or a combination that is not a valid model input.
    """
    motion = select_motion(cfg, equilibrium)
    if not specs:
        raise ConfigError(f"give at least one --grid {GRID_SYNTAX}; valid PARAM names: "
                          f"{', '.join(available_parameters(cfg, motion))}")
    axes = [parse_axis(spec, cfg, motion) for spec in specs]
    return grid_of(cfg, motion, axes, lambda axis, twin, why: _bad(
        axis.spec, f"{axis.name!r} is already swept by --grid {twin.spec!r}{why}; expected each parameter once "
                   "(merge the values into one --grid)"))


def grid_of(cfg: VehicleConfig, motion: object, axes: Sequence[GridAxis],
            repeated: Callable[[GridAxis, GridAxis, str], Exception]) -> SweepGrid:
    """The grid of ``axes`` over the config's vehicle and ``motion``, checked as a whole: no
    quantity twice (``repeated(axis, twin, why)`` says so), no combination that is not a
    valid model input, no point the controller cannot hold (``ConfigError``)."""
    chosen: dict[str, GridAxis] = {}
    for axis in axes:
        twin = next((a for a in chosen.values() if same_quantity(a.name, axis.name)), None)
        if twin is not None:
            raise repeated(axis, twin, "" if twin.name == axis.name else
                           " (the matrix is symmetric: one entry, two names)")
        chosen[axis.name] = axis
    _check_combinations(cfg, motion, chosen)
    _check_control(cfg, motion, chosen)
    return SweepGrid(cfg.vehicle, motion, tuple(chosen.values()))
