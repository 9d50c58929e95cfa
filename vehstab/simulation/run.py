"""One simulated run, from ``classify`` to the ``SimulationResult``: the driver ``simulate``.

``simulate`` classifies the motion (``perturbed.classified_point``), picks the defaults,
draws the start, integrates and weighs the evidence against the verdict; a vehicle with
hydrodynamics goes to ``simulation.forced.simulate_forced`` instead.  The two drivers
share ``simulation.perturbed``: the integration with its stopping rule, and the result
read off it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.scaling import froude_time, state_scales
from vehstab.physics.vehicle import Vehicle
from vehstab.simulation.defaults import default_duration, default_perturbation, excited_eigenvalues
from vehstab.simulation.evidence import GrowthFit, consistency, drifts, fitted_growth_rate, unstable_rates
from vehstab.simulation.forced import simulate_forced
from vehstab.simulation.perturbed import classified_point, perturbed_run, run_result
from vehstab.simulation.result import SimulationResult
from vehstab.simulation.settings import (AMPLIFICATION_BOUND, FIT_TARGET_EFOLDS, FIT_UPPER, check_duration,
                                         validate_settings)
from vehstab.simulation.start import initial_state

Array = NDArray[np.float64]


def simulate(vehicle: Vehicle, motion: object, perturbation: float | None = None,
             duration: float | None = None, seed: int = 0, on_level_set: bool = True) -> SimulationResult:
    """Simulate one steady motion from a random perturbation and compare with its verdict.

    A vehicle with hydrodynamics runs the forced system against the dissipative verdict
    (``simulation.forced.simulate_forced``).

    Parameters
    ----------
    vehicle, motion
        A single (unbatched) vehicle and motion, as for ``vehstab.pipeline.analysis.classify``.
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
        return simulate_forced(vehicle, motion, batch, perturbation, duration, seed, on_level_set)
    mp = mass_properties(vehicle)
    n = int(batch.model_dim[0])
    mu_e = batch.state[0, :n]
    scales, e_ref = state_scales(mp, n)
    tau = float(froude_time(mp))
    ideal = batch.ideal
    eig = ideal.spectrum.at(0)
    growth = float(ideal.growth_rate[0])
    verdict = ideal.verdict_at(0).value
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
        duration, why = default_duration(excited, growth, unstable, float(ideal.growth_tol[0]), tau, perturbation)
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
    rates = unstable_rates(eig, float(ideal.growth_tol[0]), growth)
    ok, why = consistency(verdict, run.max_amplification, fit.rate, rates, float(traj.time[-1]), fit.note)
    return run_result(motion, n, run, fit, verdict=verdict, growth=growth, duration=duration,
                      perturbation=perturbation, on_level_set=on_level_set, seed=seed, energy_drift=energy,
                      casimir_drifts=cas, consistent=ok, note=why, notes=notes)
