"""A full symmetric 6x6 generalized inertia from SNAME added-mass coefficients (issue 9).

The SNAME -> (Omega, v) mapping against an independent rigid-body M_RB, Lamb's values given
as coefficients (identical outputs), a rotation of the body axes about b3 (same spectrum),
the analytic Jacobian against finite differences on random couplings, conservation of H
and the Casimirs with couplings, the symmetry test as a real invariance, and the refusals.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from vehstab.pipeline.analysis import analyze, classify
from vehstab.config import load_config, parse_config
from vehstab.errors import ModelError
from vehstab.output.json_out import analysis_document, dumps
from vehstab.physics import dynamics, integrals
from vehstab.physics.equilibria import AxialMotion, ObliqueMotion, StateMotion
from vehstab.physics.mass_properties import (hat, kinetic_energy_margin, mass_properties, rigid_body_inertia,
                                              sname_to_body)
from vehstab.physics.vehicle import Vehicle
from vehstab.report.result import vehicle_dict
from vehstab.stability.ideal.tolerances import Tolerances

from comparison import assert_document_close
from test_examples import CONFIGS
from test_reliability import assert_refused, invoke

ROOT = Path(__file__).resolve().parent.parent
PRESTERO = ROOT / "configs" / "remus100_prestero.yaml"
E3 = np.array([0.0, 0.0, 1.0])


def _document(cfg) -> dict:
    tol = Tolerances()
    results = analyze(cfg.vehicle, cfg.motions, tol)
    doc = analysis_document(vehicle_dict(cfg.vehicle, mass_properties(cfg.vehicle)), results, tol.to_dict(),
                            cfg.notes, cfg.source)
    return json.loads(dumps(doc))


def _rotation(phi: float) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _with_inertia_matrix(vehicle: Vehicle, g: np.ndarray, body: np.ndarray) -> Vehicle:
    """The vehicle whose generalized inertia is ``g``: diag(body) as the body inertia, and
    everything else of g (off-diagonal body inertia included) carried by M_A."""
    mp = mass_properties(vehicle)
    added = sname_to_body(g - rigid_body_inertia(mp.mass, body, mp.cg_offset))
    return dataclasses.replace(vehicle, mass=float(mp.mass), inertia=tuple(body), added_mass=0.5 * (added + added.T))


def _random_coupled_vehicle(seed: int, cg: float = 0.03) -> Vehicle:
    """A triaxial vehicle with a random full symmetric PSD M_A (every entry coupled)."""
    rng = np.random.default_rng(seed)
    a = np.array([0.6, 0.25, 0.15]) * np.exp(rng.uniform(-0.3, 0.3, 3))
    base = Vehicle(semiaxes=a, fluid_density=1025.0, cg_offset=cg)
    mp = mass_properties(base)
    size = np.sqrt(np.concatenate([mp.mass_diag, mp.inertia_diag]))           # SNAME order: (u, v, w, p, q, r)
    b = rng.normal(size=(6, 6)) * 0.5 * size[:, None]
    return dataclasses.replace(base, mass=float(mp.mass), inertia=tuple(mp.body_inertia), added_mass=b @ b.T)


# ----------------------------------------------------------------------------- the mapping

def test_sname_mapping_matches_an_independent_rigid_body_matrix() -> None:
    """G = P (M_RB + M_A) P^T with M_RB = [[m I, -m hat(r_G)], [m hat(r_G), J_b]] (SNAME,
    r_G = l e3) and P the (u..r) -> (Omega, v) permutation; m l at (q, u), -m l at (p, v)."""
    vehicle = _random_coupled_vehicle(1, cg=0.04)
    mp = mass_properties(vehicle)
    m, l = float(mp.mass), float(mp.cg_offset)
    r_g = l * E3
    m_rb = np.block([[m * np.eye(3), -m * hat(r_g)], [m * hat(r_g), np.diag(mp.body_inertia)]])
    perm = np.eye(6)[[3, 4, 5, 0, 1, 2]]                       # rows: (p, q, r, u, v, w)
    expected = perm @ (m_rb + np.asarray(vehicle.added_mass)) @ perm.T
    np.testing.assert_allclose(mp.inertia_matrix, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    q_u, p_v = mp.inertia_matrix[1, 3] - expected[1, 3] + m * l, mp.inertia_matrix[0, 4] - expected[0, 4] - m * l
    assert q_u == pytest.approx(m * l, abs=1e-12) and p_v == pytest.approx(-m * l, abs=1e-12)
    # The kinetic energy in SNAME velocities equals 1/2 (Omega, v).G(Omega, v).
    nu = np.random.default_rng(2).normal(size=6)
    t_sname = 0.5 * nu @ (m_rb + np.asarray(vehicle.added_mass)) @ nu
    w = np.concatenate([nu[3:], nu[:3]])
    assert 0.5 * w @ mp.inertia_matrix @ w == pytest.approx(t_sname, rel=1e-13)


def test_inverse_blocks_are_the_inverse_of_the_full_matrix() -> None:
    for seed in range(5):
        mp = mass_properties(_random_coupled_vehicle(seed))
        inv = np.block([[mp.inv_a, mp.inv_b.T], [mp.inv_b, mp.inv_c]])
        np.testing.assert_allclose(inv @ mp.inertia_matrix, np.eye(6), rtol=0, atol=1e-10)
        assert mp.positive_definite and kinetic_energy_margin(mp.inertia_matrix) > 0


# ----------------------------------------------------------------------------- Lamb as SNAME

def _lamb_as_sname(path: Path) -> str:
    tree = yaml.safe_load(path.read_text())
    mp = mass_properties(load_config(path).vehicle)
    names = ("X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot")
    values = np.concatenate([mp.added_masses, mp.added_inertias])
    tree["added_mass"] = {n: -float(x) for n, x in zip(names, values)}
    return yaml.safe_dump(tree, sort_keys=False)


@pytest.mark.parametrize("path", [p for p in CONFIGS if p.stem != "remus100_prestero"], ids=lambda p: p.stem)
def test_lamb_coefficients_given_as_sname_give_the_lamb_outputs(path: Path) -> None:
    lamb = _document(load_config(path))
    sname = _document(parse_config(_lamb_as_sname(path), "<sname>"))
    assert sname["vehicle"].pop("added_mass_source") == "config"
    assert lamb["vehicle"].pop("added_mass_source") == "lamb"
    added_note = [n for n in sname.pop("notes") if n.startswith("added mass:")]
    assert len(added_note) == 1
    lamb.pop("notes")
    assert_document_close(sname, lamb)
    # The theorems still apply: the structure is Leonard's.
    assert [r["theorem"] is None for r in sname["results"]] == [r["theorem"] is None for r in lamb["results"]]


# ----------------------------------------------------------------------------- rotation about b3

ROTATED_CASES = [("remus100", (1.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
                 ("triaxial_intermediate", (0.0, 0.5, 0.0), (0.0, 0.0, 0.0)),
                 ("triaxial_intermediate", (0.0, 1.5, 0.0), (0.0, 0.0, 0.0)),
                 ("top_heavy_spinning", (0.0, 0.0, 0.5), (0.0, 0.0, 30.0))]


def _sorted_spectrum(batch) -> np.ndarray:
    eig = batch.ideal.spectrum.at(0)
    return np.array(sorted(eig, key=lambda z: (round(z.imag, 8), round(z.real, 8))))


@settings(max_examples=8, deadline=None)
@given(phi=st.floats(0.05, 2 * np.pi - 0.05), case=st.sampled_from(ROTATED_CASES))
def test_rotating_the_body_axes_about_b3_keeps_spectrum_and_verdict(phi: float, case) -> None:
    """b1' = R e1, b2' = R e2: G' = T^T G T with T = diag(R, R).  The CG stays on b3, so
    m l hat(e3) is unchanged; J, M gain b1-b2 couplings.  The motion in the new axes is
    (R^T Omega, R^T v, Gamma = e3), given through the ``state`` family."""
    name, v0, w0 = case
    vehicle = load_config(ROOT / "configs" / f"{name}.yaml").vehicle
    mp = mass_properties(vehicle)
    r = _rotation(phi)
    t = np.kron(np.eye(2), r)
    g_rot = t.T @ mp.inertia_matrix @ t
    rotated = _with_inertia_matrix(vehicle, g_rot, np.diag(r.T @ np.diag(mp.body_inertia) @ r))
    mp_rot = mass_properties(rotated)
    np.testing.assert_allclose(mp_rot.inertia_matrix, g_rot, rtol=0, atol=1e-12 * np.abs(g_rot).max())
    if not np.isclose(mp.mass_diag[0], mp.mass_diag[1]):
        assert abs(mp_rot.inertia_matrix[3, 4]) > 1e-6 * mp.mass_diag.max()       # a b1-b2 coupling
    before = classify(vehicle, StateMotion("x", omega=w0, velocity=v0, gravity_direction=tuple(E3)))
    after = classify(rotated, StateMotion("x", omega=tuple(r.T @ np.array(w0)), velocity=tuple(r.T @ np.array(v0)),
                                          gravity_direction=tuple(E3)))
    assert before.error_code[0] == after.error_code[0] == -1
    s0, s1 = _sorted_spectrum(before), _sorted_spectrum(after)
    np.testing.assert_allclose(s1, s0, rtol=0, atol=1e-8 * max(1.0, np.abs(s0).max()))
    assert after.verdict[0] == before.verdict[0]
    # The margin's sign (certified or not) is a property of the motion; its size is measured
    # in per-component balanced scales taken from diag(J) and diag(M), which the rotation
    # changes, so only its sign is frame-independent.
    if np.isfinite(before.margin[0]):
        assert np.sign(after.margin[0]) == np.sign(before.margin[0])
    else:
        assert np.isnan(after.margin[0])


# ----------------------------------------------------------------------------- Jacobian, conservation

@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), cg=st.sampled_from([0.0, 0.02, -0.03]))
def test_analytic_jacobian_equals_finite_differences_with_couplings(seed: int, cg: float) -> None:
    vehicle = _random_coupled_vehicle(seed, cg)
    mp = mass_properties(vehicle)
    n = 9 if cg else 6
    rng = np.random.default_rng(seed + 1)
    omega, v = rng.normal(size=3), rng.normal(size=3)
    mu = np.concatenate([mp.inertia_matrix @ np.concatenate([omega, v]), rng.normal(size=3)])[:n]
    jac = dynamics.jacobian(mp, mu)
    h = 1e-6 * np.maximum(np.abs(mu), 1.0)
    fd = np.stack([(dynamics.vector_field(mp, mu + h[j] * np.eye(n)[j]) - dynamics.vector_field(mp, mu - h[j] * np.eye(n)[j]))
                   / (2 * h[j]) for j in range(n)], axis=-1)
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-6 * np.abs(jac).max())
    # grad H = (Omega, v, -m g l e3): the velocities of the full inverse.
    grad = dynamics.gradient(mp, mu)
    np.testing.assert_allclose(grad[:6], np.linalg.solve(mp.inertia_matrix, mu[:6]), rtol=1e-10, atol=1e-12)


def _integrate(mp, mu0: np.ndarray, t_end: float) -> np.ndarray:
    sol = solve_ivp(lambda t, y: dynamics.vector_field(mp, y), (0.0, t_end), mu0, method="DOP853",
                    rtol=1e-11, atol=1e-12 * np.abs(mu0).max())
    assert sol.success
    return sol.y.T


def test_h_and_casimirs_are_conserved_with_couplings() -> None:
    vehicle = _random_coupled_vehicle(7, cg=0.03)
    mp = mass_properties(vehicle)
    rng = np.random.default_rng(3)
    gamma = rng.normal(size=3)
    mu0 = np.concatenate([mp.inertia_matrix @ rng.normal(size=6) * 0.3, gamma / np.linalg.norm(gamma)])
    traj = _integrate(mp, mu0, 5.0)
    h = dynamics.hamiltonian(mp, traj)
    casimirs = integrals.values(integrals.casimirs(9), traj)
    assert np.ptp(h) <= 1e-8 * np.abs(h).max()
    assert np.all(np.ptp(casimirs, axis=0) <= 1e-8 * np.abs(casimirs).max(axis=0))
    # The couplings do act: the motion is not the one of the diagonal vehicle.
    plain = _integrate(mass_properties(dataclasses.replace(vehicle, added_mass=np.diag(np.diag(vehicle.added_mass)))),
                       mu0, 5.0)
    assert np.abs(plain[-1] - traj[-1]).max() > 1e-3 * np.abs(traj).max()


def _b3_invariant(g: np.ndarray) -> np.ndarray:
    """The average of T^T G T over rotations by 0, 120 and 240 degrees about b3: exactly
    the group average for a quadratic form (its entries have Fourier modes up to 2)."""
    ts = [np.kron(np.eye(2), _rotation(phi)) for phi in (0.0, 2 * np.pi / 3, 4 * np.pi / 3)]
    return sum(t.T @ g @ t for t in ts) / 3.0


@pytest.mark.parametrize("symmetric", [True, False])
def test_pi3_integral_is_used_exactly_when_h_is_invariant_about_b3(symmetric: bool) -> None:
    """Pi3 is added to the conserved set iff the full G commutes with rotations about b3;
    checked against H(R mu) = H(mu) and against a simulation (Pi3 constant or not)."""
    vehicle = _random_coupled_vehicle(11, cg=0.03)
    mp = mass_properties(vehicle)
    g = _b3_invariant(mp.inertia_matrix) if symmetric else mp.inertia_matrix
    # Equal body moments (a physical body: the triangle inequality holds), half the smallest
    # rotational inertia, so that M_A carries the rest of g.
    coupled = _with_inertia_matrix(vehicle, g, np.full(3, 0.5 * np.diag(g)[0:3].min()))
    mp_c = mass_properties(coupled)
    assert bool(integrals.symmetry_axes(mp_c, 9)[2]) is symmetric
    rng = np.random.default_rng(5)
    mu = np.concatenate([rng.normal(size=6) * np.sqrt(np.diag(g)), E3 + 0.2 * rng.normal(size=3)])
    t = np.kron(np.eye(3), _rotation(0.9))
    invariant = np.isclose(dynamics.hamiltonian(mp_c, t @ mu), dynamics.hamiltonian(mp_c, mu), rtol=1e-12)
    assert bool(invariant) is symmetric
    traj = _integrate(mp_c, mu, 3.0)
    drift = np.ptp(traj[:, 2]) / np.abs(traj[:, 0:3]).max()
    assert bool(drift < 1e-8) is symmetric, drift


# ----------------------------------------------------------------------------- families and theorems

def test_families_refuse_what_the_couplings_break() -> None:
    vehicle = load_config(PRESTERO).vehicle
    mp = mass_properties(vehicle)
    # Rise along b3 with spin: P = D^T Omega + M v leaves b3 through Z_qdot (= M_wdot).
    with pytest.raises(ModelError, match="P x Omega"):
        classify(vehicle, AxialMotion("rise", 2, 0.5, 1.0))
    # Without spin the rise is an equilibrium, and so is the cruise.
    for motion in (AxialMotion("rise", 2, 0.5, 0.0), AxialMotion("cruise", 0, 1.0, 0.0)):
        assert classify(vehicle, motion).error_code[0] == -1
    # A sway-surge coupling X_vdot: M e1 is no longer along e1, a yaw moment turns the body.
    ma = np.array(vehicle.added_mass)
    ma[0, 1] = ma[1, 0] = 2.0
    skewed = dataclasses.replace(vehicle, added_mass=ma)
    with pytest.raises(ModelError, match="Pi x Omega"):
        classify(skewed, AxialMotion("cruise", 0, 1.0, 0.0))
    with pytest.raises(ModelError, match="yaw component"):
        classify(skewed, ObliqueMotion("glide", 0, 1.0, 20.0))
    assert mp.positive_definite


def test_oblique_balance_on_the_full_matrix_is_an_equilibrium() -> None:
    """Heave-pitch couplings (Z_qdot, M_wdot) keep M v in the b1-b3 plane; the tilt that
    balances P x v must give f(mu) = 0 with the full inverse."""
    vehicle = load_config(PRESTERO).vehicle
    batch = classify(vehicle, ObliqueMotion("glide", 0, 0.5, np.array([-20.0, 10.0, 30.0])))
    assert np.all(batch.error_code == -1)
    assert np.all(batch.points.residual < 1e-13)


def test_theorems_are_null_with_couplings_and_a_note_says_why() -> None:
    cfg = load_config(PRESTERO)
    for r in analyze(cfg.vehicle, cfg.motions):
        assert r.theorem is None
        if r.parameters["speed"]:
            assert any("no closed-form cross-check" in n for n in r.notes)
    # The same vehicle without the couplings is Leonard's: Theorem 2 applies and agrees.
    plain = dataclasses.replace(cfg.vehicle, added_mass=np.diag(np.diag(cfg.vehicle.added_mass)))
    result = analyze(plain, [AxialMotion("cruise", 0, 1.0)])[0]
    assert result.theorem["id"] == "leonard1997-theorem2" and result.theorem["agrees"]


# ----------------------------------------------------------------------------- config and CLI

BASE = "semiaxes: [0.8, 0.095, 0.095]\nfluid_density: 1026\ncg_offset: 0.02\nadded_mass:\n"


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "v.yaml"
    path.write_text(text)
    return path


def test_bad_coefficient_name_is_refused_with_a_suggestion(tmp_path: Path) -> None:
    path = _write(tmp_path, BASE + "  X_udot: -0.9\n  Y_rdt: 1.9\n")
    body = assert_refused(invoke("analyze", str(path)), f"{path}:6:3", "added_mass.Y_rdt",
                          ("not an SNAME added-mass coefficient",))
    assert "did you mean 'Y_rdot'?" in body
    path = _write(tmp_path, BASE + "  yvdot: -30\n")
    assert "did you mean 'Y_vdot'?" in assert_refused(invoke("validate", str(path)), f"{path}:5:3")


def test_non_symmetric_matrix_is_refused_naming_both_entries(tmp_path: Path) -> None:
    path = _write(tmp_path, BASE + "  Y_rdot: 1.93\n  N_vdot: 1.5\n")
    body = assert_refused(invoke("analyze", str(path)), f"{path}:6:11", "added_mass.N_vdot")
    assert "N_vdot = 1.5 and Y_rdot = 1.93" in body
    path = _write(tmp_path, BASE + "  Z_qdot: -1.93\n")
    body = assert_refused(invoke("validate", str(path)), f"{path}:5:11", "added_mass.Z_qdot")
    assert "M_wdot = 0 (not given, so 0)" in body


def test_indefinite_generalized_inertia_is_refused_with_its_smallest_eigenvalue(tmp_path: Path) -> None:
    path = _write(tmp_path, BASE + "  Y_vdot: -30\n  N_rdot: -3\n  Y_rdot: 40\n  N_vdot: 40\n")
    body = assert_refused(invoke("analyze", str(path)), f"{path}:5:3", "added_mass", ("not positive definite",))
    # Assembled independently in SNAME order: M_RB (uniform ellipsoid, r_G = l e3) + M_A.
    a, l = np.array([0.8, 0.095, 0.095]), 0.02
    m = 1026 * 4 / 3 * np.pi * np.prod(a)
    j_b = m / 5 * np.array([a[1]**2 + a[2]**2, a[0]**2 + a[2]**2, a[0]**2 + a[1]**2])
    m_rb = np.block([[m * np.eye(3), -m * hat(l * E3)], [m * hat(l * E3), np.diag(j_b)]])
    m_a = np.zeros((6, 6))
    m_a[1, 1], m_a[5, 5], m_a[1, 5], m_a[5, 1] = 30.0, 3.0, -40.0, -40.0
    smallest = np.linalg.eigvalsh(m_rb + m_a)[0]
    assert f"smallest eigenvalue {smallest:.4g} in SI units" in body


def test_added_mass_must_be_a_mapping_and_numbers(tmp_path: Path) -> None:
    path = _write(tmp_path, BASE.replace("added_mass:\n", "added_mass: [1, 2]\n"))
    assert_refused(invoke("analyze", str(path)), f"{path}:4:13", "added_mass", ("must be a mapping",))
    path = _write(tmp_path, BASE + "  X_udot: heavy\n")
    assert_refused(invoke("analyze", str(path)), f"{path}:5:11", "added_mass.X_udot", ("must be a number",))


def test_a_motion_the_couplings_break_is_refused_at_its_entry(tmp_path: Path) -> None:
    text = PRESTERO.read_text().split("equilibria:")[0] + (
        "equilibria:\n  - name: spin-rise\n    axis: b3\n    speed: 0.5\n    spin: 2.0\n")
    path = _write(tmp_path, text)
    line = text.count("\n", 0, text.index("  - name: spin-rise")) + 1
    assert_refused(invoke("analyze", str(path)), f"{path}:{line}:5", "equilibria[0]",
                   ("added-mass couplings break the axial motion along b3",))


def test_validate_and_json_say_which_added_mass_is_in_use() -> None:
    res = invoke("validate", str(PRESTERO))
    assert res.exit_code == 0 and "added mass: SNAME coefficients from the config" in res.stdout
    assert "replace Lamb's ellipsoid values" in res.stderr
    lamb = invoke("validate", str(ROOT / "configs" / "remus100.yaml"))
    assert "added mass" not in lamb.stdout
    doc = json.loads(invoke("analyze", str(PRESTERO), "-f", "json").stdout)
    assert doc["vehicle"]["added_mass_source"] == "config"
    matrix = np.array(doc["vehicle"]["added_mass_matrix"])
    assert matrix.shape == (6, 6) and np.array_equal(matrix, matrix.T)
    assert matrix[1, 5] == -1.93 and matrix[2, 4] == 1.93 and matrix[0, 0] == 0.93       # -Y_rdot, -Z_qdot, -X_udot


def test_sweeping_a_coefficient_equals_editing_the_config(tmp_path: Path) -> None:
    res = invoke("sweep", str(PRESTERO), "-e", "cruise-1.0", "--grid", "added_mass.Y_rdot=0,3", "-f", "csv")
    assert res.exit_code == 0, res.output
    rows = [line.split(",") for line in res.stdout.splitlines()[1:]]
    for row in rows:
        text = PRESTERO.read_text().replace("Y_rdot: 1.93", f"Y_rdot: {row[0]}").replace(
            "N_vdot: 1.93", f"N_vdot: {row[0]}")
        cfg = parse_config(text)
        single = analyze(cfg.vehicle, [m for m in cfg.motions if m.name == "cruise-1.0"])[0]
        assert float(row[2]) == pytest.approx(single.growth_rate, rel=1e-12)
    # Y_rdot and N_vdot are one entry of the symmetric matrix: sweeping both is refused.
    res = invoke("sweep", str(PRESTERO), "-e", "cruise-1.0", "--grid", "added_mass.Y_rdot=0,3",
                 "--grid", "added_mass.N_vdot=1,2")
    assert res.exit_code == 2 and "one entry, two names" in res.stderr
    lamb = invoke("sweep", str(ROOT / "configs" / "remus100.yaml"), "-e", "cruise-1.0",
                  "--grid", "added_mass.Y_rdot=0,3")
    assert lamb.exit_code == 2 and "has no added_mass" in lamb.stderr


@pytest.mark.slow
def test_boundary_on_a_coefficient_finds_theorem_2s_pitch_threshold(tmp_path: Path) -> None:
    """Lamb's coefficients as SNAME keep Leonard's structure, so Theorem 2 applies while
    Y_vdot (that is, m2) moves: the pitch threshold m g l = (1/m2 - 1/m3) (m2 U)^2 solved
    for m2 by hand must be where ``boundary`` puts the verdict change."""
    path = _write(tmp_path, _lamb_as_sname(ROOT / "configs" / "triaxial_intermediate.yaml"))
    res = invoke("boundary", str(path), "-e", "sway-fast", "--solve", "added_mass.Y_vdot", "-f", "json")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    lo, hi = doc["parameter"]["within"]
    assert lo < hi < 0
    mp = mass_properties(load_config(path).vehicle)
    m, m3, u = float(mp.mass), float(mp.mass_diag[2]), 1.5
    # mgl = (m2 - m2^2/m3) U^2  <=>  m2^2 - m3 m2 + m3 mgl / U^2 = 0; the root below m3/2 is
    # where m2 (growing from m) first makes the motion pitch-stable.
    disc = np.sqrt(m3**2 / 4 - m3 * float(mp.mgl) / u**2)
    roots = [m3 / 2 - disc, m3 / 2 + disc]
    expected = [-(m2 - m) for m2 in roots if lo < -(m2 - m) < hi]
    values = [t["value"] for t in doc["thresholds"]]
    assert len(values) == len(expected) >= 1
    np.testing.assert_allclose(sorted(values), sorted(expected), rtol=1e-7)
    assert all(t["theorem"] == "leonard1997-theorem2" for t in doc["thresholds"])
    res = invoke("boundary", str(PRESTERO), "-e", "rest", "--solve", "added_mass.Y_wdot")
    assert_refused(res, None, None, ("expected --within LO:HI",))


@pytest.mark.parametrize("y_rdot, z_qdot", [(1.93, -1.93), (-2.5, 0.7), (0.0, 3.1), (4.0, -4.0)])
def test_munk_divergence_with_couplings_matches_its_closed_form(y_rdot: float, z_qdot: float) -> None:
    """l = 0, cruise along b1 at U.  With x = (v, r) and c = -Y_rdot (M_A[v, r]):
    (m2 v + c r)' = -m1 U r,  (c v + I3 r)' = (m1 - m2) U v - c U r, whose characteristic
    polynomial is (m2 I3 - c^2) lambda^2 + m1 (m1 - m2) U^2 = 0 (the c U lambda terms
    cancel): lambda^2 = m1 (m2 - m1) U^2 / (m2 I3 - Y_rdot^2).  Heave-pitch is the same
    with (m3, I2, Z_qdot).  The spectrum must hold both real pairs."""
    text = PRESTERO.read_text().replace("cg_offset: 0.0196", "cg_offset: 0").replace(
        "Y_rdot: 1.93", f"Y_rdot: {y_rdot}").replace("N_vdot: 1.93", f"N_vdot: {y_rdot}").replace(
        "Z_qdot: -1.93", f"Z_qdot: {z_qdot}").replace("M_wdot: -1.93", f"M_wdot: {z_qdot}")
    cfg = parse_config(text)
    mp = mass_properties(cfg.vehicle)
    m1, m2, m3 = mp.mass_diag
    _, i2, i3 = mp.inertia_diag
    u = 1.3
    sway_yaw = np.sqrt(m1 * (m2 - m1) / (m2 * i3 - y_rdot**2)) * u
    heave_pitch = np.sqrt(m1 * (m3 - m1) / (m3 * i2 - z_qdot**2)) * u
    batch = classify(cfg.vehicle, AxialMotion("cruise", 0, u))
    eig = batch.ideal.spectrum.at(0)
    positive = np.sort(eig.real[eig.real > 1e-9])
    np.testing.assert_allclose(positive, np.sort([sway_yaw, heave_pitch]), rtol=1e-9)
    assert batch.growth_rate[0] == pytest.approx(max(sway_yaw, heave_pitch), rel=1e-9)
