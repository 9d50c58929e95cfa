"""``refine: true`` finds an equilibrium near the start, or says there is none (issue 20, item 3).

The field is quadratic in the velocities, so with l = 0 every equilibrium lies on a ray
through rest, and a Gauss-Newton step x -> x / 2 solves the linearised equations exactly.
With an absolute convergence test the refinement of (Omega, v) = (0, (1, 0.01, 0.002)) for
semiaxes (1, 0.3, 0.2) stopped at P / 2^18, a point whose relative residual is 5e-3: an
equilibrium of nothing, reported "unstable 4.5e-6 1/s".  Every check here recomputes the
equations of motion itself, with (Omega, v) from a dense solve of the generalized inertia.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from vehstab.config import parse_config
from vehstab.errors import ModelError
from vehstab.physics.equilibria import AxialMotion
from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.refine import refine_state, relative_residual
from vehstab.physics.vehicle import Vehicle
from vehstab.pipeline.analysis import analyze, classify

REPORTED = """
semiaxes: [1.0, 0.3, 0.2]
equilibria:
  - {name: free, family: state, omega: [0, 0, 0], velocity: [1.0, 0.01, 0.002], refine: true}
  - {name: omega-fixed, family: state, omega: [0, 0, 0], velocity: [1.0, 0.01, 0.002], refine: true, fixed: [omega]}
"""


def _equations(vehicle: Vehicle, pi: np.ndarray, p: np.ndarray, gamma: np.ndarray | None):
    """(Omega, v) by a dense solve, and the relative residual of Leonard's eq. (14): |mu_dot|
    over the size of its terms, |Pi| |Omega| + |P| |v| + |m g l| for Pi_dot, |P| |Omega| for
    P_dot and |Omega| for Gamma_dot, each in Froude units (m a^2 / tau^2, m a / tau^2, 1 / tau)."""
    mp = mass_properties(vehicle)
    omega_v = np.linalg.solve(mp.inertia_matrix, np.concatenate([pi, p]))
    omega, v = omega_v[:3], omega_v[3:]
    gamma = np.array([0.0, 0.0, 1.0]) if gamma is None else np.asarray(gamma)
    mgl, m, a = float(mp.mgl), float(mp.mass), float(mp.length_scale)
    tau = np.sqrt(a / float(mp.gravity))
    pi_dot = np.cross(pi, omega) + np.cross(p, v) - mgl * np.cross(gamma, [0.0, 0.0, 1.0])
    p_dot = np.cross(p, omega)
    g_dot = np.cross(gamma, omega) if mgl else np.zeros(3)
    norm = np.linalg.norm
    num = np.sqrt((norm(pi_dot) * tau**2 / (m * a * a)) ** 2 + (norm(p_dot) * tau**2 / (m * a)) ** 2
                  + (norm(g_dot) * tau) ** 2)
    den = ((norm(pi) * norm(omega) + norm(p) * norm(v) + abs(mgl)) * tau**2 / (m * a * a)
           + norm(p) * norm(omega) * tau**2 / (m * a) + (norm(omega) * tau if mgl else 0.0))
    return omega, v, num / den


@pytest.mark.parametrize("name", ["free", "omega-fixed"])
def test_the_reported_state_refines_to_the_cruise_beside_it(name: str) -> None:
    cfg = parse_config(REPORTED)
    (motion,) = [m for m in cfg.motions if m.name == name]
    (r,) = analyze(cfg.vehicle, [motion])
    assert r.error is None
    pi, p = np.array(r.state["Pi"]), np.array(r.state["P"])
    omega, v, worst = _equations(cfg.vehicle, pi, p, None)
    assert worst < 1e-12                                   # an equilibrium, relatively
    start = np.array([1.0, 0.01, 0.002])
    assert np.linalg.norm(v - start) < 0.02 * np.linalg.norm(start)   # near the start, not shrunk 2^18 times
    assert np.linalg.norm(omega) < 1e-12 and abs(v[1]) < 1e-12 and abs(v[2]) < 1e-12
    # The translation along b1: the axial family's verdict at that speed.
    axial = classify(cfg.vehicle, AxialMotion("a", 0, float(v[0])))
    assert r.verdict.value == ["unstable", "inconclusive", "spectrally_stable", "lyapunov_stable"][axial.verdict[0]]
    assert r.growth_rate == pytest.approx(float(axial.growth_rate[0]), rel=1e-9)


def test_no_equilibrium_near_the_start_is_refused() -> None:
    """With u held at 1 mm/s, a sway at 1.9 m/s has no equilibrium nearby (no tilt balances
    the yaw moment (m1 - m2) u v): the iteration can only shrink v towards rest, and the
    point says so instead of reporting the far state."""
    text = """
semiaxes: [1.0, 0.3, 0.2]
cg_offset: 0.02
equilibria:
  - {name: sway, family: state, omega: [0.006, 0.004, 0.003], velocity: [0.001, 1.912, 0.003],
     gravity_direction: [0, 0, 1], refine: true, fixed: ["velocity[0]"]}
"""
    cfg = parse_config(text)
    (r,) = analyze(cfg.vehicle, list(cfg.motions))
    assert r.verdict is None
    assert r.error.startswith("refinement found no relative equilibrium near the given state")


def test_relative_residual_does_not_vanish_towards_rest() -> None:
    """At l = 0 the field is homogeneous of degree 2: the relative residual is the same at
    every scale of a state, while the scaled (absolute) one shrinks like its square."""
    mp = mass_properties(Vehicle(semiaxes=(1.0, 0.3, 0.2)))
    mu = np.concatenate([mp.inertia_matrix @ np.array([0, 0, 0, 1.0, 0.01, 0.002]), [0, 0, 1.0]])
    weight = np.r_[np.ones(6), np.zeros(4)]
    scales = np.array([1.0, 2.0**-9, 2.0**-18])
    rel = relative_residual(mp, mu[None] * np.r_[np.repeat(scales[:, None], 6, 1).T, np.ones((3, 3))].T, weight)
    np.testing.assert_allclose(rel, rel[0], rtol=1e-9)
    assert rel[0] > 1e-3


@pytest.mark.slow
def test_refined_states_are_equilibria_near_their_starts() -> None:
    """120 starts near axial motions (l = 0 and 0.02, with and without fixed components):
    every state refine accepts is an equilibrium to 1e-12 by the dense recomputation, and
    no component of (Omega, v) moved by more than a fifth of its own scale (the size of its
    vector, Omega or v, in Froude units, or a tenth of the whole start's); the others are
    refused with a ModelError that names the component.  Most are accepted; at l = 0 the
    refused ones are the cone's far members (a spin ten times the start's, at a third of
    its speed), which one norm over all six components used to accept."""
    rng = np.random.default_rng(3)
    accepted = refused = 0
    for cg in (0.0, 0.02):
        vehicle = Vehicle(semiaxes=(1.0, 0.3, 0.2), cg_offset=cg)
        mp = mass_properties(vehicle)
        for fixed in ((), ("omega",), ("gravity_direction",)):
            n = 20
            v = np.zeros((n, 3))
            v[np.arange(n), rng.integers(0, 3, n)] = rng.uniform(0.3, 2.0, n)
            v += rng.normal(size=(n, 3)) * 10 ** rng.uniform(-4, -1.5, (n, 1))
            omega = np.zeros((n, 3)) if "omega" in fixed else rng.normal(size=(n, 3)) * 0.01
            gamma = np.tile([0.0, 0.0, 1.0], (n, 1))
            if "gravity_direction" not in fixed:
                gamma = gamma + rng.normal(size=(n, 3)) * 0.01
                gamma /= np.linalg.norm(gamma, axis=-1, keepdims=True)
            given = np.concatenate([omega, v, gamma], axis=-1)
            for k in range(n):
                try:
                    with np.errstate(all="ignore"):
                        out = refine_state(mp, given[k], fixed, True)
                except ModelError as exc:
                    assert "refinement found no relative equilibrium near the given state" in str(exc)
                    assert re.search(r"moves (omega|velocity)\[[0-2]\] from ", str(exc)), str(exc)
                    refused += 1
                    continue
                if np.isnan(out).any():
                    continue
                accepted += 1
                w, u, worst = _equations(vehicle, out[0:3], out[3:6], out[6:9] if cg else None)
                assert worst < 1e-12, (cg, fixed, given[k])
                tau = np.sqrt(1.0 / 9.81)
                start, end = np.r_[omega[k], v[k]] * tau, np.r_[w, u] * tau
                own = np.repeat([np.linalg.norm(start[:3]), np.linalg.norm(start[3:])], 3)
                scale = np.maximum(own, 0.1 * np.linalg.norm(start))
                assert np.all(np.abs(end - start) <= 0.2 * scale), (cg, fixed, given[k], end / tau)
    assert accepted >= 65 and refused >= 20, (accepted, refused)


def test_a_refinement_that_lands_far_is_refused(tmp_path) -> None:
    """Issue 27: a spin of -7.59 rad/s at 0.604 m/s (the exact axial equilibrium 2.6e-4
    away is unstable) refined to u = 3.42 m/s and was called lyapunov_stable, because one
    norm over (Omega, v) let the spin hide a 5.7-fold change of surge.  Now exit 2, naming
    the component; the exact equilibrium beside it is analysed (unstable)."""
    from tests.test_reliability import assert_refused, invoke

    path = tmp_path / "far.yaml"
    path.write_text(FAR, encoding="utf-8")
    message = assert_refused(invoke("analyze", str(path)))
    assert "moves velocity[0] from 0.604393 to 3.4" in message, message
    assert "refinement found no relative equilibrium near the given state" in message
    cfg = parse_config(FAR.replace("refine: true", "refine: false"))
    exact = classify(cfg.vehicle, AxialMotion("a", 0, 0.6043934613211155, -7.594261928985389))
    assert exact.verdict[0] == 0                         # unstable


FAR = """
fluid_density: 1000
semiaxes: [0.12198655999546779, 1.2389992618997194, 0.15854803396033518]
inertia: [37.71860965361195, 1.0755944981961507, 38.41971277204688]
equilibria:
  - name: given
    family: state
    omega: [-7.594261928985389, -0.0019605255344113037, 0.0015539199231597847]
    velocity: [0.6043934613211155, 0.00016097885273893317, -0.00024462564984280673]
    refine: true
"""
