"""Uncertain parameters: ``PARAM=LOW:HIGH``, ``PARAM=±P%`` or ``PARAM=N(MEAN,SD)`` -> a checked box.

Every parameter ``sweep`` and ``boundary`` take (``sweep.parameters``) may be uncertain.
A spec gives its distribution:

* ``LOW:HIGH``: uniform between LOW and HIGH (SI units, LOW < HIGH);
* ``±P%`` (or ``+-P%``): uniform within P % of the config's (nominal) value, which must not be 0;
* ``N(MEAN,SD)``: normal, SD > 0, truncated to the model's valid interval of the
  parameter (``Parameter.bounds_for``, its sign, and for ``mass`` the neutral-buoyancy band)
  and to MEAN ± ``NORMAL_CUT`` SD, so that the box has finite ends to check and to search.

The ends of every distribution are checked as ``--grid`` checks a grid's values, and the
box's corners as a grid's (``sweep.grid.grid_of``: neutral buoyancy, the triangle
inequality, a controller that can hold the motion), before any sample is drawn.  Every
refusal is raised by the caller's ``bad`` (``--uncertain``'s message, or the config's
positioned one): exit 2.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from vehstab.config import MASS_TOLERANCE, VehicleConfig
from vehstab.errors import ConfigError
from vehstab.sweep.grid import Bad, GridAxis, finite_number, grid_of, sweepable
from vehstab.sweep.parameters import Parameter, available_parameters

Array = NDArray[np.float64]
SYNTAX = "PARAM=LOW:HIGH, PARAM=±P% (of the config's value) or PARAM=N(MEAN,SD)"
NORMAL_CUT = 4.0          # a normal is cut at MEAN ± 4 SD (probability 6.3e-5 beyond)
_NUMBER = r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*"
_PERCENT = re.compile(r"^\s*(?:±|\+-|\+/-)" + _NUMBER + r"%\s*$")
_NORMAL = re.compile(r"^\s*N\s*\(" + _NUMBER + "," + _NUMBER + r"\)\s*$")


@dataclass(frozen=True)
class Uncertain:
    """One uncertain parameter: its distribution on [low, high] (SI units).

    ``kind`` "uniform" (on [low, high]) or "normal" (``mean``, ``sd``, truncated to [low,
    high]); ``nominal``: the config's value; ``spec``: the text as given.
    """

    name: str
    parameter: Parameter
    kind: str
    low: float
    high: float
    nominal: float
    spec: str
    mean: float = math.nan
    sd: float = math.nan

    def from_unit(self, u: Array) -> Array:
        """Values whose distribution is this one, from u uniform on [0, 1) (the inverse CDF)."""
        if self.kind == "uniform":
            return self.low + u * (self.high - self.low)
        from scipy.stats import truncnorm

        a, b = (self.low - self.mean) / self.sd, (self.high - self.mean) / self.sd
        return np.clip(truncnorm.ppf(u, a, b, loc=self.mean, scale=self.sd), self.low, self.high)

    def describe(self) -> str:
        if self.kind == "uniform":
            return f"uniform {self.low:.6g} to {self.high:.6g} {self.parameter.unit}".rstrip()
        return (f"normal mean {self.mean:.6g}, SD {self.sd:.6g} {self.parameter.unit}, "
                f"cut to {self.low:.6g}..{self.high:.6g}")

    def to_dict(self) -> dict[str, object]:
        out: dict[str, object] = {"name": self.name, "spec": self.spec, "distribution": self.kind,
                                  "low": self.low, "high": self.high, "nominal": self.nominal,
                                  "unit": self.parameter.unit}
        if self.kind == "normal":
            out.update(mean=self.mean, sd=self.sd)
        return out


@dataclass(frozen=True)
class UncertaintyBox:
    """The uncertain parameters of one motion, in the order given; the others keep the
    config's values."""

    entries: tuple[Uncertain, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(e.name for e in self.entries)

    @property
    def dimension(self) -> int:
        return len(self.entries)

    @property
    def lower(self) -> Array:
        return np.array([e.low for e in self.entries])

    @property
    def upper(self) -> Array:
        return np.array([e.high for e in self.entries])

    @property
    def nominal(self) -> Array:
        return np.array([e.nominal for e in self.entries])

    def from_unit(self, u: Array) -> Array:
        """(n, d) samples of the joint distribution (independent parameters) from (n, d) uniforms."""
        return np.stack([e.from_unit(u[:, k]) for k, e in enumerate(self.entries)], axis=-1)

    def to_box(self, x: Array) -> Array:
        """Box coordinates in [0, 1]^d -> values (the local search's coordinates)."""
        return self.lower + x * (self.upper - self.lower)


def _number(text: str, what: str, bad: Bad) -> float:
    return finite_number(text, what, bad, SYNTAX)


def valid_interval(p: Parameter, cfg: VehicleConfig) -> tuple[float, float]:
    """Where the model is meaningful for ``p``: its bounds, its sign and, for the mass, the
    neutral-buoyancy band of the config's displaced mass."""
    lo, hi = p.bounds_for(cfg.vehicle) or (-math.inf, math.inf)
    if p.positive or p.nonnegative:
        lo = max(lo, 0.0)
    if p.name == "mass":
        d = cfg.displaced_mass
        lo, hi = max(lo, d * (1 - MASS_TOLERANCE)), min(hi, d * (1 + MASS_TOLERANCE))
    return lo, hi


def _check_ends(p: Parameter, low: float, high: float, bad: Bad, cfg: VehicleConfig) -> None:
    if p.positive and low <= 0:
        raise bad(f"{p.name} must be > 0 (got LOW = {low:g} {p.unit}); expected a range of positive values")
    if p.nonnegative and low < 0:
        raise bad(f"{p.name} must be >= 0 (got LOW = {low:g} {p.unit}); expected a range of values >= 0")
    bounds = p.bounds_for(cfg.vehicle)
    if bounds and (low < bounds[0] or high > bounds[1]):
        what, x = ("LOW", low) if low < bounds[0] else ("HIGH", high)
        raise bad(f"{p.name} {p.bounds_phrase(bounds)}, where the model is meaningful (got {what} = {x:g}); "
                  "expected a range within those bounds")


def parse_uncertain(name: str, text: str, cfg: VehicleConfig, motion: object, bad: Bad) -> Uncertain:
    """One uncertain parameter ``name`` with distribution ``text`` (module docstring)."""
    p = sweepable(name, cfg, motion, bad=bad)
    nominal = p.value_in(cfg.vehicle, motion)
    spec = f"{name}={text}"
    if (m := _PERCENT.match(text)) is not None:
        pct = _number(m.group(1), "P", bad)
        if pct <= 0:
            raise bad(f"P must be > 0 (got {pct:g} %); expected ±P% with P > 0")
        if nominal == 0:
            raise bad(f"±{pct:g}% is a share of the config's value of {name}, which is 0, so the range would be "
                      "empty; expected LOW:HIGH, or N(MEAN,SD)")
        half = abs(nominal) * pct / 100
        low, high = nominal - half, nominal + half
        _check_ends(p, low, high, bad, cfg)
        return Uncertain(name, p, "uniform", low, high, nominal, spec)
    if (m := _NORMAL.match(text)) is not None:
        mean, sd = _number(m.group(1), "MEAN", bad), _number(m.group(2), "SD", bad)
        if sd <= 0:
            raise bad(f"SD must be > 0 (got {sd:g}); expected N(MEAN,SD) with SD > 0")
        lo, hi = valid_interval(p, cfg)
        if not lo <= mean <= hi:
            raise bad(f"MEAN = {mean:g} lies outside {name}'s valid interval {lo:.6g} to {hi:.6g} {p.unit}; "
                      "expected a mean within it")
        low, high = max(lo, mean - NORMAL_CUT * sd), min(hi, mean + NORMAL_CUT * sd)
        if p.positive and low <= 0:
            low = float(np.finfo(float).tiny)                            # > 0: the parameter must be positive
        return Uncertain(name, p, "normal", low, high, nominal, spec, mean, sd)
    parts = text.split(":")
    if len(parts) != 2:
        raise bad(f"expected {SYNTAX} (got {text.strip()!r}), e.g. hydrodynamics.fins.0.area=±25%")
    low, high = _number(parts[0], "LOW", bad), _number(parts[1], "HIGH", bad)
    if not low < high:
        raise bad(f"LOW must be < HIGH (got {low:g}:{high:g}); expected LOW:HIGH with LOW < HIGH")
    _check_ends(p, low, high, bad, cfg)
    return Uncertain(name, p, "uniform", low, high, nominal, spec)


def parse_option(spec: str, cfg: VehicleConfig, motion: object) -> Uncertain:
    """One ``--uncertain PARAM=SPEC`` value."""
    name, sep, text = spec.partition("=")
    bad: Bad = lambda message: ConfigError(f"--uncertain {spec!r}: {message}")      # noqa: E731
    if not sep or not name.strip():
        raise bad(f"expected {SYNTAX}; valid PARAM names: {', '.join(available_parameters(cfg, motion))}")
    return parse_uncertain(name.strip(), text, cfg, motion, bad)


def config_entries(cfg: VehicleConfig, motion: object) -> list[Uncertain]:
    """The config's ``uncertainty:`` entries, each refused at its own line and column."""
    out = []
    for name, text, line, column in cfg.uncertainty:
        path = f"uncertainty.{name}"

        def bad(message: str, path: str = path, line: int | None = line, column: int | None = column) -> ConfigError:
            return ConfigError(f"{message}", source=cfg.source, line=line, column=column, key_path=path)
        out.append(parse_uncertain(name, text, cfg, motion, bad))
    return out


def build_box(cfg: VehicleConfig, motion: object, options: Sequence[str]) -> UncertaintyBox:
    """The box of the config's ``uncertainty:`` and the ``--uncertain`` options (an option
    replaces the config's entry of the same parameter), checked as a whole."""
    return box_of(cfg, motion, [parse_option(spec, cfg, motion) for spec in options])


def box_of(cfg: VehicleConfig, motion: object, given: Sequence[Uncertain], option: str = "--uncertain",
           syntax: str = f"--uncertain {SYNTAX} (repeatable)") -> UncertaintyBox:
    """The box of the config's ``uncertainty:`` entries and ``given`` (which replace the
    config's entries of the same parameters), its corners checked as a grid's.  ``option``
    and ``syntax`` name the caller's argument in a refusal (``ConfigError``, positioned
    where the config's entries are at fault): ``--uncertain`` for the command line,
    ``uncertain`` for ``vehstab.robustness``."""
    mine = {u.name for u in given}
    entries = [u for u in config_entries(cfg, motion) if u.name not in mine] + list(given)
    if not entries:
        raise ConfigError(f"nothing is uncertain: give {syntax}, or an uncertainty: key in "
                          f"{cfg.source}; valid PARAM names: {', '.join(available_parameters(cfg, motion))}")
    axes = [GridAxis(u.name, np.array([u.low, u.high]), u.spec, u.parameter) for u in entries]
    try:
        grid_of(cfg, motion, axes, lambda axis, twin, why: ConfigError(
            f"{option} {axis.spec!r}: {axis.name!r} is already uncertain ({twin.spec!r}){why}; expected each "
            "parameter once"))
    except ConfigError as exc:          # the corners of the box are a grid's: say box, not grid
        raise ConfigError(exc.message.replace("on the grid", "in the box").replace("the grid", "the uncertainty box")
                          .replace("a grid without", "a box without"), source=exc.source,
            line=exc.line, column=exc.column, key_path=exc.key_path) from None
    return UncertaintyBox(tuple(entries))
