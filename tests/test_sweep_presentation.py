"""What a sweep's rows, netCDF file and map say (issue 23 §5).

* A range's grid values are the decimals the spec names: the k-th value of START:STOP:NUM
  is the double nearest the exact START + k (STOP - START) / (NUM - 1), so ``0.1:0.5:5``
  prints 0.3 in CSV, JSONL and the table, not 0.30000000000000004.
* netCDF/xarray dimensions are Python identifiers (``control_gains_rudder_psi``) with the
  parameter's path in the coordinate's ``parameter`` attribute.
* The map's title says which of the motion's values are swept instead of naming a motion
  whose name carries a value, and its legend lists the verdicts that occur, only.
"""

from __future__ import annotations

import json
import random
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vehstab.cli.app import app
from vehstab.config import load_config
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.sweep import EmbeddedEngine, GriddedResult, build_grid, chunk_bounds

ROOT = Path(__file__).resolve().parent.parent
REMUS = str(ROOT / "configs" / "remus100.yaml")
AUTOPILOT = str(ROOT / "configs" / "remus100_autopilot.yaml")
runner = CliRunner()


def sweep(*args: str):
    return runner.invoke(app, ["sweep", *args, "-q"])


def nearest(start: str, stop: str, num: int) -> list[float]:
    """The reference: each value as an exact fraction, rounded once by ``float``."""
    a, b = Fraction(start), Fraction(stop)
    return [float(a + (b - a) * k / (num - 1)) if num > 1 else float(a) for k in range(num)]


@pytest.mark.parametrize("start, stop, num", [
    ("0.1", "0.5", 5), ("0", "1", 4), ("-0.3", "0.3", 7), ("0", "2", 201), ("1e-30", "5e-30", 5),
    ("0.7", "2", 3), ("2", "0.1", 20), ("0", "3", 100_001), ("1e300", "1.5e300", 6), ("0.25", "0.25", 1)])
def test_a_range_is_the_nearest_double_of_each_exact_value(start: str, stop: str, num: int) -> None:
    from vehstab.sweep.grid import decimal_range

    got = decimal_range(Fraction(start), Fraction(stop), num)
    if num > 10_000:                                         # the reference is slow: a sample
        ks = np.linspace(0, num - 1, 997).astype(int)
        ref = [float(Fraction(start) + (Fraction(stop) - Fraction(start)) * int(k) / (num - 1)) for k in ks]
        assert got[ks].tolist() == ref
    else:
        assert got.tolist() == nearest(start, stop, num)


def test_random_decimal_ranges() -> None:
    from vehstab.sweep.grid import decimal_range

    rng = random.Random(23)
    for _ in range(300):
        digits = rng.randint(0, 6)
        lo, hi = (f"{rng.randint(-10**6, 10**6) / 10**digits:.{digits}f}" for _ in range(2))
        num = rng.randint(2, 60)
        if Fraction(lo) == Fraction(hi):
            continue
        assert decimal_range(Fraction(lo), Fraction(hi), num).tolist() == nearest(lo, hi, num), (lo, hi, num)


def test_rows_print_the_decimals_the_spec_names(tmp_path: Path) -> None:
    spec = ("-e", "cruise-1.0", "--grid", "speed=0.1:0.5:5")
    res = sweep(REMUS, *spec, "-f", "csv")
    assert res.exit_code == 0, res.output
    assert [line.split(",")[0] for line in res.stdout.splitlines()[1:]] == ["0.1", "0.2", "0.3", "0.4", "0.5"]
    lines = sweep(REMUS, *spec, "-f", "jsonl").stdout.splitlines()
    assert [line.split(",")[0] for line in lines] == [f'{{"speed": {v}' for v in ("0.1", "0.2", "0.3", "0.4", "0.5")]
    assert [json.loads(line)["speed"] for line in lines] == [0.1, 0.2, 0.3, 0.4, 0.5]
    table = sweep(REMUS, *spec, "--grid", "cg_offset=0.012345,0.02", "-f", "table").stdout
    assert "0.30000000000000004" not in table and "│   0.3 │  0.012345 │" in table   # not cut to 4 digits


def test_netcdf_dimensions_are_identifiers_with_the_path_in_an_attribute(tmp_path: Path) -> None:
    xr = pytest.importorskip("xarray")
    pytest.importorskip("netCDF4")
    out = tmp_path / "gain.nc"
    res = sweep(AUTOPILOT, "-e", "cruise-1.0", "--grid", "control.gains.rudder.psi=0:0.04:5", "--grid",
                "speed=0.5,1", "-o", str(out))
    assert res.exit_code == 0, res.output
    with xr.open_dataset(out) as ds:
        assert ds["closed_loop_verdict"].dims == ("control_gains_rudder_psi", "speed")
        assert ds["control_gains_rudder_psi"].attrs["parameter"] == "control.gains.rudder.psi"
        assert ds["speed"].attrs["parameter"] == "speed"
        assert ds.control_gains_rudder_psi.values.tolist() == [0.0, 0.01, 0.02, 0.03, 0.04]
        one = ds.sel(control_gains_rudder_psi=0.02, speed=1.0)
        assert one["closed_loop_verdict"].ndim == 0
        assert json.loads(ds.attrs["parameters"]) == {"control_gains_rudder_psi": "control.gains.rudder.psi",
                                                      "speed": "speed"}
        assert "U swept" in ds.attrs["title"] and "cruise-1.0:" not in ds.attrs["title"]
    import vehstab

    api = vehstab.sweep_grid(AUTOPILOT, "cruise-1.0", **{"control.gains.rudder.psi": [0.0, 0.02], "speed": [1.0]})
    assert api["error_code"].dims == api["verdict"].dims == ("control_gains_rudder_psi", "speed")
    assert api.sel(control_gains_rudder_psi=0.02)["verdict"].shape == (1,)


def _map(specs: list[str], config: str, tmp_path: Path):
    from vehstab.output.maps import categories, plot_map
    from vehstab.stability.layers import default_layer
    from vehstab.sweep.overlays import map_overlay, plan_plot

    cfg = load_config(config)
    grid = build_grid(cfg, specs, "cruise-1.0")
    result = GriddedResult(grid)
    for chunk in EmbeddedEngine().run(grid, Tolerances(), chunk_bounds(grid.size)):
        result.add(chunk)
    plan, layer = plan_plot(grid), default_layer(cfg.vehicle)
    fig = plot_map(result, plan, map_overlay(result, plan, layer), str(tmp_path / "map.png"), layer)
    names = {label for label, _ in categories(layer).values()}
    verdicts = [t.get_text() for t in fig.legends[0].get_texts() if t.get_text() in names]
    return verdicts, fig.axes[0].get_title()


@pytest.mark.slow
def test_map_title_says_what_is_swept_and_the_legend_only_what_occurs(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    legend, title = _map(["control.gains.rudder.psi=0:0.1:6", "speed=0.2:1.5:6"], AUTOPILOT, tmp_path)
    assert "along b1, U swept, ω = 0 rad/s, l = 0.02 m (from the config's cruise-1.0)" in title
    assert "cruise-1.0:" not in title
    assert legend == ["asymptotically stable", "unstable"]
    legend, title = _map(["speed=0.5:1.5:3"], REMUS, tmp_path)                   # 1-D: the same rule
    assert "U swept" in title and legend == ["unstable"]
    legend, title = _map(["cg_offset=0.01,0.02"], REMUS, tmp_path)                # the motion's own values kept
    assert "cruise-1.0: along b1, U = 1 m/s, ω = 0 rad/s, l swept" in title and legend == ["unstable"]


def test_sweep_grid_dataframe_shows_the_words_the_csv_rows_show() -> None:
    """Issue 23 §7: ``sweep_grid(...).to_dataframe()`` gave int8 codes where
    ``BatchAnalysis.to_dataframe()`` and the CSV rows give words.  The Dataset keeps its CF
    flags; its DataFrame shows the words, a missing code (-1) as missing."""
    import csv
    import io

    pd = pytest.importorskip("pandas")
    import vehstab

    gains = [0.0, 0.02, 0.8]
    ds = vehstab.sweep_grid(AUTOPILOT, "cruise-1.0", **{"control.gains.rudder.psi": gains, "speed": [0.5, 1.5]})
    assert ds["closed_loop_verdict"].dtype == np.int8 and "flag_meanings" in ds["closed_loop_verdict"].attrs
    frame = ds.to_dataframe()
    res = sweep(AUTOPILOT, "-e", "cruise-1.0", "--grid", "control.gains.rudder.psi=0,0.02,0.8", "--grid",
                "speed=0.5,1.5", "-f", "csv")
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader(io.StringIO(res.stdout)))
    for column in ("verdict", "theorem", "theorem_verdict", "dissipative_verdict", "closed_loop_verdict"):
        assert isinstance(frame[column].dtype, pd.CategoricalDtype), column
        got = ["" if pd.isna(x) else x for x in frame[column].tolist()]
        assert got == [row[column] for row in rows], column
    assert set(frame["closed_loop_verdict"]) >= {"unstable", "asymptotically_stable"}
    assert frame["error_code"].isna().all()
    selected = ds.sel(speed=[1.5]).to_dataframe()
    assert selected["closed_loop_verdict"].tolist() == frame.xs(1.5, level="speed")["closed_loop_verdict"].tolist()
