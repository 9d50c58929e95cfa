"""Tests of vehstab.simulation and ``vehstab simulate``: nonlinear runs against the verdicts.

Every run here is short in wall time (the longest, REMUS at rest over 50 slow periods,
takes ~5 s); the whole module runs in well under a minute on two cores.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from vehstab.analysis import classify
from vehstab.cli.app import app
from vehstab.errors import ConfigError
from vehstab.physics import dynamics
from vehstab.physics.equilibria import AxialMotion
from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.vehicle import Vehicle
from vehstab.simulation import (
    AMPLIFICATION_BOUND, casimir_values, consistency, initial_state, simulate,
    validate_settings,
)
from vehstab.stability.scaling import state_scales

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
    eig = b.eigenvalues[0, :b.n_eigenvalues[0]]
    freq = np.abs(eig.imag)
    return 2.0 * math.pi / float(freq[freq > b.growth_tol[0]].min())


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


def test_default_unstable_run_stops_at_the_end_of_the_linear_regime() -> None:
    run = simulate(*UNSTABLE["remus-cruise"])
    assert run.stopped_early and run.final_time < run.duration
    assert run.trajectory.deviation[-1] == pytest.approx(0.3 * run.deviation_scale, rel=1e-6)
    assert run.fitted_growth_rate is None        # 10 x 1e-3 leaves no window below 1e-2
    assert run.consistent, run.consistency_note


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


def test_cli_plot_writes_png(config_path: str, tmp_path) -> None:
    png = tmp_path / "run.png"
    result = CliRunner().invoke(app, ["simulate", config_path, "--duration", "3", "--perturbation", "1e-6",
                                      "--plot", str(png)])
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
