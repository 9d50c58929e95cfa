"""Direct simulation of the forced system: damping, fins and the holding thrust.

For a vehicle with ``hydrodynamics`` the run integrates (docs/physics.md, "Hydrodynamic
forces, fins and thrust")

    Pi_dot = Pi x Omega + P x v - m g l Gamma x e3 + tau(nu) + tau_c,
    P_dot = P x Omega + f(nu) + f_c,    Gamma_dot = Gamma x Omega,

through ``dynamics.vector_field(mp, mu, Forcing(hydro, rho, thrust))``, the code whose
Jacobian gives the dissipative spectrum; (tau_c, f_c) = -F(nu_e) is the body-fixed thrust
that holds the steady motion.  The run is compared with the *dissipative* verdict:

* ``unstable``: the growth rate fitted over the linear window (``simulation.
  fitted_growth_rate``) must match max Re(lambda) to ``GROWTH_MATCH_RTOL``;
* ``asymptotically_stable``: the deviation must decay at sigma = max Re(lambda) < 0.  The
  fit waits ``SETTLE_EFOLDS`` e-folds of the gap to the next decay rate, so that the
  faster modes have died out, then fits log|mu - mu_e|_d over ``DECAY_FIT_EFOLDS``
  e-folds of the slowest mode (over the peaks of the deviation when that mode oscillates);
  the slope must match sigma to ``GROWTH_MATCH_RTOL``;
* ``inconclusive``: reported only.

Only |Gamma|^2 is conserved (the forces do work), so it is the conservation check; the
energy's change is reported as what it is, the work of damping and thrust.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import NumericalError
from vehstab.physics import dynamics
from vehstab.physics.mass_properties import MassProperties, mass_properties
from vehstab.physics.scaling import froude_time, state_scales
from vehstab.physics.vehicle import Vehicle
from vehstab.simulation.defaults import default_duration, default_perturbation
from vehstab.simulation.evidence import GrowthFit, fitted_growth_rate
from vehstab.simulation.perturbed import Run, perturbed_run, run_result
from vehstab.simulation.result import SimulationResult
from vehstab.simulation.settings import (DECAY_FLOOR_FACTOR, DEFAULT_PERTURBATION, FIT_MIN_SAMPLES,
                                         GROWTH_MATCH_RTOL, MAX_DURATION_FROUDE, RTOL, decay_rtol)
from vehstab.simulation.start import initial_state
from vehstab.stability.results import BatchAnalysis

Array = NDArray[np.float64]
SETTLE_EFOLDS = 6.0        # faster modes decay by e^-6 relative to the slowest before the fit
DECAY_FIT_EFOLDS = 3.0     # the fit window spans this many e-folds of the slowest mode
MAX_TOTAL_EFOLDS = 15.0    # the slowest mode decays by at most e^-15 over the run (round-off floor)
WORK_NOTE = ("energy_drift is the change of H, the work of damping and thrust (not an integration error); "
             "only |Gamma|^2 is conserved by the forced system")


def forced_start(mu_e: Array, scales: Array, perturbation: float, seed: int, on_sphere: bool) -> Array:
    """``simulation.initial_state`` off the Casimir level set (the forces do not keep it);
    in 9-D Gamma is put back on the sphere |Gamma| = |Gamma_e|, the forced system's only
    invariant, when asked."""
    mu0 = initial_state(mu_e, scales, perturbation, np.random.default_rng(seed), on_level_set=False)
    if on_sphere and mu0.shape[-1] == 9:
        mu0[6:9] *= np.linalg.norm(mu_e[6:9]) / np.linalg.norm(mu0[6:9])
    return mu0


def decay_window(eigenvalues: NDArray[np.complex128], zero_tol: float,
                 perturbation: float = DEFAULT_PERTURBATION) -> tuple[float, float, str]:
    """(settle time, duration) in s for a stable run, and a note saying how they were chosen.

    sigma_1 = -max Re(lambda); sigma_2 the next distinct decay rate.  Settle for
    SETTLE_EFOLDS / (sigma_2 - sigma_1), then fit over DECAY_FIT_EFOLDS / sigma_1; the
    settle time is capped so that the slowest mode decays by at most e^-E, E =
    min(MAX_TOTAL_EFOLDS, ln(perturbation / (DECAY_FLOOR_FACTOR x decay_rtol(perturbation)))):
    the deviation stays above the integrator's floor (15 at the default perturbation).
    """
    total = min(MAX_TOTAL_EFOLDS, math.log(perturbation / (DECAY_FLOOR_FACTOR * decay_rtol(perturbation))))
    rates = np.unique(np.round(-eigenvalues.real / zero_tol)) * zero_tol
    sigma1 = float(rates[0])
    faster = rates[rates > sigma1 + zero_tol]
    settle = SETTLE_EFOLDS / float(faster[0] - sigma1) if faster.size else 0.0
    cap = max(0.0, total - DECAY_FIT_EFOLDS) / sigma1
    note = (f"settle {SETTLE_EFOLDS:g} e-folds of the gap to the next decay rate "
            f"({float(faster[0]) if faster.size else math.nan:.4g} 1/s), then fit {DECAY_FIT_EFOLDS:g} e-folds "
            f"of the slowest, {sigma1:.4g} 1/s")
    if settle > cap:
        settle, note = cap, note + f" (settling capped at {cap:.4g} s: the fit may see a mixture of modes)"
    return settle, settle + DECAY_FIT_EFOLDS / sigma1, note


def fitted_decay_rate(time: Array, deviation: Array, settle: float, oscillating: bool) -> GrowthFit:
    """Least-squares slope of log(deviation) over t >= settle (1/s; negative for a decay),
    over the local maxima of the deviation when the slowest mode oscillates."""
    keep = time >= settle
    t, y = time[keep], np.log(deviation[keep])
    if oscillating:
        peaks = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
        t, y = t[peaks], y[peaks]
    if t.size < (3 if oscillating else FIT_MIN_SAMPLES):
        return GrowthFit(None, None, f"too few samples after t = {settle:.4g} s to fit a decay")
    slope = float(np.polyfit(t, y, 1)[0])
    what = "peaks of the deviation" if oscillating else "deviation"
    return GrowthFit(slope, (float(t[0]), float(t[-1])),
                     f"fitted over the {what} for t in [{t[0]:.4g}, {t[-1]:.4g}] s")


def forced_consistency(verdict: str, fitted: float | None, sigma: float, fit_note: str,
                       amplification: float) -> tuple[bool, str]:
    """The run against a forced verdict, the dissipative or the closed loop's (module docstring)."""
    if verdict == "inconclusive":
        return True, (f"verdict inconclusive: reported only (amplification {amplification:.4g}); a mode with "
                      "no damping has no simulation test")
    if fitted is None:
        return False, f"no fit: {fit_note}"
    ok = abs(fitted - sigma) <= GROWTH_MATCH_RTOL * abs(sigma)
    word = "growth" if verdict == "unstable" else "decay"
    return ok, (f"fitted {word} rate {fitted:.4g} 1/s vs spectral max Re λ {sigma:.4g} 1/s "
                f"({'within' if ok else 'NOT within'} {GROWTH_MATCH_RTOL:.0%}); {fit_note}")


def forced_plan(eigenvalues: NDArray[np.complex128], sigma: float, zero_tol: float, verdict: str, tau: float,
                perturbation: float) -> tuple[float, float, str]:
    """(settle time, default duration, why) of a forced run: ``decay_window`` when it is
    asymptotically stable, else ``default_duration`` (no settling)."""
    if verdict == "asymptotically_stable":
        return decay_window(eigenvalues, zero_tol, perturbation)
    return (0.0,) + default_duration(eigenvalues, sigma, verdict == "unstable", zero_tol, tau, perturbation)


def run_rtol(verdict: str, perturbation: float) -> float:
    """The integrator's rtol for a forced run: ``decay_rtol`` for a decaying one, else RTOL."""
    return decay_rtol(perturbation) if verdict == "asymptotically_stable" else RTOL


def forced_fit(run: Run, eigenvalues: NDArray[np.complex128], sigma: float, zero_tol: float, verdict: str,
               settle: float) -> GrowthFit:
    """The growth fit of an unstable forced run, the decay fit of an asymptotically stable
    one (over the peaks when the slowest mode oscillates), none otherwise."""
    traj = run.trajectory
    if verdict == "unstable":
        return fitted_growth_rate(traj.time, traj.deviation, run.deviation_scale, 1.0 / sigma)
    if verdict == "asymptotically_stable":
        slowest = eigenvalues[np.argmax(eigenvalues.real)]
        return fitted_decay_rate(traj.time, traj.deviation, settle, abs(slowest.imag) > zero_tol)
    return GrowthFit(None, None, "")


def work_and_sphere(mp: MassProperties, states: Array, n: int, e_ref: float) -> tuple[float, dict[str, float]]:
    """The relative change of H along a forced run (the work of the forces, not an
    integration error) and the drift of |Gamma|^2, its one invariant in 9-D."""
    h = dynamics.hamiltonian(mp, states[:, :n])
    energy = float(np.max(np.abs(h - h[0])) / max(abs(float(h[0])), float(e_ref)))
    gamma = {} if n == 6 else {"|Gamma|^2": float(np.max(np.abs(np.sum(states[:, 6:9] ** 2, axis=-1)
                                                                 - np.sum(states[0, 6:9] ** 2))))}
    return energy, gamma


def simulate_forced(vehicle: Vehicle, motion: object, batch: BatchAnalysis, perturbation: float | None = None,
                    duration: float | None = None, seed: int = 0, on_level_set: bool = True) -> SimulationResult:
    """Simulate the forced system from a perturbed steady motion; compare with the
    dissipative verdict (module docstring).  ``batch`` is the motion's
    ``simulation.perturbed.classified_point``; the other parameters as ``simulation.simulate``;
    ``on_level_set`` keeps |Gamma| = 1, the forced system's only invariant."""
    d = batch.dissipative
    if d.verdict_at(0) is None:
        raise NumericalError(f"{motion.name}: the dissipative layer failed (non-finite forced linearisation)")
    mp = mass_properties(vehicle)
    n = int(batch.model_dim[0])
    mu_e = batch.state[0, :n]
    scales, e_ref = state_scales(mp, n)
    eig = d.spectrum.at(0)
    sigma, zero_tol = float(d.growth_rate[0]), float(d.growth_tol[0])
    verdict = d.verdict_at(0).value
    unstable = verdict == "unstable"
    forcing = dynamics.Forcing(vehicle.hydrodynamics, vehicle.fluid_density, d.thrust[0])
    notes = ["forced system: damping, fins and the body-fixed holding thrust "
             f"(X, Y, Z, K, M, N) = ({', '.join(f'{x:.4g}' for x in d.thrust[0])}); compared with the "
             "dissipative verdict"]
    perturbation = default_perturbation(unstable) if perturbation is None else perturbation
    mu0 = forced_start(mu_e, scales, perturbation, seed, on_level_set)
    settle, window, why = forced_plan(eig, sigma, zero_tol, verdict, float(froude_time(mp)), perturbation)
    if duration is None:
        duration = min(window, MAX_DURATION_FROUDE * float(froude_time(mp)))
        notes.append(f"duration {duration:.4g} s: {why}")
    run = perturbed_run(mp, mu0, mu_e, scales, duration, eig, unstable, forcing, rtol=run_rtol(verdict, perturbation))
    fit = forced_fit(run, eig, sigma, zero_tol, verdict, settle)
    ok, why = forced_consistency(verdict, fit.rate, sigma, fit.note, run.max_amplification)
    energy, gamma = work_and_sphere(mp, run.trajectory.state, n, float(e_ref))
    notes.append(WORK_NOTE)
    return run_result(motion, n, run, fit, verdict=verdict, growth=sigma, duration=duration,
                      perturbation=perturbation, on_level_set=on_level_set, seed=seed, energy_drift=energy,
                      casimir_drifts=gamma, consistent=ok, note=why, notes=notes, layer="dissipative",
                      thrust=tuple(float(x) for x in d.thrust[0]))
