"""The oblique and state families: configs, residuals, refinement and consistency with axial."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vehstab import AxialMotion, Vehicle, analyze, classify
from vehstab.config import MOTION_PARSERS, parse_config
from vehstab.errors import ConfigError
from vehstab.physics import dynamics
from vehstab.physics.equilibria import FAMILIES, ObliqueMotion, StateMotion
from vehstab.physics.mass_properties import mass_properties

REMUS = Vehicle(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02)
TRI = Vehicle(semiaxes=(1.0, 0.5, 0.3), cg_offset=0.05)


def test_config_and_core_know_the_same_families() -> None:
    assert set(MOTION_PARSERS) == set(FAMILIES)


@pytest.mark.parametrize("vehicle", [REMUS, TRI], ids=["remus", "triaxial"])
@pytest.mark.parametrize("plane", [0, 1])
def test_oblique_at_zero_angle_is_the_axial_motion(vehicle: Vehicle, plane: int) -> None:
    speeds = np.array([0.2, 0.7, 1.5])
    ob = classify(vehicle, ObliqueMotion("o", plane, speeds, 0.0))
    ax = classify(vehicle, AxialMotion("a", plane, speeds))
    np.testing.assert_allclose(ob.state, ax.state, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(ob.verdict, ax.verdict)
    np.testing.assert_allclose(ob.growth_rate, ax.growth_rate, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("plane", [0, 1])
@pytest.mark.parametrize("branch", [1, -1])
def test_oblique_states_are_equilibria_with_unit_gravity(plane: int, branch: int) -> None:
    angles = np.linspace(-80.0, 80.0, 17)
    batch = classify(TRI, ObliqueMotion("o", plane, 0.4, angles, branch))
    ok = batch.error_code < 0
    assert ok.sum() >= 10
    np.testing.assert_allclose(np.linalg.norm(batch.state[ok, 6:], axis=-1), 1.0, atol=1e-14)
    assert np.all(batch.points.residual[ok] < 1e-14)
    assert np.all(np.sign(batch.state[ok, 8]) == branch)
    # The balance P x v = m g l Gamma x e3 (physics.md), checked directly.
    mp = mass_properties(TRI)
    omega, v = dynamics.velocities(mp, batch.state[ok])
    lhs = np.cross(batch.state[ok, 3:6], v)
    rhs = float(mp.mgl) * np.cross(batch.state[ok, 6:9], [0.0, 0.0, 1.0])
    np.testing.assert_allclose(lhs, rhs, atol=1e-12 * np.abs(lhs).max())
    np.testing.assert_allclose(omega, 0.0, atol=1e-15)


def test_oblique_infeasible_when_gravity_cannot_balance_the_munk_moment() -> None:
    mp = mass_properties(REMUS)
    m1, _, m3 = mp.mass_diag
    # |Gamma1| = |(m1 - m3) U^2 sin(2 theta)/2| / mgl crosses 1 at this speed for 45 degrees.
    u_max = np.sqrt(2 * float(mp.mgl) / abs(m1 - m3))
    batch = classify(REMUS, ObliqueMotion("o", 0, u_max * np.array([0.99, 1.01]), 45.0))
    assert batch.error_code[0] < 0 and batch.verdict[0] >= 0
    assert batch.verdict[1] == -1 and "Munk moment" in batch.error(1)
    assert batch.input_error(1)


def test_oblique_with_coincident_centres_only_along_an_axis() -> None:
    body = Vehicle(semiaxes=(1.0, 0.5, 0.3))
    batch = classify(body, ObliqueMotion("o", 0, 1.0, np.array([0.0, 30.0, 90.0])))
    assert batch.error_code[0] < 0 and batch.error_code[2] < 0
    assert batch.error_code[1] >= 0


def test_state_family_classifies_a_given_equilibrium_like_axial() -> None:
    (s,) = analyze(REMUS, [StateMotion("s", omega=(0, 0, 0), velocity=(1.0, 0, 0), gravity_direction=(0, 0, 1))])
    (a,) = analyze(REMUS, [AxialMotion("a", 0, 1.0)])
    assert s.verdict == a.verdict and s.growth_rate == pytest.approx(a.growth_rate, rel=1e-12)
    assert s.theorem is not None and s.theorem["id"] == "leonard1997-theorem2"
    json.dumps(s.to_dict(), allow_nan=False)


def test_state_family_names_the_failing_equation() -> None:
    (r,) = analyze(REMUS, [StateMotion("s", omega=(0, 0, 0), velocity=(1.0, 0, 0.1), gravity_direction=(0, 0, 1))])
    assert r.verdict is None
    assert "Pi_dot" in r.error and "refine: true" in r.error


def test_refine_finds_the_oblique_equilibrium_with_velocity_fixed() -> None:
    v = (1.0, 0.0, 0.1)
    (r,) = analyze(REMUS, [StateMotion("s", omega=(0, 0, 0), velocity=v, gravity_direction=(0, 0, 1),
                                       refine=True, fixed=("velocity",))])
    assert r.error is None and r.residual < 1e-13
    speed = float(np.hypot(v[0], v[2]))
    angle = float(np.degrees(np.arctan2(v[2], v[0])))
    ob = classify(REMUS, ObliqueMotion("o", 0, speed, angle))
    np.testing.assert_allclose(r.state["Gamma"], ob.state[0, 6:], atol=1e-10)
    assert r.verdict.value == ["unstable", "inconclusive", "spectrally_stable", "lyapunov_stable"][ob.verdict[0]]


def test_refine_respects_fixed_components() -> None:
    # Gamma tilted by 5.7 degrees: the glide beside the start has w = 0.077 m/s (refine
    # refuses a start that far from it, issue 27); the start gives w near it, and a spin
    # that is a perturbation of it.
    (r,) = analyze(TRI, [StateMotion("s", omega=(0.001, 0, 0.002), velocity=(0.3, 0.0, 0.07),
                                     gravity_direction=(0.1, 0, 0.995), refine=True,
                                     fixed=("velocity[0]",))])
    assert r.error is None and r.residual < 1e-13
    mp = mass_properties(TRI)
    _, v = dynamics.velocities(mp, np.concatenate([r.state["Pi"], r.state["P"], r.state["Gamma"]]))
    assert v[0] == pytest.approx(0.3, rel=1e-12)


CONFIG = """
semiaxes: [1.0, 0.5, 0.3]
cg_offset: 0.05
equilibria:
  - name: glide
    family: oblique
    plane: b1b3
    speed: 0.5
    angle_deg: 10
  - name: given
    family: state
    omega: [0, 0, 0]
    velocity: [0.5, 0, 0]
    gravity_direction: [0, 0, 1]
"""


def test_config_accepts_the_new_families() -> None:
    cfg = parse_config(CONFIG, "x.yaml")
    assert [m.family for m in cfg.motions] == ["oblique", "state"]
    results = analyze(cfg.vehicle, cfg.motions)
    assert all(r.verdict is not None for r in results)


@pytest.mark.parametrize("bad, path, line", [
    ("plane: b1b2", "equilibria[0].plane", 7),
    ("branch: sideways", "equilibria[0].branch", 7),
    ("spin: 1", "equilibria[0].spin", 7),
])
def test_oblique_config_errors(bad: str, path: str, line: int) -> None:
    text = CONFIG.replace("    angle_deg: 10", f"    angle_deg: 10\n    {bad}") if not bad.startswith("plane") \
        else CONFIG.replace("plane: b1b3", bad)
    with pytest.raises(ConfigError) as err:
        parse_config(text, "x.yaml")
    assert err.value.key_path == path


def test_state_config_requires_a_unit_gravity_direction() -> None:
    with pytest.raises(ConfigError) as err:
        parse_config(CONFIG.replace("gravity_direction: [0, 0, 1]", "gravity_direction: [0, 0, 2]"), "x.yaml")
    assert err.value.key_path == "equilibria[1].gravity_direction" and "unit vector" in err.value.message


@pytest.mark.slow
@pytest.mark.parametrize("branch, verdict", [(1, "lyapunov_stable"), (-1, "unstable")])
def test_oblique_glide_simulation_agrees_with_its_verdict(branch: int, verdict: str) -> None:
    """The nonlinear run from a perturbed glide: bounded on the upright branch, growing at
    the spectral rate on the inverted one; H and the Casimirs conserved."""
    from vehstab.simulation import simulate

    run = simulate(TRI, ObliqueMotion("glide", 1, 0.5, 20.0, branch), perturbation=1e-6, seed=0)
    assert run.verdict == verdict and run.consistent, run.consistency_note
    assert run.energy_drift <= 1e-9 and run.max_casimir_drift <= 1e-9
    if verdict == "unstable":
        assert run.fitted_growth_rate == pytest.approx(run.spectral_growth_rate, rel=0.1)
    else:
        assert run.max_amplification < 20.0
