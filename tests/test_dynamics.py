"""The Lie-Poisson equations of the vehicle (Leonard 1997, sections 2-3; physics.md).

Inverse blocks, the analytic Jacobian, the Poisson structure, conservation laws along
simulated trajectories, relative equilibria and the Hamiltonian symmetry of the spectrum.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import linear_sum_assignment

from vehstab.pipeline.analysis import classify
from vehstab.errors import ModelError
from vehstab.physics import dynamics, integrals
from vehstab.physics.equilibria import AxialMotion, axial_state
from vehstab.physics.mass_properties import hat, mass_properties
from vehstab.physics.vehicle import Vehicle

G = 9.81
E3 = np.array([0.0, 0.0, 1.0])


def random_vehicle(rng: np.random.Generator, cg: bool = True, explicit_inertia: bool | None = None) -> Vehicle:
    """A triaxial vehicle of size ~0.1-10 m, CG offset up to 0.2 of its shortest semiaxis."""
    scale = np.exp(rng.uniform(np.log(0.1), np.log(10.0)))
    a = scale * np.exp(rng.uniform(-1.0, 1.0, size=3))
    l = rng.uniform(-0.2, 0.2) * a.min() if cg else 0.0
    if explicit_inertia is None:
        explicit_inertia = bool(rng.integers(2))
    inertia = None
    if explicit_inertia:
        m = 1025.0 * 4.0 / 3.0 * np.pi * np.prod(a)
        # I1 = s2 + s3 etc. from random second moments: the principal moments of a body (a
        # Vehicle refuses moments that violate the triangle inequality, as the config does)
        s = rng.uniform(0.025, 0.3, size=3)
        inertia = m * a.max() ** 2 * (s.sum() - s)
    return Vehicle(semiaxes=a, fluid_density=rng.uniform(990.0, 1030.0), gravity=G, cg_offset=l, inertia=inertia)


def scales(mp, n: int) -> np.ndarray:
    """Froude scales (m a^2/tau, m a/tau, 1) per coordinate, as in vehstab.physics.scaling."""
    m, a = float(mp.mass), float(mp.length_scale)
    tau = np.sqrt(a / G)
    return np.repeat([m * a * a / tau, m * a / tau, 1.0], 3)[:n]


def random_state(rng: np.random.Generator, mp, n: int) -> np.ndarray:
    mu = rng.normal(size=n) * scales(mp, n)
    if n == 9:
        mu[6:] /= np.linalg.norm(mu[6:])
    return mu


def match(x: np.ndarray, y: np.ndarray) -> float:
    """Largest distance between the multisets x and y under the best one-to-one matching."""
    cost = np.abs(x[:, None] - y[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


# --------------------------------------------------------------------------- mass matrices

def test_inverse_blocks_equal_numpy_inverse() -> None:
    rng = np.random.default_rng(101)
    for _ in range(30):
        mp = mass_properties(random_vehicle(rng))
        d = float(mp.mass * mp.cg_offset) * hat(E3)
        full = np.block([[np.diag(mp.inertia_diag), d], [d.T, np.diag(mp.mass_diag)]])
        inv = np.linalg.inv(full)
        ours = np.block([[mp.inv_a, mp.inv_b.T], [mp.inv_b, mp.inv_c]])
        np.testing.assert_allclose(ours, inv, rtol=1e-12, atol=1e-12 * np.abs(inv).max())
        # The kinetic energy is positive definite.
        assert np.all(np.linalg.eigvalsh(0.5 * (ours + ours.T)) > 0)


def test_mass_properties_definitions() -> None:
    a = np.array([1.3, 0.6, 0.4])
    mp = mass_properties(Vehicle(semiaxes=a, fluid_density=1025.0, cg_offset=0.03))
    m_f = 1025.0 * 4.0 / 3.0 * np.pi * a.prod()
    np.testing.assert_allclose(mp.mass, m_f, rtol=1e-15, atol=0)            # neutral buoyancy
    np.testing.assert_allclose(mp.body_inertia, m_f / 5 * np.array([0.52, 1.85, 2.05]), rtol=1e-14, atol=0)
    np.testing.assert_allclose(mp.mgl, m_f * 9.81 * 0.03, rtol=1e-15, atol=0)
    # Added mass is largest along the shortest semiaxis.
    assert mp.mass_diag[2] > mp.mass_diag[1] > mp.mass_diag[0] > mp.mass


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("case", ["cg", "cg-inertia-mass", "added-mass", "hydro-only", "all-distinct"])
def test_mass_properties_of_distinct_vehicles_are_the_same_bits(case: str) -> None:
    """A large flat batch is computed on its distinct vehicles and gathered
    (``DISTINCT_MIN``): every field must be bit for bit what the direct computation gives."""
    from dataclasses import fields, replace

    from vehstab.physics import mass_properties as props
    from vehstab.physics.forces import Derivative, Hydrodynamics

    rng = np.random.default_rng(3)
    n = 2 * props.DISTINCT_MIN
    pick = lambda values: np.asarray(values)[rng.integers(0, len(values), n)]       # noqa: E731
    base = Vehicle(semiaxes=(1.0, 0.5, 0.25), cg_offset=0.02)
    vehicle = {
        "cg": replace(base, cg_offset=pick(np.linspace(0.001, 0.1, 17))),
        "cg-inertia-mass": replace(base, cg_offset=pick([0.01, 0.02, 0.05]), mass=pick([530.0, 540.0]),
                                   inertia=pick(np.array([[30.0, 120.0, 130.0], [35.0, 125.0, 128.0]]))),
        "added-mass": replace(base, added_mass=pick(np.array([np.diag([50.0, 200.0, 600.0, 5.0, 60.0, 50.0]),
                                                              np.diag([60.0, 210.0, 640.0, 6.0, 65.0, 52.0])]))),
        "hydro-only": replace(base, hydrodynamics=Hydrodynamics(derivatives=(Derivative("Y_v", pick([-3.0, -7.0])),))),
        "all-distinct": replace(base, cg_offset=rng.uniform(0.001, 0.1, n)),
    }[case]
    fast, direct = props.mass_properties(vehicle), props._mass_properties(replace(vehicle, hydrodynamics=None))
    assert fast.batch_shape == (n,)
    for f in fields(fast):
        got, want = getattr(fast, f.name), np.broadcast_to(getattr(direct, f.name),
                                                           (n,) + getattr(fast, f.name).shape[1:])
        assert _same_bits(got, np.ascontiguousarray(want)), f.name


# --------------------------------------------------------------------------- vector field

@pytest.mark.parametrize("n", [9, 6])
def test_jacobian_matches_central_differences(n: int) -> None:
    rng = np.random.default_rng(202 + n)
    for _ in range(20):
        mp = mass_properties(random_vehicle(rng, cg=(n == 9)))
        mu = random_state(rng, mp, n)
        jac = dynamics.jacobian(mp, mu)
        step = 1e-4 * scales(mp, n)
        fd = np.empty((n, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = step[j]
            fd[:, j] = (dynamics.vector_field(mp, mu + e) - dynamics.vector_field(mp, mu - e)) / (2 * step[j])
        # Compare in scaled coordinates, where all entries are O(1/s).
        d = scales(mp, n)
        js, fs = jac * d[None, :] / d[:, None], fd * d[None, :] / d[:, None]
        assert np.linalg.norm(js - fs) <= 1e-6 * np.linalg.norm(js)


def test_jacobian_batched() -> None:
    rng = np.random.default_rng(9)
    mp = mass_properties(random_vehicle(rng, explicit_inertia=False))
    mus = np.stack([random_state(rng, mp, 9) for _ in range(5)])
    batch = dynamics.jacobian(mp, mus)
    for k in range(5):
        np.testing.assert_allclose(batch[k], dynamics.jacobian(mp, mus[k]), rtol=1e-14, atol=0)


def test_cross_is_numpy_cross_batched() -> None:
    rng = np.random.default_rng(41)
    a, b = rng.standard_normal((4, 1, 3)), rng.standard_normal((5, 3))
    np.testing.assert_allclose(dynamics.cross(a, b), np.cross(a, b), rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize("n", [9, 6])
def test_vector_field_batched_equals_pointwise(n: int) -> None:
    """Batched vehicles and states, and one state broadcast over vehicles, give the
    per-point vector field (the fast component-wise form has no per-shape special case)."""
    rng = np.random.default_rng(77 + n)
    vehicles = [random_vehicle(rng, cg=(n == 9), explicit_inertia=True) for _ in range(4)]
    mp = mass_properties(Vehicle(semiaxes=np.stack([v.semiaxes for v in vehicles]), gravity=G,
                                 fluid_density=np.array([v.fluid_density for v in vehicles]),
                                 cg_offset=np.array([v.cg_offset for v in vehicles]),
                                 inertia=np.stack([v.inertia for v in vehicles])))
    mus = np.stack([random_state(rng, mass_properties(v), n) for v in vehicles])
    batch, shared = dynamics.vector_field(mp, mus), dynamics.vector_field(mp, mus[0])
    assert batch.shape == shared.shape == (4, n)
    for k, v in enumerate(vehicles):
        one = mass_properties(v)
        np.testing.assert_allclose(batch[k], dynamics.vector_field(one, mus[k]), rtol=1e-13, atol=0)
        np.testing.assert_allclose(shared[k], dynamics.vector_field(one, mus[0]), rtol=1e-13, atol=0)


@pytest.mark.parametrize("n", [9, 6])
def test_vector_field_is_poisson_tensor_times_gradient(n: int) -> None:
    rng = np.random.default_rng(303 + n)
    for _ in range(20):
        mp = mass_properties(random_vehicle(rng, cg=(n == 9)))
        mu = random_state(rng, mp, n)
        f = dynamics.vector_field(mp, mu)
        lie = dynamics.poisson_tensor(mu) @ dynamics.gradient(mp, mu)
        d = scales(mp, n)
        np.testing.assert_allclose(f / d, lie / d, rtol=0, atol=1e-12 * np.linalg.norm(lie / d))
        # grad H by differentiating H (H is quadratic + linear, central differences exact).
        step = 1e-3 * d
        grad_fd = np.array([(dynamics.hamiltonian(mp, mu + s) - dynamics.hamiltonian(mp, mu - s)) / (2 * s[j])
                            for j, s in enumerate(np.diag(step))])
        grad = dynamics.gradient(mp, mu)
        np.testing.assert_allclose(grad * d, grad_fd * d, rtol=0, atol=1e-8 * np.linalg.norm(grad * d))
        # Lambda is antisymmetric, so H is conserved: grad H . f = 0.
        lam = dynamics.poisson_tensor(mu)
        np.testing.assert_array_equal(lam, -lam.T)
        assert abs(grad @ f) <= 1e-12 * np.linalg.norm(grad * d) * np.linalg.norm(f / d)


def test_vector_field_kirchhoff_is_leonard_without_gravity() -> None:
    rng = np.random.default_rng(17)
    mp = mass_properties(random_vehicle(rng, cg=False))
    mu = random_state(rng, mp, 9)
    np.testing.assert_array_equal(dynamics.vector_field(mp, mu)[:6], dynamics.vector_field(mp, mu[:6]))


# --------------------------------------------------------------------------- conservation

def integrate(mp, mu0: np.ndarray, t_end: float) -> np.ndarray:
    d = scales(mp, mu0.shape[0])
    sol = solve_ivp(lambda t, y: dynamics.vector_field(mp, y), (0.0, t_end), mu0, method="DOP853",
                    rtol=1e-12, atol=1e-14 * d)
    assert sol.success
    return sol.y.T


def _conservation_check(mp, n: int, traj: np.ndarray) -> None:
    d = scales(mp, n)
    h = dynamics.hamiltonian(mp, traj)
    energy_scale = float(mp.mass * mp.length_scale * G) + abs(h[0])
    np.testing.assert_allclose(h, h[0], rtol=0, atol=1e-9 * energy_scale)
    c = integrals.values(integrals.casimirs(n), traj / d)          # each Casimir is homogeneous
    c_scale = np.abs(c[0]) + (np.linalg.norm(traj[0] / d) ** 2)
    assert np.all(np.abs(c - c[0]) <= 1e-9 * c_scale), np.abs(c - c[0]).max(axis=0) / c_scale


@pytest.mark.parametrize("seed", [1, 2])
def test_conservation_leonard_9(seed: int) -> None:
    rng = np.random.default_rng(seed)
    mp = mass_properties(Vehicle(semiaxes=[1.2, 0.8, 0.5], cg_offset=0.05 * seed, inertia=None))
    mu0 = 0.5 * random_state(rng, mp, 9)
    mu0[6:] /= np.linalg.norm(mu0[6:])
    traj = integrate(mp, mu0, 3.0)
    _conservation_check(mp, 9, traj)
    # The motion is not trivial: the state actually moved.
    assert np.ptp(traj[:, 6:9], axis=0).max() > 0.1


def test_conservation_kirchhoff_6() -> None:
    rng = np.random.default_rng(4)
    mp = mass_properties(Vehicle(semiaxes=[1.0, 0.6, 0.3], cg_offset=0.0, inertia=[300.0, 500.0, 650.0]))
    mu0 = 0.5 * random_state(rng, mp, 6)
    traj = integrate(mp, mu0, 3.0)
    _conservation_check(mp, 6, traj)
    assert np.ptp(traj[:, 0:3], axis=0).max() > 0.1 * np.linalg.norm(mu0[0:3])


def test_pi3_conserved_axisymmetric_about_b3_with_gravity() -> None:
    rng = np.random.default_rng(5)
    mp = mass_properties(Vehicle(semiaxes=[0.5, 0.5, 1.4], cg_offset=0.06))
    assert integrals.symmetry_axes(mp, 9).tolist() == [False, False, True]
    mu0 = 0.5 * random_state(rng, mp, 9)
    traj = integrate(mp, mu0, 3.0)
    _conservation_check(mp, 9, traj)
    pi_norm = np.linalg.norm(traj[:, 0:3], axis=-1).max()
    np.testing.assert_allclose(traj[:, 2], traj[0, 2], rtol=0, atol=1e-9 * pi_norm)
    assert np.ptp(traj[:, 0]) > 1e-2 * pi_norm                     # Pi1 does move


def test_pi1_not_conserved_axisymmetric_about_b1_with_gravity() -> None:
    """physics.md: gravity breaks the symmetry about a horizontal axis (l != 0)."""
    rng = np.random.default_rng(6)
    mp = mass_properties(Vehicle(semiaxes=[1.4, 0.5, 0.5], cg_offset=0.06))
    assert not integrals.symmetry_axes(mp, 9).any()
    mu0 = 0.5 * random_state(rng, mp, 9)
    traj = integrate(mp, mu0, 1.5)
    _conservation_check(mp, 9, traj)
    pi_norm = np.linalg.norm(traj[:, 0:3], axis=-1).max()
    assert np.ptp(traj[:, 0]) > 1e3 * 1e-6 * pi_norm


def test_pi1_conserved_axisymmetric_about_b1_kirchhoff() -> None:
    """Without gravity (l = 0) the symmetry about b1 gives the integral Pi1."""
    rng = np.random.default_rng(8)
    mp = mass_properties(Vehicle(semiaxes=[1.4, 0.5, 0.5], cg_offset=0.0))
    assert integrals.symmetry_axes(mp, 6).tolist() == [True, False, False]
    mu0 = 0.5 * random_state(rng, mp, 6)
    traj = integrate(mp, mu0, 1.5)
    pi_norm = np.linalg.norm(traj[:, 0:3], axis=-1).max()
    np.testing.assert_allclose(traj[:, 0], traj[0, 0], rtol=0, atol=1e-9 * pi_norm)
    assert np.ptp(traj[:, 1]) > 1e-2 * pi_norm


# --------------------------------------------------------------------------- equilibria

def _random_axial(rng: np.random.Generator, n_vehicles: int = 25):
    """Random vehicles with valid axial motions of all three kinds."""
    cases = []
    for _ in range(n_vehicles):
        veh = random_vehicle(rng, cg=bool(rng.integers(3)))
        mp = mass_properties(veh)
        u_ref = np.sqrt(G * float(mp.length_scale))
        axis = int(rng.integers(3))
        speed = rng.uniform(-3, 3) * u_ref
        spin = rng.uniform(-3, 3) * u_ref / float(mp.length_scale)
        if float(mp.cg_offset) != 0.0 and axis != 2:
            spin = 0.0
        cases.append((veh, mp, AxialMotion("m", axis=axis, speed=speed, spin=spin)))
    return cases


def test_axial_states_are_relative_equilibria() -> None:
    rng = np.random.default_rng(404)
    for veh, mp, motion in _random_axial(rng, 40):
        mu = axial_state(mp, motion)
        assert mu.shape == (9,)
        np.testing.assert_array_equal(mu[6:], E3)
        batch = classify(veh, motion)
        assert batch.points.residual[0] < 1e-12
        assert batch.error_code[0] == -1
        n = 6 if float(mp.cg_offset) == 0.0 else 9
        d = scales(mp, n)
        tau = np.sqrt(float(mp.length_scale) / G)
        f = dynamics.vector_field(mp, mu[:n]) / d * tau
        assert np.linalg.norm(f) <= 1e-12 * (1.0 + np.linalg.norm(mu[:n] / d) ** 2)
        # The state encodes the requested motion: Omega = omega e_k and v = U e_k.
        omega, v = dynamics.velocities(mp, mu[:n])
        k = motion.axis
        u_scale = abs(motion.speed) + abs(motion.spin) * float(mp.length_scale)
        np.testing.assert_allclose(v, motion.speed * np.eye(3)[k], rtol=0, atol=1e-13 * u_scale)
        np.testing.assert_allclose(omega * float(mp.length_scale), motion.spin * np.eye(3)[k] * float(mp.length_scale),
                                   rtol=0, atol=1e-13 * u_scale)


def test_batched_axial_state_matches_scalar() -> None:
    veh = Vehicle(semiaxes=[1.1, 0.7, 0.4], cg_offset=0.02)
    mp = mass_properties(veh)
    speeds = np.linspace(-2.0, 2.0, 5)
    batch = axial_state(mp, AxialMotion("b", axis=2, speed=speeds, spin=0.3))
    for i, u in enumerate(speeds):
        np.testing.assert_array_equal(batch[i], axial_state(mp, AxialMotion("s", axis=2, speed=u, spin=0.3)))


def test_spectrum_hamiltonian_symmetry_and_restriction() -> None:
    rng = np.random.default_rng(505)
    for veh, mp, motion in _random_axial(rng, 40):
        n = 6 if float(mp.cg_offset) == 0.0 else 9
        mu = axial_state(mp, motion)[:n]
        d = scales(mp, n)
        jac = dynamics.jacobian(mp, mu) * d[None, :] / d[:, None]      # similar to L: same spectrum
        eig = np.linalg.eigvals(jac)
        norm = np.linalg.norm(jac)
        # Round-off here is ~1e-15 ||L||; 1e-8 leaves room for a 2x2 Jordan block (sqrt(eps)).
        tol = 1e-8 * norm
        assert match(eig, -eig) <= tol
        assert match(eig, eig.conj()) <= tol
        batch = classify(veh, motion)
        assert batch.model_dim[0] == n
        m, z = int(batch.ideal.spectrum.count[0]), int(batch.ideal.spectrum.structural_zeros[0])
        assert m + z == n
        restricted = np.concatenate([batch.ideal.spectrum.eigenvalues[0, :m], np.zeros(z)])
        assert match(eig, restricted) <= tol
        # The restricted spectrum is Hamiltonian too, and decides the growth rate.
        assert match(restricted, -restricted) <= tol
        np.testing.assert_allclose(batch.growth_rate[0], np.max(batch.ideal.spectrum.eigenvalues[0, :m].real), rtol=0, atol=0)


def test_structural_zero_counts() -> None:
    """3 Casimirs in 9-D (+Pi3 with symmetry about b3), 2 in 6-D (+Pi_k per symmetry axis)."""
    cases = [
        (Vehicle(semiaxes=[1.2, 0.8, 0.5], cg_offset=0.03), AxialMotion("a", axis=0, speed=1.0), 3),
        (Vehicle(semiaxes=[0.5, 0.5, 1.2], cg_offset=0.03), AxialMotion("b", axis=2, speed=1.0, spin=0.5), 3),
        (Vehicle(semiaxes=[1.2, 0.8, 0.5], cg_offset=0.0), AxialMotion("c", axis=1, speed=1.0, spin=0.5), 2),
    ]
    for veh, motion, rank in cases:
        batch = classify(veh, motion)
        assert batch.ideal.spectrum.structural_zeros[0] == rank, batch.ideal.certificate.conserved(0)


def test_spin_about_horizontal_axis_with_cg_offset_raises() -> None:
    veh = Vehicle(semiaxes=[1.2, 0.8, 0.5], cg_offset=0.03)
    mp = mass_properties(veh)
    for axis in (0, 1):
        with pytest.raises(ModelError):
            axial_state(mp, AxialMotion("bad", axis=axis, speed=1.0, spin=0.1))
        with pytest.raises(ModelError):
            classify(veh, AxialMotion("bad", axis=axis, speed=0.0, spin=-0.1))
    # Allowed: the same spin about b3, or about b1 with coincident centres.
    assert classify(veh, AxialMotion("ok", axis=2, speed=1.0, spin=0.1)).error_code[0] == -1
    veh0 = Vehicle(semiaxes=[1.2, 0.8, 0.5], cg_offset=0.0)
    assert classify(veh0, AxialMotion("ok", axis=0, speed=1.0, spin=0.1)).error_code[0] == -1
    # A horizontal spin with l != 0 really is not an equilibrium: Gamma_dot = Gamma x Omega != 0.
    mp_cg = mass_properties(veh)
    omega, v = np.array([0.1, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])
    d = float(mp_cg.mass * mp_cg.cg_offset) * hat(E3)
    mu = np.concatenate([mp_cg.inertia_diag * omega + d @ v, mp_cg.mass_diag * v + d.T @ omega, E3])
    om, vv = dynamics.velocities(mp_cg, mu)
    np.testing.assert_allclose(np.concatenate([om, vv]), np.concatenate([omega, v]), rtol=0, atol=1e-14)
    np.testing.assert_allclose(dynamics.vector_field(mp_cg, mu)[6:9], np.cross(E3, omega), rtol=0, atol=1e-15)
