"""The sweep's fast path of the dissipative layer (``vehstab.stability.dissipative.fast``)
against the general path.

Where the restricted forced linearisation splits by the x-z reflection, the fast path
takes its spectrum from two small characteristic polynomials; everywhere it decides, the
dissipative verdict must be the general path's and the growth rate equal within
growth_tol; the other points go through the general path unchanged.  Checked on a sweep
of every example config with hydrodynamics, on cases that must not split (an asymmetric
derivative, an off-plane motion), on random vehicles and force models, and each part
against what it replaces.  The shares of points that split and that were decided are
printed (pytest -s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vehstab.pipeline.analysis import classify
from vehstab.config import load_config
from vehstab.physics.equilibria import AxialMotion, ObliqueMotion
from vehstab.physics.forces import Derivative, Fin, Hydrodynamics
from vehstab.physics.vehicle import Vehicle
from vehstab.stability.dissipative import fast as dissipative_fast
from vehstab.stability.dissipative.layer import sphere_tangent_basis
from vehstab.sweep import build_grid

CONFIGS = [p for p in sorted(Path(__file__).resolve().parents[1].joinpath("configs").glob("*.yaml"))
           if load_config(str(p)).vehicle.hydrodynamics is not None]
REMUS_AXES = (0.8, 0.095, 0.095)
# Terms that keep the x-z symmetry (K, N, v, p, r odd; X, Z, M, u, w, q even) ...
SYMMETRIC = ("X_u", "X_u|u|", "Y_v", "Y_r", "Y_p", "Y_uv", "Z_w", "Z_q", "Z_uw", "K_p", "K_v", "K_r", "M_q",
             "M_w", "M_uq", "N_r", "N_v", "N_p", "N_ur", "X_vv", "N_r|r|")
# ... and terms that break it (an odd force from an even velocity or the reverse).
ASYMMETRIC = ("Y_u", "Y_w", "Z_v", "K_q", "M_p", "N_w", "X_v")


def compare(vehicle: Vehicle, motion: object) -> tuple[int, int, int]:
    """Run both paths; assert they agree; return (points, split, decided by the fast path)."""
    seen = []
    original = dissipative_fast.split_spectrum

    def counting(*args):
        res = original(*args)
        seen.append((res.split.size, int(res.split.sum()), int(res.decided.sum())))
        return res

    dissipative_fast.split_spectrum = counting
    try:
        quick = classify(vehicle, motion, fast=True).dissipative
    finally:
        dissipative_fast.split_spectrum = original
    full = classify(vehicle, motion, fast=False).dissipative
    np.testing.assert_array_equal(quick.verdict, full.verdict)
    ok = full.verdict >= 0
    np.testing.assert_array_equal(quick.growth_tol[ok], full.growth_tol[ok])
    assert np.all(np.abs(quick.growth_rate - full.growth_rate)[ok] <= full.growth_tol[ok])
    np.testing.assert_array_equal(quick.spectrum.count, full.spectrum.count)
    np.testing.assert_array_equal(quick.thrust, full.thrust)
    # The sweep computes only what its rows carry: no closed form, mode or fin-range flag.
    assert quick.closed_form is None and np.all(np.isnan(quick.mode_shares))
    counts = np.sum(seen, axis=0) if seen else np.zeros(3, int)
    return len(full.verdict), int(counts[1]), int(counts[2])


def _report(label: str, n: int, split: int, decided: int) -> None:
    print(f"{label}: {n} points, {split / n:.1%} split, {decided / n:.1%} decided by the fast path")


@pytest.mark.slow
@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_every_hydro_config_sweep(path: Path) -> None:
    """speed x fin area and speed x cg_offset (through 0: the 6-D model) on every motion;
    these symmetric vehicles split everywhere, and the fast path decides all but rest."""
    cfg = load_config(str(path))
    for motion in cfg.motions:
        for specs in (["speed=-1.5:3:31", "hydrodynamics.fins.0.area=0:0.03:7"],
                      ["speed=-1.5:3:31", "cg_offset=-0.02:0.04:5"]):
            grid = build_grid(cfg, specs, motion.name)
            n, split, decided = compare(*grid.batch(0, grid.size))
            _report(f"{path.stem} {motion.name} {specs}", n, split, decided)
            assert split == n
            at_rest = np.sum(grid.values_at(0, grid.size)["speed"] == 0)
            assert decided >= 0.75 * (n - at_rest)


@pytest.mark.parametrize("term", ASYMMETRIC)
def test_an_asymmetric_derivative_does_not_split(term: str) -> None:
    """A coupling across the symmetry at a cruise of the finned REMUS: every point falls back."""
    cfg = load_config(str(CONFIGS[0]))
    hydro = cfg.vehicle.hydrodynamics
    vehicle = Vehicle(semiaxes=REMUS_AXES, cg_offset=0.02, fluid_density=1026.0,
                      hydrodynamics=Hydrodynamics(hydro.derivatives + (Derivative(term, 0.7),), hydro.fins))
    n, split, decided = compare(vehicle, AxialMotion("c", 0, np.linspace(0.1, 2.0, 40)))
    _report(f"REMUS + {term}", n, split, decided)
    assert split == 0 and decided == 0


@pytest.mark.parametrize("motion", [AxialMotion("sway", 1, np.linspace(0.1, 2.0, 40)),
                                    ObliqueMotion("yawed", 1, np.linspace(0.2, 2.0, 40), 30.0, 1)],
                         ids=["along-b2", "oblique-b2b3"])
def test_an_off_plane_motion_does_not_split(motion: object) -> None:
    """P2 or Gamma2 != 0: the motion leaves the plane of symmetry, every point falls back."""
    cfg = load_config(str(CONFIGS[0]))
    vehicle = Vehicle(semiaxes=REMUS_AXES, cg_offset=0.02, fluid_density=1026.0,
                      hydrodynamics=cfg.vehicle.hydrodynamics)
    n, split, decided = compare(vehicle, motion)
    _report(f"REMUS {motion.name}", n, split, decided)
    assert split == 0


CORPUS: list[tuple[int, int, int]] = []


@st.composite
def forced_vehicles(draw):
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    a = np.exp(rng.uniform(-1.5, 1.0)) * np.exp(rng.uniform(-1.5, 0.0, 3))
    l = 0.0 if draw(st.booleans()) else rng.uniform(-0.2, 0.2) * a.min()
    names = list(rng.choice(SYMMETRIC, size=rng.integers(1, 9), replace=False))
    if draw(st.booleans()):
        names.append(str(rng.choice(ASYMMETRIC)))
    terms = tuple(Derivative(str(k), rng.normal() * 10.0) for k in names)
    fins = tuple(Fin(f"f{j}", plane, rng.uniform(0, 0.2) * a.max() ** 2, rng.uniform(-1, 0.2) * a.max(), 3.0)
                 for j, plane in enumerate(rng.choice(["vertical", "horizontal"], size=rng.integers(0, 3))))
    vehicle = Vehicle(semiaxes=a, cg_offset=l, hydrodynamics=Hydrodynamics(terms, fins))
    family = draw(st.sampled_from(["b1", "b2", "b3", "oblique-b1b3", "oblique-b2b3"]))
    speed = rng.uniform(-3, 3, 60)
    if family == "b1":
        motion = AxialMotion("r", 0, speed, 0.0 if l else rng.uniform(-2, 2) * draw(st.sampled_from([0.0, 1.0])))
    elif family == "b2":
        motion = AxialMotion("r", 1, speed, 0.0)
    elif family == "b3":
        motion = AxialMotion("r", 2, speed, rng.uniform(-5, 5, 60) * draw(st.sampled_from([0.0, 1.0])))
    else:
        motion = ObliqueMotion("r", int(family[-3] == "2"), speed, rng.uniform(-80, 80, 60), 1)
    return vehicle, motion


# The corpus and its share run on one xdist worker, in this order (--dist loadgroup):
# spread over two, the share saw an empty corpus and skipped.
@pytest.mark.slow
@pytest.mark.xdist_group("dissipative_random_corpus")
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(system=forced_vehicles())
def test_random_vehicles_and_forces(system) -> None:
    n, split, decided = compare(*system)
    CORPUS.append((n, split, decided))


@pytest.mark.xdist_group("dissipative_random_corpus")
def test_random_corpus_share() -> None:
    """The corpus above reaches both paths (runs after it; skipped when run alone)."""
    if not CORPUS:
        pytest.skip("run with test_random_vehicles_and_forces")
    n, split, decided = np.sum(CORPUS, axis=0)
    _report("random corpus", n, split, decided)
    assert 0 < decided < n and split < n


# --------------------------------------------------------------------------- the parts

def test_tangent_basis_has_one_even_and_one_odd_vector() -> None:
    """Gamma in the x-z plane (exactly, or with a round-off y component): one column of Q
    is in the plane and one normal to it, whichever axis the basis starts from."""
    theta = np.linspace(-np.pi, np.pi, 73)
    gamma = np.stack([np.sin(theta), np.zeros_like(theta), np.cos(theta)], axis=-1)
    for g in (gamma, gamma + np.array([0.0, 1e-17, 0.0])):
        y = np.abs(sphere_tangent_basis(g)[:, 1, :])
        np.testing.assert_allclose(np.sort(y, axis=-1), np.broadcast_to([0.0, 1.0], y.shape), atol=1e-15)


def random_blocks(n: int, k: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    scales = np.exp(rng.uniform(-3, 3, (n, k)))                       # badly balanced, as the blocks are
    return rng.standard_normal((n, k, k)) * scales[:, :, None] / scales[:, None, :]


@pytest.mark.parametrize("k", [3, 4])
def test_characteristic_coefficients_are_numpy_poly(k: int) -> None:
    mats = random_blocks(500, k, k)
    coeffs, errors = dissipative_fast.characteristic_coefficients(np.ascontiguousarray(np.moveaxis(mats, 0, -1)))
    ref = np.stack([np.poly(m) for m in mats], axis=-1)
    assert np.all(np.abs(coeffs - ref) <= errors + 1e-13 * np.abs(ref))


@pytest.mark.parametrize("k", [3, 4])
def test_enclosures_hold_lapacks_eigenvalues(k: int) -> None:
    """Where the disks are disjoint, each holds exactly one of LAPACK's eigenvalues (to
    LAPACK's round-off)."""
    mats = random_blocks(2000, k, 10 + k)
    a = np.ascontiguousarray(np.moveaxis(mats, 0, -1))
    coeffs, errors = dissipative_fast.characteristic_coefficients(a)
    roots = dissipative_fast.polynomial_roots(coeffs)
    radii, apart = dissipative_fast.enclosure_radii(coeffs, errors, roots)
    lapack = np.linalg.eigvals(mats)
    size = np.linalg.norm(mats, axis=(-2, -1))
    dist = np.abs(roots.T[:, :, None] - lapack[:, None, :])           # (n, root, eigenvalue)
    nearest = np.min(dist, axis=-1)
    assert apart.mean() > 0.9
    assert np.all((nearest <= radii.T + 1e-12 * size[:, None])[apart])
    assert np.all(np.sort(np.argmin(dist, axis=-1)[apart], axis=-1) == np.arange(k))


def test_split_blocks_find_the_blocks_of_a_permuted_matrix() -> None:
    rng = np.random.default_rng(3)
    even, odd = rng.standard_normal((2, 50, 4, 4))
    order = np.array([1, 3, 5, 6, 0, 2, 4, 7])
    mats = np.zeros((50, 8, 8))
    mats[:, order[:4, None], order[None, :4]] = even
    mats[:, order[4:, None], order[None, 4:]] = odd
    scale = np.linalg.norm(mats, axis=(-2, -1))
    a, split = dissipative_fast.split_blocks(mats, order, scale)
    assert np.all(split)
    np.testing.assert_array_equal(np.moveaxis(a, -1, 0), np.concatenate([even, odd]))
    mats[:, 0, 1] = 1e-12 * scale                                     # above round-off: no split
    assert not np.any(dissipative_fast.split_blocks(mats, order, scale)[1])
