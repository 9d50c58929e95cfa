"""The core (vehstab.physics, vehstab.stability, vehstab.analysis, vehstab.analysis_result,
vehstab.boundary, vehstab.simulation and vehstab.simulation.forced) is pure numpy/scipy:
importing it must not load the CLI, config or output layers, nor their libraries."""

from __future__ import annotations

import json
import subprocess
import sys

FORBIDDEN = ("typer", "rich", "yaml", "pydantic", "click", "vehstab.cli", "vehstab.config", "vehstab.output")

PROBE = r"""
import importlib, json, pkgutil, sys
import vehstab.physics, vehstab.stability
imported = []
for package in (vehstab.physics, vehstab.stability):
    for info in pkgutil.iter_modules(package.__path__, package.__name__ + "."):
        importlib.import_module(info.name)
        imported.append(info.name)
for name in ("vehstab.analysis", "vehstab.analysis_result", "vehstab.boundary", "vehstab.simulation",
             "vehstab.simulation.forced"):
    importlib.import_module(name)
    imported.append(name)
forbidden = %r
loaded = sorted(name for name in sys.modules
                if any(name == f or name.startswith(f + ".") for f in forbidden))
print(json.dumps({"imported": imported, "loaded": loaded}))
"""


def test_core_imports_no_boundary_modules() -> None:
    proc = subprocess.run([sys.executable, "-c", PROBE % (FORBIDDEN,)], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    # The probe really imported the core, every module of it.
    for name in ("vehstab.physics.added_mass", "vehstab.physics.mass_properties", "vehstab.physics.dynamics",
                 "vehstab.physics.integrals", "vehstab.physics.equilibria", "vehstab.physics.vehicle",
                 "vehstab.stability.spectrum", "vehstab.stability.energy_casimir", "vehstab.stability.theorems",
                 "vehstab.stability.verdict", "vehstab.stability.scaling", "vehstab.analysis",
                 "vehstab.analysis_result", "vehstab.boundary", "vehstab.simulation", "vehstab.simulation.forced"):
        assert name in report["imported"], name
    assert report["loaded"] == [], f"core imports pulled in {report['loaded']}"


def test_probe_detects_a_boundary_import() -> None:
    """The check can fail: importing the config layer is seen."""
    probe = "import sys, vehstab.config; print(sorted(m for m in sys.modules if m.startswith('vehstab.config')))"
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "vehstab.config" in proc.stdout


# Import name of each distribution, where the two differ.
IMPORT_NAME = {"pyyaml": "yaml", "netcdf4": "netCDF4", "dask[distributed]": "dask"}


def _imported_top_level_modules() -> set[str]:
    """Top-level names of every module that some file of the vehstab package imports."""
    import ast
    from pathlib import Path

    names: set[str] = set()
    for path in (Path(__file__).resolve().parent.parent / "vehstab").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
    return names


def test_every_declared_dependency_is_imported() -> None:
    """A dependency in [project].dependencies that no module imports is dead weight for every
    install (pydantic was listed and never used)."""
    import re
    import tomllib
    from pathlib import Path

    project = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())["project"]
    declared = [re.match(r"[A-Za-z0-9_.\-\[\]]+", dep).group(0).lower() for dep in project["dependencies"]]
    imported = _imported_top_level_modules()
    unused = [d for d in declared if IMPORT_NAME.get(d, d) not in imported]
    assert declared and not unused, f"declared but never imported: {unused}"
