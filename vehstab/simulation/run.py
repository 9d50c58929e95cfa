"""One simulated run, from ``classify`` to the ``SimulationResult``: the driver ``simulate``.

``simulate`` classifies the motion (``classified_point``), picks the defaults, draws the
start, integrates and weighs the evidence against the verdict; a vehicle with
hydrodynamics goes to ``simulation.forced.simulate_forced`` instead.  The two drivers
share ``perturbed_run``, the integration with its stopping rule, and ``run_result``, the
result read off it, so that the ideal and the forced run report the same quantities the
same way.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ModelError, NumericalError
from vehstab.physics import dynamics
from vehstab.physics.mass_properties import MassProperties, mass_properties
from vehstab.physics.vehicle import Vehicle
from vehstab.simulation.defaults import default_duration, default_perturbation, excited_eigenvalues, sample_count
from vehstab.simulation.evidence import GrowthFit, consistency, drifts, fitted_growth_rate, unstable_rates
from vehstab.simulation.integration import integrate
from vehstab.simulation.result import SimulationResult, Trajectory
from vehstab.simulation.settings import (AMPLIFICATION_BOUND, FIT_TARGET_EFOLDS, FIT_UPPER, LINEAR_LIMIT,
                                         check_duration, validate_settings)
from vehstab.simulation.start import initial_state
from vehstab.stability.scaling import froude_time, state_scales
from vehstab.stability.verdict import ERROR_CODE, VERDICT_BY_CODE

Array = NDArray[np.float64]


def classified_point(vehicle: Vehicle, motion: object) -> Any:
    """``classify`` of one (unbatched) vehicle and motion; a point that failed raises
    ModelError (its inputs) or NumericalError (the computation)."""
    from vehstab.analysis import classify
    from vehstab.analysis_result import NONFINITE_INPUT_ERROR

    if vehicle.batch_shape() != ():
        raise ModelError(f"simulate takes a single vehicle (got batch shape {vehicle.batch_shape()})")
    batch = classify(vehicle, motion)
    if len(batch) != 1:
        raise ModelError(f"simulate takes a single motion (got a batch of {len(batch)})")
    if int(batch.verdict[0]) == ERROR_CODE:
        bad_input = int(batch.error_code[0]) == NONFINITE_INPUT_ERROR
        raise (ModelError if bad_input else NumericalError)(f"{motion.name}: {batch.error(0)}")
    return batch


class Run(NamedTuple):
    """One integration from a perturbed start, with the scales its checks are measured in."""

    trajectory: Trajectory
    deviation_scale: float      # max(1, |mu_e|_d), the reference of LINEAR_LIMIT and FIT_UPPER
    initial_deviation: float    # |mu0 - mu_e|_d
    stop: float                 # the scaled deviation at which the run stops early
    max_amplification: float    # max_t |mu(t) - mu_e|_d / initial_deviation


def perturbed_run(mp: MassProperties, mu0: Array, mu_e: Array, scales: Array, duration: float,
                  eigenvalues: NDArray[np.complex128], unstable: bool,
                  forcing: dynamics.Forcing | None = None) -> Run:
    """``integrate`` from mu0 over ``duration``, sampled by ``sample_count(eigenvalues)``.

    An unstable run stops at the end of the linear regime, LINEAR_LIMIT x deviation_scale;
    any other at the larger of that and 2 AMPLIFICATION_BOUND x the initial deviation.
    """
    reference = max(1.0, float(np.linalg.norm(mu_e / scales)))
    d0 = float(np.linalg.norm((mu0 - mu_e) / scales))
    stop = LINEAR_LIMIT * reference if unstable else max(LINEAR_LIMIT * reference, 2 * AMPLIFICATION_BOUND * d0)
    traj = integrate(mp, mu0, mu_e, scales, duration, sample_count(eigenvalues, duration), stop, forcing)
    return Run(traj, reference, d0, stop, float(np.max(traj.deviation) / d0))


def run_result(motion: object, n: int, run: Run, fit: GrowthFit, *, verdict: str, growth: float,
               duration: float, perturbation: float, on_level_set: bool, seed: int, energy_drift: float,
               casimir_drifts: dict[str, float], consistent: bool, note: str, notes: list[str],
               **layer: Any) -> SimulationResult:
    """The ``SimulationResult`` of ``run`` in the n-D model: the trajectory's fields read off
    ``run`` and ``fit``, the others as given; ``layer`` holds a forced run's ``layer`` and
    ``thrust``."""
    traj = run.trajectory
    return SimulationResult(
        name=motion.name, model=dynamics.MODELS[n], verdict=verdict, spectral_growth_rate=growth,
        duration=float(duration), final_time=float(traj.time[-1]), perturbation=float(perturbation),
        on_level_set=bool(on_level_set), seed=int(seed), initial_deviation=run.initial_deviation,
        deviation_scale=run.deviation_scale, max_amplification=run.max_amplification,
        energy_drift=energy_drift, casimir_drifts=casimir_drifts, fitted_growth_rate=fit.rate,
        fit_interval=fit.interval, consistent=bool(consistent), consistency_note=note,
        stopped_early=traj.stopped_early, notes=notes, trajectory=traj, **layer)


def simulate(vehicle: Vehicle, motion: object, perturbation: float | None = None,
             duration: float | None = None, seed: int = 0, on_level_set: bool = True) -> SimulationResult:
    """Simulate one steady motion from a random perturbation and compare with its verdict.

    A vehicle with hydrodynamics runs the forced system against the dissipative verdict
    (``simulation.forced.simulate_forced``).

    Parameters
    ----------
    vehicle, motion
        A single (unbatched) vehicle and motion, as for ``vehstab.analysis.classify``.
    perturbation
        Relative size of the initial perturbation in scaled coordinates, in (0, 0.1]; None
        picks ``default_perturbation`` (1e-7 if unstable, so that the growth rate can be
        fitted, else 1e-3).
    duration
        Length of the run in s; None picks it from the spectrum (``default_duration``).
    seed
        Seed of numpy's default generator, which draws the perturbation's direction.
    on_level_set
        Project the perturbed state back onto the Casimir level set of mu_e.

    Raises
    ------
    ConfigError
        Bad perturbation or duration (at most ``MAX_DURATION_FROUDE`` Froude times, the cap of
        the default).
    ModelError
        A batched vehicle or motion, or a motion that is not a relative equilibrium.
    NumericalError
        The integration failed.
    """
    validate_settings(perturbation, duration)
    check_duration(duration, float(froude_time(mass_properties(vehicle))))
    batch = classified_point(vehicle, motion)
    if vehicle.hydrodynamics is not None:
        from vehstab.simulation.forced import simulate_forced

        return simulate_forced(vehicle, motion, batch, perturbation, duration, seed, on_level_set)
    mp = mass_properties(vehicle)
    n = int(batch.model_dim[0])
    mu_e = batch.state[0, :n]
    scales, e_ref = state_scales(mp, n)
    tau = float(froude_time(mp))
    eig = batch.eigenvalues[0, :int(batch.n_eigenvalues[0])]
    growth = float(batch.growth_rate[0])
    verdict = VERDICT_BY_CODE[int(batch.verdict[0])].value
    unstable = verdict == "unstable"
    notes = []
    if perturbation is None:
        perturbation = default_perturbation(unstable)
        if unstable:
            notes.append(f"perturbation {perturbation:g}: the default for an unstable motion, which leaves a fit "
                         f"window of at least {FIT_TARGET_EFOLDS:g} e-folds below {FIT_UPPER:g} x deviation_scale")
    mu0 = initial_state(mu_e, scales, perturbation, np.random.default_rng(seed), on_level_set)
    if duration is None:
        excited = eig if unstable else excited_eigenvalues(mp, mu_e, mu0, scales)
        duration, why = default_duration(excited, growth, unstable, float(batch.growth_tol[0]), tau, perturbation)
        notes.append(f"duration {duration:.4g} s: {why}")
    run = perturbed_run(mp, mu0, mu_e, scales, duration, eig, unstable)
    traj = run.trajectory
    if traj.stopped_early:
        why = "beyond the linear regime" if unstable else f"over {AMPLIFICATION_BOUND:g} x the initial deviation"
        notes.append(f"stopped at t = {traj.time[-1]:.4g} s: the scaled deviation passed {run.stop:.3g}, {why}")
    if not on_level_set:
        notes.append("off the level set: the Casimirs differ from mu_e's, so the run follows a "
                     "neighbouring level set, whose equilibria may behave differently")
    fit = (fitted_growth_rate(traj.time, traj.deviation, run.deviation_scale, 1.0 / growth) if unstable
           else GrowthFit(None, None, ""))
    energy, cas = drifts(mp, traj, scales, float(e_ref))
    rates = unstable_rates(eig, float(batch.growth_tol[0]), growth)
    ok, why = consistency(verdict, run.max_amplification, fit.rate, rates, float(traj.time[-1]), fit.note)
    return run_result(motion, n, run, fit, verdict=verdict, growth=growth, duration=duration,
                      perturbation=perturbation, on_level_set=on_level_set, seed=seed, energy_drift=energy,
                      casimir_drifts=cas, consistent=ok, note=why, notes=notes)
