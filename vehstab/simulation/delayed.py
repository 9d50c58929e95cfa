"""The closed loop with delayed commands, integrated by the method of steps.

An actuator with delay T receives at time t the command its law gave at t - T.  With T_min
the smallest delay, on each interval [t_i, t_i + T_min] every delayed command reads the
state at times already integrated, so the delay-differential equation is an ordinary one
there: ``solve_ivp`` (DOP853, the run's tolerances) integrates it interval by interval,
and the history x(s), s < t, is read from the intervals' dense output (exact to the
integrator's own accuracy; before t = 0 the history is the start, x(s) = x(0), and for a
set-point step the commands sent before it are the law's without the step).  The run's
samples, its early stop and its trajectory are as ``integration.integrate``'s.
"""

from __future__ import annotations

from bisect import bisect_right
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import NumericalError
from vehstab.physics import dynamics
from vehstab.physics.feedback import ClosedLoop
from vehstab.physics.mass_properties import MassProperties
from vehstab.simulation.result import Trajectory
from vehstab.simulation.settings import ATOL_FACTOR, RTOL

Array = NDArray[np.float64]


class History:
    """x(s) for s <= the time integrated so far: the start before 0, then the dense output
    of each interval."""

    def __init__(self, x0: Array) -> None:
        self.x0 = np.asarray(x0, float)
        self.starts: list[float] = []
        self.pieces: list = []

    def add(self, start: float, dense) -> None:
        self.starts.append(start)
        self.pieces.append(dense)

    def __call__(self, s: float) -> Array:
        if s <= 0 or not self.pieces:
            return self.x0
        # bisect on the list: np.searchsorted would turn the list into an array at every call.
        return self.pieces[max(bisect_right(self.starts, s) - 1, 0)](s)


def delayed_field(closed: ClosedLoop, n: int, delays: dict[int, float], history: History,
                  before: Array | None = None) -> Callable[[float, Array], Array]:
    """x_dot(t, x) with each delayed actuator's command its law's at t - T (from ``history``);
    ``before``: the commands sent before t = 0, where they differ from the law's at the start
    (a set-point step at t = 0 reaches a delayed actuator T later)."""
    def field(t: float, x: Array) -> Array:
        commands, laws = {}, {}                    # laws: the law's commands at t - T, once per delay
        for j, delay in delays.items():
            if before is not None and t - delay < 0:
                commands[j] = before[j]
                continue
            if delay not in laws:
                past = history(t - delay)
                laws[delay] = closed.law(closed.values(past[:n], past[n:]))
            commands[j] = laws[delay][..., j]
        return closed.state_rates(x, commands)[0]
    return field


def integrate_delayed(mp: MassProperties, closed: ClosedLoop, n: int, delays: dict[int, float], x0: Array,
                      x_e: Array, scales: Array, duration: float, n_samples: int, stop_deviation: float,
                      rtol: float = RTOL, before: Array | None = None) -> Trajectory:
    """The run of ``integration.integrate`` for the closed loop with ``delays`` (actuator
    index -> T > 0, s), by the method of steps (module docstring); ``before`` as
    ``delayed_field``'s."""
    from scipy.integrate import solve_ivp

    history = History(x0)
    rhs = delayed_field(closed, n, delays, history, before)
    step = min(delays.values())

    def escaped(_t: float, y: Array) -> float:
        return float(np.linalg.norm((y - x_e) / scales)) - stop_deviation

    escaped.terminal, escaped.direction = True, 1.0
    t_eval = np.linspace(0.0, duration, n_samples)
    times, states, stopped = [], [], False
    t, x = 0.0, np.asarray(x0, float)
    while t < duration and not stopped:
        end = min(t + step, duration)
        inside = t_eval[(t_eval >= t) & (t_eval < end)] if end < duration else t_eval[t_eval >= t]
        with np.errstate(all="ignore"):
            sol = solve_ivp(rhs, (t, end), x, method="DOP853", t_eval=inside, rtol=rtol, atol=ATOL_FACTOR * scales,
                            events=escaped, dense_output=True)
        if sol.status < 0:
            raise NumericalError(f"integration failed at t = {t:.6g} s: {sol.message}")
        history.add(t, sol.sol)
        if len(sol.t):                    # an interval shorter than the sampling holds no sample
            times.append(sol.t)
            states.append(np.asarray(sol.y).T)
        if sol.status == 1 and sol.t_events[0].size:
            times.append(sol.t_events[0][:1])
            states.append(sol.y_events[0][:1])
            stopped = True
        t, x = end, sol.sol(end)
    time, state = np.concatenate(times), np.vstack(states)
    deviation = np.linalg.norm((state - x_e) / scales, axis=-1)
    omega, v = dynamics.velocities(mp, state[:, :6])
    omega_e, v_e = dynamics.velocities(mp, x_e[None, :6])
    steady = np.concatenate([v_e[0], omega_e[0], x_e])
    return Trajectory(time=time, state=state, deviation=deviation, stopped_early=stopped,
                      integrator=f"delayed commands: method of steps, intervals of {step:.4g} s (the smallest delay)",
                      velocity=np.concatenate([v, omega], axis=-1), steady=steady)
