"""The closed form of a fin-area threshold in the dissipative layer (``boundary`` with
``THRESHOLD_FORMS``): det(-L)'s sway-yaw factor for a cruise along b1 with l != 0.

The predictions here are computed from the masses and the derivatives alone (the matrix
determinant lemma on the sway-yaw block, dissipative_closed_form's docstring), and
compared with the verdict's own threshold: where the growth rate crosses zero."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tests.test_reliability import invoke
from vehstab import AxialMotion, Vehicle
from vehstab.pipeline.boundary import thresholds
from vehstab.config import load_config
from vehstab.physics.equilibria import ObliqueMotion
from vehstab.physics.forces import Derivative, Fin, Hydrodynamics
from vehstab.physics.mass_properties import mass_properties

ROOT = Path(__file__).resolve().parent.parent
FINNED = str(ROOT / "configs" / "remus100_finned.yaml")
PRESTERO = str(ROOT / "configs" / "remus100_prestero.yaml")
NONE = np.array([np.nan])
RTOL = 1e-8
ZERO_ROOT = "zero-root-cruise-b1"


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


def critical_area(vehicle: Vehicle, fin: Fin, speed: float, terms: dict[str, float]) -> float:
    """S* from D = det(A_0 - K w w^T) = det A_0 - K w^T adj(A_0) w = 0, with A_0 the static
    sway-yaw block without the fin: [[Y_v, Y_r - m1 U], [N_v + (m1 - m2) U, N_r - d U]],
    w = (1, x), K = 1/2 rho S c_La |U|, d = G[P2, r] = -Y_rdot (linear derivatives only)."""
    g = mass_properties(vehicle).inertia_matrix
    m1, m2, d = g[3, 3], g[4, 4], g[4, 2]
    a11, a12 = terms.get("Y_v", 0.0), terms.get("Y_r", 0.0) - m1 * speed
    a21, a22 = terms.get("N_v", 0.0) + (m1 - m2) * speed, terms.get("N_r", 0.0) - d * speed
    x = fin.x
    k_star = (a11 * a22 - a12 * a21) / (a22 - x * (a12 + a21) + x * x * a11)
    return float(2 * k_star / (vehicle.fluid_density * fin.lift_slope * abs(speed)))


def _rudder_build(cfg, motion):
    def build(p, q):
        fins = (replace(cfg.vehicle.hydrodynamics.fins[0], area=p),) + cfg.vehicle.hydrodynamics.fins[1:]
        speed = motion.speed if np.all(np.isnan(q)) else q
        return (replace(cfg.vehicle, hydrodynamics=replace(cfg.vehicle.hydrodynamics, fins=fins)),
                replace(motion, speed=speed))
    return build


# Each REMUS loses pitch at its elevator's Hopf threshold: near 3 m/s (Lamb), 1.2 m/s (Prestero).
@pytest.mark.slow
@pytest.mark.parametrize("path, speeds", [(FINNED, [0.25, 0.5, 1.0, 1.5, 2.5]), (PRESTERO, [0.25, 0.5, 0.75, 1.0])])
def test_rudder_threshold_is_its_closed_form_at_every_speed(path: str, speeds: list[float]) -> None:
    """On both REMUS configs (l != 0; Prestero's with the added-mass coupling Y_rdot and a
    non-Leonard inertia), at several speeds: the growth-rate root, the closed-form column and
    S* = 2 m1 (m2 - m1) / (rho c_La (m2 |x| + d)) agree, and S* does not depend on U."""
    cfg = load_config(path)
    motion = next(m for m in cfg.motions if m.name == "cruise-1.0")
    speeds = np.array(speeds)
    rows = thresholds(_rudder_build(cfg, motion), 0.0, 0.05, speeds, layer="dissipative")
    fin = cfg.vehicle.hydrodynamics.fins[0]
    g = mass_properties(cfg.vehicle).inertia_matrix
    m1, m2, d = g[3, 3], g[4, 4], g[4, 2]
    s_star = 2 * m1 * (m2 - m1) / (cfg.vehicle.fluid_density * fin.lift_slope * (m2 * abs(fin.x) + d))
    for speed, row in zip(speeds, rows):
        (t,) = row
        assert (t.below.value, t.above.value, t.method) == ("unstable", "asymptotically_stable", "growth-root")
        assert t.theorem == ZERO_ROOT and t.condition.startswith("Y_v' (N_r' - d U)")
        assert rel(t.closed_form, s_star) < 1e-12, (speed, t.closed_form, s_star)
        assert rel(t.value, t.closed_form) < RTOL and t.difference == pytest.approx(t.value - t.closed_form)
        assert rel(critical_area(cfg.vehicle, fin, float(speed), {}), s_star) < 1e-12


# Many random vehicles in one batched solve (a row each, the fin area in units of the
# row's own bracket hi), where a hypothesis run of 20 single-row examples, most of them
# filtered out after their solve, took 60 to 145 s.  The draws are seeded.
RANDOM_VEHICLES = 48


def _random_fin_vehicles(seed: int) -> dict[str, np.ndarray]:
    """Prolate vehicles (l = fl a3 != 0) with linear Y_v, N_r and the cross terms Y_r, N_v
    as fractions of the Munk scale at 1 m/s (Y_v ~ m, N_r ~ m a1^2, Y_r, N_v ~ m a1), roll,
    heave and pitch damped, a rudder at x = -fx a1 and a large elevator; the draws whose
    S* lies inside (0.05, 0.95) of the bracket [0, hi]."""
    rng = np.random.default_rng(seed)
    names = ("a1", "r2", "r3", "fl", "speed", "yv", "nr", "yr", "nv", "fx")
    ranges = ((0.4, 2.0), (0.08, 0.3), (0.7, 1.0), (0.05, 0.3), (0.3, 3.0), (0.0, 0.5), (0.0, 0.5), (-0.3, 0.3),
              (-0.3, 0.3), (0.6, 0.95))
    d = {n: rng.uniform(lo, hi, RANDOM_VEHICLES) for n, (lo, hi) in zip(names, ranges)}
    d["semiaxes"] = np.stack([d["a1"], d["a1"] * d["r2"], d["a1"] * d["r2"] * d["r3"]], axis=-1)
    mp = mass_properties(Vehicle(semiaxes=d["semiaxes"], cg_offset=d["fl"] * d["semiaxes"][:, 2]))
    m, m1, m2 = mp.mass, mp.mass_diag[:, 0], mp.mass_diag[:, 1]
    munk = m1 * (m2 - m1)                                   # kg^2: the Munk moment's size per U^2
    d["terms"] = {"Y_v": -d["yv"] * m, "N_r": -d["nr"] * munk / m, "Y_r": d["yr"] * m * d["a1"],
                  "N_v": d["nv"] * m * d["a1"]}
    d["damping"] = {"X_u|u|": -0.05 * m / d["a1"], "K_p": -0.5 * m * d["semiaxes"][:, 1] ** 2, "Z_w": -2.0 * m,
                    "M_q": -2.0 * m * d["a1"] ** 2}
    d["hi"] = 4.0 * munk / (1026.0 * 3.0 * d["fx"] * d["a1"] * m2)        # ~4 times the fins-alone S*
    d["s_star"] = np.array([critical_area(Vehicle(semiaxes=tuple(d["semiaxes"][k]), cg_offset=d["fl"][k] * d["semiaxes"][k, 2]),
                                          Fin("rudder", "vertical", 0.0, -d["fx"][k] * d["a1"][k], 3.0), d["speed"][k],
                                          {n: v[k] for n, v in d["terms"].items()}) for k in range(RANDOM_VEHICLES)])
    keep = (0.05 * d["hi"] < d["s_star"]) & (d["s_star"] < 0.95 * d["hi"])
    return {n: ({t: v[keep] for t, v in x.items()} if isinstance(x, dict) else x[keep]) for n, x in d.items()}


@pytest.mark.slow
def test_random_vehicles_with_sway_yaw_derivatives() -> None:
    """The rudder threshold the verdict gives is the root of det(-L)'s sway-yaw factor, and
    that root is the matrix determinant lemma's (``critical_area``), on random vehicles."""
    d = _random_fin_vehicles(7)
    n = len(d["hi"])
    assert n >= 15

    def build(p, q):
        k = q.astype(int)
        derivs = tuple(Derivative(name, v[k]) for name, v in {**d["damping"], **d["terms"]}.items())
        x = -d["fx"][k] * d["a1"][k]
        fins = (Fin("rudder", "vertical", p * d["hi"][k], x, 3.0), Fin("elevator", "horizontal", 2 * d["hi"][k], x, 3.0))
        vehicle = Vehicle(semiaxes=d["semiaxes"][k], cg_offset=d["fl"][k] * d["semiaxes"][k, 2],
                          hydrodynamics=Hydrodynamics(derivs, fins))
        return vehicle, AxialMotion("c", 0, d["speed"][k])

    rows = thresholds(build, 0.0, 1.0, np.arange(n, dtype=float), layer="dissipative")
    checked = 0
    for k, row in enumerate(rows):
        at = [t for t in row if t.closed_form is not None]
        if not at:
            continue               # the verdict may also change where another mode goes first
        (t,) = at
        assert t.theorem == ZERO_ROOT
        assert rel(t.closed_form * d["hi"][k], d["s_star"][k]) < 1e-10, k
        assert rel(t.value, t.closed_form) < RTOL, k
        checked += 1
    assert checked >= 10


def _finned_with(extra: dict[str, float] | None = None, angle_deg: float = 0.0):
    cfg = load_config(FINNED)
    hyd = cfg.vehicle.hydrodynamics
    if extra:
        hyd = replace(hyd, derivatives=hyd.derivatives + tuple(Derivative(k, v) for k, v in extra.items()))
    vehicle = replace(cfg.vehicle, hydrodynamics=hyd)
    motion = AxialMotion("c", 0, 1.0) if angle_deg == 0 else ObliqueMotion("c", 0, 1.0, angle_deg)

    def build(p, q):
        fins = (replace(hyd.fins[0], area=p),) + hyd.fins[1:]
        return replace(vehicle, hydrodynamics=replace(hyd, fins=fins)), motion
    return build


@pytest.mark.slow
@pytest.mark.parametrize("extra, angle_deg", [({"N_w": 3.0}, 0.0),      # couples yaw to heave
                                              ({"Y_u": 2.0}, 0.0),      # sway to surge
                                              ({}, 5.0)])               # a glide in the b1-b3 plane: w != 0
def test_no_closed_form_outside_its_hypotheses(extra, angle_deg) -> None:
    """A cross-coupling outside the sway-yaw block, or a motion off the b1 axis: the
    verdict still changes near S*, but no closed form is claimed."""
    (row,) = thresholds(_finned_with(extra, angle_deg), 0.0, 0.05, NONE, layer="dissipative")
    assert row, "the rudder still has a threshold"
    assert all(t.closed_form is None and t.difference is None and t.theorem is None for t in row)


@pytest.mark.slow
def test_the_same_vehicle_inside_its_hypotheses_has_it() -> None:
    """The control for the test above: a coupling inside the block (N_v) keeps it."""
    (t,) = thresholds(_finned_with({"N_v": 3.0}), 0.0, 0.05, NONE, layer="dissipative")[0]
    assert t.theorem == ZERO_ROOT and rel(t.value, t.closed_form) < RTOL


@pytest.mark.slow
def test_cli_outputs_carry_the_closed_form(monkeypatch: pytest.MonkeyPatch) -> None:
    """The command of docs/fins.md, in JSON, CSV and the table (the three from one solve:
    tests/shared_solves.py)."""
    from shared_solves import share_solves

    repeats = share_solves(monkeypatch)
    args = ["boundary", FINNED, "-e", "cruise-1.0", "--solve", "hydrodynamics.fins.0.area", "--within", "0:0.05",
            "--layer", "dissipative"]
    cfg = load_config(FINNED)
    fin = cfg.vehicle.hydrodynamics.fins[0]
    s_star = critical_area(cfg.vehicle, fin, 1.0, {})
    (t,) = json.loads(invoke(*args, "-f", "json").stdout)["thresholds"]
    assert t["theorem"] == ZERO_ROOT and rel(t["closed_form"], s_star) < 1e-12
    assert t["difference"] == pytest.approx(t["value"] - t["closed_form"]) and abs(t["difference"]) < RTOL * s_star
    (row,) = list(csv.DictReader(io.StringIO(invoke(*args, "-f", "csv").stdout)))
    assert rel(float(row["closed_form"]), s_star) < 1e-12 and row["theorem"] == ZERO_ROOT
    table = invoke(*args).stdout
    line = next(s for s in table.splitlines() if "unstable → asymptotically_stable" in s)
    assert line.count(f"{s_star:.10g}") == 2 and "Y_v' (N_r' - d U)" in line
    assert repeats == [False, True, True]


def test_last_coefficient_factors_through_the_sway_yaw_determinant() -> None:
    """The derivation itself: det(Z^T L Z) / ((m g l)^2 (X_u' Z_w' - X_w' Z_u') D) does not
    depend on the rudder (nor on the speed's sign), on both REMUS configs."""
    from vehstab import classify
    from vehstab.stability.dissipative.layer import holding_forces, restricted_forced_linearisation

    for path in (FINNED, PRESTERO):
        cfg = load_config(path)
        build = _rudder_build(cfg, AxialMotion("c", 0, 1.0))
        ratios = []
        for area, speed in [(0.0, 1.0), (0.005, 1.0), (0.014, 0.7), (0.03, 1.3), (0.02, -1.0)]:
            vehicle, motion = build(area, speed)
            batch = classify(vehicle, motion)
            _, dnu = holding_forces(batch.mp, vehicle.hydrodynamics, vehicle.fluid_density, batch.state)
            restricted, _, _ = restricted_forced_linearisation(batch.mp, batch.state, dnu)
            g, f = batch.mp.inertia_matrix[0], dnu[0]
            m1, m2, d = g[3, 3], g[4, 4], g[4, 2]
            big_d = f[1, 1] * (f[5, 5] - d * speed) - (f[1, 5] - m1 * speed) * (f[5, 1] + (m1 - m2) * speed)
            det_uw = f[0, 0] * f[2, 2] - f[0, 2] * f[2, 0]
            ratios.append(np.linalg.det(restricted[0]) / (batch.mp.mgl[0] ** 2 * det_uw * big_d))
        np.testing.assert_allclose(ratios, ratios[0], rtol=1e-9)
