"""Result objects: one ``StabilityResult`` per motion, with a single ``to_dict``.

``results_from_batch`` reads point i of a ``BatchAnalysis`` into one; every writer (table,
JSON, CSV, ...) works from ``to_dict()``; nothing else formats a result.  Non-finite
numbers become None there, with a note saying why.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vehstab.physics.dynamics import MODELS
from vehstab.physics.equilibria import AXIS_NAMES, PLANE_NAMES
from vehstab.physics.forces import VELOCITY_NAMES
from vehstab.physics.mass_properties import MassProperties, added_mass_matrix
from vehstab.physics.vehicle import Vehicle
from vehstab.report.closed_loop import closed_loop_dict
from vehstab.report.notes import conditioning_dict, dissipative_notes, result_notes
from vehstab.report.numbers import finite_or_none
from vehstab.stability.closed_form import ClosedFormResult
from vehstab.stability.dissipative.layer import DissipativeResult
from vehstab.stability.ideal.layer import IdealResult
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.results import BatchAnalysis
from vehstab.stability.verdicts import Verdict

SCHEMA_VERSION = 1


@dataclass(frozen=True)
class LayerVerdict:
    """One layer's verdict at one motion, typed: the same form in every layer.

    Attributes
    ----------
    layer
        ``ideal``, ``dissipative`` or ``closed_loop`` (``stability.layers``).
    verdict
        A ``Verdict`` (None where the point failed).
    growth_rate, growth_tol
        The largest real part of the layer's spectrum and the tolerance it was compared
        with, 1/s.
    margin
        The energy-Casimir margin of the layer's certificate (dimensionless), or None for a
        layer without one (the dissipative layer; a closed loop without shaping).
    eigenvalues
        The layer's spectrum, structural zeros removed: a complex ``ndarray``, 1/s.
    """

    layer: str
    verdict: Verdict | None
    growth_rate: float
    growth_tol: float
    margin: float | None
    eigenvalues: np.ndarray = field(compare=False)

    def __repr__(self) -> str:
        verdict = self.verdict.value if self.verdict is not None else None
        return f"LayerVerdict({self.layer!r}, {verdict}, growth_rate={self.growth_rate:.4g})"


@dataclass(frozen=True)
class StabilityResult:
    """Verdict and evidence for one relative equilibrium (SI units).

    The headline (``verdict``, ``growth_rate``, ``growth_tol``, ``margin``,
    ``eigenvalues``) is the ideal fluid's, Leonard's model; ``layers`` holds every layer the
    vehicle has as a ``LayerVerdict`` (``result.layers["dissipative"].verdict`` is a
    ``Verdict`` too), and ``dissipative`` and ``closed_loop`` their JSON blocks.
    ``eigenvalues`` is a complex ``ndarray`` (1/s), as in every layer; ``to_dict()`` is
    the JSON layout of docs/json.md.
    """

    name: str
    family: str
    parameters: dict[str, Any]
    model: str
    state: dict[str, list[float] | None]
    verdict: Verdict | None
    growth_rate: float
    eigenvalues: np.ndarray = field(compare=False)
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
    closed_loop: dict[str, Any] | None = None
    conditioning: dict[str, Any] | None = None
    layers: dict[str, LayerVerdict] = field(default_factory=dict, compare=False)

    @property
    def growth_tol(self) -> float:
        """The tolerance the growth rate was compared with, 1/s (NaN where the point failed)."""
        return float(self.tolerances.get("growth_tol", math.nan))

    @property
    def margin(self) -> float:
        """The energy-Casimir margin (dimensionless; > margin_tol certifies; NaN where the
        point failed or the gradient of H is outside the span of the conserved quantities)."""
        value = self.energy_casimir.get("margin")
        return math.nan if value is None else float(value)

    def layer(self, name: str) -> LayerVerdict:
        """The ``LayerVerdict`` of layer ``name`` (``ideal``, ``dissipative``, ``closed_loop``).

        Raises
        ------
        KeyError
            The vehicle has no such layer (e.g. ``dissipative`` without hydrodynamics).
        """
        if name not in self.layers:
            raise KeyError(f"{self.name}: no {name!r} layer; this result has {', '.join(self.layers) or 'none'}")
        return self.layers[name]

    def __repr__(self) -> str:
        verdict = self.verdict.value if self.verdict is not None else None
        others = "".join(f", {name}={lv.verdict.value if lv.verdict else None}" for name, lv in self.layers.items()
                         if name != "ideal")
        error = f", error={self.error[:60]!r}" if self.error else ""
        return (f"StabilityResult({self.name!r}, {verdict}, growth_rate={self.growth_rate:.4g}, "
                f"margin={self.margin:.4g}{others}{error})")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict; the layout documented in docs/json.md."""
        out: dict[str, Any] = {"name": self.name, "family": self.family, **self.parameters,
                               "model": self.model, "state": self.state,
                               "verdict": self.verdict.value if self.verdict else None,
                               "growth_rate": self.growth_rate,
                               "growth_tol": self.tolerances.get("growth_tol"),
                               "eigenvalues": [[z.real, z.imag] for z in np.asarray(self.eigenvalues).tolist()],
                               "structural_zeros": self.structural_zeros,
                               "orbit_dimension": self.orbit_dimension,
                               "generic": self.orbit_dimension == (6 if self.model == "leonard-9" else 4),
                               "residual": self.residual, "energy_casimir": self.energy_casimir,
                               "theorem": self.theorem, "notes": list(self.notes), "error": self.error,
                               "modes": self.modes, "krein": self.krein, "dissipation": self.dissipation}
        if self.dissipative is not None:          # only with hydrodynamics: other outputs are unchanged
            out["dissipative"] = self.dissipative
        if self.closed_loop is not None:          # only with control
            out["closed_loop"] = self.closed_loop
        if self.conditioning is not None:         # only where ill-conditioning made the verdict inconclusive
            out["conditioning"] = self.conditioning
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
        # M_A in SNAME order (u, v, w, p, q, r): -[[X_udot, ...], ...]; Lamb's is diagonal.
        "added_mass_matrix": added_mass_matrix(vehicle).tolist(),
        "added_mass_source": "lamb" if vehicle.added_mass is None else "config",
    })


def _theorem_dict(ideal: IdealResult, i: int) -> dict[str, Any] | None:
    closed = ideal.closed_form
    form = closed.form(i)
    if form is None:
        return None
    conditions = [{"expr": c.expr, "lhs": float(closed.lhs[i, k]), "rhs": float(closed.rhs[i, k]),
                   "holds": bool(closed.holds[i, k])} for k, c in enumerate(form.conditions)]
    verdict = ideal.table.verdict(closed.verdict[i])
    agrees = int(closed.verdict[i]) == int(ideal.verdict[i])
    return {"id": form.id, "verdict": verdict.value, "agrees": agrees, "conditions": conditions}


def _energy_casimir_dict(ideal: IdealResult, i: int, tol: Tolerances) -> dict[str, Any]:
    cert = ideal.certificate
    margin = float(cert.margin[i])
    definite = {1: "positive", -1: "negative"}.get(int(cert.definite[i]))
    return {
        # A margin found at a point that is only near-degenerate is not a certificate.
        "certified": cert.certified(i, tol.margin_tol),
        "margin": margin,
        "definite": definite,
        "conserved": list(cert.conserved(i)),
        "multipliers": [float(x) for x in cert.multipliers[i, :len(cert.conserved(i))]],
        "free_multipliers": int(cert.free_multipliers[i]),
        "multiplier_limit": bool(cert.multiplier_limit[i]),
        "gradient_in_span": bool(not math.isnan(margin)),
    }


def closed_form_dict(closed: ClosedFormResult, table, i: int) -> dict[str, Any] | None:
    """A layer's closed form at point i with its conditions by id, or None."""
    form = closed.form(i) if closed is not None else None
    if form is None:
        return None
    conditions = [{"id": c.id, "expr": c.expr, "lhs": float(closed.lhs[i, k]), "rhs": float(closed.rhs[i, k]),
                   "holds": bool(closed.holds[i, k])} for k, c in enumerate(form.conditions)]
    return {"id": form.id, "verdict": table.verdict(closed.verdict[i]).value, "conditions": conditions}


def dissipative_dict(layer: DissipativeResult | None, i: int, ideal: Verdict | None) -> dict[str, Any] | None:
    """The ``dissipative`` block of point ``i``, or None without hydrodynamics."""
    if layer is None:
        return None
    code = int(layer.verdict[i])
    out = {"verdict": None if code < 0 else layer.table.verdict(code).value,
           "growth_rate": float(layer.growth_rate[i]),
           "eigenvalues": [[z.real, z.imag] for z in layer.spectrum.at(i)],
           "thrust": layer.thrust[i, 0:3].tolist(), "torque": layer.thrust[i, 3:6].tolist(),
           "closed_form": closed_form_dict(layer.closed_form, layer.table, i)}
    conditioning = conditioning_dict(layer, i)
    if conditioning is not None:
        out["conditioning"] = conditioning
    if layer.kinked[i]:                   # only where the forces are not differentiable at nu_e
        here = [(what, k) for what, k, where in layer.kink_terms if i in where]
        out["nondifferentiable"] = {"terms": [what for what, _ in here],
                                    "velocities": [VELOCITY_NAMES[k] for k in sorted({k for _, k in here})],
                                    "one_sided_growth_rates": layer.one_sided[i].tolist(),
                                    "unstable_side": int(layer.kink_unstable[i]) or None}
    out["notes"] = dissipative_notes(out, layer, i, ideal)
    return finite_or_none(out)


def results_from_batch(batch: BatchAnalysis, i: int, motion: object, control: Any = None) -> StabilityResult:
    """Build the result object of point ``i`` of a ``BatchAnalysis`` (``control``: the
    vehicle's, for its closed-loop block)."""
    points, ideal = batch.points, batch.ideal
    n = int(points.model_dim[i])
    state = points.state[i]
    code = int(ideal.verdict[i])
    params = {key: np.asarray(value).tolist() for key, value in motion.parameters().items()}
    if "axis" in params:
        params["axis"] = AXIS_NAMES[int(params["axis"])]
    if "plane" in params:
        params["plane"] = PLANE_NAMES[int(params["plane"])]
        params["branch"] = "upright" if params["branch"] > 0 else "inverted"
    tol = ideal.tolerances
    ec = _energy_casimir_dict(ideal, i, tol)
    theorem = _theorem_dict(ideal, i)
    ec["note"] = ""
    draft = StabilityResult(
        name=motion.name, family=motion.family, parameters=params,
        model=MODELS[n],
        state={"Pi": state[0:3].tolist(), "P": state[3:6].tolist(), "Gamma": state[6:9].tolist() if n == 9 else None},
        verdict=ideal.table.verdict(code),
        growth_rate=float(ideal.growth_rate[i]), eigenvalues=ideal.spectrum.at(i).copy(),
        structural_zeros=int(ideal.spectrum.structural_zeros[i]), orbit_dimension=int(points.orbit_dim[i]),
        residual=float(points.residual[i]), energy_casimir=ec, theorem=theorem,
        tolerances={**tol.to_dict(), "growth_tol": float(ideal.growth_tol[i])}, error=points.error(i),
        conditioning=conditioning_dict(ideal, i),
    )
    # The first note explains the energy-Casimir test; the rest explain the verdict.
    ec["note"], *notes = result_notes(draft, batch, i)
    return dataclasses.replace(draft, notes=notes, dissipative=dissipative_dict(batch.dissipative, i, draft.verdict),
                               closed_loop=closed_loop_dict(batch, i, control), layers=layer_verdicts(batch, i))


def layer_verdicts(batch: BatchAnalysis, i: int) -> dict[str, LayerVerdict]:
    """Every layer's ``LayerVerdict`` at point i, in the registry's order."""
    out = {}
    for name, layer in batch.layers.items():
        certificate = getattr(layer, "certificate", None)
        out[name] = LayerVerdict(name, layer.verdict_at(i), float(layer.growth_rate[i]), float(layer.growth_tol[i]),
                                 None if certificate is None else float(certificate.margin[i]),
                                 layer.spectrum.at(i).copy())
    return out
