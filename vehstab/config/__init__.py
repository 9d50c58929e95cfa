"""Configuration files: YAML text -> validated, frozen ``VehicleConfig``.

* ``yaml_loader``: reading and composing YAML with positions, strict scalars, no duplicates;
* ``checker``: validation helpers that raise positioned ``ConfigError``s;
* ``motions``: the ``equilibria`` entries, one parser per motion family;
* ``added_mass``: the optional SNAME added-mass coefficients;
* ``hydro``: the optional hydrodynamic derivatives and fins;
* ``control``, ``control_checks``: the optional controller (shaping, actuators, gains), and
  the motions it cannot hold;
* this module: the vehicle keys, and the public ``load_config`` / ``parse_config``.

Every failure is a ``ConfigError`` with file, line, column, key path and a message of the
form ``what is wrong (got X); expected Y``.  Nothing here prints or exits, and no other
exception type escapes, whatever the input.
"""

from __future__ import annotations

import math
import os

import numpy as np
from dataclasses import dataclass
from typing import Any, Mapping

from vehstab.config.added_mass import parse_added_mass
from vehstab.config.checker import Checker, join_path
from vehstab.config.control import parse_control
from vehstab.config.control_checks import check_control_motions
from vehstab.config.hydro import parse_hydrodynamics
from vehstab.config.magnitudes import VehicleUnits
from vehstab.config.motions import MOTION_PARSERS, default_motions, parse_motion
from vehstab.config.yaml_loader import decode_text, parse_tree, read_source
from vehstab.errors import ConfigError, ModelError
from vehstab.physics import checks
from vehstab.physics.checks import DENSITY_RANGE, GRAVITY_RANGE, MASS_TOLERANCE, SEMIAXIS_RANGE
from vehstab.physics.equilibria import FAMILIES
from vehstab.physics.mass_properties import kinetic_energy_margin, mass_properties, positive_kinetic_energy
from vehstab.physics.vehicle import Vehicle

__all__ = ["VehicleConfig", "load_config", "parse_config", "default_motions", "MOTION_PARSERS",
           "MASS_TOLERANCE", "SEMIAXIS_RANGE", "DENSITY_RANGE", "GRAVITY_RANGE"]
TOP_KEYS = ("name", "fluid_density", "gravity", "semiaxes", "mass", "cg_offset",
            "inertia", "hydrodynamics", "added_mass", "control", "equilibria", "uncertainty")


@dataclass(frozen=True)
class VehicleConfig:
    """A validated configuration.

    Parameters
    ----------
    vehicle
        The vehicle, with Python floats and tuples (mass None: neutral; inertia None:
        uniform solid ellipsoid).
    motions
        The steady motions to analyse, in file order (or the default set).
    source
        File name, ``"<stdin>"`` or ``"<string>"``.
    notes
        Informational remarks for the user (defaults used, accepted mass difference).
    displaced_mass
        rho*(4/3)*pi*a1*a2*a3, in kg.
    """

    vehicle: Vehicle
    motions: tuple[object, ...]
    source: str
    notes: tuple[str, ...]
    displaced_mass: float
    uncertainty: tuple[tuple[str, str, int | None, int | None], ...] = ()

    def to_yaml(self) -> str:
        """The config as YAML that ``load_config`` reads back to an equal vehicle and motions
        (``Vehicle.to_yaml`` with every motion written out)."""
        return self.vehicle.to_yaml(self.motions)


def _build(tree: dict[str, Any], chk: Checker, source: str) -> VehicleConfig:
    """Validate the top-level mapping and assemble the config."""
    chk.check_keys(tree, "", TOP_KEYS)
    notes: list[str] = []
    name = tree.get("name")
    if "name" in tree and not isinstance(name, str):
        raise chk.fail("name", checks.NOT_STRING, checks.LABEL)
    rho = chk.number(tree.get("fluid_density", 1025.0), "fluid_density", checks.FLUID_DENSITY, positive=True,
                     bounds=DENSITY_RANGE, unit="kg/m^3")
    g = chk.number(tree.get("gravity", 9.81), "gravity", checks.GRAVITY, positive=True, bounds=GRAVITY_RANGE,
                   unit="m/s^2")
    semi = chk.triple(chk.require(tree, "", "semiaxes", "[a1, a2, a3] in m"), "semiaxes", checks.SEMIAXES,
                      checks.SEMIAXIS, SEMIAXIS_RANGE)
    displaced = float(checks.displaced_mass(semi, rho))
    mass: float | None = None
    if tree.get("mass", "neutral") != "neutral":
        if isinstance(tree["mass"], str):
            raise chk.fail("mass", "must be 'neutral' or a number", "neutral, or a mass in kg")
        mass = chk.number(tree["mass"], "mass", checks.MASS, positive=True)
        problem = checks.neutral_buoyancy_problem(mass, displaced)
        if problem is not None:
            raise chk.refuse(problem, show_got=False)
        rel = (mass - displaced) / displaced
        if mass != displaced:
            notes.append(f"mass {mass:g} kg differs from the displaced mass "
                         f"{displaced:.6g} kg by {rel * 100:+.3g} % ({mass - displaced:+.3g}"
                         f" kg); accepted as neutrally buoyant (within "
                         f"{MASS_TOLERANCE * 100:g} %)")
    cg = chk.number(tree.get("cg_offset", 0.0), "cg_offset", checks.CG_OFFSET)
    inertia: tuple[float, float, float] | None = None
    if tree.get("inertia", "uniform") != "uniform":
        if not isinstance(tree["inertia"], list):
            raise chk.fail("inertia", "must be 'uniform' or a list of 3 numbers",
                           "uniform, or [I1, I2, I3] in kg m^2")
        inertia = chk.triple(tree["inertia"], "inertia", checks.INERTIA, checks.MOMENT)
        problem = checks.triangle_problem(inertia)
        if problem is not None:
            raise chk.refuse(problem)
    units = VehicleUnits.of(semi, rho, g)                 # the coefficients' bounds (config.magnitudes)
    hydro = parse_hydrodynamics(chk, tree["hydrodynamics"], units=units) if "hydrodynamics" in tree else None
    added = None
    if "added_mass" in tree:
        added, added_notes = parse_added_mass(chk, tree["added_mass"], units)
        notes.extend(added_notes)
    control = parse_control(chk, tree["control"], hydro, units=units) if "control" in tree else None
    readers = () if control is None else control.attitude_readers
    motions = _parse_motions(tree, chk, cg, notes, readers)
    _note_held(control, motions, notes)
    try:
        vehicle = Vehicle(semiaxes=semi, fluid_density=rho, gravity=g, mass=mass, cg_offset=cg, inertia=inertia,
                          name=name, hydrodynamics=hydro, added_mass=added, control=control)
    except ModelError as exc:           # the checks above are the constructor's, so this is not expected
        raise chk.fail(exc.key_path or "", exc.what or str(exc), exc.expected or "a valid vehicle",
                       got=exc.got, show_got=False) from None
    _check_physical(vehicle, chk, notes)
    if added is not None:
        _check_motions(vehicle, motions, chk)
    if control is not None:
        check_control_motions(vehicle, motions, chk, defaults="equilibria" not in tree)
    uncertainty = _parse_uncertainty(tree["uncertainty"], chk) if "uncertainty" in tree else ()
    return VehicleConfig(vehicle, motions, source, tuple(notes), displaced, uncertainty)


def _parse_uncertainty(tree: Any, chk: Checker) -> tuple[tuple[str, str, int | None, int | None], ...]:
    """``uncertainty: {PARAM: SPEC}`` as (name, spec, line, column): the specs need the motion
    to be checked (``robust.spec``, which refuses them at these positions); here only their
    shape is."""
    expected = "a mapping PARAM: SPEC, e.g. {hydrodynamics.fins.0.area: ±25%} (SPEC: LOW:HIGH, ±P% or N(MEAN,SD))"
    if not isinstance(tree, dict) or not tree:
        raise chk.fail("uncertainty", "must be a non-empty mapping", expected)
    out = []
    for name, spec in tree.items():
        path = join_path("uncertainty", str(name))
        if not isinstance(spec, str):
            raise chk.fail(path, "must be a text spec (quote it)", "LOW:HIGH, ±P% or N(MEAN,SD), e.g. '0.8:1.2'")
        mark = getattr(chk.nodes.get(path), "start_mark", None)
        out.append((str(name), spec, mark.line + 1 if mark else None, mark.column + 1 if mark else None))
    return tuple(out)


def _parse_motions(tree: dict[str, Any], chk: Checker, cg: float, notes: list[str],
                   readers: tuple[str, ...]) -> tuple[object, ...]:
    """The ``equilibria`` entries (or the default set, noted); ``readers``: the controller's
    keys that read Gamma (a motion that turns Gamma is then refused at its spin)."""
    if "equilibria" not in tree:
        notes.append("no equilibria given: analysing the default set rest, surge, sway, "
                     "heave (axial motions along b1, b1, b2, b3 at 0, 1, 1, 1 m/s, no spin)")
        return default_motions(cg)
    items = tree["equilibria"]
    if not isinstance(items, list) or not items:
        raise chk.fail("equilibria", "must be a non-empty list of equilibria",
                       "a list of {name, family, ...} mappings, or omit "
                       "'equilibria' to analyse the default set")
    seen: dict[str, str] = {}
    return tuple(parse_motion(chk, item, f"equilibria[{i}]", cg, seen, readers) for i, item in enumerate(items))


def _note_held(control: Any, motions: tuple[object, ...], notes: list[str]) -> None:
    """Note each motion whose speed lies beyond the gain schedule's (its gains are held)."""
    if control is None or control.schedule is None:
        return
    schedule = control.schedule
    for motion in motions:
        held = schedule.held(float(getattr(motion, "speed", 0.0)))
        if held is not None:
            notes.append(f"{motion.name}: speed {abs(float(motion.speed)):g} m/s is outside the gain schedule's "
                         f"{schedule.speed[0]:g} to {schedule.speed[-1]:g} m/s: its gains are held at those of "
                         f"{held:g} m/s")


def _check_physical(vehicle: Vehicle, chk: Checker, notes: list[str]) -> None:
    """Refuse a CG offset the body's inertia cannot carry; note a CG outside the hull."""
    with np.errstate(all="ignore"):          # an overflow here just means "not positive"
        mp = mass_properties(vehicle)
        physical = bool(positive_kinetic_energy(mp))
    if not physical and vehicle.added_mass is not None:
        with np.errstate(all="ignore"):
            smallest = float(np.linalg.eigvalsh(mp.inertia_matrix)[0]) if np.all(np.isfinite(mp.inertia_matrix)) else math.nan
        raise chk.fail("added_mass", "makes the generalized inertia [[J, D], [D^T, M]] (body plus added mass) not "
                       "positive definite", "coefficients whose total inertia is positive definite (diagonal "
                       "ones such as X_udot are normally negative; a coupling must be smaller than the inertias "
                       "it couples)", got=f"smallest eigenvalue {smallest:.4g} in SI units, "
                       f"{float(kinetic_energy_margin(mp.inertia_matrix)):.4g} scaled by its diagonal")
    if not physical:
        with np.errstate(all="ignore"):
            limit = math.sqrt(min(mp.inertia_diag[0] * mp.mass_diag[1], mp.inertia_diag[1] * mp.mass_diag[0])) / float(mp.mass)
        raise chk.fail("cg_offset", "makes the kinetic energy indefinite: (m l)^2 must be below I1 m2 and "
                       "I2 m1 (the body inertia about the CB must include m l^2)",
                       f"|cg_offset| < {limit:.4g} m for this body, or a larger explicit inertia")
    a3 = float(np.asarray(vehicle.semiaxes)[2])
    if abs(float(vehicle.cg_offset)) > a3:
        notes.append(f"the CG ({float(vehicle.cg_offset):g} m from the CB) lies outside the hull (a3 = {a3:g} m)")




def _check_motions(vehicle: Vehicle, motions: tuple[object, ...], chk: Checker) -> None:
    """Refuse a requested motion that the added-mass couplings break (not an equilibrium)."""
    mp = mass_properties(vehicle)
    for i, motion in enumerate(motions):
        if motion.family == "state":                  # an explicit state: the residual says
            continue
        try:
            with np.errstate(all="ignore"):
                FAMILIES[motion.family].build(mp, motion)
        except ModelError as exc:
            what, _, expected = str(exc).partition("; expected ")
            raise chk.fail(f"equilibria[{i}]", what, expected or "an equilibrium of this vehicle",
                           show_got=False) from None


def parse_config(text: str | bytes | Mapping[str, Any], source: str | None = None) -> VehicleConfig:
    """Parse and validate a configuration: YAML text, or the same mapping as a dict.

    Parameters
    ----------
    text
        YAML text (UTF-8 bytes are accepted too), or a mapping with the config's keys
        (``{"semiaxes": [1.0, 0.5, 0.3], "equilibria": [...]}``; numpy numbers and arrays,
        and tuples, are accepted as values).
    source
        Name used in error messages and stored in the result (default ``"<string>"``, or
        ``"<dict>"`` for a mapping).

    Returns
    -------
    VehicleConfig

    Raises
    ------
    ConfigError
        For any invalid input, with the key path (and, for text, the line and column).
    """
    if isinstance(text, Mapping):
        return _parse_mapping(text, "<dict>" if source is None else source)
    source = "<string>" if source is None else source
    if isinstance(text, (bytes, bytearray)):
        text = decode_text(bytes(text), source)
    if not isinstance(text, str):
        raise ConfigError(f"configuration must be text or a mapping (got {type(text).__name__}); "
                          "expected a YAML string or a dict", source=source)
    if not text.strip():
        raise ConfigError("empty configuration (got no text); expected a YAML mapping "
                          "with at least 'semiaxes'", source=source)
    tree, loader = parse_tree(text, source)
    chk = Checker(loader, source)
    if not isinstance(tree, dict):
        raise chk.fail("", "the top level must be a mapping",
                       "keys such as 'semiaxes: [a1, a2, a3]'")
    return _build(tree, chk, source)


def _plain(value: Any, path: str, source: str) -> Any:
    """A mapping's values as YAML can write them: numpy numbers and arrays as Python ones,
    tuples as lists; anything else YAML has no form for is refused at its key."""
    if isinstance(value, Mapping):
        return {k if isinstance(k, str) else str(k): _plain(v, f"{path}.{k}" if path else str(k), source)
                for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), path, source)
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{path}[{i}]", source) for i, v in enumerate(value)]
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (str, bool, int, float)):
        return value
    raise ConfigError(f"a config holds no Python {type(value).__name__} (got {str(value)[:40]!r}); expected "
                      "numbers, text, lists and mappings", source=source, key_path=path or None)


def _parse_mapping(tree: Mapping[str, Any], source: str) -> VehicleConfig:
    """A mapping validated as its YAML would be: written out, read back with the same
    checks; the errors keep their key paths (a line of the written text means nothing to
    the caller, so it is dropped)."""
    import yaml

    text = yaml.safe_dump(_plain(tree, "", source), sort_keys=False, allow_unicode=True)
    try:
        return parse_config(text, source)
    except ConfigError as exc:
        raise ConfigError(exc.message, source=source, key_path=exc.key_path) from None


def load_config(path: str | os.PathLike[str]) -> VehicleConfig:
    """Read and validate a configuration file (``"-"`` reads standard input).

    Parameters
    ----------
    path
        File path, or ``"-"`` for stdin (reported as ``"<stdin>"``).

    Returns
    -------
    VehicleConfig

    Raises
    ------
    ConfigError
        If the file cannot be read or is invalid.
    """
    text, name = read_source(path)
    return parse_config(text, name)
