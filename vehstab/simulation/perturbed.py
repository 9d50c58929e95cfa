"""What the drivers share: the classified point, the perturbed run with its stopping rule,
the ``SimulationResult`` read off it, and the whole run of a conservative (Lie-Poisson)
system, so that every driver (``simulation.run.simulate``, ``simulation.forced.simulate_forced``
and ``simulation.closed_loop.simulate_closed_loop``) reports the same quantities the same way.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ModelError, NumericalError
from vehstab.physics import dynamics
from vehstab.physics.mass_properties import MassProperties
from vehstab.physics.vehicle import Vehicle
from vehstab.simulation.defaults import default_duration, default_perturbation, excited_eigenvalues, sample_count
from vehstab.simulation.evidence import GrowthFit, consistency, drifts, fitted_growth_rate, unstable_rates
from vehstab.simulation.integration import integrate
from vehstab.simulation.result import SimulationResult, Trajectory
from vehstab.simulation.settings import AMPLIFICATION_BOUND, FIT_TARGET_EFOLDS, FIT_UPPER, LINEAR_LIMIT, RTOL
from vehstab.simulation.start import initial_state
from vehstab.stability.results import BatchAnalysis

Array = NDArray[np.float64]


def classified_point(vehicle: Vehicle, motion: object) -> BatchAnalysis:
    """``classify`` of one (unbatched) vehicle and motion; a point that failed raises
    ModelError (its inputs) or NumericalError (the computation)."""
    from vehstab.pipeline.analysis import classify
    from vehstab.stability.results import NONFINITE_INPUT_ERROR

    if vehicle.batch_shape() != ():
        raise ModelError(f"simulate takes a single vehicle (got batch shape {vehicle.batch_shape()})")
    batch = classify(vehicle, motion)
    if len(batch) != 1:
        raise ModelError(f"simulate takes a single motion (got a batch of {len(batch)})")
    if batch.ideal.verdict_at(0) is None:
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
                  forcing: dynamics.Forcing | None = None, field: Callable[[Array], Array] | None = None,
                  rtol: float = RTOL, integrator: Callable[..., Any] | None = None) -> Run:
    """``integrate`` from mu0 over ``duration``, sampled by ``sample_count(eigenvalues)``.

    An unstable run stops at the end of the linear regime, LINEAR_LIMIT x deviation_scale;
    any other at the larger of that and 2 AMPLIFICATION_BOUND x the initial deviation.
    ``field`` is ``integrate``'s: the closed loop's right-hand side, on the state with its
    extra states appended (mu0, mu_e, scales with them); ``rtol`` the integrator's
    (``settings.decay_rtol`` for a decaying run); ``integrator`` replaces ``integrate`` (same
    arguments: the delayed closed loop's method of steps, ``simulation.delayed``).
    """
    reference = max(1.0, float(np.linalg.norm(mu_e / scales)))
    d0 = float(np.linalg.norm((mu0 - mu_e) / scales))
    stop = LINEAR_LIMIT * reference if unstable else max(LINEAR_LIMIT * reference, 2 * AMPLIFICATION_BOUND * d0)
    traj = (integrator or integrate)(mp, mu0, mu_e, scales, duration, sample_count(eigenvalues, duration), stop,
                                     forcing, field, eigenvalues, rtol)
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
        stopped_early=traj.stopped_early, notes=notes + ([traj.integrator] if traj.integrator else []),
        trajectory=traj, **layer)


def conservative_run(mp: MassProperties, motion: object, n: int, mu_e: Array, scales: Array, e_ref: float,
                     tau: float, eigenvalues: NDArray[np.complex128], growth: float, zero_tol: float, verdict: str,
                     perturbation: float | None, duration: float | None, seed: int, on_level_set: bool, *,
                     field: Callable[[Array], Array] | None = None, jacobian: Array | None = None,
                     energy_of: Callable[[Array], Array] | None = None, **layer: Any) -> SimulationResult:
    """The run of a Lie-Poisson system against its four-word verdict: the ideal fluid
    (``simulation.run``), or the shaped closed loop with its ``field``, ``jacobian`` at mu_e
    and conserved ``energy_of`` (H_c).  The defaults, the start on the Casimir level set, the
    growth fit, the drifts and the consistency are docs/simulate.md's; ``layer`` as
    ``run_result``'s."""
    unstable = verdict == "unstable"
    notes = []
    if perturbation is None:
        perturbation = default_perturbation(unstable)
        if unstable:
            notes.append(f"perturbation {perturbation:g}: the default for an unstable motion, which leaves a fit "
                         f"window of at least {FIT_TARGET_EFOLDS:g} e-folds below {FIT_UPPER:g} x deviation_scale")
    mu0 = initial_state(mu_e, scales, perturbation, np.random.default_rng(seed), on_level_set)
    if duration is None:
        excited = eigenvalues if unstable else excited_eigenvalues(mp, mu_e, mu0, scales, jacobian)
        duration, why = default_duration(excited, growth, unstable, zero_tol, tau, perturbation)
        notes.append(f"duration {duration:.4g} s: {why}")
    run = perturbed_run(mp, mu0, mu_e, scales, duration, eigenvalues, unstable, field=field)
    traj = run.trajectory
    if traj.stopped_early:
        why = "beyond the linear regime" if unstable else f"over {AMPLIFICATION_BOUND:g} x the initial deviation"
        notes.append(f"stopped at t = {traj.time[-1]:.4g} s: the scaled deviation passed {run.stop:.3g}, {why}")
    if not on_level_set:
        notes.append("off the level set: the Casimirs differ from mu_e's, so the run follows a "
                     "neighbouring level set, whose equilibria may behave differently")
    fit = (fitted_growth_rate(traj.time, traj.deviation, run.deviation_scale, 1.0 / growth) if unstable
           else GrowthFit(None, None, ""))
    energy, cas = drifts(mp, traj, scales, e_ref, energy_of)
    rates = unstable_rates(eigenvalues, zero_tol, growth)
    ok, why = consistency(verdict, run.max_amplification, fit.rate, rates, float(traj.time[-1]), fit.note)
    return run_result(motion, n, run, fit, verdict=verdict, growth=growth, duration=duration,
                      perturbation=perturbation, on_level_set=on_level_set, seed=seed, energy_drift=energy,
                      casimir_drifts=cas, consistent=ok, note=why, notes=notes, **layer)
