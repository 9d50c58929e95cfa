"""Result objects: one ``StabilityResult`` per motion, with a single ``to_dict``.

Every writer (table, JSON, CSV, ...) works from ``to_dict()``; nothing else formats a
result.  Non-finite numbers become None there, with a note saying why.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vehstab.physics.dynamics import MODELS
from vehstab.physics.equilibria import AXIS_NAMES, PLANE_NAMES
from vehstab.physics.mass_properties import MassProperties
from vehstab.physics.vehicle import Vehicle
from vehstab.stability.dissipative import CLOSED_FORM_IDS, DISSIPATIVE_BY_CODE
from vehstab.stability.dissipative_closed_form import CLOSED_FORMS
from vehstab.stability.notes import dissipative_notes, result_notes
from vehstab.stability.theorems import THEOREM_EXPRS
from vehstab.stability.verdict import ERROR_CODE, VERDICT_BY_CODE, Tolerances, Verdict

SCHEMA_VERSION = 1


def finite_or_none(x: Any) -> Any:
    """A JSON-safe copy: floats that are NaN or infinite become None, recursively."""
    if isinstance(x, dict):
        return {k: finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite_or_none(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


@dataclass(frozen=True)
class StabilityResult:
    """Verdict and evidence for one relative equilibrium (SI units)."""

    name: str
    family: str
    parameters: dict[str, Any]
    model: str
    state: dict[str, list[float] | None]
    verdict: Verdict | None
    growth_rate: float
    eigenvalues: list[complex]
    structural_zeros: int
    orbit_dimension: int
    residual: float
    energy_casimir: dict[str, Any]
    theorem: dict[str, Any] | None
    notes: list[str] = field(default_factory=list)
    tolerances: dict[str, float] = field(default_factory=dict)
    error: str | None = None
    modes: list[dict[str, Any]] | None = None
    krein: dict[str, Any] | None = None
    dissipation: dict[str, Any] | None = None
    dissipative: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict; the layout documented in README.md ("JSON output")."""
        out: dict[str, Any] = {"name": self.name, "family": self.family, **self.parameters,
                               "model": self.model, "state": self.state,
                               "verdict": self.verdict.value if self.verdict else None,
                               "growth_rate": self.growth_rate,
                               "growth_tol": self.tolerances.get("growth_tol"),
                               "eigenvalues": [[z.real, z.imag] for z in self.eigenvalues],
                               "structural_zeros": self.structural_zeros,
                               "orbit_dimension": self.orbit_dimension,
                               "generic": self.orbit_dimension == (6 if self.model == "leonard-9" else 4),
                               "residual": self.residual, "energy_casimir": self.energy_casimir,
                               "theorem": self.theorem, "notes": list(self.notes), "error": self.error,
                               "modes": self.modes, "krein": self.krein, "dissipation": self.dissipation}
        if self.dissipative is not None:          # only with hydrodynamics: other outputs are unchanged
            out["dissipative"] = self.dissipative
        return finite_or_none(out)


def vehicle_dict(vehicle: Vehicle, mp: MassProperties) -> dict[str, Any]:
    """The vehicle block of the JSON output, from a single (unbatched) vehicle."""
    return finite_or_none({
        "name": vehicle.name, "semiaxes": [float(a) for a in np.asarray(vehicle.semiaxes, float)],
        "fluid_density": float(vehicle.fluid_density), "gravity": float(vehicle.gravity),
        "mass": float(mp.mass), "displaced_mass": float(mp.displaced_mass),
        "cg_offset": float(mp.cg_offset), "mgl": float(mp.mgl),
        "added_mass": mp.added_masses.tolist(), "added_inertia": mp.added_inertias.tolist(),
        "body_inertia": mp.body_inertia.tolist(), "mass_diag": mp.mass_diag.tolist(),
        "inertia_diag": mp.inertia_diag.tolist(),
    })


def _theorem_dict(batch, i: int) -> dict[str, Any] | None:
    tid = batch.theorem_id(i)
    if tid is None:
        return None
    exprs = THEOREM_EXPRS[tid]
    conditions = [{"expr": expr, "lhs": float(batch.theorem_lhs[i, c]), "rhs": float(batch.theorem_rhs[i, c]),
                   "holds": bool(batch.theorem_holds[i, c])} for c, expr in enumerate(exprs)]
    verdict = VERDICT_BY_CODE[int(batch.theorem_verdict[i])]
    agrees = int(batch.theorem_verdict[i]) == int(batch.verdict[i])
    return {"id": tid, "verdict": verdict.value, "agrees": agrees, "conditions": conditions}


def _energy_casimir_dict(batch, i: int, tol: Tolerances) -> dict[str, Any]:
    margin = float(batch.margin[i])
    definite = {1: "positive", -1: "negative"}.get(int(batch.definite[i]))
    return {
        # A margin found at a point that is only near-degenerate is not a certificate.
        "certified": bool(margin > tol.margin_tol and not batch.near_degenerate[i]),
        "margin": margin,
        "definite": definite,
        "conserved": list(batch.conserved(i)),
        "multipliers": [float(x) for x in batch.multipliers[i, :len(batch.conserved(i))]],
        "free_multipliers": int(batch.free_multipliers[i]),
        "multiplier_limit": bool(batch.multiplier_limit[i]),
        "gradient_in_span": bool(not math.isnan(margin)),
    }


def _dissipative_closed_form(layer, i: int) -> dict[str, Any] | None:
    k = int(layer.closed_form[i])
    if k < 0:
        return None
    cid = CLOSED_FORM_IDS[k]
    conditions = [{"id": c.id, "expr": c.expr, "lhs": float(layer.cf_lhs[i, j]), "rhs": float(layer.cf_rhs[i, j]),
                   "holds": bool(layer.cf_holds[i, j])} for j, c in enumerate(CLOSED_FORMS[cid].conditions)]
    return {"id": cid, "verdict": DISSIPATIVE_BY_CODE[int(layer.cf_verdict[i])].value, "conditions": conditions}


def dissipative_dict(batch, i: int, ideal: Verdict | None) -> dict[str, Any] | None:
    """The ``dissipative`` block of point ``i`` (issue 8), or None without hydrodynamics."""
    layer = batch.dissipative
    if layer is None:
        return None
    code = int(layer.verdict[i])
    m = int(layer.n_eigenvalues[i])
    out = {"verdict": None if code < 0 else DISSIPATIVE_BY_CODE[code].value,
           "growth_rate": float(layer.growth_rate[i]),
           "eigenvalues": [[z.real, z.imag] for z in layer.eigenvalues[i, :m]],
           "thrust": layer.thrust[i, 0:3].tolist(), "torque": layer.thrust[i, 3:6].tolist(),
           "closed_form": _dissipative_closed_form(layer, i)}
    out["notes"] = dissipative_notes(out, layer, i, ideal)
    return finite_or_none(out)


def results_from_batch(batch, i: int, motion: object) -> StabilityResult:
    """Build the result object of point ``i`` of a ``BatchAnalysis``."""
    n = int(batch.model_dim[i])
    state = batch.state[i]
    m = int(batch.n_eigenvalues[i])
    code = int(batch.verdict[i])
    params = {key: np.asarray(value).tolist() for key, value in motion.parameters().items()}
    if "axis" in params:
        params["axis"] = AXIS_NAMES[int(params["axis"])]
    if "plane" in params:
        params["plane"] = PLANE_NAMES[int(params["plane"])]
        params["branch"] = "upright" if params["branch"] > 0 else "inverted"
    tol = batch.tolerances
    ec = _energy_casimir_dict(batch, i, tol)
    theorem = _theorem_dict(batch, i)
    ec["note"] = ""
    draft = StabilityResult(
        name=motion.name, family=motion.family, parameters=params,
        model=MODELS[n],
        state={"Pi": state[0:3].tolist(), "P": state[3:6].tolist(), "Gamma": state[6:9].tolist() if n == 9 else None},
        verdict=None if code == ERROR_CODE else VERDICT_BY_CODE[code],
        growth_rate=float(batch.growth_rate[i]), eigenvalues=list(batch.eigenvalues[i, :m]),
        structural_zeros=int(batch.structural_zeros[i]), orbit_dimension=int(batch.orbit_dim[i]),
        residual=float(batch.residual[i]), energy_casimir=ec, theorem=theorem,
        tolerances={**tol.to_dict(), "growth_tol": float(batch.growth_tol[i])}, error=batch.error(i),
    )
    # The first note explains the energy-Casimir test; the rest explain the verdict.
    ec["note"], *notes = result_notes(draft, batch, i)
    return dataclasses.replace(draft, notes=notes, dissipative=dissipative_dict(batch, i, draft.verdict))
