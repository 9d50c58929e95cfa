"""Forces beyond the ideal fluid and the dissipative verdict (physics.md, "Beyond the ideal fluid").

Closed forms (Routh-Hurwitz for an l = 0 cruise), finite differences of the forced
Jacobian, limits (no forces; small damping at rest), the follower-force (Ziegler)
destabilisation checked by direct simulation, and Froude scaling.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, linear_sum_assignment

from vehstab.pipeline.analysis import analyze, classify
from vehstab.physics import dynamics
from vehstab.physics.equilibria import AxialMotion
from vehstab.physics.forces import Derivative, Fin, Hydrodynamics, hydro_force, hydro_force_jacobian, term_exponents, term_unit
from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.vehicle import Vehicle
from vehstab.stability.dissipative.layer import TABLE as DISSIPATIVE
from vehstab.stability.dissipative.layer import mode_name
from vehstab.stability.verdicts import Verdict
from vehstab.physics.scaling import state_scales

STABLE = DISSIPATIVE.code(Verdict.ASYMPTOTICALLY_STABLE)
UNSTABLE = DISSIPATIVE.code(Verdict.UNSTABLE)
INCONCLUSIVE = DISSIPATIVE.code(Verdict.INCONCLUSIVE)
LYAPUNOV = 3
REMUS_AXES = [0.8, 0.095, 0.095]
# Damping of every degree of freedom, strong enough for heave-pitch at the speeds used.
DAMPED = {"X_u|u|": -1.62, "K_p": -0.3, "Z_w": -100.0, "M_q": -30.0}
TERMS = ("X_u", "X_u|u|", "Y_v", "Y_r", "Y_uv", "Y_v|v|", "Z_w", "Z_q", "Z_uw", "K_p", "K_p|p|", "M_q", "M_w",
         "M_uq", "N_r", "N_v", "N_ur", "N_uv", "X_vv", "Y_ur", "N_r|r|")


def model(terms: dict[str, float], fins: tuple[Fin, ...] = ()) -> Hydrodynamics:
    return Hydrodynamics(derivatives=tuple(Derivative(k, v) for k, v in terms.items()), fins=fins)


def masses(vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """(m1, m2, m3), (I1, I2, I3) from the inverse blocks, after checking they are diagonal
    (the closed form needs that structure; l = 0 so B = 0)."""
    mp = mass_properties(vehicle)
    for block in (mp.inv_a, mp.inv_c):
        assert np.allclose(block, np.diag(np.diagonal(block)), rtol=0, atol=1e-15 * np.abs(block).max())
    return 1.0 / np.diagonal(mp.inv_c), 1.0 / np.diagonal(mp.inv_a)


def match(x: np.ndarray, y: np.ndarray) -> float:
    cost = np.abs(x[:, None] - y[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


# --- the closed form at l = 0 ---------------------------------------------------------------

def test_sway_yaw_flip_where_yv_nr_equals_munk_term() -> None:
    """Y_v N_r = m1 (m2 - m1) U^2 is where the verdict flips (no fins, Y_r = N_v = 0): the
    closed form flips at a relative offset of 1e-6, and the spectrum's growth rate
    crosses zero at the same Y_v to 1e-6."""
    u, n_r = 1.2, -4.0
    (m1, m2, _), _ = masses(Vehicle(semiaxes=REMUS_AXES, fluid_density=1026))
    y_star = m1 * (m2 - m1) * u**2 / n_r
    eps = np.array([-1e-3, -1e-6, 1e-6, 1e-3])

    def batch(y_v):
        hyd = model({**DAMPED, "Y_v": y_v, "N_r": n_r})
        return classify(Vehicle(semiaxes=REMUS_AXES, fluid_density=1026, hydrodynamics=hyd), AxialMotion("c", 0, u))

    d = batch(y_star * (1 + eps)).dissipative
    assert np.all(d.closed_form.index == 0)
    # |Y_v| smaller than critical: unstable; larger: asymptotically stable.
    np.testing.assert_array_equal(d.closed_form.verdict, [UNSTABLE, UNSTABLE, STABLE, STABLE])
    np.testing.assert_array_equal(d.verdict[[0, 3]], [UNSTABLE, STABLE])
    assert d.growth_rate[1] > 0 > d.growth_rate[2]
    root = brentq(lambda y: float(batch(y).dissipative.growth_rate[0]), y_star * (1 - 1e-3), y_star * (1 + 1e-3),
                  xtol=1e-12 * abs(y_star), rtol=1e-14)
    assert abs(root / y_star - 1.0) < 1e-6


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_routh_hurwitz_with_fins_and_couplings_is_the_spectrum(seed: int) -> None:
    """With fins and Y_r, N_v, Z_q, M_w, the closed-form 2x2 systems have exactly the
    eigenvalues of the spectrum (with surge X_u' / m1 and roll K_p' / I1)."""
    rng = np.random.default_rng(seed)
    axes = np.exp(rng.uniform(-2.0, 1.0)) * np.array([1.0, *np.exp(rng.uniform(-2.0, 0.0, 2))])
    u = rng.uniform(0.2, 3.0) * rng.choice([-1.0, 1.0])
    terms = {k: -np.exp(rng.uniform(-3, 3)) for k in ("X_u|u|", "K_p", "Y_v", "N_r", "Z_w", "M_q")}
    terms |= {k: rng.normal() * 3.0 for k in ("Y_r", "N_v", "Z_q", "M_w")}
    fins = (Fin("rudder", "vertical", rng.uniform(0, 0.3) * axes[0] ** 2, -rng.uniform(0.3, 1.0) * axes[0], 3.0),
            Fin("elevator", "horizontal", rng.uniform(0, 0.3) * axes[0] ** 2, -rng.uniform(0.3, 1.0) * axes[0], 3.0))
    vehicle = Vehicle(semiaxes=axes, hydrodynamics=model(terms, fins))
    batch = classify(vehicle, AxialMotion("c", 0, u))
    d = batch.dissipative
    assert d.closed_form.index[0] == 0
    (m1, m2, m3), (i1, i2, i3) = masses(vehicle)
    jf = hydro_force_jacobian(vehicle.hydrodynamics, vehicle.fluid_density, np.array([u, 0, 0, 0, 0, 0.0]))
    sway_yaw = np.array([[jf[1, 1] / m2, (jf[1, 5] - m1 * u) / m2], [((m1 - m2) * u + jf[5, 1]) / i3, jf[5, 5] / i3]])
    heave_pitch = np.array([[jf[2, 2] / m3, (jf[2, 4] + m1 * u) / m3],
                            [((m3 - m1) * u + jf[4, 2]) / i2, jf[4, 4] / i2]])
    closed = np.concatenate([[jf[0, 0] / m1, jf[3, 3] / i1], np.linalg.eigvals(sway_yaw),
                             np.linalg.eigvals(heave_pitch)])
    spectrum = d.spectrum.at(0)
    assert match(spectrum, closed) <= 1e-9 * np.abs(closed).max()
    stable = np.all(closed.real < 0)
    assert d.closed_form.verdict[0] == (STABLE if stable else UNSTABLE) == d.verdict[0]


def test_closed_form_does_not_apply_off_its_hypotheses() -> None:
    hyd = model({**DAMPED, "Y_v": -30.0, "N_r": -5.0})
    coupled = model({**DAMPED, "Y_v": -30.0, "N_r": -5.0, "Y_w": 1.0})      # couples heave into sway
    cases = [(Vehicle(semiaxes=REMUS_AXES, cg_offset=0.01, hydrodynamics=hyd), AxialMotion("c", 0, 1.0)),   # l != 0
             (Vehicle(semiaxes=REMUS_AXES, hydrodynamics=hyd), AxialMotion("c", 1, 1.0)),                    # along b2
             (Vehicle(semiaxes=REMUS_AXES, hydrodynamics=hyd), AxialMotion("c", 0, 1.0, 0.5)),               # spin
             (Vehicle(semiaxes=REMUS_AXES, hydrodynamics=coupled), AxialMotion("c", 0, 1.0))]
    for vehicle, motion in cases:
        assert classify(vehicle, motion).dissipative.closed_form.index[0] == -1


# --- the forced Jacobian --------------------------------------------------------------------

@st.composite
def forced_systems(draw):
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    a = np.exp(rng.uniform(-1.5, 1.0)) * np.exp(rng.uniform(-1.0, 1.0, 3))
    l = 0.0 if draw(st.booleans()) else rng.uniform(-0.2, 0.2) * a.min()
    names = rng.choice(TERMS, size=rng.integers(1, 8), replace=False)
    terms = {str(k): rng.normal() * 10.0 for k in names}
    fins = tuple(Fin(f"f{j}", plane, rng.uniform(0, 0.2) * a.max() ** 2, rng.uniform(-1, 1) * a.max(), 3.0)
                 for j, plane in enumerate(rng.choice(["vertical", "horizontal"], size=rng.integers(0, 3))))
    vehicle = Vehicle(semiaxes=a, cg_offset=l, hydrodynamics=model(terms, fins))
    return vehicle, rng


@settings(max_examples=40, deadline=None)
@given(system=forced_systems())
def test_forced_jacobian_is_central_differences(system) -> None:
    vehicle, rng = system
    mp = mass_properties(vehicle)
    n = 6 if vehicle.cg_offset == 0 else 9
    d, _ = state_scales(mp, n)
    mu = rng.normal(size=n) * d
    forcing = dynamics.Forcing(vehicle.hydrodynamics, vehicle.fluid_density, rng.normal(size=6))
    jac = dynamics.jacobian(mp, mu, forcing)
    h = 1e-6
    def f(x):
        return dynamics.vector_field(mp, x, forcing)

    fd = np.stack([(f(mu + h * d * e) - f(mu - h * d * e)) / (2 * h * d[j]) for j, e in enumerate(np.eye(n))], axis=-1)
    scaled, scaled_fd = jac * d[None, :] / d[:, None], fd * d[None, :] / d[:, None]
    np.testing.assert_allclose(scaled, scaled_fd, rtol=0, atol=1e-6 * max(np.abs(scaled).max(), 1.0))


@settings(max_examples=40, deadline=None)
@given(system=forced_systems())
def test_restricted_forced_linearisation_is_the_dense_product(system) -> None:
    """The dissipative layer's Z^T L Z, assembled from the Jacobian's blocks and scaled
    after the restriction, is D^-1 Z^T L Z D of the dense forced Jacobian (Z = diag(I6, Q))."""
    from vehstab.stability.dissipative.layer import restricted_forced_linearisation
    from vehstab.physics.scaling import balanced_scales

    vehicle, rng = system
    mp = mass_properties(vehicle)
    n = 6 if vehicle.cg_offset == 0 else 9
    d, _ = state_scales(mp, n)
    mu = (rng.normal(size=n) * d)[None]
    hyd, rho = vehicle.hydrodynamics, vehicle.fluid_density
    d_f = hydro_force_jacobian(hyd, rho, dynamics.sname_velocities(mp, mu))
    got, scales, q = restricted_forced_linearisation(mp.broadcast_to((1,)), mu, d_f)
    dense = dynamics.jacobian(mp, mu[0], dynamics.Forcing(hyd, rho))
    bal, _ = balanced_scales(mp, n)
    np.testing.assert_array_equal(scales[0], bal)
    dense = dense * bal[None, :] / bal[:, None]
    z = np.eye(n) if n == 6 else np.block([[np.eye(6), np.zeros((6, 2))], [np.zeros((3, 6)), q[0]]])
    want = z.T @ dense @ z
    np.testing.assert_allclose(got[0], want, rtol=0, atol=1e-13 * np.abs(want).max())
    if n == 9:                                  # Q is an orthonormal basis of Gamma's normal plane
        np.testing.assert_allclose(q[0].T @ q[0], np.eye(2), atol=1e-15)
        np.testing.assert_allclose(mu[0, 6:9] @ q[0], 0.0, atol=1e-15 * np.linalg.norm(mu[0, 6:9]))


@settings(max_examples=25, deadline=None)
@given(system=forced_systems())
def test_force_jacobian_is_central_differences_of_the_force(system) -> None:
    vehicle, rng = system
    nu = rng.normal(size=6) * np.repeat([1.0, 1.0 / np.max(vehicle.semiaxes)], 3)
    hyd, rho = vehicle.hydrodynamics, vehicle.fluid_density
    h = 1e-6 * np.abs(nu).max()
    fd = np.stack([(hydro_force(hyd, rho, nu + h * e) - hydro_force(hyd, rho, nu - h * e)) / (2 * h)
                   for e in np.eye(6)], axis=-1)
    jac = hydro_force_jacobian(hyd, rho, nu)
    np.testing.assert_allclose(jac, fd, rtol=0, atol=1e-7 * max(np.abs(jac).max(), 1e-12))


def test_batched_hydrodynamics_match_pointwise() -> None:
    """Arrays of coefficients and fin areas, broadcast against the speeds, give the same
    dissipative layer as one point at a time (the sweep's chunks are array operations)."""
    areas = np.array([0.0, 0.01, 0.05])[:, None]
    speeds = np.array([0.5, 1.0, 1.5])
    fins = (Fin("r", "vertical", areas, -0.68, 3.12), Fin("e", "horizontal", 0.01, -0.68, 3.12))
    terms = {**DAMPED, "Y_v": np.array([-20.0, -40.0, -60.0])[:, None], "N_r": -5.0}
    for l in (0.0, 0.02):
        batch = classify(Vehicle(semiaxes=REMUS_AXES, cg_offset=l, hydrodynamics=model(terms, fins)),
                         AxialMotion("c", 0, speeds)).dissipative
        for i in range(3):
            for j in range(3):
                fin_i = (Fin("r", "vertical", float(areas[i, 0]), -0.68, 3.12), fins[1])
                one = classify(Vehicle(semiaxes=REMUS_AXES, cg_offset=l,
                                       hydrodynamics=model({**terms, "Y_v": float(terms["Y_v"][i, 0])}, fin_i)),
                               AxialMotion("c", 0, speeds[j])).dissipative
                k = 3 * i + j
                assert batch.verdict[k] == one.verdict[0]
                assert batch.growth_rate[k] == pytest.approx(float(one.growth_rate[0]), rel=1e-12, abs=1e-15)
                np.testing.assert_allclose(batch.thrust[k], one.thrust[0], rtol=1e-14, atol=0)


# --- limits ---------------------------------------------------------------------------------

@pytest.mark.parametrize("l, axis, speed, spin", [(0.02, 0, 0.0, 0.0), (0.02, 0, 1.0, 0.0), (0.0, 0, 1.0, 0.0),
                                                  (0.0, 2, 0.5, 0.3), (0.01, 2, 0.4, 0.2)])
def test_zero_forces_give_the_ideal_spectrum(l: float, axis: int, speed: float, spin: float) -> None:
    """Every coefficient and fin area 0: the forced spectrum (plus its one structural zero
    in 9-D) is the ideal one (plus its structural zeros), and the thrust is 0."""
    zero = model({k: 0.0 for k in TERMS},
                 (Fin("r", "vertical", 0.0, -0.5, 3.0), Fin("e", "horizontal", 0.0, -0.5, 3.0)))
    batch = classify(Vehicle(semiaxes=REMUS_AXES, cg_offset=l, hydrodynamics=zero), AxialMotion("m", axis, speed, spin))
    d = batch.dissipative
    ideal = np.concatenate([batch.ideal.spectrum.at(0), np.zeros(batch.ideal.spectrum.structural_zeros[0])])
    forced = np.concatenate([d.spectrum.at(0), np.zeros(d.spectrum.structural_zeros[0])])
    assert forced.size == ideal.size
    assert match(forced, ideal) <= 1e-6 * max(np.abs(ideal).max(), 1e-300)
    np.testing.assert_array_equal(d.thrust[0], np.zeros(6))
    assert d.verdict[0] == (UNSTABLE if batch.verdict[0] == 0 else INCONCLUSIVE)


LINEAR_DAMPING = {"X_u": -1.0, "Y_v": -1.0, "Z_w": -1.0, "K_p": -0.01, "M_q": -0.01, "N_r": -0.01}


def test_small_damping_at_rest_is_asymptotically_stable() -> None:
    """At rest, bottom-heavy (Lyapunov-certified), small linear damping of all six degrees
    of freedom: every mode decays, at rates that vanish with the damping."""
    rates = []
    for scale in (1.0, 0.1):
        hyd = model({k: scale * v for k, v in LINEAR_DAMPING.items()})
        batch = classify(Vehicle(semiaxes=REMUS_AXES, cg_offset=0.02, hydrodynamics=hyd), AxialMotion("rest", 0))
        assert batch.verdict[0] == LYAPUNOV
        assert batch.dissipative.verdict[0] == STABLE
        np.testing.assert_array_equal(batch.dissipative.thrust[0], np.zeros(6))
        rates.append(float(batch.dissipative.growth_rate[0]))
    # First order in the damping: the slowest decay rate scales with it.
    assert rates[1] / rates[0] == pytest.approx(0.1, rel=0.02)


@pytest.mark.parametrize("missing, mode", [("N_r", "yaw"), ("X_u", "surge"), ("K_p", None)])
def test_undamped_mode_is_named(missing: str, mode: str | None) -> None:
    """Without N_r nothing damps the yaw rate about gravity; without X_u the surge.  Roll
    is damped through the coupling with sway by gravity's restoring moment (l != 0), so
    dropping K_p alone leaves the motion asymptotically stable."""
    hyd = model({k: v for k, v in LINEAR_DAMPING.items() if k != missing})
    batch = classify(Vehicle(semiaxes=REMUS_AXES, cg_offset=0.02, hydrodynamics=hyd), AxialMotion("rest", 0))
    d = batch.dissipative
    if mode is None:
        assert d.verdict[0] == STABLE
        return
    assert d.verdict[0] == INCONCLUSIVE and mode_name(d.mode_shares[0]) == mode
    result = analyze(Vehicle(semiaxes=REMUS_AXES, cg_offset=0.02, hydrodynamics=hyd), [AxialMotion("rest", 0)])[0]
    assert f"nothing damps the {mode} mode" in result.to_dict()["dissipative"]["notes"][0]


def test_roll_undamped_at_l0_is_named() -> None:
    """physics.md's example: roll with no K_p and l = 0 (6-D system) has no damping."""
    hyd = model({k: v for k, v in {**DAMPED, "Y_v": -100.0, "N_r": -15.0}.items() if k != "K_p"})
    d = classify(Vehicle(semiaxes=REMUS_AXES, hydrodynamics=hyd), AxialMotion("c", 0, 1.0)).dissipative
    assert d.verdict[0] == INCONCLUSIVE and mode_name(d.mode_shares[0]) == "roll"
    assert d.closed_form.index[0] == 0 and d.closed_form.verdict[0] == INCONCLUSIVE


# --- damping plus thrust destabilises a certified motion --------------------------------------

ZIEGLER = Vehicle(semiaxes=[0.18, 0.18, 0.32], cg_offset=0.019,
                  hydrodynamics=model({"Y_v": -7.8, "Z_w": -1.2, "N_r": -1.0}))


@pytest.mark.slow
def test_damping_and_thrust_destabilise_a_certified_rise_checked_by_simulation() -> None:
    """Rising along b3, bottom-heavy: the ideal fluid certifies it (Theorem 3, eq. (46)).
    Sway, heave and yaw damping plus the body-fixed thrust that holds the rise make it
    unstable; integrating dynamics.vector_field with that forcing shows the growth at the
    predicted rate.

    The thrust is not the cause: constant in the body frame, it has no derivative, so the
    forced Jacobian is the same without it, and sway damping alone (which needs no thrust,
    Y_v v = 0 on the rise) gives the same growth.  The forces break the Casimirs P.Gamma
    and |P|^2 that the certificate rests on (dissipation-induced instability)."""
    motion = AxialMotion("rise", 2, 0.6)
    batch = classify(ZIEGLER, motion)
    d = batch.dissipative
    assert batch.verdict[0] == LYAPUNOV and batch.ideal.closed_form.form(0).id == "leonard1997-theorem3"
    assert d.verdict[0] == UNSTABLE
    growth = float(d.growth_rate[0])
    mp, mu_e = mass_properties(ZIEGLER), batch.state[0]
    hyd = ZIEGLER.hydrodynamics
    nu_e = dynamics.sname_velocities(mp, mu_e)
    np.testing.assert_allclose(d.thrust[0], -hydro_force(hyd, ZIEGLER.fluid_density, nu_e))
    assert d.thrust[0, 2] == pytest.approx(1.2 * 0.6)          # -Z_w w: the thrust balances the heave drag
    forcing = dynamics.Forcing(hyd, ZIEGLER.fluid_density, d.thrust[0])
    jac = dynamics.jacobian(mp, mu_e, forcing)
    np.testing.assert_array_equal(jac, dynamics.jacobian(mp, mu_e, dynamics.Forcing(hyd, ZIEGLER.fluid_density)))
    sway_only = Vehicle(semiaxes=[0.18, 0.18, 0.32], cg_offset=0.019, hydrodynamics=model({"Y_v": -7.8}))
    alone = classify(sway_only, motion).dissipative
    np.testing.assert_array_equal(alone.thrust[0], np.zeros(6))
    assert float(alone.growth_rate[0]) == pytest.approx(growth, rel=1e-9)
    scales, _ = state_scales(mp, 9)
    assert np.linalg.norm(dynamics.vector_field(mp, mu_e, forcing) / scales) < 1e-12
    eig, vec = np.linalg.eig(jac)
    lead = np.real(vec[:, np.argmax(eig.real)])
    mu0 = mu_e + 1e-7 * lead / np.linalg.norm(lead / scales)
    duration = 8.0 / growth
    t = np.linspace(0.0, duration, 400)
    sol = solve_ivp(lambda _t, y: dynamics.vector_field(mp, y, forcing), (0.0, duration), mu0, method="DOP853",
                    t_eval=t, rtol=1e-11, atol=1e-14 * scales)
    deviation = np.linalg.norm((sol.y.T - mu_e) / scales, axis=-1)
    window = t > 2.0 / growth
    fitted = np.polyfit(t[window], np.log(deviation[window]), 1)[0]
    assert fitted == pytest.approx(growth, rel=0.05)
    assert deviation[-1] > 100 * deviation[0]
    notes = analyze(ZIEGLER, [motion])[0].to_dict()["dissipative"]["notes"]
    assert any("destabilise a motion the ideal fluid certifies" in n for n in notes)
    assert any("follower force" in n for n in notes)


# --- Froude scaling -------------------------------------------------------------------------

@pytest.mark.parametrize("name, alpha, beta, text", [
    ("Y_v", 0, -1, "kg/s"), ("N_r", 2, -1, "kg m^2/s"), ("X_u|u|", -1, 0, "kg/m"), ("N_uv", 0, 0, "kg"),
    ("Y_r", 1, -1, "kg m/s"), ("K_p|p|", 2, 0, "kg m^2"), ("X_uuu", -2, 1, "kg s/m^2"), ("Y_vvvv", -3, 2, "kg s^2/m^3")])
def test_term_units(name: str, alpha: int, beta: int, text: str) -> None:
    """force / product of factors: N = kg m s^-2, speeds m/s, rates 1/s."""
    assert term_exponents(name) == (alpha, beta)
    assert term_unit(name) == text


@settings(max_examples=12, deadline=None)
@given(system=forced_systems(), s=st.sampled_from([0.01, 0.3, 7.0, 100.0]), speed=st.floats(0.1, 2.0),
       axis=st.sampled_from([0, 1, 2]))
def test_froude_scaling_preserves_dissipative_verdicts(system, s: float, speed: float, axis: int) -> None:
    """Lengths x s, speeds x sqrt(s), spins / sqrt(s), rho and g fixed: mass ~ s^3, time
    ~ sqrt(s), so a coefficient in kg m^alpha s^beta scales by s^(3 + alpha + beta / 2), a fin
    area by s^2.  Verdicts are unchanged, eigenvalues scale by 1 / sqrt(s), thrust by s^3."""
    vehicle, rng = system
    hyd = vehicle.hydrodynamics
    spin = rng.uniform(-1.0, 1.0) / np.max(vehicle.semiaxes) if axis == 2 else 0.0

    def coefficient(d: Derivative) -> Derivative:
        alpha, beta = term_exponents(d.name)
        return Derivative(d.name, d.value * s ** (3 + alpha + beta / 2))

    scaled = Vehicle(semiaxes=np.asarray(vehicle.semiaxes) * s, cg_offset=vehicle.cg_offset * s,
                     hydrodynamics=Hydrodynamics(tuple(coefficient(d) for d in hyd.derivatives),
                                                 tuple(Fin(f.name, f.plane, f.area * s**2, f.x * s, f.lift_slope)
                                                       for f in hyd.fins)))
    base = classify(vehicle, AxialMotion("m", axis, speed, spin)).dissipative
    big = classify(scaled, AxialMotion("m", axis, speed * math.sqrt(s), spin / math.sqrt(s))).dissipative
    assert big.verdict[0] == base.verdict[0]
    n = int(base.spectrum.count[0])
    size = np.abs(base.spectrum.eigenvalues[0, :n]).max()
    assert match(big.spectrum.eigenvalues[0, :n] * math.sqrt(s), base.spectrum.eigenvalues[0, :n]) <= 1e-7 * size
    assert big.growth_rate[0] * math.sqrt(s) == pytest.approx(base.growth_rate[0], rel=1e-6, abs=1e-9 * size)
    want = base.thrust[0] * s**3 * np.repeat([1.0, s], 3)
    mp = mass_properties(scaled)                          # round-off is relative to m g and m g a
    natural = float(mp.mass * mp.gravity) * np.repeat([1.0, float(mp.length_scale)], 3)
    assert np.all(np.abs(big.thrust[0] - want) <= 1e-9 * np.abs(want) + 1e-12 * natural)


# --- the result dict ------------------------------------------------------------------------

def test_result_has_the_dissipative_block_only_with_hydrodynamics() -> None:
    motions = [AxialMotion("c", 0, 1.0)]
    plain = analyze(Vehicle(semiaxes=REMUS_AXES, cg_offset=0.02), motions)[0].to_dict()
    assert "dissipative" not in plain
    hyd = model({**DAMPED, "Y_v": -30.0, "N_r": -5.0}, (Fin("r", "vertical", 0.0133, -0.6827, 3.12),))
    block = analyze(Vehicle(semiaxes=REMUS_AXES, cg_offset=0.0, hydrodynamics=hyd), motions)[0].to_dict()["dissipative"]
    assert set(block) == {"verdict", "growth_rate", "eigenvalues", "thrust", "torque", "closed_form", "notes"}
    assert block["thrust"] == pytest.approx([1.62, 0.0, 0.0]) and block["torque"] == [0.0, 0.0, 0.0]
    cf = block["closed_form"]
    assert cf["id"] == "routh-hurwitz-cruise-b1" and cf["verdict"] == block["verdict"]
    assert [c["id"] for c in cf["conditions"]] == ["surge-damping", "roll-damping", "sway-yaw-damping",
                                                   "sway-yaw-stiffness", "heave-pitch-damping", "heave-pitch-stiffness"]
    assert block["growth_rate"] == max(z[0] for z in block["eigenvalues"])


def test_fin_note_off_axis() -> None:
    hyd = model({**DAMPED, "Y_v": -30.0, "N_r": -5.0}, (Fin("r", "vertical", 0.0133, -0.6827, 3.12),))
    along, across, rest = analyze(Vehicle(semiaxes=REMUS_AXES, cg_offset=0.02, hydrodynamics=hyd),
                                  [AxialMotion("c", 0, 1.0), AxialMotion("s", 1, 1.0), AxialMotion("r", 0, 0.0)])
    assert not any("fin" in n for n in along.to_dict()["dissipative"]["notes"])
    assert any("fin model is outside its range" in n for n in across.to_dict()["dissipative"]["notes"])
    # At rest the formula is not stretched: it gives no lift, and a note says so.
    rest_notes = rest.to_dict()["dissipative"]["notes"]
    assert any(n.startswith("at rest the fins give no lift") for n in rest_notes)
    assert not any("outside its range" in n for n in rest_notes)


def test_roll_pitch_damping_destabilises_the_gyroscopic_band() -> None:
    """physics.md, Theorem 3: small K_p, M_q (which keep Pi3) destabilise a rise that only
    gyroscopic coupling holds (spectrally stable, no certificate), at a rate proportional
    to the damping, and leave certified rises neutral: dissipation-induced instability of
    a negative-energy mode (Bloch, Krishnaprasad, Marsden & Ratiu 1994)."""
    rates = []
    for eps in (1e-3, 3e-3):
        hyd = model({"K_p": -eps, "M_q": -eps})
        vehicle = Vehicle(semiaxes=[0.15, 0.15, 0.6], fluid_density=1025, cg_offset=0.01, hydrodynamics=hyd)
        batch = classify(vehicle, AxialMotion("rise", 2, np.array([1.0, 0.3, 0.3]), np.array([60.0, 0.0, 20.0])))
        np.testing.assert_array_equal(batch.verdict, [2, LYAPUNOV, LYAPUNOV])      # band, certified, certified
        d = batch.dissipative
        assert d.verdict[0] == UNSTABLE
        np.testing.assert_array_equal(d.verdict[1:], [INCONCLUSIVE, INCONCLUSIVE])
        rates.append(float(d.growth_rate[0]))
    assert rates[1] / rates[0] == pytest.approx(3.0, rel=0.01)


@pytest.mark.parametrize("l", [0.0, 0.02])
def test_critical_fin_area_is_speed_independent(l: float) -> None:
    """Fins alone against the Munk moment (tail fins at x < 0, no other sway-yaw terms):
    Y_v' = -kU, Y_r' = N_v' = -kUx, N_r' = -kUx^2 with k = rho S c_La / 2, so the sway-yaw
    determinant is -U^2 (k x m2 + m1 (m2 - m1)) / (m2 I3), positive iff
    S > S* = 2 m1 (m2 - m1) / (m2 rho c_La |x|), at every speed.  The closed form applies
    at l = 0; with l != 0 the spectrum crosses at the same area (sway-yaw does not feel
    gravity's moment)."""
    rho, slope, x = 1026.0, 3.12, -0.6827
    (m1, m2, _), _ = masses(Vehicle(semiaxes=REMUS_AXES, fluid_density=rho))
    s_star = 2 * m1 * (m2 - m1) / (m2 * rho * slope * abs(x))
    areas = s_star * (1 + np.array([-1e-6, 1e-6]))[:, None]
    fins = (Fin("rudder", "vertical", areas, x, slope), Fin("elevator", "horizontal", 2 * s_star, x, slope))
    vehicle = Vehicle(semiaxes=REMUS_AXES, fluid_density=rho, cg_offset=l,
                      hydrodynamics=model({"X_u|u|": -1.62, "K_p": -0.3}, fins))
    d = classify(vehicle, AxialMotion("c", 0, np.array([0.5, 1.0, 1.5]))).dissipative
    growth = d.growth_rate.reshape(2, 3)
    assert np.all(growth[0] > 0) and np.all(growth[1] < 0)
    if l == 0.0:
        np.testing.assert_array_equal(d.closed_form.verdict.reshape(2, 3), [[UNSTABLE] * 3, [STABLE] * 3])


def test_table_shows_both_layers_side_by_side() -> None:
    import io

    from rich.console import Console

    from vehstab.output.table import results_table

    hyd = model({**DAMPED, "Y_v": -100.0, "N_r": -15.0})
    motions = [AxialMotion("cruise", 0, 1.0)]

    def render(vehicle: Vehicle) -> str:
        console = Console(file=io.StringIO(), width=250, no_color=True)
        console.print(results_table([r.to_dict() for r in analyze(vehicle, motions)]))
        return console.file.getvalue()

    damped = render(Vehicle(semiaxes=REMUS_AXES, cg_offset=0.02, hydrodynamics=hyd))
    row = next(line for line in damped.splitlines() if "cruise" in line)
    assert "unstable" in row and "asymptotically_stable" in row and "with damping" in damped
    assert "with damping" not in render(Vehicle(semiaxes=REMUS_AXES, cg_offset=0.02))


@pytest.mark.parametrize("bad", ["Yv", "Q_v", "Y_", "Y_|v", "Y_x", "Y_vdot", ["Y_v"], None])
def test_parse_term_rejects_bad_names_with_value_error(bad) -> None:
    """Also for unhashable or non-string input (the parser is memoised)."""
    from vehstab.physics.forces import parse_term

    with pytest.raises(ValueError, match="expected|added mass"):
        parse_term(bad)
