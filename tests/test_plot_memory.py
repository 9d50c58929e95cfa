"""``--plot``'s overlays are computed in blocks, so memory is set by the block, not by the
plotted plane (issue 20, item 6).

The 300 x 300 mesh of a theorem's closed-form curves was built at once (mass properties
and states of 90,000 vehicles, ~140 MB), and the mechanism flags used two float meshgrids
of the whole plane.  The blocked results are bit-identical to the unblocked ones, and their
peak allocation is a fraction of the unblocked one's.
"""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import vehstab.sweep.overlays as overlays
from vehstab.config import load_config
from vehstab.pipeline.analysis import classify, closed_form_values
from vehstab.stability.modes.signatures import krein_flags
from vehstab.sweep.grid import apply_parameters, build_grid

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "triaxial_intermediate.yaml"
THEOREM = "leonard1997-theorem2"


def _peak(fn):
    tracemalloc.start()
    try:
        out = fn()
        return out, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.slow
def test_theorem_curves_are_blocked_and_identical(monkeypatch) -> None:
    monkeypatch.setattr(overlays, "MESH", 160)
    monkeypatch.setattr(overlays, "CLASSIFY_BLOCK", 480)              # three rows a block
    grid = build_grid(load_config(str(CONFIG)), ["cg_offset=0.005:0.1:20", "speed=0:2:20"], "sway-slow")
    curves, blocked = _peak(lambda: overlays.theorem_curves(grid, THEOREM, {}, "cg_offset", "speed",
                                                            (0.005, 0.1), (0.0, 2.0)))
    xs, ys = np.linspace(0.005, 0.1, 160)[None, :], np.linspace(0.0, 2.0, 160)[:, None]

    def whole():
        vehicle, motion = apply_parameters(grid.vehicle, grid.motion, {"cg_offset": xs, "speed": ys})
        return [np.broadcast_to(v, (160, 160)).copy() for _, v in closed_form_values(vehicle, motion, THEOREM)]

    reference, at_once = _peak(whole)
    assert [c.condition.id for c in curves] == ["axis", "bottom-heavy", "pitch"]
    for curve, ref in zip(curves, reference):
        np.testing.assert_array_equal(curve.values, ref)
    assert blocked < 0.4 * at_once, (blocked, at_once)


def test_mechanism_flags_are_blocked_and_identical(monkeypatch) -> None:
    monkeypatch.setattr(overlays, "CLASSIFY_BLOCK", 150)
    grid = build_grid(load_config(str(CONFIG)), ["cg_offset=0.005:0.1:24", "speed=0:2:25"], "sway-slow")
    x, y = np.sort(grid.axes[0].values), np.sort(grid.axes[1].values)
    negative, complex_lead = overlays.mechanism_flags(grid, {}, "cg_offset", "speed", x, y)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    ref = krein_flags(classify(*apply_parameters(grid.vehicle, grid.motion,
                                                 {"cg_offset": gx.ravel(), "speed": gy.ravel()})))
    np.testing.assert_array_equal(negative, ref[0].reshape(24, 25))
    np.testing.assert_array_equal(complex_lead, ref[1].reshape(24, 25))
    assert complex_lead.dtype == bool and negative.shape == (24, 25)
