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

import itertools

import numpy as np
import pytest

from vehstab.pipeline.analysis import analyze, classify
from vehstab.stability.ideal.theorems import THEOREM_IDS
from vehstab.physics.equilibria import AxialMotion
from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.vehicle import Vehicle

G = 9.81
UNSTABLE, INCONCLUSIVE, SPECTRAL, LYAPUNOV = 0, 1, 2, 3
GAP = 1e-3          # relative distance from a boundary required of random cases
STEP = 1e-6         # relative step across a boundary in the deterministic tests


def run(vehicle: Vehicle, motion: AxialMotion):
    batch = classify(vehicle, motion)
    assert np.all(batch.error_code == -1), [batch.error(i) for i in range(len(batch))]
    return batch


# --------------------------------------------------------------------------- Theorem 1

def _log_uniform(rng: np.random.Generator, lo: float, hi: float, n: int) -> np.ndarray:
    """n draws, uniform in log between lo and hi, the two ends first."""
    return np.exp(np.concatenate([[np.log(lo), np.log(hi)], rng.uniform(np.log(lo), np.log(hi), n - 2)]))


def _signed(rng: np.random.Generator, lo: float, hi: float, n: int) -> np.ndarray:
    return _log_uniform(rng, lo, hi, n) * rng.choice([-1.0, 1.0], n)


def _away(lhs: np.ndarray, rhs: np.ndarray, scale: np.ndarray | float = 0.0) -> np.ndarray:
    """|lhs - rhs| > GAP max(|lhs|, |rhs|), and > 1e-6 of the natural size of the terms (so
    that 0 against 1e-300, e.g. a sphere with no spin, counts as the boundary it is)."""
    gap = np.abs(lhs - rhs)
    return (gap > GAP * np.maximum(np.abs(lhs), np.abs(rhs))) & (gap > 1e-6 * np.asarray(scale))


# Random cases as the rows of one batch (each point's verdict is its own): a hypothesis run
# drew 200 one at a time, 12 to 25 ms each; 1000 draws from the same distributions, the
# ends of each range among them, classified at once cost about 15 of those.  At least 200
# must be away from the boundary, and every verdict the theorem gives must occur.
RANDOM_CASES = 1000


def test_theorem1_random() -> None:
    rng = np.random.default_rng(101)
    n = RANDOM_CASES
    a, ratio, speed = _log_uniform(rng, 0.05, 5.0, n), rng.permutation(_log_uniform(rng, 0.2, 5.0, n)), \
        rng.permutation(_signed(rng, 0.01, 10.0, n))
    spin = np.where(rng.random(n) < 0.25, 0.0, rng.permutation(_signed(rng, 1e-3, 30.0, n)))
    c = a * ratio
    mp = mass_properties(Vehicle(semiaxes=np.stack([a, a, c], axis=-1), cg_offset=0.0))
    u = speed * np.sqrt(G * np.maximum(a, c))
    omega = spin * u / a                       # spin scaled so that both sides are comparable
    m, i = mp.mass_diag, mp.inertia_diag
    lhs = (i[:, 2] * omega / (m[:, 2] * u)) ** 2
    rhs = 4.0 * i[:, 0] * (1.0 / m[:, 2] - 1.0 / m[:, 0])
    keep = _away(lhs, rhs, 4.0 * i[:, 0] / m[:, 0])
    assert keep.sum() >= 200
    a, c, u, omega, lhs, rhs = a[keep], c[keep], u[keep], omega[keep], lhs[keep], rhs[keep]
    batch = run(Vehicle(semiaxes=np.stack([a, a, c], axis=-1), cg_offset=0.0),
                AxialMotion("t1", axis=2, speed=u, spin=omega))
    expected = np.where(lhs > rhs, LYAPUNOV, UNSTABLE)
    assert set(expected.tolist()) == {LYAPUNOV, UNSTABLE}
    wrong = np.flatnonzero(batch.verdict != expected)
    assert not wrong.size, [(lhs[k], rhs[k], batch.margin[k], batch.growth_rate[k]) for k in wrong[:5]]
    assert {THEOREM_IDS[k] for k in batch.ideal.closed_form.index} == {"leonard1997-theorem1"}
    np.testing.assert_array_equal(batch.ideal.closed_form.verdict, batch.verdict)
    np.testing.assert_allclose(batch.ideal.closed_form.lhs[:, 0], lhs, rtol=1e-12, atol=0)
    np.testing.assert_allclose(batch.ideal.closed_form.rhs[:, 0], rhs, rtol=1e-12, atol=1e-300)
    # Oblate (c < a): m3 > m1, so the motion is stable at any spin.
    oblate = c < a * (1 - 1e-6)
    assert oblate.any() and np.all(expected[oblate] == LYAPUNOV)


# --------------------------------------------------------------------------- Theorem 2

def theorem2_conditions(mp, k: int, u: float) -> list[tuple[float, float]]:
    """The three conditions lhs > rhs of Theorem 2 for translation along b_k at speed u."""
    m = mp.mass_diag
    mk, mj, m3 = float(m[k]), float(m[1 - k]), float(m[2])
    mgl = float(mp.mgl)
    pk = mk * u
    return [(mk, mj), (mgl, 0.0), (mgl, (1.0 / mk - 1.0 / m3) * pk**2)]


def _theorem2_cases(rng: np.random.Generator, n: int, inertia: str):
    """n vehicles of test_theorem2_random's distributions: semiaxes size x (1, r1, r2) in a
    random order, |l| = 0.002 to 0.2 of the shortest, translating along b1 or b2, with the
    homogeneous inertia, principal moments from second moments (the triangle inequalities
    hold), or any positive moments that are a body's; and their speeds and axes."""
    size = _log_uniform(rng, 0.1, 10.0, n)
    r1, r2 = (rng.permutation(_log_uniform(rng, 0.2, 1.0, n)) for _ in range(2))
    order = np.array(list(itertools.permutations(range(3))))[rng.integers(0, 6, n)]
    a = np.take_along_axis(np.stack([size, size * r1, size * r2], axis=-1), order, axis=1)
    cg = rng.permutation(_signed(rng, 0.002, 0.2, n)) * a.min(axis=1)
    axis = rng.integers(0, 2, n)
    speed = rng.permutation(_signed(rng, 0.01, 5.0, n)) * np.sqrt(G * a.max(axis=1))
    moments = None
    unit = (1025.0 * 4.0 / 3.0 * np.pi * a.prod(axis=1) * a.max(axis=1) ** 2)[:, None]
    if inertia == "triangle":
        s = rng.uniform(0.03, 0.3, (n, 3))
        moments = unit * (s.sum(axis=1, keepdims=True) - s)          # I1 = s2 + s3 etc.
    elif inertia == "any":
        s = rng.uniform(0.05, 0.6, (4 * n, 3))
        s = s[2 * s.max(axis=1) <= s.sum(axis=1)][:n]
        assert len(s) == n
        moments = unit * s
    return Vehicle(semiaxes=a, fluid_density=1025.0, cg_offset=cg, inertia=moments), axis, speed


@pytest.mark.slow
def test_theorem2_random() -> None:
    rng = np.random.default_rng(202)
    for inertia in ("homogeneous", "triangle", "any"):
        vehicles, axis, u = _theorem2_cases(rng, RANDOM_CASES, inertia)
        mp = mass_properties(vehicles)
        rows = np.arange(RANDOM_CASES)
        m = mp.mass_diag
        mk, mj = m[rows, axis], m[rows, 1 - axis]
        conditions = [(mk, mj), (mp.mgl, np.zeros(RANDOM_CASES)),
                      (mp.mgl, (1.0 / mk - 1.0 / m[:, 2]) * (mk * u) ** 2)]        # theorem2_conditions
        for j in range(3):
            one = mass_properties(Vehicle(semiaxes=vehicles.semiaxes[j], fluid_density=1025.0,
                                          cg_offset=float(vehicles.cg_offset[j]),
                                          inertia=None if vehicles.inertia is None else vehicles.inertia[j]))
            np.testing.assert_allclose(theorem2_conditions(one, int(axis[j]), float(u[j])),
                                       [(lhs[j], rhs[j]) for lhs, rhs in conditions], rtol=1e-12)
        keep = np.logical_and.reduce([_away(lhs, rhs) for lhs, rhs in conditions])
        assert keep.sum() >= 200, inertia
        k = np.flatnonzero(keep)
        batch = run(Vehicle(semiaxes=vehicles.semiaxes[k], fluid_density=1025.0, cg_offset=vehicles.cg_offset[k],
                            inertia=None if vehicles.inertia is None else vehicles.inertia[k]),
                    AxialMotion("t2", axis=axis[k], speed=u[k], spin=0.0))
        stable = np.logical_and.reduce([lhs[k] > rhs[k] for lhs, rhs in conditions])
        expected = np.where(stable, LYAPUNOV, UNSTABLE)
        assert set(expected.tolist()) == {LYAPUNOV, UNSTABLE}, inertia
        wrong = np.flatnonzero(batch.verdict != expected)
        assert not wrong.size, (inertia, [([(lhs[k][j], rhs[k][j]) for lhs, rhs in conditions], batch.margin[j],
                                           batch.growth_rate[j]) for j in wrong[:5]])
        assert {THEOREM_IDS[j] for j in batch.ideal.closed_form.index} == {"leonard1997-theorem2"}
        np.testing.assert_array_equal(batch.ideal.closed_form.verdict, batch.verdict)
        # Generic point (P not parallel to Gamma): 3 Casimirs, no symmetry integral.
        assert np.all(batch.points.orbit_dim == 6) and np.all(batch.ideal.spectrum.structural_zeros == 3)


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


def test_theorem3_random() -> None:
    rng = np.random.default_rng(303)
    n = RANDOM_CASES
    a, ratio = _log_uniform(rng, 0.05, 5.0, n), rng.permutation(_log_uniform(rng, 0.2, 5.0, n))
    cg, speed = rng.permutation(_signed(rng, 0.002, 0.2, n)), rng.permutation(_signed(rng, 0.01, 5.0, n))
    spin = np.concatenate([[-20.0, 20.0, 0.0], rng.uniform(-20.0, 20.0, n - 3)])
    c = a * ratio
    vehicles = Vehicle(semiaxes=np.stack([a, a, c], axis=-1), cg_offset=cg * np.minimum(a, c))
    mp = mass_properties(vehicles)
    u = speed * np.sqrt(G * np.maximum(a, c))
    omega = spin * np.sqrt(G / np.maximum(a, c))
    m, i = mp.mass_diag, mp.inertia_diag
    munk = (1.0 / m[:, 2] - 1.0 / m[:, 0]) * (m[:, 2] * u) ** 2          # theorem3_sides, batched
    mgl, spectral, certified = mp.mgl, munk - (i[:, 2] * omega) ** 2 * mp.inv_a[:, 0, 0] / 4.0, munk
    keep = _away(mgl, spectral) & _away(mgl, certified)
    assert keep.sum() >= 200
    k = np.flatnonzero(keep)
    for j in k[:3]:                                   # the batched sides are theorem3_sides'
        one = mass_properties(Vehicle(semiaxes=[a[j], a[j], c[j]], cg_offset=float(vehicles.cg_offset[j])))
        np.testing.assert_allclose(theorem3_sides(one, u[j], omega[j]), (mgl[j], spectral[j], certified[j]),
                                   rtol=1e-12)
    batch = run(Vehicle(semiaxes=vehicles.semiaxes[k], cg_offset=vehicles.cg_offset[k]),
                AxialMotion("t3", axis=2, speed=u[k], spin=omega[k]))
    mgl, spectral, certified = mgl[k], spectral[k], certified[k]
    expected = np.where(mgl < spectral, UNSTABLE, np.where(mgl > certified, LYAPUNOV, SPECTRAL))
    assert set(expected.tolist()) == {UNSTABLE, SPECTRAL, LYAPUNOV}
    wrong = np.flatnonzero(batch.verdict != expected)
    assert not wrong.size, [(mgl[j], spectral[j], certified[j], batch.margin[j], batch.growth_rate[j])
                            for j in wrong[:5]]
    assert {THEOREM_IDS[j] for j in batch.ideal.closed_form.index} == {"leonard1997-theorem3"}
    np.testing.assert_array_equal(batch.ideal.closed_form.verdict, batch.verdict)
    # Nongeneric (P || Gamma): 4-D orbit; the certificate uses only Casimirs and Pi3.
    assert np.all(batch.points.orbit_dim == 4)
    assert {batch.ideal.certificate.conserved(j) for j in range(len(k))} == {("P.Gamma", "|P|^2", "|Gamma|^2", "Pi3")}
    spectral_only = expected == SPECTRAL
    assert np.all(batch.margin[spectral_only] < -batch.ideal.tolerances.margin_tol)     # no certificate, honestly


def test_theorem3_random_critical_spins() -> None:
    """The spin term of Theorem 3's spectral condition, at random vehicles: each bottom-heavy
    axisymmetric vehicle rising too fast for the spin-free bound is unstable just below its
    critical spin Pi3* = sqrt(4 ((1/m3 - 1/m1) P3^2 - m g l) / A11) and spectrally stable just
    above it (1e-4 either side).  Away from the boundary (``test_theorem3_random``) an error
    of a few per cent in the spin term rarely changes a verdict; here every case would."""
    rng = np.random.default_rng(304)
    n = 400
    a, ratio = _log_uniform(rng, 0.05, 5.0, n), rng.permutation(_log_uniform(rng, 0.2, 5.0, n))
    c = a * ratio
    vehicles = Vehicle(semiaxes=np.stack([a, a, c], axis=-1), cg_offset=_log_uniform(rng, 0.002, 0.2, n) * np.minimum(a, c))
    mp = mass_properties(vehicles)
    m, i = mp.mass_diag, mp.inertia_diag
    u = rng.permutation(_log_uniform(rng, 0.05, 5.0, n)) * np.sqrt(G * np.maximum(a, c))
    munk = (1.0 / m[:, 2] - 1.0 / m[:, 0]) * (m[:, 2] * u) ** 2
    keep = np.flatnonzero(munk > 1.01 * mp.mgl)                    # a spin is needed, and there is a band
    assert len(keep) >= 100
    star = np.sqrt(4 * (munk[keep] - mp.mgl[keep]) / mp.inv_a[keep, 0, 0]) / i[keep, 2]
    factors = np.array([1 - 1e-4, 1 + 1e-4])
    semiaxes = np.repeat(vehicles.semiaxes[keep], 2, axis=0)
    batch = run(Vehicle(semiaxes=semiaxes, cg_offset=np.repeat(vehicles.cg_offset[keep], 2)),
                AxialMotion("t3*", axis=2, speed=np.repeat(u[keep], 2), spin=(star[:, None] * factors).ravel()))
    verdict = batch.verdict.reshape(-1, 2)
    wrong = np.flatnonzero((verdict[:, 0] != UNSTABLE) | (verdict[:, 1] != SPECTRAL))
    assert not wrong.size, [(semiaxes[2 * j].tolist(), float(star[j]), verdict[j].tolist()) for j in wrong[:5]]
    np.testing.assert_array_equal(batch.ideal.closed_form.verdict, batch.verdict)    # the closed form's sides too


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
