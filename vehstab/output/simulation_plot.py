"""PNG plot for ``vehstab simulate --plot``: scaled deviation against time, one panel per run.

matplotlib (Agg backend) is imported inside ``write_simulation_plot``, so importing this
module costs nothing.  The plot reads ``SimulationResult`` objects, not their dicts,
because the time series is not part of the JSON output.
"""

from __future__ import annotations

import os
from typing import Sequence

import numpy as np

VERDICT_COLOUR = {"unstable": "tab:red", "lyapunov_stable": "tab:green",
                  "spectrally_stable": "tab:olive", "inconclusive": "tab:purple",
                  "asymptotically_stable": "tab:cyan"}
# verdicts whose run is checked against a rate: growth (unstable) or decay (forced, stable)
RATE_VERDICTS = ("unstable", "asymptotically_stable")


def _panel(ax, run, bound: float) -> None:
    """One run: deviation, the spectral prediction or the stable reference levels."""
    traj = run.trajectory
    t, dev = traj.time, traj.deviation
    d0 = run.initial_deviation
    colour = VERDICT_COLOUR.get(run.verdict, "tab:blue")
    ax.semilogy(t, dev, color=colour, lw=0.8, label="simulation")
    if run.verdict in RATE_VERDICTS:
        top = max(float(dev.max()), d0) * 3.0
        t_pred = t[d0 * np.exp(run.spectral_growth_rate * t) <= top]
        ax.semilogy(t_pred, d0 * np.exp(run.spectral_growth_rate * t_pred), "k--", lw=1.0,
                    label=f"spectral prediction d₀·e^(σt), σ = {run.spectral_growth_rate:.4g} 1/s")
        if run.fit_interval is not None:
            t0, t1 = run.fit_interval
            what = "linear regime" if run.verdict == "unstable" else "slowest mode"
            ax.axvspan(t0, t1, color="0.88", zorder=0, label=f"fit window ({what})")
            t_fit = np.linspace(t0, t1, 50)
            anchor = float(np.interp(t0, t, dev))
            ax.semilogy(t_fit, anchor * np.exp(run.fitted_growth_rate * (t_fit - t0)), color="tab:blue",
                        ls=":", lw=2.0, label=f"least-squares fit, σ_fit = {run.fitted_growth_rate:.4g} 1/s")
    else:
        ax.axhline(d0, color="k", ls="--", lw=1.0, label=f"initial deviation d₀ = {d0:.3g}")
        ax.axhline(bound * d0, color="tab:red", ls=":", lw=1.0, label=f"consistency bound {bound:g}·d₀")
    lo = min(float(dev[dev > 0].min()) if np.any(dev > 0) else d0, d0)
    hi = max(float(dev.max()), d0 * (bound if run.verdict not in RATE_VERDICTS else 1.0))
    ax.set_ylim(lo / 3.0, hi * 3.0)
    ax.set_xlim(0.0, float(t[-1]))
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(r"scaled deviation $|\mu - \mu_e|_d$ (dimensionless)")
    mark = "consistent" if run.consistent else "INCONSISTENT"
    where = "on" if run.on_level_set else "off"
    ax.set_title(f"{run.name} ({run.model}): {run.verdict}, simulation {mark}\n"
                 f"perturbation {run.perturbation:g} {where} the Casimir level set, seed {run.seed}, "
                 f"max amplification {run.max_amplification:.3g}", fontsize=9)
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right" if run.verdict == "unstable" else "upper right", framealpha=0.9)


def simulation_figure(runs: Sequence, vehicle_name: str | None, bound: float):
    """The matplotlib Figure of ``write_simulation_plot`` (one panel per run), not saved."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # Constrained layout reserves room for the suptitle; tight_layout does not, and with
    # another font the figure title can run into the first panel's two-line title.
    fig, axes = plt.subplots(len(runs), 1, figsize=(8.0, 3.6 * len(runs) + 0.6), squeeze=False,
                             layout="constrained")
    for ax, run in zip(axes[:, 0], runs):
        _panel(ax, run, bound)
    fig.suptitle(f"{vehicle_name or 'unnamed vehicle'}: deviation from the steady motion\n"
                 "(Π scaled by m a²/τ, P by m a/τ, Γ by 1; τ = √(a/g))", fontsize=10)
    return fig


def write_simulation_plot(runs: Sequence, path: str | os.PathLike[str], vehicle_name: str | None,
                          bound: float) -> None:
    """Save one panel per run to ``path`` (PNG, PDF or SVG).

    Parameters
    ----------
    runs
        ``SimulationResult`` objects with their trajectories.
    path
        Output file; its extension picks the format (PNG expected).
    vehicle_name
        Shown in the figure title.
    bound
        The amplification bound of the stable verdicts (``simulation.AMPLIFICATION_BOUND``).
    """
    import matplotlib.pyplot as plt

    from vehstab.output.atomic import atomic_path

    fig = simulation_figure(runs, vehicle_name, bound)
    try:
        # Atomic, as every output: a full disk must not destroy an older plot.
        with atomic_path(path, "--plot") as tmp:
            fig.savefig(tmp, format=os.path.splitext(os.fspath(path))[1].lower().lstrip(".") or "png", dpi=110)
    finally:
        plt.close(fig)
