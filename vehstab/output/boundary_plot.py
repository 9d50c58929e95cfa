"""The threshold curves of ``vehstab boundary --over`` (matplotlib, imported lazily)."""

from __future__ import annotations

import os
from typing import Any

from vehstab.output.atomic import atomic_path
from vehstab.output.boundary_out import side_label
from vehstab.output.table import VERDICT_STYLE

_COLOURS = {"lyapunov_stable": "#1a9850", "spectrally_stable": "#fdae61", "unstable": "#d73027",
            "inconclusive": "#762a83", None: "#7f7f7f"}


def plot_threshold_curves(doc: dict[str, Any], path: str) -> None:
    """Threshold value against the second parameter, one line per kind of verdict change,
    with the closed form dashed where a theorem applies."""
    try:
        import matplotlib
    except ImportError as exc:                      # pragma: no cover - depends on the install
        from vehstab.errors import ConfigError

        raise ConfigError("--plot needs matplotlib: pip install 'vehstab[plot]'") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    over, param = doc["over"], doc["parameter"]
    curves: dict[tuple, dict[str, list]] = {}
    for q, row in zip(over["values"], doc["thresholds"]):
        for t in row:
            c = curves.setdefault((side_label(t, "below"), side_label(t, "above")),
                                  {"q": [], "v": [], "cf_q": [], "cf": []})
            c["q"].append(q)
            c["v"].append(t["value"])
            if t["closed_form"] is not None:
                c["cf_q"].append(q)
                c["cf"].append(t["closed_form"])
    fig, ax = plt.subplots(figsize=(7.5, 5.0), dpi=120)
    for (below, above), c in curves.items():
        ax.plot(c["q"], c["v"], "o-", color=_COLOURS.get(above, _COLOURS[None]), lw=2, ms=4,
                label=f"{below} below → {above} above")
        if c["cf"]:
            ax.plot(c["cf_q"], c["cf"], "--", color="k", lw=1, label="closed form (Leonard 1997)")
    lo, hi = param["within"]
    if len(curves) == 1:
        # One boundary: shade the verdict regions on either side, like the paper's figures.
        ((below, above), c), = curves.items()
        ax.fill_between(c["q"], lo, c["v"], color=_COLOURS.get(below, _COLOURS[None]), alpha=0.12, lw=0,
                        label=below)
        ax.fill_between(c["q"], c["v"], hi, color=_COLOURS.get(above, _COLOURS[None]), alpha=0.12, lw=0,
                        label=above)
    ax.set_ylim(lo, hi)
    ax.set_xlabel(f"{over['name']} ({over['unit']})")
    ax.set_ylabel(f"critical {param['name']} ({param['unit']})")
    ax.set_title(f"{doc['vehicle'] or 'vehicle'} — {doc['equilibrium']}: where the verdict changes")
    ax.grid(True, alpha=0.3)
    if curves:
        ax.legend(loc="best", fontsize=8)
    else:
        ax.text(0.5, 0.5, "no verdict change in range", transform=ax.transAxes, ha="center")
    fig.tight_layout()
    try:
        # Atomic, as every output: a full disk must not destroy an older plot.
        with atomic_path(path, "--plot") as tmp:
            fig.savefig(tmp, format=os.path.splitext(path)[1].lower().lstrip(".") or "png")
    finally:
        plt.close(fig)


__all__ = ["plot_threshold_curves", "VERDICT_STYLE"]
