"""Mechanism overlay of a 2-D stability map: each numerical boundary drawn in the style of
how stability is lost there, and the band where negative-energy modes exist hatched.

Between two adjacent grid cells of different verdicts, the shared cell edge is a boundary:

* ``hamiltonian_hopf`` where the unstable cell's fastest eigenvalue is complex (a quartet
  left the axis after two modes of opposite energy sign collided);
* ``divergence`` where it is real (lambda^2 passed through 0);
* ``certificate`` between two cells on the imaginary axis (only the margin changes sign);
* ``equilibrium`` next to a cell without an equilibrium.

The flags are computed by ``sweep.overlays.mechanism_flags`` (``stability.modes.signatures.
krein_flags`` on the plotted plane); this module only draws them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vehstab.stability.protocol import Layer
from vehstab.stability.verdicts import ERROR_CODE

STYLES = {
    "hamiltonian_hopf": dict(color="#1f4e9c", lw=2.2, ls="-", label="Hamiltonian–Hopf"),
    "divergence": dict(color="#7b1fa2", lw=2.2, ls=(0, (6, 2, 1, 2)), label="divergence"),
    "certificate": dict(color="#1b5e20", lw=3.2, ls=(0, (1, 1.5)), label="certificate only"),
    "equilibrium": dict(color="0.35", lw=1.6, ls="-", label="end of the family"),
}


def _mechanism(a: int, b: int, lead_a: bool, lead_b: bool, unstable: int) -> str:
    if ERROR_CODE in (a, b):
        return "equilibrium"
    if (a == unstable) == (b == unstable):
        return "certificate"
    lead = lead_a if a == unstable else lead_b
    return "hamiltonian_hopf" if lead else "divergence"


def _segments(verdict: np.ndarray, lead: np.ndarray, xe: np.ndarray, ye: np.ndarray, unstable: int) -> dict[str, list]:
    out: dict[str, list] = {name: [] for name in STYLES}
    for i, j in zip(*np.nonzero(verdict[:-1, :] != verdict[1:, :])):
        name = _mechanism(verdict[i, j], verdict[i + 1, j], lead[i, j], lead[i + 1, j], unstable)
        out[name].append([(xe[i + 1], ye[j]), (xe[i + 1], ye[j + 1])])
    for i, j in zip(*np.nonzero(verdict[:, :-1] != verdict[:, 1:])):
        name = _mechanism(verdict[i, j], verdict[i, j + 1], lead[i, j], lead[i, j + 1], unstable)
        out[name].append([(xe[i], ye[j + 1]), (xe[i + 1], ye[j + 1])])
    return out


def draw_mechanisms(ax: Any, flags: tuple[np.ndarray, np.ndarray], layer: Layer, verdict: np.ndarray, x: np.ndarray,
                    y: np.ndarray, xe: np.ndarray, ye: np.ndarray) -> list:
    """Draw the boundaries by mechanism and hatch the negative-energy band (``flags``:
    negative_energy and complex_lead on the plotted plane); legend handles."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    negative, lead = flags
    handles = []
    if negative.any():
        hatched = ax.contourf(x, y, negative.T.astype(float), levels=[0.5, 1.5], colors="none", hatches=["///"],
                              zorder=2)
        hatched.set_edgecolor("0.2")
        hatched.set_linewidth(0.0)
        handles.append(Patch(facecolor="none", edgecolor="0.15", hatch="///",
                             label="negative-energy modes"))
    for name, segs in _segments(verdict, lead, xe, ye, layer.table.unstable).items():
        if segs:
            style = STYLES[name]
            ax.add_collection(LineCollection(segs, colors=style["color"], linewidths=style["lw"],
                                             linestyles=[style["ls"]], zorder=3, capstyle="butt"))
            handles.append(Line2D([], [], color=style["color"], lw=style["lw"], ls=style["ls"],
                                  label=f"{style['label']} boundary (numerics)"))
    return handles
