"""Added mass and added inertia of an ellipsoid (Lamb 1932, section 373; Leonard 1997, App. B).

Checked against what someone else computed: Lamb's printed table for prolate spheroids, the
closed forms for spheroids, direct quadrature of the defining integrals, the sphere and the
thin circular disc, and the scaling laws.  SI units throughout.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from vehstab.physics.added_mass import (
    added_mass,
    displaced_mass,
    lamb_coefficients,
    lamb_k_factors,
)

EPS = np.finfo(float).eps

# Lamb, Hydrodynamics section 373 (R&M 623): prolate spheroid, c/a = length/breadth.
# Columns: c/a, k1 (along the axis), k2 (broadside), k' (rotation about a diameter).
LAMB_TABLE = [
    (1.00, 0.500, 0.500, 0.000),
    (1.50, 0.305, 0.621, 0.094),
    (2.00, 0.209, 0.702, 0.240),
    (2.51, 0.156, 0.763, 0.367),
    (2.99, 0.122, 0.803, 0.465),
    (3.99, 0.082, 0.860, 0.608),
    (4.99, 0.059, 0.895, 0.701),
    (6.01, 0.045, 0.918, 0.764),
    (6.97, 0.036, 0.933, 0.805),
    (8.01, 0.029, 0.945, 0.840),
    (9.02, 0.024, 0.954, 0.865),
    (9.97, 0.021, 0.960, 0.883),
]
# Measured with vehstab: the largest deviation from the printed table is 2.21e-3 (k2 at
# c/a = 2.00: 0.70421 against 0.702), from Lamb's hand computation.  From c/a = 6.97 on, the
# largest is 5.57e-4 (k' at 6.97: 0.80556 against 0.805), i.e. rounding plus ~1e-4.
LAMB_ATOL = 2.5e-3
LAMB_ATOL_SLENDER = 6e-4


def _integral(a: np.ndarray, weight) -> float:
    """a1 a2 a3 int_0^inf weight(lam) dlam / Delta(lam) by adaptive quadrature, split at
    max(a^2); the tail uses lam = 1/u^2 so that both pieces are finite intervals."""
    x = np.asarray(a, dtype=float) ** 2

    def f(lam: float) -> float:
        return weight(lam) / np.sqrt((x[0] + lam) * (x[1] + lam) * (x[2] + lam))

    s = float(x.max())
    head, _ = quad(f, 0.0, s, epsabs=0.0, epsrel=1e-13, limit=200)
    tail, _ = quad(lambda u: f(1.0 / u**2) * 2.0 / u**3, 0.0, 1.0 / np.sqrt(s),
                   epsabs=0.0, epsrel=1e-13, limit=200)
    return float(np.prod(a) * (head + tail))


def alpha_quad(a: np.ndarray, i: int) -> float:
    """Lamb's alpha0 (i=0), beta0 (1), gamma0 (2) from the defining integral."""
    x = np.asarray(a, dtype=float) ** 2
    return _integral(a, lambda lam: 1.0 / (x[i] + lam))


def k_quad(a: np.ndarray, i: int) -> float:
    """K_i = a1 a2 a3 int dlam / ((a_j^2+lam)(a_k^2+lam) Delta), = (gamma0-beta0)/(a2^2-a3^2)."""
    x = np.asarray(a, dtype=float) ** 2
    j, k = (i + 1) % 3, (i + 2) % 3
    return _integral(a, lambda lam: 1.0 / ((x[j] + lam) * (x[k] + lam)))


def lamb_p_direct(a: np.ndarray, rho: float) -> float:
    """Lamb's added inertia about b1, P = (m_f/5)(a2^2-a3^2)^2 (g0-b0) / (2(a2^2-a3^2)
    + (a2^2+a3^2)(b0-g0)), straight from the coefficients (fine for separated axes)."""
    _, b0, g0 = lamb_coefficients(a)
    d = a[1] ** 2 - a[2] ** 2
    m_f = displaced_mass(a, rho)
    return float(m_f / 5.0 * d**2 * (g0 - b0) / (2.0 * d + (a[1] ** 2 + a[2] ** 2) * (b0 - g0)))


def p_from_k(a: np.ndarray, rho: float) -> float:
    """P = (m_f/5)(a2^2-a3^2)^2 K1 / (2 - (a2^2+a3^2) K1) with K1 by quadrature.

    (physics.md prints the numerator as (a2^2-a3^2) K; substituting g0-b0 = (a2^2-a3^2) K in
    Lamb's formula gives the square, which is what the code uses and what is tested here.)
    """
    kk = k_quad(a, 0)
    d = (a[1] - a[2]) * (a[1] + a[2])
    m_f = displaced_mass(a, rho)
    return float(m_f / 5.0 * d * d * kk / (2.0 - (a[1] ** 2 + a[2] ** 2) * kk))


# --------------------------------------------------------------------------- Lamb's table

@pytest.mark.parametrize("row", LAMB_TABLE, ids=[f"c/a={r[0]:.2f}" for r in LAMB_TABLE])
def test_lamb_table_prolate(row: tuple[float, float, float, float]) -> None:
    ratio, k1, k2, kprime = row
    k = lamb_k_factors([ratio, 1.0, 1.0])
    got = np.array([k[0], k[1], k[4]])
    want = np.array([k1, k2, kprime])
    np.testing.assert_allclose(got, want, rtol=0, atol=LAMB_ATOL)
    if ratio >= 6.97:
        np.testing.assert_allclose(got, want, rtol=0, atol=LAMB_ATOL_SLENDER)
    # Axisymmetry about b1: the two broadside factors agree, and so do k2' and k3'.
    np.testing.assert_allclose(k[2], k[1], rtol=1e-14, atol=0)
    np.testing.assert_allclose(k[5], k[4], rtol=1e-12, atol=1e-15)
    # Rotation about the symmetry axis displaces no fluid.
    assert k[3] == 0.0


def test_lamb_k_factors_increase_with_slenderness() -> None:
    ratios = np.array([r[0] for r in LAMB_TABLE])
    k = lamb_k_factors(np.stack([ratios, np.ones_like(ratios), np.ones_like(ratios)], axis=-1))
    assert np.all(np.diff(k[:, 0]) < 0)        # k1 falls towards 0
    assert np.all(np.diff(k[:, 1]) > 0)        # k2 rises towards 1
    assert np.all(np.diff(k[:, 4]) > 0)        # k' rises towards 1


# --------------------------------------------------------------------------- closed forms

@pytest.mark.parametrize("e", [0.3, 0.5, 0.8, 0.9, 0.99, 0.999999])
def test_prolate_closed_form(e: float) -> None:
    """Prolate spheroid a1 > a2 = a3, a2/a1 = sqrt(1 - e^2) (Lamb section 373)."""
    log = np.log((1 + e) / (1 - e))
    alpha0 = 2 * (1 - e**2) / e**3 * (0.5 * log - e)
    beta0 = 1 / e**2 - (1 - e**2) / (2 * e**3) * log
    got = lamb_coefficients([1.0, np.sqrt(1 - e**2), np.sqrt(1 - e**2)])
    np.testing.assert_allclose(got, [alpha0, beta0, beta0], rtol=1e-12, atol=0)


@pytest.mark.parametrize("e", [0.3, 0.5, 0.8, 0.9, 0.99, 0.999999])
def test_oblate_closed_form(e: float) -> None:
    """Oblate spheroid a1 = a2 > a3, a3/a1 = sqrt(1 - e^2):
    gamma0 = 2/e^2 (1 - sqrt(1-e^2) arcsin(e)/e), alpha0 = beta0 = (2 - gamma0)/2
    = sqrt(1-e^2) arcsin(e)/e^3 - (1-e^2)/e^2 (Lamb section 373; checked by quadrature below)."""
    s = np.sqrt(1 - e**2)
    gamma0 = 2 / e**2 * (1 - s * np.arcsin(e) / e)
    alpha0 = s * np.arcsin(e) / e**3 - (1 - e**2) / e**2
    got = lamb_coefficients([1.0, 1.0, s])
    np.testing.assert_allclose(got, [alpha0, alpha0, gamma0], rtol=1e-12, atol=0)
    np.testing.assert_allclose(alpha_quad(np.array([1.0, 1.0, s]), 2), gamma0, rtol=1e-10, atol=0)


def test_lamb_coefficients_match_quadrature_random_triaxial() -> None:
    rng = np.random.default_rng(20240601)
    for _ in range(12):
        a = np.exp(rng.uniform(-2.0, 2.0, size=3))
        got = lamb_coefficients(a)
        want = [alpha_quad(a, i) for i in range(3)]
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=0)


def test_carlson_rd_matches_scipy() -> None:
    """The in-house R_D (vehstab.physics.elliptic) against scipy.special.elliprd, over 16
    decades of each argument and at the special points R_D(x, x, x) = x^(-3/2),
    R_D(0, 1, 1) = 3 pi / 4."""
    from scipy.special import elliprd

    from vehstab.physics.elliptic import carlson_rd

    rng = np.random.default_rng(99)
    x, y, z = np.exp(rng.uniform(np.log(1e-8), np.log(1e8), size=(3, 5000)))
    np.testing.assert_allclose(carlson_rd(x, y, z), elliprd(x, y, z), rtol=4e-15, atol=0)
    np.testing.assert_allclose(carlson_rd(x, 0.0, z), elliprd(x, 0.0, z), rtol=4e-15, atol=0)
    np.testing.assert_allclose(carlson_rd(x, x, x), x**-1.5, rtol=4e-15, atol=0)
    np.testing.assert_allclose(carlson_rd(0.0, 1.0, 1.0), 3 * np.pi / 4, rtol=4e-15, atol=0)


# --------------------------------------------------------------------------- identities

def test_coefficients_sum_to_two_extreme_aspect_ratios() -> None:
    rng = np.random.default_rng(7)
    random = np.exp(rng.uniform(np.log(1e-4), np.log(1e4), size=(500, 3)))
    extremes = np.array([[1e4, 1, 1], [1e-4, 1, 1], [1, 1e4, 1], [1, 1, 1e-4], [1e4, 1e-4, 1],
                         [1e-4, 1e-4, 1], [1e4, 1e4, 1], [1.0, 1.0, 1.0]])
    a = np.concatenate([random, extremes])
    co = lamb_coefficients(a)
    np.testing.assert_allclose(co.sum(axis=-1), 2.0, rtol=0, atol=1e-12)
    assert np.all(co > 0) and np.all(co < 2)
    # A shorter semiaxis gets the larger coefficient (hence the larger added mass).
    order_a = np.argsort(a, axis=-1)
    sorted_co = np.take_along_axis(co, order_a, axis=-1)
    distinct = np.all(np.diff(np.sort(a, axis=-1), axis=-1) > 1e-6 * a.max(axis=-1, keepdims=True), axis=-1)
    assert np.all(np.diff(sorted_co[distinct], axis=-1) < 0)


def test_sphere() -> None:
    rho, r = 1025.0, 0.7
    masses, inertias = added_mass([r, r, r], rho)
    m_f = rho * 4.0 / 3.0 * np.pi * r**3
    np.testing.assert_allclose(lamb_coefficients([r, r, r]), 2.0 / 3.0, rtol=1e-15, atol=0)
    np.testing.assert_allclose(masses, 0.5 * m_f, rtol=1e-14, atol=0)
    np.testing.assert_array_equal(inertias, 0.0)
    np.testing.assert_allclose(lamb_k_factors([r, r, r])[:3], 0.5, rtol=1e-14, atol=0)


@pytest.mark.parametrize("thickness", [1e-2, 1e-3, 1e-4])
def test_thin_disc_limit(thickness: float) -> None:
    """a3 -> 0: C -> (8/3) rho a^3 (broadside disc) and P, Q -> (16/45) rho a^5 (disc turning
    about a diameter; Lamb section 373).  The relative error is O(a3/a)."""
    rho, radius = 998.0, 0.4
    masses, inertias = added_mass([radius, radius, thickness * radius], rho)
    ratio_c = masses[2] / (8.0 / 3.0 * rho * radius**3)
    ratio_p = inertias[:2] / (16.0 / 45.0 * rho * radius**5)
    assert abs(ratio_c - 1.0) < 0.5 * thickness
    np.testing.assert_allclose(ratio_p, 1.0, rtol=0, atol=0.5 * thickness)
    # In-plane motion and spin in the plane displace almost no fluid.
    assert masses[0] < 2 * thickness * masses[2]
    assert inertias[2] < 2 * thickness * inertias[0]


def test_thin_disc_converges() -> None:
    rho, radius = 1.0, 1.0
    errors = [abs(added_mass([radius, radius, t], rho)[0][2] / (8.0 / 3.0) - 1.0) for t in (1e-2, 1e-3, 1e-4)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-3


# --------------------------------------------------------------------------- added inertia

def test_added_inertia_matches_lamb_formula_separated_axes() -> None:
    rng = np.random.default_rng(11)
    rho = 1025.0
    checked = 0
    while checked < 40:
        a = np.exp(rng.uniform(-1.5, 1.5, size=3))
        if abs(a[1] - a[2]) < 0.05 * max(a[1], a[2]):
            continue
        _, inertias = added_mass(a, rho)
        np.testing.assert_allclose(inertias[0], lamb_p_direct(a, rho), rtol=1e-12, atol=0)
        # Q and R are the cyclic relabellings of the same formula.
        _, rolled = added_mass(np.roll(a, -1), rho)
        np.testing.assert_allclose(rolled[0], inertias[1], rtol=1e-12, atol=0)
        checked += 1


@pytest.mark.parametrize("delta", [1e-12, 1e-8, 1e-4, 1e-1])
@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("a23", [0.25, 0.5, 1.0, 1.5])
def test_added_inertia_near_equal_axes_matches_quadrature(delta: float, sign: float, a23: float) -> None:
    """Largest semiaxis a power of two, so the code's scaling by it is exact and the only
    error is that of K (the quadrature reference uses the exact a2 - a3 of the inputs)."""
    rho = 1000.0
    a = np.array([2.0, a23 * (1 + sign * delta), a23])
    _, inertias = added_mass(a, rho)
    np.testing.assert_allclose(inertias[0], p_from_k(a, rho), rtol=1e-10, atol=0)


@pytest.mark.parametrize("delta", [1e-12, 1e-8])
def test_added_inertia_near_equal_axes_general_scale(delta: float) -> None:
    rho = 1000.0
    a = np.array([1.7, 0.3 * (1 + delta), 0.3])
    _, inertias = added_mass(a, rho)
    np.testing.assert_allclose(inertias[0], p_from_k(a, rho), rtol=1e-10, atol=0)


def test_added_inertia_near_equal_axes_backward_stable() -> None:
    """Whatever the scale, the error stays within the conditioning of P ~ (a2 - a3)^2 with
    respect to its inputs, i.e. a few eps / delta."""
    rho = 1000.0
    for delta in (1e-12, 1e-10, 1e-8, 1e-6, 1e-4):
        for top in (1.7, 3.3, 0.9):
            for a23 in (0.3, 0.77):
                a = np.array([top, a23 * (1 + delta), a23])
                _, inertias = added_mass(a, rho)
                want = p_from_k(a, rho)
                assert abs(inertias[0] - want) <= (1e-10 + 16 * EPS / delta) * want


def test_added_inertia_continuous_across_equal_axes() -> None:
    """P ~ c (a2 - a3)^2 as a2 -> a3 from either side, and P = 0 at a2 = a3; Q, R continuous."""
    rho, a1, a3 = 1025.0, 2.0, 0.5
    _, at_equal = added_mass([a1, a3, a3], rho)
    assert at_equal[0] == 0.0
    coefficients = []
    for delta in (1e-12, 1e-8, 1e-4):
        for sign in (1.0, -1.0):
            a2 = a3 * (1 + sign * delta)
            d = (a2 - a3) / a3                       # the delta actually represented
            _, inertias = added_mass([a1, a2, a3], rho)
            assert inertias[0] > 0
            coefficients.append(inertias[0] / d**2)
            np.testing.assert_allclose(inertias[1:], at_equal[1:], rtol=4 * delta, atol=0)
    # The limit coefficient from the quadrature: P/d^2 -> (m_f/5) 4 a3^4 K / (2 - 2 a3^2 K).
    kk = k_quad(np.array([a1, a3, a3]), 0)
    m_f = displaced_mass([a1, a3, a3], rho)
    limit = m_f / 5.0 * 4 * a3**4 * kk / (2 - 2 * a3**2 * kk)
    np.testing.assert_allclose(coefficients, limit, rtol=1e-3, atol=0)
    np.testing.assert_allclose(coefficients[:4], limit, rtol=1e-7, atol=0)


# --------------------------------------------------------------------------- batching, scaling

def test_batched_matches_loop_closely() -> None:
    rng = np.random.default_rng(3)
    a = np.exp(rng.uniform(-2.0, 2.0, size=(4, 5, 3)))
    rho = rng.uniform(900.0, 1100.0, size=(4, 5))
    masses, inertias = added_mass(a, rho)
    assert masses.shape == inertias.shape == (4, 5, 3)
    for idx in np.ndindex(4, 5):
        m1, i1 = added_mass(a[idx], rho[idx])
        np.testing.assert_allclose(masses[idx], m1, rtol=1e-14, atol=0)
        np.testing.assert_allclose(inertias[idx], i1, rtol=1e-14, atol=0)


def test_batched_equals_loop_exactly() -> None:
    rng = np.random.default_rng(3)
    a = np.exp(rng.uniform(-2.0, 2.0, size=(4, 5, 3)))
    masses, inertias = added_mass(a, 1025.0)
    for idx in np.ndindex(4, 5):
        m1, i1 = added_mass(a[idx], 1025.0)
        np.testing.assert_array_equal(masses[idx], m1)
        np.testing.assert_array_equal(inertias[idx], i1)


@pytest.mark.parametrize("s", [1e-3, 0.37, 2.0, 1e3])
def test_scaling_with_size_and_density(s: float) -> None:
    rng = np.random.default_rng(5)
    a = np.exp(rng.uniform(-1.0, 1.0, size=(6, 3)))
    rho, factor = 1025.0, 1.3
    m0, i0 = added_mass(a, rho)
    m1, i1 = added_mass(s * a, factor * rho)
    np.testing.assert_allclose(m1, factor * s**3 * m0, rtol=1e-13, atol=0)
    np.testing.assert_allclose(i1, factor * s**5 * i0, rtol=1e-13, atol=0)
    np.testing.assert_allclose(lamb_coefficients(s * a), lamb_coefficients(a), rtol=1e-14, atol=0)
