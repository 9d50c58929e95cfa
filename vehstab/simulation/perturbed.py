"""What the ideal and the forced run share: the classified point, the perturbed run with its
stopping rule, and the ``SimulationResult`` read off it, so that both drivers
(``simulation.run.simulate`` and ``simulation.forced.simulate_forced``) report the same
quantities the same way.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ModelError, NumericalError
from vehstab.physics import dynamics
from vehstab.physics.mass_properties import MassProperties
from vehstab.physics.vehicle import Vehicle
from vehstab.simulation.defaults import sample_count
from vehstab.simulation.evidence import GrowthFit
from vehstab.simulation.integration import integrate
from vehstab.simulation.result import SimulationResult, Trajectory
from vehstab.simulation.settings import AMPLIFICATION_BOUND, LINEAR_LIMIT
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
