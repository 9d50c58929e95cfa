"""Thresholds (vehstab.pipeline.boundary) against Leonard's closed forms, on random vehicles."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vehstab import AxialMotion, Vehicle, classify
from vehstab.pipeline.boundary import thresholds
from vehstab.physics.mass_properties import mass_properties
from vehstab.stability.ideal.layer import TABLE as IDEAL
from vehstab.stability.verdicts import Verdict

NONE = np.array([np.nan])
RTOL = 1e-8


def _one(result):
    (row,) = result
    return row


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


# The theorems are checked on many random vehicles at once: each vehicle is a row (a value
# of the second parameter q, its index) of one batched solve, with the solved parameter
# in units of the closed form's critical value, so that one bracket [0.2, 3] (or [0.05, 3])
# holds every row.  One solve of 40 rows costs about what one row did alone, where a
# hypothesis run of 25 single-row examples took 23 to 53 s.  The draws are seeded, and the
# corners of each range are among them.
VEHICLES = 40


def _draws(seed: int, *ranges: tuple[float, float]) -> np.ndarray:
    """(VEHICLES, len(ranges)) values: every corner of the box first, then uniform draws."""
    lows, highs = np.array(ranges).T
    corners = np.array(np.meshgrid(*[[0.0, 1.0]] * len(ranges), indexing="ij")).reshape(len(ranges), -1).T
    u = np.vstack([corners, np.random.default_rng(seed).uniform(size=(VEHICLES - len(corners), len(ranges)))])
    return lows + u[:VEHICLES] * (highs - lows)


def _solve_rows(vehicles: Vehicle, motion, lo: float, hi: float):
    """The thresholds of ``motion(p, rows)`` for p in [lo, hi], one list per vehicle (row)."""
    rows = np.arange(vehicles.semiaxes.shape[0], dtype=float)

    def build(p, q):
        k = q.astype(int)
        v = dataclasses.replace(vehicles, semiaxes=vehicles.semiaxes[k],
                                cg_offset=np.broadcast_to(vehicles.cg_offset, rows.shape)[k])
        return v, motion(p, k)
    return thresholds(build, lo, hi, rows)


@pytest.mark.slow
def test_theorem2_pitch_threshold_in_speed() -> None:
    """Along the intermediate axis b2 (a1 > a2 > a3) the stable range ends where
    (1/m2 - 1/m3) P2^2 = m g l (physics.md).  The CG is inside the hull (l = fl a3)."""
    a1, r2, r3, fl = _draws(2, (0.5, 3.0), (0.3, 0.9), (0.2, 0.9), (0.02, 0.5)).T
    semiaxes = np.stack([a1, a1 * r2, a1 * r2 * r3], axis=-1)
    vehicles = Vehicle(semiaxes=semiaxes, cg_offset=fl * semiaxes[:, 2])
    mp = mass_properties(vehicles)
    m2, m3 = mp.mass_diag[:, 1], mp.mass_diag[:, 2]
    u_star = np.sqrt(mp.mgl / ((1 / m2 - 1 / m3) * m2**2))
    found = _solve_rows(vehicles, lambda p, k: AxialMotion("x", 1, p * u_star[k]), 0.05, 3.0)
    for k, row in enumerate(found):
        (t,) = row
        assert (t.below.value, t.above.value) == ("lyapunov_stable", "unstable"), k
        assert rel(t.value, 1.0) < RTOL and rel(t.closed_form, 1.0) < RTOL, k
        assert t.theorem == "leonard1997-theorem2"
        # The identity at the threshold itself.
        p2 = m2[k] * t.value * u_star[k]
        assert rel((1 / m2[k] - 1 / m3[k]) * p2**2, float(mp.mgl[k])) < RTOL


@pytest.mark.slow
def test_theorem1_critical_spin() -> None:
    a, ratio, speed = _draws(1, (0.1, 1.0), (1.5, 8.0), (0.2, 3.0)).T
    vehicles = Vehicle(semiaxes=np.stack([a, a, a * ratio], axis=-1))
    mp = mass_properties(vehicles)
    m1, m3 = mp.mass_diag[:, 0], mp.mass_diag[:, 2]
    i1, i3 = mp.inertia_diag[:, 0], mp.inertia_diag[:, 2]
    w_star = 2 * m3 * speed * np.sqrt(i1 * (1 / m3 - 1 / m1)) / i3
    found = _solve_rows(vehicles, lambda p, k: AxialMotion("x", 2, speed[k], p * w_star[k]), 0.2, 3.0)
    for k, row in enumerate(found):
        (t,) = row
        assert (t.below.value, t.above.value) == ("unstable", "lyapunov_stable"), k
        assert rel(t.value, 1.0) < RTOL and rel(t.closed_form, 1.0) < RTOL, k


@pytest.mark.slow
def test_theorem3_spin_and_speed_thresholds() -> None:
    a, ratio, l, speed = _draws(3, (0.1, 0.5), (2.0, 6.0), (0.002, 0.05), (0.8, 2.0)).T
    vehicles = Vehicle(semiaxes=np.stack([a, a, a * ratio], axis=-1), cg_offset=l)
    mp = mass_properties(vehicles)
    m1, m3 = mp.mass_diag[:, 0], mp.mass_diag[:, 2]
    i3 = mp.inertia_diag[:, 2]
    i_eff = 1.0 / mp.inv_a[:, 0, 0]
    munk = (1 / m3 - 1 / m1) * (m3 * speed) ** 2
    u_ec = np.sqrt(mp.mgl / ((1 / m3 - 1 / m1) * m3**2))
    spun = munk > mp.mgl * 1.5                        # the others are stable without spin
    assert spun.sum() >= 10
    w_star = np.sqrt(4 * i_eff * np.maximum(munk - mp.mgl, 0.0)) / i3
    found = _solve_rows(vehicles, lambda p, k: AxialMotion("x", 2, speed[k], p * w_star[k]), 0.2, 3.0)
    for k in np.flatnonzero(spun):
        (t,) = found[k]
        assert (t.below.value, t.above.value) == ("unstable", "spectrally_stable"), k
        assert rel(t.value, 1.0) < RTOL and rel(t.closed_form, 1.0) < RTOL, k
    # Without spin, the energy-Casimir and spectral boundaries coincide at u_ec.
    found = _solve_rows(vehicles, lambda p, k: AxialMotion("x", 2, p * u_ec[k], 0.0), 0.2, 3.0)
    for k, row in enumerate(found):
        (t0,) = row
        assert (t0.below.value, t0.above.value) == ("lyapunov_stable", "unstable"), k
        assert rel(t0.value, 1.0) < RTOL, k


@pytest.mark.slow
def test_critical_cg_offset_traced_over_speed() -> None:
    """The boundary curve of the paper's figures: critical l as a function of speed."""
    base = Vehicle(semiaxes=(1.0, 0.5, 0.3), cg_offset=0.05)
    speeds = np.array([0.5, 1.0, 1.5, 2.0])
    rows = thresholds(lambda p, q: (dataclasses.replace(base, cg_offset=p), AxialMotion("x", 1, q)),
                      1e-4, 0.3, speeds)
    mp = mass_properties(base)
    m1, m2, m3 = mp.mass_diag
    for u, row in zip(speeds, rows):
        (t,) = row
        l_star = (1 / m2 - 1 / m3) * (m2 * u) ** 2 / (float(mp.mass) * 9.81)
        assert rel(t.value, l_star) < RTOL
        assert (t.below.value, t.above.value) == ("unstable", "lyapunov_stable")


def test_no_threshold_in_range() -> None:
    vehicle = Vehicle(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02)
    assert _one(thresholds(lambda p, q: (vehicle, AxialMotion("x", 0, p)), 0.1, 3.0, NONE)) == []


def test_remus_pitch_threshold_is_reported_with_its_theorem() -> None:
    """REMUS cruising is unstable at every speed (yaw), so no verdict change occurs even
    though the pitch condition flips at 0.6355 m/s: the boundary is a verdict change."""
    vehicle = Vehicle(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02)
    batch = classify(vehicle, AxialMotion("x", 0, np.array([0.6, 0.7])))
    assert list(batch.ideal.closed_form.holds[:, 2]) == [True, False]
    assert list(batch.verdict) == [0, 0]


# --- the command line -------------------------------------------------------------------

import json as _json                      # noqa: E402
from pathlib import Path                  # noqa: E402

from typer.testing import CliRunner       # noqa: E402

from vehstab.cli.app import app           # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TRIAXIAL = str(ROOT / "configs" / "triaxial_intermediate.yaml")
runner = CliRunner()


@pytest.mark.slow
def test_cli_json_thresholds_schema() -> None:
    res = runner.invoke(app, ["boundary", TRIAXIAL, "-e", "sway-slow", "--solve", "speed", "-f", "json"])
    assert res.exit_code == 0, res.output
    doc = _json.loads(res.stdout)
    assert doc["schema_version"] == 1 and doc["over"] is None
    (t,) = doc["thresholds"]
    assert set(t) >= {"value", "below", "above", "closed_form", "difference"}
    assert (t["below"], t["above"]) == ("lyapunov_stable", "unstable")
    assert abs(t["difference"]) < 1e-8 * t["value"]


@pytest.mark.slow
def test_cli_over_gives_one_list_per_value_and_a_plot(tmp_path: Path) -> None:
    png = tmp_path / "curve.png"
    res = runner.invoke(app, ["boundary", TRIAXIAL, "-e", "sway-slow", "--solve", "cg_offset", "--within",
                              "0.001:0.3", "--over", "speed=0.5:1.5:3", "-f", "json", "--plot", str(png)])
    assert res.exit_code == 0, res.output
    doc = _json.loads(res.stdout)
    assert doc["over"]["values"] == [0.5, 1.0, 1.5]
    assert [len(row) for row in doc["thresholds"]] == [1, 1, 1]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_cli_no_threshold_says_so_and_exits_0() -> None:
    res = runner.invoke(app, ["boundary", TRIAXIAL, "-e", "sway-slow", "--solve", "speed", "--within", "0.1:0.5",
                              "-f", "json"])
    assert res.exit_code == 0
    doc = _json.loads(res.stdout)
    assert doc["thresholds"] == [] and "no verdict change" in doc["notes"][0]
    assert "no verdict change" in res.stderr


@pytest.mark.slow
def test_cli_csv_has_a_header() -> None:
    res = runner.invoke(app, ["boundary", TRIAXIAL, "-e", "sway-slow", "--solve", "speed", "-f", "csv"])
    lines = res.stdout.splitlines()
    assert lines[0].startswith("value,below,above,closed_form,difference") and len(lines) == 2


@pytest.mark.parametrize("args, needle", [
    (["--solve", "sped"], "did you mean 'speed'"),
    (["--solve", "speed", "--within", "3:1"], "LO < HI"),
    (["--solve", "speed", "--within", "a:b"], "LO:HI"),
    (["--solve", "speed", "--plot", "x.png"], "--over"),
    (["--solve", "speed", "--over", "speed=0:1:3"], "must differ"),
    (["--solve", "fluid_density", "--within", "-1:2000"], "> 0"),
])
def test_cli_usage_errors_exit_2(args: list[str], needle: str) -> None:
    res = runner.invoke(app, ["boundary", TRIAXIAL, "-e", "sway-slow", *args])
    assert res.exit_code == 2, res.output
    assert needle in res.stderr and res.stdout == ""


# --- where the model stops being physical ---------------------------------------------

NONPHYSICAL = "non-physical: kinetic energy not positive definite"
REMUS_CFG = str(ROOT / "configs" / "remus100.yaml")


def _critical_cg_offset(vehicle: Vehicle) -> float:
    """(m l)^2 = min(I1 m2, I2 m1): where [[J, D], [D^T, M]] stops being positive definite
    for an inertia that does not depend on l (the uniform default)."""
    mp = mass_properties(vehicle)
    (i1, i2, _), (m1, m2, _) = mp.inertia_diag, mp.mass_diag
    return float(np.sqrt(min(i1 * m2, i2 * m1)) / mp.mass)


@pytest.mark.parametrize("speed", [0.5, 1.0, 1.5])
def test_kinetic_energy_edge_is_non_physical_not_no_equilibrium(speed: float) -> None:
    vehicle = Vehicle(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02)
    build = lambda p, q: (dataclasses.replace(vehicle, cg_offset=p), AxialMotion("x", 0, speed))  # noqa: E731
    (t,) = _one(thresholds(build, 0.001, 0.5, NONE))
    assert (t.below, t.above) == (Verdict.UNSTABLE, None)
    assert (t.below_error, t.above_error) == (None, NONPHYSICAL)
    # The edge itself, not the edge of the sliver next to it where the diverging spectrum
    # swamps the growth tolerance: it does not depend on the speed.
    assert t.value == pytest.approx(_critical_cg_offset(vehicle), rel=1e-8)


def test_no_equilibrium_is_still_called_so() -> None:
    """Oblique motion at 45 degrees: gravity balances the Munk moment only below
    U = sqrt(2 m g l / |m1 - m3|) (physics.md); beyond it there is no equilibrium."""
    from vehstab.physics.equilibria import ObliqueMotion

    vehicle = Vehicle(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02)
    mp = mass_properties(vehicle)
    u_max = float(np.sqrt(2 * float(mp.mgl) / abs(mp.mass_diag[0] - mp.mass_diag[2])))
    (t,) = _one(thresholds(lambda p, q: (vehicle, ObliqueMotion("o", 0, p, 45.0)), 0.5 * u_max, 1.5 * u_max, NONE))
    assert t.above is None and t.above_error == "no equilibrium" and t.below_error is None
    assert t.value == pytest.approx(u_max, rel=1e-6)


def test_cli_names_the_non_physical_side_and_its_fix() -> None:
    args = ["boundary", REMUS_CFG, "-e", "cruise-1.0", "--solve", "cg_offset", "--within", "0.001:0.5"]
    table = runner.invoke(app, args)
    assert table.exit_code == 0, table.output
    assert f"unstable → {NONPHYSICAL}" in table.stdout and "no equilibrium" not in table.stdout
    res = runner.invoke(app, [*args, "-f", "json"])
    doc = _json.loads(res.stdout)
    (t,) = doc["thresholds"]
    assert t["above"] is None and t["above_error"] == NONPHYSICAL
    (note,) = doc["notes"]
    assert NONPHYSICAL in note and "fix: an explicit inertia that includes m l^2 about b1 and b2" in note
    assert f"above {t['value']:.4g} m" in note


# Independent high-precision growth rates of REMUS cruising at 1 m/s, l = l* (1 - eps):
# Leonard's 9-D field rebuilt in mpmath at 60 digits from the same I_i, m_i and m, its
# Jacobian by central differences (step 1e-25), eigenvalues by mpmath.eig.  The yaw
# divergence does not notice the edge; the roll frequency diverges, ~10.7 eps^-1/2 rad/s.
EDGE_GROWTH = {1e-3: 1.4163778897229, 3e-5: 1.4163723682999, 1e-5: 1.41637225445581,
               1e-6: 1.41637220322596, 1e-8: 1.41637219759068}


def test_edge_growth_references_are_recomputed_in_mpmath() -> None:
    """EDGE_GROWTH from the 9-D field in mpmath at 60 digits (tests/test_dissipative_edge.py's
    reference builder, without forces)."""
    mpmath = pytest.importorskip("mpmath")
    from test_dissipative_edge import SPEED, _reference_spectrum

    assert SPEED == 1.0
    vehicle = Vehicle(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02)
    edge = _critical_cg_offset(vehicle)
    with mpmath.workdps(60):
        for eps, growth in EDGE_GROWTH.items():
            ref = _reference_spectrum(mpmath, vehicle, float(edge * (1 - eps)))
            assert float(mpmath.re(ref[0])) == pytest.approx(growth, rel=1e-10)


@pytest.mark.parametrize("fast", [False, True], ids=["general", "fast"])
def test_growth_next_to_the_kinetic_energy_edge_is_not_swamped(fast: bool) -> None:
    """Just inside l* the inverse inertia diverges, and ||Z^T L Z||_F ~ (l* - l)^-1 with
    it; growth_rtol * ||Z^T L Z||_F passed 1.4 1/s at l* - l = 2e-6 m, and a sliver of
    points next to the edge came out spectrally_stable.  The yaw growth is simple and
    well conditioned there, and is certain by its own condition number."""
    vehicle = Vehicle(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02)
    edge = _critical_cg_offset(vehicle)
    eps = np.array(sorted(EDGE_GROWTH, reverse=True))
    fine = np.linspace(0.0838, 0.08387379, 400)                  # the sweep that showed it
    cg = np.concatenate([edge * (1 - eps), fine])
    batch = classify(dataclasses.replace(vehicle, cg_offset=cg), AxialMotion("x", 0, 1.0), fast=fast)
    assert np.all(batch.error_code == -1)
    unstable = IDEAL.code(Verdict.UNSTABLE)
    assert np.all(batch.verdict == unstable), cg[batch.verdict != unstable]
    np.testing.assert_allclose(batch.growth_rate[:eps.size], [EDGE_GROWTH[e] for e in eps], rtol=1e-8)


# --------------------------------------------------------------------------- issue 27, item 8

def _psi_thresholds(*within: str) -> list[dict]:
    import json

    from tests.test_reliability import invoke

    res = invoke("boundary", str(Path(__file__).parents[1] / "configs" / "remus100_autopilot.yaml"), "-e",
                 "cruise-1.0", "--solve", "control.gains.rudder.psi", "--within", *within, "-f", "json")
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)["thresholds"]


@pytest.mark.slow
@pytest.mark.parametrize("within", [("0:1e6", "--samples", "21"), ("0.01:1e6",)], ids=["coarse", "lo-near"])
def test_thresholds_lie_inside_within_and_are_found(within: tuple[str, ...]) -> None:
    """Issue 27: with a sample step over both changes of the rudder's psi (unstable ->
    asymptotically stable at 0.0132, -> inconclusive at 32292), boundary reported one
    change 'unstable -> inconclusive'; with --within 0.01:1e6 it put 0.0132 on the end
    0.01 ('endpoint'), a tolerance of 1e-8 of the whole span.  Both are found now, inside
    --within, each to its own tolerance."""
    found = _psi_thresholds(*within)
    lo, hi = (float(x) for x in within[0].split(":"))
    assert [(t["below"], t["above"]) for t in found] == [("unstable", "asymptotically_stable"),
                                                         ("asymptotically_stable", "inconclusive")]
    assert all(lo <= t["value"] <= hi and t["method"] != "endpoint" for t in found)
    assert found[0]["value"] == pytest.approx(0.013206, rel=1e-4)
    assert found[1]["value"] == pytest.approx(32292.556, rel=1e-7)


def test_a_wide_bracket_is_bisected_to_the_threshold_s_own_tolerance() -> None:
    """The bisection of a bracket [1, 5e27] (a sample step of --within 1:1e30) stops at
    rtol of the threshold, not of the bracket's end: 32292 to 1e-9 of itself, where one
    pass stopped within 5e18 and the end snap then reported 0 outside --within."""
    from vehstab.pipeline.boundary import _bisect_relative

    root = np.array([32292.556, 7.0])
    a, b = np.array([1.0, 0.0]), np.array([5e27, 8.0])

    def side_of(k):
        return lambda p, q: p < root[k]
    values, atol = _bisect_relative(side_of, a, b, np.zeros(2), 1e-9 * np.maximum(np.abs(a), np.abs(b)), 1e-9, 1e-15)
    np.testing.assert_allclose(values, root, rtol=2e-9)
    assert np.all(atol <= 2e-9 * root)


@pytest.mark.slow
def test_a_closed_loop_threshold_says_how_and_which_mode_crosses() -> None:
    """Used to: closed-loop thresholds had mechanism null.  The critical heading gain of
    the shipped autopilot at 1 m/s is a Hopf crossing: checked against the closed loop's
    own eigenvalues at that gain, from the linear model linearize exports, where a pair
    sits on the imaginary axis at the frequency the mechanism names.  The crossing mode is
    the heading PI loop's psi-int_psi oscillation (heading holds the largest participation,
    by 0.05 %), and the rudder loop carries it: scaling the rudder's gains moves the pair,
    scaling the stern's barely does (finite differences of linearize's A)."""
    from vehstab.config import load_config
    from vehstab.pipeline.linearize import linear_system

    args = ["boundary", str(ROOT / "configs" / "remus100_autopilot.yaml"), "-e", "cruise-1.0", "--solve",
            "control.gains.rudder.psi", "--within", "0:1", "-f", "json"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    (t,) = _json.loads(res.stdout)["thresholds"]
    assert (t["below"], t["above"], t["mechanism"]) == ("unstable", "asymptotically_stable", "hopf")
    assert [(m["label"], m["loop"]) for m in t["colliding_modes"]] == [("heading", "rudder")]
    cfg = load_config(ROOT / "configs" / "remus100_autopilot.yaml")
    control = cfg.vehicle.control
    gains = tuple(dataclasses.replace(g, value=t["value"]) if (g.actuator, g.signal) == (0, "psi") else g
                  for g in control.gains)
    vehicle = dataclasses.replace(cfg.vehicle, control=dataclasses.replace(control, gains=gains))
    motion = next(m for m in cfg.motions if m.name == "cruise-1.0")
    eig = np.linalg.eigvals(np.array(linear_system(vehicle, motion).to_dict()["A"]))
    on_axis = eig[np.argmin(np.abs(eig.real) + 1e3 * (np.abs(eig.imag) < 1e-6))]
    assert abs(on_axis.real) < 1e-6 and t["collision_frequency"] == pytest.approx(abs(on_axis.imag), rel=1e-6)
    shift = {}
    for actuator in (0, 1):
        scaled = tuple(dataclasses.replace(g, value=g.value * 1.01) if g.actuator == actuator else g for g in gains)
        at = dataclasses.replace(vehicle, control=dataclasses.replace(control, gains=scaled))
        moved = np.linalg.eigvals(np.array(linear_system(at, motion).to_dict()["A"]))
        shift[actuator] = float(np.min(np.abs(moved - on_axis)))
    assert shift[0] > 10 * shift[1]


@pytest.mark.slow
def test_a_fin_area_threshold_is_a_divergence_of_sway() -> None:
    """The rudder-area threshold of the finned REMUS is the root of det(-L) (a real
    eigenvalue through zero): the mechanism says divergence, of the sway mode."""
    res = runner.invoke(app, ["boundary", str(ROOT / "configs" / "remus100_finned.yaml"), "-e", "cruise-1.0",
                              "--solve", "hydrodynamics.fins.0.area", "-f", "json"])
    assert res.exit_code == 0, res.output
    (t,) = _json.loads(res.stdout)["thresholds"]
    assert t["theorem"] == "zero-root-cruise-b1" and t["mechanism"] == "divergence"
    assert [m["label"] for m in t["colliding_modes"]] == ["sway"] and t["collision_frequency"] == 0.0


@pytest.mark.slow
def test_a_tolerance_band_at_a_degenerate_end_is_not_a_threshold() -> None:
    """Used to: --solve speed on the autopilot reported first 1.2e-7 m/s (inconclusive ->
    unstable), where the closed loop's growth rate, 0 at U = 0 (no fin force without flow),
    passes its tolerance.  Now the first threshold is the useful one, 0.4614 m/s, and a note
    says what the band at U = 0 is."""
    res = runner.invoke(app, ["boundary", str(ROOT / "configs" / "remus100_autopilot.yaml"), "-e", "cruise-1.0",
                              "--solve", "speed", "-f", "json"])
    assert res.exit_code == 0, res.output
    doc = _json.loads(res.stdout)
    (t,) = doc["thresholds"]
    assert (t["below"], t["above"]) == ("unstable", "asymptotically_stable")
    assert t["value"] == pytest.approx(0.4613842, rel=1e-6)
    (note,) = doc["notes"]
    assert note.startswith("speed from 0 to 1.207e-07 m/s is inconclusive and then unstable, which is not a threshold")
    # The band is the tolerance's: just past its end the growth rate is a few times it.
    from vehstab.config import load_config
    from vehstab.pipeline.analysis import classify

    cfg = load_config(ROOT / "configs" / "remus100_autopilot.yaml")
    batch = classify(cfg.vehicle, AxialMotion("c", 0, np.array([0.0, 2.4e-7])))
    spectrum = batch.layers["closed_loop"].spectrum
    assert spectrum.growth_rate[0] == 0.0 and spectrum.growth_rate[1] > spectrum.growth_tol[1]
