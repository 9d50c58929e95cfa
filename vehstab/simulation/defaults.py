"""The defaults a run picks from the spectrum: perturbation size, duration, sample count.

When the user gives no perturbation or duration, they follow from the linearisation at
mu_e: an unstable motion starts small enough to leave a fit window and runs to the end of
the linear regime; any other runs ``STABLE_PERIODS`` periods of the slowest time scale of
the modes its start excites (``excited_eigenvalues``, ``slowest_frequency``, beats
included).  The rules are in docs/simulate.md.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics
from vehstab.physics.mass_properties import MassProperties
from vehstab.simulation.settings import (DEFAULT_PERTURBATION, DURATION_MARGIN_EFOLDS, EXCITED_RTOL,
                                         LINEAR_LIMIT, MAX_DURATION_FROUDE, MAX_SAMPLES, MIN_SAMPLES,
                                         SAMPLES_PER_PERIOD, STABLE_PERIODS, UNSTABLE_PERTURBATION,
                                         ZERO_SPECTRUM_FROUDE)

Array = NDArray[np.float64]


def excited_eigenvalues(mp: MassProperties, mu_e: Array, mu0: Array, scales: Array,
                        jacobian: Array | None = None) -> NDArray[np.complex128]:
    """Eigenvalues of the linearisation whose modes the start mu0 excites.

    Writes the scaled start (mu0 - mu_e) / d = sum_i c_i v_i in the eigenvectors v_i of the
    scaled Jacobian D^-1 L D (least squares, so a near-defective basis errs towards
    counting a mode) and keeps lambda_i with |c_i| |v_i| > EXCITED_RTOL * max_j |c_j| |v_j|.
    On the Casimir level set this drops, e.g., the modes that leave it: at a rise with
    spin the mode at the spin rate, which only moves |Gamma|^2.  L is
    ``dynamics.jacobian`` at mu_e, or ``jacobian`` (SI) when given: the shaped loop's.
    """
    jac = (dynamics.jacobian(mp, mu_e) if jacobian is None else jacobian) * scales[None, :] / scales[:, None]
    lam, vec = np.linalg.eig(jac)
    coef = np.linalg.lstsq(vec, ((mu0 - mu_e) / scales).astype(complex), rcond=None)[0]
    share = np.abs(coef) * np.linalg.norm(vec, axis=0)
    return lam[share > EXCITED_RTOL * share.max()]


def slowest_frequency(eigenvalues: NDArray[np.complex128], zero_tol: float) -> tuple[float, str]:
    """The slowest angular frequency (rad/s) of a quasi-periodic deviation, and what it is.

    ``eigenvalues`` are those of the excited modes (``excited_eigenvalues``).  A deviation
    that mixes modes of frequencies w_1 < ... < w_k (|Im lambda|, nonzero) moves
    on the time scales 2 pi / w_i and, in its size |mu - mu_e|_d, on the beats
    2 pi / |w_i - w_j|: the cross terms of |sum_i a_i e^(i w_i t)|^2 oscillate at the
    differences.  The slowest is min(w_1, min_i (w_(i+1) - w_i)); frequencies closer than
    ``zero_tol`` count as one (a repeated eigenvalue, not a beat).  NaN if no w is nonzero.
    """
    freq = np.abs(eigenvalues.imag)
    freq = np.sort(freq[(np.abs(eigenvalues) > zero_tol) & (freq > zero_tol)])
    if freq.size == 0:
        return math.nan, ""
    distinct = freq[np.concatenate([[True], np.diff(freq) > zero_tol])]
    what = f"the slowest oscillation, 2 pi / {distinct[0]:.4g} rad/s"
    if distinct.size == 1:
        return float(distinct[0]), what
    gaps = np.diff(distinct)
    k = int(np.argmin(gaps))
    if gaps[k] >= distinct[0]:
        return float(distinct[0]), f"{what} (no beat between frequencies is slower)"
    return float(gaps[k]), (f"the beat between the frequencies {distinct[k]:.4g} and {distinct[k + 1]:.4g} "
                            f"rad/s, 2 pi / {gaps[k]:.4g} rad/s (slower than {what})")


def default_perturbation(unstable: bool) -> float:
    """UNSTABLE_PERTURBATION for an unstable motion (a fit window of FIT_TARGET_EFOLDS or
    more, see its definition), else DEFAULT_PERTURBATION; both relative to max(1, |mu_e|_d)."""
    return UNSTABLE_PERTURBATION if unstable else DEFAULT_PERTURBATION


def default_duration(eigenvalues: NDArray[np.complex128], growth: float, unstable: bool,
                     zero_tol: float, tau: float, perturbation: float) -> tuple[float, str]:
    """The default duration (s) and a note saying how it was chosen.

    Unstable: (ln(LINEAR_LIMIT / perturbation) + DURATION_MARGIN_EFOLDS) / growth, the time
    the fastest mode takes to carry the start to the end of the linear regime, plus a
    margin for a random start with little of that mode in it (the run stops there).
    Otherwise STABLE_PERIODS periods of ``slowest_frequency`` of the given (excited) modes,
    beats included.  Capped at
    MAX_DURATION_FROUDE * tau.
    """
    cap = MAX_DURATION_FROUDE * tau
    if unstable:
        efolds = math.log(LINEAR_LIMIT / perturbation) + DURATION_MARGIN_EFOLDS
        t = efolds / growth
        why = (f"{efolds:.3g} e-folding times of the spectral growth rate {growth:.4g} 1/s: "
               f"ln({LINEAR_LIMIT:g} / {perturbation:g}) to grow from the start to the end of the linear "
               f"regime, plus {DURATION_MARGIN_EFOLDS:g} for a start with little of the growing mode")
    else:
        omega, what = slowest_frequency(eigenvalues, zero_tol)
        if not omega > 0.0:
            return ZERO_SPECTRUM_FROUDE * tau, (f"every eigenvalue is zero: {ZERO_SPECTRUM_FROUDE:g} Froude "
                                                f"times (tau = {tau:.3g} s)")
        t = STABLE_PERIODS * 2.0 * math.pi / omega
        why = f"{STABLE_PERIODS:g} periods of the slowest time scale of the excited modes, {what}"
    if t > cap:
        return cap, f"{why} would be {t:.3g} s; capped at {MAX_DURATION_FROUDE:g} Froude times"
    return t, why


def sample_count(eigenvalues: NDArray[np.complex128], duration: float) -> int:
    """Enough uniform samples to resolve the fastest eigenvalue SAMPLES_PER_PERIOD times."""
    fastest = float(np.max(np.abs(eigenvalues))) if eigenvalues.size else 0.0
    wanted = SAMPLES_PER_PERIOD * duration * fastest / (2.0 * math.pi)
    return int(min(max(wanted, MIN_SAMPLES), MAX_SAMPLES))
