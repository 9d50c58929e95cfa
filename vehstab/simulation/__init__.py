"""Direct simulation: integrate the nonlinear equations from a perturbed steady motion.

The verdicts of ``vehstab.pipeline.analysis`` come from the linearisation and the energy-Casimir
test.  This package checks them against the full nonlinear Lie-Poisson equations
(Leonard 1997, eq. (14); ``dynamics.vector_field``): start at mu_e + delta, integrate with
DOP853, and watch the scaled deviation |mu(t) - mu_e|_d, where d are the coordinate scales
of ``stability.scaling.state_scales`` (Pi by m a^2/tau, P by m a/tau, Gamma by 1, with
tau = sqrt(a/g), a the largest semiaxis and m the mass).

A trajectory is evidence, not proof: it samples one initial condition over a finite time.
Pure numpy/scipy; ``scipy.integrate`` is imported inside ``integrate`` so that importing
this package stays cheap.

Where each part lives:

* ``settings``: the named settings (tolerances, defaults, bounds) and ``validate_settings``;
* ``result``: ``Trajectory`` and ``SimulationResult``, with its strict-JSON ``to_dict``;
* ``start``: the perturbed start, projected onto the Casimir level set (``initial_state``);
* ``integration``: ``integrate``, the DOP853 solve with its early stop;
* ``defaults``: perturbation, duration and sample count chosen from the spectrum;
* ``evidence``: the growth fit, the drifts and the consistency with the verdict;
* ``perturbed``: what the ideal and the forced run share: the classified point, the
  perturbed run with its stopping rule, and the result read off it;
* ``steps``: the set-point steps of a closed-loop run, their bounds and their responses;
* ``forced``: ``simulate_forced``, the run of a vehicle with hydrodynamics against the
  dissipative verdict;
* ``run``: the driver ``simulate``, which runs the ideal fluid itself or hands a vehicle
  with hydrodynamics to ``forced``.

The public names are re-exported here: ``from vehstab.simulation import simulate``.
"""

from vehstab.simulation.defaults import (default_duration, default_perturbation, excited_eigenvalues,
                                         sample_count, slowest_frequency)
from vehstab.simulation.evidence import GrowthFit, consistency, drifts, fitted_growth_rate, unstable_rates
from vehstab.simulation.integration import integrate
from vehstab.simulation.result import SCHEMA_VERSION, SimulationResult, Trajectory
from vehstab.simulation.perturbed import classified_point
from vehstab.simulation.run import simulate
from vehstab.simulation.settings import (AMPLIFICATION_BOUND, ATOL_FACTOR, DEFAULT_PERTURBATION,
                                         DISTINCT_RATE_RTOL, DURATION_MARGIN_EFOLDS, EXCITED_RTOL,
                                         FIT_LOWER_FACTOR, FIT_MIN_EFOLDS, FIT_MIN_SAMPLES, FIT_TARGET_EFOLDS,
                                         FIT_UPPER, GROWTH_MATCH_RTOL, LEVEL_SET_RTOL, LINEAR_LIMIT,
                                         MAX_DURATION_FROUDE, MAX_PERTURBATION, MAX_SAMPLES, MIN_SAMPLES,
                                         RTOL, SAMPLES_PER_PERIOD, STABLE_PERIODS, TRANSIENT_SWING,
                                         UNSTABLE_PERTURBATION, ZERO_SPECTRUM_FROUDE, validate_settings)
from vehstab.simulation.start import LEVEL_SET_PROJECTIONS, casimir_values, initial_state

__all__ = [
    # settings
    "AMPLIFICATION_BOUND", "ATOL_FACTOR", "DEFAULT_PERTURBATION", "DISTINCT_RATE_RTOL", "DURATION_MARGIN_EFOLDS",
    "EXCITED_RTOL", "FIT_LOWER_FACTOR", "FIT_MIN_EFOLDS", "FIT_MIN_SAMPLES", "FIT_TARGET_EFOLDS", "FIT_UPPER",
    "GROWTH_MATCH_RTOL", "LEVEL_SET_RTOL", "LINEAR_LIMIT", "MAX_DURATION_FROUDE", "MAX_PERTURBATION",
    "MAX_SAMPLES", "MIN_SAMPLES", "RTOL", "SAMPLES_PER_PERIOD", "STABLE_PERIODS", "TRANSIENT_SWING",
    "UNSTABLE_PERTURBATION", "ZERO_SPECTRUM_FROUDE", "validate_settings",
    # result
    "SCHEMA_VERSION", "SimulationResult", "Trajectory",
    # start
    "LEVEL_SET_PROJECTIONS", "casimir_values", "initial_state",
    # integration
    "integrate",
    # defaults
    "default_duration", "default_perturbation", "excited_eigenvalues", "sample_count", "slowest_frequency",
    # evidence
    "GrowthFit", "consistency", "drifts", "fitted_growth_rate", "unstable_rates",
    # run
    "classified_point", "simulate",
]
