"""The forced linearisation where a fin's lift is not differentiable (issue 20, item 2).

A rise along b3 with a horizontal fin and an added-mass coupling that reaches u
(Z_qdot = M_wdot, l != 0): nu_e used to be rebuilt as G^-1 (G (Omega, v)), which left
u_e ~ +-3e-18 m/s, and ``hydro_force_jacobian`` took sign(u_e), adding dZ/du = -+k w: the
rise came out unstable at 1.5839 1/s (and the sink asymptotically stable), by the sign of
round-off.  nu_e now comes from the motion itself, and at u_e = 0 with cross-flow at a fin
the lift -k |u| (w - x q) has the one-sided derivatives dZ/du = -+k w: no linearisation
exists, and the verdict says so.  It is inconclusive, with both one-sided growth rates,
unless one side proves instability: a real growing mode that stays on its own side, where
the field is smooth.  The rise and the sink have one (u > 0: 1.5839 and 1.4621 1/s), and a
nonlinear simulation along it grows at that rate; the issue's "asymptotically stable,
-0.0148976 1/s" is the average of the two sides, which is no linearisation of anything.
The b2-b3 glide's growing side oscillates (0.0079 +- 0.79i 1/s), so it stays inconclusive.

The references are direct finite-difference linearisations of the nonlinear forced field
(``dynamics.vector_field`` with the fin's lift and the holding thrust), one-sided across
the kink: second-order one-sided differences, exact up to round-off on each side, where the
field is quadratic.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vehstab.config import parse_config
from vehstab.physics import dynamics
from vehstab.physics.forces import Derivative, Fin, Hydrodynamics, hydro_force, hydro_force_jacobian, kinks
from vehstab.pipeline.analysis import analyze, build_points, classify
from vehstab.stability.dissipative.layer import TABLE, sphere_tangent_basis
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.verdicts import Verdict

CONFIG = """
semiaxes: [1.0, 0.15, 0.15]
fluid_density: 1025.0
mass: neutral
cg_offset: 0.03
inertia: uniform
added_mass: {X_udot: -3.0, Y_vdot: -100.0, Z_wdot: -100.0, K_pdot: -0.01, M_qdot: -25.0,
             N_rdot: -25.0, Z_qdot: 20.0, M_wdot: 20.0}
hydrodynamics:
  derivatives: {X_u: -50.0, Y_v: -300.0, Z_w: -150.0, N_r: -60.0}
  fins: [FINS]
equilibria:
  - {name: sink, axis: b3, speed: -2.2}
  - {name: rise, axis: b3, speed: 2.2}
  - {name: glide, family: oblique, plane: b2b3, speed: 0.5, angle_deg: 10}
  - {name: rise-refined, family: state, omega: [0, 0, 0], velocity: [0, 0, 2.2], gravity_direction: [0, 0, 1],
     refine: true}
"""
ELEVATOR = "{name: elevator, plane: horizontal, area: 0.07, x: -1.0, lift_slope: 3.0}"
RUDDER = "{name: rudder, plane: vertical, area: 0.07, x: -1.0, lift_slope: 3.0}"
# The numbers: the rise's growth with the u derivative of the fin dropped (the
# average of the two sides), and what the sign of round-off made of it.
RISE_AVERAGE, RISE_ROUNDOFF = -0.0148976, 1.5839


def _config(fins: str = ELEVATOR, derivatives: bool = True):
    text = CONFIG.replace("FINS", fins)
    if not derivatives:
        text = text.replace("  derivatives: {X_u: -50.0, Y_v: -300.0, Z_w: -150.0, N_r: -60.0}\n", "")
    return parse_config(text)


def _field(vehicle, mu: np.ndarray, thrust: np.ndarray) -> np.ndarray:
    forcing = dynamics.Forcing(vehicle.hydrodynamics, vehicle.fluid_density, thrust)
    return dynamics.vector_field(_mp(vehicle), mu, forcing)


def _mp(vehicle):
    from vehstab.physics.mass_properties import mass_properties
    return mass_properties(vehicle)


def _fd_spectra(vehicle, mu_e: np.ndarray, nu_e: np.ndarray) -> dict[str, float]:
    """Largest real parts of the restricted forced linearisation by finite differences of
    the nonlinear field: one-sided across u = 0 ("up": the half-space du > 0, "down":
    du < 0), their average, and central differences ("central", valid where the field is
    differentiable)."""
    mp = _mp(vehicle)
    thrust = -hydro_force(vehicle.hydrodynamics, vehicle.fluid_density, nu_e)
    du = np.concatenate([dynamics.velocity_jacobian(mp)[0], np.zeros(3)])      # d u / d mu
    steps = 1e-5 * np.maximum(1.0, np.abs(mu_e))
    cols = {"up": [], "down": [], "central": []}
    for j in range(9):
        e = np.zeros(9)
        e[j] = steps[j]
        f = lambda x: _field(vehicle, mu_e + x * e, thrust)                    # noqa: E731
        cols["central"].append((f(1.0) - f(-1.0)) / (2 * steps[j]))
        s = np.sign(du[j]) if abs(du[j]) > 1e-12 * np.max(np.abs(du)) else 0.0
        for side, sigma in (("up", 1.0), ("down", -1.0)):
            t = sigma * s if s else 1.0                # step into the half-space of this side
            one_sided = (-3 * f(0.0) + 4 * f(t) - f(2 * t)) / (2 * t * steps[j]) if s else cols["central"][-1]
            cols[side].append(one_sided)
    q = sphere_tangent_basis(mu_e[None, 6:9])[0]
    z = np.zeros((9, 8))
    z[0:6, 0:6], z[6:9, 6:8] = np.eye(6), q
    mats = {k: np.stack(v, axis=-1) for k, v in cols.items()}
    mats["average"] = 0.5 * (mats["up"] + mats["down"])
    return {k: float(np.max(np.linalg.eigvals(z.T @ m @ z).real)) for k, m in mats.items()}


@pytest.fixture(scope="module")
def elevator():
    cfg = _config()
    return cfg, {r.name: r for r in analyze(cfg.vehicle, cfg.motions)}


def test_the_motion_knows_u_exactly() -> None:
    """The family's velocities are exact (u = 0); rebuilt through G^-1 they are not."""
    cfg = _config()
    (rise,) = [m for m in cfg.motions if m.name == "rise"]
    points = build_points(cfg.vehicle, rise, Tolerances())
    assert points.exact_velocities[0] and points.velocities[0, 3] == 0.0 and points.velocities[0, 5] == 2.2
    rebuilt = np.concatenate(dynamics.velocities(points.mp, points.state[:, :6]), axis=-1)
    assert rebuilt[0, 5] == pytest.approx(2.2, rel=1e-14) and abs(rebuilt[0, 3]) < 1e-15


VERDICT = {"rise": "unstable", "sink": "unstable", "glide": "inconclusive", "rise-refined": "unstable"}


@pytest.mark.parametrize("name", sorted(VERDICT))
def test_a_fin_with_cross_flow_at_u_0_is_a_kink(elevator, name: str) -> None:
    cfg, results = elevator
    result = results[name]
    block = result.dissipative
    assert block["verdict"] == VERDICT[name]
    kink = block["nondifferentiable"]
    assert kink["terms"] == ["the elevator fin's lift -k |u| (w - x q) at u = 0 with cross-flow"]
    assert kink["velocities"] == ["u"]
    assert block["notes"][0].startswith(f"{VERDICT[name]}: the forces are not differentiable at this motion")
    # The evidence, against finite differences of the nonlinear field from either side.
    state = result.state
    mu_e = np.concatenate([state["Pi"], state["P"], state["Gamma"]])
    omega, v = dynamics.velocities(_mp(cfg.vehicle), mu_e[None])
    nu_e = np.concatenate([v[0], omega[0]])
    nu_e[np.abs(nu_e) < 1e-12] = 0.0
    ref = _fd_spectra(cfg.vehicle, mu_e, nu_e)
    up, down = kink["one_sided_growth_rates"]
    assert up == pytest.approx(ref["up"], rel=1e-6, abs=1e-9)
    assert down == pytest.approx(ref["down"], rel=1e-6, abs=1e-9)
    if VERDICT[name] == "unstable":           # the proving side's growth is the one reported
        assert kink["unstable_side"] == 1 and block["growth_rate"] == up
    else:
        assert kink["unstable_side"] is None
        assert block["growth_rate"] == pytest.approx(ref["average"], rel=1e-6, abs=1e-9)
    if name in ("rise", "rise-refined"):
        assert ref["average"] == pytest.approx(RISE_AVERAGE, abs=5e-8)
        assert up == pytest.approx(RISE_ROUNDOFF, abs=5e-5)


@pytest.mark.slow
def test_the_rise_grows_from_the_side_u_positive(elevator) -> None:
    """The nonlinear forced field, integrated from the rise displaced by 1e-7 of its state
    along the u > 0 side's growing mode (into u > 0), grows at that mode's rate, and u stays
    positive: the rise is unstable, whatever the other side does."""
    from scipy.integrate import solve_ivp

    cfg, results = elevator
    rise = results["rise"]
    mp = _mp(cfg.vehicle)
    mu_e = np.concatenate([rise.state["Pi"], rise.state["P"], rise.state["Gamma"]])
    nu_e = np.array([0.0, 0.0, 2.2, 0.0, 0.0, 0.0])
    thrust = -hydro_force(cfg.vehicle.hydrodynamics, cfg.vehicle.fluid_density, nu_e)
    lin = dynamics.jacobian(mp, mu_e[None])[0]
    lin[:6, :6] += dynamics.force_rows(mp, hydro_force_jacobian(cfg.vehicle.hydrodynamics, cfg.vehicle.fluid_density,
                                                                nu_e[None], 1.0))[0]
    w, vec = np.linalg.eig(lin)
    e = vec[:, np.argmax(w.real)].real
    e *= np.sign(dynamics.velocity_jacobian(mp)[..., 0, :] @ e[:6]) / np.linalg.norm(e)
    sol = solve_ivp(lambda t, x: _field(cfg.vehicle, x, thrust), (0.0, 8.0), mu_e + 1e-7 * np.max(np.abs(mu_e)) * e,
                    rtol=1e-11, atol=1e-14, dense_output=True)
    t = np.linspace(2.0, 8.0, 7)
    deviation = [np.linalg.norm(sol.sol(x) - mu_e) for x in t]
    assert np.polyfit(t, np.log(deviation), 1)[0] == pytest.approx(rise.dissipative["growth_rate"], rel=0.02)
    assert all(dynamics.velocities(mp, sol.sol(x))[1][0] > 0 for x in t)


def test_refined_and_momentum_states_agree_with_the_family(elevator) -> None:
    """A state given as (Pi, P) has only rebuilt velocities: their round-off is set to 0
    (``smoothness.VELOCITY_RTOL``), so the verdict does not depend on its sign."""
    cfg, results = elevator
    rise = results["rise"]
    motion = dataclasses.replace(cfg.motions[3], name="momentum", omega=None, velocity=None,
                                 pi=rise.state["Pi"], p=rise.state["P"], refine=False)
    (mom,) = analyze(cfg.vehicle, [motion])
    for other in (mom, results["rise-refined"]):
        assert other.dissipative["verdict"] == rise.dissipative["verdict"] == "unstable"
        np.testing.assert_allclose(other.dissipative["nondifferentiable"]["one_sided_growth_rates"],
                                   rise.dissipative["nondifferentiable"]["one_sided_growth_rates"], rtol=1e-9)


def test_only_an_elevator_is_still_a_kink() -> None:
    """The issue's rise with only the elevator and the coupling (nothing else damps it) came
    out unstable at 0.0059 1/s by the sign of round-off; it is a kink, decided from its sides
    (against finite differences), and the sweep's fast path says the same."""
    cfg = _config(derivatives=False)
    full, quick = (classify(cfg.vehicle, cfg.motions[1], fast=fast).dissipative for fast in (False, True))
    assert full.kinked[0] and quick.kinked[0]
    np.testing.assert_array_equal(quick.verdict, full.verdict)
    mu_e = classify(cfg.vehicle, cfg.motions[1]).state[0]
    ref = _fd_spectra(cfg.vehicle, mu_e, np.array([0.0, 0.0, 2.2, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(full.one_sided[0], [ref["up"], ref["down"]], rtol=1e-6, atol=1e-9)
    assert TABLE.verdict(full.verdict[0]) in (Verdict.UNSTABLE, Verdict.INCONCLUSIVE)
    assert (full.verdict[0] == TABLE.unstable) == (full.kink_unstable[0] != 0)


def test_without_cross_flow_u_0_is_differentiable() -> None:
    """A rudder feels v + x r = 0 in a rise: its lift -k |u| (v + x r) is C^1 at u = 0 (zero
    derivative), so the linearisation exists and decides; it matches central differences."""
    cfg = _config(fins=RUDDER)
    for name in ("rise", "sink"):
        (motion,) = [m for m in cfg.motions if m.name == name]
        batch = classify(cfg.vehicle, motion)
        d = batch.dissipative
        assert not d.kinked[0]
        mu_e = batch.state[0]
        nu_e = np.concatenate([batch.points.velocities[0, 3:6], batch.points.velocities[0, 0:3]])
        ref = _fd_spectra(cfg.vehicle, mu_e, nu_e)
        assert d.growth_rate[0] == pytest.approx(ref["central"], rel=1e-6, abs=1e-9)
        assert TABLE.verdict(d.verdict[0]) is (Verdict.UNSTABLE if ref["central"] > 0 else Verdict.ASYMPTOTICALLY_STABLE)


def test_kinks_of_derivative_terms() -> None:
    """c |x| R kinks at x = 0 where c R != 0; x |x| and |x| |x| do not."""
    hydro = Hydrodynamics(derivatives=(Derivative("N_|v|r", -2.0), Derivative("Y_v|v|", -3.0),
                                       Derivative("X_|u||u|", -1.0)))
    nu = np.array([[0, 0, 0, 0, 0, 0.5], [0, 0, 0, 0, 0, 0.0], [0, 0.3, 0, 0, 0, 0.5]], float)
    mask, terms = kinks(hydro, 1025.0, nu)
    np.testing.assert_array_equal(mask, [True, False, False])
    assert [(t, k) for t, k, _ in terms] == [("N_|v|r at v = 0", 1)]
    # Either side's Jacobian is a one-sided derivative; the default (0) is their average.
    up, down, mid = (hydro_force_jacobian(hydro, 1025.0, nu[:1], side)[0] for side in (1.0, -1.0, 0.0))
    assert (up[5, 1], down[5, 1], mid[5, 1]) == (-1.0, 1.0, 0.0)
    fin = Hydrodynamics(fins=(Fin("e", "horizontal", 0.07, -1.0, 3.0),))
    k = 0.5 * 1025.0 * 0.07 * 3.0
    w = np.array([[0, 0, 2.2, 0, 0, 0]], float)
    assert kinks(fin, 1025.0, w)[0][0]
    assert hydro_force_jacobian(fin, 1025.0, w, 1.0)[0, 2, 0] == pytest.approx(-k * 2.2)
    assert hydro_force_jacobian(fin, 1025.0, w, -1.0)[0, 2, 0] == pytest.approx(k * 2.2)


def test_the_closed_loop_has_no_linearisation_at_a_kink_either() -> None:
    """A controller does not make the kink differentiable: the closed loop of the rise (kinetic
    shaping, whose torque P x K P vanishes along b3, with the forces) used to take the
    round-off's side like the forced layer; it is now inconclusive and says why."""
    text = CONFIG.replace("FINS", ELEVATOR) + "control:\n  shaping: {kinetic: [0.0, 0.001, 0.001]}\n"
    cfg = parse_config(text)
    by_name = {r.name: r for r in analyze(cfg.vehicle, cfg.motions)}
    for name in ("rise", "sink"):
        loop = by_name[name].closed_loop
        assert by_name[name].dissipative["nondifferentiable"]["terms"]
        assert loop["verdict"] == "inconclusive" and loop["nondifferentiable"] is True
        assert loop["notes"][0].startswith("inconclusive: the forces are not differentiable at this motion")


def test_linearize_refuses_a_motion_at_a_fins_kink(tmp_path) -> None:
    """Used to: linearize exported matrices (exit 0, no flag) for a sway of the autopilot's
    REMUS at u = 0, where the fins' lift -k |u| (v + x r) has no derivative in u and analyze
    says there is no linearisation.  Now exit 2, naming the term; the same ModelError
    from the Python API; and a motion off the kink still exports."""
    from pathlib import Path

    import yaml
    from typer.testing import CliRunner

    from vehstab.cli.app import app
    from vehstab.config import load_config
    from vehstab.errors import ModelError
    from vehstab.pipeline.linearize import linear_system

    source = Path(__file__).resolve().parent.parent / "configs" / "remus100_autopilot.yaml"
    tree = yaml.safe_load(source.read_text())
    tree["equilibria"] = [{"name": "sway", "axis": "b2", "speed": 0.3}, {"name": "cruise", "axis": "b1", "speed": 1.0}]
    path = tmp_path / "sway.yaml"
    path.write_text(yaml.safe_dump(tree))
    res = CliRunner().invoke(app, ["linearize", str(path), "-e", "sway"])
    assert res.exit_code == 2 and "not differentiable" in res.output and "rudder fin's lift" in res.output, res.output
    cfg = load_config(path)
    with pytest.raises(ModelError, match="no linearisation to export"):
        linear_system(cfg.vehicle, cfg.motions[0])
    assert CliRunner().invoke(app, ["linearize", str(path), "-e", "cruise"]).exit_code == 0
