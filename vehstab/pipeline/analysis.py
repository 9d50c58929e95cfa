"""The analysis pipeline: vehicle + motions -> verdicts with their evidence.

added mass -> mass matrices -> relative equilibria (``build_points``) -> each verdict
layer the vehicle has (``stability.layers``: the ideal fluid's spectrum, energy-Casimir
test and closed form; for a vehicle with hydrodynamics, the forced system's) -> a
``BatchAnalysis``.  ``classify`` runs it on a whole batch with array operations;
``analyze`` is a batch of the config's motions turned into result objects, and
``vehstab sweep`` calls ``classify`` on chunks of its grid.  There is one copy of the
physics: the scalar case is a batch of one.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Sequence

import numpy as np

from vehstab.errors import ModelError, NumericalError
from vehstab.physics import checks, dynamics
from vehstab.physics.dynamics import attitude_turns
from vehstab.physics.equilibria import FAMILIES
from vehstab.physics.mass_properties import MassProperties, mass_properties, positive_kinetic_energy
from vehstab.physics.scaling import froude_time, state_scales
from vehstab.physics.vehicle import Vehicle
from vehstab.pipeline import arguments
from vehstab.pipeline.scheduling import at_motion
from vehstab.pipeline.blocks import CLASSIFY_BLOCK, VECTOR_FAMILIES, Blocks, FlatBatch, motion_shape
from vehstab.repeats import distinct_rows
from vehstab.report.result import StabilityResult
from vehstab.stability.closed_form import ClosedFormResult, Condition
from vehstab.stability.dissipative.layer import DissipativeTolerances
from vehstab.stability.ideal.layer import closed_forms
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.layers import LAYERS
from vehstab.stability.results import (INFEASIBLE_ERROR, NONFINITE_INPUT_ERROR, NONFINITE_RESULT_ERROR,
                                       NONPHYSICAL_ADDED_MASS_ERROR, NONPHYSICAL_ERROR, RESIDUAL_ERROR, BatchAnalysis,
                                       Points)
from vehstab.stability.spectrum import orbit_dimension
from vehstab.stability.stacking import spread, stack_batches


def _broadcast_flat(mp: MassProperties, shape: tuple[int, ...]) -> MassProperties:
    """``mp`` broadcast to ``shape`` and flattened to one batch axis (owned copies; a flat
    batch of that shape is ``mass_properties``'s own fresh arrays, and is kept)."""
    if mp.batch_shape == shape and len(shape) == 1:
        return mp
    wide = mp.broadcast_to(shape)
    n = int(np.prod(shape))
    return MassProperties(**{name: value.reshape((n,) + value.shape[len(shape):]).copy()
                             for name, value in vars(wide).items()})


def _family(motion: object) -> Any:
    try:
        return FAMILIES[motion.family]
    except (AttributeError, KeyError):
        raise ModelError(f"unknown motion family {getattr(motion, 'family', motion)!r}; "
                         f"expected one of {sorted(FAMILIES)}") from None


def build_points(vehicle: Vehicle, motion: object, tol: Tolerances) -> Points:
    """The relative equilibria of a batch, flat in C order, with the failures their inputs
    already decide (non-physical or non-finite mass properties, no equilibrium of the
    family, a state that is not an equilibrium) and, where the state is finite, its scaled
    residual and the dimension of its coadjoint orbit.

    The residual and the orbit test use the block scales of ``scaling.state_scales``,
    which keep P || Gamma a parallelism.
    """
    family = _family(motion)
    mp0 = mass_properties(vehicle)
    with np.errstate(all="ignore"):
        built = family.solve(mp0, motion)
    state = built.state
    shape = state.shape[:-1]
    mp = _broadcast_flat(mp0, shape)
    state = state.reshape(-1, 9)
    if built.velocities is not None:
        velocities = np.broadcast_to(built.velocities, shape + (6,)).reshape(-1, 6).copy()
        exact = np.ones(state.shape[0], bool)
    else:
        with np.errstate(all="ignore"):
            velocities = np.concatenate(dynamics.velocities(mp, state[:, :6]), axis=-1)
        exact = np.zeros(state.shape[0], bool)
    _refuse_turning_attitude(vehicle, mp, state, velocities)
    n_pts = state.shape[0]
    model_dim = np.where(mp.cg_offset == 0, 6, 9)
    physical = positive_kinetic_energy(mp)
    props_ok = np.isfinite(mp.mgl) & np.all(np.isfinite(mp.inv_a), axis=(-2, -1)) & physical
    state_ok = np.all(np.isfinite(state[:, :6]), axis=-1) & (np.all(np.isfinite(state[:, 6:]), axis=-1) | (mp.cg_offset == 0))
    finite = props_ok & state_ok
    residual, orbit_dim = np.full(n_pts, np.nan), np.zeros(n_pts, int)
    for n in (6, 9):
        idx = np.flatnonzero((model_dim == n) & finite)
        if idx.size == 0:
            continue
        whole = idx.size == n_pts
        sub, mu = (mp, state[:, :n]) if whole else (mp.take(idx), state[idx, :n])
        d_block, _ = state_scales(sub, n)
        mu_s = mu / d_block
        f = dynamics.vector_field(sub, mu) / d_block * froude_time(sub)[:, None]
        residual[idx] = np.linalg.norm(f, axis=-1) / (1.0 + np.sum(mu_s**2, axis=-1))
        orbit_dim[idx] = orbit_dimension(mu_s, tol.rank_tol)
    points = Points(mp=mp, state=state, model_dim=model_dim, residual=residual, orbit_dim=orbit_dim,
                    error_code=np.full(n_pts, -1), infeasible=family.infeasible, residual_rtol=tol.residual_rtol,
                    batch_shape=shape, velocities=velocities, exact_velocities=exact)
    points.fail(residual > tol.residual_rtol, RESIDUAL_ERROR)
    points.fail(~state_ok, INFEASIBLE_ERROR)
    points.fail(~props_ok, NONFINITE_INPUT_ERROR)
    # Where the generalized inertia itself is not finite (inputs that overflow), it has no
    # definiteness to speak of: the point is non-finite, not non-physical.
    inputs_finite = np.all(np.isfinite(mp.inertia_matrix), axis=(-2, -1)) & np.isfinite(mp.mgl)
    points.fail(~physical & inputs_finite,
                NONPHYSICAL_ERROR if vehicle.added_mass is None else NONPHYSICAL_ADDED_MASS_ERROR)
    return points


def _refuse_turning_attitude(vehicle: Vehicle, mp: MassProperties, state: np.ndarray, velocities: np.ndarray) -> None:
    """Refuse points whose attitude turns (Gamma_dot = Gamma x Omega != 0) where the
    controller reads Gamma: the closed loop has no equilibrium there, at l = 0 as much as
    the bare vehicle has none at l != 0 (``equilibria.axial_steady``; the config says so at
    the key, ``config.control_checks``)."""
    readers = () if vehicle.control is None else vehicle.control.attitude_readers
    if not readers:
        return
    finite = np.all(np.isfinite(state[:, 6:9]), axis=-1) & np.all(np.isfinite(velocities[:, :3]), axis=-1)
    rate = np.linalg.norm(velocities[:, 3:], axis=-1) / np.broadcast_to(mp.length_scale, (len(state),))
    turns = finite & attitude_turns(velocities[:, :3], state[:, 6:9], rate)
    if np.any(turns):
        k = int(np.flatnonzero(turns)[0])
        what, expected = checks.turning_attitude(readers[0], "this motion")
        raise checks.fail("", what, expected.replace("spin: 0, or axis: b3", "a motion whose Omega is parallel "
                          "to Gamma"), got=f"Gamma_dot = {np.array2string(dynamics.cross(state[k, 6:9], velocities[k, :3]), precision=4)} rad/s")


def classify(vehicle: Vehicle, motion: object, tolerances: Tolerances | None = None,
             dissipative_tolerances: DissipativeTolerances | None = None, fast: bool = False,
             margins: bool = True) -> BatchAnalysis:
    """Classify every relative equilibrium in a batch, in every layer the vehicle has.

    Parameters
    ----------
    vehicle
        A ``Vehicle`` whose fields may be arrays (batch axes broadcast with the motion's).
    motion
        A motion of a registered family (e.g. ``AxialMotion``), fields possibly arrays.
    tolerances, dissipative_tolerances
        The ideal and dissipative layers' decision tolerances (defaults when None).
    fast
        Use the structured fast paths (``stability.ideal.fast``, ``stability.dissipative.fast``)
        where they decide with margin: the same verdicts, growth rates and margins to
        round-off, but eigenvalues from characteristic polynomials (in another order, and
        only to ~1e-12 of their scale), and only what a sweep's rows carry.  ``vehstab
        sweep`` uses it; ``analyze`` and ``boundary`` do not.
    margins
        False: leave out the closed loop's loop-at-a-time margins (gain, phase, delay, disk),
        for a caller that reads only verdicts, growth rates and modes (``boundary``).  Every
        verdict, spectrum and mode is the same; the margins are None for every loop, and
        ``columns`` has no margin or requirement columns (the requirements are checked
        against the margins).  The one difference: a point where the margins' own linear
        algebra would fail keeps its verdict instead of losing it (``analyse_isolated``).

    Returns
    -------
    BatchAnalysis
        The points and one ``LayerResult`` per layer, flat arrays in C order;
        ``BatchAnalysis.shape`` is the broadcast batch shape, and ``verdicts()``,
        ``values()``, ``to_xarray()`` and ``to_dataframe()`` give the results shaped to it.

    Raises
    ------
    ModelError
        An argument of the wrong kind (a vehicle that is not a ``Vehicle``, a motion of no
        registered family, tolerances that are not ``Tolerances``), batch fields whose
        shapes do not broadcast or that are empty (``pipeline.arguments``), naming it; or a
        motion that is not a relative equilibrium of this vehicle at all (e.g. spin about
        a horizontal axis with cg_offset != 0).
    NumericalError
        The linear algebra failed outright (LAPACK did not converge); a point whose
        numbers are merely non-finite is reported in its ``error`` instead.

    Floating-point warnings are silenced here: overflow and invalid operations are
    detected and reported per point (``error_code``), not through warnings.

    A batch of more than ``blocks.CLASSIFY_BLOCK`` points is classified in blocks of that
    many, whose results are joined (``stability.stacking``): the memory beyond the results
    (about 2.5 kB a point) stays that of one block, whatever the batch's size.
    """
    arguments.vehicle(vehicle)
    vehicle = at_motion(vehicle, arguments.motion(motion))
    shape = arguments.batch_shape(vehicle, motion)
    tolerances = arguments.instance_or_none(tolerances, "tolerances", Tolerances, "Tolerances(growth_rtol=1e-6)")
    dissipative_tolerances = arguments.instance_or_none(dissipative_tolerances, "dissipative_tolerances",
                                                        DissipativeTolerances, "DissipativeTolerances()")
    if int(np.prod(shape, dtype=np.int64)) <= CLASSIFY_BLOCK:
        return _classify_block(vehicle, motion, tolerances, dissipative_tolerances, fast, margins)
    flat = FlatBatch.of(vehicle, motion)
    parts = [_classify_block(*flat.take(start, stop), tolerances, dissipative_tolerances, fast, margins)
             for start, stop in Blocks(flat.size, CLASSIFY_BLOCK)]
    batch = stack_batches(parts, flat.shape)
    batch.inputs = _inputs(vehicle, motion)
    return batch


def _classify_block(vehicle: Vehicle, motion: object, tolerances: Tolerances | None,
                    dissipative_tolerances: DissipativeTolerances | None, fast: bool,
                    margins: bool = True) -> BatchAnalysis:
    """``classify`` of one block, all at once (its arguments already checked)."""
    _family(motion)
    tol = tolerances or Tolerances()
    given = {"ideal": tol, "dissipative": dissipative_tolerances}
    with np.errstate(all="ignore"):
        try:
            points = build_points(vehicle, motion, tol)
            batch = BatchAnalysis(points)
            repeats = _open_loop_repeats(vehicle, motion, points)
            for layer in LAYERS.values():
                if layer.present(vehicle):
                    chosen = given.get(layer.name) or layer.default_tolerances()
                    if repeats is None or layer.reads_control:
                        batch.layers[layer.name] = analyse_isolated(layer, vehicle, points, chosen, fast, margins)
                    else:
                        batch.layers[layer.name] = _analyse_once(layer, repeats, points, chosen, fast, margins)
        except np.linalg.LinAlgError as exc:
            raise NumericalError(f"the linear algebra failed ({exc}); the inputs are likely at the edge of what "
                                 "floating-point arithmetic resolves") from exc
        batch.inputs = _inputs(vehicle, motion)
        batch.columns = {layer.name: layer.columns(vehicle, margins) for layer in LAYERS.values()
                         if layer.name in batch.layers}
        return batch


# Points of a block from which the open-loop layers look for repeated points (below it the
# search would cost about what it saves).
REPEATS_MIN = 64


def _open_loop_repeats(vehicle: Vehicle, motion: object, points: Points) -> tuple[Vehicle, Any] | None:
    """The points of a block that repeat one another for the layers that do not read the
    controller (``Layer.reads_control`` False: the ideal fluid's and the forced system's
    verdicts are the bare vehicle's): the same bits in every per-point input those layers
    read, the points (state, velocities, mass properties, residual, orbit, errors so far)
    and the vehicle without its controller (density, hydrodynamics).  In a gain schedule
    (speed x heading gain) each speed's bare vehicle repeats at every gain.  Returns the
    vehicle of the distinct points and ``distinct_rows``' (first, inverse), or None."""
    n = len(points)
    if n < REPEATS_MIN or vehicle.control is None:
        return None
    flat = FlatBatch.of(vehicle, motion)
    if flat.size != n:
        return None
    bare = FlatBatch(flat.shape, dataclasses.replace(flat.vehicle, control=None), flat.motion)
    keys = [points.state, points.model_dim, points.residual, points.orbit_dim, points.error_code,
            *(x for x in (points.velocities, points.exact_velocities) if x is not None),
            *(value for value in vars(points.mp).values()), *_per_point(bare.vehicle, n)]
    found = distinct_rows(*keys)
    if found is None:
        return None
    first, inverse = found
    return bare.vehicle_at(first), (first, inverse)


def _per_point(value: Any, n: int) -> list[np.ndarray]:
    """Every array of ``value`` (a dataclass, or tuples, lists and dicts of them) that has a
    leading axis of n (and any array that only looks so: a repeat missed, never a false one)."""
    if isinstance(value, np.ndarray):
        return [value] if value.ndim and value.shape[0] == n and value.dtype.kind in "biuf" else []
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return [x for f in dataclasses.fields(value) for x in _per_point(getattr(value, f.name), n)]
    if isinstance(value, (tuple, list)):
        return [x for item in value for x in _per_point(item, n)]
    if isinstance(value, dict):
        return [x for item in value.values() for x in _per_point(item, n)]
    return []


def _analyse_once(layer: Any, repeats: tuple[Vehicle, Any], points: Points, tol: Any, fast: bool,
                  margins: bool) -> Any:
    """``analyse_isolated`` of an open-loop layer at the distinct points only, spread to
    every point (``stacking.spread``), with the failures it marks at the distinct points
    marked at their repeats: each point is on its own in a layer, so every result is the
    same bit for bit."""
    vehicle, (first, inverse) = repeats
    sub = points.take(first)
    result = analyse_isolated(layer, vehicle, sub, tol, fast, margins)
    points.error_code[:] = sub.error_code[inverse]
    return spread(result, inverse)


def analyse_isolated(layer: Any, vehicle: Vehicle, points: Points, tol: Any, fast: bool,
                     margins: bool = True) -> Any:
    """``layer.analyse``, with the points where its linear algebra fails outright isolated:
    they get no verdict in this layer alone (``computation failed``), and every other
    point and every other layer keeps its own (issue 27: a margins failure at some gains
    erased the ideal and dissipative verdicts of a whole sweep chunk).  The failing points
    are found by bisection of the ok points.  A layer that raises with every point masked
    fails for another reason, and then ``classify``'s NumericalError stands."""
    try:
        return layer.analyse(vehicle, points, tol, fast, margins)
    except np.linalg.LinAlgError:
        bad = _failing_points(layer, vehicle, points, tol, fast, np.flatnonzero(points.ok), margins)
    masked = dataclasses.replace(points, error_code=points.error_code.copy())
    masked.error_code[bad] = NONFINITE_RESULT_ERROR
    return layer.analyse(vehicle, masked, tol, fast, margins)


def _failing_points(layer: Any, vehicle: Vehicle, points: Points, tol: Any, fast: bool,
                    candidates: np.ndarray, margins: bool = True) -> np.ndarray:
    """The points of ``candidates`` at which ``layer.analyse`` raises LinAlgError, alone or
    in halves (the others masked as failed, which every layer skips)."""
    masked = dataclasses.replace(points, error_code=points.error_code.copy())
    masked.error_code[np.setdiff1d(np.flatnonzero(points.ok), candidates)] = NONFINITE_RESULT_ERROR
    try:
        layer.analyse(vehicle, masked, tol, fast, margins)
        return np.zeros(0, int)
    except np.linalg.LinAlgError:
        if candidates.size <= 1:
            return candidates
    half = candidates.size // 2
    return np.concatenate([_failing_points(layer, vehicle, points, tol, fast, part, margins)
                           for part in (candidates[:half], candidates[half:])])


def _inputs(vehicle: Vehicle, motion: object) -> dict[str, Any]:
    """The numeric inputs of a batch by the names a sweep uses (the motion's parameters and
    the vehicle's scalar fields), as given: what ``BatchAnalysis.to_xarray`` labels its
    axes and coordinates with."""
    out: dict[str, Any] = dict(getattr(motion, "parameters", dict)())
    for name in ("cg_offset", "fluid_density", "gravity", "mass"):
        value = getattr(vehicle, name)
        if value is not None:
            out[name] = value
    for name in ("semiaxes", "inertia"):
        value = getattr(vehicle, name)
        if value is not None:
            arr = np.asarray(value)
            for k in range(3):
                out[f"{name}.{k}"] = arr[..., k]
    return out


def theorem_checks(vehicle: Vehicle, motion: object, tolerances: Tolerances | None = None) -> ClosedFormResult:
    """Leonard's closed forms alone at a batch of equilibria (no spectrum, no energy-Casimir
    test): the cheap part of ``classify``, used to solve the closed forms."""
    tol = tolerances or Tolerances()
    with np.errstate(all="ignore"):
        points = build_points(vehicle, motion, tol)
    return closed_forms(points.mp, points.state, points.model_dim, tol)


def closed_form_values(vehicle: Vehicle, motion: object, form_id: str,
                       tolerances: Tolerances | None = None) -> list[tuple[Condition, np.ndarray]]:
    """Each condition of Leonard's theorem ``form_id`` as lhs - rhs (> 0 where it holds),
    shaped like the broadcast batch, NaN where the theorem does not apply (for drawing its
    zero set over a map, or solving it along an axis)."""
    tol = tolerances or Tolerances()
    with np.errstate(all="ignore"):
        points = build_points(vehicle, motion, tol)
        closed = closed_forms(points.mp, points.state, points.model_dim, tol)
        k = closed.ids.index(form_id)
        applies = closed.index == k
        return [(condition, np.where(applies, closed.lhs[:, c] - closed.rhs[:, c], np.nan).reshape(points.batch_shape))
                for c, condition in enumerate(closed.forms[k].conditions)]


def _batchable(motions: Sequence[object], members: list[int]) -> list[list[int]]:
    """Split one family's motions into batches that share their non-numeric settings
    (e.g. a state motion's refine flag and fixed components) and parameter set."""
    groups: dict[tuple, list[int]] = {}
    for i in members:
        m = motions[i]
        settings = tuple((f.name, getattr(m, f.name)) for f in dataclasses.fields(m)
                         if f.name != "name" and f.name not in m.parameters())
        groups.setdefault((settings, tuple(m.parameters())), []).append(i)
    return list(groups.values())


def analyze(vehicle: Vehicle, motions: Sequence[object], tolerances: Tolerances | None = None) -> list[StabilityResult]:
    """Analyse steady motions of one vehicle, with every layer's verdict and its evidence.

    Parameters
    ----------
    vehicle
        A ``Vehicle``; its numeric fields may be arrays (a batch of vehicles).
    motions
        Motions of the registered families (``AxialMotion``, ``ObliqueMotion``,
        ``StateMotion``); their numeric fields may be arrays.
    tolerances
        The ideal layer's decision tolerances (defaults when None).

    Returns
    -------
    list[StabilityResult]
        One result per point, in order: a motion with scalar fields (and a scalar vehicle)
        is one point; a motion or vehicle with array fields is a batch, whose points come
        in C order of the broadcast shape, each named ``name[i]`` (``name[i,j]`` for
        several axes) with its own scalar parameters, and agree point by point with
        ``classify``.

    Raises
    ------
    ModelError
        An argument of the wrong kind, naming it (``vehicle``, ``motions``, ``motions[i]``,
        ``tolerances``; one motion or a motion's name where the list goes), batch fields
        that do not broadcast or are empty (``motions[0].spin: has a shape that does not
        broadcast ...``), or a motion that is not a relative equilibrium of this vehicle
        (the message says why).
    NumericalError
        The linear algebra failed outright.

    Motions of the same family run as one batch through ``classify``.  For grids, use
    ``classify`` (arrays) or ``vehstab.sweep_grid`` (an ``xarray.Dataset``): building a
    result object per point is the slow part.
    """
    from vehstab.report.modes import attach_modes
    from vehstab.report.result import results_from_batch

    arguments.vehicle(vehicle)
    motions = arguments.motions(motions)
    for i, motion in enumerate(motions):
        arguments.batch_shape(vehicle, motion, motion_path=f"motions[{i}]")
    arguments.instance_or_none(tolerances, "tolerances", Tolerances, "Tolerances(growth_rtol=1e-6)")
    if vehicle.batch_shape() != () or any(motion_shape(m) != () for m in motions):
        return [result for motion in motions for result in _analyze_batch(vehicle, motion, tolerances)]
    results: list = [None] * len(motions)
    by_family: dict[str, list[int]] = {}
    for i, motion in enumerate(motions):
        by_family.setdefault(motion.family, []).append(i)
    for family, members in by_family.items():
        for chunk in _batchable(motions, members):
            first = motions[chunk[0]]
            fields = {key: np.array([getattr(motions[i], key) for i in chunk]) for key in first.parameters()}
            batch_motion = dataclasses.replace(first, name="batch", **fields)
            batch = classify(vehicle, batch_motion, tolerances)
            for row, i in enumerate(chunk):
                here = at_motion(vehicle, motions[i])
                results[i] = attach_modes(results_from_batch(batch, row, motions[i], here.control), batch, row,
                                          getattr(vehicle, "hydrodynamics", None), float(vehicle.fluid_density))
    return results


def _analyze_batch(vehicle: Vehicle, motion: object, tolerances: Tolerances | None) -> list[StabilityResult]:
    """One motion over a batch (array fields in the vehicle or the motion): ``classify`` a
    block (``blocks.CLASSIFY_BLOCK`` points) at a time, then a result per point, with the
    point's own motion and vehicle (only the results are kept)."""
    from vehstab.report.modes import attach_modes
    from vehstab.report.result import results_from_batch

    vehicle = at_motion(vehicle, motion)
    flat = FlatBatch.of(vehicle, motion)
    shape = flat.shape
    trailing = 1 if motion.family in VECTOR_FAMILIES else 0
    batched_vehicle = vehicle.batch_shape() != ()
    indices = np.ndindex(*shape)
    out = []
    for start, stop in Blocks(flat.size, CLASSIFY_BLOCK):
        batch = classify(*flat.take(start, stop), tolerances)
        for j in range(stop - start):
            label = ",".join(map(str, next(indices)))
            fields = {key: (tuple(np.asarray(value).tolist()) if trailing else np.asarray(value).item())
                      for key, value in flat.motion_at(start + j).parameters().items()}
            point = dataclasses.replace(motion, name=f"{motion.name}[{label}]", **fields)
            here = flat.vehicle_at(start + j) if batched_vehicle else vehicle
            out.append(attach_modes(results_from_batch(batch, j, point, here.control), batch, j, here.hydrodynamics,
                                    float(here.fluid_density)))
    return out

