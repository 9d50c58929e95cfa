"""``boundary`` classifies without the closed loop's loop margins (``classify(margins=False)``):
the verdicts, growth rates, spectra, closed forms and modes are those of the whole
classification, and so are the thresholds and every byte ``boundary`` writes."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

from vehstab.config import load_config, parse_config
from vehstab.pipeline.analysis import classify
from vehstab.stability.layers import LAYERS
from vehstab.stability.closed_loop import layer as closed_loop_layer
from vehstab.stability.closed_loop import margins as margin_kernel
from vehstab.stability.verdicts import Verdict
from vehstab.sweep.grid import apply_parameters

ROOT = Path(__file__).parents[1]
AUTOPILOT = ROOT / "configs" / "remus100_autopilot.yaml"
REQUIREMENTS = """
  requirements:
    all: {gain_margin_db: 6, phase_margin_deg: 45, disk_alpha: 1.5, min_decay_rate: 0.005}
    rudder: {delay_margin_s: 0.15}
"""


def _with_requirements():
    text = AUTOPILOT.read_text()
    gains = "    stern: {theta: 5, q: 2, w: 5, z: -0.5, int_z: -0.005}"
    line = next(x for x in text.splitlines() if x.startswith(gains))
    return parse_config(text.replace(line, line + REQUIREMENTS.rstrip("\n")))


def _counting(monkeypatch) -> dict[str, int]:
    """Count the calls of the two margin kernels (state space, and the frequency grid of a
    delayed loop) without changing what they return."""
    calls = {"loop_margins": 0, "delayed_margins": 0}
    real_loop, real_delayed = margin_kernel.loop_margins, closed_loop_layer.delayed_margins

    def loop(*args, **kwargs):
        calls["loop_margins"] += 1
        return real_loop(*args, **kwargs)

    def delayed(*args, **kwargs):
        calls["delayed_margins"] += 1
        return real_delayed(*args, **kwargs)
    monkeypatch.setattr(margin_kernel, "loop_margins", loop)
    monkeypatch.setattr(closed_loop_layer, "delayed_margins", delayed)
    return calls


def _same(a, b, what: str) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and a.dtype == b.dtype, what
    if a.dtype.kind in "fc":
        np.testing.assert_array_equal(a, b, err_msg=what)        # NaN == NaN, else bit for bit
    else:
        assert a.tolist() == b.tolist(), what


@pytest.mark.parametrize("delays", [pytest.param((0.0,), id="instant"),
                                    pytest.param((0.0, 0.05, 0.1), id="delayed", marks=pytest.mark.slow)])
def test_the_verdicts_are_those_with_margins_on_a_batch_of_autopilot_points(monkeypatch, delays) -> None:
    """Heading gains from unstable to stable, each without (and, slow, with) a rudder delay
    below and beyond its margin, at 1.5 m/s with requirements: every layer's verdict, growth rate,
    tolerance, eigenvalues, closed form and the closed loop's named mode and loop are the
    same bit for bit; without margins no kernel runs, every loop's margins are None, and
    the columns hold no margin or requirement (which read the margins), so a data frame of
    the batch has none to show as failed."""
    cfg = _with_requirements()
    motion = next(m for m in cfg.motions if m.name == "cruise-1.5")
    psi = np.array([0.001, 0.005, 0.02, 0.8, 3.0])
    delay = np.array(delays)
    p, d = (x.ravel() for x in np.meshgrid(psi, delay, indexing="ij"))
    vehicle, batch_motion = apply_parameters(cfg.vehicle, motion, {"control.gains.rudder.psi": p,
                                                                   "control.actuators.0.delay": d})
    calls = _counting(monkeypatch)
    full = classify(vehicle, batch_motion)
    assert calls["loop_margins"] > 0 and (calls["delayed_margins"] > 0) == (len(delays) > 1)
    calls.update(loop_margins=0, delayed_margins=0)
    bare = classify(vehicle, batch_motion, margins=False)
    assert calls == {"loop_margins": 0, "delayed_margins": 0}

    codes = full.layers["closed_loop"].verdict
    stable = full.layers["closed_loop"].table.code(Verdict.ASYMPTOTICALLY_STABLE)
    assert {int(c) for c in codes} >= {stable, full.layers["closed_loop"].table.unstable}   # both sides
    assert full.layers["closed_loop"].delay_decision[d > 0].tolist().count(None) == 0         # delayed ones
    for name, layer in full.layers.items():
        other = bare.layers[name]
        for field in ("verdict", "growth_rate", "growth_tol"):
            _same(getattr(layer, field), getattr(other, field), f"{name}.{field}")
        _same(layer.spectrum.eigenvalues, other.spectrum.eigenvalues, f"{name} eigenvalues")
        _same(layer.closed_form.index, other.closed_form.index, f"{name} closed form")
        _same(layer.closed_form.holds, other.closed_form.holds, f"{name} closed-form conditions")
        _same(LAYERS[name].bisection_value(layer), LAYERS[name].bisection_value(other), f"{name} bisected")
    loop, bare_loop = full.layers["closed_loop"], bare.layers["closed_loop"]
    for field in ("mode", "mode_loop", "delay_decision", "dissipation_rate", "thrust", "kinked"):
        _same(getattr(loop, field), getattr(bare_loop, field), f"closed_loop.{field}")
    assert set(bare_loop.margins) == {"rudder", "stern"} and all(m is None for m in bare_loop.margins.values())
    assert np.isfinite(np.asarray(loop.margins["rudder"].phase_margin)[codes == stable]).all()

    names = [c.name for c in full.columns["closed_loop"]]
    kept = [c.name for c in bare.columns["closed_loop"]]
    dropped = set(names) - set(kept)
    assert kept == [n for n in names if n in kept] and kept[:2] == ["closed_loop_verdict", "closed_loop_growth_rate"]
    assert {"rudder_phase_margin", "stern_gain_margin_lower", "requirements_passed",
            "requirement_closed_loop_min_decay_rate"} <= dropped
    assert not any("margin" in n or n.startswith("requirement") for n in kept)
    if len(delays) == 1:
        return                                     # the data frames (pandas' import: 0.5 s) in the slow case
    frame, bare_frame = full.to_dataframe(), bare.to_dataframe()
    assert "rudder_phase_margin" in frame.columns and "rudder_phase_margin" not in bare_frame.columns
    for column in bare_frame.columns:
        assert frame[column].equals(bare_frame[column]), column


def _boundary_outputs(config, motion_name: str, parameter: str, within: tuple[float, float], margins: bool,
                      over: str | None = None) -> tuple[list, dict[str, str]]:
    """``sweep.solve.solve``'s rows for one boundary (``margins`` passed through), and what
    ``boundary`` writes of them in each format."""
    from vehstab.cli.boundary import _parse_as
    from vehstab.output.boundary_out import WRITERS, boundary_document
    from vehstab.sweep import solve as solver

    cfg = load_config(str(config)) if isinstance(config, Path) else config
    motion = next(m for m in cfg.motions if m.name == motion_name)
    param = solver.solved_parameter(cfg, motion, parameter)
    over_axis = None if over is None else _parse_as(over, cfg, motion, "--over", over)
    lo, hi = solver.search_interval(cfg, motion, param, within)
    rows = solver.solve(cfg, motion, "closed_loop", param, lo, hi, over_axis, 201, 1e-9, margins=margins)
    doc = boundary_document(cfg, motion, param, lo, hi, over_axis, rows, 1e-9, 201, layer="closed_loop")
    written = {}
    for fmt, write in WRITERS.items():
        out = io.StringIO()
        write(doc, out)
        written[fmt] = out.getvalue()
    return rows, written


def _assert_same_boundary(monkeypatch, *args, **kwargs) -> list:
    calls = _counting(monkeypatch)
    rows, written = _boundary_outputs(*args, margins=True, **kwargs)
    assert sum(calls.values()) > 0                       # the reference did compute them
    calls.update(loop_margins=0, delayed_margins=0)
    bare_rows, bare_written = _boundary_outputs(*args, margins=False, **kwargs)
    assert sum(calls.values()) == 0                      # and the verdicts alone did not
    assert bare_rows == rows                             # every Threshold field, mechanisms included
    assert [(r.end_bands, r.failed) for r in bare_rows] == [(r.end_bands, r.failed) for r in rows]
    assert bare_written == written                       # table, CSV and JSON, byte for byte
    return rows


@pytest.mark.slow
def test_the_rudder_delay_boundary_is_the_same_without_margins(monkeypatch) -> None:
    """docs/autopilot.md's delay boundary: 0.0943215 s at 1.5 m/s, a Hopf pair at 17.404
    rad/s carried by the rudder loop, found and written identically with and without margins."""
    (row,) = _assert_same_boundary(monkeypatch, AUTOPILOT, "cruise-1.5", "control.actuators.0.delay", (0.0, 0.5))
    (t,) = row
    assert t.value == pytest.approx(0.0943215058371425, rel=1e-9)
    assert (t.below.value, t.above.value, t.method) == ("asymptotically_stable", "unstable", "growth-root")
    assert t.mechanism["mechanism"] == "hopf" and t.mechanism["frequency"] == pytest.approx(17.40396, rel=1e-6)
    assert t.mechanism["modes"][0]["loop"] == "rudder"


@pytest.mark.slow
def test_a_gain_boundary_over_speed_with_requirements_is_the_same_without_margins(monkeypatch) -> None:
    """The heading gain's threshold traced over speed, for a config with requirements (which
    read the margins, but no verdict of boundary's does): the same rows and output."""
    rows = _assert_same_boundary(monkeypatch, _with_requirements(), "cruise-1.0", "control.gains.rudder.psi",
                                 (0.0, 10.0), over="speed=0.5:1.5:3")
    assert [len(r) for r in rows] == [1, 1, 1]
    assert rows[1][0].value == pytest.approx(0.013206397479669299, rel=1e-9)      # docs/autopilot.md
    assert all(r[0].mechanism["mechanism"] == "hopf" for r in rows)
