"""Direct simulation of the closed loop: the vehicle with its controller (``Vehicle.control``).

The run integrates the physical vehicle with its controller, ``physics.feedback.ClosedLoop``:
``dynamics.vector_field`` with its hydrodynamics and holding thrust, the shaping torque
T(mu) computed from the state, and the actuators driven by the law, each command clipped at
its actuator's ``limit`` (the linear analysis does not clip).  Never the shaped
Hamiltonian's gradient: the two agree (tests/test_closed_loop.py), which checks both.  The
extra states (heading psi, depth z, the integrators; ``Control.extra_states``) are appended
to the state, x = (mu, e); they start at their set-point 0 and count in the deviation
|x - x_e|_d with the closed-loop model's scales (1 rad, the length scale a, a signal's
scale times tau; ``stability.closed_loop.model.extra_scales``).

The run is compared with the closed-loop layer's verdict (``stability.closed_loop``):

* **conservative** (shaping, no hydrodynamics, no gains): the ideal run's rules
  (``perturbed.conservative_run``) with H_c = H + V + W in place of H: the start on the
  Casimir level set, the growth fit or the amplification bound.  H_c and the Casimirs are
  conserved and their drifts reported; H's change, the work of the shaping torque, is
  reported beside them (``hamiltonian_drift``).
* **forced** (hydrodynamics or gains): the forced run's rules (``simulation.forced``): the
  growth or decay rate against max Re(lambda) of the closed-loop spectrum; |Gamma|^2 is the
  conserved quantity.
* **a step** (``steps``, {signal: step}): the set-points step at t = 0 (the law's
  ``offset``).  The run starts on the motion (perturbed only when a perturbation is given)
  and its deviation is measured from x_ss, where the linear closed loop settles
  (``step_target``).  Each stepped signal's response is summarised (``step_summary``: final
  error, overshoot, 2 % settling time, peak command) and the consistency is its
  convergence: onto the new set-point with integral action on the signal, to a steady
  offset without (reported, not an inconsistency).

Delayed commands (``Actuator.delay``): the run from a perturbation integrates the loop by the
method of steps (``simulation.delayed``), against the delay equation's verdict; a step with
a delay is refused.

Every run reports, per actuator, its peak command, the law's peak demand and the fraction
of the run it spent saturated, and the peak shaping torque where there is shaping
(``command_summary``); a stable verdict with a saturated actuator says that the linear
verdict assumes no saturation.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Mapping, NamedTuple

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import NumericalError
from vehstab.physics import dynamics
from vehstab.physics.control import INTEGRAL_PREFIX, Control
from vehstab.physics.feedback import (ClosedLoop, Setpoint, shaping_energy, shaping_torque,
                                      shaping_torque_jacobian, signal_values)
from vehstab.physics.mass_properties import MassProperties, mass_properties
from vehstab.physics.scaling import froude_time, state_scales
from vehstab.physics.vehicle import Vehicle
from vehstab.simulation.evidence import GrowthFit
from vehstab.simulation.forced import (forced_consistency, forced_fit, forced_plan, forced_start, run_rtol,
                                       work_and_sphere)
from vehstab.simulation.perturbed import Run, conservative_run, perturbed_run, run_result
from vehstab.simulation.result import ClosedLoopRun, SimulationResult
from vehstab.simulation.settings import MAX_DURATION_FROUDE
from vehstab.simulation.steps import (check_step_resolution, check_steps, display, display_unit, step_duration,
                                      step_summary, step_target)
from vehstab.simulation.defaults import default_perturbation
from vehstab.stability.closed_loop.layer import ClosedLoopResult, loop_states
from vehstab.stability.closed_loop.model import extra_scales, linear_model
from vehstab.stability.dissipative.smoothness import points_nu
from vehstab.stability.results import BatchAnalysis

Array = NDArray[np.float64]
STABLE_VERDICTS = ("asymptotically_stable", "lyapunov_stable", "spectrally_stable")
WORK_NOTE = ("energy_drift is the change of H, the work of the forces, the actuators and the shaping torque (not "
             "an integration error); only |Gamma|^2 is conserved by the forced closed loop")


# --------------------------------------------------------------------------- the loop of one motion

class Loop(NamedTuple):
    """A motion's closed loop as the run integrates it (SI units): the layer's result, the
    model dimension n (6 or 9), the motion mu_e (n,), the law's set-point, the holding
    thrust (6,), the scales of x = (mu, extra) (n + k,) and the energy scale."""

    result: ClosedLoopResult
    control: Control
    mp: MassProperties
    n: int
    mu_e: Array
    setpoint: Setpoint
    thrust: Array
    scales: Array
    e_ref: float

    @property
    def k(self) -> int:
        return len(self.control.extra_states)

    @property
    def x_e(self) -> Array:
        return np.concatenate([self.mu_e, np.zeros(self.k)])

    @property
    def verdict(self) -> str:
        return self.result.verdict_at(0).value


def motion_loop(vehicle: Vehicle, motion: object, batch: BatchAnalysis) -> Loop:
    """The closed loop at the classified motion (``perturbed.classified_point``)."""
    layer = batch.layers["closed_loop"]
    if layer.verdict_at(0) is None:
        raise NumericalError(f"{motion.name}: the closed-loop layer failed (non-finite closed-loop linearisation)")
    control = vehicle.control
    mp = mass_properties(vehicle)
    n = int(layer.model_dim[0])
    mu_e = loop_states(batch.points, layer.model_dim)[0, :n]
    k = len(control.extra_states)
    setpoint = Setpoint(mu_e, signal_values(mp, mu_e, np.zeros(k), control))
    d, e_ref = state_scales(mp, n)
    scales = np.concatenate([d, extra_scales(mp, control.extra_states)])
    return Loop(layer, control, mp, n, mu_e, setpoint, np.asarray(layer.thrust[0], float), scales, float(e_ref))


def loop_of(vehicle: Vehicle, loop: Loop, steps: Mapping[str, float] | None = None,
            saturate: bool = True) -> ClosedLoop:
    """The ``ClosedLoop`` a run integrates: stepped by ``steps``, clipped with ``saturate``."""
    return ClosedLoop(loop.mp, loop.control, vehicle.hydrodynamics, vehicle.fluid_density, loop.thrust,
                      loop.setpoint, dict(steps) if steps else None, saturate)


def state_field(closed: ClosedLoop) -> Callable[[Array], Array]:
    """x_dot(x) of x = (mu, extra), the right-hand side ``integrate`` takes as ``field``."""
    return lambda x: closed.state_rates(x)[0]


# --------------------------------------------------------------------------- commands

def command_summary(closed: ClosedLoop, control: Control, time: Array, states: Array,
                    n: int) -> tuple[list[dict[str, Any]], Array, Array, float | None]:
    """Per actuator: the peak applied |command| and the law's peak |demand| (deg for fins,
    N m for torques), its limit, and the fraction of the run it spent saturated (demand
    beyond the limit; each sample weighted by the time to the next); the applied commands
    and demands (K, n_actuators) in SI; and the peak shaping torque |T| (N m) or None."""
    mu, extra = states[:, :n], states[:, n:]
    values = closed.values(mu, extra)
    demand = closed.law(values, saturate=False)
    applied = closed.applied(values, closed.law(values, saturate=True), saturate=True)
    span = float(time[-1] - time[0])
    weights = np.append(np.diff(time), 0.0) / span if span > 0 else np.full(time.size, 1.0 / time.size)
    rows = []
    servo_rates = closed.servo_rates(mu, extra) if closed.rate_limits else None
    for j, act in enumerate(control.actuators):
        fin = act.kind == "fin"
        # Degrees to 12 digits: a 30 deg limit comes back from radians as 29.999999999999996.
        show = (lambda x: float(f"{math.degrees(x):.12g}")) if fin else float   # noqa: E731
        saturated = np.abs(demand[:, j]) > (np.inf if act.limit is None else act.limit)
        rows.append({"actuator": act.name, "kind": act.kind, "unit": "deg" if fin else "N m",
                     "limit": None if act.limit is None else show(float(act.limit)),
                     "peak_command": show(float(np.max(np.abs(applied[:, j])))),
                     "peak_demand": show(float(np.max(np.abs(demand[:, j])))),
                     "saturated_fraction": float(np.sum(weights[saturated]))})
        if servo_rates is not None and j in closed.rate_limits:
            column = [a for a, _, _ in closed.servos].index(j)
            limited = np.abs(servo_rates[:, column]) > closed.rate_limits[j]
            rows[-1]["rate_limit"] = show(closed.rate_limits[j])
            rows[-1]["peak_rate_demand"] = show(float(np.max(np.abs(servo_rates[:, column]))))
            rows[-1]["rate_limited_fraction"] = float(np.sum(weights[limited]))
    torque = None
    if control.shaping is not None:
        torque = float(np.max(np.linalg.norm(shaping_torque(control.shaping, mu), axis=-1)))
    return rows, applied, demand, torque


def _rate_note(verdict: str, rows: list[dict[str, Any]]) -> list[str]:
    hit = [r for r in rows if r.get("rate_limited_fraction", 0) > 0]
    if not hit:
        return []
    which = ", ".join(f"{r['actuator']} {100 * r['rate_limited_fraction']:.3g}% of the run (rate demand up to "
                      f"{r['peak_rate_demand']:.4g} {r['unit']}/s, limit {r['rate_limit']:.4g} {r['unit']}/s)"
                      for r in hit)
    return [f"rate-limited: {which}; the {verdict} verdict and the margins are the linear closed loop's, which "
            "has no rate limit"]


def _saturation_note(verdict: str, rows: list[dict[str, Any]]) -> list[str]:
    hit = [r for r in rows if r["saturated_fraction"] > 0]
    if not hit or verdict not in STABLE_VERDICTS:
        return []
    which = ", ".join(f"{r['actuator']} {100 * r['saturated_fraction']:.3g}% of the run (demand up to "
                      f"{r['peak_demand']:.4g} {r['unit']}, limit {r['limit']:.4g} {r['unit']})" for r in hit)
    return [f"saturated: {which}; the {verdict} verdict is the linear closed loop's, which assumes no saturation"]


# --------------------------------------------------------------------------- the run

def simulate_closed_loop(vehicle: Vehicle, motion: object, batch: BatchAnalysis, perturbation: float | None = None,
                         duration: float | None = None, seed: int = 0, on_level_set: bool = True,
                         steps: Mapping[str, float] | None = None) -> SimulationResult:
    """Simulate the closed loop from a perturbed steady motion, or its response to set-point
    ``steps``, and compare with the closed-loop verdict (module docstring).  ``batch`` is the
    motion's ``perturbed.classified_point``; the other parameters as ``simulation.simulate``
    (``steps`` checked by ``check_steps``)."""
    loop = motion_loop(vehicle, motion, batch)
    steps = check_steps(vehicle.control, steps, loop.mp)
    closed = loop_of(vehicle, loop, steps)
    field = state_field(closed)
    tau = float(froude_time(loop.mp))
    layer = loop.result
    eig, growth, zero_tol = layer.spectrum.at(0), float(layer.growth_rate[0]), float(layer.growth_tol[0])
    thrust = tuple(float(x) for x in loop.thrust)
    shaping = loop.control.shaping
    extra: dict[str, Any] = {}
    if bool(layer.conservative[0]):
        jac = dynamics.jacobian(loop.mp, loop.mu_e)
        energy_of = None
        if shaping is not None:
            jac[0:3, :] += shaping_torque_jacobian(shaping, loop.mu_e)

            def energy_of(mu: Array) -> Array:
                return dynamics.hamiltonian(loop.mp, mu) + shaping_energy(shaping, mu)
        result = conservative_run(loop.mp, motion, loop.n, loop.mu_e, loop.scales, loop.e_ref, tau, eig, growth,
                                  zero_tol, loop.verdict, perturbation, duration, seed, on_level_set, field=field,
                                  jacobian=jac, energy_of=energy_of, layer="closed_loop", thrust=thrust)
        h = dynamics.hamiltonian(loop.mp, result.trajectory.state[:, :loop.n])
        extra["hamiltonian_drift"] = float(np.max(np.abs(h - h[0])) / max(abs(float(h[0])), loop.e_ref))
        notes = ["closed loop, conservative: the physical field plus the shaping torque T = P x K P + Gamma x grad W "
                 "computed from the state; energy_drift is that of the shaped Hamiltonian H_c = H + V + W, which "
                 "the loop conserves with the Casimirs; H itself changes by hamiltonian_drift, the torque's work"]
    elif steps:
        result, notes, extra = _step_run(vehicle, motion, batch, loop, closed, field, steps, perturbation,
                                         duration, seed, on_level_set, tau, eig, growth, zero_tol, thrust)
    else:
        result, notes = _forced_run(motion, loop, field, perturbation, duration, seed, on_level_set, tau, eig,
                                    growth, zero_tol, thrust, _delayed_integrator(closed, loop))
    traj = result.trajectory
    rows, applied, demand, torque = command_summary(closed, loop.control, traj.time, traj.state, loop.n)
    summary = {"verdict": loop.verdict, "case": "conservative" if bool(layer.conservative[0]) else "forced",
               "extra_states": list(loop.control.extra_states),
               "extra_state_units": loop.control.extra_state_units(),
               "energy": "H_c = H + V + W" if bool(layer.conservative[0]) and shaping is not None else "H",
               "hamiltonian_drift": extra.get("hamiltonian_drift"), "commands": rows,
               "shaping_torque_peak": torque, "steps": extra.get("steps", [])}
    record = ClosedLoopRun(summary, tuple((a.name, a.kind, a.limit) for a in loop.control.actuators), applied, demand,
                           extra.get("responses", {}), extra.get("targets", {}))
    notes = notes + list(result.notes) + _saturation_note(loop.verdict, rows) + _rate_note(loop.verdict, rows)
    return dataclasses.replace(result, notes=notes, closed_loop=record)


def _what(loop: Loop, thrust: tuple[float, ...]) -> str:
    parts = []
    if loop.control.shaping is not None:
        parts.append("the shaping torque computed from the state")
    if loop.control.gains:
        parts.append("the actuators driven by the law (commands clipped at their limits)")
    return (f"closed loop: the physical field with its forces and the holding thrust (X, Y, Z, K, M, N) = "
            f"({', '.join(f'{x:.4g}' for x in thrust)}), {' and '.join(parts) or 'no controller action'}; "
            "compared with the closed-loop verdict")


def _forced_run(motion: object, loop: Loop, field: Callable[[Array], Array], perturbation: float | None,
                duration: float | None, seed: int, on_level_set: bool, tau: float, eig: NDArray[np.complex128],
                sigma: float, zero_tol: float, thrust: tuple[float, ...],
                integrator: Callable[..., Any] | None = None) -> tuple[SimulationResult, list[str]]:
    """The forced closed loop from a perturbed motion, by the forced run's rules (``integrator``:
    the delayed loop's, ``_delayed_integrator``)."""
    verdict = loop.verdict
    notes = [_what(loop, thrust)]
    perturbation = default_perturbation(verdict == "unstable") if perturbation is None else perturbation
    mu0 = forced_start(loop.mu_e, loop.scales[:loop.n], perturbation, seed, on_level_set)
    settle, window, why = forced_plan(eig, sigma, zero_tol, verdict, tau, perturbation)
    if duration is None:
        duration = min(window, MAX_DURATION_FROUDE * tau)
        notes.append(f"duration {duration:.4g} s: {why}")
    x0 = np.concatenate([mu0, np.zeros(loop.k)])
    run = perturbed_run(loop.mp, x0, loop.x_e, loop.scales, duration, eig, verdict == "unstable", field=field,
                        rtol=run_rtol(verdict, perturbation), integrator=integrator)
    _stopped(run, notes)
    fit = forced_fit(run, eig, sigma, zero_tol, verdict, settle)
    ok, why = forced_consistency(verdict, fit.rate, sigma, fit.note, run.max_amplification)
    energy, gamma = work_and_sphere(loop.mp, run.trajectory.state, loop.n, loop.e_ref)
    notes.append(WORK_NOTE)
    return run_result(motion, loop.n, run, fit, verdict=verdict, growth=sigma, duration=duration,
                      perturbation=perturbation, on_level_set=on_level_set, seed=seed, energy_drift=energy,
                      casimir_drifts=gamma, consistent=ok, note=why, notes=[], layer="closed_loop",
                      thrust=thrust), notes


def _delayed_integrator(closed: ClosedLoop, loop: Loop, before: Array | None = None) -> Callable[..., Any] | None:
    """``integrate``'s stand-in for a loop with delayed commands (``simulation.delayed``), None
    without delays.  The verdict it is compared with is the delay equation's (its rightmost
    roots are the layer's spectrum), so the fitted rate checks the delayed linear loop."""
    delays = {j: float(a.delay) for j, a in enumerate(loop.control.actuators) if a.delayed}
    if not delays:
        return None
    from vehstab.simulation.delayed import integrate_delayed

    def run(mp, x0, x_e, scales, duration, n_samples, stop, _forcing, _field, _eigenvalues, rtol):
        return integrate_delayed(mp, closed, loop.n, delays, x0, x_e, scales, duration, n_samples, stop, rtol,
                                 before)
    return run


def _stopped(run: Run, notes: list[str]) -> None:
    traj = run.trajectory
    if traj.stopped_early:
        notes.append(f"stopped at t = {traj.time[-1]:.4g} s: the scaled deviation passed {run.stop:.3g}")


def _step_run(vehicle: Vehicle, motion: object, batch: BatchAnalysis, loop: Loop, closed: ClosedLoop,
              field: Callable[[Array], Array], steps: dict[str, float], perturbation: float | None,
              duration: float | None, seed: int, on_level_set: bool, tau: float, eig: NDArray[np.complex128],
              sigma: float, zero_tol: float,
              thrust: tuple[float, ...]) -> tuple[SimulationResult, list[str], dict[str, Any]]:
    """The response to set-point steps, from the motion (or a perturbation of it when one
    is given), its deviation measured from x_ss (module docstring)."""
    verdict = loop.verdict
    check_step_resolution(steps, loop.mp, max(1.0, float(np.linalg.norm(loop.x_e / loop.scales))))
    rho = np.atleast_1d(np.asarray(vehicle.fluid_density, dtype=float))
    model = linear_model(batch.points.mp, loop.mu_e[None, :], loop.control, vehicle.hydrodynamics, rho,
                         points_nu(batch.points))
    target = step_target(model, steps)
    x_target = loop.x_e + target.dx
    listed = ", ".join(f"{name} by {display(name, v):.4g} {display_unit(name)}" for name, v in steps.items())
    notes = [_what(loop, thrust), f"step: the set-point of {listed} at t = 0; the deviation is measured from where "
             "the linear closed loop settles"]
    if perturbation is None:
        x0, used = loop.x_e, 0.0
        notes.append("start: on the motion (no perturbation with a step unless one is given)")
    else:
        x0 = np.concatenate([forced_start(loop.mu_e, loop.scales[:loop.n], perturbation, seed, on_level_set),
                             np.zeros(loop.k)])
        used = perturbation
    reference = max(1.0, float(np.linalg.norm(x_target / loop.scales)))
    d0 = float(np.linalg.norm((x0 - x_target) / loop.scales))
    if duration is None:
        duration, why = step_duration(target, verdict, eig, sigma, zero_tol, tau, d0 / reference)
        notes.append(f"duration {duration:.4g} s: {why}")
    # A delayed actuator receives the step T late: until then, the command the law gave
    # before the step (its own, at the start, without the new set-point).
    unstepped = loop_of(vehicle, loop, {})
    before = unstepped.law(unstepped.values(x0[:loop.n], x0[loop.n:]))
    run = perturbed_run(loop.mp, x0, x_target, loop.scales, duration, eig, verdict == "unstable", field=field,
                        integrator=_delayed_integrator(closed, loop, before))
    _stopped(run, notes)
    traj = run.trajectory
    values = closed.values(traj.state[:, :loop.n], traj.state[:, loop.n:])
    steady = closed.values(loop.mu_e, np.zeros(loop.k))
    applied = closed.law(values, saturate=True)
    summaries, responses, targets, verdicts = [], {}, {}, []
    for name, step in steps.items():
        response = values[:, closed.names.index(name)]
        goal = float(steady[closed.names.index(name)]) + step
        users = sorted({g.actuator for g in loop.control.gains if g.signal in (name, INTEGRAL_PREFIX + name)})
        peaks = {}
        for j in users:
            act = loop.control.actuators[j]
            peak = float(np.max(np.abs(applied[:, j])))
            peaks[act.name] = math.degrees(peak) if act.kind == "fin" else peak
        integral = INTEGRAL_PREFIX + name in loop.control.signals
        summary, ok, why = step_summary(name, traj.time, response, goal, step, integral, peaks)
        summaries.append(summary)
        responses[name], targets[name] = response, goal
        verdicts.append((ok, why))
    if verdict == "asymptotically_stable":
        ok = all(v[0] for v in verdicts)
        why = "; ".join(v[1] for v in verdicts)
    else:
        ok, why = True, (f"verdict {verdict}: a step on a loop that is not asymptotically stable is reported only "
                         "(the run without --step tests the verdict); " + "; ".join(v[1] for v in verdicts))
    energy, gamma = work_and_sphere(loop.mp, traj.state, loop.n, loop.e_ref)
    notes.append(WORK_NOTE)
    result = run_result(motion, loop.n, run, GrowthFit(None, None, ""), verdict=verdict, growth=sigma,
                        duration=duration, perturbation=used, on_level_set=on_level_set, seed=seed,
                        energy_drift=energy, casimir_drifts=gamma, consistent=ok, note=why, notes=[],
                        layer="closed_loop", thrust=thrust)
    return result, notes, {"steps": summaries, "responses": responses, "targets": targets}
