"""How stability is lost at a threshold (``vehstab boundary``'s mechanism), from the modes
of a point just on each side of it; and the modes of one point of a batch.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vehstab.stability.modes.modes import (Mode, PointProblem, energy_sign, find_modes, group_from_names, mode_label,
                                           point_problem)
from vehstab.stability.results import BatchAnalysis


def problem_at(batch: BatchAnalysis, i: int) -> PointProblem:
    """The ``PointProblem`` of point i of a ``BatchAnalysis`` (its ideal layer)."""
    points, ideal = batch.points, batch.ideal
    n = int(points.model_dim[i])
    return point_problem(points.mp.take(np.array([i])), points.state[i, :n],
                         group_from_names(ideal.certificate.conserved(i), n), ideal.tolerances.rank_tol,
                         ideal.tolerances.span_rtol)


def modes_at(batch: BatchAnalysis, i: int) -> tuple[PointProblem, list[Mode], int]:
    problem = problem_at(batch, i)
    modes, transverse = find_modes(problem, float(batch.ideal.growth_tol[i]))
    return problem, modes, transverse


MECHANISMS = ("hamiltonian_hopf", "divergence", "certificate", "equilibrium")
_DIVERGENCE_RATIO = 5.0


def _mode_brief(problem: PointProblem, mode: Mode) -> dict[str, Any]:
    return {"label": mode_label(problem, mode.vector), "energy_sign": energy_sign(mode.energy),
            "frequency": abs(mode.eigenvalue.imag)}


def threshold_mechanism(stable: tuple[BatchAnalysis, int] | None,
                        unstable: tuple[BatchAnalysis, int] | None) -> dict[str, Any]:
    """How stability is lost at a threshold, from a point just on each side of it.

    ``stable``/``unstable`` are (BatchAnalysis, index) of the side points (None where the
    side has no equilibrium, or, for ``unstable``, where neither side is unstable).

    * ``equilibrium``: a side has no equilibrium (the family ends);
    * ``certificate``: neither side is unstable, only the energy-Casimir margin changes;
    * ``divergence``: the fastest-growing mode on the unstable side is real (lambda^2 through
      0); the mode is the stable side's slowest oscillation when its frequency is of the
      size of that growth, else the diverging mode itself (born from a zero eigenvalue);
    * ``hamiltonian_hopf``: it is a complex quartet: the two stable-side oscillations
      nearest its frequency collided (their body-frame energy signs are reported).
    """
    if stable is None:
        return {"mechanism": "equilibrium", "modes": [], "frequency": None}
    if unstable is None:
        return {"mechanism": "certificate", "modes": [], "frequency": None}
    p_s, modes_s, _ = modes_at(*stable)
    p_u, modes_u, _ = modes_at(*unstable)
    growing = [m for m in modes_u if m.kind in ("divergence", "unstable_oscillation")]
    oscillating = [m for m in modes_s if m.kind == "oscillation"]
    if not growing:
        return {"mechanism": "certificate", "modes": [], "frequency": None}
    lead = max(growing, key=lambda m: m.eigenvalue.real)
    if lead.kind == "divergence":
        # Near lambda^2 = 0 the stable side's frequency and the unstable side's growth are of
        # one size (both ~ sqrt(c |p - p*|)); a much faster slowest mode did not collide, and
        # the diverging mode was born from a zero eigenvalue (e.g. at rest): report it instead.
        slowest = min(oscillating, key=lambda m: abs(m.eigenvalue.imag)) if oscillating else None
        if slowest is not None and abs(slowest.eigenvalue.imag) <= _DIVERGENCE_RATIO * lead.eigenvalue.real:
            return {"mechanism": "divergence", "modes": [_mode_brief(p_s, slowest)], "frequency": 0.0}
        return {"mechanism": "divergence", "modes": [_mode_brief(p_u, lead)], "frequency": 0.0}
    if not oscillating:
        return {"mechanism": "hamiltonian_hopf", "modes": [], "frequency": abs(lead.eigenvalue.imag)}
    freq = abs(lead.eigenvalue.imag)
    pair = sorted(oscillating, key=lambda m: abs(abs(m.eigenvalue.imag) - freq))[:2]
    return {"mechanism": "hamiltonian_hopf", "modes": [_mode_brief(p_s, m) for m in pair], "frequency": freq}
