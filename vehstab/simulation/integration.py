"""The integration itself: DOP853 on the nonlinear Lie-Poisson equations, with early stop.

``integrate`` is the one place the ODE solver is called, for the ideal and the forced
run alike; its tolerances are ``settings.RTOL`` and ``settings.ATOL_FACTOR``.  A stiff
linearisation (``integration_method``: a mode that decays so fast that DOP853's stability,
not its accuracy, would set the step) is integrated by LSODA instead, whose BDF steps are
not bounded by that mode.
``scipy.integrate`` is imported inside it, so that importing ``vehstab.simulation``
stays cheap.
"""

from __future__ import annotations

import contextvars
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import NumericalError
from vehstab.physics import dynamics
from vehstab.physics.mass_properties import MassProperties
from vehstab.simulation.result import Trajectory
from vehstab.simulation.settings import ATOL_FACTOR, EXPLICIT_STABILITY, RTOL, STIFF_RATIO

Array = NDArray[np.float64]

# Called with the fraction of the run integrated so far (0..1) while a run is in progress,
# when the caller set one (the CLI's progress bar); ``reporting_progress`` sets it.
PROGRESS: contextvars.ContextVar[Callable[[float], None] | None] = contextvars.ContextVar("progress", default=None)


def integration_method(eigenvalues: NDArray[np.complex128], duration: float) -> tuple[str, str]:
    """The solver of a run over ``duration`` (s) near a linearisation with ``eigenvalues``
    (1/s), and the note that says why when it is not DOP853.

    DOP853 is explicit: its step h must keep h |Re lambda| within its stability interval,
    about EXPLICIT_STABILITY, for the fastest decaying mode, however little that mode
    matters to the run.  With s = max(-Re lambda) x duration above STIFF_RATIO (more than
    STIFF_RATIO / EXPLICIT_STABILITY steps for stability alone; the example configs stay
    below 6e4 even at the longest default duration), the loop is stiff: LSODA then
    integrates it, switching to BDF, whose step follows the slow modes.
    """
    finite = eigenvalues[np.isfinite(eigenvalues)]
    fastest = float(np.max(-finite.real)) if finite.size else 0.0
    ratio = fastest * duration
    if not ratio > STIFF_RATIO:
        return "DOP853", ""
    return "LSODA", (f"stiff loop: its fastest mode decays at {fastest:.4g} 1/s, {ratio:.3g} e-folds over the "
                     f"{duration:.4g} s run, so DOP853 would need about {ratio / EXPLICIT_STABILITY:.2g} steps for "
                     "stability alone; integrated by LSODA (BDF while stiff) with the same tolerances")


def integrate(mp: MassProperties, mu0: Array, mu_e: Array, scales: Array, duration: float,
              n_samples: int, stop_deviation: float, forcing: dynamics.Forcing | None = None,
              field: Callable[[Array], Array] | None = None,
              eigenvalues: NDArray[np.complex128] | None = None, rtol: float = RTOL) -> Trajectory:
    """DOP853 from mu0 over [0, duration] (rtol, RTOL by default; atol ATOL_FACTOR * d), sampled on a
    uniform grid; stops early when |mu - mu_e|_d exceeds ``stop_deviation``.

    The right-hand side is ``dynamics.vector_field(mp, mu, forcing)``, the same code as the
    analysis' residual and (through ``dynamics.jacobian``) its linearisation; ``forcing``
    adds the forces beyond the ideal fluid and the constant thrust.  ``field`` replaces it
    with another right-hand side of the state: the closed loop's (``simulation.closed_loop``),
    whose state has the extra states appended (mu0, mu_e and scales then include them).
    ``eigenvalues`` of the linearisation, when given, pick the solver (``integration_method``).
    """
    from scipy.integrate import solve_ivp

    report = PROGRESS.get()
    method, why = ("DOP853", "") if eigenvalues is None else integration_method(eigenvalues, duration)

    if field is None:
        def rhs(_t: float, y: Array) -> Array:
            return dynamics.vector_field(mp, y, forcing)
    else:
        def rhs(_t: float, y: Array) -> Array:
            return field(y)

    if report is not None:
        def rhs(t: float, y: Array, _field: Callable = rhs) -> Array:  # noqa: F811 - the same, reporting
            report(min(1.0, t / duration))
            return _field(t, y)

    def escaped(_t: float, y: Array) -> float:
        return float(np.linalg.norm((y - mu_e) / scales)) - stop_deviation

    escaped.terminal, escaped.direction = True, 1.0
    t_eval = np.linspace(0.0, duration, n_samples)
    # Overflow on a diverging run shows as a failed or non-finite solution, handled below
    # and by the caller; numpy's warnings about it would only be noise.
    with np.errstate(all="ignore"):
        sol = solve_ivp(rhs, (0.0, duration), mu0, method=method, t_eval=t_eval, rtol=rtol,
                        atol=ATOL_FACTOR * scales, events=escaped)
    if sol.status < 0:
        # A solver that fails leaves sol.t as the list of sample arrays it had built.
        reached = np.concatenate([np.atleast_1d(np.asarray(t, float)) for t in sol.t]) if len(sol.t) else [0.0]
        raise NumericalError(f"integration failed at t = {float(reached[-1]):.6g} s: {sol.message}")
    time, state = sol.t, sol.y.T
    if sol.status == 1 and sol.t_events[0].size:
        time = np.append(time, sol.t_events[0][0])
        state = np.vstack([state, sol.y_events[0][0]])
    deviation = np.linalg.norm((state - mu_e) / scales, axis=-1)
    omega, v = dynamics.velocities(mp, state[:, :6])
    omega_e, v_e = dynamics.velocities(mp, mu_e[None, :6])
    steady = np.concatenate([v_e[0], omega_e[0], mu_e])
    return Trajectory(time=time, state=state, deviation=deviation, stopped_early=sol.status == 1, integrator=why,
                      velocity=np.concatenate([v, omega], axis=-1), steady=steady)
