"""``boundary`` finds bands narrower than a sample step, and no threshold placed by round-off
(issue 20, item 4).

* A damped sway (semiaxes (0.172, 0.149, 1.278), along b2 at -1.286 m/s, X_u, Z_w, N_r and
  Y_v|v|) is unstable below l = 0 (top-heavy: the growth leaves zero like sqrt(-l)),
  inconclusive above it while its slowest decay (~ -l^3) is within tolerance of zero, and
  asymptotically stable beyond.  A grid with one sample in that band merged it into an
  "unstable -> asymptotically_stable" change and bisected the sign of a growth rate of
  ~1e-15: a threshold at 2.7e-7 m, placed by round-off.
* A spectrally stable band (Theorem 3, between the energy-Casimir and the spectral
  conditions) narrower than a sample step was one "lyapunov_stable -> unstable" change,
  with the closed form of the wrong condition beside it (difference -0.024 m/s).

References: a dense classification (what the verdict is, sample by sample), and Leonard's
closed forms recomputed here from the mass properties.
"""

from __future__ import annotations


import numpy as np
import pytest

from vehstab.config import parse_config
from vehstab.physics.mass_properties import mass_properties
from vehstab.pipeline.analysis import classify
from vehstab.pipeline.boundary import thresholds
from vehstab.stability.spectrum import CONDITIONED_RTOL
from vehstab.stability.verdicts import Verdict
from vehstab.sweep.grid import apply_parameters

SWAY = parse_config("""
semiaxes: [0.172, 0.149, 1.278]
fluid_density: 1025.0
cg_offset: 0.01
hydrodynamics:
  derivatives: {X_u: -181.9, Z_w: -50.5, N_r: -40.3, Y_v|v|: -18.5}
equilibria: [{name: sway, axis: b2, speed: -1.286}]
""")
RISER = parse_config("""
fluid_density: 1025
semiaxes: [0.15, 0.15, 0.6]
cg_offset: 0.01
equilibria: [{name: rise, axis: b3, speed: 1.0, spin: 8.0}]
""")
U, I, A = Verdict.UNSTABLE, Verdict.INCONCLUSIVE, Verdict.ASYMPTOTICALLY_STABLE
S, L = Verdict.SPECTRALLY_STABLE, Verdict.LYAPUNOV_STABLE


def _build(cfg, name: str):
    motion = cfg.motions[0]
    return lambda p, q: apply_parameters(cfg.vehicle, motion, {name: p})


def _dense_changes(cfg, name: str, lo: float, hi: float, n: int, layer: str):
    """(value between two samples, below, above) of every verdict change on n samples."""
    p = np.linspace(lo, hi, n)
    batch = classify(*_build(cfg, name)(p, p))
    res = batch.layers[layer]
    words = [res.table.verdict(c) for c in res.verdict]
    return [(0.5 * (p[k] + p[k + 1]), words[k], words[k + 1]) for k in range(n - 1) if words[k] != words[k + 1]]


@pytest.mark.slow
def test_a_lone_inconclusive_sample_is_a_band_not_a_round_off_threshold() -> None:
    lo, hi = -0.003, 0.0045
    (found,) = thresholds(_build(SWAY, "cg_offset"), lo, hi, np.array([np.nan]), samples=4, layer="dissipative")
    assert [(t.below, t.above) for t in found] == [(U, I), (I, A)]
    # Against a dense classification: the same two changes, where it sees them.
    dense = _dense_changes(SWAY, "cg_offset", lo, hi, 3001, "dissipative")
    assert [(b, a) for _, b, a in dense] == [(U, I), (I, A)]
    step = (hi - lo) / 3000
    for t, (where, _, _) in zip(found, dense):
        assert abs(t.value - where) <= step
    # l = 0 exactly: the top-heavy growth sqrt(-l) ends there (polished from the unstable side).
    assert found[0].value == 0.0 and found[0].method == "growth"
    # The default grid agrees.
    (default,) = thresholds(_build(SWAY, "cg_offset"), -0.0745, 0.149, np.array([np.nan]), layer="dissipative")
    assert [(t.below, t.above) for t in default] == [(U, I), (I, A)]
    # ... to the accuracy this change is defined to.  It is bisected to 1e-9 of its bracket
    # (``tolerance``), but the change itself is where the leading real part, which grows
    # like l from 0, meets its resolution CONDITIONED_RTOL kappa ||M||; round-off in that
    # real part is up to eps kappa ||M||, so the point where the verdict flips is defined
    # to eps / CONDITIONED_RTOL = 2.2e-6 of its value.  Two kernels put it 1.1e-8 apart
    # (0.0030963499442 and 0.0030963499789): within that, and outside the bisection's.
    assert default[1].value == pytest.approx(found[1].value, rel=np.finfo(float).eps / CONDITIONED_RTOL)


def _theorem3_speeds(cfg) -> tuple[float, float]:
    """Leonard's Theorem 3 for a rise along b3 at spin w, solved for the speed U (P3 = m3 U,
    Pi3 = I3 w): the energy-Casimir condition m g l = (1/m3 - 1/m1) P3^2 (eq. (46)) and the
    spectral one m g l = (1/m3 - 1/m1) P3^2 - Pi3^2 / (4 (I1 - m^2 l^2 / m1))."""
    mp = mass_properties(cfg.vehicle)
    (m1, _, m3), (i1, _, i3) = mp.mass_diag, mp.inertia_diag
    m, mgl, l, w = float(mp.mass), float(mp.mgl), float(mp.cg_offset), float(cfg.motions[0].spin)
    c = (1 / m3 - 1 / m1) * m3**2
    certified = np.sqrt(mgl / c)
    spectral = np.sqrt((mgl + (i3 * w) ** 2 / (4 * (i1 - m * m * l * l / m1))) / c)
    return float(certified), float(spectral)


@pytest.mark.slow
def test_a_spectral_band_narrower_than_a_step_has_its_two_thresholds() -> None:
    """At spin 8 rad/s the riser is spectrally stable for 0.4656 < U < 0.4900 m/s only; on a
    grid of step 0.4 m/s both thresholds are found, each with its own condition."""
    certified, spectral = _theorem3_speeds(RISER)
    assert 0 < spectral - certified < 0.03
    (found,) = thresholds(_build(RISER, "speed"), 0.0, 2.0, np.array([np.nan]), samples=6)
    assert [(t.below, t.above) for t in found] == [(L, S), (S, U)]
    assert found[0].value == pytest.approx(certified, rel=1e-9) and found[0].method == "margin"
    assert found[1].value == pytest.approx(spectral, rel=1e-9) and found[1].method == "growth"
    assert "energy-Casimir" in found[0].condition and "spectral" in found[1].condition
    for t in found:
        assert abs(t.difference) <= 1e-9 * t.value
    # What the default grid (201 samples) finds.
    (fine,) = thresholds(_build(RISER, "speed"), 0.0, 2.0, np.array([np.nan]))
    np.testing.assert_allclose([t.value for t in fine], [t.value for t in found], rtol=1e-9)


@pytest.mark.slow
def test_a_change_without_a_band_stays_one() -> None:
    """Theorem 2's pitch boundary (unstable -> lyapunov_stable, skipping two verdicts) has no
    band: it stays one threshold, at the closed form."""
    cfg = parse_config("""
semiaxes: [1.0, 0.5, 0.3]
cg_offset: 0.05
equilibria: [{name: sway, axis: b2, speed: 1.0}]
""")
    (found,) = thresholds(_build(cfg, "cg_offset"), 0.001, 0.3, np.array([np.nan]), samples=5)
    assert len(found) == 1 and (found[0].below, found[0].above) == (U, L)
    assert found[0].difference == pytest.approx(0.0, abs=1e-9 * found[0].value)


@pytest.mark.slow
def test_dissipative_thresholds_are_polished_to_the_growth_root() -> None:
    """The finned REMUS at l = 0 (elevator 0.03 m^2), cruising: the rudder area where the
    sway-yaw growth crosses zero (unstable -> inconclusive: roll is undamped at l = 0),
    S* = 2 m1 (m2 - m1) / (rho c_La |x| m2) in closed form (docs/fins.md)."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "configs" / "remus100_finned.yaml").read_text()
    text = text.replace("cg_offset: 0.02", "cg_offset: 0.0")
    head, _, tail = text.partition("name: elevator")
    cfg = parse_config(head + "name: elevator" + tail.replace("area: 0.0133", "area: 0.03", 1))
    motion = [m for m in cfg.motions if m.name == "cruise-1.0"][0]
    build = lambda p, q: apply_parameters(cfg.vehicle, motion, {"hydrodynamics.fins.0.area": p})  # noqa: E731
    (found,) = thresholds(build, 0.0, 0.133, np.array([np.nan]), layer="dissipative")
    (t,) = found
    assert (t.below, t.above) == (U, I) and t.method == "growth"
    mp = mass_properties(cfg.vehicle)
    m1, m2 = float(mp.mass_diag[0]), float(mp.mass_diag[1])
    rudder = cfg.vehicle.hydrodynamics.fins[0]
    s_star = 2 * m1 * (m2 - m1) / (float(cfg.vehicle.fluid_density) * rudder.lift_slope * abs(rudder.x) * m2)
    assert t.value == pytest.approx(s_star, rel=1e-9)
