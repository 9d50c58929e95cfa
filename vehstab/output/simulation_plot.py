"""PNG plot for ``vehstab simulate --plot``: scaled deviation against time, one panel per run;
a closed-loop run adds its actuator commands and each stepped signal's response below.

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


def _stepped(run) -> bool:
    return run.closed_loop is not None and bool(run.closed_loop.responses)


def _panel(ax, run, bound: float) -> None:
    """One run: deviation, the spectral prediction or the stable reference levels (a step
    run: its deviation from where the linear loop settles, and the initial level)."""
    traj = run.trajectory
    t, dev = traj.time, traj.deviation
    d0 = run.initial_deviation
    colour = VERDICT_COLOUR.get(run.verdict, "tab:blue")
    ax.semilogy(t, dev, color=colour, lw=0.8, label="simulation")
    if _stepped(run):
        ax.axhline(d0, color="k", ls="--", lw=1.0, label=f"initial deviation from the stepped set-point d₀ = {d0:.3g}")
    elif run.verdict in RATE_VERDICTS:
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
    hi = max(float(dev.max()), d0 * (bound if run.verdict not in RATE_VERDICTS and not _stepped(run) else 1.0))
    ax.set_ylim(lo / 3.0, hi * 3.0)
    ax.set_xlim(0.0, float(t[-1]))
    ax.set_xlabel("time t (s)")
    if run.closed_loop is None:
        ax.set_ylabel(r"scaled deviation $|\mu - \mu_e|_d$ (dimensionless)")
    else:
        ax.set_ylabel("scaled deviation $|x - x_e|_d$\n(x = (μ, extra states))", fontsize=9)
    mark = "consistent" if run.consistent else "INCONSISTENT"
    where = "on" if run.on_level_set else "off"
    start = (f"perturbation {run.perturbation:g} {where} the Casimir level set, seed {run.seed}"
             if not _stepped(run) or run.perturbation else "on the motion, set-point stepped at t = 0")
    layer = "" if run.closed_loop is None else "closed loop "
    ax.set_title(f"{run.name} ({run.model}): {layer}{run.verdict}, simulation {mark}\n"
                 f"{start}, max amplification {run.max_amplification:.3g}", fontsize=9)
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right" if run.verdict == "unstable" else "upper right", framealpha=0.9)


SPIKE_RATIO = 3.0           # a start spike this many times the motion after it is drawn off scale
START_FRACTION = 0.01       # a peak within this share of the run (from its start) is a start spike


def motion_reach(time: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """The scale that shows a command's motion: (reach, end of the initial transient).

    ``values`` (n, k) are commands against ``time`` (n,).  A set-point step makes the law
    demand -K (step) at once, a spike at t = 0 that over a long run flattens everything after
    it.  The initial transient runs from that start peak to the first minimum of the envelope
    max_j |values| (the command turns back).  When the peak is at the start (within
    START_FRACTION of the run) and is more than SPIKE_RATIO times the largest |value| after
    the transient, the reach is that largest value, and the plot marks the spike off scale;
    otherwise the reach is the peak and the transient ends at the start.
    """
    envelope = np.max(np.abs(np.asarray(values, dtype=float)).reshape(len(time), -1), axis=1)
    peak = float(envelope.max()) if envelope.size else 0.0
    i = int(np.argmax(envelope)) if envelope.size else 0
    span = float(time[-1] - time[0]) if len(time) > 1 else 0.0
    if peak == 0.0 or time[i] - time[0] > START_FRACTION * span:
        return peak, float(time[0]) if len(time) else 0.0
    rising = np.flatnonzero(np.diff(envelope[i:]) > 0)
    if not rising.size:
        return peak, float(time[0])
    k = i + int(rising[0])
    reach = float(envelope[k:].max())
    if SPIKE_RATIO * reach >= peak or reach == 0.0:
        return peak, float(time[0])
    return reach, float(time[k])


def _mark_off_scale(ax, t: np.ndarray, shown: np.ndarray, top: float, colour: str) -> str:
    """A triangle at the panel's edge where a command's spike leaves the scale; the legend's
    words for it."""
    j = int(np.argmax(np.abs(shown)))
    edge = top if shown[j] > 0 else -top
    ax.plot([t[j]], [0.97 * edge], marker="^" if edge > 0 else "v", color=colour, ms=7, clip_on=False,
            ls="none")
    return f" at t = {t[j]:.3g} s, off scale ▲"


def _commands_panel(ax, run) -> None:
    """The actuators' commands against time: fins in degrees (left axis), torques in N m (a
    right axis when both kinds act); the law's demand dashed where it passes the limit,
    the limits dotted."""
    loop = run.closed_loop
    t = run.trajectory.time
    fins = [j for j, a in enumerate(loop.actuators) if a[1] == "fin"]
    torques = [j for j, a in enumerate(loop.actuators) if a[1] == "torque"]
    axes = {"fin": ax, "torque": ax.twinx() if fins and torques else ax}
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    rows = {r["actuator"]: r for r in loop.summary["commands"]}
    handles, limits = [], {}
    reach = {}                # kind -> (reach, transient end): motion_reach of its demands, in the axis's unit
    for kind in {a[1] for a in loop.actuators}:
        cols = [j for j, a in enumerate(loop.actuators) if a[1] == kind]
        reach[kind] = motion_reach(t, loop.demand[:, cols] * (180.0 / np.pi if kind == "fin" else 1.0))
    for j, (name, kind, limit) in enumerate(loop.actuators):
        scale = 180.0 / np.pi if kind == "fin" else 1.0
        target = axes[kind]
        colour = colours[j % len(colours)]
        fraction = rows[name]["saturated_fraction"]
        saturated = f", saturated {100 * fraction:.3g}% of the run" if fraction > 0 else ""
        peak = f"{rows[name]['peak_command']:.3g}{'°' if kind == 'fin' else ' N m'}"
        off = ""
        top = 1.15 * reach[kind][0]
        if reach[kind][1] > t[0] and np.max(np.abs(loop.commands[:, j] * scale)) > top:
            off = _mark_off_scale(target, t, loop.commands[:, j] * scale, top, colour)
        handles += target.plot(t, loop.commands[:, j] * scale, color=colour, lw=1.0,
                               label=f"{name} command (peak {peak}{off}{saturated})")
        if limit is not None:
            over = np.abs(loop.demand[:, j]) > limit
            if np.any(over):
                shown = np.where(over, loop.demand[:, j] * scale, np.nan)
                handles += target.plot(t, shown, color=colour, ls="--", lw=0.8,
                                       label=f"{name}: the law's demand beyond the limit "
                                             f"(peak {rows[name]['peak_demand']:.3g}{'°' if kind == 'fin' else ' N m'})")
            limits.setdefault((kind, round(limit * scale, 9)), []).append(name)
    # Each axis spans what its commands reach after the initial transient (motion_reach of
    # the law's demand, which the command equals unless it is clipped, and which is drawn
    # where it is; a start spike beyond it is marked off scale); a limit far beyond that is
    # named in the legend rather than drawn, so that it does not flatten the commands.
    for kind in sorted({a[1] for a in loop.actuators}):
        unit = "°" if kind == "fin" else " N m"
        top = reach[kind][0] or 1.0                                         # 1 deg or N m when idle
        for (k, value), names in limits.items():
            if k != kind:
                continue
            if value <= 1.5 * (reach[kind][0] or 1.0):
                for sign in (1.0, -1.0):
                    line = axes[kind].axhline(sign * value, color="0.4", ls=":", lw=0.9)
                line.set_label(f"limit ±{value:.3g}{unit} ({', '.join(names)})")
                handles.append(line)
                top = max(top, value)
            else:
                handles += axes[kind].plot([], [], color="none", label=f"limit ±{value:.3g}{unit} "
                                                                       f"({', '.join(names)}): not reached")
        top *= 1.15
        axes[kind].set_ylim(-top, top)
    ax.set_ylabel("fin deflection (deg)" if fins else "torque command (N m)")
    if fins and torques:
        axes["torque"].set_ylabel("torque command (N m)")
    ax.set_xlim(0.0, float(t[-1]))
    ax.set_xlabel("time t (s)")
    clipped = [f"{reach[k][1]:.3g} s" for k in sorted(reach) if reach[k][1] > t[0]]
    scale_note = (f"\nscale: the motion after the initial transient (to t = {', '.join(clipped)}); the start spike "
                  "is off scale, marked ▲" if clipped else "")
    ax.set_title("actuator commands (clipped at their limits in the simulation; the linear verdict does not clip)"
                 + scale_note, fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(handles=handles, fontsize=8, loc="upper right", framealpha=0.9)


def _step_panel(ax, run, name: str) -> None:
    """A stepped signal's response against time: the new set-point, the 2 % band around
    the value it settles on, and the settling time."""
    loop = run.closed_loop
    t = run.trajectory.time
    summary = next(s for s in loop.summary["steps"] if s["signal"] == name)
    angle = summary["unit"] == "deg"
    scale = 180.0 / np.pi if angle else 1.0
    unit = summary["unit"]
    y = loop.responses[name] * scale
    target = loop.targets[name] * scale
    settle_on = target if summary["integral_action"] else float(y[-1])
    band = 0.02 * abs(summary["step"])
    ax.axhspan(settle_on - band, settle_on + band, color="0.88", zorder=0,
               label=f"±2% of the step around {'the set-point' if summary['integral_action'] else 'its final value'}")
    ax.plot(t, y, color="tab:blue", lw=1.2, label=f"{name} (simulation)")
    ax.axhline(target, color="k", ls="--", lw=1.0, label=f"new set-point {target:.4g} {unit}")
    if summary["settling_time"] is not None:
        ax.axvline(summary["settling_time"], color="tab:green", ls=":", lw=1.0,
                   label=f"2% settling {summary['settling_time']:.4g} s")
    ax.set_xlim(0.0, float(t[-1]))
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(f"{name} ({unit})")
    overshoot = summary["overshoot_percent"]
    ax.set_title(f"step of {name} by {summary['step']:.4g} {unit}: overshoot "
                 f"{'—' if overshoot is None else format(overshoot, '.3g')}%, final error "
                 f"{summary['final_error']:.3g} {unit}", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower right", framealpha=0.9)


def _panels(run) -> list[tuple[str, float]]:
    """The panels of one run and their heights (in): the deviation; with a controller that
    has actuators, its commands; one per stepped signal."""
    out = [("deviation", 3.6)]
    loop = run.closed_loop
    if loop is not None and loop.actuators:
        out.append(("commands", 2.6))
    if loop is not None:
        out += [(f"step:{name}", 2.6) for name in loop.responses]
    return out


def simulation_figure(runs: Sequence, vehicle_name: str | None, bound: float):
    """The matplotlib Figure of ``write_simulation_plot`` (one panel per run), not saved."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # Constrained layout reserves room for the suptitle; tight_layout does not, and with
    # another font the figure title can run into the first panel's two-line title.
    panels = [(run, kind, height) for run in runs for kind, height in _panels(run)]
    if len(panels) == len(runs):           # no closed loop: one panel per run, as ever
        fig, axes = plt.subplots(len(runs), 1, figsize=(8.0, 3.6 * len(runs) + 0.6), squeeze=False,
                                 layout="constrained")
        for ax, run in zip(axes[:, 0], runs):
            _panel(ax, run, bound)
    else:
        heights = [h for _, _, h in panels]
        fig, axes = plt.subplots(len(panels), 1, figsize=(8.0, sum(heights) + 0.6), squeeze=False,
                                 layout="constrained", gridspec_kw={"height_ratios": heights})
        for ax, (run, kind, _) in zip(axes[:, 0], panels):
            if kind == "deviation":
                _panel(ax, run, bound)
            elif kind == "commands":
                _commands_panel(ax, run)
            else:
                _step_panel(ax, run, kind.split(":", 1)[1])
    scales = "Π scaled by m a²/τ, P by m a/τ, Γ by 1; τ = √(a/g)"
    if any(run.closed_loop is not None and run.closed_loop.summary["extra_states"] for run in runs):
        scales += ";\nψ by 1 rad, z by a, an integrator by its signal's scale × τ"
    fig.suptitle(f"{vehicle_name or 'unnamed vehicle'}: deviation from the steady motion\n({scales})", fontsize=10)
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
