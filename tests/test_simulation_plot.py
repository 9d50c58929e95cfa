"""Issue 23 §6: simulate's command panel shows the motion.  A set-point step makes the law
demand -K step at t = 0; over a long run that spike flattened the panel.  The panel's scale
is the motion after the initial transient (``motion_reach``), and the spike is marked off
scale."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vehstab.output.simulation_plot import SPIKE_RATIO, motion_reach

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _step_response(t: np.ndarray) -> np.ndarray:
    """A spike of 8 at t = 0 that turns back through zero within seconds, then a slow swing
    of amplitude 0.6 (the REMUS heading step's rudder, in degrees)."""
    return 8.0 * np.exp(-t / 0.8) * np.cos(t / 1.5) - 0.6 * np.sin(t / 12.0) * np.exp(-t / 200.0)


def test_a_start_spike_is_off_scale_and_the_swing_sets_the_scale() -> None:
    t = np.linspace(0.0, 1133.0, 40001)
    values = np.column_stack([_step_response(t), 0.01 * np.sin(t / 30.0)])
    reach, end = motion_reach(t, values)
    after = np.abs(values[t >= end]).max()
    assert reach == pytest.approx(after, rel=1e-12)
    assert 0.5 < reach < 0.7 and reach * SPIKE_RATIO < 8.0
    assert 0.0 < end < 5.0                           # the first turn back of the spike
    # the scale is the swing: the largest |value| after the transient, not the spike
    assert np.abs(values).max() == pytest.approx(8.0)


@pytest.mark.parametrize("series", [
    lambda t: np.sin(t / 10.0),                                   # no spike: the peak is the motion
    lambda t: np.where(t > 500, 3.0, 0.1),                        # the peak comes late
    lambda t: 8.0 * np.exp(-t / 100.0),                           # the decay is the motion (no turn back)
    lambda t: 2.0 * np.exp(-t / 0.8) * np.cos(t / 1.5) + np.sin(t / 12.0),   # the spike is not dominant
    lambda t: np.zeros_like(t),                                   # an idle actuator
])
def test_without_a_dominant_start_spike_the_scale_is_the_peak(series) -> None:
    t = np.linspace(0.0, 1000.0, 20001)
    values = series(t)[:, None]
    reach, end = motion_reach(t, values)
    assert reach == pytest.approx(float(np.abs(values).max()), rel=1e-12) and end == 0.0


@pytest.mark.slow
def test_the_long_heading_step_panel_shows_the_rudder_swing(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import vehstab
    from vehstab.output.simulation_plot import simulation_figure
    from vehstab.simulation import AMPLIFICATION_BOUND

    # 30 s is long beside the spike (it turns back within 5 s) and holds the swing's peak
    # (the same to 1e-5 as over 100 s): scaled to the peak, the panel would reach 8 deg.
    run = vehstab.simulate(CONFIGS / "remus100_autopilot.yaml", "cruise-0.5", duration=30, steps={"psi": "10deg"})
    fig = simulation_figure([run], "REMUS", AMPLIFICATION_BOUND)
    try:
        ax = fig.axes[1]
        lo, hi = ax.get_ylim()
        rudder = np.degrees(run.closed_loop.commands[:, 0])
        swing = np.abs(rudder[run.trajectory.time > 5.0]).max()
        assert np.abs(rudder).max() == pytest.approx(8.0) and hi < 2.0         # the spike is off scale
        assert swing > 0.3 * hi                                      # the swing fills the panel
        assert "off scale" in ax.get_title() and any("off scale" in text.get_text()
                                                     for text in ax.get_legend().get_texts())
    finally:
        plt.close(fig)
