"""What the command line prints for a fixed set of invocations: the snapshot corpus.

``tests/test_snapshots.py`` runs every case here in-process and compares its output with
the file of the same name under ``tests/snapshots/``.  The corpus covers every output a
user reads or a pipeline parses: the analysis tables (at two widths) and JSON, ``validate``,
sweep rows as JSONL, CSV and tables (the row table and the summary table), netCDF (as the
dataset's dict), boundary tables, JSON and CSV, and simulation JSON.  A refactor must leave
every one of them unchanged; a change of behaviour shows up as a diff to review.

Regenerate after an intended change with ``python tests/snapshot_cases.py`` and review the
diff of ``tests/snapshots/``.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parent.parent
SNAPSHOTS = Path(__file__).resolve().parent / "snapshots"
CONFIGS = sorted(p.stem for p in (ROOT / "configs").glob("*.yaml"))


def _config(stem: str) -> str:
    return f"configs/{stem}.yaml"


def _cases() -> dict[str, tuple[list[str], dict[str, str]]]:
    """name -> (vehstab arguments, extra environment).  Paths are relative to the repo root."""
    cases: dict[str, tuple[list[str], dict[str, str]]] = {}
    for stem in CONFIGS:
        cfg = _config(stem)
        cases[f"analyze-{stem}.json"] = (["analyze", cfg, "-f", "json"], {})
        cases[f"analyze-{stem}-80.txt"] = (["analyze", cfg], {"COLUMNS": "80"})
        cases[f"analyze-{stem}-200.txt"] = (["analyze", cfg], {"COLUMNS": "200"})
        cases[f"validate-{stem}.txt"] = (["validate", cfg], {})
    sweeps = {
        "remus100-speed-cg": ["configs/remus100.yaml", "-e", "cruise-1.0", "--grid", "speed=0:2:11",
                              "--grid", "cg_offset=0.01,0.02,0.05"],
        "finned-area-speed": ["configs/remus100_finned.yaml", "-e", "cruise-1.0", "--grid",
                              "hydrodynamics.fins.0.area=0:0.03:7", "--grid", "speed=0.5,1"],
        "triaxial-speed": ["configs/triaxial_intermediate.yaml", "-e", "sway-slow", "--grid", "speed=0:2:21"],
        "riser-spin": ["configs/rising_spinning.yaml", "-e", "rise-fast", "--grid", "spin=0:100:11"],
        "glide-angle": ["configs/oblique_glide.yaml", "-e", "glide-20", "--grid", "angle_deg=-60:60:9"],
        "prestero-coupling": ["configs/remus100_prestero.yaml", "-e", "cruise-1.0", "--grid",
                              "added_mass.Y_rdot=-4:4:5", "--grid", "hydrodynamics.derivatives.N_r=-10:0:3"],
        "shaped-k33-speed": ["configs/remus100_shaped.yaml", "-e", "cruise-1.0", "--grid",
                             "control.shaping.kinetic.2=0:0.03:4", "--grid", "speed=0.5,1.5"],
        "autopilot-gain-speed": ["configs/remus100_autopilot.yaml", "-e", "cruise-1.0", "--grid",
                                 "control.gains.rudder.psi=0,0.02,0.8,8", "--grid", "speed=0.5,1.5"],
    }
    for name, args in sweeps.items():
        for fmt in ("jsonl", "csv", "table"):
            cases[f"sweep-{name}.{fmt}"] = (["sweep", *args, "-f", fmt, "-q"], {"COLUMNS": "200"})
    cases["sweep-remus100-summary.table"] = (["sweep", "configs/remus100.yaml", "-e", "cruise-1.0", "--grid",
                                              "speed=0:2:300", "-f", "table", "-q"], {"COLUMNS": "200"})
    cases["sweep-finned-summary.table"] = (["sweep", "configs/remus100_finned.yaml", "-e", "cruise-1.0", "--grid",
                                            "hydrodynamics.fins.0.area=0:0.03:31", "--grid", "speed=0.5:1.5:11",
                                            "-f", "table", "-q"], {"COLUMNS": "200"})
    for name in ("finned-area-speed", "triaxial-speed", "riser-spin", "shaped-k33-speed"):
        cases[f"sweep-{name}.nc.json"] = (["sweep", *sweeps[name], "-f", "netcdf", "-q", "-o", "{tmp}/out.nc"],
                                          {"NETCDF": "{tmp}/out.nc"})
    boundaries = {
        "triaxial-speed": ["configs/triaxial_intermediate.yaml", "-e", "sway-slow", "--solve", "speed"],
        "riser-spin": ["configs/rising_spinning.yaml", "-e", "rise-fast", "--solve", "spin", "--within", "0:100"],
        "remus-cg": ["configs/remus100.yaml", "-e", "cruise-1.0", "--solve", "cg_offset"],
        "finned-area": ["configs/remus100_finned.yaml", "--solve", "hydrodynamics.fins.0.area"],
        "triaxial-cg-over-speed": ["configs/triaxial_intermediate.yaml", "-e", "sway-slow", "--solve", "cg_offset",
                                   "--over", "speed=0.5:1.5:3"],
        "prolate-spin": ["configs/prolate_coincident.yaml", "-e", "slow-spin", "--solve", "spin"],
        "prestero-nr": ["configs/remus100_prestero.yaml", "-e", "cruise-1.0", "--solve",
                        "hydrodynamics.derivatives.N_r", "--within", "-20:0"],
        "shaped-k22": ["configs/remus100_shaped.yaml", "-e", "cruise-1.0", "--solve", "control.shaping.kinetic.1"],
        "shaped-k33-over-speed": ["configs/remus100_shaped.yaml", "-e", "cruise-1.0", "--solve",
                                  "control.shaping.kinetic.2", "--within", "0:0.03", "--over", "speed=0.7:2:3"],
        "autopilot-rudder-psi": ["configs/remus100_autopilot.yaml", "-e", "cruise-1.0", "--solve",
                                 "control.gains.rudder.psi", "--within", "0:10"],
    }
    for name, args in boundaries.items():
        for fmt in ("table", "json", "csv"):
            cases[f"boundary-{name}.{fmt}"] = (["boundary", *args, "-f", fmt], {"COLUMNS": "200"})
    simulations = {
        # The default durations of a stable or slowly growing run are minutes of
        # integration; short explicit ones cover the same code.
        "remus100-rest": ["configs/remus100.yaml", "-e", "rest", "--duration", "5"],
        "remus100-cruise": ["configs/remus100.yaml", "-e", "cruise-1.0"],
        "finned-cruise": ["configs/remus100_finned.yaml", "-e", "cruise-1.0", "--duration", "5"],
        "sphere-screw": ["configs/sphere.yaml", "-e", "screw"],
    }
    for name, args in simulations.items():
        cases[f"simulate-{name}.json"] = (["simulate", *args, "-f", "json"], {})
    cases["simulate-remus100-cruise.txt"] = (["simulate", *simulations["remus100-cruise"]], {"COLUMNS": "200"})
    return cases


CASES = _cases()


def _netcdf_text(path: str) -> str:
    """A netCDF file as sorted JSON of xarray's dict (values by repr)."""
    import numpy as np
    import xarray as xr

    with xr.open_dataset(path) as ds:
        d = ds.load().to_dict(data=True)

    def clean(x):
        if isinstance(x, dict):
            return {str(k): clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, np.ndarray):
            return clean(x.tolist())
        if isinstance(x, (np.floating, float)):
            return repr(float(x))
        if isinstance(x, np.integer):
            return int(x)
        return x
    return json.dumps(clean(d), indent=1, sort_keys=True) + "\n"


def run_case(name: str, tmp: Path) -> tuple[int, str]:
    """Run one case in-process from the repo root; its exit code and stdout (the netCDF
    file's dict, for netCDF cases)."""
    from typer.testing import CliRunner

    from vehstab.cli.app import app

    args, env = CASES[name]
    args = [a.replace("{tmp}", str(tmp)) for a in args]
    env = {k: v.replace("{tmp}", str(tmp)) for k, v in env.items()}
    netcdf = env.pop("NETCDF", None)
    old = os.getcwd()
    saved = {k: os.environ.get(k) for k in env}
    os.chdir(ROOT)
    os.environ.update(env)
    try:
        result = CliRunner().invoke(app, args)
    finally:
        os.chdir(old)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    out = result.stdout
    if netcdf is not None and result.exit_code == 0:
        out = _netcdf_text(netcdf)
    return result.exit_code, out


def snapshot_text(name: str, tmp: Path) -> str:
    code, out = run_case(name, tmp)
    return f"exit {code}\n{out}"


def regenerate(names: list[str] | None = None, log: Callable[[str], None] = print) -> None:
    import tempfile

    SNAPSHOTS.mkdir(exist_ok=True)
    for name in names or CASES:
        with tempfile.TemporaryDirectory() as tmp:
            (SNAPSHOTS / name).write_text(snapshot_text(name, Path(tmp)))
        log(name)


if __name__ == "__main__":
    regenerate(sys.argv[1:] or None)
