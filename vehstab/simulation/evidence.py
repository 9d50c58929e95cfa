"""What a trajectory shows, and whether it agrees with the verdict (the ideal fluid's).

``fitted_growth_rate`` measures the growth over the linear window, ``drifts`` the
conservation of H and of the Casimirs, ``unstable_rates`` lists the rates a fit may see,
and ``consistency`` applies the rule per verdict of docs/simulate.md.  A trajectory is
evidence, not proof: it samples one initial condition over a finite time.  The forced
system's checks, against the dissipative verdict, are in ``simulation.forced``.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics
from vehstab.physics.mass_properties import MassProperties
from vehstab.simulation.result import Trajectory
from vehstab.simulation.settings import (AMPLIFICATION_BOUND, DISTINCT_RATE_RTOL, FIT_LOWER_FACTOR,
                                         FIT_MIN_EFOLDS, FIT_MIN_SAMPLES, FIT_UPPER, GROWTH_MATCH_RTOL)
from vehstab.simulation.start import casimir_values

Array = NDArray[np.float64]


class GrowthFit(NamedTuple):
    """A fitted growth rate (1/s) or None, the time interval used (s) or None, and why."""

    rate: float | None
    interval: tuple[float, float] | None
    note: str


def fitted_growth_rate(time: Array, deviation: Array, reference: float, settle_time: float) -> GrowthFit:
    """Least-squares slope of log(deviation) against t over the linear-growth window (1/s).

    The window opens when the deviation first reaches FIT_LOWER_FACTOR times its initial
    level, taken as its maximum over ``settle_time`` (one spectral e-folding time), so
    that a neutral oscillation excited by the perturbation, which in scaled coordinates
    can swing tens of times the initial deviation, is not mistaken for growth.  It closes
    when the deviation first passes FIT_UPPER * reference, beyond which nonlinear terms
    bend the curve.  None, with the reason, when the window holds less than
    FIT_MIN_EFOLDS of growth or fewer than FIT_MIN_SAMPLES samples.
    """
    initial = float(np.max(deviation[time <= settle_time]))
    lo, hi = FIT_LOWER_FACTOR * initial, FIT_UPPER * reference
    level = (f"{FIT_LOWER_FACTOR:g} x the initial level {initial:.3g} (the largest deviation over the first "
             f"{settle_time:.3g} s; initial_deviation {deviation[0]:.3g}) = {lo:.3g}")
    if lo >= hi:
        return GrowthFit(None, None, f"no linear window: {level} is above {FIT_UPPER:g} x deviation_scale "
                         f"{reference:.3g} = {hi:.3g}; a smaller perturbation leaves room")
    above = np.flatnonzero(deviation >= lo)
    if above.size == 0:
        return GrowthFit(None, None, f"the deviation never reached {level}")
    start = above[0]
    past = np.flatnonzero(deviation[start:] > hi)
    stop = start + (past[0] if past.size else deviation.size - start)
    t, y = time[start:stop], np.log(deviation[start:stop])
    if t.size < FIT_MIN_SAMPLES or (y.max() - y.min()) < FIT_MIN_EFOLDS:
        return GrowthFit(None, None, f"the linear window from {level} to {FIT_UPPER:g} x deviation_scale "
                         f"{reference:.3g} = {hi:.3g} holds too little growth to fit")
    slope = np.polyfit(t, y, 1)[0]
    return GrowthFit(float(slope), (float(t[0]), float(t[-1])),
                     f"fitted over t in [{t[0]:.4g}, {t[-1]:.4g}] s, deviation {math.exp(y[0]):.3g} to "
                     f"{math.exp(y[-1]):.3g}")


def drifts(mp: MassProperties, traj: Trajectory, scales: Array, e_ref: float,
           energy_of: Callable[[Array], Array] | None = None) -> tuple[float, dict[str, float]]:
    """Relative drift of H and of each Casimir along the trajectory (see SimulationResult).

    ``energy_of`` (states -> J) replaces H: the shaped loop's H_c.  Only the first
    len(scales) components of the state count (a closed loop appends its extra states)."""
    mu = traj.state[:, :scales.shape[-1]]
    h = dynamics.hamiltonian(mp, mu) if energy_of is None else energy_of(mu)
    energy = float(np.max(np.abs(h - h[0])) / max(abs(float(h[0])), e_ref))
    cas = casimir_values(mu / scales)
    return energy, {k: float(np.max(np.abs(v - v[0])) / max(abs(float(v[0])), 1.0)) for k, v in cas.items()}


def unstable_rates(eigenvalues: NDArray[np.complex128], zero_tol: float, growth: float) -> Array:
    """Distinct real parts above ``zero_tol`` (1/s), largest first; [growth] if none."""
    re = np.sort(eigenvalues.real[eigenvalues.real > zero_tol])[::-1]
    if re.size == 0:
        return np.array([growth])
    keep = np.concatenate([[True], np.abs(np.diff(re)) > DISTINCT_RATE_RTOL * re[0]])
    return re[keep]


def consistency(verdict: str | None, amplification: float, fitted: float | None, rates: Array,
                final_time: float, fit_note: str) -> tuple[bool, str]:
    """Does the run agree with the verdict?  The rule per verdict is in docs/simulate.md.

    ``rates`` are the distinct positive real parts of the spectrum, largest first.  When
    several unstable modes are excited, a finite window sees a mixture, so a fitted rate
    between the smallest and the largest of them (each widened by GROWTH_MATCH_RTOL) is
    consistent too, and the note says so.
    """
    if verdict == "unstable":
        growth = float(rates[0])
        if fitted is not None:
            ok = abs(fitted - growth) <= GROWTH_MATCH_RTOL * growth
            text = (f"fitted growth {fitted:.4g} 1/s vs spectral {growth:.4g} 1/s "
                    f"({'within' if ok else 'NOT within'} {GROWTH_MATCH_RTOL:.0%})")
            low = (1.0 - GROWTH_MATCH_RTOL) * float(rates[-1])
            if not ok and rates.size > 1 and low <= fitted <= growth:
                ok = True
                text += (f", but between the unstable rates {', '.join(f'{r:.4g}' for r in rates)} 1/s: a "
                         "mixture of growing modes (another seed or a smaller perturbation may isolate the fastest)")
            return ok, f"{text}; {fit_note}"
        predicted = math.exp(min(growth * final_time, 700.0))
        ok = amplification >= 0.1 * predicted
        return ok, (f"no fit ({fit_note}); amplification {amplification:.4g} "
                    f"{'>=' if ok else '<'} 0.1 x e^({growth:.4g} 1/s x {final_time:.4g} s) = {0.1 * predicted:.4g}")
    bounded = amplification < AMPLIFICATION_BOUND
    word = "stays" if bounded else "does NOT stay"
    if verdict == "lyapunov_stable":
        return bounded, (f"amplification {amplification:.4g} {word} below {AMPLIFICATION_BOUND:g} over "
                         f"{final_time:.4g} s, as the energy-Casimir certificate requires")
    if verdict == "spectrally_stable":
        return bounded, (f"amplification {amplification:.4g} {word} below {AMPLIFICATION_BOUND:g} over "
                         f"{final_time:.4g} s; evidence, not proof: without a certificate a slow drift "
                         "beyond this horizon is possible")
    return True, (f"verdict {verdict}: reported only (amplification {amplification:.4g} over "
                  f"{final_time:.4g} s); a boundary case has no simulation test")
