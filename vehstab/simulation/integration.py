"""The integration itself: DOP853 on the nonlinear Lie-Poisson equations, with early stop.

``integrate`` is the one place the ODE solver is called, for the ideal and the forced
run alike; its tolerances are ``settings.RTOL`` and ``settings.ATOL_FACTOR``.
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
from vehstab.simulation.settings import ATOL_FACTOR, RTOL

Array = NDArray[np.float64]

# Called with the fraction of the run integrated so far (0..1) while a run is in progress,
# when the caller set one (the CLI's progress bar); ``reporting_progress`` sets it.
PROGRESS: contextvars.ContextVar[Callable[[float], None] | None] = contextvars.ContextVar("progress", default=None)


def integrate(mp: MassProperties, mu0: Array, mu_e: Array, scales: Array, duration: float,
              n_samples: int, stop_deviation: float, forcing: dynamics.Forcing | None = None,
              field: Callable[[Array], Array] | None = None, method: str = "DOP853") -> Trajectory:
    """DOP853 from mu0 over [0, duration] (rtol RTOL, atol ATOL_FACTOR * d), sampled on a
    uniform grid; stops early when |mu - mu_e|_d exceeds ``stop_deviation``.

    The right-hand side is ``dynamics.vector_field(mp, mu, forcing)``, the same code as the
    analysis' residual and (through ``dynamics.jacobian``) its linearisation; ``forcing``
    adds the forces beyond the ideal fluid and the constant thrust.  ``field`` replaces it
    with another right-hand side of the state: the closed loop's (``simulation.closed_loop``),
    whose state has the extra states appended (mu0, mu_e and scales then include them).
    """
    from scipy.integrate import solve_ivp

    report = PROGRESS.get()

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
        sol = solve_ivp(rhs, (0.0, duration), mu0, method=method, t_eval=t_eval, rtol=RTOL,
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
    return Trajectory(time=time, state=state, deviation=deviation, stopped_early=sol.status == 1)
