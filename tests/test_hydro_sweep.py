"""Sweeping the hydrodynamic model: ``hydrodynamics.derivatives.NAME`` and
``hydrodynamics.fins.N.area|x|lift_slope`` as grid and boundary parameters."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tests.test_reliability import assert_refused, invoke
from vehstab.config import load_config
from vehstab.physics.forces import Hydrodynamics, hydro_force, hydro_force_jacobian
from vehstab.sweep.grid import apply_parameters, build_grid, select_motion
from vehstab.sweep.parameters import available_parameters, lookup_parameter

ROOT = Path(__file__).resolve().parent.parent
FINNED = str(ROOT / "configs" / "remus100_finned.yaml")
REMUS = str(ROOT / "configs" / "remus100.yaml")


def _point(hydro: Hydrodynamics, k: int) -> Hydrodynamics:
    """The scalar model of batch point k (every array field indexed at k)."""
    pick = lambda x: float(np.broadcast_to(x, hydro.batch_shape())[k])    # noqa: E731
    return Hydrodynamics(tuple(replace(d, value=pick(d.value)) for d in hydro.derivatives),
                         tuple(replace(f, area=pick(f.area), x=pick(f.x), lift_slope=pick(f.lift_slope))
                               for f in hydro.fins))


def test_swept_fields_broadcast_over_the_batch() -> None:
    """A grid over fin area x fin position x a new derivative gives, point by point, the
    forces and Jacobian of the scalar model with those values: one batched call, no loop."""
    cfg = load_config(FINNED)
    grid = build_grid(cfg, ["hydrodynamics.fins.0.area=0:0.04:3", "hydrodynamics.fins.1.x=-0.7,-0.5",
                            "hydrodynamics.derivatives.Y_v=-9,-1"], "cruise-1.0")
    vehicle, _ = grid.batch(0, grid.size)
    hydro = vehicle.hydrodynamics
    assert hydro.batch_shape() == (12,)
    rng = np.random.default_rng(3)
    nu = rng.normal(size=(12, 6))
    rho = cfg.vehicle.fluid_density
    forces, jac = hydro_force(hydro, rho, nu), hydro_force_jacobian(hydro, rho, nu)
    values = grid.values_at(0, grid.size)
    for k in range(12):
        one = _point(hydro, k)
        assert one.fins[0].area == values["hydrodynamics.fins.0.area"][k]
        assert one.fins[1].x == values["hydrodynamics.fins.1.x"][k]
        assert {d.name: d.value for d in one.derivatives}["Y_v"] == values["hydrodynamics.derivatives.Y_v"][k]
        np.testing.assert_allclose(forces[k], hydro_force(one, rho, nu[k]), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(jac[k], hydro_force_jacobian(one, rho, nu[k]), rtol=1e-13, atol=1e-13)


def test_a_swept_existing_derivative_replaces_its_value() -> None:
    cfg = load_config(FINNED)
    motion = select_motion(cfg, "cruise-1.0")
    p = lookup_parameter("hydrodynamics.derivatives.X_u|u|")
    assert p.value_in(cfg.vehicle, motion) == -1.62 and p.unit == term_unit_of("X_u|u|")
    vehicle, _ = apply_parameters(cfg.vehicle, motion, {p.name: np.array([-3.0, -1.0])})
    names = [d.name for d in vehicle.hydrodynamics.derivatives]
    assert names == [d.name for d in cfg.vehicle.hydrodynamics.derivatives]        # replaced, not added
    nu = np.array([[1.2, 0, 0, 0, 0, 0]] * 2)
    np.testing.assert_allclose(hydro_force(vehicle.hydrodynamics, 1026.0, nu)[:, 0], [-3 * 1.44, -1.44], rtol=1e-14)
    # a term the config does not give starts from 0
    assert lookup_parameter("hydrodynamics.derivatives.N_r").value_in(cfg.vehicle, motion) == 0.0


def term_unit_of(name: str) -> str:
    from vehstab.physics.forces import term_unit
    return term_unit(name)


def test_available_names_follow_the_config() -> None:
    cfg = load_config(FINNED)
    names = available_parameters(cfg, cfg.motions[1])
    assert "hydrodynamics.derivatives.K_p" in names and "hydrodynamics.fins.1.lift_slope" in names
    plain = load_config(REMUS)
    assert not any(n.startswith("hydrodynamics") for n in available_parameters(plain, plain.motions[1]))


@pytest.mark.parametrize("config, spec, needles", [
    (FINNED, "hydrodynamics.fins.2.area=0:1:2", ("there is no fin 2", "hydrodynamics.fins.1.area")),
    (FINNED, "hydrodynamics.fins.0.aera=0:1:2", ("unknown parameter", "did you mean 'hydrodynamics.fins.0.area'?")),
    (FINNED, "hydrodynamics.fins.0.area=-0.01:0.1:3", ("must be >= 0", "(got -0.01 m^2)")),
    (FINNED, "hydrodynamics.fins.0.lift_slope=-1,1", ("must be >= 0",)),
    (FINNED, "hydrodynamics.derivatives.Q_v=1,2", ("not an SNAME derivative name", "unknown force letter 'Q'")),
    (REMUS, "hydrodynamics.fins.0.area=0:1:2", ("no 'hydrodynamics' key",)),
    (REMUS, "hydrodynamics.derivatives.Y_v=-2,-1", ("no 'hydrodynamics' key",)),
])
def test_bad_hydro_parameters_are_refused(config: str, spec: str, needles: tuple[str, ...]) -> None:
    res = invoke("sweep", config, "-e", "cruise-1.0", "--grid", spec, "--format", "jsonl")
    assert_refused(res, None, None, (f"--grid {spec!r}", *needles))
    if "must be >= 0" in needles:
        return                                  # a bad value, not a bad name: --solve takes the name
    res = invoke("boundary", config, "-e", "cruise-1.0", "--solve", spec.partition("=")[0])
    assert res.exit_code == 2 and len(res.stderr.splitlines()) == 1 and "Traceback" not in res.output
