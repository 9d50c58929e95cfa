"""Numerical edge cases and properties of the classifier, through the Python API and the CLI.

* degenerate shapes: the sphere, two equal semiaxes, and their 1e-12 perturbations;
* extreme aspect ratios (1:1e4 both ways), zero and tiny parameters (cg_offset = +-1e-15);
* points exactly on a theorem's boundary, and 1e-13 either side of it;
* Froude scale invariance over six decades;
* no NaN in any result, for random valid inputs;
* hypothesis: random valid configs through ``vehstab analyze -f json``, random mutations of
  the example configs, and agreement with the closed forms away from their boundaries.

Decisions recorded here (what is physically defensible, checked against the output):

* A translating sphere, and a bottom-heavy sphere translating horizontally, are boundary
  cases: ``inconclusive``, with a note saying so, for a2 = a1 exactly and a2 = a1(1 +- 1e-12).
* cg_offset = +-1e-15 m selects the 9-D model; at rest the righting (or tipping) moment is
  ~1e-15 relative, so the margin (~1e-15) is below margin_tol = 1e-10 and the growth
  (~sqrt(1e-15)) below growth_tol: ``inconclusive`` for both signs.  Not ``lyapunov_stable``
  (that needs a margin above 1e-10) and not ``unstable`` (no growth above tolerance).
* At the spectral boundary of Theorem 3 the numerics report ``spectrally_stable`` on both
  sides and on it (the margin stays clearly negative, so the verdict rule cannot give
  ``inconclusive``; test_theorems.py records the same).  What matters here is that it is
  not a coin flip.

Known bugs are ``xfail(strict=True)`` with the correct expectation in the assertion.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
import typer
import typer.testing
from typer.testing import CliRunner

from vehstab import AxialMotion, Vehicle, analyze
from vehstab.cli.app import app
from vehstab.physics.added_mass import lamb_coefficients
from vehstab.physics.mass_properties import mass_properties

ROOT = Path(__file__).resolve().parent.parent
CONFIG_FILES = sorted((ROOT / "configs").glob("*.yaml"))
VERDICTS = ("lyapunov_stable", "spectrally_stable", "unstable", "inconclusive")


class _BuiltOnce(CliRunner):
    """typer's CliRunner turns the app into its click command at every invoke (about 23 ms,
    a third of a small analysis); the two CLI fuzz tests invoke it 300 times, so this one
    builds the command once.  From the command's ``main`` on (parsing, the one-line usage
    errors, the exit codes) everything runs as ``vehstab``'s entry point runs it."""

    command = None

    def invoke(self, app, *args, **kwargs):                      # type: ignore[override]
        build = getattr(typer.testing, "_get_command", None)     # typer's own name for it
        if build is None:                                        # another typer: built each time
            return super().invoke(app, *args, **kwargs)
        if type(self).command is None:
            type(self).command = typer.main.get_command(app)
        typer.testing._get_command = lambda _: type(self).command
        try:
            return super().invoke(app, *args, **kwargs)
        finally:
            typer.testing._get_command = build


runner = _BuiltOnce()


def results(vehicle: Vehicle, motions: list[AxialMotion]) -> list[dict]:
    """to_dict() of every motion, checked to be strict JSON (no NaN, no infinity)."""
    out = [r.to_dict() for r in analyze(vehicle, motions)]
    json.dumps(out, allow_nan=False)
    return out


def one(vehicle: Vehicle, motion: AxialMotion) -> dict:
    (d,) = results(vehicle, [motion])
    return d


def axial(axis: int, speed: float = 0.0, spin: float = 0.0, name: str = "m") -> AxialMotion:
    return AxialMotion(name, axis, speed, spin)


def assert_evidence(d: dict) -> None:
    """Every verdict carries the evidence README ("What each verdict means") promises."""
    assert d["error"] is None, d["error"]
    assert d["verdict"] in VERDICTS
    assert isinstance(d["growth_rate"], float) and isinstance(d["growth_tol"], float)
    ec = d["energy_casimir"]
    assert isinstance(ec["note"], str) and ec["note"]
    if d["verdict"] == "unstable":
        assert d["growth_rate"] > d["growth_tol"]
    else:
        assert d["growth_rate"] <= d["growth_tol"]
    if d["verdict"] == "lyapunov_stable":
        assert ec["certified"] is True
    if d["verdict"] == "inconclusive":
        assert ec["margin"] is not None and abs(ec["margin"]) <= 1e-10


def near_boundary(theorem: dict, rtol: float = 1e-6) -> bool:
    return any(abs(c["lhs"] - c["rhs"]) <= rtol * max(abs(c["lhs"]), abs(c["rhs"])) for c in theorem["conditions"])


def assert_matches_closed_form(d: dict) -> None:
    """Where a theorem applies and no condition is within 1e-6 of equality, it must agree."""
    th = d["theorem"]
    if th is None or near_boundary(th):
        return
    assert d["verdict"] == th["verdict"], (d["name"], d["verdict"], th)
    assert th["agrees"] is True


# ----------------------------------------------------------------------------- the sphere


SPHERE = (0.5, 0.5, 0.5)


def test_sphere_at_rest_is_stable_and_translation_is_a_boundary() -> None:
    vehicle = Vehicle(semiaxes=SPHERE)
    rest, *moving = results(vehicle, [axial(0, name="rest")] + [axial(k, 1.0, name=f"b{k + 1}") for k in range(3)])
    assert rest["verdict"] == "lyapunov_stable" and rest["model"] == "kirchhoff-6"
    assert rest["energy_casimir"]["certified"] is True
    for d in moving:
        assert d["verdict"] == "inconclusive", d["name"]
        assert_evidence(d)
        assert any("boundary case" in n for n in d["notes"]), d["notes"]
        assert d["theorem"]["verdict"] == "inconclusive" and d["theorem"]["agrees"] is True


def test_spinning_sphere_translating_is_certified() -> None:
    """The screw motion: Theorem 1 with m3 = m1, any spin suffices."""
    d = one(Vehicle(semiaxes=SPHERE), axial(2, 1.0, 1.0))
    assert d["verdict"] == "lyapunov_stable" and d["theorem"]["verdict"] == "lyapunov_stable"


@pytest.mark.parametrize("factor", [1.0, 1 + 1e-12, 1 - 1e-12], ids=["exact", "plus1e-12", "minus1e-12"])
def test_bottom_heavy_sphere(factor: float) -> None:
    vehicle = Vehicle(semiaxes=(0.5, 0.5 * factor, 0.5), cg_offset=0.01)
    rest, surge, sway, rise = results(vehicle, [axial(0, name="rest"), axial(0, 1.0, name="surge"),
                                                axial(1, 1.0, name="sway"), axial(2, 1.0, 3.0, name="rise")])
    assert rest["verdict"] == "lyapunov_stable" and rest["model"] == "leonard-9"
    # m1 = m2 (to 1e-12 < symmetry and theorem tolerances): Theorem 2's yaw condition
    # m_k > m_j holds with equality, a boundary whichever side of 1 the factor is.
    for d in (surge, sway):
        assert d["verdict"] == "inconclusive", (factor, d["name"], d["energy_casimir"]["margin"])
        assert d["theorem"]["id"].endswith("theorem2") and d["theorem"]["verdict"] == "inconclusive"
        assert any("boundary" in n for n in d["notes"])
    assert rise["verdict"] == "lyapunov_stable"          # Theorem 3: m3 = m1, so any speed


def _sphere_like_theorem_checks() -> list[dict]:
    out = []
    for factor in (1 + 1e-12, 1 - 1e-12):
        out.append(one(Vehicle(semiaxes=(0.5, 0.5 * factor, 0.5)), axial(0, 1.0)))
    for cg in (1e-15, -1e-15):
        out.append(one(Vehicle(semiaxes=(0.8, 0.095, 0.095), cg_offset=cg), axial(1, 1.0)))
    return out


def test_theorem_cross_check_is_continuous_at_degenerate_points() -> None:
    """Regression: the closed form's equality test was relative, |lhs-rhs| <= rtol max(|lhs|,
    |rhs|), and never fired against an exact 0, so a sphere with a2 = a1(1 -+ 1e-12) moving
    along b1 got closed form unstable / lyapunov_stable (agrees: false), and so did m g l vs
    0 at cg_offset = +-1e-15."""
    for d in _sphere_like_theorem_checks():
        assert d["verdict"] == "inconclusive"                       # the numerics are right
        assert d["theorem"]["verdict"] == "inconclusive", d["theorem"]
        assert d["theorem"]["agrees"] is True


def test_numerics_are_inconclusive_at_degenerate_points() -> None:
    """The part of the check above that holds: the numeric verdict itself is continuous."""
    for d in _sphere_like_theorem_checks():
        assert d["verdict"] == "inconclusive"
        assert_evidence(d)


# ----------------------------------------------------------------------------- two equal semiaxes


EQUAL_AXES = {
    # name: (vehicle keywords, index of the semiaxis to perturb, motions)
    "theorem1-prolate": (dict(semiaxes=(0.2, 0.2, 0.8)), 0,
                         [axial(2, 1.0, 0.0), axial(2, 1.0, 20.0), axial(2, 1.0, 60.0), axial(0, 0.5)]),
    "theorem1-oblate": (dict(semiaxes=(0.6, 0.6, 0.2)), 1, [axial(2, 1.0, 0.0), axial(2, 1.0, 5.0), axial(0)]),
    "theorem2-remus": (dict(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02), 2,
                       [axial(0), axial(0, 0.5), axial(0, 1.5), axial(1, 0.3)]),
    "theorem3-riser": (dict(semiaxes=(0.15, 0.15, 0.6), cg_offset=0.01), 0,
                       [axial(2, 0.3), axial(2, 1.0), axial(2, 1.0, 30.0), axial(2, 1.0, 60.0), axial(2, -1.0, 60.0)]),
}


@pytest.mark.parametrize("factor", [1 + 1e-12, 1 - 1e-12], ids=["plus1e-12", "minus1e-12"])
@pytest.mark.parametrize("case", list(EQUAL_AXES))
def test_equal_semiaxes_are_continuous(case: str, factor: float) -> None:
    kw, index, motions = EQUAL_AXES[case]
    semi = list(kw["semiaxes"])
    semi[index] *= factor
    base = results(Vehicle(**kw), motions)
    pert = results(Vehicle(**{**kw, "semiaxes": tuple(semi)}), motions)
    for b, p in zip(base, pert):
        assert_evidence(b)
        assert p["verdict"] == b["verdict"], (case, b["speed"], b["spin"])
        assert (p["theorem"] or {}).get("verdict") == (b["theorem"] or {}).get("verdict")
        # Round-off growth rates (stable motions, ~1e-15 1/s) are compared on the scale of
        # the tolerance they were decided against.
        assert p["growth_rate"] == pytest.approx(b["growth_rate"], rel=1e-6, abs=1e-6 * b["growth_tol"])
        bm, pm = b["energy_casimir"]["margin"], p["energy_casimir"]["margin"]
        assert (bm is None) == (pm is None)
        if bm is not None:
            # A margin that is itself round-off (a boundary) moves by O(perturbation):
            # Lipschitz, and 10x below margin_tol, so it cannot flip a verdict.
            assert pm == pytest.approx(bm, rel=1e-6, abs=1e-11)
        assert p["energy_casimir"]["conserved"] == b["energy_casimir"]["conserved"]


# ----------------------------------------------------------------------------- aspect ratios


SHAPES = {
    # a horizontal needle along b1 / b2, a vertical needle, discs on edge and flat, triaxial
    "prolate-b1": lambda r: (1.0, 1 / r, 1 / r),
    "prolate-b2": lambda r: (1 / r, 1.0, 1 / r),
    "prolate-b3": lambda r: (1 / r, 1 / r, 1.0),
    "oblate-b1": lambda r: (1 / r, 1.0, 1.0),
    "oblate-b3": lambda r: (1.0, 1.0, 1 / r),
    "triaxial": lambda r: (1.0, r**-0.5, 1 / r),
}
# Regression: a horizontal needle (aspect >= ~1:300) with a CG offset used to get
# growth_tol = 1e-6 ||Z^T L Z||_F dominated by the huge, non-normal roll entries, so surge
# along the long axis (Theorem 2: unstable, 0.56 1/s) came out spectrally_stable.
ASPECT_CASES = []
for _shape in SHAPES:
    for _r in (1e2, 1e3, 1e4):
        for _cg in (0.0, 0.1):
            ASPECT_CASES.append(pytest.param(_shape, _r, _cg, id=f"{_shape}-1:{_r:.0e}-cg{_cg}"))


@pytest.mark.parametrize("shape, ratio, cg_fraction", ASPECT_CASES)
def test_extreme_aspect_ratios(shape: str, ratio: float, cg_fraction: float) -> None:
    semi = SHAPES[shape](ratio)
    assert lamb_coefficients(semi).sum() == pytest.approx(2.0, rel=0, abs=1e-12)
    cg = cg_fraction * min(semi)
    vehicle = Vehicle(semiaxes=semi, cg_offset=cg)
    mp = mass_properties(vehicle)
    assert np.all(np.isfinite(mp.mass_diag)) and np.all(mp.mass_diag > 0) and np.all(mp.inertia_diag > 0)
    motions = [axial(0, name="rest"), axial(0, 0.5, name="b1"), axial(1, 0.5, name="b2"), axial(2, 0.5, name="b3"),
               axial(2, 0.5, 10.0, name="b3-spin")]
    if cg == 0:
        motions.append(axial(0, 0.5, 10.0, name="b1-spin"))
    for d in results(vehicle, motions):
        assert_evidence(d)
        assert all(math.isfinite(x) for pair in d["eigenvalues"] for x in pair)
        assert_matches_closed_form(d)


def test_aspect_ratio_scaled_needle_matches_the_unit_one() -> None:
    """[100, 0.01, 0.01] is [1, 1e-4, 1e-4] scaled by 100: same verdicts (cg 0)."""
    motions = [axial(0), axial(0, 1.0), axial(1, 1.0), axial(2, 1.0, 5.0)]
    big = results(Vehicle(semiaxes=(100.0, 0.01, 0.01)), [axial(m.axis, m.speed * 10, m.spin / 10) for m in motions])
    small = results(Vehicle(semiaxes=(1.0, 1e-4, 1e-4)), motions)
    assert [d["verdict"] for d in big] == [d["verdict"] for d in small]


# ----------------------------------------------------------------------------- zero and tiny parameters


ZERO_VEHICLES = {"remus": (0.8, 0.095, 0.095), "triaxial": (1.0, 0.5, 0.3), "sphere": SPHERE, "riser": (0.15, 0.15, 0.6)}


@pytest.mark.parametrize("name", list(ZERO_VEHICLES))
def test_zero_speed_spin_and_offset(name: str) -> None:
    semi = ZERO_VEHICLES[name]
    for cg in (0.0, 0.02, -0.02):
        vehicle = Vehicle(semiaxes=semi, cg_offset=cg)
        rows = results(vehicle, [axial(k, s, w, name=f"{k}{s}{w}") for k in range(3) for s in (0.0, -0.0)
                                 for w in (0.0, -0.0)])
        for d in rows:
            assert_evidence(d)
        # Rest is rest: whatever axis is named and whatever the sign of zero.
        assert len({d["verdict"] for d in rows}) == 1, [d["verdict"] for d in rows]
        expected = {0.0: "lyapunov_stable", 0.02: "lyapunov_stable", -0.02: "unstable"}[cg]
        assert rows[0]["verdict"] == expected
        assert rows[0]["model"] == ("kirchhoff-6" if cg == 0 else "leonard-9")


@pytest.mark.parametrize("cg", [1e-15, -1e-15])
@pytest.mark.parametrize("name", list(ZERO_VEHICLES))
def test_tiny_cg_offset_at_rest_is_inconclusive(name: str, cg: float) -> None:
    d = one(Vehicle(semiaxes=ZERO_VEHICLES[name], cg_offset=cg), axial(0))
    assert d["model"] == "leonard-9"
    assert d["verdict"] == "inconclusive", (d["energy_casimir"]["margin"], d["growth_rate"], d["growth_tol"])
    assert abs(d["energy_casimir"]["margin"]) < 1e-12
    assert_evidence(d)


def test_small_but_resolvable_cg_offset_decides() -> None:
    """The same vehicle 1e-6 m bottom- or top-heavy is no longer a boundary."""
    semi = ZERO_VEHICLES["remus"]
    assert one(Vehicle(semiaxes=semi, cg_offset=1e-6), axial(0))["verdict"] == "lyapunov_stable"
    assert one(Vehicle(semiaxes=semi, cg_offset=-1e-6), axial(0))["verdict"] == "unstable"


def test_signed_zero_spin_about_horizontal_axis_with_cg_offset_is_allowed() -> None:
    d = one(Vehicle(semiaxes=ZERO_VEHICLES["remus"], cg_offset=0.02), axial(0, 1.0, -0.0))
    assert d["verdict"] == "unstable" and d["theorem"]["id"].endswith("theorem2")


# ----------------------------------------------------------------------------- theorem boundaries


def _t2_pitch():
    vehicle = Vehicle(semiaxes=(1.0, 0.5, 0.3), cg_offset=0.05)
    mp = mass_properties(vehicle)
    _, m2, m3 = (float(x) for x in mp.mass_diag)
    u = math.sqrt(float(mp.mgl) / ((1 / m2 - 1 / m3) * m2**2))
    return vehicle, lambda f: axial(1, u * f), ("lyapunov_stable", "unstable")


def _t1_spin():
    vehicle = Vehicle(semiaxes=(0.2, 0.2, 0.8))
    mp = mass_properties(vehicle)
    m1, _, m3 = (float(x) for x in mp.mass_diag)
    i1, _, i3 = (float(x) for x in mp.inertia_diag)
    w = m3 * 1.0 * math.sqrt(4 * i1 * (1 / m3 - 1 / m1)) / i3
    return vehicle, lambda f: axial(2, 1.0, w * f), ("unstable", "lyapunov_stable")


def _t3_energy_casimir_speed():
    vehicle = Vehicle(semiaxes=(0.15, 0.15, 0.6), cg_offset=0.01)
    mp = mass_properties(vehicle)
    m1, _, m3 = (float(x) for x in mp.mass_diag)
    u = math.sqrt(float(mp.mgl) / (1 / m3 - 1 / m1)) / m3
    return vehicle, lambda f: axial(2, u * f), ("lyapunov_stable", "unstable")


def _t3_spectral_spin():
    vehicle = Vehicle(semiaxes=(0.15, 0.15, 0.6), cg_offset=0.01)
    mp = mass_properties(vehicle)
    m1, _, m3 = (float(x) for x in mp.mass_diag)
    i_eff = 1 / float(mp.inv_a[0, 0])
    w = math.sqrt(4 * i_eff * ((1 / m3 - 1 / m1) * m3**2 - float(mp.mgl))) / float(mp.inertia_diag[2])
    return vehicle, lambda f: axial(2, 1.0, w * f), ("unstable", "spectrally_stable")


BOUNDARIES = {"theorem1-spin": _t1_spin, "theorem2-pitch": _t2_pitch, "theorem3-ec-speed": _t3_energy_casimir_speed}


@pytest.mark.parametrize("case", list(BOUNDARIES))
def test_on_the_boundary_is_inconclusive_not_a_coin_flip(case: str) -> None:
    vehicle, motion, (below, above) = BOUNDARIES[case]()
    on = results(vehicle, [motion(f) for f in (1 - 1e-13, 1.0, 1 + 1e-13)])
    for d in on:
        assert d["verdict"] == "inconclusive", (case, d["speed"], d["spin"], d["energy_casimir"]["margin"])
        assert d["theorem"]["verdict"] == "inconclusive" and d["theorem"]["agrees"] is True
        assert any(c["lhs"] == pytest.approx(c["rhs"], rel=1e-11) for c in d["theorem"]["conditions"])
        assert_evidence(d)
    # ... and the test can fail: 1e-6 away, the numerics decide, on the right sides.
    off = results(vehicle, [motion(1 - 1e-6), motion(1 + 1e-6)])
    assert [d["verdict"] for d in off] == [below, above]
    assert [d["theorem"]["verdict"] for d in off] == [below, above]


def test_theorem3_spectral_boundary_is_not_a_coin_flip() -> None:
    vehicle, motion, (below, above) = _t3_spectral_spin()
    on = results(vehicle, [motion(f) for f in (1 - 1e-13, 1.0, 1 + 1e-13)])
    verdicts = {d["verdict"] for d in on}
    assert verdicts == {"spectrally_stable"}, verdicts          # see the module docstring
    for d in on:
        assert d["theorem"]["verdict"] == "inconclusive"
        assert d["growth_rate"] <= d["growth_tol"] and d["energy_casimir"]["margin"] < -1e-3
    off = results(vehicle, [motion(1 - 1e-6), motion(1 + 1e-6)])
    assert [d["verdict"] for d in off] == [below, above]


# ----------------------------------------------------------------------------- Froude scaling


FROUDE = {
    "remus-cruise": (dict(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02),
                     [axial(0), axial(0, 0.5), axial(0, 1.5)]),
    "triaxial-sway": (dict(semiaxes=(1.0, 0.5, 0.3), cg_offset=0.05), [axial(1, 0.5), axial(1, 1.5), axial(0, 0.5)]),
    "rising-spinning": (dict(semiaxes=(0.15, 0.15, 0.6), cg_offset=0.01),
                        [axial(2, 0.3), axial(2, 1.0, 30.0), axial(2, 1.0, 60.0)]),
    "prolate-spin": (dict(semiaxes=(0.2, 0.2, 0.8)), [axial(2, 1.0, 20.0), axial(2, 1.0, 60.0)]),
    "top-heavy-triaxial": (dict(semiaxes=(0.3, 0.35, 1.0), cg_offset=-0.01), [axial(2, 0.5), axial(2, 0.5, 30.0)]),
}


@pytest.mark.parametrize("case", list(FROUDE))
def test_froude_scale_invariance(case: str) -> None:
    kw, motions = FROUDE[case]
    base = results(Vehicle(**kw), motions)
    for s in (1e-3, 1e-2, 0.1, 10.0, 100.0, 1e3):
        root = math.sqrt(s)
        vehicle = Vehicle(**{**kw, "semiaxes": tuple(a * s for a in kw["semiaxes"]),
                             "cg_offset": kw.get("cg_offset", 0.0) * s})
        scaled = results(vehicle, [axial(m.axis, m.speed * root, m.spin / root) for m in motions])
        for b, d in zip(base, scaled):
            assert d["verdict"] == b["verdict"], (case, s, b["speed"], b["spin"])
            assert d["growth_rate"] * root == pytest.approx(b["growth_rate"], rel=1e-8, abs=1e-6 * b["growth_tol"])
            assert d["growth_tol"] * root == pytest.approx(b["growth_tol"], rel=1e-8)
            bm, dm = b["energy_casimir"]["margin"], d["energy_casimir"]["margin"]
            assert (bm is None) == (dm is None)
            if bm is not None:
                assert dm == pytest.approx(bm, rel=1e-6, abs=1e-14)
            assert (d["theorem"] or {}).get("verdict") == (b["theorem"] or {}).get("verdict")


def test_froude_cases_cover_every_verdict() -> None:
    verdicts = {d["verdict"] for kw, motions in FROUDE.values() for d in results(Vehicle(**kw), motions)}
    assert verdicts == {"lyapunov_stable", "spectrally_stable", "unstable"}


# ----------------------------------------------------------------------------- no NaN, random inputs


def _physical_vehicles():
    """Vehicles in a sane domain: semiaxes 0.01-10 m, |l| <= a_min / 2 (so J_CB >= m l^2)."""
    semi = st.tuples(*[st.floats(0.01, 10.0) for _ in range(3)])
    return st.builds(lambda a, rho, f, zero: Vehicle(semiaxes=a, fluid_density=rho,
                                                     cg_offset=0.0 if zero else f * min(a) / 2),
                     semi, st.floats(500.0, 2000.0), _signed(0.01, 1.0), st.booleans())


def _signed(lo: float, hi: float):
    """0, or a magnitude in [lo, hi] of either sign (not the subnormal crumbs between: see
    test_creeping_motion_along_the_long_axis_is_not_certified)."""
    return st.one_of(st.just(0.0), st.builds(lambda x, neg: -x if neg else x, st.floats(lo, hi), st.booleans()))


def _motions_for(cg: float):
    spin = _signed(0.01, 30.0)
    return st.lists(st.tuples(st.integers(0, 2), _signed(0.01, 3.0), spin), min_size=1, max_size=5).map(
        lambda rows: [axial(k, u, w if (cg == 0 or k == 2) else 0.0, name=f"m{i}") for i, (k, u, w) in enumerate(rows)])


@pytest.mark.slow
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_valid_inputs_give_strict_json(data: st.DataObject) -> None:
    vehicle = data.draw(_physical_vehicles())
    motions = data.draw(_motions_for(float(vehicle.cg_offset)))
    for r in analyze(vehicle, motions):
        d = r.to_dict()
        json.dumps(d, allow_nan=False)
        assert_evidence(d)


@pytest.mark.slow
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=st.tuples(*[st.floats(0.05, 5.0) for _ in range(3)]), f=_signed(0.01, 1.0), zero=st.booleans(),
       data=st.data())
def test_closed_forms_agree_away_from_their_boundaries(a, f: float, zero: bool, data: st.DataObject) -> None:
    """Aspect ratio <= 100 and |l| <= a_min/2: wherever Theorem 1, 2 or 3 applies and no
    condition is within 1e-6 of equality, the numerics and the closed form agree.  |l| is
    0 or >= a_min/200, and speeds and spins 0 or >= 0.01: the degenerate limits, where a
    side of a condition is a round-off-sized quantity compared with exactly 0, have their
    own (xfail) tests above."""
    cg = 0.0 if zero else f * min(a) / 2
    # Axisymmetric bodies are where the theorems apply: make two semiaxes equal half the time.
    if data.draw(st.booleans()):
        i, j = data.draw(st.sampled_from([(0, 1), (1, 2), (0, 2)]))
        a = tuple(a[i] if k == j else a[k] for k in range(3))
    vehicle = Vehicle(semiaxes=a, cg_offset=cg)
    motions = data.draw(_motions_for(cg))
    for d in results(vehicle, motions):
        assert_evidence(d)
        assert_matches_closed_form(d)


@pytest.mark.parametrize("speed", [1e-10, 1e-14, 1e-20, 1.1754943508222875e-38])
def test_creeping_motion_along_the_long_axis_is_not_certified(speed: float) -> None:
    """Regression: within rank_tol of rest (U <= ~1e-10 m/s for REMUS) the rest's certificate
    was once claimed (lyapunov_stable, found by hypothesis at U = 1.18e-38), then the verdict
    was inconclusive while energy_casimir.certified stayed true."""
    d = one(Vehicle(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02), axial(0, speed))
    assert d["theorem"]["verdict"] == "unstable" and not near_boundary(d["theorem"])
    # The growth (1.4 U 1/s) is below any tolerance, so 'unstable' is not required; a
    # certificate of Lyapunov stability is what must not be issued.
    assert d["verdict"] != "lyapunov_stable"
    assert d["energy_casimir"]["certified"] is False
    assert d["verdict"] == "inconclusive" and "not certified" in d["energy_casimir"]["note"]


def test_slow_motion_along_the_long_axis_is_not_certified() -> None:
    """Where the numerics still resolve the motion (U >= 1e-8 m/s) there is no certificate."""
    vehicle = Vehicle(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02)
    for d in results(vehicle, [axial(0, u, name=f"{u}") for u in (1e-8, 1e-6, 1e-4, 1e-2)]):
        assert d["verdict"] in ("spectrally_stable", "unstable") and d["energy_casimir"]["certified"] is False
        assert d["energy_casimir"]["margin"] < -1e-3
        assert d["theorem"]["verdict"] == "unstable"


# ----------------------------------------------------------------------------- hypothesis through the CLI


def _num(x: float) -> str:
    return repr(float(x))


@st.composite
def valid_config_text(draw: st.DrawFn) -> tuple[str, int | None]:
    """YAML text within the documented ranges, and the number of motions (None: default set)."""
    a = [draw(st.floats(0.01, 10.0)) for _ in range(3)]
    rho = draw(st.floats(500.0, 2000.0))
    kind = draw(st.sampled_from(["zero", "omit", "offset"]))
    cg = draw(st.floats(-1.0, 1.0)) * min(0.1, min(a) / 2) if kind == "offset" else 0.0
    lines = [f"name: {draw(st.sampled_from(['random', 'a b c', 'x-1']))!r}"] if draw(st.booleans()) else []
    lines.append(f"semiaxes: [{', '.join(_num(x) for x in a)}]")
    if draw(st.booleans()):
        lines.append(f"fluid_density: {_num(rho)}")
    else:
        rho = 1025.0
    if draw(st.booleans()):
        lines.append(f"gravity: {_num(draw(st.floats(1.0, 20.0)))}")
    if kind != "omit":
        lines.append(f"cg_offset: {_num(cg)}")
    displaced = rho * 4.0 / 3.0 * math.pi * a[0] * a[1] * a[2]
    mass_kind = draw(st.sampled_from(["omit", "neutral", "number"]))
    mass = displaced
    if mass_kind == "neutral":
        lines.append("mass: neutral")
    elif mass_kind == "number":
        mass = displaced * (1 + draw(st.floats(-0.019, 0.019)))
        lines.append(f"mass: {_num(mass)}")
    inertia_kind = draw(st.sampled_from(["omit", "uniform", "explicit"]))
    if inertia_kind == "uniform":
        lines.append("inertia: uniform")
    elif inertia_kind == "explicit":
        # A physical body at least as stiff as the uniform one: the triangle inequalities
        # hold, and so does J_CB >= m l^2 for |l| <= a_min / 2.
        k = draw(st.floats(1.0, 3.0))
        x = [v * v for v in a]
        inertia = [k * mass / 5 * (x[1] + x[2]), k * mass / 5 * (x[0] + x[2]), k * mass / 5 * (x[0] + x[1])]
        lines.append(f"inertia: [{', '.join(_num(v) for v in inertia)}]")
    n = None
    if draw(st.integers(0, 5)):
        n = draw(st.integers(1, 4))
        lines.append("equilibria:")
        for i in range(n):
            axis = draw(st.integers(0, 2))
            lines += [f"  - name: m{i}", f"    axis: b{axis + 1}"]
            if draw(st.booleans()):
                lines.append("    family: axial")
            speed = draw(st.one_of(st.just(0.0), st.floats(-3.0, 3.0)))
            if draw(st.integers(0, 3)):
                lines.append(f"    speed: {_num(speed)}")
            if cg == 0 or axis == 2:
                if draw(st.booleans()):
                    lines.append(f"    spin: {_num(draw(st.floats(-30.0, 30.0)))}")
            elif draw(st.booleans()):
                lines.append("    spin: 0")
    return "\n".join(lines) + "\n", n


def _strict_json(text: str):
    def refuse(token: str):
        raise AssertionError(f"non-finite number {token} in JSON output")
    return json.loads(text, parse_constant=refuse)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=valid_config_text())
def test_random_valid_configs_through_the_cli(case: tuple[str, int | None]) -> None:
    text, n = case
    res = runner.invoke(app, ["analyze", "-", "-f", "json"], input=text)
    assert res.exit_code == 0, (text, res.stderr)
    assert "Traceback" not in res.output
    doc = _strict_json(res.stdout)
    assert len(doc["results"]) == (n if n is not None else 4)
    for d in doc["results"]:
        assert d["verdict"] in VERDICTS, d
        assert isinstance(d["growth_rate"], (int, float)) and not isinstance(d["growth_rate"], bool)
        assert d["energy_casimir"]["note"]
        if d["verdict"] == "unstable":
            assert d["growth_rate"] > d["growth_tol"]
        if d["verdict"] == "lyapunov_stable":
            assert d["energy_casimir"]["certified"] is True
        assert d["error"] is None


_SEEDS = [p.read_text(encoding="utf-8") for p in CONFIG_FILES]
_JUNK = [".nan", "-.inf", ".inf", "1e999", "fast", "'1.0'", "yes", "no", "010", "~", "[]", "{}", "[1, 2]", "- x",
         "&a [*a]", "*nope", "!!binary AAAA", "1:30", "0x1F", "b7", "'", '"', "|", "@", "%", "\t", "1e-30", "1e30",
         "-1", "0", "2001-12-14", "? x", "[1, 1, 1]", "neutral", "uniform"]


@st.composite
def mutated_example(draw: st.DrawFn) -> str:
    lines = draw(st.sampled_from(_SEEDS)).splitlines(keepends=True)
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["delete", "duplicate", "replace", "sign", "junk", "number", "indent"]))
        line = lines[i]
        if op == "delete" and len(lines) > 1:
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, line)
        elif op == "replace" and ":" in line:
            head = line.split(":", 1)[0]
            lines[i] = f"{head}: {draw(st.sampled_from(_JUNK))}\n"
        elif op == "sign":
            lines[i] = line.replace(": ", ": -", 1) if ": -" not in line else line.replace(": -", ": ", 1)
        elif op == "junk":
            lines.insert(i, draw(st.one_of(st.sampled_from(_JUNK), st.text(max_size=15))) + "\n")
        elif op == "number":
            new = draw(st.sampled_from([".nan", ".inf", "-.inf", "abc", "1e400", "0", "-0.0", "010", "1_0"]))
            lines[i] = re.sub(r"(?<![\w.])\d+(?:\.\d+)?", new, line, count=1)
        elif op == "indent":
            lines[i] = draw(st.sampled_from([" ", "   ", "\t", "- "])) + line
    return "".join(lines)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=mutated_example())
def test_mutated_examples_never_crash_the_cli(text: str) -> None:
    res = runner.invoke(app, ["analyze", "-", "-f", "json"], input=text)
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    assert "Traceback" not in res.output
    assert res.exit_code in (0, 2), (res.exit_code, text, res.stderr)
    if res.exit_code == 2:
        assert res.stdout == ""
        lines = res.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("vehstab: error: <stdin>"), res.stderr
    else:
        doc = _strict_json(res.stdout)
        assert doc["results"] and all(d["verdict"] in VERDICTS + (None,) for d in doc["results"])
