"""The Python API's high-level functions: what the commands do, with numpy arguments.

Each function takes a ``config`` as a path, YAML text, a dict or a loaded
``VehicleConfig``, and runs the command line's own engine (no second copy):

* ``sweep_grid``: ``vehstab sweep`` as an ``xarray.Dataset``, one dimension per axis;
* ``find_thresholds``: ``vehstab boundary``'s thresholds with their closed forms;
* ``simulate``: ``vehstab simulate``'s run of one motion;
* ``linearize``: ``vehstab linearize``'s linear model of one motion;
* ``robustness``: ``vehstab robust``'s probabilities, worst case and sensitivities;
* ``example``: the path of a shipped example config (``example_names`` lists them).

A bad argument (an empty axis, lo >= hi, a layer the config lacks, an unknown equilibrium
or parameter) raises ``ModelError`` naming the argument; a bad config raises the config's
positioned ``ConfigError``.  Nothing prints and nothing warns.  xarray is imported only by
``sweep_grid`` (``pip install 'vehstab[grid]'``).
"""

from __future__ import annotations

import difflib
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Mapping, Sequence

import numpy as np

from vehstab.config import VehicleConfig, load_config, parse_config
from vehstab.config.yaml_loader import EXAMPLES
from vehstab.errors import ConfigError, ModelError, optional_import
from vehstab.physics.vehicle import Vehicle
from vehstab.pipeline import arguments
from vehstab.pipeline.boundary import Threshold
from vehstab.pipeline.linearize import LinearSystem, linear_system
from vehstab.robust.run import RobustResult
from vehstab.simulation import SimulationResult
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.layers import LAYERS, default_layer, present_layers
from vehstab.sweep import solve as solver
from vehstab.sweep.grid import GridAxis, checked_axis, grid_of, sweepable

if TYPE_CHECKING:
    from xarray import Dataset
else:
    # xarray is optional and imported by sweep_grid alone: type checkers see the class, and
    # typing.get_type_hints resolves this name without importing it.
    Dataset = Any

__all__ = ["Thresholds", "as_config", "example", "example_names", "find_thresholds", "linearize", "robustness",
           "simulate", "sweep_grid"]

MAX_GRID_POINTS = 100_000_000          # held in memory as a Dataset, as a netCDF sweep is
_API = solver.Options(solve="parameter", within="within", within_syntax="within=(lo, hi)", error=ModelError)


# --------------------------------------------------------------------------- configs

def as_config(config: Any) -> VehicleConfig:
    """A ``VehicleConfig`` from a path, YAML text, a dict or a ``VehicleConfig``.

    A string is a path when it has no line break and names a file or ends in ``.yaml`` or
    ``.yml``; otherwise it is YAML text.

    Raises
    ------
    ConfigError
        The file cannot be read, or the config is invalid (positioned).
    ModelError
        ``config`` is none of those.
    """
    if isinstance(config, VehicleConfig):
        return config
    if isinstance(config, Mapping):
        return parse_config(config)
    if isinstance(config, os.PathLike):
        return load_config(config)
    if isinstance(config, str):
        if "\n" not in config and (config == "-" or os.path.isfile(config)
                                   or config.lower().endswith((".yaml", ".yml"))):
            return load_config(config)
        return parse_config(config)
    raise ModelError(f"config: expected a path, YAML text, a dict or a VehicleConfig (got a "
                     f"{type(config).__name__})", key_path="config")


def _motion(cfg: VehicleConfig, equilibrium: Any) -> Any:
    """The config's motion named ``equilibrium`` (or its only one; a motion object as is)."""
    names = [m.name for m in cfg.motions]
    listed = ", ".join(repr(n) for n in names)
    if equilibrium is None:
        if len(cfg.motions) == 1:
            return cfg.motions[0]
        raise ModelError(f"equilibrium: {cfg.source} has {len(cfg.motions)} equilibria; expected equilibrium= one "
                         f"of {listed}", key_path="equilibrium")
    if not isinstance(equilibrium, str):
        if hasattr(equilibrium, "family") and hasattr(equilibrium, "parameters"):
            return equilibrium
        raise ModelError(f"equilibrium: expected the name of one of the config's equilibria or a motion (got a "
                         f"{type(equilibrium).__name__})", key_path="equilibrium")
    if equilibrium in names:
        return cfg.motions[names.index(equilibrium)]
    close = difflib.get_close_matches(equilibrium, names, n=1, cutoff=0.6)
    hint = f"did you mean {close[0]!r}? " if close else ""
    raise ModelError(f"equilibrium: no equilibrium named {equilibrium!r} in {cfg.source}; {hint}expected one of "
                     f"{listed}", key_path="equilibrium")


def _layer(cfg: VehicleConfig, layer: str | None) -> Any:
    """The verdict layer asked for (or the config's default: the most complete model)."""
    if layer is None:
        return default_layer(cfg.vehicle)
    present = [lay.name for lay in present_layers(cfg.vehicle)]
    if layer not in LAYERS:
        raise ModelError(f"layer: unknown layer {layer!r}; expected one of {', '.join(present)}", key_path="layer")
    chosen = LAYERS[layer]
    if not chosen.present(cfg.vehicle):
        raise ModelError(f"layer: {cfg.source} has no '{chosen.needs}' key, so there is no {layer} verdict; expected "
                         f"one of {', '.join(present)}, or a config with {chosen.needs}", key_path="layer")
    return chosen


def _model_error(exc: ConfigError) -> ModelError:
    """A refusal of the sweep's grid checks (a ``ConfigError`` without a position) as the
    API's ``ModelError``, with the same words."""
    return ModelError(exc.message, key_path=exc.key_path)


# --------------------------------------------------------------------------- sweep_grid

def _axis(name: str, values: Any, cfg: VehicleConfig, motion: Any) -> GridAxis:
    def bad(message: str) -> ModelError:
        return ModelError(f"{name}: {message}", key_path=name)

    p = sweepable(name, cfg, motion, bad=bad)
    array = arguments.number_list(values, name, f"a 1-D sequence of numbers in {p.unit}")
    if array.size == 0:
        raise bad("an axis needs at least one value (got an empty sequence)")
    if not np.all(np.isfinite(array)):
        raise bad(f"values must be finite (got {array[~np.isfinite(array)][0]:g})")
    if len(np.unique(array)) != len(array):
        raise bad("values must be distinct (a repeated value would repeat grid points)")
    return checked_axis(name, array, _spec(name, array), p, bad, p.bounds_for(cfg.vehicle))


def _spec(name: str, values: np.ndarray) -> str:
    """The ``--grid`` text of an axis (``START:STOP:NUM`` where the values are that linspace,
    else the list), recorded in the Dataset's ``grid`` attribute: the command that repeats it."""
    n = len(values)
    if n > 2 and np.array_equal(values, np.linspace(values[0], values[-1], n)):
        return f"{name}={float(values[0])!r}:{float(values[-1])!r}:{n}"
    return f"{name}=" + ",".join(repr(float(x)) for x in values)


def sweep_grid(config: str | os.PathLike[str] | Mapping[str, Any] | VehicleConfig, equilibrium: str | object | None = None,
               layer: str | None = None, **axes: Sequence[float] | np.ndarray) -> Dataset:
    """Classify one motion of a config over a Cartesian grid: ``vehstab sweep`` as an
    ``xarray.Dataset``.

    Parameters
    ----------
    config
        A path, YAML text, a dict or a ``VehicleConfig``.
    equilibrium
        The name of the config's motion to sweep (needed when it has several), or a motion.
    layer
        Keep only this layer's variables (``ideal``, ``dissipative``, ``closed_loop``); None
        keeps every layer the config has, as ``vehstab sweep`` writes them.
    **axes
        One keyword per axis, in order: ``speed=np.linspace(0, 2, 41)``,
        ``cg_offset=[0.01, 0.02]``; a dotted name through a dict,
        ``**{"hydrodynamics.fins.0.area": np.linspace(0, 0.03, 31)}``.  The names and the
        values they accept are ``vehstab sweep --grid``'s (docs/configuration.md).

    Returns
    -------
    xarray.Dataset
        One dimension per axis, in the order given, with the axis values as coordinates
        (units in ``attrs``), named by the axis with ``_`` for ``.`` (``control_gains_rudder_psi``,
        the name given in the coordinate's ``parameter`` attribute); the variables of ``vehstab sweep``'s netCDF file with the same
        values (``verdict`` codes of ``Verdict.code`` with CF flag attributes,
        ``growth_rate``, ``margin``, ``theorem``, ``theorem_verdict``, then
        ``dissipative_*`` and ``closed_loop_*`` where the config has those layers), and
        ``error_code`` (why a point has no verdict, with flag attributes).  The config and
        tolerances are in ``attrs``.  ``to_dataframe()`` shows the flagged variables as
        words (a ``pandas.Categorical``; -1 is missing), as ``BatchAnalysis.to_dataframe``
        and the CSV rows do; the Dataset keeps the codes.

    Raises
    ------
    ModelError
        No axis, an empty axis, a repeated one, a value a parameter does not take, an
        unknown parameter or equilibrium, a layer the config lacks, or a grid the model
        refuses (e.g. leaving neutral buoyancy).
    ConfigError
        The config itself is invalid.
    MissingDependencyError
        xarray is not installed (``pip install 'vehstab[grid]'``).
    """
    from vehstab.output.netcdf import dimension_names, sweep_dataset, words_dataset
    from vehstab.stability.verdicts import flag_attrs
    from vehstab.stability.results import ERROR_LABELS
    from vehstab.sweep.engine import EmbeddedEngine, GriddedResult, chunk_bounds

    xr = optional_import("xarray", "sweep_grid")
    cfg = as_config(config)
    motion = _motion(cfg, equilibrium)
    chosen = None if layer is None else _layer(cfg, layer)
    if not axes:
        from vehstab.sweep.parameters import available_parameters

        raise ModelError(f"axes: give at least one axis, e.g. speed=np.linspace(0, 2, 21); the names this config "
                         f"and motion allow: {', '.join(available_parameters(cfg, motion))}", key_path="axes")
    built = [_axis(name, values, cfg, motion) for name, values in axes.items()]
    try:
        grid = grid_of(cfg, motion, built, lambda axis, twin, why: ModelError(
            f"{axis.name}: {axis.name!r} is already swept by {twin.name!r}{why}; expected each parameter once",
            key_path=axis.name))
    except ConfigError as exc:
        raise _model_error(exc) from None
    if grid.size > MAX_GRID_POINTS:
        raise ModelError(f"axes: the grid has {grid.size:,} points, more than the {MAX_GRID_POINTS:,} a Dataset in "
                         "memory holds (about 26 bytes a point); expected a coarser grid, or vehstab sweep with "
                         "--format csv for rows on disk", key_path="axes")
    tol = Tolerances()
    gridded = GriddedResult(grid)
    with EmbeddedEngine() as engine:
        for chunk in engine.run(grid, tol, chunk_bounds(grid.size)):
            gridded.add(chunk)
    ds = sweep_dataset(gridded, tol, cfg.source, xr=xr)
    labels = ["none"] + [label.replace(" ", "_").replace(":", "") for label in ERROR_LABELS]
    ds["error_code"] = (dimension_names(grid), gridded.error_code.reshape(grid.shape),
                        flag_attrs("error_code", list(range(-1, len(ERROR_LABELS))), labels))
    if chosen is not None:
        keep = {column.name for column in chosen.columns(cfg.vehicle)} | {"error_code"}
        ds = ds[[name for name in ds.data_vars if name in keep]]
    ds.attrs["layer"] = (chosen or default_layer(cfg.vehicle)).name
    return words_dataset(ds, xr)


# --------------------------------------------------------------------------- find_thresholds

class Thresholds(list):
    """The thresholds of one parameter (a list of ``Threshold``, in increasing value), with
    what ``vehstab boundary`` prints around them: ``parameter``, ``unit``, ``within``,
    ``layer``, ``equilibrium`` and ``notes``."""

    def __init__(self, items: Iterable[Threshold], *, parameter: str, unit: str, within: tuple[float, float],
                 layer: str, equilibrium: str, notes: Sequence[str]) -> None:
        super().__init__(items)
        self.parameter, self.unit, self.within = parameter, unit, within
        self.layer, self.equilibrium, self.notes = layer, equilibrium, list(notes)

    def __repr__(self) -> str:
        found = ", ".join(f"{t.value:.6g} ({t.below.value if t.below else t.below_error} -> "
                          f"{t.above.value if t.above else t.above_error})" for t in self)
        return (f"Thresholds({self.parameter} in [{self.within[0]:g}, {self.within[1]:g}] {self.unit}, "
                f"{self.layer}: {found or 'none'})")

    def to_dicts(self) -> list[dict[str, Any]]:
        """Each threshold as ``vehstab boundary --format json`` writes it."""
        return [t.to_dict() for t in self]


def find_thresholds(config: Any, parameter: str, within: Any = None, equilibrium: Any = None,
                    layer: str | None = None, *, samples: int = 201, rtol: float = 1e-9) -> Thresholds:
    """Every value of ``parameter`` where the verdict of one motion changes, with its closed
    form: ``vehstab boundary --solve``.

    Parameters
    ----------
    config
        A path, YAML text, a dict or a ``VehicleConfig``.
    parameter
        A parameter name as ``vehstab boundary --solve`` takes it: ``speed``, ``spin``,
        ``cg_offset``, ``hydrodynamics.fins.0.area``, ``control.gains.rudder.psi``, ...
    within
        The search interval ``(lo, hi)``, lo < hi, in the parameter's SI unit; None for the
        command's default (``Thresholds.within`` says which).
    equilibrium
        The config's motion (its name, needed when it has several), or a motion object.
    layer
        Whose verdict changes: ``ideal``, ``dissipative`` or ``closed_loop``; None for the
        config's most complete layer, as the command's default.
    samples, rtol
        Bracketing samples (changes closer together than the sample step can be missed)
        and the relative tolerance of each threshold, as ``--samples`` and ``--rtol``.

    Returns
    -------
    Thresholds
        A list of ``Threshold`` (``value``, ``below`` and ``above`` as ``Verdict``, the
        ``closed_form`` value and its ``theorem`` and ``condition``, the ``difference``,
        the ``method``, and for the ideal layer the ``mechanism``), with the interval, the
        layer and the notes the command prints.

    Raises
    ------
    ModelError
        An unknown or unavailable parameter, a bad interval (lo >= hi, outside where the
        model is meaningful, or where the vehicle is not a valid input), no default interval
        (a coefficient the config leaves at 0), an unknown equilibrium or layer, or bad
        samples or rtol.
    ConfigError
        The config itself is invalid.
    """
    from vehstab.output.boundary_out import boundary_document

    samples = arguments.whole_number(samples, "samples", 3, 100_000)
    rtol = arguments.real(rtol, "rtol", "a relative tolerance, a number in (0, 0.01)", 0.0, 1e-2)
    if not isinstance(parameter, str):
        raise ModelError(f"parameter: expected a parameter name such as 'speed' (got {parameter!r:.60})",
                         key_path="parameter")
    interval = arguments.interval(within, "within", "the parameter's SI unit")
    cfg = as_config(config)
    motion = _motion(cfg, equilibrium)
    chosen = _layer(cfg, layer)
    param = solver.solved_parameter(cfg, motion, parameter, _API)
    lo, hi = solver.search_interval(cfg, motion, param, interval, _API, shown=within)
    (rows,) = solver.solve(cfg, motion, chosen.name, param, lo, hi, None, samples, rtol, _API)
    doc = boundary_document(cfg, motion, param, lo, hi, None, [rows], rtol, samples, layer=chosen.name)
    note = solver.coarse_step_note(parameter, param, param.value_in(cfg.vehicle, motion), lo, hi, samples,
                                   cfg.vehicle.semiaxes)
    notes = [*doc["notes"], *([note.replace("--within", "within").replace("--samples", "samples")] if note else [])]
    return Thresholds(rows, parameter=param.name, unit=param.unit, within=(lo, hi), layer=chosen.name,
                      equilibrium=motion.name, notes=notes)


# --------------------------------------------------------------------------- simulate, linearize

def _vehicle_and_motion(target: Any, motion: Any) -> tuple[Vehicle, Any, VehicleConfig | None]:
    if isinstance(target, Vehicle):
        if isinstance(motion, str) or motion is None:
            raise ModelError("motion: with a Vehicle, give the motion itself (e.g. AxialMotion('cruise', 'b1', "
                             "speed=1.0)); a name needs a config", key_path="motion")
        return target, motion, None
    cfg = as_config(target)
    return cfg.vehicle, _motion(cfg, motion), cfg


# The simulation's refusals (``ConfigError`` at these keys, the CLI's options) by this API's argument names.
_SIMULATE_KEYS = {"perturbation": "perturbation", "duration": "duration", "step": "steps"}


def _steps_in_si(steps: Any) -> Any:
    """``simulate``'s steps with an angle (or rate) written with its unit (``"10deg"``,
    ``"5deg/s"``) in SI; every other value as given, for ``number_map`` to check."""
    from vehstab.physics.angles import angle_text
    from vehstab.physics.control import SIGNAL_UNITS

    if not isinstance(steps, Mapping):
        return steps
    out = dict(steps)
    for key, value in steps.items():
        si = SIGNAL_UNITS.get(key) if isinstance(key, str) else None
        if isinstance(value, str) and si in ("rad", "rad/s"):
            converted = angle_text(value, si)
            if converted is None:
                raise ModelError(f"steps.{key}: not {'a rate' if si == 'rad/s' else 'an angle'} with its unit (got "
                                 f"{value!r}); expected a number in {si}, or e.g. "
                                 f"{'5deg/s' if si == 'rad/s' else '10deg'!r}", key_path=f"steps.{key}")
            out[key] = converted
    return out


def simulate(config_or_vehicle: Any, motion_or_name: Any = None, perturbation: float | None = None,
             duration: float | None = None, seed: int = 0, on_level_set: bool = True,
             steps: Any = None) -> SimulationResult:
    """Integrate the nonlinear equations from a perturbed steady motion and weigh the run
    against its verdict: ``vehstab simulate`` for one motion.

    Parameters
    ----------
    config_or_vehicle
        A path, YAML text, a dict or a ``VehicleConfig``; or a ``Vehicle``.
    motion_or_name
        The config's motion by name (or None for its only one), or a motion object (needed
        with a ``Vehicle``).
    perturbation
        Relative size of the initial perturbation in scaled coordinates, in (0, 0.1]; None
        for the default (1e-7 if unstable, else 1e-3).
    duration
        Length of the run in s; None picks it from the spectrum.
    seed
        Seed of the random perturbation direction (a whole number >= 0).
    on_level_set
        Project the perturbed start back onto the Casimir level set.
    steps
        Set-point steps at t = 0 of a vehicle with a controller, ``{signal: step}`` in the
        signal's SI unit (``{"psi": np.radians(10)}``, ``{"z": 2.0}``), or an angle or rate as a
        text with its unit (``{"psi": "10deg"}``, ``{"r": "5deg/s"}``), as ``--step``; the run
        then starts on the motion (no perturbation unless one is given) and reports the
        response (``result.closed_loop``: final error, overshoot, 2 % settling time).

    Returns
    -------
    SimulationResult
        The trajectory, the fitted growth rate or amplification, the drifts and whether the
        run is ``consistent`` with the verdict; ``to_dict()`` is the command's JSON run.

    Raises
    ------
    ModelError
        A bad perturbation, duration or seed (naming it), an unknown motion, a batched
        vehicle or motion, or a motion that is not a relative equilibrium.
    ConfigError
        The config itself is invalid.
    NumericalError
        The integration failed.
    """
    from vehstab.simulation import simulate as run

    vehicle, motion, _ = _vehicle_and_motion(config_or_vehicle, motion_or_name)
    perturbation, duration = (None if value is None else arguments.real(value, name, "a number, or None for the "
                                                                            "default")
                              for name, value in (("perturbation", perturbation), ("duration", duration)))
    seed = arguments.whole_number(seed, "seed", 0)
    on_level_set = arguments.flag(on_level_set, "on_level_set")
    stepped = arguments.number_map(_steps_in_si(steps), "steps", "{signal: step in the signal's SI unit, or an "
                                   "angle with its unit}, e.g. {'psi': '10deg'}, {'psi': np.radians(10)} or {'z': 2.0}")
    try:
        return run(vehicle, motion, perturbation, duration, seed, on_level_set, stepped)
    except ConfigError as exc:
        if exc.source is None and exc.key_path in _SIMULATE_KEYS:
            name = _SIMULATE_KEYS[exc.key_path]
            raise ModelError(f"{name}: {exc.message}", key_path=name) from None
        raise


def linearize(config_or_vehicle: Any, motion_or_name: Any = None, closed_loop: bool = True,
              pade: int | None = None) -> LinearSystem:
    """The linear model x_dot = A x + B u, y = C x + D u of one steady motion in the
    coordinates control engineers use: ``vehstab linearize`` (docs/linearize.md).

    Parameters
    ----------
    config_or_vehicle
        A path, YAML text, a dict or a ``VehicleConfig``; or a ``Vehicle``.
    motion_or_name
        The config's motion by name (or None for its only one), or a motion object.
    closed_loop
        The closed loop A - B G C (default), or the loops broken at the actuators.
    pade
        N: each delayed actuator's delay as its [N/N] Pade approximant, N states
        ``pade_NAME_k`` appended (1 <= N <= 12); None (default): the delay-free model.

    Returns
    -------
    LinearSystem
        ``a``, ``b``, ``c``, ``d`` (numpy arrays), the names of the ``states``, ``inputs``
        and ``outputs`` with their ``units``, ``eigenvalues``, ``to_dict()`` and
        ``to_statespace()`` (python-control, optional).

    Raises
    ------
    ModelError
        An unknown motion, a batched vehicle or motion, or a motion with no verdict.
    ConfigError
        The config itself is invalid.
    """
    vehicle, motion, _ = _vehicle_and_motion(config_or_vehicle, motion_or_name)
    if pade is not None and (isinstance(pade, bool) or not isinstance(pade, (int, np.integer)) or not 1 <= pade <= 12):
        raise ModelError(f"pade: must be an int from 1 to 12, the Pade order of each delay (got {pade!r})")
    return linear_system(vehicle, motion, closed_loop=arguments.flag(closed_loop, "closed_loop"),
                         pade=None if pade is None else int(pade))


# --------------------------------------------------------------------------- robustness

def _uncertain_spec(name: Any, value: Any) -> str:
    """``uncertain``'s value for ``name`` as ``--uncertain``'s text: a spec string as is
    (``"±25%"``, ``"N(0.8,0.1)"``, ``"0.01:0.02"``), a (low, high) pair as ``LOW:HIGH``."""
    from vehstab.robust.spec import SYNTAX

    if not isinstance(name, str):
        raise ModelError(f"uncertain: the keys are parameter names such as 'speed' (got {name!r:.60})",
                         key_path="uncertain")
    if isinstance(value, str):
        return value
    pair = arguments.number_list(value, f"uncertain[{name!r}]", "a spec such as '±25%', 'N(MEAN,SD)' or "
                                 "'LOW:HIGH', or a (low, high) pair in the parameter's SI unit")
    if pair.size != 2:
        raise ModelError(f"uncertain[{name!r}]: a (low, high) pair has 2 numbers (got {pair.size}); expected "
                         f"{SYNTAX.replace('PARAM=', '')}, or (low, high)", key_path=f"uncertain.{name}")
    return f"{float(pair[0])!r}:{float(pair[1])!r}"


def robustness(config: Any, uncertain: Mapping[str, Any] | None = None, equilibrium: Any = None,
               layer: str | None = None, *, samples: int = 4096, seed: int = 0) -> RobustResult:
    """How likely one motion is stable when parameters are uncertain, the worst case in the
    box and which parameter matters most: ``vehstab robust`` (docs/robust.md).

    Parameters
    ----------
    config
        A path, YAML text, a dict or a ``VehicleConfig``.
    uncertain
        ``{PARAM: SPEC}``, ``--uncertain PARAM=SPEC`` as a mapping: SPEC ``"±25%"`` (uniform
        within 25 % of the config's value), ``"N(0.8,0.1)"`` (normal, truncated to the valid
        range and to 4 SD), ``"0.01:0.02"`` or a ``(low, high)`` pair (uniform, SI units).
        Added to the config's ``uncertainty:`` key, replacing its entries by name; None: the
        config's alone.
    equilibrium
        The config's motion (its name, needed when it has several), or a motion object.
    layer
        Whose verdict is sampled: ``ideal``, ``dissipative`` or ``closed_loop``; None for the
        config's most complete layer, as the command's default.
    samples, seed
        Scrambled Sobol samples (rounded up to a power of 2; ``result.count`` says how many,
        ``result.requested`` what was asked) and the seed of the scrambling, as ``--samples``
        and ``--seed``: the same seed, the same samples and the same answer on every machine.

    Returns
    -------
    RobustResult
        ``to_dict()`` is the command's JSON document (docs/json.md): each verdict's
        probability with its 95 % Clopper-Pearson interval (``tally()``), the worst sample
        and the worst case found by the local search from the worst samples (``worst``,
        re-analysed with ``analyze``'s path), the sensitivities of the growth rate (1/s per
        unit of each parameter), the tornado, per loop the smallest margins, and
        ``sentence()``, the outcome in words.  Evidence, not a proof, when it finds no
        instability.

    Raises
    ------
    ModelError
        A bad spec (naming ``uncertain[PARAM]``), an unknown or unavailable parameter,
        nothing uncertain, a box the model refuses (e.g. leaving neutral buoyancy), an
        unknown equilibrium or layer, or bad samples or seed.
    ConfigError
        The config itself, or its ``uncertainty:`` key, is invalid (positioned).
    """
    from vehstab.robust import robust_analysis, sample_count
    from vehstab.robust.sampling import MAX_SAMPLES
    from vehstab.robust.spec import SYNTAX, box_of, parse_uncertain

    samples = arguments.whole_number(samples, "samples", 2, MAX_SAMPLES)
    seed = arguments.whole_number(seed, "seed", 0)
    if uncertain is not None and not isinstance(uncertain, Mapping):
        raise ModelError(f"uncertain: expected a mapping {{PARAM: SPEC}}, e.g. {{'hydrodynamics.fins.0.area': "
                         f"'±25%'}} (got a {type(uncertain).__name__})", key_path="uncertain")
    cfg = as_config(config)
    motion = _motion(cfg, equilibrium)
    chosen = _layer(cfg, layer)
    given = []
    for name, value in (uncertain or {}).items():
        text = _uncertain_spec(name, value)
        given.append(parse_uncertain(name, text, cfg, motion, lambda message, name=name: ModelError(
            f"uncertain[{name!r}]: {message}", key_path=f"uncertain.{name}")))
    try:
        box = box_of(cfg, motion, given, option="uncertain",
                     syntax=f"uncertain={{PARAM: SPEC}} ({SYNTAX.replace('PARAM=', '')})")
    except ConfigError as exc:
        if exc.source is not None:
            raise
        message = exc.message if exc.message.startswith("uncertain") else f"uncertain: {exc.message}"
        raise ModelError(message, key_path="uncertain") from None
    return robust_analysis(cfg.vehicle, motion, box, chosen, sample_count(samples), seed, requested=samples)


# --------------------------------------------------------------------------- examples

def example_names() -> list[str]:
    """The names of the example configs that ship with the package (``example(name)``)."""
    return sorted(p.stem for p in EXAMPLES.glob("*.yaml"))


def example(name: str) -> Path:
    """The absolute path of a shipped example config, e.g. ``example("remus100")``, which
    ``load_config`` reads from any working directory.

    Parameters
    ----------
    name
        The config's name without ``.yaml`` (``example_names()`` lists them; the README's
        table says what each shows).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ModelError
        No example has that name (with the closest one).
    """
    names = example_names()
    stem = name[:-5] if isinstance(name, str) and name.endswith(".yaml") else name
    if stem not in names:
        close = difflib.get_close_matches(str(stem), names, n=1, cutoff=0.6)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ModelError(f"name: no example config named {name!r}; {hint}expected one of {', '.join(names)}",
                         key_path="name")
    return EXAMPLES / f"{stem}.yaml"
