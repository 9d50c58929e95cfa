"""The named settings of a simulated run, and the check of the user's two choices.

Every threshold the simulation uses (tolerances, default sizes and durations, the fit
window, the consistency bounds) lives here, in one place, each documented in
docs/simulate.md; the modules beside this one import them from here.
``validate_settings`` checks the perturbation and duration a user may pass.
"""

from __future__ import annotations

import math

from vehstab.errors import ConfigError

# Named settings, each documented in docs/simulate.md.
DEFAULT_PERTURBATION = 1e-3     # |delta|_d / max(1, |mu_e|_d), unless the motion is unstable
MAX_PERTURBATION = 0.1          # beyond this the run says nothing about the linear regime
RTOL = 1e-12                    # solve_ivp rtol
ATOL_FACTOR = 1e-14             # solve_ivp atol = ATOL_FACTOR * d, per component
RTOL_FLOOR = 100 * 2.0 ** -52   # the smallest rtol solve_ivp takes (100 eps)
DECAY_FLOOR_FACTOR = 300.0      # a decay is fitted only above this x rtol x max(1, |mu_e|_d), see decay_rtol
STIFF_RATIO = 1e5               # max(-Re lambda) x duration above this: stiff, integrated by LSODA
EXPLICIT_STABILITY = 6.0        # h |lambda| DOP853 keeps on a fast real mode (measured on y' = -1000 y + cos t: 6.3)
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
STEP_BAND = 0.02                # a stepped signal has settled within this fraction of its step
STEP_EFOLDS = 10.0              # a step run's default duration, in e-folds of the slowest mode the signal shows
STEP_TAIL = 0.25                # ... and it must stay settled over this last fraction of the run
# A step's bounds, in the signal's unit: an angle's own range (rad); any other signal at most
# this many of the closed-loop model's scale of it (a for depth, a/tau for a speed, 1/tau for
# a rate); and at least STEP_FLOOR_FACTOR x RTOL x max(1, |x_e|_d) of that scale, the
# integrator's floor (below 1e4 x it, the response of REMUS's heading loop drifts in the 5th digit).
STEP_ANGLE_LIMITS = {"phi": math.pi, "theta": math.pi / 2, "psi": math.pi}
STEP_MAX_SCALES = {"speed": 10.0, "rate": 10.0, "depth": 1e4}
STEP_FLOOR_FACTOR = 1e4


def decay_rtol(perturbation: float) -> float:
    """The rtol of a decaying (asymptotically stable) run from ``perturbation``: RTOL scaled
    down with the perturbation below DEFAULT_PERTURBATION, to at least RTOL_FLOOR.

    The integrator's error floor is about rtol x max(1, |mu_e|_d) in scaled units, and a
    decay fit needs the deviation well above it: the default (1e-3, RTOL) fits down to
    1e-3 e^-15 = 306 RTOL, so DECAY_FLOOR_FACTOR x rtol is the floor of every decay window
    (``forced.decay_window``).  At perturbation 1e-9 a fixed rtol would leave no window."""
    return max(RTOL_FLOOR, RTOL * min(1.0, perturbation / DEFAULT_PERTURBATION))


def validate_settings(perturbation: float | None, duration: float | None) -> None:
    """Raise ConfigError unless 0 < perturbation <= MAX_PERTURBATION and duration > 0, finite
    (None picks the default)."""
    if perturbation is not None and not (math.isfinite(perturbation) and 0.0 < perturbation <= MAX_PERTURBATION):
        raise ConfigError(f"must be finite and in (0, {MAX_PERTURBATION:g}] (got {perturbation!r})",
                          key_path="perturbation")
    if duration is not None and not (math.isfinite(duration) and duration > 0.0):
        raise ConfigError(f"must be finite and > 0 s (got {duration!r})", key_path="duration")


def check_duration(duration: float | None, tau: float) -> None:
    """Raise ConfigError if ``duration`` (s) exceeds the cap of the default duration,
    MAX_DURATION_FROUDE Froude times tau = sqrt(a/g) (s): beyond it a run is hours of
    integration that the default would never choose."""
    cap = MAX_DURATION_FROUDE * tau
    if duration is not None and duration > cap:
        # As many digits as tell the two apart: 2856 s is over a cap of 2855.6 s, which
        # four digits would also print as 2856.
        digits = next((d for d in range(4, 18) if f"{cap:.{d}g}" != f"{duration:.{d}g}"), 17)
        raise ConfigError(f"must be at most {MAX_DURATION_FROUDE:g} Froude times, {cap:.{digits}g} s for this vehicle "
                          f"(tau = sqrt(a/g) = {tau:.4g} s), the cap of the default duration (got "
                          f"{duration:.{digits}g} s)", key_path="duration")
