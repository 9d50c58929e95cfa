"""The example configs: verdicts that match the paper, and golden JSON documents.

Regenerate the golden files after an intended change with
``VEHSTAB_REGENERATE_GOLDEN=1 python -m pytest tests/test_examples.py`` and review the diff.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from comparison import assert_document_close

from vehstab.pipeline.analysis import analyze
from vehstab.config import load_config
from vehstab.output.json_out import analysis_document, dumps
from vehstab.physics.mass_properties import mass_properties
from vehstab.report.result import vehicle_dict
from vehstab.stability.ideal.tolerances import Tolerances

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = sorted((ROOT / "configs").glob("*.yaml"))
GOLDEN = Path(__file__).resolve().parent / "golden"

# What the paper (and physics.md) says each example motion must come out as.
EXPECTED = {
    "remus100": {"rest": "lyapunov_stable", "cruise-0.5": "unstable", "cruise-1.0": "unstable",
                 "cruise-1.5": "unstable"},
    "remus100_finned": {"rest": "lyapunov_stable", "cruise-0.5": "unstable", "cruise-1.0": "unstable",
                        "cruise-1.5": "unstable"},
    # Published mass properties and SNAME added mass (issue 9): no theorem applies, the
    # numerics must still find the Munk yaw instability along the long axis.
    "remus100_prestero": {"rest": "lyapunov_stable", "cruise-0.5": "unstable", "cruise-1.0": "unstable",
                          "cruise-1.5": "unstable"},
    "sphere": {"rest": "lyapunov_stable", "drift": "inconclusive", "screw": "lyapunov_stable"},
    "oblate_coincident": {"broadside": "lyapunov_stable", "broadside-spinning": "lyapunov_stable"},
    "prolate_coincident": {"no-spin": "unstable", "slow-spin": "unstable", "fast-spin": "lyapunov_stable"},
    "triaxial_intermediate": {"sway-slow": "lyapunov_stable", "sway-fast": "unstable", "surge": "unstable"},
    "triaxial_minor": {"broadside-slow": "lyapunov_stable", "broadside-fast": "lyapunov_stable"},
    "rising_spinning": {"rise-slow": "lyapunov_stable", "rise-fast": "unstable",
                        "rise-fast-slow-spin": "unstable", "rise-fast-fast-spin": "spectrally_stable",
                        "fall-fast-fast-spin": "spectrally_stable"},
    "top_heavy": {"rest": "unstable", "cruise": "unstable"},
    "top_heavy_spinning": {"rise": "unstable", "rise-spinning": "spectrally_stable"},
    "oblique_glide": {"level": "lyapunov_stable", "glide-20": "lyapunov_stable", "glide-20-inverted": "unstable",
                      "glide-20-refined": "lyapunov_stable"},
    # The same cruises with a controller: the ideal verdict is still Leonard's.
    "remus100_shaped": {"cruise-0.5": "unstable", "cruise-1.0": "unstable", "cruise-1.5": "unstable"},
    "remus100_autopilot": {"cruise-0.5": "unstable", "cruise-1.0": "unstable", "cruise-1.5": "unstable"},
}
# And the closed loop's: kinetic shaping K = diag(0, 0.02, 0.02) 1/kg clears 1/m1 - 1/m2 =
# 0.0148 1/kg (certified, docs/stabilising.md); the autopilot's spectrum decays.
EXPECTED_CLOSED_LOOP = {
    "remus100_shaped": {"cruise-0.5": "lyapunov_stable", "cruise-1.0": "lyapunov_stable",
                        "cruise-1.5": "lyapunov_stable"},
    "remus100_autopilot": {"cruise-0.5": "asymptotically_stable", "cruise-1.0": "asymptotically_stable",
                           "cruise-1.5": "asymptotically_stable"},
}

def document_for(path: Path) -> dict:
    cfg = load_config(path)
    tol = Tolerances()
    results = analyze(cfg.vehicle, cfg.motions, tol)
    doc = analysis_document(vehicle_dict(cfg.vehicle, mass_properties(cfg.vehicle)), results, tol.to_dict(),
                            cfg.notes, cfg.source)
    return json.loads(dumps(doc))


def test_every_config_has_expectations() -> None:
    assert {p.stem for p in CONFIGS} == set(EXPECTED)


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_verdicts_match_the_paper(path: Path) -> None:
    doc = document_for(path)
    got = {r["name"]: r["verdict"] for r in doc["results"]}
    assert got == EXPECTED[path.stem]
    loops = {r["name"]: r["closed_loop"]["verdict"] for r in doc["results"] if "closed_loop" in r}
    assert loops == EXPECTED_CLOSED_LOOP.get(path.stem, {})
    for r in doc["results"]:
        assert r["error"] is None
        if r["theorem"] is not None:
            assert r["theorem"]["agrees"], (r["name"], r["theorem"])
        form = r.get("closed_loop", {}).get("closed_form")
        if form is not None:
            assert form["verdict"] == r["closed_loop"]["verdict"], (r["name"], form)


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_golden_json(path: Path) -> None:
    doc = document_for(path)
    golden = GOLDEN / f"{path.stem}.json"
    if os.environ.get("VEHSTAB_REGENERATE_GOLDEN"):
        golden.write_text(json.dumps(doc, indent=1) + "\n")
    assert golden.exists(), f"missing {golden}; regenerate (see module docstring)"
    assert_document_close(doc, json.loads(golden.read_text()))


def test_remus_cruise_unstable_at_every_speed() -> None:
    """Leonard's Theorem 2: the Munk moment defeats bottom-heaviness along the long axis."""
    from vehstab.physics.equilibria import AxialMotion

    cfg = load_config(ROOT / "configs" / "remus100.yaml")
    speeds = [1e-3, 0.01, 0.1, 0.5, 1.0, 2.0, 5.0]
    results = analyze(cfg.vehicle, [AxialMotion(f"u{u}", 0, u) for u in speeds])
    for u, r in zip(speeds, results):
        assert r.verdict.value == "unstable", u
        assert r.growth_rate > 0
        assert any("Munk moment" in n for n in r.notes)
    # The Munk instability grows faster the faster the vehicle goes (roughly like U: the
    # roll-sway coupling through m l makes it not exactly proportional).
    rates = [r.growth_rate for r in results]
    assert all(b > a for a, b in zip(rates, rates[1:]))
    assert rates[4] / rates[3] == pytest.approx(2.0, rel=1e-2)


def test_oblique_glide_refined_state_is_the_oblique_motion() -> None:
    doc = document_for(ROOT / "configs" / "oblique_glide.yaml")
    by_name = {r["name"]: r for r in doc["results"]}
    for key in ("Pi", "P", "Gamma"):
        assert by_name["glide-20-refined"]["state"][key] == pytest.approx(by_name["glide-20"]["state"][key],
                                                                          rel=1e-9, abs=1e-12)
