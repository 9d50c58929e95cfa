"""Sweeping the hydrodynamic model: ``hydrodynamics.derivatives.NAME`` and
``hydrodynamics.fins.N.area|x|lift_slope`` as grid and boundary parameters."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tests.test_reliability import assert_refused, invoke
from vehstab.config import load_config
from vehstab.physics.forces import Hydrodynamics, hydro_force, hydro_force_jacobian
from vehstab.sweep.grid import apply_parameters, build_grid, select_motion
from vehstab.sweep.parameters import available_parameters, lookup_parameter

ROOT = Path(__file__).resolve().parent.parent
FINNED = str(ROOT / "configs" / "remus100_finned.yaml")
REMUS = str(ROOT / "configs" / "remus100.yaml")


def _point(hydro: Hydrodynamics, k: int) -> Hydrodynamics:
    """The scalar model of batch point k (every array field indexed at k)."""
    pick = lambda x: float(np.broadcast_to(x, hydro.batch_shape())[k])    # noqa: E731
    return Hydrodynamics(tuple(replace(d, value=pick(d.value)) for d in hydro.derivatives),
                         tuple(replace(f, area=pick(f.area), x=pick(f.x), lift_slope=pick(f.lift_slope))
                               for f in hydro.fins))


def test_swept_fields_broadcast_over_the_batch() -> None:
    """A grid over fin area x fin position x a new derivative gives, point by point, the
    forces and Jacobian of the scalar model with those values: one batched call, no loop."""
    cfg = load_config(FINNED)
    grid = build_grid(cfg, ["hydrodynamics.fins.0.area=0:0.04:3", "hydrodynamics.fins.1.x=-0.7,-0.5",
                            "hydrodynamics.derivatives.Y_v=-9,-1"], "cruise-1.0")
    vehicle, _ = grid.batch(0, grid.size)
    hydro = vehicle.hydrodynamics
    assert hydro.batch_shape() == (12,)
    rng = np.random.default_rng(3)
    nu = rng.normal(size=(12, 6))
    rho = cfg.vehicle.fluid_density
    forces, jac = hydro_force(hydro, rho, nu), hydro_force_jacobian(hydro, rho, nu)
    values = grid.values_at(0, grid.size)
    for k in range(12):
        one = _point(hydro, k)
        assert one.fins[0].area == values["hydrodynamics.fins.0.area"][k]
        assert one.fins[1].x == values["hydrodynamics.fins.1.x"][k]
        assert {d.name: d.value for d in one.derivatives}["Y_v"] == values["hydrodynamics.derivatives.Y_v"][k]
        np.testing.assert_allclose(forces[k], hydro_force(one, rho, nu[k]), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(jac[k], hydro_force_jacobian(one, rho, nu[k]), rtol=1e-13, atol=1e-13)


def test_a_swept_existing_derivative_replaces_its_value() -> None:
    cfg = load_config(FINNED)
    motion = select_motion(cfg, "cruise-1.0")
    p = lookup_parameter("hydrodynamics.derivatives.X_u|u|")
    assert p.value_in(cfg.vehicle, motion) == -1.62 and p.unit == term_unit_of("X_u|u|")
    vehicle, _ = apply_parameters(cfg.vehicle, motion, {p.name: np.array([-3.0, -1.0])})
    names = [d.name for d in vehicle.hydrodynamics.derivatives]
    assert names == [d.name for d in cfg.vehicle.hydrodynamics.derivatives]        # replaced, not added
    nu = np.array([[1.2, 0, 0, 0, 0, 0]] * 2)
    np.testing.assert_allclose(hydro_force(vehicle.hydrodynamics, 1026.0, nu)[:, 0], [-3 * 1.44, -1.44], rtol=1e-14)
    # a term the config does not give starts from 0
    assert lookup_parameter("hydrodynamics.derivatives.N_r").value_in(cfg.vehicle, motion) == 0.0


def term_unit_of(name: str) -> str:
    from vehstab.physics.forces import term_unit
    return term_unit(name)


def test_available_names_follow_the_config() -> None:
    cfg = load_config(FINNED)
    names = available_parameters(cfg, cfg.motions[1])
    assert "hydrodynamics.derivatives.X_u|u|" in names and "hydrodynamics.fins.1.lift_slope" in names
    plain = load_config(REMUS)
    assert not any(n.startswith("hydrodynamics") for n in available_parameters(plain, plain.motions[1]))


@pytest.mark.parametrize("config, spec, needles", [
    (FINNED, "hydrodynamics.fins.2.area=0:1:2", ("there is no fin 2", "hydrodynamics.fins.1.area")),
    (FINNED, "hydrodynamics.fins.0.aera=0:1:2", ("unknown parameter", "did you mean 'hydrodynamics.fins.0.area'?")),
    (FINNED, "hydrodynamics.fins.0.area=-0.01:0.1:3", ("must be >= 0", "(got -0.01 m^2)")),
    (FINNED, "hydrodynamics.fins.0.lift_slope=-1,1", ("must be >= 0",)),
    (FINNED, "hydrodynamics.derivatives.Q_v=1,2", ("not an SNAME derivative name", "unknown force letter 'Q'")),
    (REMUS, "hydrodynamics.fins.0.area=0:1:2", ("no 'hydrodynamics' key",)),
    (REMUS, "hydrodynamics.derivatives.Y_v=-2,-1", ("no 'hydrodynamics' key",)),
])
def test_bad_hydro_parameters_are_refused(config: str, spec: str, needles: tuple[str, ...]) -> None:
    res = invoke("sweep", config, "-e", "cruise-1.0", "--grid", spec, "--format", "jsonl")
    assert_refused(res, None, None, (f"--grid {spec!r}", *needles))
    if "must be >= 0" in needles:
        return                                  # a bad value, not a bad name: --solve takes the name
    res = invoke("boundary", config, "-e", "cruise-1.0", "--solve", spec.partition("=")[0])
    assert res.exit_code == 2 and len(res.stderr.splitlines()) == 1 and "Traceback" not in res.output


# ----------------------------------------------------------------------------- the dissipative layer

def _rudder_area_closed_form(cfg) -> float:
    """Critical rudder area from the sway-yaw Routh-Hurwitz determinant with a vertical fin
    (gain k = 1/2 rho S c_La at |u| = U, arm x < 0): Y_v = -kU, Y_r = N_v = -kUx,
    N_r = -kUx^2, so Y_v N_r - (Y_r - m1 U)(N_v + (m1 - m2) U) = U^2 (m1 (m1 - m2) - k x m2),
    and the determinant changes sign at k* = m1 (m2 - m1) / (m2 |x|), whatever U:
    S* = 2 m1 (m2 - m1) / (rho c_La |x| m2)."""
    from vehstab.physics.mass_properties import mass_properties

    m1, m2, _ = mass_properties(cfg.vehicle).mass_diag
    fin = cfg.vehicle.hydrodynamics.fins[0]
    return float(2 * m1 * (m2 - m1) / (cfg.vehicle.fluid_density * fin.lift_slope * abs(fin.x) * m2))


@pytest.mark.slow
def test_critical_rudder_area_is_the_closed_form_at_every_speed() -> None:
    """boundary --solve hydrodynamics.fins.0.area, in the dissipative layer, at three speeds
    (one batched run over speed): the divergence threshold is speed-independent (fin lift and
    the Munk moment both scale like U^2), and the CG offset's roll coupling does not move
    it (at lambda = 0 the roll equation only fixes the roll angle)."""
    import json

    res = invoke("boundary", FINNED, "-e", "cruise-1.0", "--solve", "hydrodynamics.fins.0.area",
                 "--over", "speed=0.5,1.0,1.5", "--format", "json")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["layer"] == "dissipative"
    expected = _rudder_area_closed_form(load_config(FINNED))
    for row in doc["thresholds"]:
        (t,) = row
        assert (t["below"], t["above"], t["method"]) == ("unstable", "asymptotically_stable", "growth-root")
        assert abs(t["value"] - expected) <= 1e-8 * expected, (t["value"], expected)


def test_ideal_layer_is_still_available_and_unchanged() -> None:
    """--layer ideal on the finned config: the fins do not exist for Leonard's model, so the
    verdict never changes with their area; on a config without hydrodynamics the document
    has no 'layer' key (byte-identical to before)."""
    import json

    res = invoke("boundary", FINNED, "-e", "cruise-1.0", "--solve", "hydrodynamics.fins.0.area", "--layer",
                 "ideal", "--format", "json")
    doc = json.loads(res.stdout)
    assert doc["layer"] == "ideal" and doc["thresholds"] == []
    assert "no ideal verdict change" in doc["notes"][0]
    plain = json.loads(invoke("boundary", REMUS, "-e", "cruise-1.0", "--solve", "cg_offset", "--format", "json").stdout)
    assert "layer" not in plain
    assert_refused(invoke("boundary", REMUS, "-e", "cruise-1.0", "--solve", "speed", "--layer", "dissipative"),
                   None, None, ("--layer dissipative", "no 'hydrodynamics' key"))


def test_sweep_rows_carry_the_dissipative_layer_only_with_hydrodynamics() -> None:
    """Rows of the finned config gain dissipative_verdict and dissipative_growth_rate, equal
    to classify's; the rows of remus100.yaml keep exactly their old columns."""
    import csv
    import io
    import json

    from vehstab.pipeline.analysis import classify
    from vehstab.stability.dissipative.layer import TABLE as DISSIPATIVE

    res = invoke("sweep", FINNED, "-e", "cruise-1.0", "--grid", "hydrodynamics.fins.0.area=0.01,0.02",
                 "--format", "jsonl", "--quiet")
    rows = [json.loads(line) for line in res.stdout.splitlines()]
    assert list(rows[0])[-3:] == ["dissipative_verdict", "dissipative_growth_rate", "error"]
    assert [r["dissipative_verdict"] for r in rows] == ["unstable", "asymptotically_stable"]
    cfg = load_config(FINNED)
    grid = build_grid(cfg, ["hydrodynamics.fins.0.area=0.01,0.02"], "cruise-1.0")
    batch = classify(*grid.batch(0, 2), fast=True)       # the sweep's path (tests/test_dissipative_fast.py)
    assert [r["dissipative_growth_rate"] for r in rows] == batch.dissipative.growth_rate.tolist()
    assert [DISSIPATIVE.by_code[c].value for c in batch.dissipative.verdict.tolist()] == \
        [r["dissipative_verdict"] for r in rows]
    plain = invoke("sweep", REMUS, "-e", "cruise-1.0", "--grid", "speed=0.5,1", "--format", "csv", "--quiet")
    header = next(csv.reader(io.StringIO(plain.stdout)))
    assert header == ["speed", "verdict", "growth_rate", "margin", "theorem", "theorem_verdict", "error"]


@pytest.mark.slow
def test_netcdf_holds_the_dissipative_layer_and_a_loadable_config(tmp_path: Path) -> None:
    pytest.importorskip("xarray")
    pytest.importorskip("netCDF4")
    import xarray as xr

    from vehstab.config import parse_config

    out = tmp_path / "fins.nc"
    res = invoke("sweep", FINNED, "-e", "cruise-1.0", "--grid", "hydrodynamics.fins.0.area=0.01:0.02:3",
                 "--grid", "speed=0.5,1.5", "--format", "netcdf", "-o", str(out), "--quiet")
    assert res.exit_code == 0, res.stderr
    ds = xr.open_dataset(out)
    assert ds["dissipative_verdict"].shape == (3, 2)
    assert ds["dissipative_growth_rate"].attrs["units"] == "1/s"
    # the growth rate is negative exactly where the verdict is asymptotically stable: the code
    # the file's flags give it (4 in the one table of every layer)
    meanings = ds["dissipative_verdict"].attrs["flag_meanings"].split()
    code = ds["dissipative_verdict"].attrs["flag_values"][meanings.index("asymptotically_stable")]
    assert code == 4
    stable = ds["dissipative_verdict"].values == code
    assert np.array_equal(stable, ds["dissipative_growth_rate"].values < 0)
    again = parse_config(ds.attrs["config"])
    assert again.vehicle.hydrodynamics == load_config(FINNED).vehicle.hydrodynamics
    ds.close()


@pytest.mark.slow
def test_boundary_without_equilibrium_solves_each_one(monkeypatch: pytest.MonkeyPatch) -> None:
    """The command of docs/fins.md: every equilibrium in turn, one
    JSON document, one CSV header; at rest no fin area changes anything (fins need speed).
    The CSV is written from the JSON run's solves (tests/shared_solves.py)."""
    import csv
    import io
    import json

    from shared_solves import share_solves

    repeats = share_solves(monkeypatch)
    args = ["boundary", FINNED, "--solve", "hydrodynamics.fins.0.area", "--samples", "41"]
    doc = json.loads(invoke(*args, "--format", "json").stdout)
    assert [b["equilibrium"] for b in doc["boundaries"]] == ["rest", "cruise-0.5", "cruise-1.0", "cruise-1.5"]
    assert doc["boundaries"][0]["thresholds"] == [] and "no dissipative verdict change" in doc["boundaries"][0]["notes"][0]
    expected = _rudder_area_closed_form(load_config(FINNED))
    assert all(abs(b["thresholds"][0]["value"] - expected) <= 1e-8 * expected for b in doc["boundaries"][1:])
    rows = list(csv.reader(io.StringIO(invoke(*args, "--format", "csv").stdout)))
    assert rows[0][:2] == ["equilibrium", "value"] and [r[0] for r in rows[1:]] == ["cruise-0.5", "cruise-1.0",
                                                                                    "cruise-1.5"]
    assert repeats == [False] * 4 + [True] * 4                 # one solve per equilibrium
    assert_refused(invoke(*args, "--over", "speed=1,2", "--plot", "x.png"), None, None, ("--plot", "--equilibrium"))
