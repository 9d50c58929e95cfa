"""The shape of the package, checked from its sources.

* **Purity.** The core (``physics``, ``stability``, ``report``, ``pipeline``, ``simulation``)
  is numpy and scipy only: importing every module of it loads neither the CLI, config or
  output layers nor their libraries.
* **Layer order.** A module imports only modules of its own layer or of layers below it
  (``RANKS``), and inside ``stability`` the shared numerics sit below the modes, the modes
  below the verdict layers, the layers below their registry (``STABILITY_RANKS``).  Every
  import counts, function-level ones too.
* **No cycles.** No chain of imports, function-level ones included, leads back to where
  it started.

The checks read the sources with ``ast`` and fail on a planted upward import or cycle
(``test_the_checks_can_fail``).
"""

from __future__ import annotations

import ast
import functools
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "vehstab"
FORBIDDEN = ("typer", "rich", "yaml", "pydantic", "click", "vehstab.cli", "vehstab.config", "vehstab.output")
CORE = ("vehstab.physics", "vehstab.stability", "vehstab.report", "vehstab.pipeline", "vehstab.simulation")
# Lowest first.  config sits at the side of the pipeline: it turns YAML into the core's
# objects and needs nothing above the physics.
RANKS = {"vehstab.errors": 0, "vehstab.version": 0, "vehstab.repeats": 0, "vehstab.physics": 1, "vehstab.stability": 2, "vehstab.config": 3,
         "vehstab.report": 3, "vehstab.pipeline": 4, "vehstab.analysis": 4, "vehstab.simulation": 5,
         "vehstab.sweep": 6, "vehstab.robust": 6, "vehstab.output": 7, "vehstab.api": 8, "vehstab.cli": 9, "vehstab.__main__": 10,
         "vehstab": 10}
STABILITY_RANKS = {"vehstab.stability.modes": 1, "vehstab.stability.ideal": 2, "vehstab.stability.dissipative": 2,
                   "vehstab.stability.closed_loop": 3, "vehstab.stability.layers": 4}


def module_sources(root: Path = PACKAGE) -> dict[str, str]:
    """Every module of the package by dotted name (a package by its own name)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path.read_text()
    return out


@functools.lru_cache(maxsize=None)
def import_statements(source: str) -> tuple[tuple[str | None, tuple[str, ...], int | None], ...]:
    """Every import statement anywhere in a source, as (module, names, level): module None
    for ``import A, B``, the module and level of ``from X import Y``.  Parsed once per text
    (the checks read every module several times, a planted one differing in one module)."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out.append((None, tuple(alias.name for alias in node.names), None))
        elif isinstance(node, ast.ImportFrom):
            out.append((node.module, tuple(alias.name for alias in node.names), node.level))
    return tuple(out)


def imports_of(source: str, modules: set[str]) -> set[str]:
    """The package modules a source imports, anywhere in it: ``from X import Y`` counts as X.Y
    where that is a module, else X."""
    found = set()
    for module, names, level in import_statements(source):
        if module is None and level is None:
            found.update(name for name in names if name.split(".")[0] == "vehstab")
        elif module and level == 0 and module.split(".")[0] == "vehstab":
            for name in names:
                sub = f"{module}.{name}"
                found.add(sub if sub in modules else module)
    return found & modules


def _rank(module: str, table: dict[str, int]) -> int | None:
    matches = [p for p in table if module == p or module.startswith(p + ".")]
    return table[max(matches, key=len)] if matches else None


def upward_imports(sources: dict[str, str]) -> list[str]:
    """Every import of a module by a module of a lower layer, as 'a -> b' lines."""
    modules = set(sources)
    bad = []
    for name, source in sources.items():
        for target in sorted(imports_of(source, modules)):
            if target == name:
                continue
            own, other = _rank(name, RANKS), _rank(target, RANKS)
            if own is None or other is None or other > own:
                bad.append(f"{name} -> {target}")
            elif own == other == RANKS["vehstab.stability"]:
                if (_rank(target, STABILITY_RANKS) or 0) > (_rank(name, STABILITY_RANKS) or 0):
                    bad.append(f"{name} -> {target}")
    return bad


def import_cycles(sources: dict[str, str]) -> list[list[str]]:
    """The strongly connected components of more than one module of the import graph."""
    modules = set(sources)
    graph = {name: sorted(imports_of(source, modules) - {name}) for name, source in sources.items()}
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v: str) -> None:                         # Tarjan
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


@pytest.mark.slow
def test_no_module_imports_a_layer_above_it() -> None:
    assert upward_imports(module_sources()) == []


@pytest.mark.slow
def test_no_import_cycle() -> None:
    assert import_cycles(module_sources()) == []


def test_every_module_has_a_layer() -> None:
    assert [name for name in module_sources() if _rank(name, RANKS) is None] == []


@pytest.mark.slow
def test_the_checks_can_fail() -> None:
    """A planted upward import (function-level, as the one that hid in physics/refine.py)
    and a planted cycle are both found."""
    sources = module_sources()
    planted = dict(sources)
    planted["vehstab.physics.refine"] += "\n\ndef _planted():\n    from vehstab.stability import spectrum\n"
    assert upward_imports(planted) == ["vehstab.physics.refine -> vehstab.stability.spectrum"]
    planted = dict(sources)
    planted["vehstab.stability.spectrum"] += "\n\ndef _planted():\n    from vehstab.stability.modes import leaf\n"
    assert "vehstab.stability.spectrum -> vehstab.stability.modes.leaf" in upward_imports(planted)
    cyclic = dict(sources)
    cyclic["vehstab.simulation.perturbed"] += "\n\ndef _planted():\n    from vehstab.simulation import run\n"
    assert any("vehstab.simulation.run" in c and "vehstab.simulation.perturbed" in c for c in import_cycles(cyclic))


PROBE = r"""
import importlib, json, sys
names = %r
for name in names:
    importlib.import_module(name)
forbidden = %r
loaded = sorted(name for name in sys.modules
                if any(name == f or name.startswith(f + ".") for f in forbidden))
print(json.dumps({"imported": names, "loaded": loaded}))
"""


@pytest.mark.slow
def test_core_imports_no_boundary_modules() -> None:
    core = [name for name in module_sources() if name.startswith(CORE)]
    assert "vehstab.stability.ideal.theorems" in core and "vehstab.simulation.forced" in core
    proc = subprocess.run([sys.executable, "-c", PROBE % (core, FORBIDDEN)], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["loaded"] == [], f"core imports pulled in {report['loaded']}"


@pytest.mark.slow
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
    names: set[str] = set()
    for source in module_sources().values():
        for module, imported, level in import_statements(source):
            if module is None and level is None:
                names.update(name.split(".")[0] for name in imported)
            elif module and level == 0:
                names.add(module.split(".")[0])
    return names


@pytest.mark.slow
def test_every_declared_dependency_is_imported() -> None:
    """A dependency in [project].dependencies that no module imports is dead weight for every
    install (pydantic was listed and never used)."""
    import tomllib

    project = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())["project"]
    declared = [re.match(r"[A-Za-z0-9_.\-\[\]]+", dep).group(0).lower() for dep in project["dependencies"]]
    imported = _imported_top_level_modules()
    unused = [d for d in declared if IMPORT_NAME.get(d, d) not in imported]
    assert declared and not unused, f"declared but never imported: {unused}"
