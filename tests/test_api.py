"""The Python API as a researcher calls it (issue 19).

* Every public constructor refuses what the config refuses, with the config's words and the
  field's name, as ``ModelError`` (a ``ValueError``); numerical failures are ``NumericalError``.
* ``analyze`` on array-valued fields agrees point by point with ``classify``.
* Results fit the ecosystem: shaped batches, short reprs, enums and ndarrays in every layer,
  ``to_xarray``/``to_dataframe``, pickling.
* ``sweep_grid``, ``find_thresholds``, ``simulate`` and ``linearize`` give what the commands
  give; their bad arguments raise ``ModelError``.
* The public names, the shipped examples, and the README's and docs/api.md's Python, run
  from a temporary directory.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import vehstab
from vehstab import (AxialMotion, ConfigError, Derivative, Fin, Hydrodynamics, ModelError, NumericalError,
                     ObliqueMotion, StateMotion, Tolerances, Vehicle, Verdict, analyze, classify, parse_config)
from vehstab.cli.app import app

ROOT = Path(__file__).resolve().parent.parent
BODY = dict(semiaxes=(1.0, 0.5, 0.3), cg_offset=0.05)
DISPLACED = 1025.0 * 4.0 / 3.0 * math.pi * 1.0 * 0.5 * 0.3


def refusal(build) -> ModelError:
    with pytest.raises(ModelError) as info:
        build()
    assert isinstance(info.value, ValueError)
    return info.value


# --------------------------------------------------------------------------- bad input

VEHICLE_CASES = {
    # name: (Vehicle keywords, the exact message)
    "negative inertia": (dict(inertia=(-1, 40, 40)),
                         "inertia[0]: must be > 0 (got -1); expected a positive moment of inertia in kg m^2"),
    "triangle inequality": (dict(inertia=(1, 1, 5)),
                            "inertia: violates the triangle inequality I1 + I2 >= I3 (got I1 + I2 = 2 < I3 = 5); "
                            "expected principal moments of a physical body (each at most the sum of the other two)"),
    "mass twice the displaced mass": (dict(mass=2 * DISPLACED),
                                      "mass: 1288.05 kg is 100.0 % from the displaced mass 644 kg; the model assumes "
                                      "neutral buoyancy (within 2 %); expected mass: neutral, or between 631.1 and "
                                      "656.9 kg"),
    "negative semiaxis": (dict(semiaxes=(-1.0, 0.5, 0.3)),
                          "semiaxes[0]: must be > 0 (got -1); expected a positive length in m"),
    "zero semiaxis": (dict(semiaxes=(1.0, 0.0, 0.3)),
                      "semiaxes[1]: must be > 0 (got 0); expected a positive length in m"),
    "NaN semiaxis": (dict(semiaxes=(1.0, 0.5, math.nan)),
                     "semiaxes[2]: must be finite (got nan); expected a positive length in m"),
    "negative density": (dict(fluid_density=-1025.0),
                         "fluid_density: must be > 0 (got -1025); expected a positive density in kg/m^3"),
    "zero density": (dict(fluid_density=0.0), "fluid_density: must be > 0 (got 0); expected a positive density in kg/m^3"),
    "NaN density": (dict(fluid_density=math.nan),
                    "fluid_density: must be finite (got nan); expected a positive density in kg/m^3"),
    "NaN cg_offset": (dict(cg_offset=math.nan), "cg_offset: must be finite (got nan); expected a signed length in m"),
    "zero gravity": (dict(gravity=0.0), "gravity: must be > 0 (got 0); expected a positive acceleration in m/s^2"),
    "negative mass": (dict(mass=-1.0), "mass: must be > 0 (got -1); expected neutral, or a positive mass in kg"),
    "cg_offset as text": (dict(cg_offset="0.05"),
                          "cg_offset: must be a number (got '0.05'); expected a signed length in m"),
    "boolean density": (dict(fluid_density=True),
                        "fluid_density: must be a number, not a boolean (got true); expected a positive density in "
                        "kg/m^3"),
    "two semiaxes": (dict(semiaxes=(1.0, 0.5)),
                     "semiaxes: must be a list of exactly 3 numbers (got shape (2,)); expected [a1, a2, a3], three "
                     "positive lengths in m"),
    "huge semiaxis": (dict(semiaxes=(1e7, 0.5, 0.3)),
                      "semiaxes[0]: is outside the range where the model is meaningful and floating-point arithmetic "
                      "is safe (got 1e+07); expected a positive length in m between 1e-06 and 1e+06 m"),
    "batch point": (dict(cg_offset=np.array([0.01, math.nan])),
                    "cg_offset: must be finite (got nan at index 1); expected a signed length in m"),
}


@pytest.mark.parametrize("case", list(VEHICLE_CASES))
def test_a_vehicle_built_directly_is_refused_with_the_configs_words(case: str) -> None:
    kwargs, message = VEHICLE_CASES[case]
    error = refusal(lambda: Vehicle(**{**BODY, **kwargs}))
    assert str(error) == message
    assert error.key_path == message.split(":", 1)[0]


# The same refusals from a config: the message after the position is the constructor's.
CONFIG_CASES = {
    "negative inertia": ("inertia: [-1, 40, 40]", dict(inertia=(-1, 40, 40))),
    "triangle inequality": ("inertia: [1, 1, 5]", dict(inertia=(1, 1, 5))),
    "mass twice the displaced mass": (f"mass: {2 * DISPLACED!r}", dict(mass=2 * DISPLACED)),
    "negative density": ("fluid_density: -1025", dict(fluid_density=-1025)),
    "zero gravity": ("gravity: 0", dict(gravity=0)),
    "negative semiaxis": (None, dict(semiaxes=(-1, 0.5, 0.3))),
    "cg_offset as text": ("cg_offset: '0.05'", dict(cg_offset="0.05")),
}


@pytest.mark.parametrize("case", list(CONFIG_CASES))
def test_the_config_and_the_constructor_say_the_same(case: str) -> None:
    line, kwargs = CONFIG_CASES[case]
    text = "semiaxes: [-1, 0.5, 0.3]\n" if line is None else f"semiaxes: [1.0, 0.5, 0.3]\n{line}\n"
    if line is not None and not line.startswith("cg_offset"):
        text += "cg_offset: 0.05\n"
    with pytest.raises(ConfigError) as info:
        parse_config(text)
    constructed = refusal(lambda: Vehicle(**{**BODY, **kwargs}))
    assert f"{info.value.key_path}: {info.value.message}" == str(constructed)


MOTION_CASES = {
    "fractional axis": (lambda: AxialMotion("s", 1.7, speed=0.5),
                        "axis: unknown axis (got 1.7); expected one of b1, b2, b3 (or 0, 1, 2)"),
    "unknown axis name": (lambda: AxialMotion("s", "b4"),
                          "axis: unknown axis (got 'b4'); expected one of b1, b2, b3 (or 0, 1, 2)"),
    "NaN speed": (lambda: AxialMotion("s", "b1", speed=math.nan),
                  "speed: must be finite (got nan); expected a signed speed in m/s"),
    "speed as text": (lambda: AxialMotion("s", 0, speed="1"),
                      "speed: must be a number (got '1'); expected a signed speed in m/s"),
    "empty name": (lambda: AxialMotion("", 0),
                   "name: must be a non-empty string (got ''); expected a label (quote it if it looks like a number: "
                   "\"1\")"),
    "oblique plane": (lambda: ObliqueMotion("g", "b1b2", speed=1.0),
                      "plane: unknown value (got 'b1b2'); expected one of b1b3, b2b3 (or 0, 1)"),
    "oblique angle": (lambda: ObliqueMotion("g", "b1b3", speed=1.0, angle_deg=400),
                      "angle_deg: is outside the range where the model is meaningful and floating-point arithmetic is "
                      "safe (got 400); expected an angle in degrees from the horizontal body axis, positive toward +b3 "
                      "between -360 and 360 degrees"),
    "state without velocity": (lambda: StateMotion("x", omega=(0, 0, 0)),
                               "velocity: missing value; expected [x, y, z] in m/s"),
    "state not a unit gravity": (lambda: StateMotion("x", omega=(0, 0, 0), velocity=(1, 0, 0),
                                                     gravity_direction=(0, 0, 2)),
                                 "gravity_direction: must be a unit vector (got length 2); expected "
                                 "|gravity_direction| = 1, e.g. [0, 0, 1]"),
    "state both forms": (lambda: StateMotion("x", omega=(0, 0, 0), velocity=(1, 0, 0), pi=(0, 0, 0), p=(1, 0, 0)),
                         "a state needs either omega and velocity, or Pi and P (not both); expected StateMotion(name, "
                         "omega=[..], velocity=[..], gravity_direction=[..]) or StateMotion(name, pi=[..], p=[..], ...)"),
    "negative tolerance": (lambda: Tolerances(growth_rtol=-1),
                           "growth_rtol: must be a single number in (0, 1) (got -1); expected a relative tolerance, a "
                           "number in (0, 1) (default 1e-06)"),
    "derivative name": (lambda: Derivative("Yv", -1.0),
                        "name: not a derivative name (got 'Yv'); did you mean 'Y_v'? expected a force letter X, Y, Z, "
                        "K, M or N, '_', then a product of velocity symbols u, v, w, p, q, r, each optionally in |..| "
                        "(e.g. Y_v, N_uv, X_u|u|)"),
    "derivative value": (lambda: Derivative("Y_v", math.inf),
                         "value: must be finite (got inf); expected a coefficient of Y_v in kg/s (signs as published: "
                         "damping < 0)"),
    "fin area": (lambda: Fin("rudder", "vertical", area=-0.01, x=-0.6, lift_slope=3.1),
                 "area: must be >= 0 (got -0.01); expected a planform area in m^2, >= 0 (0: no fin)"),
    "fin plane": (lambda: Fin("rudder", "sideways", area=0.01, x=-0.6, lift_slope=3.1),
                  "plane: unknown value (got 'sideways'); expected one of vertical, horizontal"),
    "duplicate fins": (lambda: Hydrodynamics(fins=[Fin("a", "vertical", 0.01, -0.6, 3.1)] * 2),
                       "fins[1].name: duplicate fin name (got 'a'); expected a name not already used by fins[0]"),
    "hydrodynamics of the wrong type": (lambda: Vehicle(**BODY, hydrodynamics={"derivatives": {}}),
                                        "hydrodynamics: must be a Hydrodynamics (derivatives and fins) (got a dict); "
                                        "expected a Hydrodynamics (derivatives and fins)"),
}


@pytest.mark.parametrize("case", list(MOTION_CASES))
def test_every_public_constructor_names_the_field(case: str) -> None:
    build, message = MOTION_CASES[case]
    assert str(refusal(build)) == message


def test_motions_take_the_configs_spelling() -> None:
    assert AxialMotion("s", "b3").axis == 2
    g = ObliqueMotion("g", "b2b3", speed=1.0, branch="inverted")
    assert (g.plane, g.branch) == (1, -1)
    assert np.array_equal(AxialMotion("s", np.array([0, 1, 2])).axis, [0, 1, 2])


def test_a_failed_linear_algebra_is_a_numerical_error(monkeypatch: pytest.MonkeyPatch) -> None:
    from vehstab.stability.layers import LAYERS

    def broken(*args, **kwargs):
        raise np.linalg.LinAlgError("SVD did not converge")

    monkeypatch.setattr(LAYERS["ideal"], "analyse", broken)
    with pytest.raises(NumericalError, match="the linear algebra failed"):
        classify(Vehicle(**BODY), AxialMotion("s", 1, 0.5))


def test_overflowing_inputs_are_non_finite_not_non_physical() -> None:
    """A point whose generalized inertia overflows is reported as such, not as 'kinetic
    energy not positive definite ... fix: an explicit inertia'."""
    batch = classify(Vehicle(semiaxes=(1e6, 1e6, 1e6), fluid_density=1e5, cg_offset=1e300), AxialMotion("s", 0))
    assert batch.error(0).startswith("non-finite mass properties")


# --------------------------------------------------------------------------- analyze on arrays

@pytest.mark.parametrize("vehicle, motion", [
    (Vehicle(**BODY), AxialMotion("s", 1, speed=np.array([0.0, 1.5, 2.0]))),
    (Vehicle(semiaxes=(1.0, 0.5, 0.3), cg_offset=np.array([0.01, 0.05])[:, None]),
     AxialMotion("s", "b2", speed=np.linspace(0.0, 2.0, 4))),
    (Vehicle(**BODY), ObliqueMotion("g", "b1b3", speed=0.5, angle_deg=np.array([-20.0, 0.0, 20.0]))),
    (Vehicle(**BODY), StateMotion("x", omega=np.zeros((2, 3)), velocity=[[0.5, 0, 0], [0, 0.5, 0]])),
], ids=["speeds", "cg-by-speed", "oblique-angles", "states"])
def test_analyze_on_arrays_agrees_point_by_point_with_classify(vehicle: Vehicle, motion: object) -> None:
    batch = classify(vehicle, motion)
    results = analyze(vehicle, [motion])
    assert len(results) == len(batch)
    verdicts = batch.verdicts().reshape(-1)
    for i, (r, index) in enumerate(zip(results, np.ndindex(*batch.shape))):
        assert r.name == f"{motion.name}[{','.join(map(str, index))}]"
        assert r.verdict is verdicts[i]
        assert r.growth_rate == batch.growth_rate[i] or (math.isnan(r.growth_rate) and math.isnan(batch.growth_rate[i]))
        assert np.array_equal(r.margin, batch.margin[i], equal_nan=True)
        for key, value in r.parameters.items():
            assert np.ndim(value) == (1 if motion.family == "state" else 0), key


def test_the_issue_example() -> None:
    (v, speeds) = (Vehicle(**BODY), np.array([0, 1.5, 2.0]))
    verdicts = [r.verdict for r in analyze(v, [AxialMotion("s", 1, speed=speeds)])]
    assert verdicts == [Verdict.LYAPUNOV_STABLE, Verdict.UNSTABLE, Verdict.UNSTABLE]
    assert list(classify(v, AxialMotion("s", 1, speed=speeds)).verdicts()) == verdicts


def test_scalar_motions_still_give_one_result_each() -> None:
    results = analyze(Vehicle(**BODY), [AxialMotion("rest", 0), AxialMotion("sway", 1, 0.5)])
    assert [r.name for r in results] == ["rest", "sway"]


# --------------------------------------------------------------------------- results

def test_a_batch_is_shaped_and_short_to_print() -> None:
    cg = np.array([0.01, 0.02, 0.05])[:, None]
    batch = classify(Vehicle(semiaxes=(1.0, 0.5, 0.3), cg_offset=np.broadcast_to(cg, (3, 1))),
                     AxialMotion("s", 1, speed=np.linspace(0, 2, 5)))
    assert batch.shape == (3, 5)
    assert batch.verdicts().shape == batch.codes().shape == batch.values("growth_rate").shape == (3, 5)
    assert batch.values("eigenvalues").shape[:2] == (3, 5) and batch.values("eigenvalues").dtype == complex
    assert batch.errors().shape == (3, 5)
    big = classify(Vehicle(**BODY), AxialMotion("s", 1, speed=np.linspace(0, 2, 2000)))
    assert len(repr(big)) < 200, repr(big)
    assert repr(big).startswith("BatchAnalysis(2,000 points, shape (2000,); ideal: ")
    with pytest.raises(ModelError, match="layer: this batch has no 'dissipative' layer"):
        big.verdicts("dissipative")


def test_verdict_codes_are_public_and_the_same_in_every_layer() -> None:
    assert {v.value: v.code for v in Verdict} == {"unstable": 0, "inconclusive": 1, "spectrally_stable": 2,
                                                   "lyapunov_stable": 3, "asymptotically_stable": 4}
    assert vehstab.VERDICT_CODES[Verdict.UNSTABLE] == 0
    assert Verdict.from_code(3) is Verdict.LYAPUNOV_STABLE and Verdict.from_code(-1) is None


@pytest.mark.slow
def test_to_xarray_and_to_dataframe() -> None:
    pytest.importorskip("xarray")
    pytest.importorskip("pandas")
    cg = np.array([0.01, 0.05])[:, None]
    batch = classify(Vehicle(semiaxes=(1.0, 0.5, 0.3), cg_offset=cg), AxialMotion("s", 1, speed=np.linspace(0, 2, 5)))
    ds = batch.to_xarray()
    assert dict(ds.sizes) == {"cg_offset": 2, "speed": 5, "mode": 9}
    assert np.array_equal(ds["verdict"].values, batch.codes())
    assert list(ds["verdict"].attrs["flag_meanings"].split()) == ["error", "unstable", "inconclusive",
                                                                   "spectrally_stable", "lyapunov_stable"]
    assert np.array_equal(ds["speed"].values, np.linspace(0, 2, 5))
    df = batch.to_dataframe()
    assert len(df) == 10 and list(df.columns[:2]) == ["cg_offset", "speed"]
    assert list(df["verdict"].astype(str)) == [v.value for v in batch.verdicts().reshape(-1)]


@pytest.mark.slow
def test_to_xarray_names_dimensions_as_the_netcdf_file_does(tmp_path: Path) -> None:
    """A batch over a semiaxis and the speed has the dimensions, coordinates and values of
    ``vehstab sweep``'s netCDF file of the same grid: ``semiaxes_0``, not ``semiaxes.0`` (a
    name neither ``ds.sel`` nor ``ds.NAME`` can take), its path in ``parameter``."""
    import dataclasses

    xr = pytest.importorskip("xarray")
    pytest.importorskip("netCDF4")
    config = str(ROOT / "configs" / "triaxial_intermediate.yaml")
    path = tmp_path / "a1.nc"
    res = CliRunner().invoke(app, ["sweep", config, "-e", "sway-slow", "--grid", "semiaxes.0=0.8:1.2:5",
                                   "--grid", "speed=0.5,1.5", "-o", str(path), "-q"])
    assert res.exit_code == 0, res.output
    cfg = vehstab.load_config(config)
    a1 = np.array([0.8, 0.9, 1.0, 1.1, 1.2])
    semiaxes = np.stack(np.broadcast_arrays(a1, 0.5, 0.3), axis=-1)[:, None, :]       # (5, 1, 3)
    motion = dataclasses.replace(cfg.motions[0], speed=np.array([0.5, 1.5]))
    ds = classify(dataclasses.replace(cfg.vehicle, semiaxes=semiaxes), motion).to_xarray()
    with xr.open_dataset(path) as file:
        assert ds["verdict"].dims == file["verdict"].dims == ("semiaxes_0", "speed")
        assert ds["semiaxes_0"].attrs["parameter"] == file["semiaxes_0"].attrs["parameter"] == "semiaxes.0"
        np.testing.assert_array_equal(ds["semiaxes_0"].values, file["semiaxes_0"].values)
        np.testing.assert_array_equal(ds["speed"].values, file["speed"].values)
        for name in ("verdict", "theorem", "theorem_verdict"):
            np.testing.assert_array_equal(ds[name].values, file[name].values)
        for name in ("growth_rate", "margin"):               # the sweep's fast path: round-off apart
            np.testing.assert_allclose(ds[name].values, file[name].values, rtol=1e-9, atol=1e-12)
    codes = ds["verdict"].sel(semiaxes_0=1.0).values
    assert [Verdict.from_code(int(c)) for c in codes] == [Verdict.LYAPUNOV_STABLE, Verdict.UNSTABLE]   # Theorem 2
    # a name-safe Dataset goes to netCDF as it is (the complex eigenvalues aside)
    ds.drop_vars("eigenvalues").to_netcdf(tmp_path / "batch.nc")
    with xr.open_dataset(tmp_path / "batch.nc") as back:
        assert back["verdict"].dims == ("semiaxes_0", "speed")


@pytest.mark.slow
def test_to_xarray_input_varying_along_two_axes_is_a_named_coordinate() -> None:
    """An input that varies along several axes is a coordinate over them, named by the
    same rule (``semiaxes_2``), its path kept in ``parameter``; the axes fall back to dim_k."""
    pytest.importorskip("xarray")
    a3 = np.array([[0.25, 0.3], [0.3, 0.35]])
    semiaxes = np.stack(np.broadcast_arrays(1.0, 0.5, a3), axis=-1)                      # (2, 2, 3)
    ds = classify(Vehicle(semiaxes=semiaxes, cg_offset=0.05), AxialMotion("s", "b2", speed=0.5)).to_xarray()
    assert ds["verdict"].dims == ("dim_0", "dim_1")
    assert ds["semiaxes_2"].dims == ("dim_0", "dim_1") and ds["semiaxes_2"].attrs["parameter"] == "semiaxes.2"
    np.testing.assert_array_equal(ds["semiaxes_2"].values, a3)
    assert not [name for name in ds.variables if not str(name).isidentifier()]


def test_a_stability_result_is_typed_in_every_layer() -> None:
    cfg = vehstab.load_config(vehstab.example("remus100_finned"))
    r = analyze(cfg.vehicle, cfg.motions)[2]
    assert isinstance(r.eigenvalues, np.ndarray) and r.eigenvalues.dtype == complex
    assert r.growth_tol == r.tolerances["growth_tol"] and r.margin == r.energy_casimir["margin"]
    assert set(r.layers) == {"ideal", "dissipative"}
    d = r.layer("dissipative")
    assert isinstance(d.verdict, Verdict) and d.verdict.value == r.dissipative["verdict"]
    assert isinstance(d.eigenvalues, np.ndarray) and d.eigenvalues.dtype == complex
    assert d.growth_rate == r.dissipative["growth_rate"] and d.margin is None
    assert r.layer("ideal").verdict is r.verdict
    assert len(repr(r)) < 200
    back = pickle.loads(pickle.dumps(r))
    assert back.to_dict() == r.to_dict()
    json.dumps(r.to_dict(), allow_nan=False)


# --------------------------------------------------------------------------- the high-level functions

def _cli(*args: str) -> str:
    result = CliRunner().invoke(app, list(args))
    assert result.exit_code == 0, result.stdout
    return result.stdout


def _decode(da, code: int) -> str | None:
    meanings = dict(zip(da.attrs["flag_values"].tolist(), da.attrs["flag_meanings"].split()))
    return None if code == -1 else meanings[code]


@pytest.mark.slow
@pytest.mark.parametrize("config, equilibrium, axes, grid", [
    # a range's values are the decimals it names (k / 200, k / 5: one rounding), not linspace's
    ("remus100_finned", "cruise-1.0", {"hydrodynamics.fins.0.area": np.arange(7) / 200, "speed": [0.5, 1.0]},
     ["hydrodynamics.fins.0.area=0:0.03:7", "speed=0.5,1"]),
    ("remus100", "cruise-1.0", {"speed": np.arange(11) / 5, "cg_offset": [0.01, 0.02, 0.05]},
     ["speed=0:2:11", "cg_offset=0.01,0.02,0.05"]),
    ("oblique_glide", "glide-20", {"angle_deg": np.linspace(-60, 60, 9)}, ["angle_deg=-60:60:9"]),
    ("remus100_autopilot", "cruise-1.0", {"control.gains.rudder.psi": [0.005, 0.02, 0.8], "speed": [0.5, 1.5]},
     ["control.gains.rudder.psi=0.005,0.02,0.8", "speed=0.5,1.5"]),
], ids=["finned", "remus", "glide", "autopilot"])
def test_sweep_grid_equals_the_clis_rows(config: str, equilibrium: str, axes: dict, grid: list[str]) -> None:
    pytest.importorskip("xarray")
    ds = vehstab.sweep_grid(ROOT / "configs" / f"{config}.yaml", equilibrium, **axes)
    dims = {name: name.replace(".", "_") for name in axes}           # Python names (output.netcdf.dimension_name)
    assert list(ds["verdict"].dims) == list(dims.values())
    assert [ds[dim].attrs["parameter"] for dim in ds["verdict"].dims] == list(axes)
    args = [a for spec in grid for a in ("--grid", spec)]
    rows = [json.loads(line) for line in _cli("sweep", str(ROOT / "configs" / f"{config}.yaml"), "-e", equilibrium,
                                              *args, "-f", "jsonl", "-q").splitlines()]
    assert len(rows) == ds["verdict"].size
    flat = {name: ds[name].values.reshape(-1) for name in ds.data_vars}
    for i, row in enumerate(rows):
        for name in axes:
            assert row[name] == ds[dims[name]].values[np.unravel_index(i, ds["verdict"].shape)[list(axes).index(name)]]
        for name, value in row.items():
            if name in axes or name == "error":
                continue
            got = flat[name][i]
            if "flag_values" in ds[name].attrs:
                assert _decode(ds[name], int(got)) == value, (name, i)
            else:
                assert (value is None and math.isnan(got)) or got == value, (name, i)
        assert (row["error"] is None) == (flat["error_code"][i] == -1)


@pytest.mark.slow
def test_sweep_grid_takes_every_kind_of_config() -> None:
    pytest.importorskip("xarray")
    path = ROOT / "configs" / "triaxial_intermediate.yaml"
    cfg = vehstab.load_config(path)
    first = vehstab.sweep_grid(path, "sway-slow", speed=[0.5, 1.5])
    for config in (str(path), path.read_text(), cfg):
        assert first["verdict"].equals(vehstab.sweep_grid(config, "sway-slow", speed=[0.5, 1.5])["verdict"])
    as_dict = {"semiaxes": [1.0, 0.5, 0.3], "cg_offset": 0.05,
               "equilibria": [{"name": "sway", "axis": "b2", "speed": 0.5}]}
    assert vehstab.sweep_grid(as_dict, speed=np.array([0.5, 1.5]))["verdict"].values.tolist() == [3, 0]


SWEEP_REFUSALS = {
    "no axis": ({}, "axes: give at least one axis"),
    "empty axis": ({"speed": []}, "speed: an axis needs at least one value (got an empty sequence)"),
    "unknown parameter": ({"sped": [1.0]}, "sped: unknown parameter 'sped'; did you mean 'speed'?"),
    "repeated values": ({"speed": [1.0, 1.0]}, "speed: values must be distinct"),
    "negative density": ({"fluid_density": [-1.0, 1025.0]}, "fluid_density: fluid_density must be > 0 (got -1 kg/m^3)"),
    "not finite": ({"speed": [0.0, math.inf]}, "speed: values must be finite (got inf)"),
}


@pytest.mark.parametrize("case", list(SWEEP_REFUSALS))
def test_sweep_grid_refuses_bad_axes(case: str) -> None:
    pytest.importorskip("xarray")
    axes, start = SWEEP_REFUSALS[case]
    error = refusal(lambda: vehstab.sweep_grid(ROOT / "configs" / "remus100.yaml", "cruise-1.0", **axes))
    assert str(error).startswith(start), str(error)


def test_sweep_grid_refuses_a_layer_the_config_lacks_and_an_unknown_equilibrium() -> None:
    pytest.importorskip("xarray")
    remus = ROOT / "configs" / "remus100.yaml"
    assert str(refusal(lambda: vehstab.sweep_grid(remus, "cruise-1.0", "dissipative", speed=[1.0]))).startswith(
        "layer: ") and "no 'hydrodynamics' key" in str(refusal(
            lambda: vehstab.sweep_grid(remus, "cruise-1.0", "dissipative", speed=[1.0])))
    assert str(refusal(lambda: vehstab.sweep_grid(remus, None, speed=[1.0]))).startswith("equilibrium: ")
    assert "did you mean 'cruise-1.0'?" in str(refusal(lambda: vehstab.sweep_grid(remus, "cruise1.0", speed=[1.0])))
    prestero = ROOT / "configs" / "remus100_prestero.yaml"
    twin = refusal(lambda: vehstab.sweep_grid(prestero, "cruise-1.0", **{"added_mass.Y_rdot": [1.0],
                                                                          "added_mass.N_vdot": [2.0]}))
    assert str(twin).startswith("added_mass.N_vdot: 'added_mass.N_vdot' is already swept by 'added_mass.Y_rdot'")
    finned = vehstab.sweep_grid(ROOT / "configs" / "remus100_finned.yaml", "cruise-1.0", "dissipative", speed=[1.0])
    assert set(finned.data_vars) == {"dissipative_verdict", "dissipative_growth_rate", "error_code"}


@pytest.mark.slow
@pytest.mark.parametrize("config, args", [
    ("triaxial_intermediate", dict(parameter="speed", equilibrium="sway-slow")),
    ("rising_spinning", dict(parameter="spin", equilibrium="rise-fast", within=(0, 100))),
    ("remus100_finned", dict(parameter="hydrodynamics.fins.0.area", equilibrium="cruise-1.0")),
], ids=["speed", "spin", "fin-area"])
def test_find_thresholds_is_what_boundary_reports(config: str, args: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    """The same thresholds, written alike; the command reaches the very solve find_thresholds
    made (the same config, motion, parameter, interval, samples and rtol: tests/shared_solves.py),
    which it does not repeat."""
    from shared_solves import share_solves

    repeats = share_solves(monkeypatch)
    path = ROOT / "configs" / f"{config}.yaml"
    found = vehstab.find_thresholds(path, **args)
    cli = ["boundary", str(path), "-e", args["equilibrium"], "--solve", args["parameter"], "-f", "json"]
    if "within" in args:
        cli += ["--within", ":".join(str(x) for x in args["within"])]
    doc = json.loads(_cli(*cli))
    assert json.loads(json.dumps(found.to_dicts())) == doc["thresholds"]
    assert list(found.within) == doc["parameter"]["within"]
    assert all(isinstance(t.below, Verdict) and isinstance(t.above, Verdict) for t in found)
    assert repeats == [False, True]


THRESHOLD_REFUSALS = {
    "lo > hi": (dict(parameter="speed", within=(3, 1)), "within: must have lo < hi (got (3, 1))"),
    "negative density": (dict(parameter="fluid_density", within=(-1, 2000)),
                         "within: fluid_density must stay > 0 (got LO = -1 kg/m^3)"),
    "unknown parameter": (dict(parameter="sped"), "parameter 'sped': unknown parameter 'sped'; did you mean 'speed'?"),
    "unavailable parameter": (dict(parameter="mass"), "parameter 'mass': cannot sweep 'mass': the config's mass is "
                                                      "'neutral'"),
    "layer": (dict(parameter="speed", layer="dissipative"), "layer: "),
    "no default interval": (dict(parameter="hydrodynamics.derivatives.N_r"), "parameter 'hydrodynamics.derivatives"
                                                                             ".N_r': cannot sweep"),
    "samples": (dict(parameter="speed", samples=2), "samples: is out of range (got 2); expected a whole number from 3 to "
                                                 "100,000"),
}


@pytest.mark.parametrize("case", list(THRESHOLD_REFUSALS))
def test_find_thresholds_refuses_bad_arguments(case: str) -> None:
    args, start = THRESHOLD_REFUSALS[case]
    error = refusal(lambda: vehstab.find_thresholds(ROOT / "configs" / "triaxial_intermediate.yaml",
                                                    equilibrium="sway-slow", **args))
    assert str(error).startswith(start), str(error)


def test_an_interval_where_the_vehicle_is_not_valid_is_refused_before_the_search() -> None:
    error = refusal(lambda: vehstab.find_thresholds(ROOT / "configs" / "remus100_prestero.yaml", "mass",
                                                    within=(1, 100), equilibrium="cruise-1.0", layer="ideal"))
    assert str(error).startswith("within: at mass = 1 kg the model input is not valid (mass: 1 kg is 96.8 % from "
                                 "the displaced mass 31.03 kg"), str(error)


@pytest.mark.slow
def test_simulate_and_linearize_are_the_commands() -> None:
    path = str(ROOT / "configs" / "remus100.yaml")
    run = vehstab.simulate(path, "cruise-1.0")
    doc = json.loads(_cli("simulate", path, "-e", "cruise-1.0", "-f", "json"))
    assert json.loads(json.dumps(run.to_dict())) == doc["runs"][0]
    cfg = vehstab.load_config(path)
    again = vehstab.simulate(cfg.vehicle, cfg.motions[2])
    assert again.to_dict() == run.to_dict()
    system = vehstab.linearize(path, "cruise-1.0")
    linear = json.loads(_cli("linearize", path, "-e", "cruise-1.0"))
    assert system.a.tolist() == linear["A"] and system.states == linear["states"]
    assert str(refusal(lambda: vehstab.simulate(path, "cruise-1.0", perturbation=0.5))).startswith(
        "perturbation: must be finite and in (0, 0.1] (got 0.5)")
    assert str(refusal(lambda: vehstab.simulate(path, "cruise-1.0", perturbation="1e-3"))).startswith(
        "perturbation: must be a number (got '1e-3')")
    assert str(refusal(lambda: vehstab.simulate(path, "cruise-1.0", seed=-1))).startswith("seed: ")
    assert str(refusal(lambda: vehstab.simulate(cfg.vehicle, "cruise-1.0"))).startswith("motion: with a Vehicle")


@pytest.mark.slow
def test_simulate_steps_are_the_commands_step() -> None:
    """``steps={"z": 0.5}`` is ``--step z=0.5`` (SI in both), and a step no gain uses is a
    ``ModelError`` with the command's words."""
    path = str(ROOT / "configs" / "remus100_autopilot.yaml")
    run = vehstab.simulate(path, "cruise-1.0", duration=20.0, steps={"z": 0.5})
    doc = json.loads(_cli("simulate", path, "-e", "cruise-1.0", "--step", "z=0.5", "--duration", "20", "-f", "json"))
    assert json.loads(json.dumps(run.to_dict())) == doc["runs"][0]
    assert run.closed_loop.summary["steps"][0]["signal"] == "z"
    error = refusal(lambda: vehstab.simulate(path, "cruise-1.0", steps={"v": 0.1}))
    assert str(error).startswith("steps: no gain of the controller uses v")


# --------------------------------------------------------------------------- names, examples, docs

PUBLIC = ("Vehicle", "AxialMotion", "ObliqueMotion", "StateMotion", "Hydrodynamics", "Fin", "Derivative", "Control",
          "analyze", "classify", "sweep_grid", "find_thresholds", "simulate", "linearize", "example", "load_config",
          "parse_config", "Verdict", "Tolerances", "StabilityResult", "BatchAnalysis", "VehstabError", "ConfigError",
          "ModelError", "NumericalError", "OutputError", "MissingDependencyError")


def test_every_public_name_is_exported_and_completes() -> None:
    for name in PUBLIC:
        assert name in vehstab.__all__ and name in dir(vehstab), name
    for name in vehstab.__all__:
        assert getattr(vehstab, name) is not None, name
    namespace: dict = {}
    exec("from vehstab import *", namespace)
    assert set(vehstab.__all__) <= set(namespace)
    assert issubclass(vehstab.MissingDependencyError, ImportError)


def test_every_public_function_documents_parameters_returns_and_raises() -> None:
    for name in ("analyze", "classify", "load_config", "parse_config", "sweep_grid", "find_thresholds", "simulate",
                 "linearize", "example"):
        doc = getattr(vehstab, name).__doc__
        for section in ("Parameters", "Returns", "Raises"):
            assert f"{section}\n    ----" in doc, (name, section)
    assert "list[StabilityResult]" in str(vehstab.analyze.__annotations__["return"])
    assert (Path(vehstab.__file__).parent / "py.typed").exists()


def test_examples_ship_with_the_package(tmp_path: Path) -> None:
    names = vehstab.example_names()
    assert names == sorted(p.stem for p in (ROOT / "configs").glob("*.yaml"))
    path = vehstab.example("remus100")
    assert path.is_absolute() and path.read_text() == (ROOT / "configs" / "remus100.yaml").read_text()
    old = os.getcwd()
    try:
        os.chdir(tmp_path)
        assert vehstab.load_config(vehstab.example("sphere")).vehicle.semiaxes is not None
    finally:
        os.chdir(old)
    assert str(refusal(lambda: vehstab.example("remus"))).startswith(
        "name: no example config named 'remus'; did you mean 'remus100'?")


def _python_blocks(page: Path, section: str | None = None) -> str:
    text = page.read_text()
    if section is not None:
        start = text.index(f"## {section}\n")
        end = text.find("\n## ", start + 1)
        text = text[start:end if end > 0 else None]
    return "\n".join(re.findall(r"```python\n(.*?)```", text, re.S))


def _run_from(tmp_path: Path, code: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)


@pytest.mark.slow
def test_the_readmes_python_runs_outside_the_repository(tmp_path: Path) -> None:
    pytest.importorskip("xarray")
    code = _python_blocks(ROOT / "README.md", "Python API")
    assert "vehstab.example(" in code and "configs/" not in code
    done = _run_from(tmp_path, code)
    assert done.returncode == 0, done.stderr
    assert "0.98" in done.stdout


@pytest.mark.slow
def test_the_api_pages_worked_example_runs(tmp_path: Path) -> None:
    pytest.importorskip("xarray")
    pytest.importorskip("matplotlib")
    done = _run_from(tmp_path, _python_blocks(ROOT / "docs" / "api.md"))
    assert done.returncode == 0, done.stderr
