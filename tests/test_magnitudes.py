"""Coefficients are bounded in the vehicle's own units, and no floating-point warning reaches
stderr (issue 20, item 5).

``N_r: 1e155`` was accepted and gave "inconclusive ... within inf 1/s of zero" with
RuntimeWarnings; ``lift_slope: 1e308`` gave "the ideal-fluid layer failed" though the
ideal layer had not.  A coefficient in kg m^alpha s^beta may now be at most 1e6 m_f a^alpha
tau^beta (``config.magnitudes``), in the config, in a sweep's grid and in a boundary's
interval; and a non-finite forced layer says that it is the one that failed.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vehstab.cli.app import app
from vehstab.config import load_config, parse_config
from vehstab.errors import ConfigError
from vehstab.physics.equilibria import AxialMotion
from vehstab.physics.forces import Derivative, Fin, Hydrodynamics
from vehstab.physics.vehicle import Vehicle
from vehstab.pipeline.analysis import analyze

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
BASE = """
semiaxes: [0.8, 0.095, 0.095]
fluid_density: 1026
cg_offset: 0.02
equilibria: [{name: cruise, axis: b1, speed: 1.0}]
"""
# REMUS's own units: m_f = 1026 (4/3) pi 0.8 0.095^2 kg, a = 0.8 m, tau = sqrt(0.8 / 9.81) s.
M_F = 1026 * 4 / 3 * math.pi * 0.8 * 0.095**2
A, TAU = 0.8, math.sqrt(0.8 / 9.81)


def _with(hydro: str = "", added: str = "") -> str:
    return BASE + (f"hydrodynamics:\n{hydro}\n" if hydro else "") + (f"added_mass: {added}\n" if added else "")


@pytest.mark.parametrize("text, where, limit", [
    (_with("  derivatives: {N_r: 1.0e155}"), "hydrodynamics.derivatives.N_r", 1e6 * M_F * A**2 / TAU),
    (_with("  derivatives: {X_u|u|: -1.0e300}"), "hydrodynamics.derivatives.X_u|u|", 1e6 * M_F / A),
    (_with("  fins: [{name: r, plane: vertical, area: 0.0133, x: -0.68, lift_slope: 1.0e308}]"),
     "hydrodynamics.fins[0].lift_slope", 1e6),
    (_with("  fins: [{name: r, plane: vertical, area: 1.0e12, x: -0.68, lift_slope: 3.1}]"),
     "hydrodynamics.fins[0].area", 1e6 * A**2),
    (_with("  fins: [{name: r, plane: vertical, area: 0.01, x: -1.0e9, lift_slope: 3.1}]"),
     "hydrodynamics.fins[0].x", 1e6 * A),
    (_with(added="{X_udot: -1.0e300, Y_vdot: -30, Z_wdot: -30, K_pdot: -0.01, M_qdot: -3, N_rdot: -3}"),
     "added_mass.X_udot", 1e6 * M_F),
])
def test_huge_coefficients_are_refused_at_their_position(text: str, where: str, limit: float) -> None:
    with pytest.raises(ConfigError) as exc:
        parse_config(text, "v.yaml")
    message = str(exc.value)
    assert message.startswith("v.yaml:") and f": {where}: is outside the range" in message
    assert f"|value| <= {limit:.3g}" in message


def test_the_bound_is_the_stated_one() -> None:
    limit = 1e6 * M_F * A**2 / TAU
    parse_config(_with(f"  derivatives: {{N_r: {-0.99 * limit!r}}}"))
    with pytest.raises(ConfigError):
        parse_config(_with(f"  derivatives: {{N_r: {-1.01 * limit!r}}}"))


def test_every_example_config_is_within_its_bounds() -> None:
    for path in sorted((ROOT / "configs").glob("*.yaml")):
        load_config(str(path))


def test_sweep_grid_and_boundary_interval_are_bounded() -> None:
    finned = str(ROOT / "configs" / "remus100_finned.yaml")
    res = runner.invoke(app, ["sweep", finned, "-e", "cruise-1.0", "--grid", "hydrodynamics.derivatives.X_u|u|=0:1e155:3",
                              "-f", "csv", "-q"])
    assert res.exit_code == 2 and "where the model is meaningful" in res.stderr
    res = runner.invoke(app, ["boundary", finned, "-e", "cruise-1.0", "--solve", "hydrodynamics.fins.0.lift_slope",
                              "--within", "0:1e308"])
    assert res.exit_code == 2 and "--within" in res.stderr and "where the model is meaningful" in res.stderr


def test_a_non_finite_forced_layer_says_so_and_warns_nothing() -> None:
    """Through the Python API, which has no validator: the forced layer fails, and says that
    it is the one that failed (the ideal layer did not); no warning is raised."""
    for hydro in (Hydrodynamics(derivatives=(Derivative("N_r", 1e155),)),
                  Hydrodynamics(fins=(Fin("r", "vertical", 0.0133, -0.68, 1e308),))):
        vehicle = Vehicle(semiaxes=(0.8, 0.095, 0.095), fluid_density=1026.0, cg_offset=0.02, hydrodynamics=hydro)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            (r,) = analyze(vehicle, [AxialMotion("c", 0, 1.0)])
        assert r.verdict is not None and r.dissipative["verdict"] is None
        (note,) = r.dissipative["notes"]
        assert "forced linearisation" in note and "ideal-fluid layer did not fail" in note
        assert "inf" not in note


def test_no_floating_point_warning_reaches_stderr() -> None:
    """Coefficients just inside their bounds (damping rates of ~1e6 / tau, a lift slope of
    9e5): every command runs without a word on stderr but its own."""
    limit = 1e6 * M_F * A**2 / TAU
    text = _with(f"  derivatives: {{X_u|u|: -1.62, N_r: {-0.99 * limit!r}, Y_v: 3.0e7}}\n"
                 "  fins: [{name: r, plane: vertical, area: 0.0133, x: -0.68, lift_slope: 9.0e5}]")
    commands = [["analyze", "-", "-f", "json"], ["sweep", "-", "--grid", "speed=0:2:5", "-f", "csv", "-q"],
                ["boundary", "-", "--solve", "speed", "--samples", "11", "-f", "csv"],
                ["simulate", "-", "--duration", "0.001", "-f", "json"]]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for args in commands:
            res = runner.invoke(app, args, input=text)
            assert res.exit_code == 0, (args, res.output)
            assert "Warning" not in res.stderr and "warning" not in res.stderr, (args, res.stderr)
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)]
