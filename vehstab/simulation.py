"""Direct simulation: integrate the nonlinear equations from a perturbed steady motion.

The verdicts of ``vehstab.analysis`` come from the linearisation and the energy-Casimir
test.  This module checks them against the full nonlinear Lie-Poisson equations
(Leonard 1997, eq. (14); ``dynamics.vector_field``): start at mu_e + delta, integrate with
DOP853, and watch the scaled deviation |mu(t) - mu_e|_d, where d are the coordinate scales
of ``stability.scaling.state_scales`` (Pi by m a^2/tau, P by m a/tau, Gamma by 1, with
tau = sqrt(a/g), a the largest semiaxis and m the mass).

A trajectory is evidence, not proof: it samples one initial condition over a finite time.
Pure numpy/scipy; ``scipy.integrate`` is imported inside ``integrate`` so that importing
this module stays cheap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, NamedTuple

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ConfigError, ModelError, NumericalError
from vehstab.physics import dynamics, integrals
from vehstab.physics.mass_properties import MassProperties, mass_properties
from vehstab.physics.vehicle import Vehicle
from vehstab.stability.scaling import froude_time, state_scales
from vehstab.stability.verdict import ERROR_CODE, VERDICT_BY_CODE

Array = NDArray[np.float64]
SCHEMA_VERSION = 1

# Named settings, each documented in docs/simulate.md.
DEFAULT_PERTURBATION = 1e-3     # |delta|_d / max(1, |mu_e|_d), unless the motion is unstable
MAX_PERTURBATION = 0.1          # beyond this the run says nothing about the linear regime
RTOL = 1e-12                    # solve_ivp rtol
ATOL_FACTOR = 1e-14             # solve_ivp atol = ATOL_FACTOR * d, per component
DURATION_MARGIN_EFOLDS = 4.0    # unstable: extra e-folds, for a start with little of the growing mode
STABLE_PERIODS = 50.0           # default duration otherwise, in periods of the slowest time scale
ZERO_SPECTRUM_FROUDE = 100.0    # default duration when every eigenvalue is zero, in tau
MAX_DURATION_FROUDE = 1e4       # cap of the default duration, in tau
LINEAR_LIMIT = 0.3              # unstable runs stop when |mu - mu_e|_d > LINEAR_LIMIT * ref
FIT_LOWER_FACTOR = 10.0         # fit window starts at FIT_LOWER_FACTOR * initial deviation
FIT_UPPER = 1e-2                # ... and ends at FIT_UPPER * ref
FIT_MIN_EFOLDS = 1.0            # the window must span at least this much growth
FIT_MIN_SAMPLES = 20
TRANSIENT_SWING = 100.0         # allowance for (largest deviation over 1/growth) / initial deviation
FIT_TARGET_EFOLDS = 4.0         # the default unstable start leaves a fit window of at least this
# The largest power of ten d0 with FIT_LOWER_FACTOR * TRANSIENT_SWING * d0 * e^FIT_TARGET_EFOLDS
# <= FIT_UPPER: 1e-7, which leaves ln(1e-2 / (10 * 100 * 1e-7)) = 4.6 e-folds (docs/simulate.md).
UNSTABLE_PERTURBATION = 10.0 ** math.floor(math.log10(
    FIT_UPPER / (FIT_LOWER_FACTOR * TRANSIENT_SWING * math.exp(FIT_TARGET_EFOLDS))))
GROWTH_MATCH_RTOL = 0.1         # unstable: |fitted - spectral| <= 10 % of spectral
AMPLIFICATION_BOUND = 50.0      # stable: max amplification must stay below this
SAMPLES_PER_PERIOD = 32         # output samples per period of the fastest eigenvalue
MIN_SAMPLES, MAX_SAMPLES = 2000, 200_000
LEVEL_SET_RTOL = 1e-12          # an on-level-set start must match the Casimirs to this
DISTINCT_RATE_RTOL = 1e-6       # unstable rates closer than this (relative) count as one
EXCITED_RTOL = 1e-3             # a linear mode is excited if its share of the start exceeds this x the largest


@dataclass(frozen=True)
class Trajectory:
    """Samples of one run: times (s), states (SI, (K, n)) and scaled deviations (K,)."""

    time: Array
    state: Array
    deviation: Array
    stopped_early: bool


@dataclass(frozen=True)
class SimulationResult:
    """The outcome of one simulated run, with the verdict it was compared with (SI units).

    ``max_amplification`` is max_t |mu(t) - mu_e|_d / |mu(0) - mu_e|_d; ``energy_drift``
    max_t |H(t) - H(0)| / max(|H(0)|, E_ref); ``casimir_drifts`` the same for each Casimir
    in scaled coordinates, normalised by max(|C(0)|, 1) (e.g. |P|^2 by max(|P|^2, P_ref^2)).
    ``layer`` is "dissipative" for a run of the forced system (``simulation_forced``), whose
    ``thrust`` is the holding (X, Y, Z, K, M, N) in N and N m.
    """

    name: str
    model: str
    verdict: str | None
    spectral_growth_rate: float
    duration: float
    final_time: float
    perturbation: float
    on_level_set: bool
    seed: int
    initial_deviation: float
    deviation_scale: float
    max_amplification: float
    energy_drift: float
    casimir_drifts: dict[str, float]
    fitted_growth_rate: float | None
    fit_interval: tuple[float, float] | None
    consistent: bool
    consistency_note: str
    stopped_early: bool
    notes: list[str] = field(default_factory=list)
    trajectory: Trajectory | None = field(default=None, repr=False, compare=False)
    layer: str = "ideal"
    thrust: tuple[float, ...] | None = None

    @property
    def max_casimir_drift(self) -> float:
        return float(np.max(list(self.casimir_drifts.values()))) if self.casimir_drifts else 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (no time series); non-finite numbers become None with a note."""
        notes = list(self.notes)
        out = _json_safe({
            "schema_version": SCHEMA_VERSION, "name": self.name, "model": self.model,
            "verdict": self.verdict, "spectral_growth_rate": self.spectral_growth_rate,
            "fitted_growth_rate": self.fitted_growth_rate, "fit_interval": self.fit_interval,
            "max_amplification": self.max_amplification, "energy_drift": self.energy_drift,
            "max_casimir_drift": self.max_casimir_drift, "casimir_drifts": dict(self.casimir_drifts),
            "consistent": self.consistent, "consistency_note": self.consistency_note,
            "duration": self.duration, "final_time": self.final_time, "stopped_early": self.stopped_early,
            "perturbation": self.perturbation, "on_level_set": self.on_level_set, "seed": self.seed,
            "initial_deviation": self.initial_deviation, "deviation_scale": self.deviation_scale,
        }, "", notes)
        if self.layer != "ideal":
            out["layer"] = self.layer
            out["thrust"], out["torque"] = list(self.thrust[:3]), list(self.thrust[3:])
        out["notes"] = notes
        return out


def _json_safe(x: Any, key: str, notes: list[str]) -> Any:
    """Plain Python types; a non-finite float becomes None and adds a note naming its key."""
    if isinstance(x, dict):
        return {k: _json_safe(v, f"{key}.{k}" if key else k, notes) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v, key, notes) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (np.integer, int)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        if math.isfinite(x):
            return float(x)
        notes.append(f"{key} was not finite ({float(x)}); reported as null")
        return None
    return x


def validate_settings(perturbation: float | None, duration: float | None) -> None:
    """Raise ConfigError unless 0 < perturbation <= MAX_PERTURBATION and duration > 0, finite
    (None picks the default)."""
    if perturbation is not None and not (math.isfinite(perturbation) and 0.0 < perturbation <= MAX_PERTURBATION):
        raise ConfigError(f"must be finite and in (0, {MAX_PERTURBATION:g}] (got {perturbation!r})",
                          key_path="perturbation")
    if duration is not None and not (math.isfinite(duration) and duration > 0.0):
        raise ConfigError(f"must be finite and > 0 s (got {duration!r})", key_path="duration")


# --- the initial condition -------------------------------------------------------------

def _project_leonard(z: Array, target: dict[str, float]) -> Array:
    """Onto |Gamma|^2, P.Gamma, |P|^2 = target: rescale Gamma, then set P's components
    along and across Gamma, keeping the direction of the transverse part."""
    pi, p, g = z[0:3], z[3:6], z[6:9]
    g = g * math.sqrt(target["|Gamma|^2"]) / np.linalg.norm(g)
    gg = float(g @ g)
    along = target["P.Gamma"] / gg * g
    across = p - (p @ g) / gg * g
    need = max(target["|P|^2"] - target["P.Gamma"] ** 2 / gg, 0.0)
    across = _with_norm(across, math.sqrt(need))
    return np.concatenate([pi, along + across, g])


def _project_kirchhoff(z: Array, target: dict[str, float]) -> Array:
    """Onto |P|^2, Pi.P = target: rescale P, then move Pi along P."""
    pi, p = z[0:3], z[3:6]
    p = _with_norm(p, math.sqrt(max(target["|P|^2"], 0.0)))
    pp = float(p @ p)
    if pp > 0.0:
        pi = pi + (target["Pi.P"] - pi @ p) / pp * p
    return np.concatenate([pi, p])


def _with_norm(x: Array, norm: float) -> Array:
    length = float(np.linalg.norm(x))
    if norm == 0.0:
        return np.zeros_like(x)
    if length == 0.0:
        raise NumericalError("the random perturbation has no component across the constraint; try another seed")
    return x * (norm / length)


# Closed forms rather than Gauss-Newton: at P = 0 (rest) the constraint |P|^2 = 0 has a
# double root, where Newton converges only linearly and the gradients are dependent.
LEVEL_SET_PROJECTIONS: dict[int, Callable[[Array, dict[str, float]], Array]] = {
    9: _project_leonard, 6: _project_kirchhoff,
}


def casimir_values(mu_scaled: Array) -> dict[str, Array]:
    """The Casimirs of the model (by name) at scaled states (..., n)."""
    cas = integrals.casimirs(mu_scaled.shape[-1])
    vals = integrals.values(cas, mu_scaled)
    return {c.name: vals[..., k] for k, c in enumerate(cas)}


def initial_state(mu_e: Array, scales: Array, perturbation: float, rng: np.random.Generator,
                  on_level_set: bool) -> Array:
    """mu_e + delta in SI units, with |delta|_d = perturbation * max(1, |mu_e|_d) before
    projection; on the level set the point is then projected back onto the Casimirs'
    values at mu_e (to LEVEL_SET_RTOL, relative to max(|C|, 1) in scaled coordinates)."""
    z_e = mu_e / scales
    direction = rng.standard_normal(z_e.shape)
    delta = direction * (perturbation * max(1.0, float(np.linalg.norm(z_e))) / np.linalg.norm(direction))
    z0 = z_e + delta
    if on_level_set:
        target = {k: float(v) for k, v in casimir_values(z_e).items()}
        z0 = LEVEL_SET_PROJECTIONS[z_e.shape[-1]](z0, target)
        got = casimir_values(z0)
        if any(abs(float(got[k]) - v) > LEVEL_SET_RTOL * max(abs(v), 1.0) for k, v in target.items()):
            raise NumericalError("projection onto the Casimir level set failed")
    return z0 * scales


# --- integration ------------------------------------------------------------------------

def integrate(mp: MassProperties, mu0: Array, mu_e: Array, scales: Array, duration: float,
              n_samples: int, stop_deviation: float, forcing: dynamics.Forcing | None = None) -> Trajectory:
    """DOP853 from mu0 over [0, duration] (rtol RTOL, atol ATOL_FACTOR * d), sampled on a
    uniform grid; stops early when |mu - mu_e|_d exceeds ``stop_deviation``.

    The right-hand side is ``dynamics.vector_field(mp, mu, forcing)``, the same code as the
    analysis' residual and (through ``dynamics.jacobian``) its linearisation; ``forcing``
    adds the forces beyond the ideal fluid and the constant thrust.
    """
    from scipy.integrate import solve_ivp

    def rhs(_t: float, y: Array) -> Array:
        return dynamics.vector_field(mp, y, forcing)

    def escaped(_t: float, y: Array) -> float:
        return float(np.linalg.norm((y - mu_e) / scales)) - stop_deviation

    escaped.terminal, escaped.direction = True, 1.0
    t_eval = np.linspace(0.0, duration, n_samples)
    sol = solve_ivp(rhs, (0.0, duration), mu0, method="DOP853", t_eval=t_eval, rtol=RTOL,
                    atol=ATOL_FACTOR * scales, events=escaped)
    if sol.status < 0:
        raise NumericalError(f"integration failed at t = {sol.t[-1] if sol.t.size else 0.0:.6g} s: {sol.message}")
    time, state = sol.t, sol.y.T
    if sol.status == 1 and sol.t_events[0].size:
        time = np.append(time, sol.t_events[0][0])
        state = np.vstack([state, sol.y_events[0][0]])
    deviation = np.linalg.norm((state - mu_e) / scales, axis=-1)
    return Trajectory(time=time, state=state, deviation=deviation, stopped_early=sol.status == 1)


# --- what the run shows -----------------------------------------------------------------

def excited_eigenvalues(mp: MassProperties, mu_e: Array, mu0: Array, scales: Array) -> NDArray[np.complex128]:
    """Eigenvalues of the linearisation whose modes the start mu0 excites.

    Writes the scaled start (mu0 - mu_e) / d = sum_i c_i v_i in the eigenvectors v_i of the
    scaled Jacobian D^-1 L D (least squares, so a near-defective basis errs towards
    counting a mode) and keeps lambda_i with |c_i| |v_i| > EXCITED_RTOL * max_j |c_j| |v_j|.
    On the Casimir level set this drops, e.g., the modes that leave it: at a rise with
    spin the mode at the spin rate, which only moves |Gamma|^2.
    """
    jac = dynamics.jacobian(mp, mu_e) * scales[None, :] / scales[:, None]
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


def drifts(mp: MassProperties, traj: Trajectory, scales: Array, e_ref: float) -> tuple[float, dict[str, float]]:
    """Relative drift of H and of each Casimir along the trajectory (see SimulationResult)."""
    h = dynamics.hamiltonian(mp, traj.state)
    energy = float(np.max(np.abs(h - h[0])) / max(abs(float(h[0])), e_ref))
    cas = casimir_values(traj.state / scales)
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


def classified_point(vehicle: Vehicle, motion: object) -> Any:
    """``classify`` of one (unbatched) vehicle and motion; a point that failed raises
    ModelError (its inputs) or NumericalError (the computation)."""
    from vehstab.analysis import NONFINITE_INPUT_ERROR, classify

    if vehicle.batch_shape() != ():
        raise ModelError(f"simulate takes a single vehicle (got batch shape {vehicle.batch_shape()})")
    batch = classify(vehicle, motion)
    if len(batch) != 1:
        raise ModelError(f"simulate takes a single motion (got a batch of {len(batch)})")
    if int(batch.verdict[0]) == ERROR_CODE:
        bad_input = int(batch.error_code[0]) == NONFINITE_INPUT_ERROR
        raise (ModelError if bad_input else NumericalError)(f"{motion.name}: {batch.error(0)}")
    return batch


def simulate(vehicle: Vehicle, motion: object, perturbation: float | None = None,
             duration: float | None = None, seed: int = 0, on_level_set: bool = True) -> SimulationResult:
    """Simulate one steady motion from a random perturbation and compare with its verdict.

    A vehicle with hydrodynamics runs the forced system against the dissipative verdict
    (``simulation_forced.simulate_forced``).

    Parameters
    ----------
    vehicle, motion
        A single (unbatched) vehicle and motion, as for ``vehstab.analysis.classify``.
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

    Raises
    ------
    ConfigError
        Bad perturbation or duration.
    ModelError
        A batched vehicle or motion, or a motion that is not a relative equilibrium.
    NumericalError
        The integration failed.
    """
    validate_settings(perturbation, duration)
    batch = classified_point(vehicle, motion)
    if vehicle.hydrodynamics is not None:
        from vehstab.simulation_forced import simulate_forced

        return simulate_forced(vehicle, motion, batch, perturbation, duration, seed, on_level_set)
    mp = mass_properties(vehicle)
    n = int(batch.model_dim[0])
    mu_e = batch.state[0, :n]
    scales, e_ref = state_scales(mp, n)
    tau = float(froude_time(mp))
    eig = batch.eigenvalues[0, :int(batch.n_eigenvalues[0])]
    growth = float(batch.growth_rate[0])
    verdict = VERDICT_BY_CODE[int(batch.verdict[0])].value
    unstable = verdict == "unstable"
    notes = []
    if perturbation is None:
        perturbation = default_perturbation(unstable)
        if unstable:
            notes.append(f"perturbation {perturbation:g}: the default for an unstable motion, which leaves a fit "
                         f"window of at least {FIT_TARGET_EFOLDS:g} e-folds below {FIT_UPPER:g} x deviation_scale")
    mu0 = initial_state(mu_e, scales, perturbation, np.random.default_rng(seed), on_level_set)
    if duration is None:
        excited = eig if unstable else excited_eigenvalues(mp, mu_e, mu0, scales)
        duration, why = default_duration(excited, growth, unstable, float(batch.growth_tol[0]), tau, perturbation)
        notes.append(f"duration {duration:.4g} s: {why}")
    reference = max(1.0, float(np.linalg.norm(mu_e / scales)))
    d0 = float(np.linalg.norm((mu0 - mu_e) / scales))
    stop = LINEAR_LIMIT * reference if unstable else max(LINEAR_LIMIT * reference, 2 * AMPLIFICATION_BOUND * d0)
    traj = integrate(mp, mu0, mu_e, scales, duration, sample_count(eig, duration), stop)
    if traj.stopped_early:
        why = "beyond the linear regime" if unstable else f"over {AMPLIFICATION_BOUND:g} x the initial deviation"
        notes.append(f"stopped at t = {traj.time[-1]:.4g} s: the scaled deviation passed {stop:.3g}, {why}")
    if not on_level_set:
        notes.append("off the level set: the Casimirs differ from mu_e's, so the run follows a "
                     "neighbouring level set, whose equilibria may behave differently")
    amplification = float(np.max(traj.deviation) / d0)
    fit = (fitted_growth_rate(traj.time, traj.deviation, reference, 1.0 / growth) if unstable
           else GrowthFit(None, None, ""))
    energy, cas = drifts(mp, traj, scales, float(e_ref))
    rates = unstable_rates(eig, float(batch.growth_tol[0]), growth)
    ok, why = consistency(verdict, amplification, fit.rate, rates, float(traj.time[-1]), fit.note)
    return SimulationResult(
        name=motion.name, model=dynamics.MODELS[n], verdict=verdict, spectral_growth_rate=growth,
        duration=float(duration), final_time=float(traj.time[-1]), perturbation=float(perturbation),
        on_level_set=bool(on_level_set), seed=int(seed), initial_deviation=d0, deviation_scale=reference,
        max_amplification=amplification, energy_drift=energy, casimir_drifts=cas, fitted_growth_rate=fit.rate,
        fit_interval=fit.interval, consistent=bool(ok), consistency_note=why, stopped_early=traj.stopped_early,
        notes=notes, trajectory=traj)
