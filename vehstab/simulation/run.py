"""One simulated run, from ``classify`` to the ``SimulationResult``: the driver ``simulate``.

``simulate`` classifies the motion (``perturbed.classified_point``) and runs it against the
verdict of the vehicle's default layer: the ideal fluid itself (``perturbed.conservative_run``:
the defaults, the start, the integration and the evidence), a vehicle with hydrodynamics
through ``simulation.forced.simulate_forced``, and one with a controller through
``simulation.closed_loop.simulate_closed_loop``.  The drivers share ``simulation.perturbed``:
the integration with its stopping rule, and the result read off it.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.scaling import froude_time, state_scales
from vehstab.physics.vehicle import Vehicle
from vehstab.pipeline.scheduling import at_motion
from vehstab.simulation.closed_loop import simulate_closed_loop
from vehstab.simulation.forced import simulate_forced
from vehstab.simulation.perturbed import classified_point, conservative_run
from vehstab.simulation.result import SimulationResult
from vehstab.simulation.settings import check_duration, validate_settings
from vehstab.simulation.steps import check_steps
from vehstab.stability.layers import default_layer

Array = NDArray[np.float64]


def simulate(vehicle: Vehicle, motion: object, perturbation: float | None = None,
             duration: float | None = None, seed: int = 0, on_level_set: bool = True,
             steps: Mapping[str, float] | None = None) -> SimulationResult:
    """Simulate one steady motion from a random perturbation and compare with its verdict,
    the verdict of the vehicle's default layer (``stability.layers.default_layer``).

    A vehicle with a controller runs the closed loop against the closed-loop verdict
    (``simulation.closed_loop.simulate_closed_loop``); one with hydrodynamics (and no
    controller) the forced system against the dissipative verdict
    (``simulation.forced.simulate_forced``); any other the ideal fluid.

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
    steps
        Set-point steps at t = 0, {signal: step in the signal's SI unit}, for a vehicle whose
        controller's gains use the signal (``simulation.steps.check_steps``); the run
        then starts on the motion unless a perturbation is given.

    Raises
    ------
    ConfigError
        Bad perturbation or duration (at most ``MAX_DURATION_FROUDE`` Froude times, the cap of
        the default), or a step the controller cannot take.
    ModelError
        A batched vehicle or motion, or a motion that is not a relative equilibrium.
    NumericalError
        The integration failed.
    """
    validate_settings(perturbation, duration)
    vehicle = at_motion(vehicle, motion)
    check_duration(duration, float(froude_time(mass_properties(vehicle))))
    steps = check_steps(vehicle.control, steps, mass_properties(vehicle))
    layer = default_layer(vehicle).name
    batch = classified_point(vehicle, motion)
    if layer == "closed_loop":
        return simulate_closed_loop(vehicle, motion, batch, perturbation, duration, seed, on_level_set, steps)
    if layer == "dissipative":
        return simulate_forced(vehicle, motion, batch, perturbation, duration, seed, on_level_set)
    mp = mass_properties(vehicle)
    n = int(batch.model_dim[0])
    scales, e_ref = state_scales(mp, n)
    ideal = batch.ideal
    return conservative_run(mp, motion, n, batch.state[0, :n], scales, float(e_ref), float(froude_time(mp)),
                            ideal.spectrum.at(0), float(ideal.growth_rate[0]), float(ideal.growth_tol[0]),
                            ideal.verdict_at(0).value, perturbation, duration, seed, on_level_set)
