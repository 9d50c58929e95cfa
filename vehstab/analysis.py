"""The analysis pipeline: vehicle + motions -> verdicts with their evidence.

added mass -> mass matrices -> relative equilibria -> (spectrum, energy-Casimir test,
closed-form cross-check) -> verdict; for a vehicle with hydrodynamics, then the
dissipative layer (``stability.dissipative``: holding thrust, forced spectrum, its verdict
and closed form).  ``classify`` runs it on a whole batch with array operations;
``analyze`` is a batch of the config's motions turned into result objects, and
``vehstab sweep`` calls ``classify`` on chunks of its grid.  There is one copy of the
physics: the scalar case is a batch of one.

What it returns (``BatchAnalysis``, ``TheoremBatch``) and the per-point error codes, with
their messages, labels and fixes, live in ``vehstab.analysis_result``; they are
re-exported here, so ``from vehstab.analysis import ERROR_LABELS`` keeps working.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from vehstab.analysis_result import (INFEASIBLE_ERROR, MAX_CONSERVED, NONFINITE_INPUT_ERROR, NONFINITE_RESULT_ERROR,
                                     NONPHYSICAL_ADDED_MASS_ERROR, NONPHYSICAL_ERROR, RESIDUAL_ERROR, BatchAnalysis,
                                     TheoremBatch)
# Re-exported: callers import the result names from here too.
from vehstab.analysis_result import ERROR_FIXES, ERROR_LABELS, ERRORS, THEOREM_IDS, residual_message  # noqa: F401
from vehstab.errors import ModelError
from vehstab.physics import dynamics, integrals
from vehstab.physics.equilibria import FAMILIES
from vehstab.physics.forces import broadcast_hydro
from vehstab.physics.mass_properties import MassProperties, mass_properties, positive_kinetic_energy
from vehstab.physics.vehicle import Vehicle
from vehstab.stability.dissipative import DissipativeBatch, DissipativeTolerances, analyse_dissipative
from vehstab.stability.energy_casimir import energy_casimir_margin, multipliers
from vehstab.stability.fast import analyse_fast
from vehstab.stability.fast import applies as fast_applies
from vehstab.stability.scaling import froude_time, scaled_pieces, state_scales
from vehstab.stability.spectrum import (CONDITIONED_RTOL, conditioned_growth_tol, orbit_dimension,
                                       restricted_linearisation, spectrum)
from vehstab.stability.theorems import THEOREMS, axial_axis, theorem_verdicts
from vehstab.stability.verdict import ERROR_CODE, VERDICT_CODES, Tolerances, Verdict, decide

Array = NDArray[np.float64]


def _broadcast_flat(mp: MassProperties, shape: tuple[int, ...]) -> MassProperties:
    """``mp`` broadcast to ``shape`` and flattened to one batch axis (owned copies; a flat
    batch of that shape is ``mass_properties``'s own fresh arrays, and is kept)."""
    if mp.batch_shape == shape and len(shape) == 1:
        return mp
    wide = mp.broadcast_to(shape)
    n = int(np.prod(shape))
    return MassProperties(**{name: value.reshape((n,) + value.shape[len(shape):]).copy()
                             for name, value in vars(wide).items()})


def _empty(n: int) -> dict:
    nan = np.full(n, np.nan)
    return dict(
        residual=nan.copy(), eigenvalues=np.full((n, 9), np.nan + 0j), n_eigenvalues=np.zeros(n, int),
        structural_zeros=np.zeros(n, int), orbit_dim=np.zeros(n, int), growth_rate=nan.copy(),
        growth_tol=nan.copy(), margin=nan.copy(), definite=np.zeros(n, np.int8),
        free_multipliers=np.zeros(n, int), exhaustive=np.ones(n, bool), multiplier_limit=np.zeros(n, bool),
        multipliers=np.full((n, MAX_CONSERVED), np.nan), conserved_set=np.full(n, -1),
        near_degenerate=np.zeros(n, bool),
    )


def _near_degenerate(mu: Array, s: Array, rank: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Points whose conserved gradients were judged dependent by the tolerance but are not
    dependent exactly: e.g. creeping at 1e-12 m/s, which rank_tol treats as rest.

    A dependency is exact when the dropped singular values are round-off and the state has
    the structure that makes it so (P || Gamma exactly in 9-D; P = 0 or Pi || P in 6-D).
    Certificates found at such near-degenerate points do not carry over (the motion may be
    unstable at an undetectably small rate), so the pipeline does not claim them.
    """
    full = min(s.shape[-1], mu.shape[-1])
    dropped = np.where(rank < full, np.take_along_axis(s, np.minimum(rank, full - 1)[:, None], axis=-1)[:, 0], 0.0)
    roundoff = dropped <= 64 * np.finfo(float).eps * np.maximum(1.0, s[:, 0])
    p = mu[:, 3:6]
    if mu.shape[-1] == 9:
        structural = np.all(np.cross(p, mu[:, 6:9]) == 0, axis=-1)
    else:
        structural = np.all(p == 0, axis=-1) | np.all(np.cross(mu[:, 0:3], p) == 0, axis=-1)
    return (rank < full) & ~(roundoff & structural)


def _analyse_group(mp: MassProperties, mu: Array, group: tuple, tol: Tolerances, out: dict,
                   idx: NDArray[np.intp], fast: bool = False) -> None:
    """Residual, orbit dimension, spectrum and energy-Casimir test for points sharing a
    model and conserved set.

    The residual and the orbit test use the block scales of ``scaling.state_scales``,
    which keep P || Gamma a parallelism.  With ``fast``, leonard-9 points go through
    ``stability.fast.analyse_fast`` first; the points it cannot decide with margin (and
    every other model) take the general path, ``_analyse_general``.
    """
    n = mu.shape[-1]
    d_block, _ = state_scales(mp, n)
    mu_s = mu / d_block
    f = dynamics.vector_field(mp, mu) / d_block * froude_time(mp)[:, None]
    out["residual"][idx] = np.linalg.norm(f, axis=-1) / (1.0 + np.sum(mu_s**2, axis=-1))
    out["orbit_dim"][idx] = orbit_dimension(mu_s, tol.rank_tol)
    rest = np.arange(idx.size)
    if fast and fast_applies(group, n):
        res = analyse_fast(mp, mu, group, tol)
        where = idx[res.decided]
        m = res.eigenvalues.shape[-1]
        out["eigenvalues"][where, :m] = res.eigenvalues[res.decided]
        out["n_eigenvalues"][where] = m
        out["structural_zeros"][where] = n - m
        for name in ("growth_rate", "growth_tol", "margin", "definite"):
            out[name][where] = getattr(res, name)[res.decided]
        out["multipliers"][where, :len(group)] = res.multipliers[res.decided]
        # free_multipliers 0, exhaustive, no limit and near_degenerate False: _empty's values.
        rest = np.flatnonzero(~res.decided)
    if rest.size:
        _analyse_general(mp.take(rest), mu[rest], group, tol, out, idx[rest])


def _analyse_general(mp: MassProperties, mu: Array, group: tuple, tol: Tolerances, out: dict,
                     idx: NDArray[np.intp]) -> None:
    """Spectrum and energy-Casimir test by the general path: SVD of the conserved
    gradients (any rank), LAPACK spectrum of Z^T L Z, the full multiplier family.

    Both run in the balanced coordinates of ``scaling.balanced_scales``.
    """
    n = mu.shape[-1]
    pc = scaled_pieces(mp, mu, group)
    e_ref, dd, jac, grad_h, hess_h = pc["e_ref"], pc["dd"], pc["jac"], pc["grad_h"], pc["hess_h"]
    sizes, quad, u, s, vt = pc["sizes"], pc["quad"], pc["u"], pc["s"], pc["vt"]
    rank = np.sum(s > tol.rank_tol, axis=-1)
    out["near_degenerate"][idx] = _near_degenerate(mu, s, rank)
    for r in np.unique(rank):
        sel = rank == r
        where = idx[sel]
        kernel = u[sel][..., r:]
        restricted = restricted_linearisation(jac[sel], kernel)
        eig, growth, scale = spectrum(restricted)
        m = n - r
        out["eigenvalues"][where, :m] = eig
        out["n_eigenvalues"][where] = m
        out["structural_zeros"][where] = r
        out["growth_rate"][where] = growth
        growth_tol = tol.growth_rtol * scale
        # A growth under growth_tol, certain by its own conditioning (next to the edge of
        # positive kinetic energy, where ||Z^T L Z||_F diverges): its bound is the tolerance.
        conditioned = conditioned_growth_tol(restricted, scale, (growth <= growth_tol)
                                             & (growth > CONDITIONED_RTOL * scale))
        out["growth_tol"][where] = np.where(np.isnan(conditioned), growth_tol, conditioned)
        lam, free, resid = multipliers(grad_h[sel], u[sel], s[sel], vt[sel], int(r))
        in_span = resid <= tol.span_rtol
        ec = energy_casimir_margin(hess_h[sel], kernel, lam, free, quad, 1.0 / sizes[sel], dd[sel], in_span)
        out["margin"][where] = ec.margin
        out["definite"][where] = ec.definite
        out["free_multipliers"][where] = ec.free
        out["exhaustive"][where] = ec.exhaustive
        out["multiplier_limit"][where] = ec.limit
        # Back to SI: lambda_k in units of H / g_k.
        out["multipliers"][where, :quad.shape[0]] = ec.multipliers * e_ref[sel, None] / sizes[sel]


def classify(vehicle: Vehicle, motion: object, tolerances: Tolerances | None = None,
             dissipative_tolerances: DissipativeTolerances | None = None, fast: bool = False) -> BatchAnalysis:
    """Classify every relative equilibrium in a batch (see ``_classify``).

    Floating-point warnings are silenced here: overflow and invalid operations are
    detected and reported per point (``error_code``), not through warnings.
    """
    with np.errstate(all="ignore"):
        batch = _classify(vehicle, motion, tolerances, fast)
        if vehicle.hydrodynamics is not None:
            batch.dissipative = _dissipative(vehicle, batch, dissipative_tolerances, fast)
        return batch


def _dissipative(vehicle: Vehicle, batch: BatchAnalysis, tol: DissipativeTolerances | None,
                 fast: bool = False) -> DissipativeBatch:
    """The dissipative layer at every point that the ideal layer did not fail (with
    ``fast``, through ``stability.dissipative_fast`` where it decides)."""
    shape = batch.batch_shape
    rho = np.broadcast_to(np.asarray(vehicle.fluid_density, dtype=float), shape).reshape(-1)
    hydro = broadcast_hydro(vehicle.hydrodynamics, shape)
    return analyse_dissipative(batch.mp, hydro, rho, batch.state, batch.model_dim, batch.error_code < 0, tol,
                               fast)


def _classify(vehicle: Vehicle, motion: object, tolerances: Tolerances | None = None,
              fast: bool = False) -> BatchAnalysis:
    """Classify every relative equilibrium in a batch.

    Parameters
    ----------
    vehicle
        A ``Vehicle`` whose fields may be arrays (batch axes broadcast with the motion's).
    motion
        A motion of a registered family (e.g. ``AxialMotion``), fields possibly arrays.
    tolerances
        The decision tolerances; defaults to ``Tolerances()``.
    fast
        Use the structured fast path (``vehstab.stability.fast``) where it decides with
        margin: the same verdicts, growth rates and margins to round-off, but the
        eigenvalues come from the characteristic polynomial (in another order, and only
        to ~1e-12 of their scale).  With hydrodynamics the dissipative layer likewise
        (``stability.dissipative_fast``), and it computes only what a sweep's rows carry
        (verdict and growth rate: no leading mode, fin-range flag or closed form).
        ``vehstab sweep`` uses it; ``analyze`` and ``boundary`` do not.

    Returns
    -------
    BatchAnalysis
        Flat arrays over the broadcast batch, in C order.
    """
    tol = tolerances or Tolerances()
    try:
        family = FAMILIES[motion.family]
    except (AttributeError, KeyError):
        raise ModelError(f"unknown motion family {getattr(motion, 'family', motion)!r}; "
                         f"expected one of {sorted(FAMILIES)}") from None
    mp0 = mass_properties(vehicle)
    with np.errstate(all="ignore"):
        state = family.build(mp0, motion)
    shape = state.shape[:-1]
    mp = _broadcast_flat(mp0, shape)
    state = state.reshape(-1, 9)
    n_pts = state.shape[0]
    out = _empty(n_pts)
    model_dim = np.where(mp.cg_offset == 0, 6, 9)
    physical = positive_kinetic_energy(mp)
    props_ok = np.isfinite(mp.mgl) & np.all(np.isfinite(mp.inv_a), axis=(-2, -1)) & physical
    state_ok = np.all(np.isfinite(state[:, :6]), axis=-1) & (np.all(np.isfinite(state[:, 6:]), axis=-1) | (mp.cg_offset == 0))
    finite = props_ok & state_ok
    names: list[tuple[str, ...]] = []
    for n in (6, 9):
        member = (model_dim == n) & finite
        if not member.any():
            continue
        # Encode the symmetry-axes mask as 3 bits so grouping is a cheap integer unique.
        code = integrals.symmetry_axes(mp, n, tol.symmetry_rtol) @ np.array([1, 2, 4])
        for key in np.unique(code[member]):
            idx = np.flatnonzero(member & (code == key))
            group = integrals.conserved_set(n, tuple(bool(key >> b & 1) for b in range(3)))
            out["conserved_set"][idx] = len(names)
            names.append(tuple(item.name for item in group))
            whole = idx.size == n_pts                     # one group: no copies
            _analyse_group(mp if whole else mp.take(idx), state[:, :n] if whole else state[idx, :n], group, tol,
                           out, idx, fast)
    verdict = decide(out["growth_rate"], out["growth_tol"], out["margin"], tol.margin_tol)
    lyapunov = VERDICT_CODES[Verdict.LYAPUNOV_STABLE]
    verdict[out["near_degenerate"] & (verdict == lyapunov)] = VERDICT_CODES[Verdict.INCONCLUSIVE]
    error_code = np.full(n_pts, -1)
    error_code[out["residual"] > tol.residual_rtol] = RESIDUAL_ERROR
    # An overflowed scale (e.g. a speed of 1e200) would make every tolerance infinite and
    # every verdict vacuous: that is a failed point, not a stable one.
    nonfinite = ~np.isfinite(out["growth_rate"]) | ~np.isfinite(out["growth_tol"]) | np.isnan(out["residual"])
    error_code[nonfinite & finite] = NONFINITE_RESULT_ERROR
    error_code[~state_ok] = INFEASIBLE_ERROR
    error_code[~props_ok] = NONFINITE_INPUT_ERROR
    error_code[~physical] = NONPHYSICAL_ERROR if vehicle.added_mass is None else NONPHYSICAL_ADDED_MASS_ERROR
    verdict[error_code >= 0] = ERROR_CODE
    theorem, lhs, rhs, holds, t_verdict = _theorems(mp, state, model_dim, tol)
    theorem[error_code >= 0] = -1            # no cross-check of a point that failed
    t_verdict[error_code >= 0] = ERROR_CODE
    return BatchAnalysis(mp=mp, state=state, model_dim=model_dim, verdict=verdict, error_code=error_code,
                         conserved_names=names, infeasible=family.infeasible, theorem=theorem, theorem_lhs=lhs,
                         theorem_rhs=rhs, theorem_holds=holds, theorem_verdict=t_verdict, tolerances=tol,
                         batch_shape=shape, **out)


def _theorems(mp: MassProperties, state: Array, model_dim: NDArray[np.int64], tol: Tolerances):
    """Evaluate every registered closed form; at most one applies to a given state."""
    n = state.shape[0]
    theorem = np.full(n, -1)
    lhs = np.full((n, 3), np.nan)
    rhs = np.full((n, 3), np.nan)
    holds = np.zeros((n, 3), bool)
    verdict = np.full(n, ERROR_CODE, dtype=np.int8)
    with np.errstate(all="ignore"):
        six = model_dim[:, None] == 6
        mu = np.where(six, np.concatenate([state[:, :6], np.zeros((n, 3))], axis=1), state)
        axis = axial_axis(mp, state)
        for t, check_fn in enumerate(THEOREMS.values()):
            check = check_fn(mp, axis, mu, tol.symmetry_rtol)
            codes, ok = theorem_verdicts(check, tol.theorem_rtol)
            c = check.lhs.shape[-1]
            sel = check.applies
            theorem[sel] = t
            lhs[sel, :c], rhs[sel, :c], holds[sel, :c] = check.lhs[sel], check.rhs[sel], ok[sel]
            verdict[sel] = codes[sel]
    return theorem, lhs, rhs, holds, verdict


def theorem_checks(vehicle: Vehicle, motion: object, tolerances: Tolerances | None = None) -> TheoremBatch:
    """Evaluate only Leonard's closed forms at a batch of equilibria (no spectrum, no
    energy-Casimir test): the cheap part of ``classify``, used to solve the closed forms."""
    tol = tolerances or Tolerances()
    mp0 = mass_properties(vehicle)
    with np.errstate(all="ignore"):
        state = FAMILIES[motion.family].build(mp0, motion)
    mp = _broadcast_flat(mp0, state.shape[:-1])
    state = state.reshape(-1, 9)
    return TheoremBatch(*_theorems(mp, state, np.where(mp.cg_offset == 0, 6, 9), tol))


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


def analyze(vehicle: Vehicle, motions: Sequence[object], tolerances: Tolerances | None = None) -> list:
    """Analyse each motion of one vehicle; returns ``StabilityResult`` objects in order.

    Motions of the same family run as one batch through ``classify``.
    """
    from vehstab.stability.mode_report import attach_modes
    from vehstab.stability.result import results_from_batch

    results: list = [None] * len(motions)
    by_family: dict[str, list[int]] = {}
    for i, motion in enumerate(motions):
        by_family.setdefault(getattr(motion, "family", "?"), []).append(i)
    for family, members in by_family.items():
        if family not in FAMILIES:
            raise ModelError(f"unknown motion family {family!r}; expected one of {sorted(FAMILIES)}")
        for chunk in _batchable(motions, members):
            first = motions[chunk[0]]
            fields = {key: np.array([getattr(motions[i], key) for i in chunk]) for key in first.parameters()}
            batch_motion = dataclasses.replace(first, name="batch", **fields)
            batch = classify(vehicle, batch_motion, tolerances)
            for row, i in enumerate(chunk):
                results[i] = attach_modes(results_from_batch(batch, row, motions[i]), batch, row,
                                          getattr(vehicle, "hydrodynamics", None), float(vehicle.fluid_density))
    return results
