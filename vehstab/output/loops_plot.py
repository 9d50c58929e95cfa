"""The figure of ``vehstab loops --plot``: per loop, Bode (|L|, |S|, |T|), arg L and the
Nyquist curve with the unit circle, the critical point and the excluded disk of the disk
margin; every mark at the value ``analyze`` reports (docs/autopilot.md, "Frequency responses").

matplotlib is the optional ``plot`` extra, imported inside ``write_loops_plot`` (and checked
by ``output.maps.check_plot_path`` before the work starts).  The plot draws from the JSON
document of ``output.loops_out``, so the figure shows exactly the numbers the JSON holds.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

NYQUIST_VIEW = (-3.5, 1.5, -2.5, 2.5)        # x0, x1, y0, y1 of the Nyquist panel (L-plane)


def _array(values: list) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], float)


def _bode(ax_mag: Any, ax_phase: Any, loop: dict[str, Any]) -> None:
    w = _array(loop["frequency"])
    m = loop["marks"]
    ax_mag.semilogx(w, _array(loop["L"]["magnitude_db"]), color="tab:blue", lw=1.4, label="|L|")
    ax_mag.semilogx(w, _array(loop["S"]["magnitude_db"]), color="tab:orange", lw=1.0, label="|S| = |1/(1+L)|")
    ax_mag.semilogx(w, _array(loop["T"]["magnitude_db"]), color="tab:green", lw=1.0, label="|T| = |L/(1+L)|")
    ax_mag.axhline(0.0, color="0.5", lw=0.6)
    phase = _array(loop["L"]["phase_deg"])
    ax_phase.semilogx(w, phase, color="tab:blue", lw=1.4, label="arg L")
    def on_curve(frequency: float, value: float) -> float:
        """``value`` + 360 k nearest the unwrapped curve at ``frequency``."""
        here = np.interp(np.log(frequency), np.log(w), phase)
        return value + 360.0 * np.round((here - value) / 360.0)

    for c in m["gain_crossovers"]:
        ax_mag.plot(c["frequency"], 0.0, "o", color="tab:red", ms=5, zorder=5)
        ax_phase.plot(c["frequency"], on_curve(c["frequency"], c["phase_deg"]), "o", color="tab:red", ms=5, zorder=5)
    if m["phase_margin_frequency"] is not None:              # the text for the crossover analyze quotes
        others = len(m["gain_crossovers"]) - 1
        more = f"\n({others} more crossover{'s' if others > 1 else ''} nearby)" if others else ""
        ax_phase.annotate(f"PM {m['phase_margin']:.1f}° at {m['phase_margin_frequency']:.4g} rad/s{more}",
                          (m["phase_margin_frequency"], on_curve(m["phase_margin_frequency"], m["phase_margin"] - 180.0)),
                          textcoords="offset points",
                          xytext=(-170, -34), fontsize=7, color="tab:red")
    for c in m["phase_crossings"]:
        if not c["frequency"]:
            continue                                      # a crossing at w = 0 is off a log axis
        level = on_curve(c["frequency"], -180.0)
        ax_phase.axhline(level, color="0.6", lw=0.6, ls=":")
        ax_phase.plot(c["frequency"], level, "s", color="tab:purple", ms=5, zorder=5)
        ax_mag.plot(c["frequency"], c["magnitude_db"], "s", color="tab:purple", ms=5, zorder=5)
        ax_mag.annotate(f"GM {c['gain_margin_db']:+.1f} dB ({c['side']})", (c["frequency"], c["magnitude_db"]),
                        textcoords="offset points", xytext=(6, 4), fontsize=7, color="tab:purple")
    ax_mag.set_ylabel("magnitude (dB)")
    ax_mag.legend(fontsize=7, loc="lower left")
    ax_phase.set_ylabel("arg L (deg)")
    ax_phase.set_xlabel("frequency ω (rad/s)")
    for ax in (ax_mag, ax_phase):
        ax.grid(True, which="both", lw=0.3, alpha=0.6)
        ax.set_xlim(w[0], w[-1])


def _nyquist(ax: Any, loop: dict[str, Any]) -> None:
    from matplotlib.patches import Circle, Rectangle

    x0, x1, y0, y1 = NYQUIST_VIEW
    re, im = _array(loop["L"]["real"]), _array(loop["L"]["imag"])
    d = loop["marks"]["disk_margin"]
    if d["alpha"] is not None and d["radius"] is not None:
        inside = d["excluded"] == "inside"
        if inside:
            ax.add_patch(Circle((d["centre"], 0.0), d["radius"], color="tab:red", alpha=0.15, lw=0, zorder=0))
        else:                                          # alpha > 2: everything outside the circle
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="tab:red", alpha=0.15, lw=0, zorder=0))
            ax.add_patch(Circle((d["centre"], 0.0), d["radius"], color="white", lw=0, zorder=0))
        ax.add_patch(Circle((d["centre"], 0.0), d["radius"], fill=False, color="tab:red", lw=0.8, ls="--",
                            label=f"excluded disk, α = {d['alpha']:.3g} (×{d['gain'][0]:.3g}, ±{d['phase']:.3g}°)"))
    theta = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.cos(theta), np.sin(theta), color="0.5", lw=0.7, label="|L| = 1")
    ax.plot(re, -im, color="tab:blue", lw=0.8, ls=":", alpha=0.7, label="ω < 0")
    ax.plot(re, im, color="tab:blue", lw=1.4, label="L(jω), ω > 0")
    ax.plot(-1.0, 0.0, "+", color="k", ms=10, mew=2, label="−1")
    for c in loop["marks"]["gain_crossovers"]:
        angle = np.radians(c["phase_deg"])
        ax.plot(np.cos(angle), np.sin(angle), "o", color="tab:red", ms=5, zorder=5)
    for c in loop["marks"]["phase_crossings"]:
        x = -1.0 / c["gain_factor"]
        if x0 <= x <= x1:
            ax.plot(x, 0.0, "s", color="tab:purple", ms=5, zorder=5)
        else:
            ax.annotate(f"phase crossing at L = {x:.3g}", (x0 if x < x0 else x1, 0.0), textcoords="offset points",
                        xytext=(4 if x < x0 else -110, -14), fontsize=7, color="tab:purple")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.axhline(0.0, color="0.7", lw=0.5)
    ax.axvline(0.0, color="0.7", lw=0.5)
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.legend(fontsize=7, loc="upper right")


def loops_figure(document: dict[str, Any], vehicle_name: str | None = None) -> Any:
    """The figure: one row per loop, Bode magnitude and phase stacked on the left, Nyquist on
    the right."""
    from matplotlib.figure import Figure

    loops = document["loops"]
    fig = Figure(figsize=(12.0, 5.2 * len(loops)), layout="constrained")
    grid = fig.add_gridspec(2 * len(loops), 2, width_ratios=[1.5, 1.0])
    for k, loop in enumerate(loops):
        ax_mag = fig.add_subplot(grid[2 * k, 0])
        ax_phase = fig.add_subplot(grid[2 * k + 1, 0], sharex=ax_mag)
        ax_nyq = fig.add_subplot(grid[2 * k:2 * k + 2, 1])
        _bode(ax_mag, ax_phase, loop)
        _nyquist(ax_nyq, loop)
        m = loop["marks"]
        dm = "" if m["delay_margin"] is None else f", delay margin {m['delay_margin']:.3g} s"
        ax_mag.set_title(f"{loop['loop']} loop broken at its command{dm}", fontsize=10, loc="left")
    title = f"{vehicle_name + ': ' if vehicle_name else ''}{document['equilibrium']}"
    fig.suptitle(title, fontsize=11)
    return fig


def write_loops_plot(document: dict[str, Any], path: str, vehicle_name: str | None = None) -> None:
    """Write the figure to ``path`` (its extension picks PNG, SVG or PDF), atomically."""
    from vehstab.output.atomic import atomic_path

    fig = loops_figure(document, vehicle_name)
    with atomic_path(path, "--plot") as tmp:
        fig.savefig(tmp, format=os.path.splitext(os.fspath(path))[1].lower().lstrip(".") or "png", dpi=110)
