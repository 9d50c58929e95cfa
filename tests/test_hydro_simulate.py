"""simulate on a vehicle with hydrodynamics: the forced system against the dissipative verdict."""

from __future__ import annotations

import numpy as np
import pytest

from vehstab.pipeline.analysis import classify
from vehstab.config import parse_config
from vehstab.physics import dynamics
from vehstab.physics.mass_properties import mass_properties
from vehstab.simulation import simulate

# The finned REMUS with a rudder above its critical area (0.0138 m^2) and some roll damping,
# so that the slowest mode is surge's, -2 X_u|u| U / m1 = 0.1017 1/s: a short run.
STABLE = """\
fluid_density: 1026
semiaxes: [0.8, 0.095, 0.095]
cg_offset: 0.02
hydrodynamics:
  derivatives: {X_u|u|: -1.62, K_p: -0.05}
  fins:
    - {name: rudder, plane: vertical, area: 0.03, x: -0.6827, lift_slope: 3.12}
    - {name: elevator, plane: horizontal, area: 0.0133, x: -0.6827, lift_slope: 3.12}
equilibria:
  - {name: cruise, axis: b1, speed: 1.0}
"""


@pytest.mark.slow
def test_stable_finned_cruise_decays_at_the_spectral_rate() -> None:
    cfg = parse_config(STABLE)
    vehicle, motion = cfg.vehicle, cfg.motions[0]
    batch = classify(vehicle, motion)
    sigma = float(batch.dissipative.growth_rate[0])
    assert batch.dissipative.verdict_at(0).value == "asymptotically_stable" and sigma < 0
    m1 = float(mass_properties(vehicle).mass_diag[0])
    # surge, m1 u_dot = 2 X_u|u| U u, to the coupling of surge and pitch through m l
    assert sigma == pytest.approx(2 * -1.62 * 1.0 / m1, rel=1e-3)
    run = simulate(vehicle, motion, seed=1)
    assert run.layer == "dissipative" and run.verdict == "asymptotically_stable" and run.consistent
    assert abs(run.fitted_growth_rate - sigma) <= 0.1 * abs(sigma)
    traj = run.trajectory
    assert traj.deviation[-1] < 1e-3 * traj.deviation[0]                # it returns to the steady motion
    gamma2 = np.sum(traj.state[:, 6:9] ** 2, axis=-1)
    np.testing.assert_allclose(gamma2, 1.0, rtol=0, atol=1e-10)       # the forced system's one invariant
    # the thrust that holds the cruise is the drag: X = -X_u|u| U^2, nothing else
    np.testing.assert_allclose(run.thrust, [1.62, 0, 0, 0, 0, 0], rtol=1e-12, atol=1e-12)
    # and it does hold it: mu_e is an equilibrium of the forced vector field
    mp = mass_properties(vehicle)
    mu_e = batch.state[0]
    forcing = dynamics.Forcing(vehicle.hydrodynamics, vehicle.fluid_density, np.array(run.thrust))
    assert np.max(np.abs(dynamics.vector_field(mp, mu_e, forcing))) < 1e-12
    doc = run.to_dict()
    # (the general 6x6 inverse leaves Omega ~ 1e-19 rad/s of round-off at the cruise, hence atol)
    assert doc["layer"] == "dissipative"
    np.testing.assert_allclose(doc["thrust"] + doc["torque"], [1.62, 0, 0, 0, 0, 0], rtol=1e-12, atol=1e-12)


def test_ideal_runs_keep_their_document() -> None:
    """Without hydrodynamics the run and its JSON are the ideal fluid's, with no new keys."""
    cfg = parse_config("semiaxes: [0.8, 0.095, 0.095]\ncg_offset: 0.02\nequilibria:\n  - {name: rest, axis: b1}\n")
    doc = simulate(cfg.vehicle, cfg.motions[0], duration=2.0).to_dict()
    assert not {"layer", "thrust", "torque"} & set(doc)


@pytest.mark.slow
def test_finned_remus_cruise_grows_at_the_spectral_rate_then_saturates() -> None:
    """The example config at 1.5 m/s: the yaw divergence the rudder cannot stop grows at the
    dissipative spectrum's rate (within 10 %) from the default 1e-7 start, and the holding
    thrust is the drag.  (At 0.5 m/s the deviation levels off below the end of the linear
    regime instead, so the run does not stop early there: the ideal fluid's default-duration
    test in test_simulate.py does not carry over.)"""
    from pathlib import Path

    from vehstab.config import load_config

    cfg = load_config(Path(__file__).resolve().parent.parent / "configs" / "remus100_finned.yaml")
    motion = next(m for m in cfg.motions if m.name == "cruise-1.5")
    run = simulate(cfg.vehicle, motion)
    assert run.verdict == "unstable" and run.consistent, run.consistency_note
    assert run.fitted_growth_rate == pytest.approx(run.spectral_growth_rate, rel=0.10)
    np.testing.assert_allclose(run.thrust, [1.62 * 1.5**2, 0, 0, 0, 0, 0], rtol=1e-12, atol=1e-12)
