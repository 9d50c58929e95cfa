"""Leonard's Theorems 1-3 (physics.md, corrected) against the numerical verdict of ``classify``.

Each closed form is computed here from the mass properties, independently of
vehstab.stability.ideal.theorems, and compared with the verdict from the spectrum and the
energy-Casimir test.  Random cases keep away from the boundaries (relative gap > 1e-3);
deterministic tests then walk across each boundary at 1e-6 relative.

Theorem 3 follows the implemented deviation from physics.md: the spin-dependent condition
is the SPECTRAL boundary, and the energy-Casimir certificate (Casimirs and Pi3 only, no
sub-Casimirs) proves only the spin-free m g l > (1/m3 - 1/m1) P3^2 (Leonard's eq. (46));
in between the verdict is spectrally_stable.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from vehstab.pipeline.analysis import analyze, classify
from vehstab.stability.ideal.theorems import THEOREM_IDS
from vehstab.physics.equilibria import AxialMotion
from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.vehicle import Vehicle

G = 9.81
UNSTABLE, INCONCLUSIVE, SPECTRAL, LYAPUNOV = 0, 1, 2, 3
GAP = 1e-3          # relative distance from a boundary required of random cases
STEP = 1e-6         # relative step across a boundary in the deterministic tests


def away(lhs: float, rhs: float, scale: float = 0.0) -> bool:
    """|lhs - rhs| > GAP max(|lhs|, |rhs|), and > 1e-6 of the natural size of the terms (so
    that 0 against 1e-300, e.g. a sphere with no spin, counts as the boundary it is)."""
    gap = abs(lhs - rhs)
    return gap > GAP * max(abs(lhs), abs(rhs)) and gap > 1e-6 * scale


def run(vehicle: Vehicle, motion: AxialMotion):
    batch = classify(vehicle, motion)
    assert np.all(batch.error_code == -1), [batch.error(i) for i in range(len(batch))]
    return batch


log_uniform = lambda lo, hi: st.floats(np.log(lo), np.log(hi)).map(np.exp)
signed = lambda lo, hi: st.tuples(log_uniform(lo, hi), st.sampled_from([-1.0, 1.0])).map(
    lambda t: t[0] * t[1])


# --------------------------------------------------------------------------- Theorem 1

@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(radius=log_uniform(0.05, 5.0), ratio=log_uniform(0.2, 5.0), speed=signed(0.01, 10.0),
       spin=st.one_of(st.just(0.0), signed(1e-3, 30.0)))
def test_theorem1_random(radius: float, ratio: float, speed: float, spin: float) -> None:
    a, c = radius, radius * ratio
    vehicle = Vehicle(semiaxes=[a, a, c], cg_offset=0.0)
    mp = mass_properties(vehicle)
    u = speed * np.sqrt(G * max(a, c))
    omega = spin * u / a                       # spin scaled so that both sides are comparable
    m, i = mp.mass_diag, mp.inertia_diag
    pi3, p3 = float(i[2]) * omega, float(m[2]) * u
    lhs = (pi3 / p3) ** 2
    rhs = 4.0 * float(i[0]) * (1.0 / float(m[2]) - 1.0 / float(m[0]))
    assume(away(lhs, rhs, 4.0 * float(i[0]) / float(m[0])))
    batch = run(vehicle, AxialMotion("t1", axis=2, speed=u, spin=omega))
    expected = LYAPUNOV if lhs > rhs else UNSTABLE
    event(f"expected verdict {expected}")
    assert batch.verdict[0] == expected, (lhs, rhs, batch.margin[0], batch.growth_rate[0])
    assert THEOREM_IDS[batch.ideal.closed_form.index[0]] == "leonard1997-theorem1"
    assert batch.ideal.closed_form.verdict[0] == batch.verdict[0]
    np.testing.assert_allclose(batch.ideal.closed_form.lhs[0, 0], lhs, rtol=1e-12, atol=0)
    np.testing.assert_allclose(batch.ideal.closed_form.rhs[0, 0], rhs, rtol=1e-12, atol=1e-300)
    # Oblate (c < a): m3 > m1, so the motion is stable at any spin.
    if c < a * (1 - 1e-6):
        assert expected == LYAPUNOV


# --------------------------------------------------------------------------- Theorem 2

inertia_strategy = st.one_of(
    st.none(),                                                       # homogeneous ellipsoid
    # second moments s_i >= 0: I1 = s2+s3 etc. satisfy the triangle inequalities
    st.tuples(*[st.floats(0.03, 0.3)] * 3).map(lambda s: ("triangle", s)),
    # arbitrary positive principal values, kept where they are a body's (a Vehicle refuses
    # moments that violate the triangle inequality, as the config does)
    st.tuples(*[st.floats(0.05, 0.6)] * 3).filter(lambda s: 2 * max(s) <= sum(s)).map(lambda s: ("any", s)),
)


def make_inertia(spec, semiaxes: np.ndarray, rho: float):
    if spec is None:
        return None
    kind, s = spec
    m = rho * 4.0 / 3.0 * np.pi * float(np.prod(semiaxes))
    unit = m * float(np.max(semiaxes)) ** 2
    if kind == "triangle":
        return unit * np.array([s[1] + s[2], s[0] + s[2], s[0] + s[1]])
    return unit * np.array(s)


def theorem2_conditions(mp, k: int, u: float) -> list[tuple[float, float]]:
    """The three conditions lhs > rhs of Theorem 2 for translation along b_k at speed u."""
    m = mp.mass_diag
    mk, mj, m3 = float(m[k]), float(m[1 - k]), float(m[2])
    mgl = float(mp.mgl)
    pk = mk * u
    return [(mk, mj), (mgl, 0.0), (mgl, (1.0 / mk - 1.0 / m3) * pk**2)]


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(size=log_uniform(0.1, 10.0), ratios=st.tuples(log_uniform(0.2, 1.0), log_uniform(0.2, 1.0)),
       order=st.permutations([0, 1, 2]), cg=signed(0.002, 0.2), axis=st.sampled_from([0, 1]),
       speed=signed(0.01, 5.0), inertia=inertia_strategy)
def test_theorem2_random(size, ratios, order, cg, axis, speed, inertia) -> None:
    a = np.array([size, size * ratios[0], size * ratios[1]])[list(order)]
    rho = 1025.0
    vehicle = Vehicle(semiaxes=a, fluid_density=rho, cg_offset=cg * float(a.min()),
                      inertia=make_inertia(inertia, a, rho))
    mp = mass_properties(vehicle)
    u = speed * np.sqrt(G * float(a.max()))
    conditions = theorem2_conditions(mp, axis, u)
    assume(all(away(lhs, rhs) for lhs, rhs in conditions))
    batch = run(vehicle, AxialMotion("t2", axis=axis, speed=u, spin=0.0))
    stable = all(lhs > rhs for lhs, rhs in conditions)
    event("stable" if stable else "unstable: " + ", ".join(
        name for name, (lhs, rhs) in zip(("yaw", "top-heavy", "pitch"), conditions) if lhs < rhs))
    assert batch.verdict[0] == (LYAPUNOV if stable else UNSTABLE), (conditions, batch.margin[0],
                                                                   batch.growth_rate[0])
    assert THEOREM_IDS[batch.ideal.closed_form.index[0]] == "leonard1997-theorem2"
    assert batch.ideal.closed_form.verdict[0] == batch.verdict[0]
    # Generic point (P not parallel to Gamma): 3 Casimirs, no symmetry integral.
    assert batch.points.orbit_dim[0] == 6 and batch.ideal.spectrum.structural_zeros[0] == 3


def _top_heavy_batch(seed: int, n: int, explicit_inertia: bool):
    """n random top-heavy vehicles translating along b1 or b2; half of them ordered
    a1 < a2 < a3 (so m1 > m2 > m3) and moving at up to 10 sqrt(g a)."""
    rng = np.random.default_rng(seed)
    a = np.exp(rng.uniform(-1.5, 1.5, size=(n, 3)))
    a[: n // 2] = np.sort(a[: n // 2], axis=1)
    cg = -rng.uniform(0.001, 0.3, size=n) * a.min(axis=1)
    axis = rng.integers(0, 2, size=n)
    fast = np.where(np.arange(n) < n // 2, 10.0, 1.0)
    speed = rng.uniform(-1.0, 1.0, size=n) * fast * np.sqrt(G * a.max(axis=1))
    inertia = None
    if explicit_inertia:
        m = 1025.0 * 4.0 / 3.0 * np.pi * a.prod(axis=1)
        # I1 = s2 + s3 etc. from random second moments: principal moments of a body (a Vehicle
        # refuses moments that violate the triangle inequality)
        s = rng.uniform(0.025, 0.3, size=(n, 3))
        inertia = (m * a.max(axis=1) ** 2)[:, None] * (s.sum(axis=1, keepdims=True) - s)
    batch = run(Vehicle(semiaxes=a, cg_offset=cg, inertia=inertia), AxialMotion("top", axis=axis, speed=speed))
    return batch, a, axis


@pytest.mark.parametrize("explicit_inertia", [False, True])
def test_theorem2_top_heavy_always_unstable(explicit_inertia: bool) -> None:
    """Top-heavy horizontal translation is unstable at any speed, including the ordering
    m1 > m2 > m3 at high speed where the paper claims an exceptional spectrally stable case
    (physics.md: not reproduced; the computed spectrum is trusted).

    Measured refinement of physics.md's "real eigenvalue pair": when the motion is along the
    SHORTER horizontal axis (m_k > m_j) the leading eigenvalue is real.  Along the longer axis
    the Munk (yaw) and gravity instabilities can merge into a complex quartet that leads, and
    with non-uniform inertias about 1 case in 2000 then has no real pair at all; those cases
    are still unstable by a wide margin.
    """
    n = 400
    batch, _semiaxes, axis = _top_heavy_batch(31 + explicit_inertia, n, explicit_inertia)
    m = batch.mp.mass_diag
    assert np.sum((m[:, 0] > m[:, 1]) & (m[:, 1] > m[:, 2]) & (axis == 0)) >= 50
    assert np.all(batch.mp.mgl < 0)
    assert np.all(batch.verdict == UNSTABLE)
    assert np.all(batch.growth_rate > 10 * batch.ideal.growth_tol)
    assert np.all(batch.ideal.closed_form.verdict == UNSTABLE)
    rows = np.arange(n)
    shorter = m[rows, axis] > m[rows, 1 - axis]
    assert shorter.sum() >= 100
    for i in np.flatnonzero(shorter):
        eig = batch.ideal.spectrum.at(i)
        lead = eig[np.argmax(eig.real)]
        assert abs(lead.imag) <= 1e-9 * abs(lead), eig
        # ... and it comes with its partner -lambda (Hamiltonian symmetry).
        assert np.min(np.abs(eig + lead)) <= 1e-9 * abs(lead)


# --------------------------------------------------------------------------- Theorem 3

def theorem3_sides(mp, u: float, omega: float) -> tuple[float, float, float]:
    """m g l, the spectral bound (1/m3 - 1/m1) P3^2 - Pi3^2 A11 / 4 and the energy-Casimir
    bound (1/m3 - 1/m1) P3^2, with Pi3 = I3 omega, P3 = m3 U and 1/A11 = I1 - m^2 l^2/m1."""
    m, i = mp.mass_diag, mp.inertia_diag
    p3, pi3 = float(m[2]) * u, float(i[2]) * omega
    munk = (1.0 / float(m[2]) - 1.0 / float(m[0])) * p3**2
    a11 = float(mp.inv_a[0, 0])
    return float(mp.mgl), munk - pi3**2 * a11 / 4.0, munk


def test_theorem3_effective_inertia() -> None:
    mp = mass_properties(Vehicle(semiaxes=[0.4, 0.4, 1.1], cg_offset=0.05))
    m1, i1, ml = float(mp.mass_diag[0]), float(mp.inertia_diag[0]), float(mp.mass * mp.cg_offset)
    np.testing.assert_allclose(1.0 / mp.inv_a[0, 0], i1 - ml**2 / m1, rtol=1e-14, atol=0)


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(radius=log_uniform(0.05, 5.0), ratio=log_uniform(0.2, 5.0), cg=signed(0.002, 0.2),
       speed=signed(0.01, 5.0), spin=st.floats(-20.0, 20.0))
def test_theorem3_random(radius: float, ratio: float, cg: float, speed: float, spin: float) -> None:
    a, c = radius, radius * ratio
    vehicle = Vehicle(semiaxes=[a, a, c], cg_offset=cg * min(a, c))
    mp = mass_properties(vehicle)
    u = speed * np.sqrt(G * max(a, c))
    omega = spin * np.sqrt(G / max(a, c))
    mgl, spectral, certified = theorem3_sides(mp, u, omega)
    assume(away(mgl, spectral) and away(mgl, certified))
    batch = run(vehicle, AxialMotion("t3", axis=2, speed=u, spin=omega))
    if mgl < spectral:
        expected = UNSTABLE
    elif mgl > certified:
        expected = LYAPUNOV
    else:
        expected = SPECTRAL
    event(f"expected verdict {expected}")
    assert batch.verdict[0] == expected, (mgl, spectral, certified, batch.margin[0], batch.growth_rate[0])
    assert THEOREM_IDS[batch.ideal.closed_form.index[0]] == "leonard1997-theorem3"
    assert batch.ideal.closed_form.verdict[0] == batch.verdict[0]
    # Nongeneric (P || Gamma): 4-D orbit; the certificate uses only Casimirs and Pi3.
    assert batch.points.orbit_dim[0] == 4
    assert batch.ideal.certificate.conserved(0) == ("P.Gamma", "|P|^2", "|Gamma|^2", "Pi3")
    if expected == SPECTRAL:
        assert batch.margin[0] < -batch.ideal.tolerances.margin_tol      # no certificate, honestly


def test_theorem3_spectral_band_is_reached() -> None:
    """The in-between band exists: a prolate bottom-heavy vehicle rising too fast for the
    spin-free condition but spun fast enough is spectrally, not Lyapunov, stable; the same
    motion without spin is unstable."""
    vehicle = Vehicle(semiaxes=[0.5, 0.5, 1.2], cg_offset=0.02)
    mp = mass_properties(vehicle)
    u = 2.0
    mgl, spectral, certified = theorem3_sides(mp, u, 0.0)
    assert spectral == certified > mgl > 0
    batch = run(vehicle, AxialMotion("band", axis=2, speed=u, spin=np.array([0.0, 30.0])))
    assert batch.verdict.tolist() == [UNSTABLE, SPECTRAL]


# --------------------------------------------------------------------------- boundaries

def sweep(vehicle: Vehicle, axis: int, speed, spin):
    """Verdicts just below, at and just above a critical parameter, and the same three
    points computed one by one (the boundary verdict must not depend on the batch)."""
    batch = run(vehicle, AxialMotion("b", axis=axis, speed=speed, spin=spin))
    speed_b, spin_b = np.broadcast_arrays(np.asarray(speed, float), np.asarray(spin, float))
    single = [int(run(vehicle, AxialMotion("s", axis=axis, speed=float(u), spin=float(w))).verdict[0])
              for u, w in zip(speed_b, spin_b)]
    assert batch.verdict.tolist() == single
    return batch


FACTORS = np.array([1 - STEP, 1.0, 1 + STEP])


def test_boundary_theorem1_critical_spin() -> None:
    """Prolate, l = 0: omega* = m3 U sqrt(4 I1 (1/m3 - 1/m1)) / I3.  Observed: unstable
    below, lyapunov_stable above, inconclusive exactly at omega* (margin ~1e-16, growth
    ~1e-7 from the Jordan block, below the 1e-6 relative tolerance)."""
    vehicle = Vehicle(semiaxes=[0.5, 0.5, 1.2])
    mp = mass_properties(vehicle)
    m, i = mp.mass_diag, mp.inertia_diag
    u = 1.3
    omega = float(m[2]) * u * np.sqrt(4 * float(i[0]) * (1 / float(m[2]) - 1 / float(m[0]))) / float(i[2])
    batch = sweep(vehicle, 2, u, omega * FACTORS)
    assert batch.verdict.tolist() == [UNSTABLE, INCONCLUSIVE, LYAPUNOV]
    assert batch.ideal.closed_form.verdict.tolist() == [UNSTABLE, INCONCLUSIVE, LYAPUNOV]
    assert abs(batch.margin[1]) <= batch.ideal.tolerances.margin_tol
    # Spin direction does not matter.
    assert sweep(vehicle, 2, -u, -omega * FACTORS).verdict.tolist() == [UNSTABLE, INCONCLUSIVE, LYAPUNOV]


@pytest.mark.parametrize("axis, semiaxes", [(0, [0.5, 1.0, 0.3]), (1, [1.0, 0.5, 0.3])])
def test_boundary_theorem2_critical_pitch_speed(axis: int, semiaxes: list[float]) -> None:
    """Along the shorter horizontal axis, b3 shortest: U* with m g l = (1/m_k - 1/m3)(m_k U*)^2.
    Observed: lyapunov_stable below, unstable above, inconclusive at U*, for either sign of U."""
    vehicle = Vehicle(semiaxes=semiaxes, cg_offset=0.02)
    mp = mass_properties(vehicle)
    mk, m3 = float(mp.mass_diag[axis]), float(mp.mass_diag[2])
    u_star = np.sqrt(float(mp.mgl) / ((1 / mk - 1 / m3) * mk**2))
    for sign in (1.0, -1.0):
        batch = sweep(vehicle, axis, sign * u_star * FACTORS, 0.0)
        assert batch.verdict.tolist() == [LYAPUNOV, INCONCLUSIVE, UNSTABLE]
        assert batch.ideal.closed_form.verdict.tolist() == [LYAPUNOV, INCONCLUSIVE, UNSTABLE]


def test_boundary_theorem2_yaw_equal_horizontal_axes() -> None:
    """m1 = m2 (a1 = a2): moving along b1 is stable when a1 is the shorter, unstable when the
    longer; inconclusive at equality."""
    verdicts = []
    for f in FACTORS:
        vehicle = Vehicle(semiaxes=[0.5 * f, 0.5, 0.3], cg_offset=0.02)
        verdicts.append(int(run(vehicle, AxialMotion("yaw", axis=0, speed=0.3)).verdict[0]))
    assert verdicts == [LYAPUNOV, INCONCLUSIVE, UNSTABLE]


def test_boundary_theorem3_spectral_critical_spin() -> None:
    """Prolate, bottom-heavy, rising faster than the spin-free bound allows: the critical spin
    Pi3* = sqrt(4 ((1/m3 - 1/m1) P3^2 - m g l) / A11).  Observed: unstable below,
    spectrally_stable above, and spectrally_stable AT omega* too (growth ~3e-8 from the Jordan
    block is below tolerance, and the energy-Casimir margin stays clearly negative, so the
    numeric verdict cannot be `inconclusive`; the closed-form cross-check reports
    inconclusive there)."""
    vehicle = Vehicle(semiaxes=[0.5, 0.5, 1.2], cg_offset=0.02)
    mp = mass_properties(vehicle)
    u = 2.0
    mgl, _, certified = theorem3_sides(mp, u, 0.0)
    assert certified > mgl
    omega = np.sqrt(4 * (certified - mgl) / float(mp.inv_a[0, 0])) / float(mp.inertia_diag[2])
    batch = sweep(vehicle, 2, u, omega * FACTORS)
    assert batch.verdict.tolist() == [UNSTABLE, SPECTRAL, SPECTRAL]
    assert batch.ideal.closed_form.verdict.tolist() == [UNSTABLE, INCONCLUSIVE, SPECTRAL]
    assert batch.growth_rate[1] <= batch.ideal.growth_tol[1]
    assert np.all(batch.margin < -1e-3)


def test_boundary_theorem3_energy_casimir_critical_speed() -> None:
    """U* with m g l = (1/m3 - 1/m1)(m3 U*)^2.  With a strong spin: lyapunov_stable below,
    spectrally_stable above (gyroscopic), inconclusive at U*.  Without spin the two Theorem 3
    bounds coincide: lyapunov_stable / inconclusive / unstable."""
    vehicle = Vehicle(semiaxes=[0.5, 0.5, 1.2], cg_offset=0.02)
    mp = mass_properties(vehicle)
    m1, m3 = float(mp.mass_diag[0]), float(mp.mass_diag[2])
    u_star = np.sqrt(float(mp.mgl) / ((1 / m3 - 1 / m1) * m3**2))
    spun = sweep(vehicle, 2, u_star * FACTORS, 3.0)
    assert spun.verdict.tolist() == [LYAPUNOV, INCONCLUSIVE, SPECTRAL]
    assert spun.ideal.closed_form.verdict.tolist() == [LYAPUNOV, INCONCLUSIVE, SPECTRAL]
    still = sweep(vehicle, 2, -u_star * FACTORS, 0.0)
    assert still.verdict.tolist() == [LYAPUNOV, INCONCLUSIVE, UNSTABLE]
    assert still.ideal.closed_form.verdict.tolist() == [LYAPUNOV, INCONCLUSIVE, UNSTABLE]


# --------------------------------------------------------------------------- degenerate cases

def test_sphere_translating_is_inconclusive() -> None:
    batch = run(Vehicle(semiaxes=[0.8, 0.8, 0.8]), AxialMotion("sphere", axis=0, speed=1.0))
    assert batch.verdict[0] == INCONCLUSIVE
    assert abs(batch.margin[0]) <= batch.ideal.tolerances.margin_tol
    assert batch.growth_rate[0] <= batch.ideal.growth_tol[0]


def test_sphere_at_rest_is_lyapunov_stable() -> None:
    batch = run(Vehicle(semiaxes=[0.8, 0.8, 0.8]), AxialMotion("rest", axis=0))
    assert batch.verdict[0] == LYAPUNOV
    assert batch.margin[0] > 0


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_motionless_bottom_and_top_heavy(axis: int) -> None:
    semiaxes = [1.0, 0.6, 0.3]
    bottom = run(Vehicle(semiaxes=semiaxes, cg_offset=0.02), AxialMotion("rest", axis=axis))
    top = run(Vehicle(semiaxes=semiaxes, cg_offset=-0.02), AxialMotion("rest", axis=axis))
    assert bottom.verdict[0] == LYAPUNOV and bottom.margin[0] > 1e-4
    assert top.verdict[0] == UNSTABLE
    # The inverted pendulum: a real pair +-sigma.
    eig = top.ideal.spectrum.at(0)
    lead = eig[np.argmax(eig.real)]
    assert lead.real > 1e3 * top.ideal.growth_tol[0] and abs(lead.imag) <= 1e-9 * abs(lead)


# --------------------------------------------------------------------------- result objects

def test_analyze_reports_the_same_verdicts() -> None:
    """``analyze`` (result objects) agrees with ``classify`` on motions covering all four
    verdicts of one bottom-heavy prolate vehicle."""
    from vehstab.stability.verdicts import Verdict

    vehicle = Vehicle(semiaxes=[0.5, 0.5, 1.2], cg_offset=0.02)
    motions = [AxialMotion("rest", axis=2),                                  # lyapunov_stable
               AxialMotion("rise-fast", axis=2, speed=2.0),                  # unstable
               AxialMotion("rise-fast-spun", axis=2, speed=2.0, spin=30.0),  # spectrally_stable
               AxialMotion("broadside", axis=0, speed=0.3)]                  # a1 = a2: inconclusive (yaw)
    results = analyze(vehicle, motions)
    assert [r.verdict for r in results] == [Verdict.LYAPUNOV_STABLE, Verdict.UNSTABLE,
                                            Verdict.SPECTRALLY_STABLE, Verdict.INCONCLUSIVE]
    for motion, result in zip(motions, results):
        batch = run(vehicle, motion)
        assert result.name == motion.name
        np.testing.assert_allclose(result.growth_rate, batch.growth_rate[0], rtol=1e-12, atol=1e-300)
