"""``vehstab sweep``: grid parsing, engines, writers, maps, and the paper's boundaries."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq
from typer.testing import CliRunner

from vehstab.pipeline.analysis import analyze
from vehstab.cli.app import app
from vehstab.config import load_config, parse_config
from vehstab.errors import ConfigError
from vehstab.output.rows import CsvWriter, JsonlWriter, RowSchema, chunk_rows, row_fields
from vehstab.stability.layers import present_layers
from vehstab.physics.mass_properties import mass_properties
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.sweep import DaskEngine, EmbeddedEngine, GriddedResult, build_grid, chunk_bounds

ROOT = Path(__file__).resolve().parent.parent
TRIAXIAL = str(ROOT / "configs" / "triaxial_intermediate.yaml")
RISING = str(ROOT / "configs" / "rising_spinning.yaml")
REMUS = str(ROOT / "configs" / "remus100.yaml")
runner = CliRunner()
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# Bottom-heavy triaxial vehicle translating along its intermediate axis b2 (m1 < m2 < m3):
# Theorem 2 makes it stable below U* = sqrt(m g l / ((1/m2 - 1/m3) m2^2)).
THEOREM2_CONFIG = """\
name: triaxial test vehicle
semiaxes: [1.0, 0.5, 0.25]
cg_offset: 0.05
equilibria:
  - name: sway
    axis: b2
    speed: 0.5
"""
# Axisymmetric about b3, rising along b3 with spin (Theorem 3).
THEOREM3_CONFIG = """\
name: axisymmetric riser
semiaxes: [0.15, 0.15, 0.6]
cg_offset: 0.01
equilibria:
  - name: rise
    axis: b3
    speed: 1.0
    spin: 30.0
"""


def sweep_all(grid, chunk_size: int = 50_000) -> list:
    return list(EmbeddedEngine().run(grid, Tolerances(), chunk_bounds(grid.size, chunk_size)))


def rows_of(grid, chunk_size: int = 50_000) -> list[dict]:
    return [row for chunk in sweep_all(grid, chunk_size) for row in chunk_rows(chunk, RowSchema.of(present_layers(grid.vehicle), grid.vehicle))]


def invoke(*args: str):
    return runner.invoke(app, ["sweep", *args])


# --------------------------------------------------------------------------- grid

def test_grid_is_c_ordered_cartesian_with_inclusive_ranges() -> None:
    grid = build_grid(load_config(TRIAXIAL), ["speed=0:2:5", "cg_offset=0.01,0.05,0.1"], "sway-slow")
    assert grid.shape == (5, 3) and grid.size == 15
    np.testing.assert_array_equal(grid.axes[0].values, np.linspace(0, 2, 5))
    values = grid.values_at(0, 15)
    s, c = np.meshgrid(grid.axes[0].values, grid.axes[1].values, indexing="ij")
    np.testing.assert_array_equal(values["speed"], s.ravel())
    np.testing.assert_array_equal(values["cg_offset"], c.ravel())
    assert chunk_bounds(15, 4) == [(0, 4), (4, 8), (8, 12), (12, 15)]


def test_semiaxis_component_overrides_only_that_component() -> None:
    grid = build_grid(load_config(TRIAXIAL), ["semiaxes.2=0.2,0.3"], "sway-slow")
    vehicle, motion = grid.batch(0, 2)
    np.testing.assert_array_equal(np.asarray(vehicle.semiaxes), [[1.0, 0.5, 0.2], [1.0, 0.5, 0.3]])
    assert motion.speed == 0.5 and vehicle.cg_offset == 0.05


def test_parameters_follow_the_motion_family() -> None:
    cfg = parse_config("semiaxes: [1.0, 0.5, 0.3]\ncg_offset: 0.05\nequilibria:\n"
                       "  - {name: glide, family: oblique, plane: b1b3, speed: 0.5, angle_deg: 20}\n")
    grid = build_grid(cfg, ["angle_deg=0,45", "speed=0.2,1"])
    vehicle, motion = grid.batch(0, 4)
    np.testing.assert_array_equal(motion.angle_deg, [0, 0, 45, 45])
    with pytest.raises(ConfigError, match="family 'oblique', which has no spin"):
        build_grid(cfg, ["spin=0,1"])


# --------------------------------------------------------------------------- physics

@pytest.mark.parametrize("path, equilibrium, specs", [
    (TRIAXIAL, "sway-slow", ["cg_offset=-0.02,0,0.02,0.05", "speed=0,0.4,0.9,1.5"]),
    (RISING, "rise-fast", ["speed=0,0.3,1", "spin=0,30,60"]),
    (TRIAXIAL, "sway-slow", ["semiaxes.0=0.6,1,1.4", "fluid_density=1000,1025"]),
])
def test_sweep_equals_analyze_point_by_point(path: str, equilibrium: str, specs: list[str]) -> None:
    cfg = load_config(path)
    grid = build_grid(cfg, specs, equilibrium)
    rows = rows_of(grid, chunk_size=5)
    assert len(rows) == grid.size
    for row in rows:
        vehicle, motion = cfg.vehicle, grid.motion
        for name in grid.names:
            if name.startswith("semiaxes."):
                semi = list(vehicle.semiaxes)
                semi[int(name[-1])] = row[name]
                vehicle = dataclasses.replace(vehicle, semiaxes=tuple(semi))
            elif name in ("speed", "spin"):
                motion = dataclasses.replace(motion, **{name: row[name]})
            else:
                vehicle = dataclasses.replace(vehicle, **{name: row[name]})
        expected = analyze(vehicle, [motion])[0].to_dict()
        assert row["verdict"] == expected["verdict"], row
        assert row["growth_rate"] == pytest.approx(expected["growth_rate"], rel=1e-9, abs=1e-12)
        assert row["margin"] == pytest.approx(expected["energy_casimir"]["margin"], rel=1e-9, abs=1e-12)
        theorem = expected["theorem"]
        assert row["theorem"] == (theorem["id"] if theorem else None)
        assert row["theorem_verdict"] == (theorem["verdict"] if theorem else None)
        assert row["error"] == expected["error"]


def _last_before_first_after(values: np.ndarray, stable: np.ndarray) -> tuple[float, float]:
    """The last stable value and the first unstable one (the grid brackets the boundary)."""
    first_bad = int(np.argmax(~stable))
    assert stable[:first_bad].all() and not stable[first_bad:].any()
    return float(values[first_bad - 1]), float(values[first_bad])


def test_theorem2_speed_boundary_where_the_closed_form_says() -> None:
    cfg = parse_config(THEOREM2_CONFIG)
    mp = mass_properties(cfg.vehicle)
    m1, m2, m3 = mp.mass_diag
    assert m1 < m2 < m3
    u_star = math.sqrt(float(mp.mgl) / ((1 / m2 - 1 / m3) * m2**2))
    grid = build_grid(cfg, [f"speed=0.01:{2 * u_star:.6f}:97"])
    chunks = sweep_all(grid)
    verdict = np.concatenate([c.columns["verdict"] for c in chunks])
    speeds = grid.axes[0].values
    assert set(np.concatenate([c.columns["theorem"] for c in chunks])) == {1}
    lo, hi = _last_before_first_after(speeds, verdict == 3)
    assert lo < u_star < hi and hi - lo == pytest.approx(speeds[1] - speeds[0])
    assert np.all(verdict[speeds > u_star] == 0)


def test_theorem3_cg_boundaries_where_the_closed_forms_say() -> None:
    """Spectral boundary mgl = (1/m3-1/m1) P3^2 - Pi3^2/(4 I_eff) (I_eff = 1/A11 depends on l)
    and the energy-Casimir one mgl = (1/m3-1/m1) P3^2, along cg_offset."""
    cfg = parse_config(THEOREM3_CONFIG)
    u, w = 1.0, 30.0

    def spectral(l: float) -> float:
        mp = mass_properties(dataclasses.replace(cfg.vehicle, cg_offset=l))
        m1, _, m3 = mp.mass_diag
        i_eff = 1.0 / mp.inv_a[0, 0]
        return float(mp.mgl - (1 / m3 - 1 / m1) * (m3 * u) ** 2 + (mp.inertia_diag[2] * w) ** 2 / (4 * i_eff))

    mp0 = mass_properties(cfg.vehicle)
    m1, _, m3 = mp0.mass_diag
    l_ec = float((1 / m3 - 1 / m1) * (m3 * u) ** 2 / (mp0.mass * cfg.vehicle.gravity))
    l_spec = brentq(spectral, 1e-6, l_ec)
    assert 0 < l_spec < l_ec
    grid = build_grid(cfg, [f"cg_offset={l_spec / 2:.8f}:{1.5 * l_ec:.8f}:121"])
    verdict = np.concatenate([c.columns["verdict"] for c in sweep_all(grid)])
    cg = grid.axes[0].values
    step = cg[1] - cg[0]
    lo, hi = _last_before_first_after(cg, verdict == 0)            # unstable below l_spec
    assert lo < l_spec < hi and hi - lo == pytest.approx(step)
    stable = verdict[cg > l_spec]
    lo, hi = _last_before_first_after(cg[cg > l_spec], stable == 2)  # spectrally stable up to l_ec
    assert lo < l_ec < hi
    assert np.all(stable[cg[cg > l_spec] > l_ec] == 3)


def fail_at_speed(monkeypatch: pytest.MonkeyPatch, speed: float) -> None:
    """The sweep engine's classify raises LinAlgError for a chunk holding ``speed``."""
    import vehstab.sweep.engine as engine

    real = engine.classify

    def flaky(vehicle, motion, tol):
        if np.any(np.asarray(motion.speed) == speed):
            raise np.linalg.LinAlgError("eigenvalues did not converge")
        return real(vehicle, motion, tol)

    monkeypatch.setattr(engine, "classify", flaky)


def test_failing_point_becomes_an_error_row_not_a_dead_sweep(monkeypatch: pytest.MonkeyPatch) -> None:
    import vehstab.sweep.engine as engine

    fail_at_speed(monkeypatch, 0.7)
    grid = build_grid(load_config(TRIAXIAL), ["speed=0.1,0.4,0.7,1.0,1.3"], "sway-slow")
    rows = [r for c in engine.EmbeddedEngine().run(grid, Tolerances(), chunk_bounds(5, 5)) for r in chunk_rows(c, RowSchema.of(present_layers(grid.vehicle), grid.vehicle))]
    assert [r["verdict"] is None for r in rows] == [False, False, True, False, False]
    assert "did not converge" in rows[2]["error"] and rows[2]["growth_rate"] is None


def test_extreme_inputs_are_rows_with_errors_not_crashes() -> None:
    """Speeds up to the grid's bound (1e8 m/s) are rows, with an error where a point fails;
    beyond it (1e150, 1e300: meaningless, and overflowing into null columns) the grid is
    refused before any work (issue 20, item 17)."""
    res = invoke(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=1,1e7,1e8", "--grid", "cg_offset=0.05,0.5",
                 "-f", "jsonl", "-q")
    assert res.exit_code == 0, res.output
    rows = [json.loads(line) for line in res.stdout.splitlines()]
    assert len(rows) == 6 and rows[0]["error"] is None and rows[1]["error"] is not None
    assert "NaN" not in res.stdout and "Infinity" not in res.stdout
    res = invoke(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=1,1e150,1e300", "-f", "jsonl", "-q")
    assert res.exit_code == 2 and res.stdout == ""
    assert "(got value 2 of the list = 1e+150)" in res.stderr


# --------------------------------------------------------------------------- engines

@pytest.mark.slow
def test_dask_engine_equals_embedded_engine_on_a_local_cluster() -> None:
    grid = build_grid(load_config(TRIAXIAL), ["cg_offset=0,0.01,0.05", "speed=0:1.5:12"], "sway-slow")
    chunks = chunk_bounds(grid.size, 7)
    embedded = list(EmbeddedEngine().run(grid, Tolerances(), chunks))
    with DaskEngine(workers=2) as engine:
        assert len(engine.client.scheduler_info()["workers"]) == 2
        distributed = list(engine.run(grid, Tolerances(), chunks))
    assert [(c.start, c.stop) for c in distributed] == chunks
    for a, b in zip(embedded, distributed):
        np.testing.assert_array_equal(a.columns["verdict"], b.columns["verdict"])
        np.testing.assert_array_equal(a.columns["theorem"], b.columns["theorem"])
        np.testing.assert_array_equal(a.columns["theorem_verdict"], b.columns["theorem_verdict"])
        np.testing.assert_allclose(a.columns["growth_rate"], b.columns["growth_rate"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.columns["margin"], b.columns["margin"], rtol=0, atol=1e-12)
        assert a.errors == b.errors


@pytest.mark.slow
def test_embedded_engine_imports_no_dask_xarray_or_matplotlib() -> None:
    code = ("import sys\nfrom typer.testing import CliRunner\nfrom vehstab.cli.app import app\n"
            f"r = CliRunner().invoke(app, ['sweep', {TRIAXIAL!r}, '-e', 'sway-slow', '--grid', 'speed=0:1:3', '-q'])\n"
            "assert r.exit_code == 0, r.output\n"
            "print(sorted(m for m in ('dask', 'distributed', 'xarray', 'matplotlib') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


# --------------------------------------------------------------------------- writers

def test_jsonl_writer_flushes_every_chunk() -> None:
    class Recorder(io.StringIO):
        def __init__(self) -> None:
            super().__init__()
            self.seen_at_flush: list[int] = []

        def flush(self) -> None:
            self.seen_at_flush.append(self.getvalue().count("\n"))

    grid = build_grid(load_config(TRIAXIAL), ["speed=0:1:10"], "sway-slow")
    stream = Recorder()
    writer = JsonlWriter(stream, grid.names, grid.size, RowSchema.of(present_layers(grid.vehicle), grid.vehicle))
    results = EmbeddedEngine().run(grid, Tolerances(), chunk_bounds(grid.size, 3))
    writer.write(next(results))
    # the first rows are readable while the rest of the grid is still uncomputed
    assert stream.seen_at_flush == [3]
    assert json.loads(stream.getvalue().splitlines()[0])["speed"] == 0.0
    for chunk in results:
        writer.write(chunk)
    assert stream.seen_at_flush == [3, 6, 9, 10]


def test_csv_writer_header_and_flushes() -> None:
    grid = build_grid(load_config(TRIAXIAL), ["speed=0:1:4"], "sway-slow")
    stream = io.StringIO()
    writer = CsvWriter(stream, grid.names, grid.size, RowSchema.of(present_layers(grid.vehicle), grid.vehicle))
    for chunk in sweep_all(grid, 2):
        writer.write(chunk)
    lines = stream.getvalue().splitlines()
    assert lines[0] == ",".join(row_fields(grid.names, RowSchema.of(present_layers(grid.vehicle), grid.vehicle))) and len(lines) == 5


def test_jsonl_and_csv_round_trip(tmp_path: Path) -> None:
    specs = ["cg_offset=0,0.05", "speed=0:1.5:4"]
    grid = build_grid(load_config(TRIAXIAL), specs, "sway-slow")
    expected = rows_of(grid)
    grid_args = [a for s in specs for a in ("--grid", s)]
    jl, cs = tmp_path / "s.jsonl", tmp_path / "s.csv"
    for fmt, path in (("jsonl", jl), ("csv", cs)):
        res = invoke(TRIAXIAL, "-e", "sway-slow", *grid_args, "-f", fmt, "-o", str(path), "--chunk-size", "3", "-q")
        assert res.exit_code == 0, res.output
        assert res.stdout == ""
    assert [json.loads(line) for line in jl.read_text().splitlines()] == expected
    with cs.open(newline="") as fh:
        got = list(csv.DictReader(fh))
    assert len(got) == len(expected)
    for g, e in zip(got, expected):
        assert list(g) == list(e)
        for key, value in e.items():
            if value is None:
                assert g[key] == ""
            elif isinstance(value, float):
                assert float(g[key]) == value
            else:
                assert g[key] == value
    assert not list(tmp_path.glob(".*.tmp"))      # atomic writes leave no temp files


def test_netcdf_round_trip(tmp_path: Path) -> None:
    import xarray as xr

    cfg = load_config(RISING)
    grid = build_grid(cfg, ["speed=0:1:5", "spin=0,30,60"], "rise-fast")
    path = tmp_path / "s.nc"
    res = invoke(RISING, "-e", "rise-fast", "--grid", "speed=0:1:5", "--grid", "spin=0,30,60",
                 "-f", "netcdf", "-o", str(path), "-q")
    assert res.exit_code == 0, res.output
    expected = GriddedResult(grid)
    for chunk in sweep_all(grid):
        expected.add(chunk)
    with xr.open_dataset(path) as ds:
        assert ds["verdict"].dims == ("speed", "spin") and ds["verdict"].dtype == np.int8
        np.testing.assert_array_equal(ds["speed"].values, np.linspace(0, 1, 5))
        assert ds["speed"].attrs["units"] == "m/s" and ds["spin"].attrs["units"] == "rad/s"
        assert ds["growth_rate"].attrs["units"] == "1/s"
        for name in ("verdict", "theorem_verdict", "theorem"):
            np.testing.assert_array_equal(ds[name].values, expected.gridded(name))
        for name in ("growth_rate", "margin"):
            np.testing.assert_array_equal(ds[name].values, expected.gridded(name))
        assert list(ds["verdict"].attrs["flag_values"]) == [-1, 0, 1, 2, 3]
        assert ds["verdict"].attrs["flag_meanings"].split() == [
            "error", "unstable", "inconclusive", "spectrally_stable", "lyapunov_stable"]
        assert json.loads(ds.attrs["tolerances"]) == Tolerances().to_dict()
        assert ds.attrs["vehstab_version"]
        again = parse_config(ds.attrs["config"])
        assert again.vehicle == cfg.vehicle and again.motions[0] == grid.motion


def test_table_small_grid_and_summary_for_large(tmp_path: Path) -> None:
    res = invoke(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:2:5", "-f", "table", "-q")
    assert res.exit_code == 0 and "lyapunov_stable" in res.stdout and "Thm 2" in res.stdout
    res = invoke(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:2:201", "-f", "table", "-q")
    assert res.exit_code == 0 and "summary" in res.stdout and "201 grid points" in res.stdout
    assert "unstable" in res.stdout and "lyapunov_stable" in res.stdout


# --------------------------------------------------------------------------- maps

@pytest.mark.slow
@pytest.mark.parametrize("path, args", [
    (TRIAXIAL, ["-e", "sway-slow", "--grid", "speed=0:2:41"]),
    (TRIAXIAL, ["-e", "sway-slow", "--grid", "speed=0:2:30", "--grid", "cg_offset=0:0.1:25"]),
    (RISING, ["-e", "rise-fast", "--grid", "speed=0:1.5:20", "--grid", "spin=0:100:3",
              "--grid", "cg_offset=0.005:0.02:12", "--plot-slice", "spin=50"]),
])
def test_plot_writes_a_png(tmp_path: Path, path: str, args: list[str]) -> None:
    png = tmp_path / "map.png"
    res = invoke(path, *args, "--plot", str(png), "-o", str(tmp_path / "rows.jsonl"), "-q")
    assert res.exit_code == 0, res.output
    data = png.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 10_000


def test_closed_form_overlay_roots_match_theorem2() -> None:
    """The 1-D overlay solves the theorems' registry itself: Theorem 2's pitch condition
    crosses at +-U*, the others (axis, bottom-heavy) nowhere along the speed."""
    from vehstab.sweep.overlays import theorem_roots

    cfg = parse_config(THEOREM2_CONFIG)
    mp = mass_properties(cfg.vehicle)
    _, m2, m3 = mp.mass_diag
    u_star = math.sqrt(float(mp.mgl) / ((1 / m2 - 1 / m3) * m2**2))
    grid = build_grid(cfg, ["speed=-2:2:5"])
    roots = {condition.id: found for condition, found in theorem_roots(grid, "leonard1997-theorem2", "speed", -2.0,
                                                                        2.0, {})}
    assert roots["axis"] == [] and roots["bottom-heavy"] == []
    np.testing.assert_allclose(roots["pitch"], [-u_star, u_star], rtol=1e-10)


def test_plot_needs_slices_beyond_two_parameters() -> None:
    res = invoke(RISING, "-e", "rise-fast", "--grid", "speed=0:1:3", "--grid", "spin=0:60:3",
                 "--grid", "cg_offset=0.01,0.02", "--plot", "x.png", "-q")
    assert res.exit_code == 2
    assert "--plot-slice" in res.stderr and "speed, spin, cg_offset" in res.stderr


# --------------------------------------------------------------------------- usage errors

@pytest.mark.parametrize("spec, needle", [
    ("sped=0:1:3", "unknown parameter 'sped'; did you mean 'speed'? expected one of speed, spin"),
    ("speed=0:1:0", "NUM must be between 1"),
    ("speed=0:1:2.5", "NUM must be a whole number"),
    ("speed=zero:1:3", "START is not a number"),
    ("speed=0:nan:3", "STOP must be finite"),
    ("speed=0:1", "exactly three fields"),
    ("speed", "expected PARAM=START:STOP:NUM"),
    ("semiaxes.1=0:1:3", "semiaxes.1 must be > 0"),
    ("gravity=1e4,1", "gravity must lie between"),
    ("mass=1:2:3", "cannot sweep 'mass'"),
    ("inertia.0=1,2", "cannot sweep 'inertia.0'"),
    ("speed=1,1", "values must be distinct"),
    ("spin=0:1:3", "not a relative equilibrium"),
])
def test_bad_grid_specs_exit_2_with_one_clear_line(spec: str, needle: str) -> None:
    res = invoke(TRIAXIAL, "-e", "sway-slow", "--grid", spec)
    assert res.exit_code == 2, res.output
    assert res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vehstab: error:") and needle in lines[0], lines


def test_duplicate_axis_and_equilibrium_choice_are_usage_errors() -> None:
    res = invoke(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:1:3", "--grid", "speed=2,3")
    assert res.exit_code == 2 and "already swept" in res.stderr
    res = invoke(TRIAXIAL, "--grid", "speed=0:1:3")
    assert res.exit_code == 2 and "'sway-slow', 'sway-fast', 'surge'" in res.stderr
    res = invoke(TRIAXIAL, "-e", "nope", "--grid", "speed=0:1:3")
    assert res.exit_code == 2 and "no equilibrium named 'nope'" in res.stderr
    res = invoke(TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:1:3", "-f", "netcdf")
    assert res.exit_code == 2 and "--output" in res.stderr


def test_build_grid_raises_config_error() -> None:
    with pytest.raises(ConfigError, match="unknown parameter"):
        build_grid(load_config(TRIAXIAL), ["foo=1,2"], "sway-slow")


@pytest.mark.slow
def test_bad_grid_via_subprocess() -> None:
    out = subprocess.run([sys.executable, "-m", "vehstab", "sweep", REMUS, "-e", "rest", "--grid", "speed=0:1:-4"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stderr
    assert out.stdout == ""
    assert out.stderr.count("\n") == 1 and "NUM must be between 1" in out.stderr
    assert "Traceback" not in out.stderr


def test_non_physical_points_are_named_in_rows_and_map_legend() -> None:
    """Beyond (m l)^2 = min(I1 m2, I2 m1) the kinetic energy is indefinite: rows say
    "non-physical", with the fix, and so does the map legend of the failed cells; points
    inside stay classified."""
    from vehstab.output.maps import error_legend
    from vehstab.sweep.overlays import plan_plot

    cfg = load_config(REMUS)
    grid = build_grid(cfg, ["speed=0.5,1", "cg_offset=0.02,0.2"], "cruise-1.0")
    mp = mass_properties(cfg.vehicle)
    (i1, i2, _), (m1, m2, _) = mp.inertia_diag, mp.mass_diag
    critical = float(np.sqrt(min(i1 * m2, i2 * m1)) / mp.mass)
    assert 0.02 < critical < 0.2
    result = GriddedResult(grid)
    rows = []
    for chunk in sweep_all(grid):
        result.add(chunk)
        rows.extend(chunk_rows(chunk, RowSchema.of(present_layers(grid.vehicle), grid.vehicle)))
    for row in rows:
        if row["cg_offset"] > critical:
            assert row["verdict"] is None
            assert row["error"].startswith("non-physical: kinetic energy not positive definite")
            assert "fix: an explicit inertia that includes m l^2 about b1 and b2" in row["error"]
        else:
            assert row["verdict"] == "unstable" and row["error"] is None
    legend = error_legend(result, plan_plot(grid))
    assert legend.startswith("non-physical: kinetic energy not positive definite")
    assert "fix: an explicit inertia that includes m l^2 about b1 and b2" in legend


@pytest.mark.slow
def test_map_legend_fits_in_the_figure(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The non-physical label and the theorem summary are long; the legend (3 columns) must
    still lie inside the figure, not be clipped at its sides."""
    from vehstab.output.maps import plot_map
    from vehstab.stability.layers import LAYERS
    from vehstab.sweep.overlays import map_overlay, plan_plot

    grid = build_grid(load_config(REMUS), ["speed=0:2:41", "cg_offset=0.01:0.12:41"], "cruise-1.0")
    result = GriddedResult(grid)
    for chunk in sweep_all(grid):
        result.add(chunk)
    plan, layer = plan_plot(grid), LAYERS["ideal"]
    fig = plot_map(result, plan, map_overlay(result, plan, layer), str(tmp_path / "map.png"), layer)
    renderer = fig.canvas.get_renderer()
    box, frame = fig.legends[0].get_window_extent(renderer), fig.bbox
    assert frame.x0 <= box.x0 and box.x1 <= frame.x1, (box, frame)


def test_a_refusal_lists_each_indexed_family_once():
    """A scheduled config has 48 knots: the list of what can be swept writes each run of
    indices once (control.schedule.gains.rudder.psi.0..3, semiaxes.0..2), and no name is lost."""
    from vehstab.sweep.grid import compact_names

    assert compact_names(["speed", "semiaxes.0", "semiaxes.1", "semiaxes.2", "fins.0.area", "fins.1.area",
                          "g.psi.0", "g.psi.1", "g.r.0", "g.r.2", "delay.3"]) == (
        "speed, semiaxes.0..2, fins.0.area, fins.1.area, g.psi.0..1, g.r.0, g.r.2, delay.3")
    res = runner.invoke(app, ["sweep", REMUS, "-e", "cruise-1.0", "--grid", "bogus=0:1:3"])
    assert res.exit_code == 2
    assert "expected one of speed, spin, cg_offset, fluid_density, gravity, semiaxes.0..2" in res.output
