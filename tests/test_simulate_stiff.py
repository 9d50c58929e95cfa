"""A stiff closed loop and a tiny perturbation (issue 27 section 3 item 10).

* A rudder gain r: 1e3 puts a closed-loop mode at -1950 1/s: DOP853, explicit, needs a step
  of about 6 / 1950 s for stability alone, so the default run (2856 s) took hours.  A stiff
  linearisation (max(-Re lambda) x duration > STIFF_RATIO) is integrated by LSODA, which
  agrees with DOP853 where both can run, and says so in the notes.
* No example config is stiff, so their runs (and every conservation test) keep DOP853.

The run that must go to LSODA on its own uses r: 2e3 (its fastest mode at -3900 1/s): over
30 s that is as stiff as r: 1e3 over 60 s (1.17e5 e-folds, above STIFF_RATIO), in half the
run, since LSODA's cost follows the slow modes and the duration, not the fast mode.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import vehstab
from vehstab.simulation import integration
from vehstab.simulation.settings import STIFF_RATIO

ROOT = Path(__file__).resolve().parent.parent
AUTOPILOT = ROOT / "configs" / "remus100_autopilot.yaml"


@pytest.fixture(scope="module")
def stiff_config() -> str:
    text = AUTOPILOT.read_text()
    assert "rudder: {psi: 0.8, r: 4, int_psi: 0.04}" in text
    return text.replace("rudder: {psi: 0.8, r: 4, int_psi: 0.04}", "rudder: {psi: 0.8, r: 1e3, int_psi: 0.04}")


@pytest.fixture(scope="module")
def stiffer_config(stiff_config: str) -> str:
    return stiff_config.replace("rudder: {psi: 0.8, r: 1e3, int_psi: 0.04}", "rudder: {psi: 0.8, r: 2e3, int_psi: 0.04}")


def test_the_solver_follows_the_stiffness_of_the_spectrum() -> None:
    fast = np.array([-1950.66 + 0j, -3.36 + 1.62j, -3.36 - 1.62j, -0.0004 + 0j])
    assert integration.integration_method(fast, 2856.0)[0] == "LSODA"
    method, why = integration.integration_method(fast, 2856.0)
    assert "1951 1/s" in why and "DOP853 would need about 9.3e+05 steps" in why
    assert integration.integration_method(fast, 1.0) == ("DOP853", "")
    # The autopilot's fastest closed-loop mode (cruise-1.5, 18.9 1/s) even at the cap of the duration.
    assert integration.integration_method(np.array([-18.91 + 0j, 1j, -1j]), 2856.0) == ("DOP853", "")
    assert integration.integration_method(np.array([np.nan + 0j, 1j]), 1e9) == ("DOP853", "")
    assert 18.91 * 2856.0 < STIFF_RATIO < 1950.66 * 2856.0


@pytest.mark.slow
def test_lsoda_agrees_with_dop853_on_the_stiff_loop(stiff_config: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Over 2 s, where DOP853 can still afford the stiff mode, both solvers give the same run."""
    cfg = vehstab.parse_config(stiff_config)
    explicit = vehstab.simulate(cfg, "cruise-1.0", duration=2.0)
    assert not any("stiff loop" in n for n in explicit.notes)
    monkeypatch.setattr(integration, "STIFF_RATIO", 1.0)
    implicit = vehstab.simulate(cfg, "cruise-1.0", duration=2.0)
    assert any("integrated by LSODA" in n for n in implicit.notes)
    a, b = explicit.trajectory, implicit.trajectory
    np.testing.assert_allclose(a.time, b.time, rtol=0, atol=1e-12)
    scale = float(np.max(a.deviation))
    np.testing.assert_allclose(b.deviation, a.deviation, rtol=0, atol=1e-6 * scale)
    assert implicit.casimir_drifts["|Gamma|^2"] == pytest.approx(0.0, abs=1e-10)


@pytest.mark.slow
def test_the_stiff_loop_runs_by_lsoda_and_says_why(stiffer_config: str) -> None:
    run = vehstab.simulate(vehstab.parse_config(stiffer_config), "cruise-1.0", duration=30.0)
    (note,) = [n for n in run.notes if n.startswith("stiff loop")]
    assert "fastest mode decays at 3900 1/s" in note and "1.17e+05 e-folds over the 30 s run" in note
    assert "LSODA" in note and 3900 * 30.0 > STIFF_RATIO
    assert run.verdict == "asymptotically_stable"
    assert run.final_time == pytest.approx(30.0) and np.all(np.isfinite(run.trajectory.deviation))


# --------------------------------------------------------------------------- a tiny perturbation

def test_the_decay_window_keeps_above_the_integrators_floor() -> None:
    """The default perturbation keeps its window (e^-15 over the run, rtol 1e-12); a smaller
    one gets a smaller rtol and a window that ends DECAY_FLOOR_FACTOR x rtol above 0."""
    from vehstab.simulation.forced import MAX_TOTAL_EFOLDS, decay_window
    from vehstab.simulation.settings import DECAY_FLOOR_FACTOR, RTOL, RTOL_FLOOR, decay_rtol

    eig = np.array([-0.01242 + 0.05j, -0.01242 - 0.05j, -0.013 + 0j, -3.0 + 0j])   # settling capped
    assert decay_rtol(1e-3) == RTOL and decay_rtol(0.1) == RTOL
    assert decay_rtol(1e-6) == pytest.approx(1e-15, rel=1e-12) and decay_rtol(1e-9) == RTOL_FLOOR
    settle, duration, _ = decay_window(eig, 1e-9)
    assert duration * 0.01242 == pytest.approx(MAX_TOTAL_EFOLDS, rel=1e-3)
    for p in (1e-7, 1e-9):
        settle, duration, _ = decay_window(eig, 1e-9, p)
        assert p * np.exp(-0.01242 * duration) >= DECAY_FLOOR_FACTOR * decay_rtol(p) * (1 - 1e-9)


@pytest.mark.slow
def test_a_tiny_perturbation_of_a_stable_loop_is_consistent() -> None:
    """--perturbation 1e-9 on the autopilot's cruise: the decay rate fitted at a fixed rtol
    1e-12 was -0.00991 1/s against -0.01242 (consistent: false); it now matches."""
    run = vehstab.simulate(AUTOPILOT, "cruise-1.0", perturbation=1e-9)
    assert run.verdict == "asymptotically_stable"
    assert run.consistent, run.consistency_note
    assert run.fitted_growth_rate == pytest.approx(run.spectral_growth_rate, rel=1e-2)


def test_a_failed_integration_is_a_numerical_error_saying_when() -> None:
    """A solver that gives up leaves ``sol.t`` a list: the message read ``sol.t.size`` and
    the run exited 3 with an AttributeError (``--step psi=1e200`` before steps were bounded)."""
    from vehstab.errors import NumericalError

    with pytest.raises(NumericalError, match=r"integration failed at t = 0 s: Required step size"):
        integration.integrate(None, np.ones(3), np.zeros(3), np.ones(3), 10.0, 100, 1e300,
                              field=lambda x: x ** 3 * 1e3)
