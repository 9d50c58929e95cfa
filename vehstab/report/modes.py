"""Per-motion mode report: modes, Krein frame, dissipation probe and leaf evidence.

These are extras of ``analyze``, computed after ``classify`` on the few points that need
them, from the same kernels (``stability.modes``).  ``attach_modes`` returns the result
with ``modes``, ``krein`` and ``dissipation`` set and the notes extended.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from vehstab.stability.modes import dissipation as dis
from vehstab.stability.modes.leaf import stratum_margin
from vehstab.stability.modes.mechanism import modes_at
from vehstab.stability.modes.modes import (Mode, PointProblem, certificate_frame, energy_sign, krein_energies, mode_dict,
                                           mode_label)
from vehstab.stability.results import BatchAnalysis
from vehstab.stability.verdicts import Verdict

_ON_AXIS = (Verdict.LYAPUNOV_STABLE, Verdict.SPECTRALLY_STABLE, Verdict.INCONCLUSIVE)


def _dissipation(problem: PointProblem, modes: list[Mode], hydro: Any, rho: float) -> dict[str, Any]:
    if hydro is None:
        hydro, text = dis.default_probe(problem)
        probe = {"source": "default", "description": text,
                 "derivatives": {d.name: float(d.value) for d in hydro.derivatives}}
    else:
        probe = {"source": "config", "description": "the config's hydrodynamics (eps = 1 is the config)"}
    d_jac = dis.probe_jacobian(problem, hydro, rho)
    growth = dis.first_order_growth(problem, modes, d_jac)
    flags = dis.destabilised(growth, d_jac)
    rows = [{"label": mode_label(problem, m.vector), "energy_sign": energy_sign(m.energy),
             "frequency": abs(m.eigenvalue.imag),
             "growth_per_unit_damping": None if g is None else g.real} for m, g in zip(modes, growth)]
    return {"probe": probe, "modes": rows,
            "destabilised": [r["label"] for r, bad in zip(rows, flags) if bad]}


def _dissipation_note(block: dict[str, Any]) -> str:
    probe = block["probe"]["description"]
    bad = [r for r in block["modes"]
           if r["growth_per_unit_damping"] is not None and r["label"] in block["destabilised"]]
    if not bad:
        return f"dissipation: no mode is destabilised to first order by the probe ({probe})"
    parts = []
    for r in bad:
        sign = {1: "positive", -1: "negative", None: "undetermined"}[r["energy_sign"]]
        g = r["growth_per_unit_damping"]
        parts.append(f"the {r['label']} mode at {r['frequency']:.4g} rad/s ({sign} energy) grows at {g:.3g} 1/s "
                     f"(e-folding {1.0 / g:.3g} s)")
    return "dissipation destabilises it: " + "; ".join(parts) + f", to first order at the probe's scale ({probe})"


def _krein(problem: PointProblem, modes: list[Mode], transverse: int, certified: bool, margin_tol: float) -> dict:
    frame = certificate_frame(problem, margin_tol) if certified else None
    out: dict[str, Any] = {"frame": "body", "transverse_eigenvalues": transverse, "certificate_frame": None}
    if frame is not None:
        signs = ([energy_sign(float(e)) for e in krein_energies(frame["s"], np.stack([m.vector for m in modes], -1))]
                 if modes else [])
        out["certificate_frame"] = {"rotation_rate": frame["rotation_rate"],
                                    "energy_signs": [s if m.kind == "oscillation" else None
                                                     for s, m in zip(signs, modes)]}
    return out


def attach_modes(result: Any, batch: BatchAnalysis, i: int, hydro: Any = None, rho: float = 1025.0) -> Any:
    """``result`` with its mode report (docs/modes.md); unchanged for a failed point."""
    if result.verdict is None:
        return result
    problem, modes, transverse = modes_at(batch, i)
    ec = result.energy_casimir
    tol = batch.ideal.tolerances
    krein = _krein(problem, modes, transverse, bool(ec["certified"]), tol.margin_tol)
    notes = list(result.notes)
    block = None
    if result.verdict in _ON_AXIS:
        block = _dissipation(problem, modes, hydro, rho)
        if result.verdict is Verdict.SPECTRALLY_STABLE:
            notes.append(_dissipation_note(block))
        elif block["destabilised"]:
            # With every integral the certificate used conserved and H decreasing, the
            # certificate would be a Lyapunov function of the damped system too.
            notes.append(_dissipation_note(block).replace("dissipation destabilises it:",
                                                           "dissipation destabilises it although it is certified:", 1)
                         + "; the certificate covers the ideal fluid, and this force does not conserve every "
                           "integral it used (or does work through the holding thrust)")
    if result.verdict is Verdict.SPECTRALLY_STABLE and result.model == "leonard-9" and result.orbit_dimension < 6:
        margin = stratum_margin(problem, tol.rank_tol)
        if margin is not None and margin > tol.margin_tol:
            notes.append("stable for perturbations that keep P parallel to Gamma: with the sub-Casimirs Pi.P and "
                         f"Pi.Gamma, H - sum(lambda_k g_k) is definite on that invariant set (margin {margin:.3g}; "
                         "Birtea & Comanescu, arXiv 1411.4388); evidence only, not a certificate, since a general "
                         "perturbation leaves the set")
    frame = krein["certificate_frame"]
    if frame is not None:
        rates = ", ".join(f"{rate:.4g} rad/s about b{name[-1]} (the {name} multiplier)"
                          for name, rate in frame["rotation_rate"].items())
        body = sorted({mode_label(problem, m.vector) for m in modes if energy_sign(m.energy) == -1})
        notes.append(f"the certificate holds in the frame rotating at {rates}: every mode has one energy sign "
                     "there" + (f"; in the body frame the {', '.join(body)} mode has negative energy" if body else ""))
    listed = [mode_dict(problem, m) for m in modes]
    return dataclasses.replace(result, modes=listed, krein=krein, dissipation=block, notes=notes)
