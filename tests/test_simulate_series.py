"""simulate -o FILE: every sample of every run, in SI units (issue 23 item 6: there was
no time series out).  The velocities are recomputed here from the momenta by the mass
matrices, and the first commands from the law's gains, independently of the writer."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vehstab.cli.app import app
from vehstab.config import load_config
from vehstab.physics.mass_properties import mass_properties

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
AUTOPILOT = str(CONFIGS / "remus100_autopilot.yaml")


def _run(*args: str):
    return CliRunner().invoke(app, ["simulate", *args])


@pytest.fixture(scope="module")
def step_rows(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[str], list[dict], list[dict]]:
    folder = tmp_path_factory.mktemp("series")
    out = {}
    for ext in ("csv", "jsonl"):
        res = _run(AUTOPILOT, "-e", "cruise-1.0", "--step", "psi=10deg", "--duration", "5", "-o", str(folder / f"s.{ext}"))
        assert res.exit_code == 0, res.output
        out[ext] = (folder / f"s.{ext}").read_text()
    reader = csv.DictReader(out["csv"].splitlines())
    rows = list(reader)
    return reader.fieldnames, rows, [json.loads(line) for line in out["jsonl"].splitlines()]


@pytest.mark.slow
def test_the_series_has_every_state_command_and_signal(step_rows) -> None:
    header, rows, lines = step_rows
    assert header == ["run", "t", "deviation", "u", "v", "w", "p", "q", "r", "Pi1", "Pi2", "Pi3", "P1", "P2", "P3",
                      "Gamma1", "Gamma2", "Gamma3", "psi", "z", "int_psi", "int_z", "command_rudder", "demand_rudder",
                      "command_stern", "demand_stern", "response_psi", "target_psi"]
    assert len(rows) == len(lines) > 100 and {r["run"] for r in rows} == {"cruise-1.0"}
    assert float(rows[-1]["t"]) == pytest.approx(5.0)
    for row, line in zip(rows[::50], lines[::50]):                        # CSV and JSONL hold the same numbers
        assert all(float(row[k]) == line[k] for k in header[1:])


@pytest.mark.slow
def test_velocities_are_the_momenta_through_the_mass_matrices(step_rows) -> None:
    _, rows, _ = step_rows
    inertia = mass_properties(load_config(AUTOPILOT).vehicle).inertia_matrix      # (Pi, P) = G (Omega, v)
    for row in rows[::97]:
        momenta = [float(row[k]) for k in ("Pi1", "Pi2", "Pi3", "P1", "P2", "P3")]
        omega_v = np.linalg.solve(inertia, momenta)
        got = np.array([float(row[k]) for k in ("p", "q", "r", "u", "v", "w")])
        np.testing.assert_allclose(got, omega_v, rtol=1e-10, atol=1e-14)


@pytest.mark.slow
def test_the_first_command_is_the_gain_times_the_step(step_rows) -> None:
    """At t = 0 the heading error is the whole step, so the rudder is asked K_psi x 10 deg
    (K_psi = 0.8 rad/rad in the config), in rad, and psi's target is the step."""
    _, rows, _ = step_rows
    first = rows[0]
    assert float(first["command_rudder"]) == pytest.approx(0.8 * np.radians(10), rel=1e-12)
    assert float(first["target_psi"]) == pytest.approx(np.radians(10), rel=1e-12)
    assert float(first["u"]) == pytest.approx(1.0, rel=1e-12)               # the cruise's surge speed


@pytest.mark.slow
def test_netcdf_has_a_group_per_run_with_units(tmp_path: Path) -> None:
    xr = pytest.importorskip("xarray")
    path = tmp_path / "runs.nc"
    res = _run(str(CONFIGS / "remus100.yaml"), "-e", "rest", "-e", "cruise-1.0", "--duration", "2", "-o", str(path))
    assert res.exit_code == 0, res.output
    for name in ("rest", "cruise-1.0"):
        with xr.open_dataset(path, group=name) as ds:
            assert ds.attrs["run"] == name and ds["u"].attrs["units"] == "m/s" and ds["t"].attrs["units"] == "s"
            assert float(ds["t"][-1]) <= 2.0 and "command_rudder" not in ds


@pytest.mark.parametrize("name, says", [("run.txt", "unsupported file type"), ("{config}", "is the input config")])
def test_a_bad_output_is_refused_before_any_run(tmp_path: Path, name: str, says: str) -> None:
    config = tmp_path / "ap.yaml"
    config.write_text(Path(AUTOPILOT).read_text())
    res = _run(str(config), "-e", "cruise-1.0", "-o", str(config) if name == "{config}" else str(tmp_path / name))
    assert res.exit_code == 2 and says in res.output, res.output


@pytest.mark.slow
def test_the_peak_deviation_of_each_signal_is_the_series_own(step_rows, tmp_path: Path) -> None:
    """Used to: only 'max amplification' of a scaled norm (13 for a well-behaved 10 deg
    heading step).  Now each signal's largest |x(t) - x_e|, in SI in the JSON, the same as
    the time series shows.  A step run is measured from where it settles: the cruise's
    velocities (u = 1 m/s, the rest 0) at the new heading, 10 deg from the start."""
    _, rows, _ = step_rows
    res = _run(AUTOPILOT, "-e", "cruise-1.0", "--step", "psi=10deg", "--duration", "5", "-f", "json")
    assert res.exit_code == 0, res.output
    (run,) = json.loads(res.stdout)["runs"]
    peaks = run["peak_deviation"]
    assert list(peaks) == ["u", "v", "w", "p", "q", "r", "psi", "z", "int_psi", "int_z"]
    steady = {"u": 1.0, "psi": np.radians(10)}
    for name in ("u", "v", "w", "p", "q", "r", "psi"):
        series = max(abs(float(r[name]) - steady.get(name, 0.0)) for r in rows)
        assert peaks[name] == pytest.approx(series, rel=1e-9, abs=1e-15), name
    assert peaks["psi"] == pytest.approx(np.radians(10), rel=1e-12)         # the start, 10 deg from the new heading
