"""The sweep's fast path (``vehstab.stability.ideal.fast``) against the general path.

The fast path replaces the SVD of the conserved gradients by their closed-form kernel,
the nonsymmetric eigensolver by the even characteristic polynomial, and the 9 x 9 Jacobian
by Lambda S0 on the kernel.  Wherever it decides, the verdict must be the general path's,
the growth rate equal within the growth tolerance and the margin within the margin
tolerance; everything else (errors, theorem checks) is untouched.  Checked on the
benchmark's grid, on a sweep of every example config and on random vehicles; and each
replacement is checked against what it replaces.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import vehstab.stability.ideal.layer as ideal_layer
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.pipeline.analysis import classify
from vehstab.config import load_config, parse_config
from vehstab.errors import ConfigError
from vehstab.physics import dynamics, integrals
from vehstab.physics.equilibria import AxialMotion, ObliqueMotion
from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.vehicle import Vehicle
from vehstab.stability.ideal import fast
from vehstab.stability.energy_casimir import multipliers
from vehstab.physics.scaling import balanced_scales
from vehstab.stability.spectrum import even_spectrum, restricted_linearisation, spectrum
from vehstab.sweep import build_grid

CONFIGS = sorted(Path(__file__).resolve().parents[1].joinpath("configs").glob("*.yaml"))
BENCH = """\
name: bench triaxial bottom-heavy
semiaxes: [1.0, 0.5, 0.25]
cg_offset: 0.05
equilibria:
  - name: sway
    axis: b2
    speed: 0.5
"""


def compare(vehicle: Vehicle, motion: object) -> tuple[int, int]:
    """Run both paths; assert they agree; return (points, points the fast path decided)."""
    calls = []
    general = ideal_layer._analyse_general

    def counting(mp, mu, group, tol, spec, cert, idx, *rest):
        calls.append(idx.size)
        general(mp, mu, group, tol, spec, cert, idx, *rest)

    ideal_layer._analyse_general = counting
    try:
        quick = classify(vehicle, motion, fast=True)
    finally:
        ideal_layer._analyse_general = general
    full = classify(vehicle, motion, fast=False)
    np.testing.assert_array_equal(quick.verdict, full.verdict)
    np.testing.assert_array_equal(quick.error_code, full.error_code)
    np.testing.assert_array_equal(quick.ideal.closed_form.verdict, full.ideal.closed_form.verdict)
    np.testing.assert_array_equal(quick.ideal.spectrum.ill_conditioned, full.ideal.spectrum.ill_conditioned)
    ok = full.error_code < 0
    assert np.all(np.abs(quick.growth_rate - full.growth_rate)[ok] <= full.ideal.growth_tol[ok])
    np.testing.assert_allclose(quick.ideal.growth_tol[ok], full.ideal.growth_tol[ok], rtol=1e-12)
    np.testing.assert_array_equal(np.isnan(quick.margin[ok]), np.isnan(full.margin[ok]))
    finite = ok & np.isfinite(full.margin)
    np.testing.assert_array_equal(quick.margin[ok & ~finite], full.margin[ok & ~finite])   # NaN or inf alike
    assert np.all(np.abs(quick.margin[finite] - full.margin[finite]) <= full.ideal.tolerances.margin_tol)
    np.testing.assert_array_equal(quick.ideal.certificate.definite[finite], full.ideal.certificate.definite[finite])
    return len(full), len(full) - sum(calls)


def test_benchmark_grid() -> None:
    """The benchmark's grid (cg_offset x speed, 400 x 500 there), at 60 x 80."""
    grid = build_grid(parse_config(BENCH), ["cg_offset=0.001:0.1:60", "speed=0:2:80"])
    n, decided = compare(*grid.batch(0, grid.size))
    assert decided >= 0.95 * n                 # the fast path does the work (speed 0 falls back)


def _specs(cfg, name: str) -> list[list[str]]:
    motion = next(m for m in cfg.motions if m.name == name)
    u = abs(float(getattr(motion, "speed", 0.0) or 0.0)) or 1.0
    l = abs(float(cfg.vehicle.cg_offset)) or 0.05
    speed = f"speed={-u}:{2 * u}:31"
    extra = ["angle_deg=-60:60:7"] if motion.family == "oblique" else []
    a = float(cfg.vehicle.semiaxes[0])
    return [[speed, f"cg_offset={-l}:{2 * l}:7", *extra], [speed, *extra],
            [f"cg_offset={l / 2}:{2 * l}:5", f"semiaxes.0={0.8 * a}:{1.2 * a}:5"]]


@pytest.mark.slow
@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_every_example_config_sweep(path: Path) -> None:
    cfg = load_config(str(path))
    swept = 0
    for motion in cfg.motions:
        for specs in _specs(cfg, motion.name):
            try:
                grid = build_grid(cfg, specs, motion.name)
            except ConfigError:
                continue                         # e.g. spin with cg_offset != 0 on b1
            n, decided = compare(*grid.batch(0, grid.size))
            print(f"{path.stem} {motion.name} {specs}: fast path decided {decided} of {n}")
            swept += 1
            break
    assert swept == len(cfg.motions)


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(0.05, 3.0), min_size=3, max_size=3), st.floats(-0.3, 0.3), st.integers(0, 2),
       st.sampled_from(["axial", "oblique"]), st.integers(0, 2**31 - 1))
def test_random_vehicles(semiaxes: list[float], cg_frac: float, axis: int, family: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    vehicle = Vehicle(semiaxes=tuple(semiaxes), cg_offset=cg_frac * min(semiaxes))
    speed = rng.uniform(-3, 3, 200)
    if family == "axial":
        spin = rng.uniform(-5, 5, 200) if axis == 2 else 0.0
        motion = AxialMotion("r", axis, speed, spin)
    else:
        motion = ObliqueMotion("r", axis % 2, speed, rng.uniform(-80, 80, 200), 1)
    compare(vehicle, motion)


# --------------------------------------------------------------------------- the parts


def generic_states(n: int = 300, seed: int = 0):
    """Random vehicles at random (not necessarily equilibrium) states with P not || Gamma."""
    rng = np.random.default_rng(seed)
    vehicle = Vehicle(semiaxes=rng.uniform(0.1, 2.0, (n, 3)), cg_offset=rng.uniform(-0.05, 0.05, n))
    mp = mass_properties(vehicle)
    mu = rng.standard_normal((n, 9)) * np.concatenate([np.full(6, 50.0), np.ones(3)])
    return mp, mu


@pytest.mark.parametrize("axes", [(False, False, False), (False, False, True)])
def test_closed_kernel_spans_the_svd_kernel(axes: tuple[bool, bool, bool]) -> None:
    mp, mu = generic_states()
    group = integrals.conserved_set(9, axes)
    d, _ = balanced_scales(mp, 9)
    grads, _ = integrals.scaled(group, mu, d)
    z = integrals.closed_kernel(group, mu, d)
    u = np.linalg.svd(grads, full_matrices=True)[0][..., len(group):]
    eye = np.eye(z.shape[-1])
    np.testing.assert_allclose(np.swapaxes(z, -1, -2) @ z, np.broadcast_to(eye, (len(mu),) + eye.shape), atol=1e-12)
    assert np.max(np.abs(np.swapaxes(z, -1, -2) @ grads)) < 1e-12
    np.testing.assert_allclose(z @ np.swapaxes(z, -1, -2), u @ np.swapaxes(u, -1, -2), atol=1e-10)


def test_sparse_integral_helpers_equal_the_dense_definitions() -> None:
    mp, mu = generic_states()
    for n, axes in ((9, (False, False, True)), (6, (True, False, True))):
        group = integrals.conserved_set(n, axes)
        d, _ = balanced_scales(mp, n)
        np.testing.assert_array_equal(integrals.reference_sizes(group, d), integrals.dense_reference_sizes(group, d))
        np.testing.assert_array_equal(integrals.sparse_gradients(group, mu[:, :n]),
                                      integrals.gradients(group, mu[:, :n]))
        quad, _ = integrals.stack(group)
        dense = np.sqrt(np.einsum("kij,nij->nk", quad**2, (d[:, :, None] * d[:, None, :]) ** 2))
        np.testing.assert_allclose(integrals.hessian_norms(group, d), dense, rtol=1e-14)


def test_gram_schmidt_multipliers_equal_the_svd_ones() -> None:
    mp, mu = generic_states()
    group = integrals.conserved_set(9, (False, False, True))
    d, e_ref = balanced_scales(mp, 9)
    grads, _ = integrals.scaled(group, mu, d)
    grad_h = dynamics.gradient(mp, mu) * d / e_ref[:, None]
    lam, resid, s_min = fast.full_rank_multipliers(grads, grad_h)
    u, s, vt = np.linalg.svd(grads, full_matrices=True)
    lam_svd, _, resid_svd = multipliers(grad_h, u, s, vt, len(group))
    np.testing.assert_allclose(lam, lam_svd, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(resid, resid_svd, rtol=1e-9, atol=1e-14)
    assert np.all(s_min <= s[:, -1] * (1 + 1e-12))           # a lower bound on the smallest singular value


def test_even_spectrum_equals_lapack_on_hamiltonian_matrices() -> None:
    rng = np.random.default_rng(3)
    for m in (4, 5, 6):
        k = m // 2
        j = np.zeros((m, m))
        j[:k, k:2 * k], j[k:2 * k, :k] = np.eye(k), -np.eye(k)
        s = rng.standard_normal((4000, m, m))
        s = s + np.swapaxes(s, -1, -2)
        s[:2000] = s[:2000] @ np.swapaxes(s[:2000], -1, -2)        # definite: a stable centre
        t = rng.standard_normal((4000, m, m))
        a = t @ (j @ s) @ np.linalg.inv(t)                          # similar to Hamiltonian, not normal
        eig, growth, scale, clear = even_spectrum(a)
        eig_ref, growth_ref, scale_ref = spectrum(a)
        assert clear.mean() > 0.9
        assert np.all(np.abs(growth - growth_ref)[clear] <= 1e-9 * scale[clear])
        np.testing.assert_allclose(scale, scale_ref, rtol=1e-14)
        # the eigenvalues, matched to LAPACK's one by one
        dist = np.abs(eig[:, :, None] - eig_ref[:, None, :]).min(axis=-1).max(axis=-1)
        assert np.all(dist[clear] <= 1e-6 * scale[clear])


def test_restricted_linearisation_is_lambda_times_restricted_hessian_at_equilibria() -> None:
    """Z^T L Z from the Jacobian equals the fast path's E (Z^T Lambda_s Z) S0 (and the
    restricted Hessian the general path's): generic bottom-heavy equilibria."""
    vehicle = Vehicle(semiaxes=(1.0, 0.5, 0.25), cg_offset=0.05)
    motion = ObliqueMotion("o", np.array([0, 1, 0, 1]), np.array([0.3, 0.7, 1.1, -0.4]),
                           np.array([10.0, -20.0, 5.0, 30.0]), 1)
    batch = classify(vehicle, motion)
    mp, mu = batch.mp, batch.state
    group = integrals.conserved_set(9, (False, False, False))
    d, e_ref = balanced_scales(mp, 9)
    z = integrals.closed_kernel(group, mu, d)
    jac = dynamics.jacobian(mp, mu) * d[:, None, :] / d[:, :, None]
    sizes = integrals.reference_sizes(group, d)
    grads = d[:, :, None] * integrals.gradients(group, mu) / sizes[:, None, :]
    lam, _, _ = fast.full_rank_multipliers(grads, dynamics.gradient(mp, mu) * d / e_ref[:, None])
    res = fast._fixed_multiplier_tests(mp, mu, group, Tolerances(), d, e_ref, sizes, lam)
    eig_ref, growth_ref, scale_ref = spectrum(restricted_linearisation(jac, z))
    np.testing.assert_allclose(res.growth_tol / 1e-6, scale_ref, rtol=1e-9)
    np.testing.assert_allclose(res.growth_rate, growth_ref, atol=1e-9 * scale_ref.max())
    np.testing.assert_allclose(res.margin, batch.margin, atol=1e-13)
    np.testing.assert_array_equal(res.definite, batch.ideal.certificate.definite)
