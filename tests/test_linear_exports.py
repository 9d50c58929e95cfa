"""``vehstab linearize`` exports that load with their readers' defaults (issue 23 §2).

Each format (json, npz, mat) is read the way a user reads it, ``np.load(path)`` and
``scipy.io.loadmat(path)`` with no options, and must hold the same A, B, K, names, units,
steady values and eigenvalues as the JSON; the open loop closed by K, A - B K, must have
the closed loop's eigenvalues.  The format follows ``--output``'s extension, and a
``--format`` that contradicts it is refused (exit 2).
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from typer.testing import CliRunner

from vehstab.cli.app import app

ROOT = Path(__file__).resolve().parent.parent
AUTOPILOT = str(ROOT / "configs" / "remus100_autopilot.yaml")
REMUS = str(ROOT / "configs" / "remus100.yaml")
runner = CliRunner()


def linearize(*args: str) -> object:
    return runner.invoke(app, ["linearize", *args])


def json_export(config: str, *args: str) -> dict:
    res = linearize(config, "-e", "cruise-1.0", *args)
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def same_spectrum(a: np.ndarray, b: np.ndarray, atol: float = 1e-9) -> bool:
    """Equal as multisets (each eigenvalue of a matched to a distinct nearest one of b)."""
    left = list(np.asarray(b, dtype=complex))
    for z in np.asarray(a, dtype=complex):
        k = int(np.argmin([abs(z - w) for w in left]))
        if abs(z - left[k]) > atol:
            return False
        left.pop(k)
    return not left


def pairs(document: dict) -> np.ndarray:
    return np.array([complex(re, im) for re, im in document["eigenvalues"]])


def mat_names(cell: np.ndarray) -> list[str]:
    """A cell array of char as plain ``loadmat`` returns it: object array of 1-element arrays."""
    return [str(item[0]) for item in cell.ravel()]


@pytest.mark.parametrize("loop", ["open", "closed"])
def test_every_format_loads_with_defaults_and_agrees_with_json(tmp_path: Path, loop: str) -> None:
    flag = ("--open-loop",) if loop == "open" else ()
    doc = json_export(AUTOPILOT, *flag)
    closed = json_export(AUTOPILOT) if loop == "open" else doc
    a, b, k = (np.array(doc[key]) for key in ("A", "B", "K"))
    units = [doc["units"][name] for name in doc["states"]]
    assert doc["loop"] == loop and k.shape == (2, 12)
    assert same_spectrum(pairs(doc), np.linalg.eigvals(a))
    # u = -K (x - x_e): the open loop closed by K is the closed loop
    open_a = a if loop == "open" else np.array(json_export(AUTOPILOT, "--open-loop")["A"])
    assert same_spectrum(np.linalg.eigvals(open_a - b @ k), pairs(closed))
    assert doc["x_e"][0] == pytest.approx(1.0, abs=1e-12) and doc["u_e"] == [0.0, 0.0]

    npz, mat = tmp_path / "model.npz", tmp_path / "model.mat"
    for path in (npz, mat):                                   # no --format: the extension decides
        res = linearize(AUTOPILOT, "-e", "cruise-1.0", *flag, "-o", str(path))
        assert res.exit_code == 0, res.output
    assert zipfile.is_zipfile(npz)
    with np.load(npz) as data:                                # allow_pickle=False, numpy's default
        got = {key: data[key] for key in data.files}
    assert all(v.dtype != object for v in got.values())
    for key in ("A", "B", "K", "C", "D", "x_e", "u_e"):
        np.testing.assert_allclose(got[key], np.array(doc[key]).reshape(got[key].shape), rtol=0, atol=0)
    assert list(got["states"]) == doc["states"] and list(got["inputs"]) == doc["inputs"]
    assert list(got["outputs"]) == doc["outputs"] and list(got["state_units"]) == units
    assert list(got["input_units"]) == ["rad", "rad"] and str(got["loop"]) == loop
    np.testing.assert_allclose(got["eigenvalues"], pairs(doc), rtol=0, atol=0)
    assert same_spectrum(np.linalg.eigvals(open_a - got["B"] @ got["K"]), pairs(closed))

    simple = scipy.io.loadmat(mat, simplify_cells=True)
    plain = scipy.io.loadmat(mat)
    for key in ("A", "B", "K"):
        np.testing.assert_allclose(simple[key], got[key], rtol=0, atol=0)
        np.testing.assert_allclose(plain[key], got[key], rtol=0, atol=0)
    for key in ("states", "inputs", "outputs", "state_units", "input_units", "output_units"):
        assert list(simple[key]) == list(got[key]), key
        assert mat_names(plain[key]) == list(got[key]), key
    assert plain["states"].shape == (12, 1) and plain["eigenvalues"].shape == (12, 1)   # columns, as in MATLAB
    np.testing.assert_allclose(simple["eigenvalues"], pairs(doc), rtol=0, atol=0)
    np.testing.assert_allclose(plain["x_e"].ravel(), doc["x_e"], rtol=0, atol=0)
    assert simple["loop"] == loop and simple["equilibrium"] == "cruise-1.0"


def test_a_config_without_a_law_has_no_gain(tmp_path: Path) -> None:
    doc = json_export(REMUS)
    assert "K" not in doc and doc["inputs"] == [] and doc["u_e"] == []
    path = tmp_path / "plain.npz"
    assert linearize(REMUS, "-e", "cruise-1.0", "-o", str(path)).exit_code == 0
    with np.load(path) as data:
        assert "K" not in data.files and data["B"].shape == (len(doc["states"]), 0)
        assert data["inputs"].shape == (0,) and data["C"].shape == (0, len(doc["states"]))


def test_the_extension_picks_the_format_and_a_contradiction_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "model.json"
    assert linearize(AUTOPILOT, "-e", "cruise-1.0", "-o", str(out)).exit_code == 0
    assert json.loads(out.read_text())["schema_version"] == 1
    other = tmp_path / "model.bin"                           # an unknown extension: JSON, the default
    assert linearize(AUTOPILOT, "-e", "cruise-1.0", "-o", str(other)).exit_code == 0
    assert json.loads(other.read_text())["loop"] == "closed"
    bad = tmp_path / "x.npz"
    res = linearize(AUTOPILOT, "-e", "cruise-1.0", "-f", "mat", "-o", str(bad))
    assert res.exit_code == 2 and res.stdout == "" and not bad.exists()
    assert res.stderr.strip() == (f"vehstab: error: --format mat contradicts --output {str(bad)!r}, whose extension "
                                  ".npz means npz; expected --format npz (or no --format), or an --output ending "
                                  "in .mat")
    res = linearize(AUTOPILOT, "-e", "cruise-1.0", "-f", "npz", "-o", str(tmp_path / "UP.NPZ"))
    assert res.exit_code == 0 and zipfile.is_zipfile(tmp_path / "UP.NPZ")


def test_sweep_follows_the_extension_too(tmp_path: Path) -> None:
    """The one helper (``cli.common.output_format``) serves sweep as well."""
    out = tmp_path / "rows.csv"
    res = runner.invoke(app, ["sweep", REMUS, "-e", "cruise-1.0", "--grid", "speed=0.5:1:2", "-o", str(out), "-q"])
    assert res.exit_code == 0, res.output
    assert out.read_text().startswith("speed,verdict,")
    res = runner.invoke(app, ["sweep", REMUS, "-e", "cruise-1.0", "--grid", "speed=0.5:1:2", "-f", "jsonl",
                              "-o", str(tmp_path / "rows.nc"), "-q"])
    assert res.exit_code == 2 and "contradicts --output" in res.stderr
