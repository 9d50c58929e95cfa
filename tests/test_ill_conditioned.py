"""No stable verdict without margin (issue 20, item 1).

configs/remus100.yaml with cg_offset = l* (1 - 1e-9), l* the edge of positive kinetic
energy, was accepted by the validator and reported cruise-1.0 as spectrally_stable, with
growth_rate 1.416 1/s and growth_tol 42,868 1/s: a roll mode of 386,389 rad/s, from the
nearly singular inertia, set ||Z^T L Z||_F and with it the tolerance.  The yaw divergence
is real (mpmath below).  Where the growth the tolerances cannot see
(``spectrum.hidden_growth``) is not small against the motion's own rate
(``scaling.motion_rate``: |v|/a, |Omega|, sqrt(|m g l| / I)), the point is now
inconclusive, never spectrally or Lyapunov stable.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vehstab.cli.app import app
from vehstab.config import load_config
from vehstab.physics.equilibria import AxialMotion
from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.vehicle import Vehicle
from vehstab.pipeline.analysis import analyze, classify
from vehstab.stability.ideal.layer import TABLE as IDEAL
from vehstab.stability.spectrum import CONDITIONED_RTOL, RATE_RTOL, hidden_growth
from vehstab.stability.verdicts import Verdict

ROOT = Path(__file__).resolve().parents[1]
REMUS = ROOT / "configs" / "remus100.yaml"
REPORTED_CG = 0.0838737972413946                     # the value: l* (1 - 1e-9)
# max Re lambda of cruise-1.0 there, from Leonard's 9-D field in mpmath at 60 digits
# (tests/test_dissipative_edge.py's reference builder, without forces; recomputed below).
REPORTED_GROWTH = 1.4163721975
STABLE = (IDEAL.code(Verdict.SPECTRALLY_STABLE), IDEAL.code(Verdict.LYAPUNOV_STABLE))
runner = CliRunner()


def _edge(vehicle: Vehicle) -> float:
    mp = mass_properties(vehicle)
    (i1, i2, _), (m1, m2, _) = mp.inertia_diag, mp.mass_diag
    return float(np.sqrt(min(i1 * m2, i2 * m1)) / mp.mass)


def _remus_at(tmp_path: Path, cg: float) -> Path:
    text = REMUS.read_text().replace("cg_offset: 0.02", f"cg_offset: {cg!r}")
    path = tmp_path / "edge.yaml"
    path.write_text(text)
    return path


def test_reported_case_is_inconclusive_with_the_numbers(tmp_path: Path) -> None:
    path = _remus_at(tmp_path, REPORTED_CG)
    res = runner.invoke(app, ["analyze", str(path), "-f", "json"])
    assert res.exit_code == 0, res.output
    by_name = {r["name"]: r for r in json.loads(res.stdout)["results"]}
    cruise = by_name["cruise-1.0"]
    assert cruise["verdict"] == "inconclusive"
    assert cruise["growth_rate"] == pytest.approx(REPORTED_GROWTH, rel=1e-6)
    cond = cruise["conditioning"]
    assert cond["rate_rtol"] == RATE_RTOL
    # rho = sqrt(m g l / I1) here (the roll pendulum with the body's own I1 = 0.112 kg m^2).
    assert cond["rate_scale"] == pytest.approx(15.10, rel=1e-3)
    assert cond["hidden_growth"] > RATE_RTOL * cond["rate_scale"]
    assert any(n.startswith("ill-conditioned: a growth of up to") for n in cruise["notes"])
    assert not any("expected only within tolerance of a boundary" in n for n in cruise["notes"])
    # No motion of that vehicle is called stable.
    assert {r["verdict"] for r in by_name.values()} <= {"unstable", "inconclusive"}
    # --fail-on can gate on it now (the word is inconclusive, not unstable).
    gate = runner.invoke(app, ["analyze", str(path), "--fail-on", "unstable", "--fail-on", "inconclusive"])
    assert gate.exit_code == 1
    table = runner.invoke(app, ["analyze", str(path)], env={"COLUMNS": "200"})
    row = next(line for line in table.stdout.splitlines() if "cruise-1.0" in line)
    assert "≈0" not in row and "inconclusive" in row


def test_reported_growth_is_recomputed_in_mpmath() -> None:
    mpmath = pytest.importorskip("mpmath")
    from test_dissipative_edge import SPEED, _reference_spectrum

    assert SPEED == 1.0
    vehicle = load_config(str(REMUS)).vehicle
    with mpmath.workdps(60):
        ref = _reference_spectrum(mpmath, vehicle, REPORTED_CG)
    assert float(mpmath.re(ref[0])) == pytest.approx(REPORTED_GROWTH, rel=1e-9)


@pytest.mark.parametrize("fast", [False, True], ids=["general", "fast"])
@pytest.mark.parametrize("motion", ["cruise-0.5", "cruise-1.0", "cruise-1.5", "rest"])
def test_no_stable_sliver_across_the_edge(fast: bool, motion: str) -> None:
    """cg_offset from 10 % inside the edge to 1e-15 of it, and past it: the cruises (Theorem
    2: unstable at every l) are unstable or inconclusive, never stable; the rest keeps its
    certificate up to the ill-conditioned band and no further.  Both paths agree."""
    cfg = load_config(str(REMUS))
    vehicle = cfg.vehicle
    edge = _edge(vehicle)
    eps = np.concatenate([np.logspace(-1, -15, 113), [-1e-9, -1e-6]])      # the last two: past the edge
    cg = edge * (1 - eps)
    (chosen,) = [m for m in cfg.motions if m.name == motion]
    batch = classify(dataclasses.replace(vehicle, cg_offset=cg), chosen, fast=fast)
    ideal = batch.ideal
    inside = eps > 0
    assert np.all(batch.error_code[inside] == -1) and np.all(batch.error_code[~inside] >= 0)
    verdict = ideal.verdict[inside]
    ill = ideal.spectrum.ill_conditioned[inside]
    if motion == "rest":
        assert set(verdict.tolist()) <= {IDEAL.code(Verdict.LYAPUNOV_STABLE), IDEAL.inconclusive}
    else:
        assert not np.any(np.isin(verdict, STABLE)), cg[inside][np.isin(verdict, STABLE)]
        assert np.all(verdict[~ill] == IDEAL.unstable)
    # Ill-conditioned points are inconclusive, and form one band next to the edge.
    assert np.all(verdict[ill] == IDEAL.inconclusive)
    assert ill[-1] and np.all(np.diff(ill.astype(int)) >= 0)
    # Where the verdict stands, what the tolerances could hide is small against rho.
    standing = ~ill & np.isin(verdict, STABLE)
    hidden = np.where(np.isnan(ideal.spectrum.hidden_growth), ideal.growth_tol, ideal.spectrum.hidden_growth)[inside]
    assert np.all(hidden[standing] <= RATE_RTOL * ideal.spectrum.rate_scale[inside][standing])


@pytest.mark.slow
def test_every_example_motion_has_margin() -> None:
    """The rule changes no example's verdict: nothing there is ill-conditioned, and the
    tolerance that could hide a growth is at most 1.5e-5 of the motion's own rate."""
    for path in sorted((ROOT / "configs").glob("*.yaml")):
        cfg = load_config(str(path))
        for motion in cfg.motions:
            batch = classify(cfg.vehicle, motion)
            for layer in batch.layers.values():
                spec = layer.spectrum
                assert not spec.ill_conditioned.any(), (path.name, motion.name, layer.layer)
                ok = spec.rate_scale > 0
                assert np.all(layer.growth_tol[ok] <= 1.5e-5 * spec.rate_scale[ok]), (path.name, motion.name)


def test_far_from_the_edge_nothing_is_ill_conditioned() -> None:
    """600 random axial motions of random ellipsoids (aspect ratios to 1:1000) at least 1 %
    inside the edge: none is made inconclusive by the rule."""
    rng = np.random.default_rng(20)
    n = 600
    axes = np.exp(rng.uniform(np.log(1e-3), 0.0, (n, 3)))
    axes[:, 0] = 1.0
    axes = np.take_along_axis(axes, np.argsort(rng.random((n, 3)), axis=-1), axis=-1)
    vehicle = Vehicle(semiaxes=axes, fluid_density=1025.0)
    mp = mass_properties(vehicle)
    i_d, m_d = mp.inertia_diag, mp.mass_diag
    edge = np.sqrt(np.minimum(i_d[:, 0] * m_d[:, 1], i_d[:, 1] * m_d[:, 0])) / mp.mass
    cg = edge * np.where(rng.random(n) < 0.2, 0.0, rng.uniform(-0.5, 0.99, n))
    axis = rng.integers(0, 3, n)
    speed = rng.uniform(-3, 3, n)
    spin = np.where((axis == 2) | (cg == 0), rng.uniform(-50, 50, n), 0.0)
    batch = classify(dataclasses.replace(vehicle, cg_offset=cg), AxialMotion("x", axis, speed, spin))
    assert np.sum(np.isin(batch.verdict, STABLE)) > 200
    assert not batch.ideal.spectrum.ill_conditioned.any()


def test_hidden_growth_counts_only_eigenvalues_undecided_in_sign() -> None:
    """A normal matrix (kappa = 1): each eigenvalue is resolved to CONDITIONED_RTOL ||A||_F;
    a growth hides only in one whose real part is within that of zero."""
    neutral = np.diag([1e-13, -1e-13, 2.0, -2.0]).astype(float)
    decided = np.diag([-1.0, -2.0, -3.0, -4.0])
    stack = np.stack([neutral, decided])
    scale = np.linalg.norm(stack, axis=(-2, -1))
    tol = 1e-6 * scale
    got = hidden_growth(stack, scale, tol, np.array([True, True]))
    assert got[0] == pytest.approx(CONDITIONED_RTOL * scale[0], rel=1e-12)
    assert got[1] == 0.0
    assert np.isnan(hidden_growth(stack, scale, tol, np.array([False, False]))).all()


def test_dissipative_layer_names_its_ill_conditioned_points() -> None:
    """The finned REMUS with 0.02 m^2 fins is asymptotically stable (-0.1017 1/s, mpmath in
    tests/test_dissipative_edge.py) down to l* - l ~ 1e-7 l*; closer, where the bound on the
    slow modes passes their decay, it is inconclusive and says why (ill-conditioned)."""
    from test_dissipative_edge import _vehicle

    from vehstab.pipeline.analysis import analyze

    vehicle = _vehicle(0.02)
    edge = _edge(vehicle)
    stable, close = (dataclasses.replace(vehicle, cg_offset=edge * (1 - e)) for e in (1e-7, 3e-8))
    motion = AxialMotion("cruise", 0, 1.0)
    (far,) = analyze(stable, [motion])
    assert far.dissipative["verdict"] == "asymptotically_stable" and "conditioning" not in far.dissipative
    (near,) = analyze(close, [motion])
    block = near.dissipative
    assert block["verdict"] == "inconclusive"
    assert block["conditioning"]["hidden_growth"] > RATE_RTOL * block["conditioning"]["rate_scale"]
    assert block["notes"][0].startswith("inconclusive: ill-conditioned: a growth of up to")


# ----------------------------------------------------------------------------- the closed loop


@pytest.mark.parametrize("name, far", [("remus100_shaped", "lyapunov_stable"),
                                       ("remus100_autopilot", "asymptotically_stable")])
def test_the_closed_loop_takes_the_same_rule(name: str, far: str) -> None:
    """Same rule in the closed-loop layer.  At l* (1 - 1e-6) the shaped loop used to be
    certified lyapunov_stable with growth_tol 33 1/s (cruise-1.0); the forced autopilot loop
    was inconclusive only because its growth, -0.00265 1/s, sat inside a tolerance of 3.3 1/s.
    Both are now inconclusive for the reason, with a conditioning block; at 0.99 l* neither
    the certificate nor the decay is touched."""
    cfg = load_config(str(ROOT / "configs" / f"{name}.yaml"))
    edge = _edge(cfg.vehicle)
    (cruise,) = [m for m in cfg.motions if m.name == "cruise-1.0"]
    (near,) = analyze(dataclasses.replace(cfg.vehicle, cg_offset=edge * (1 - 1e-6)), [cruise])
    loop = near.closed_loop
    assert loop["verdict"] == "inconclusive"
    cond = loop["conditioning"]
    assert cond["hidden_growth"] > RATE_RTOL * cond["rate_scale"] > 0
    assert any(n.startswith("inconclusive: ill-conditioned: a growth of up to") for n in loop["notes"])
    (away,) = analyze(dataclasses.replace(cfg.vehicle, cg_offset=0.99 * edge), [cruise])
    assert away.closed_loop["verdict"] == far and "conditioning" not in away.closed_loop
