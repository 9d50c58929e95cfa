"""Modes, Krein signatures, threshold mechanisms and dissipation-induced instability
(issue 11; physics.md "Modes and Krein signatures" and Theorem 3)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vehstab.pipeline.analysis import analyze, classify
from vehstab.pipeline.boundary import thresholds
from vehstab.config import load_config
from vehstab.physics import dynamics
from vehstab.physics.equilibria import AxialMotion
from vehstab.physics.forces import Derivative, Hydrodynamics
from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.vehicle import Vehicle
from vehstab.stability.modes import dissipation as dis
from vehstab.stability.modes.mechanism import modes_at
from vehstab.stability.modes.modes import energy_sign, krein_energies
from vehstab.stability.verdicts import Verdict
from vehstab.sweep.grid import apply_parameters

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def _motion(cfg, name):
    return next(m for m in cfg.motions if m.name == name)


def _batch(vehicle, motion):
    fields = {k: np.array([v]) for k, v in motion.parameters().items()}
    return classify(vehicle, dataclasses.replace(motion, **fields))


def _result(config: str, name: str):
    cfg = load_config(CONFIGS / config)
    return next(r for r in analyze(cfg.vehicle, cfg.motions) if r.name == name)


def _thresholds(config: str, motion: str, solve: str, lo: float, hi: float, samples: int = 101):
    cfg = load_config(CONFIGS / config)
    m = _motion(cfg, motion)

    def build(p, q):
        return apply_parameters(cfg.vehicle, m, {solve: p})

    return thresholds(build, lo, hi, np.array([np.nan]), samples=samples)[0]


# --------------------------------------------------------------------------- REMUS at rest

def test_remus_at_rest_has_a_roll_and_a_pitch_mode_of_one_sign():
    r = _result("remus100.yaml", "rest")
    mp = mass_properties(load_config(CONFIGS / "remus100.yaml").vehicle)
    assert [m["label"] for m in r.modes] == ["roll", "pitch"]
    # Small oscillations about rest: omega_k^2 = m g l A_kk, A = (J - D M^-1 D^T)^-1 (the CG
    # offset couples roll to sway and pitch to surge).
    for m, k in zip(r.modes, (0, 1)):
        assert m["kind"] == "oscillation"
        assert m["frequency"] == pytest.approx(np.sqrt(float(mp.mgl * mp.inv_a[k, k])), rel=1e-10)
    assert [round(m["frequency"], 3) for m in r.modes] == [7.591, 0.904]        # the README's numbers
    assert {m["energy_sign"] for m in r.modes} == {1}
    assert r.krein["transverse_eigenvalues"] == 3                               # nongeneric: P = 0


def test_mode_shape_is_normalised_to_unit_kinetic_energy():
    r = _result("remus100.yaml", "cruise-0.5")
    mp = mass_properties(load_config(CONFIGS / "remus100.yaml").vehicle)
    for m in r.modes:
        omega = np.array([complex(*c) for c in m["shape"]["Omega"]])
        v = np.array([complex(*c) for c in m["shape"]["v"]])
        nu = np.concatenate([omega, v])
        j, mm = mp.inertia_diag, mp.mass_diag
        ml = float(mp.mass * mp.cg_offset)
        inertia = np.zeros((6, 6))
        inertia[:3, :3], inertia[3:, 3:] = np.diag(j), np.diag(mm)
        d = ml * np.array([[0, -1, 0], [1, 0, 0], [0, 0, 0]])          # D = m l hat(e3)
        inertia[:3, 3:], inertia[3:, :3] = d, d.T
        assert 0.5 * np.real(nu.conj() @ inertia @ nu) == pytest.approx(1.0, rel=1e-9)
    assert [m["kind"] for m in r.modes] == ["oscillation", "oscillation", "divergence"]
    assert r.modes[-1]["label"] == "sway-yaw" and r.modes[-1]["growth_rate"] == pytest.approx(r.growth_rate)


# --------------------------------------------------------------------------- mechanisms

@pytest.mark.slow
@pytest.mark.parametrize("config, motion, lo, hi", [
    ("prolate_coincident.yaml", "fast-spin", 0.0, 100.0),      # Theorem 1's spin threshold
    ("rising_spinning.yaml", "rise-fast", 0.0, 100.0),         # Theorem 3's spectral boundary
])
def test_spin_thresholds_are_krein_collisions_of_opposite_signs(config, motion, lo, hi):
    (t,) = _thresholds(config, motion, "spin", lo, hi)
    assert t.mechanism["mechanism"] == "hamiltonian_hopf"
    signs = sorted(m["energy_sign"] for m in t.mechanism["modes"])
    assert signs == [-1, 1]
    # The two modes meet at the collision frequency (to the sqrt of the side offset).
    freqs = [m["frequency"] for m in t.mechanism["modes"]]
    assert abs(freqs[0] - freqs[1]) < 0.05 * t.mechanism["frequency"]
    assert t.value == pytest.approx(t.closed_form, rel=1e-7)


@pytest.mark.slow
def test_theorem3_speed_thresholds_are_certificate_then_hopf():
    cert, hopf = _thresholds("rising_spinning.yaml", "rise-fast-fast-spin", "speed", 0.0, 2.0)
    mp = mass_properties(load_config(CONFIGS / "rising_spinning.yaml").vehicle)
    m1, m3 = mp.mass_diag[0], mp.mass_diag[2]
    # eq. (46): m g l = (1/m3 - 1/m1) (m3 U)^2
    u46 = float(np.sqrt(mp.mgl / (1 / m3 - 1 / m1)) / m3)
    assert cert.mechanism["mechanism"] == "certificate" and cert.value == pytest.approx(u46, rel=1e-8)
    assert hopf.mechanism["mechanism"] == "hamiltonian_hopf"
    assert sorted(m["energy_sign"] for m in hopf.mechanism["modes"]) == [-1, 1]


@pytest.mark.slow
def test_theorem2_pitch_threshold_is_a_divergence():
    (t,) = _thresholds("triaxial_intermediate.yaml", "sway-slow", "speed", 0.0, 5.0)
    assert t.mechanism["mechanism"] == "divergence" and t.mechanism["frequency"] == 0.0
    # Along b2 the "pitch" of the motion is heave with rotation about b1; labels use body axes,
    # and near the threshold the slow mode's kinetic energy is almost all heave.
    assert "heave" in t.mechanism["modes"][0]["label"]


@pytest.mark.slow
def test_family_end_is_equilibrium():
    ts = _thresholds("oblique_glide.yaml", "glide-20", "speed", 0.0, 5.0)
    assert ts[-1].above is None and ts[-1].mechanism["mechanism"] == "equilibrium"


# --------------------------------------------------------------------------- Theorem 3's band

def _damped_growth(problem, d_jac, eps, lam):
    w = np.linalg.eigvals(problem.jac + eps * d_jac)
    return w[np.argmin(np.abs(w - lam))]


def test_band_has_one_negative_energy_pair_destabilised_by_roll_pitch_damping():
    cfg = load_config(CONFIGS / "rising_spinning.yaml")
    batch = _batch(cfg.vehicle, _motion(cfg, "rise-fast-fast-spin"))
    problem, modes, _ = modes_at(batch, 0)
    signs = [energy_sign(m.energy) for m in modes]
    assert signs.count(-1) == 1 and signs.count(1) == len(modes) - 1
    hydro, _ = dis.default_probe(problem)
    d_jac = dis.probe_jacobian(problem, hydro, cfg.vehicle.fluid_density)
    growth = dis.first_order_growth(problem, modes, d_jac)
    for mode, g in zip(modes, growth):
        assert (g.real > 0) == (energy_sign(mode.energy) == -1)
        errors = []
        for eps in (1e-2, 1e-3):
            shift = (_damped_growth(problem, d_jac, eps, mode.eigenvalue) - mode.eigenvalue).real
            errors.append(abs(shift / eps - g.real) / abs(g.real))
        # first order: the relative error is O(eps) (shrinks ~10x with eps)
        assert errors[1] < 1e-3 and errors[1] < 0.2 * errors[0] + 1e-9
    # rate proportional to the damping: doubling eps doubles the growth
    bad = modes[signs.index(-1)]
    g1 = _damped_growth(problem, d_jac, 1e-3, bad.eigenvalue).real
    g2 = _damped_growth(problem, d_jac, 2e-3, bad.eigenvalue).real
    assert g1 > 0 and g2 / g1 == pytest.approx(2.0, rel=1e-3)
    # The same damping leaves the certified slow riser neutral or decaying.
    slow = _batch(cfg.vehicle, _motion(cfg, "rise-slow"))
    p2, modes2, _ = modes_at(slow, 0)
    d2 = dis.probe_jacobian(p2, dis.default_probe(p2)[0], cfg.vehicle.fluid_density)
    assert all(g.real <= 1e-12 for g in dis.first_order_growth(p2, modes2, d2))
    w = np.linalg.eigvals(p2.jac + 1e-2 * d2)
    assert np.max(w.real) <= 1e-9 * np.max(np.abs(w))


def test_band_result_reports_negative_energy_mode_and_notes():
    r = _result("rising_spinning.yaml", "rise-fast-fast-spin")
    assert r.verdict is Verdict.SPECTRALLY_STABLE
    neg = [m for m in r.modes if m["energy_sign"] == -1]
    assert len(neg) == 1 and r.dissipation["destabilised"] == [neg[0]["label"]]
    assert any(n.startswith("dissipation destabilises it") and neg[0]["label"] in n for n in r.notes)
    assert any("keep P parallel to Gamma" in n for n in r.notes)


def test_config_hydrodynamics_is_the_probe():
    cfg = load_config(CONFIGS / "rising_spinning.yaml")
    hydro = Hydrodynamics(derivatives=(Derivative("K_p", -0.5), Derivative("M_q", -0.5), Derivative("Y_v", -3.0)))
    vehicle = dataclasses.replace(cfg.vehicle, hydrodynamics=hydro)
    r = next(x for x in analyze(vehicle, cfg.motions) if x.name == "rise-fast-fast-spin")
    assert r.dissipation["probe"]["source"] == "config"
    batch = _batch(cfg.vehicle, _motion(cfg, "rise-fast-fast-spin"))
    problem, modes, _ = modes_at(batch, 0)
    # Independent check: the damped Jacobian straight from dynamics.jacobian with the forcing.
    full = dynamics.jacobian(problem.mp, problem.mu[None], dynamics.Forcing(hydro, cfg.vehicle.fluid_density))[0]
    eps = 1e-4
    damped = np.linalg.eigvals(problem.jac + eps * (full - dynamics.jacobian(problem.mp, problem.mu[None])[0])
                               * problem.d[None, :] / problem.d[:, None])
    for mode, row in zip(modes, r.dissipation["modes"]):
        shift = (damped[np.argmin(np.abs(damped - mode.eigenvalue))] - mode.eigenvalue).real / eps
        assert shift == pytest.approx(row["growth_per_unit_damping"], rel=1e-3)


@pytest.mark.slow
def test_stratum_margin_changes_sign_at_the_spectral_condition():
    """On P || Gamma, the sub-Casimir test is definite exactly where Theorem 3's spectral
    condition holds (Leonard's Fig. 4 condition, stability with drift)."""
    from vehstab.stability.modes.leaf import stratum_margin

    cfg = load_config(CONFIGS / "rising_spinning.yaml")
    (t,) = _thresholds("rising_spinning.yaml", "rise-fast", "spin", 0.0, 100.0)
    for spin, positive in ((t.closed_form * 0.98, False), (t.closed_form * 1.02, True)):
        motion = dataclasses.replace(_motion(cfg, "rise-fast"), spin=spin)
        problem, _, _ = modes_at(_batch(cfg.vehicle, motion), 0)
        assert (stratum_margin(problem, 1e-9) > 0) == positive


# --------------------------------------------------------------------------- frames

@pytest.mark.parametrize("config, motion", [("remus100.yaml", "rest"), ("rising_spinning.yaml", "rise-fast-fast-spin"),
                                            ("rising_spinning.yaml", "rise-slow")])
def test_signs_do_not_change_along_a_casimir_only_free_family(config, motion):
    cfg = load_config(CONFIGS / config)
    problem, modes, _ = modes_at(_batch(cfg.vehicle, _motion(cfg, motion)), 0)
    assert problem.free.shape[-1] >= 1 and not any(problem.sym_free)        # nongeneric, Casimir-only
    y = np.stack([m.vector for m in modes], axis=-1)
    base = [energy_sign(e) for e in krein_energies(problem.s_body, y)]
    for s1 in problem.frame_s:
        # The free direction's Hessian vanishes on every mode (they lie on the leaf).
        assert np.max(np.abs(y.conj().T @ s1 @ y)) <= 1e-9 * np.linalg.norm(s1)
        for t in (-1e3, -1.0, 1.0, 1e3):
            assert [energy_sign(e) for e in krein_energies(problem.s_body + t * s1, y)] == base


def test_a_free_pi3_multiplier_is_a_rotating_frame():
    r = _result("prolate_coincident.yaml", "fast-spin")
    assert sorted(m["energy_sign"] for m in r.modes) == [-1, 1]                 # body frame: mixed
    frame = r.krein["certificate_frame"]
    assert frame["energy_signs"] == [1, 1]                                      # certificate frame: one sign
    assert frame["rotation_rate"]["Pi3"] == pytest.approx(r.energy_casimir["multipliers"][2], rel=1e-6)


# --------------------------------------------------------------------------- random vehicles

_settings = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.slow
@_settings
@given(a=st.floats(0.05, 0.5), r2=st.sampled_from([1.0, 0.6, 1.4]), r3=st.floats(0.3, 4.0),
       l_frac=st.sampled_from([0.0, 0.02, 0.1]), speed=st.floats(0.1, 2.0), spin=st.floats(0.0, 80.0))
def test_signs_are_uniform_at_certified_points_in_the_certificate_frame(a, r2, r3, l_frac, speed, spin):
    semiaxes = (a, a * r2, a * r3)
    l = l_frac * min(semiaxes)
    motions = [AxialMotion(f"b{k + 1}", k, speed, spin if (l == 0 or k == 2) else 0.0) for k in range(3)]
    motions += [AxialMotion("rest", 2, 0.0, 0.0), AxialMotion("slow", 2, 0.1 * speed, spin)]
    certified = 0
    for r in analyze(Vehicle(semiaxes=semiaxes, cg_offset=l), motions):
        if r.verdict is not Verdict.LYAPUNOV_STABLE:
            continue
        certified += 1
        frame = r.krein["certificate_frame"]
        signs = frame["energy_signs"] if frame else [m["energy_sign"] for m in r.modes]
        assert len(set(signs)) <= 1 and None not in signs
    assert certified or l == 0          # bottom-heavy at rest is always certified


def _spin_vehicles(seed: int, per_offset: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Prolate spinners (a, a, a ratio), a in [0.05, 0.3], ratio in [1.5, 5], translating at
    0.3 to 2 m/s, with l = 0, 0.01 a and 0.05 a: for each l the corners of the (a, ratio,
    speed) box, then seeded uniform draws.  (semiaxes (N, 3), cg offsets (N,), speeds (N,))."""
    lows, highs = np.array([0.05, 1.5, 0.3]), np.array([0.3, 5.0, 2.0])
    corners = np.array(np.meshgrid(*[[0.0, 1.0]] * 3, indexing="ij")).reshape(3, -1).T
    rng = np.random.default_rng(seed)
    draws, offsets = [], []
    for l_frac in (0.0, 0.01, 0.05):
        u = np.vstack([corners, rng.uniform(size=(per_offset - len(corners), 3))])
        draws.append(lows + u * (highs - lows))
        offsets.append(np.full(per_offset, l_frac))
    (a, ratio, speed), l_frac = np.vstack(draws).T, np.concatenate(offsets)
    return np.stack([a, a, a * ratio], axis=-1), l_frac * a, speed


@pytest.mark.slow
def test_every_hopf_threshold_joins_opposite_body_frame_signs():
    """Every Hamiltonian-Hopf spin threshold in [0, 200] rad/s of 36 prolate spinners (corners
    and seeded draws of the box a hypothesis run drew 12 from, one at a time) is a collision
    of modes of opposite energy signs.  The vehicles are the rows of one batched solve
    (test_boundary.py's way: it costs about what one did alone)."""
    semiaxes, cg, speed = _spin_vehicles(5, 12)
    vehicles = Vehicle(semiaxes=semiaxes, cg_offset=cg)

    def build(p, q):
        k = q.astype(int)
        return (dataclasses.replace(vehicles, semiaxes=semiaxes[k], cg_offset=cg[k]),
                AxialMotion("m", np.full(p.shape, 2), speed[k], p))

    found = thresholds(build, 0.0, 200.0, np.arange(len(speed), dtype=float), samples=41)
    hopf = [t for row in found for t in row if t.mechanism["mechanism"] == "hamiltonian_hopf"]
    assert len(hopf) >= len(speed) // 2, [len(row) for row in found]          # not vacuous
    for t in hopf:
        assert sorted(m["energy_sign"] for m in t.mechanism["modes"]) == [-1, 1], t


def test_batched_negative_energy_flags_mark_exactly_theorem3s_band():
    """The map's hatch: negative-energy modes exist exactly between eq. (46) and the spectral
    condition (closed forms), and the per-point report agrees with the batched flags."""
    from vehstab.stability.modes.signatures import krein_flags

    cfg = load_config(CONFIGS / "rising_spinning.yaml")
    speed, spin = np.meshgrid(np.linspace(0.05, 1.5, 9), np.linspace(0.0, 100.0, 9), indexing="ij")
    batch = classify(cfg.vehicle, AxialMotion("grid", 2, speed.ravel(), spin.ravel()))
    negative, complex_lead = krein_flags(batch)
    mp = mass_properties(cfg.vehicle)
    m1, m3, i3 = mp.mass_diag[0], mp.mass_diag[2], mp.inertia_diag[2]
    munk = (1 / m3 - 1 / m1) * (m3 * speed.ravel()) ** 2
    band = (mp.mgl < munk) & (mp.mgl > munk - (i3 * spin.ravel()) ** 2 * mp.inv_a[0, 0] / 4)
    assert np.array_equal(negative, band) and band.any()
    unstable = batch.verdict == 0
    assert np.array_equal(complex_lead[unstable], spin.ravel()[unstable] > 0)     # spin 0: a real pair
    for i in np.flatnonzero(band)[:2]:
        _, modes, _ = modes_at(batch, int(i))
        assert {energy_sign(m.energy) for m in modes} == {-1, 1}


def test_a_threshold_at_the_end_of_the_interval_is_read_inside_it():
    """REMUS at rest -> moving along b1: the yaw (Munk) divergence is born from a zero
    eigenvalue of the rest state, so it is the diverging mode that is named."""
    (t,) = _thresholds("remus100.yaml", "rest", "speed", 0.0, 5.0)
    assert t.value == 0.0 and t.mechanism["mechanism"] == "divergence"
    assert t.mechanism["modes"][0]["label"] == "sway-yaw" and t.mechanism["modes"][0]["energy_sign"] is None


@pytest.mark.parametrize("width", [40, 80, 200])
def test_modes_output_never_cuts_a_number(monkeypatch, width):
    import io
    import json

    from vehstab.output.json_out import analysis_document, dumps
    from vehstab.output.table import write_table
    from vehstab.report.result import vehicle_dict

    cfg = load_config(CONFIGS / "rising_spinning.yaml")
    results = analyze(cfg.vehicle, cfg.motions)
    doc = json.loads(dumps(analysis_document(vehicle_dict(cfg.vehicle, mass_properties(cfg.vehicle)), results,
                                             {"growth_rtol": 1e-6}, cfg.notes, cfg.source)))
    monkeypatch.setenv("COLUMNS", str(width))
    out = io.StringIO()
    write_table(doc, out)
    section = " ".join(out.getvalue().split("Modes (energy sign", 1)[1].split())
    assert "…" not in section
    for r in doc["results"]:
        for m in r["modes"]:
            assert f"{m['frequency']:.4g}" in section


def test_roll_pitch_damping_destabilises_theorem1s_certified_spin_because_it_breaks_pi_dot_p():
    """l = 0: a damping torque tau changes the Casimir Pi.P at the rate tau.P, so the
    ideal-fluid certificate says nothing about it; the first-order growth is real (checked
    against the damped spectrum), and the note says so."""
    cfg = load_config(CONFIGS / "prolate_coincident.yaml")
    r = next(x for x in analyze(cfg.vehicle, cfg.motions) if x.name == "fast-spin")
    assert r.verdict is Verdict.LYAPUNOV_STABLE and r.dissipation["destabilised"] == ["surge-sway"]
    assert any("although it is certified" in n for n in r.notes)
    problem, modes, _ = modes_at(_batch(cfg.vehicle, _motion(cfg, "fast-spin")), 0)
    hydro, _ = dis.default_probe(problem)
    full = dynamics.jacobian(problem.mp, problem.mu[None], dynamics.Forcing(hydro, cfg.vehicle.fluid_density))[0]
    w = np.linalg.eigvals(full)
    predicted = max(row["growth_per_unit_damping"] for row in r.dissipation["modes"])
    assert np.max(w.real) == pytest.approx(predicted, rel=1e-3)          # eps = 1 is already small
    # d(Pi.P)/dt = tau . P along the damped flow, nonzero off the equilibrium
    mu = problem.mu + 1e-3 * np.real(problem.d * (problem.kernel @ modes[0].vector))
    f = dynamics.vector_field(problem.mp, mu[None], dynamics.Forcing(hydro, cfg.vehicle.fluid_density))[0]
    rate = f[0:3] @ mu[3:6] + mu[0:3] @ f[3:6]
    omega, _ = dynamics.velocities(problem.mp, mu[None])
    tau = np.array([float(hydro.derivatives[0].value) * omega[0, 0], float(hydro.derivatives[1].value) * omega[0, 1], 0])
    assert rate == pytest.approx(tau @ mu[3:6], rel=1e-9) and abs(rate) > 0


def test_degenerate_eigenspace_gets_one_basis_whatever_lapack_returns() -> None:
    """The two tilts of an axisymmetric riser share a frequency: any unitary mix of their
    eigenvectors is as good, so the reported modes (labels, shapes) must not depend on the
    mix LAPACK returns.  Mixing the eigenspace by a random unitary gives the same modes."""
    from vehstab.stability.modes import modes as modes_mod

    rng = np.random.default_rng(7)
    block = rng.standard_normal((8, 2)) + 1j * rng.standard_normal((8, 2))
    secondary = rng.standard_normal((8, 8))
    secondary = secondary @ secondary.T
    mix, _ = np.linalg.qr(rng.standard_normal((2, 2)) + 1j * rng.standard_normal((2, 2)))
    a = modes_mod._canonical_basis(block, secondary)
    b = modes_mod._canonical_basis(block @ mix, secondary)
    for k in range(2):                       # equal up to a phase per vector
        overlap = np.vdot(a[:, k], b[:, k])
        assert abs(abs(overlap) - 1.0) < 1e-12
        assert np.allclose(b[:, k] * np.conj(overlap) / abs(overlap), a[:, k], atol=1e-12)


def test_a_slow_mode_of_a_certified_motion_keeps_its_energy_sign() -> None:
    """A near-sphere (a3 = 0.99999 a1) rising slowly with spin is certified; its tilt mode
    is slow (6e-5 rad/s), so y* S y is tiny, but so is |S y|: the mode is not Krein-null and
    must get the certificate's sign (hypothesis found this one: the energy had been
    normalised by ||S|| |y|^2, which ties the sign threshold to the frequency)."""
    r, = analyze(Vehicle(semiaxes=(0.5, 0.5, 0.499995), cg_offset=0.0), [AxialMotion("slow", 2, 0.05, 6.0)])
    assert r.verdict is Verdict.LYAPUNOV_STABLE
    slow = min(r.modes, key=lambda m: m["frequency"])
    assert slow["frequency"] < 1e-4
    assert [m["energy_sign"] for m in r.modes] == [1, 1]
