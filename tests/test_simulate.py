"""Tests of vehstab.simulation and ``vehstab simulate``: nonlinear runs against the verdicts.

Every run here is short in wall time (the longest, REMUS at rest over 50 slow periods,
takes ~5 s); the whole module runs in well under a minute on two cores.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from vehstab.pipeline.analysis import classify
from vehstab.cli.app import app
from vehstab.config import load_config
from vehstab.errors import ConfigError
from vehstab.physics.equilibria import AxialMotion
from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.vehicle import Vehicle
from vehstab.simulation import (
    AMPLIFICATION_BOUND, FIT_TARGET_EFOLDS, UNSTABLE_PERTURBATION, casimir_values, consistency, default_duration,
    excited_eigenvalues, initial_state, simulate, slowest_frequency, validate_settings,
)
from vehstab.physics.scaling import state_scales
from vehstab.stability.ideal.layer import TABLE as IDEAL

CONFIGS = Path(__file__).resolve().parent.parent / "configs"

REMUS = Vehicle(semiaxes=[0.8, 0.095, 0.095], fluid_density=1026, cg_offset=0.02, name="REMUS")
PROLATE = Vehicle(semiaxes=[0.5, 0.5, 2.0])
OBLATE = Vehicle(semiaxes=[2.0, 2.0, 0.5])
DRIFT_TOL = 1e-9

UNSTABLE = {
    "remus-cruise": (REMUS, AxialMotion("cruise", 0, 1.0)),
    "prolate-no-spin": (PROLATE, AxialMotion("prolate", 2, 1.0)),
}
LYAPUNOV = {
    "remus-rest": (REMUS, AxialMotion("rest", 0, 0.0)),
    "oblate-axial": (OBLATE, AxialMotion("oblate", 2, 1.0)),
    "prolate-spin-50": (PROLATE, AxialMotion("spin", 2, 1.0, 50.0)),
}
LEVEL_SET_CASES = {
    "remus-cruise": (REMUS, AxialMotion("cruise", 0, 1.0)),            # 9-D, generic
    "remus-rest": (REMUS, AxialMotion("rest", 0, 0.0)),                # 9-D, P = 0
    "remus-heave-spin": (REMUS, AxialMotion("heave", 2, 1.0, 2.0)),    # 9-D, P || Gamma
    "prolate-spin": (PROLATE, AxialMotion("spin", 2, 1.0, 50.0)),      # 6-D
    "prolate-rest": (PROLATE, AxialMotion("rest", 2, 0.0, 1.0)),       # 6-D, P = 0
}


def _assert_conserved(run) -> None:
    assert run.energy_drift <= DRIFT_TOL, run.energy_drift
    assert run.max_casimir_drift <= DRIFT_TOL, run.casimir_drifts


def _slowest_period(vehicle: Vehicle, motion: AxialMotion) -> float:
    b = classify(vehicle, motion)
    eig = b.ideal.spectrum.at(0)
    freq = np.abs(eig.imag)
    return 2.0 * math.pi / float(freq[freq > b.ideal.growth_tol[0]].min())


# --- the physics of the runs -----------------------------------------------------------

@pytest.mark.parametrize("case", sorted(UNSTABLE))
def test_unstable_growth_matches_spectrum(case: str) -> None:
    vehicle, motion = UNSTABLE[case]
    # A small start leaves a long linear window between 10x the initial level and 1e-2.
    run = simulate(vehicle, motion, perturbation=1e-6, seed=0)
    assert run.verdict == "unstable"
    assert run.fitted_growth_rate is not None, run.consistency_note
    assert run.fitted_growth_rate == pytest.approx(run.spectral_growth_rate, rel=0.10)
    assert run.consistent, run.consistency_note
    _assert_conserved(run)


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(LYAPUNOV))
def test_lyapunov_stable_deviation_stays_small(case: str) -> None:
    vehicle, motion = LYAPUNOV[case]
    run = simulate(vehicle, motion, perturbation=1e-3, seed=0)
    assert run.verdict == "lyapunov_stable"
    assert run.final_time >= 50 * _slowest_period(vehicle, motion) * (1 - 1e-12)
    assert not run.stopped_early
    assert run.max_amplification <= 20.0
    assert float(run.trajectory.deviation.max()) <= 20.0 * run.perturbation * run.deviation_scale
    assert run.consistent, run.consistency_note
    _assert_conserved(run)


def _config_motions(verdicts: set[str]) -> list:
    """(config file, motion name) of every motion in configs/ whose verdict is in ``verdicts``.

    Configs with hydrodynamics or a controller are left out: simulate runs their forced
    system or closed loop against the dissipative or closed-loop verdict
    (tests/test_hydro_simulate.py, tests/test_closed_loop_simulate.py), not the ideal fluid's."""
    found = []
    for path in sorted(CONFIGS.glob("*.yaml")):
        cfg = load_config(str(path))
        if cfg.vehicle.hydrodynamics is not None or cfg.vehicle.control is not None:
            continue
        for motion in cfg.motions:
            verdict = IDEAL.by_code.get(int(classify(cfg.vehicle, motion).verdict[0]))
            if verdict is not None and verdict.value in verdicts:
                found.append((path.name, motion.name))
    return found


def _config_motion(config: str, name: str):
    cfg = load_config(str(CONFIGS / config))
    return cfg.vehicle, next(m for m in cfg.motions if m.name == name)


@pytest.mark.slow
@pytest.mark.parametrize("config, name", _config_motions({"unstable"}))
def test_every_unstable_config_motion_fits_its_growth_rate_with_the_defaults(config: str, name: str) -> None:
    run = simulate(*_config_motion(config, name))
    assert run.perturbation == UNSTABLE_PERTURBATION
    assert run.fitted_growth_rate is not None, run.consistency_note
    assert run.fitted_growth_rate == pytest.approx(run.spectral_growth_rate, rel=0.10)
    # The window holds several e-folds of growth, measured on the trajectory itself.
    t0, t1 = run.fit_interval
    traj = run.trajectory
    assert math.log(np.interp(t1, traj.time, traj.deviation) / np.interp(t0, traj.time, traj.deviation)) \
        >= FIT_TARGET_EFOLDS
    # The default duration reaches the end of the linear regime.
    assert run.stopped_early and traj.deviation[-1] == pytest.approx(0.3 * run.deviation_scale, rel=1e-6)
    assert run.consistent, run.consistency_note


def test_no_window_note_quotes_the_reported_numbers() -> None:
    run = simulate(*_config_motion("remus100.yaml", "cruise-1.5"), perturbation=1e-3)
    assert run.fitted_growth_rate is None        # 10 x (about 6 x 1e-3) leaves no window below 1e-2
    note, traj = run.consistency_note, run.trajectory
    assert f"initial_deviation {run.initial_deviation:.3g})" in note
    assert f"deviation_scale {run.deviation_scale:.3g} = {0.01 * run.deviation_scale:.3g}" in note
    level = float(np.max(traj.deviation[traj.time <= 1.0 / run.spectral_growth_rate]))
    assert f"initial level {level:.3g} " in note and f") = {10 * level:.3g} is above" in note
    assert f"amplification {run.max_amplification:.4g} >=" in note
    assert f"x {run.final_time:.4g} s)" in note


def test_slowest_frequency_counts_beats() -> None:
    pm = lambda *w: np.array([s * 1j * x for x in w for s in (1, -1)] + [0.0])   # noqa: E731
    assert slowest_frequency(pm(1.0, 1.1), 1e-6)[0] == pytest.approx(0.1, abs=1e-12)
    assert slowest_frequency(pm(1.0, 3.0), 1e-6)[0] == pytest.approx(1.0, abs=1e-12)
    assert slowest_frequency(pm(2.0, 2.0 + 1e-9, 7.0), 1e-6)[0] == pytest.approx(2.0, abs=1e-12)  # repeated
    assert slowest_frequency(pm(56.41, 59.2, 60.0), 1e-6)[0] == pytest.approx(0.8, abs=1e-9)
    assert math.isnan(slowest_frequency(np.zeros(3, complex), 1e-6)[0])


@pytest.mark.slow
def test_stable_default_duration_covers_the_beat_of_the_excited_modes() -> None:
    """rise-fast-fast-spin: +-i w for w = 56.41, 59.20 and the spin rate 60 rad/s.  The
    mode at the spin rate moves only |Gamma|^2 off the level set, so on it the slowest
    time scale is the beat 2 pi / (59.20 - 56.41); off the level set, 2 pi / (60 - 59.20)."""
    vehicle, motion = _config_motion("rising_spinning.yaml", "rise-fast-fast-spin")
    b = classify(vehicle, motion)
    freq = np.unique(np.round(np.abs(b.ideal.spectrum.at(0).imag), 6))
    w1, w2, w3 = freq[freq > 1.0]
    assert w3 == pytest.approx(motion.spin, rel=1e-9)
    mu_e, scales = _equilibrium(vehicle, motion)
    mp = mass_properties(vehicle)
    for on_level_set, beat in ((True, w2 - w1), (False, w3 - w2)):
        mu0 = initial_state(mu_e, scales, 1e-3, np.random.default_rng(0), on_level_set)
        excited = excited_eigenvalues(mp, mu_e, mu0, scales)
        assert bool(np.any(np.isclose(np.abs(excited.imag), w3, atol=1e-6))) == (not on_level_set)
        duration, why = default_duration(excited, 0.0, False, float(b.ideal.growth_tol[0]), 1.0, 1e-3)
        assert duration == pytest.approx(50 * 2 * math.pi / beat, rel=1e-5)
        assert "beat" in why
    # The beat is what the deviation shows: the strongest line of its spectrum.
    run = simulate(vehicle, motion, duration=20.0)
    dev = run.trajectory.deviation - run.trajectory.deviation.mean()
    omega = 2 * math.pi * np.fft.rfftfreq(dev.size, run.trajectory.time[1])
    peak = omega[np.argmax(np.abs(np.fft.rfft(dev * np.hanning(dev.size))))]
    assert peak == pytest.approx(w2 - w1, abs=2 * math.pi / 20.0)


@pytest.mark.slow
def test_plot_title_clears_the_first_panel_title() -> None:
    import matplotlib.pyplot as plt

    from vehstab.output.simulation_plot import simulation_figure

    runs = [simulate(*LYAPUNOV["oblate-axial"], duration=1.0), simulate(*UNSTABLE["prolate-no-spin"], duration=1.0)]
    for count in (1, 2):
        fig = simulation_figure(runs[:count], "a vehicle with a long name", AMPLIFICATION_BOUND)
        try:
            fig.canvas.draw()
            renderer = fig.canvas.get_renderer()
            title = fig._suptitle.get_window_extent(renderer)
            first = fig.axes[0].title.get_window_extent(renderer)
            assert title.y0 > first.y1, (title, first)
        finally:
            plt.close(fig)


def test_off_level_set_run_is_reported() -> None:
    run = simulate(*LYAPUNOV["oblate-axial"], on_level_set=False, duration=20.0)
    assert run.on_level_set is False
    assert any("off the level set" in note for note in run.notes)
    assert run.max_amplification <= 20.0
    _assert_conserved(run)


# --- the starting point ----------------------------------------------------------------

def _equilibrium(vehicle: Vehicle, motion: AxialMotion):
    b = classify(vehicle, motion)
    n = int(b.model_dim[0])
    scales, _ = state_scales(mass_properties(vehicle), n)
    return b.state[0, :n], scales


@pytest.mark.parametrize("case", sorted(LEVEL_SET_CASES))
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), size=st.sampled_from([1e-8, 1e-3, 0.1]))
def test_on_level_set_start_keeps_the_casimirs(case: str, seed: int, size: float) -> None:
    mu_e, scales = _equilibrium(*LEVEL_SET_CASES[case])
    mu0 = initial_state(mu_e, scales, size, np.random.default_rng(seed), on_level_set=True)
    want, got = casimir_values(mu_e / scales), casimir_values(mu0 / scales)
    for name, value in want.items():
        assert abs(float(got[name]) - float(value)) <= 1e-12 * max(abs(float(value)), 1.0), name
    assert np.linalg.norm((mu0 - mu_e) / scales) > 0.0


@pytest.mark.parametrize("case", sorted(LEVEL_SET_CASES))
def test_off_level_set_start_changes_the_casimirs(case: str) -> None:
    mu_e, scales = _equilibrium(*LEVEL_SET_CASES[case])
    mu0 = initial_state(mu_e, scales, 1e-3, np.random.default_rng(0), on_level_set=False)
    want, got = casimir_values(mu_e / scales), casimir_values(mu0 / scales)
    worst = max(abs(float(got[k]) - float(v)) / max(abs(float(v)), 1.0) for k, v in want.items())
    assert worst > 1e-7
    ref = max(1.0, float(np.linalg.norm(mu_e / scales)))
    assert np.linalg.norm((mu0 - mu_e) / scales) == pytest.approx(1e-3 * ref, rel=1e-12)


# --- the rules that decide "consistent" ------------------------------------------------

def test_consistency_rules() -> None:
    rates = np.array([1.42, 1.10])
    assert consistency("unstable", 1e3, 1.40, rates, 5.0, "")[0]
    ok, note = consistency("unstable", 1e3, 1.15, rates, 5.0, "")
    assert ok and "mixture" in note
    assert not consistency("unstable", 1e3, 0.5, rates, 5.0, "")[0]
    assert not consistency("unstable", 1e3, 2.0, rates, 5.0, "")[0]
    assert not consistency("unstable", 1e3, 1.15, rates[:1], 5.0, "")[0]
    assert consistency("unstable", 200.0, None, rates[:1], 4.0, "no window")[0]      # 0.1 e^5.68 = 29
    assert not consistency("unstable", 2.0, None, rates[:1], 4.0, "no window")[0]
    assert consistency("lyapunov_stable", 0.9 * AMPLIFICATION_BOUND, None, rates, 1.0, "")[0]
    assert not consistency("lyapunov_stable", AMPLIFICATION_BOUND, None, rates, 1.0, "")[0]
    ok, note = consistency("spectrally_stable", 3.0, None, rates, 1.0, "")
    assert ok and "not proof" in note
    assert consistency("inconclusive", 1e6, None, rates, 1.0, "")[0]


@pytest.mark.parametrize("perturbation, duration", [(0.0, None), (-1e-3, None), (0.2, None), (math.nan, None),
                                                    (math.inf, None), (1e-3, 0.0), (1e-3, -1.0),
                                                    (1e-3, math.inf), (1e-3, math.nan)])
def test_bad_settings_are_config_errors(perturbation: float, duration: float | None) -> None:
    with pytest.raises(ConfigError):
        validate_settings(perturbation, duration)
    with pytest.raises(ConfigError):
        simulate(REMUS, AxialMotion("rest", 0, 0.0), perturbation=perturbation, duration=duration)


def test_to_dict_is_strict_json_even_with_non_finite_numbers() -> None:
    import dataclasses

    run = simulate(*LYAPUNOV["oblate-axial"], duration=2.0)
    broken = dataclasses.replace(run, energy_drift=math.nan, casimir_drifts={"|P|^2": math.inf})
    out = broken.to_dict()
    json.dumps(out, allow_nan=False)
    assert out["energy_drift"] is None and out["max_casimir_drift"] is None
    assert any("energy_drift" in note for note in out["notes"])


def test_core_module_is_pure() -> None:
    code = ("import sys, vehstab.simulation; bad = [m for m in ('typer', 'rich', 'yaml', 'matplotlib', "
            "'scipy.integrate') if m in sys.modules]; print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


# --- the command line ------------------------------------------------------------------

CONFIG = """\
name: test prolate
semiaxes: [0.5, 0.5, 2.0]
cg_offset: 0
equilibria:
  - name: spin
    axis: b3
    speed: 1.0
    spin: 50.0
  - name: plain
    axis: b3
    speed: 1.0
"""
KEYS = {"max_amplification", "energy_drift", "max_casimir_drift", "fitted_growth_rate", "spectral_growth_rate",
        "verdict", "consistent", "consistency_note", "duration", "perturbation", "on_level_set", "seed", "model",
        "name", "schema_version"}


@pytest.fixture()
def config_path(tmp_path):
    path = tmp_path / "prolate.yaml"
    path.write_text(CONFIG)
    return str(path)


@pytest.mark.slow
def test_cli_json(config_path: str) -> None:
    result = CliRunner().invoke(app, ["simulate", config_path, "--format", "json", "--duration", "2",
                                      "--off-level-set", "--seed", "3"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["schema_version"] == 1 and doc["vehicle"]["name"] == "test prolate"
    assert [r["name"] for r in doc["runs"]] == ["spin", "plain"]
    for run in doc["runs"]:
        assert KEYS <= set(run)
        assert run["on_level_set"] is False and run["seed"] == 3 and run["duration"] == 2.0
    assert [r["verdict"] for r in doc["runs"]] == ["lyapunov_stable", "unstable"]


def test_cli_table_one_equilibrium(config_path: str) -> None:
    result = CliRunner().invoke(app, ["simulate", config_path, "-e", "spin", "--duration", "1"])
    assert result.exit_code == 0, result.output
    assert "spin (kirchhoff-6)" in result.stdout and "plain" not in result.stdout


@pytest.mark.parametrize("args", [["--perturbation", "0.5"], ["--perturbation", "0"], ["--perturbation", "nan"],
                                  ["--duration", "-1"], ["-e", "nope"], ["--plot", "out.jpg"]])
def test_cli_bad_input_exits_2(config_path: str, args: list[str]) -> None:
    result = CliRunner().invoke(app, ["simulate", config_path, *args])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output


def test_cli_bad_config_exits_2(tmp_path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("semiaxes: [1, -1, 1]\n")
    assert CliRunner().invoke(app, ["simulate", str(path)]).exit_code == 2


@pytest.mark.slow
def test_cli_plot_writes_png(config_path: str, tmp_path) -> None:
    png = tmp_path / "run.png"
    result = CliRunner().invoke(app, ["simulate", config_path, "--duration", "3", "--perturbation", "1e-6",
                                      "--plot", str(png)])
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
