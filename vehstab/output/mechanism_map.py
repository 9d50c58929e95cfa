"""Mechanism overlay of a 2-D stability map: each numerical boundary drawn in the style of
how stability is lost there, and the band where negative-energy modes exist hatched.

Between two adjacent grid cells of different verdicts, the shared cell edge is a boundary:

* ``hamiltonian_hopf`` where the unstable cell's fastest eigenvalue is complex (a quartet
  left the axis after two modes of opposite energy sign collided);
* ``divergence`` where it is real (lambda^2 passed through 0);
* ``certificate`` between two cells on the imaginary axis (only the margin changes sign);
* ``equilibrium`` next to a cell without an equilibrium.

The flags come from ``stability.signatures.krein_flags`` on a re-classification of the
plotted plane (the same ``classify`` the sweep ran).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vehstab.analysis import classify
from vehstab.stability.signatures import krein_flags
from vehstab.stability.verdict import ERROR_CODE, VERDICT_CODES, Verdict
from vehstab.sweep.grid import apply_parameters

STYLES = {
    "hamiltonian_hopf": dict(color="#1f4e9c", lw=2.2, ls="-", label="Hamiltonian–Hopf"),
    "divergence": dict(color="#7b1fa2", lw=2.2, ls=(0, (6, 2, 1, 2)), label="divergence"),
    "certificate": dict(color="#1b5e20", lw=3.2, ls=(0, (1, 1.5)), label="certificate only"),
    "equilibrium": dict(color="0.35", lw=1.6, ls="-", label="end of the family"),
}
_UNSTABLE = VERDICT_CODES[Verdict.UNSTABLE]


def plane_flags(grid: Any, plan: Any, xname: str, yname: str, x: np.ndarray, y: np.ndarray):
    """(negative_energy, complex_lead) on the plotted (x, y) plane, shape (nx, ny)."""
    gx, gy = np.meshgrid(x, y, indexing="ij")
    values = {k: np.full(gx.size, v) for k, v in plan.fixed.items()}
    values.update({xname: gx.ravel(), yname: gy.ravel()})
    vehicle, motion = apply_parameters(grid.vehicle, grid.motion, values)
    negative, complex_lead = krein_flags(classify(vehicle, motion))
    return negative.reshape(gx.shape), complex_lead.reshape(gx.shape)


def _mechanism(a: int, b: int, lead_a: bool, lead_b: bool) -> str:
    if ERROR_CODE in (a, b):
        return "equilibrium"
    if (a == _UNSTABLE) == (b == _UNSTABLE):
        return "certificate"
    lead = lead_a if a == _UNSTABLE else lead_b
    return "hamiltonian_hopf" if lead else "divergence"


def _segments(verdict: np.ndarray, lead: np.ndarray, xe: np.ndarray, ye: np.ndarray) -> dict[str, list]:
    out: dict[str, list] = {name: [] for name in STYLES}
    nx, ny = verdict.shape
    for i, j in zip(*np.nonzero(verdict[:-1, :] != verdict[1:, :])):
        name = _mechanism(verdict[i, j], verdict[i + 1, j], lead[i, j], lead[i + 1, j])
        out[name].append([(xe[i + 1], ye[j]), (xe[i + 1], ye[j + 1])])
    for i, j in zip(*np.nonzero(verdict[:, :-1] != verdict[:, 1:])):
        name = _mechanism(verdict[i, j], verdict[i, j + 1], lead[i, j], lead[i, j + 1])
        out[name].append([(xe[i], ye[j + 1]), (xe[i + 1], ye[j + 1])])
    return out


def draw_mechanisms(ax: Any, grid: Any, plan: Any, verdict: np.ndarray, x: np.ndarray, y: np.ndarray,
                    xe: np.ndarray, ye: np.ndarray) -> list:
    """Draw the boundaries by mechanism and hatch the negative-energy band; legend handles."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    xname, yname = plan.free
    negative, lead = plane_flags(grid, plan, xname, yname, x, y)
    handles = []
    if negative.any():
        hatched = ax.contourf(x, y, negative.T.astype(float), levels=[0.5, 1.5], colors="none", hatches=["///"],
                              zorder=2)
        hatched.set_edgecolor("0.2")
        hatched.set_linewidth(0.0)
        handles.append(Patch(facecolor="none", edgecolor="0.15", hatch="///",
                             label="negative-energy modes"))
    for name, segs in _segments(verdict, lead, xe, ye).items():
        if segs:
            style = STYLES[name]
            ax.add_collection(LineCollection(segs, colors=style["color"], linewidths=style["lw"],
                                             linestyles=[style["ls"]], zorder=3, capstyle="butt"))
            handles.append(Line2D([], [], color=style["color"], lw=style["lw"], ls=style["ls"],
                                  label=f"{style['label']} boundary (numerics)"))
    return handles
