"""The dissipative verdict next to the edge of positive kinetic energy.

Just inside l* = sqrt(min(I1 m2, I2 m1)) / m (uniform inertia) the inverse inertia
diverges: ||Z^T L Z||_F ~ 33 / eps 1/s for the finned REMUS at l = l* (1 - eps), and with
it one overdamped roll eigenvalue (-0.18 / eps to -0.26 / eps 1/s), while the slow modes (the yaw
divergence, 0.042 1/s, and the decays of -0.1 to -2 1/s) do not notice the edge and stay
simple and well conditioned (kappa 1-2.3).  growth_tol = growth_rtol * ||Z^T L Z||_F
swallowed them: the finned REMUS came out inconclusive for eps < 7.9e-5 (l* - l < 6.6e-6 m)
instead of unstable, and with rudder and elevator of 0.02 m^2 for eps < 3.2e-5 instead of
asymptotically stable.  A real part beyond CONDITIONED_RTOL * kappa * ||Z^T L Z||_F is now
certain in sign (``spectrum.conditioned_tols``); the slivers shrink to eps < 1.1e-7 and
eps < 3.3e-8, where the bound itself reaches the slowest real part.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from vehstab.pipeline.analysis import classify
from vehstab.config import load_config
from vehstab.physics.equilibria import AxialMotion
from vehstab.physics.mass_properties import mass_properties
from vehstab.stability.dissipative import fast as dissipative_fast
from vehstab.stability.dissipative.layer import TABLE as DISSIPATIVE
from vehstab.stability.dissipative.layer import decide as decide_forced
from vehstab.stability.verdicts import Verdict
from vehstab.stability.ideal.fast import BAND
from vehstab.stability.spectrum import CONDITIONED_RTOL

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "remus100_finned.yaml"
UNSTABLE = DISSIPATIVE.code(Verdict.UNSTABLE)
INCONCLUSIVE = DISSIPATIVE.code(Verdict.INCONCLUSIVE)
STABLE = DISSIPATIVE.code(Verdict.ASYMPTOTICALLY_STABLE)
SPEED = 1.0                                                    # cruise-1.0

# Independent references, max Re lambda (1/s) of the forced linearisation at l = l* (1 - eps):
# the forced 9-D field (Leonard's equations, X_u|u| drag, the fins' lift, the constant holding
# thrust) rebuilt in mpmath at 50 digits from the same I_i, m_i, m, g, rho and fin data
# (``_reference_spectrum`` below), its dense 9 x 9 Jacobian by central differences (step
# 1e-22; the field is polynomial there), eigenvalues by mpmath.eig, the structural zero of
# |Gamma|^2 dropped.  Keyed by rudder = elevator area (m^2): 0.0133 is the config's.
EDGE_GROWTH = {
    0.0133: {1e-3: 0.04195736609731, 1e-5: 0.04195735818377, 1e-6: 0.04195735811183, 3e-7: 0.04195735810624},
    0.02: {1e-3: -0.1016776136513, 1e-5: -0.1016776222968, 1e-6: -0.1016776223754, 1e-7: -0.1016776223832},
}
VERDICT = {0.0133: UNSTABLE, 0.02: STABLE}


def _vehicle(area: float):
    vehicle = load_config(str(CONFIG)).vehicle
    hydro = vehicle.hydrodynamics
    fins = tuple(dataclasses.replace(f, area=area) for f in hydro.fins)
    return dataclasses.replace(vehicle, hydrodynamics=dataclasses.replace(hydro, fins=fins))


def _edge(vehicle) -> float:
    mp = mass_properties(vehicle)
    (i1, i2, _), (m1, m2, _) = mp.inertia_diag, mp.mass_diag
    return float(np.sqrt(min(i1 * m2, i2 * m1)) / mp.mass)


def _both_paths(vehicle, cg: np.ndarray):
    motion = AxialMotion("cruise", 0, SPEED)
    full = classify(dataclasses.replace(vehicle, cg_offset=cg), motion, fast=False).dissipative
    quick = classify(dataclasses.replace(vehicle, cg_offset=cg), motion, fast=True).dissipative
    np.testing.assert_array_equal(quick.verdict, full.verdict)
    np.testing.assert_array_equal(quick.growth_tol, full.growth_tol)
    assert np.all(np.abs(quick.growth_rate - full.growth_rate) <= full.growth_tol)
    # The reported tolerance is the one the verdict was decided with.
    np.testing.assert_array_equal(decide_forced(full.growth_rate, full.growth_tol), full.verdict)
    return full


@pytest.mark.parametrize("area", sorted(EDGE_GROWTH), ids=["unstable", "stable"])
def test_slow_modes_next_to_the_kinetic_energy_edge_still_decide(area: float) -> None:
    """Down to eps = 1e-7 (3e-7 unstable) the verdict is the reference spectrum's, on both
    paths, with the reference growth rate; the tolerance is far below growth_rtol ||L||."""
    vehicle = _vehicle(area)
    edge = _edge(vehicle)
    eps = np.array(sorted(EDGE_GROWTH[area], reverse=True))
    fine = edge * (1 - np.logspace(-4, np.log10(eps[-1]), 60))
    cg = np.concatenate([edge * (1 - eps), fine])
    full = _both_paths(vehicle, cg)
    assert np.all(full.verdict == VERDICT[area]), cg[full.verdict != VERDICT[area]]
    np.testing.assert_allclose(full.growth_rate[:eps.size], [EDGE_GROWTH[area][e] for e in eps], rtol=1e-8)
    # growth_rtol * ||Z^T L Z||_F is ~3.3e-6 / eps 1/s: above |growth| for eps < ~1e-4.
    assert np.all(full.growth_tol[:eps.size] < np.abs(full.growth_rate[:eps.size]))


@pytest.mark.parametrize("area", sorted(EDGE_GROWTH), ids=["unstable", "stable"])
def test_fast_path_leaves_the_conditioned_rule_to_the_general_path(area: float, monkeypatch) -> None:
    """The fast path decides no point whose growth rate is within BAND of growth_tol or
    below growth_tol / BAND yet not surely within CONDITIONED_RTOL ||L|| / BAND of 0: there
    only LAPACK's eigenvalues feed the conditioned rule (before, it decided eps ~ 3e-6 to
    3e-7 as inconclusive from its own roots)."""
    seen = []
    original = dissipative_fast.split_spectrum

    def recording(restricted, kernel, scale, growth_tol):
        res = original(restricted, kernel, scale, growth_tol)
        seen.append((res, scale, growth_tol))
        return res

    monkeypatch.setattr(dissipative_fast, "split_spectrum", recording)
    vehicle = _vehicle(area)
    edge = _edge(vehicle)
    classify(dataclasses.replace(vehicle, cg_offset=edge * (1 - np.logspace(-3, -11, 33))),
             AxialMotion("cruise", 0, SPEED), fast=True)
    ((res, scale, growth_tol),) = seen
    growth = np.abs(res.growth_rate)
    open_question = (growth < BAND * growth_tol) & (growth > CONDITIONED_RTOL * scale / BAND)
    assert np.any(res.decided) and np.all(res.split)
    assert not np.any(res.decided & open_question)


@pytest.mark.parametrize("area", sorted(EDGE_GROWTH), ids=["unstable", "stable"])
def test_closer_to_the_edge_it_is_inconclusive_never_wrong(area: float) -> None:
    """Where the bound CONDITIONED_RTOL kappa ||L|| reaches the slowest real part (eps below
    ~1e-7), and where double precision itself loses the slow modes (eps ~1e-11), the
    verdict is inconclusive, never the opposite one."""
    vehicle = _vehicle(area)
    edge = _edge(vehicle)
    eps = np.logspace(-7, -11.5, 46)
    full = _both_paths(vehicle, edge * (1 - eps))
    assert np.all(np.isin(full.verdict, [VERDICT[area], INCONCLUSIVE]))
    assert full.verdict[-1] == INCONCLUSIVE


def _reference_spectrum(mp_math, vehicle, l: float) -> list:
    """The forced spectrum at cg_offset l (uniform inertia, cruise along b1 at SPEED), in
    mpmath at its working precision; the structural zero dropped, the largest real part first."""
    M = mp_math
    mp = mass_properties(vehicle)
    inertia = [M.mpf(float(x)) for x in mp.inertia_diag]
    masses = [M.mpf(float(x)) for x in mp.mass_diag]
    m, g, rho, l = M.mpf(float(mp.mass)), M.mpf(float(vehicle.gravity)), M.mpf(float(vehicle.fluid_density)), M.mpf(l)
    hydro = vehicle.hydrodynamics                      # None: the ideal fluid (tests/test_boundary.py)
    drag = sum((M.mpf(float(d.value)) for d in (hydro.derivatives if hydro else ()) if d.name == "X_u|u|"), M.mpf(0))
    fins = [(f.plane, M.mpf(float(f.area)) * M.mpf(float(f.lift_slope)) * rho / 2, M.mpf(float(f.x)))
            for f in (hydro.fins if hydro else ())]
    big = M.zeros(6, 6)                                # [[J, m l hat(e3)], [., M]] in (Omega, v) order
    for i in range(3):
        big[i, i], big[3 + i, 3 + i] = inertia[i], masses[i]
    big[0, 4] = big[4, 0] = -m * l
    big[1, 3] = big[3, 1] = m * l
    inverse = M.inverse(big)

    def force(nu):                                     # (X, Y, Z, K, M, N) of nu = (u, v, w, p, q, r)
        u, v, w, p, q, r = nu
        out = [drag * u * abs(u), 0, 0, 0, 0, 0]
        for plane, k, x in fins:
            if plane == "vertical":
                y = -k * abs(u) * (v + x * r)
                out[1] += y
                out[5] += x * y
            else:
                z = -k * abs(u) * (w - x * q)
                out[2] += z
                out[4] -= x * z
        return out

    def cross(a, b):
        return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]

    thrust = [-f for f in force([M.mpf(SPEED), 0, 0, 0, 0, 0])]

    def field(mu):
        w = inverse * M.matrix(mu[:6])
        omega, v = [w[i] for i in range(3)], [w[3 + i] for i in range(3)]
        pi, p, gamma = mu[0:3], mu[3:6], mu[6:9]
        f = [a + b + t for a, b, t in zip(cross(pi, omega), cross(p, v), [-m * g * l * gamma[1], m * g * l * gamma[0], 0])]
        total = [a + b for a, b in zip(force(v + omega), thrust)]
        return ([f[i] + total[3 + i] for i in range(3)] + [a + b for a, b in zip(cross(p, omega), total[0:3])]
                + cross(gamma, omega))

    impulse = big * M.matrix([0, 0, 0, SPEED, 0, 0])
    mu_e = [impulse[i] for i in range(6)] + [M.mpf(0), M.mpf(0), M.mpf(1)]
    assert max(abs(x) for x in field(mu_e)) < M.mpf(10) ** (5 - M.mp.dps)
    h = M.mpf(10) ** -22
    jac = M.zeros(9, 9)
    for j in range(9):
        up, down = list(mu_e), list(mu_e)
        up[j] += h
        down[j] -= h
        fu, fd = field(up), field(down)
        for i in range(9):
            jac[i, j] = (fu[i] - fd[i]) / (2 * h)
    eig = sorted(M.eig(jac, left=False, right=False), key=abs)[1:]
    return sorted(eig, key=lambda z: -M.re(z))


@pytest.mark.parametrize("area", sorted(EDGE_GROWTH), ids=["unstable", "stable"])
@pytest.mark.slow
def test_reference_values_against_mpmath(area: float) -> None:
    """EDGE_GROWTH recomputed in mpmath at 50 digits, and the package's whole spectrum
    against it at the reference points."""
    mpmath = pytest.importorskip("mpmath")
    vehicle = _vehicle(area)
    edge = _edge(vehicle)
    eps = np.array(sorted(EDGE_GROWTH[area], reverse=True))
    full = _both_paths(vehicle, edge * (1 - eps))
    with mpmath.workdps(50):
        for k, e in enumerate(eps):
            ref = np.array([complex(z) for z in _reference_spectrum(mpmath, vehicle, float(edge * (1 - e)))])
            assert ref[0].real == pytest.approx(EDGE_GROWTH[area][e], rel=1e-10)
            got = full.spectrum.at(k)
            # Each eigenvalue within 1e-6 of the tolerance the verdict used (measured: <= 6.3e-8;
            # the double assembly of the nearly singular inverse inertia costs ~1e-9 of the slow
            # modes at eps = 1e-7), or within 1e-9 of itself (the diverging roll, <= 2.1e-10).
            for z in ref:
                assert np.min(np.abs(got - z)) <= max(1e-6 * full.growth_tol[k], 1e-9 * abs(z))
