"""``vehstab robust --plot``: the tornado of the growth rate and its distribution over the samples."""

from __future__ import annotations

from typing import Any

import numpy as np


def plot_robust(doc: dict[str, Any], growth: np.ndarray, path: str) -> None:
    """Left: each parameter's bar from its low to its high end (others nominal), largest swing
    on top, the nominal growth rate as a line.  Right: the histogram of the samples' growth
    rates, the worst case marked; 0 (the stability edge) dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    bars = doc["tornado"][::-1]
    g0 = doc["nominal"]["growth_rate"]
    for k, b in enumerate(bars):
        lo, hi = b["growth_rate_low"], b["growth_rate_high"]
        if lo is None or hi is None:
            continue
        left.barh(k, hi - lo, left=lo, color="tab:red" if hi > lo else "tab:blue", alpha=0.8)
    left.set_yticks(range(len(bars)), [b["parameter"] for b in bars], fontsize=8)
    if g0 is not None:
        left.axvline(g0, color="k", lw=1, label="nominal")
    left.axvline(0.0, color="grey", ls="--", lw=1)
    left.set_xlabel("growth rate (1/s), low end to high end (red: the high end grows faster)")
    left.set_title("tornado: one parameter at a time")
    finite = growth[np.isfinite(growth)]
    if finite.size:
        right.hist(finite, bins=min(80, max(10, int(np.sqrt(finite.size)))), color="tab:grey")
    right.axvline(0.0, color="grey", ls="--", lw=1, label="stability edge")
    worst = doc["worst_case"]["growth_rate"]
    if worst is not None:
        right.axvline(worst, color="tab:red", lw=1.5, label="worst case (search)")
    right.set_xlabel("growth rate (1/s)")
    right.set_ylabel("samples")
    right.set_title(f"{doc['samples']['count']:,} samples, {doc['layer']} layer")
    right.legend(fontsize=8)
    from matplotlib.ticker import MaxNLocator

    for ax in (left, right):
        ax.xaxis.set_major_locator(MaxNLocator(5))
    import os

    from vehstab.output.atomic import atomic_path

    try:
        with atomic_path(path, "--plot") as tmp:
            fig.savefig(tmp, format=os.path.splitext(path)[1].lower().lstrip(".") or "png", dpi=110)
    finally:
        plt.close(fig)
