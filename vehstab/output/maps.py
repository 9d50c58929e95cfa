"""Stability maps of a sweep (``vehstab sweep --plot``), drawn with matplotlib's Agg backend.

* 1-D: growth rate against the parameter, on background bands coloured by verdict.
* 2-D: verdict regions (a discrete ``pcolormesh``), like the stability-region figures of
  Leonard (1997).

``layer`` (a ``stability.protocol.Layer``) picks whose verdicts are drawn, in its own
colours and legend (``PALETTES``; a layer without an entry gets ``DEFAULT_PALETTE``).
Everything drawn over the verdicts comes from ``sweep.overlays.map_overlay``: the closed
form of the theorem that applies (a contour of its conditions' lhs - rhs, or their roots in
1-D), an independent check drawn on top of the numerics, and the mechanism of each
boundary.  Nothing here computes physics.
"""

from __future__ import annotations

import os
import textwrap
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ConfigError
from vehstab.output.atomic import atomic_path
from vehstab.stability.ideal.theorems import THEOREM_IDS
from vehstab.stability.protocol import Layer
from vehstab.stability.results import ERROR_FIXES, ERROR_LABELS
from vehstab.stability.verdicts import ERROR_CODE, Verdict
from vehstab.sweep.grid import SweepGrid, lookup_parameter
from vehstab.sweep.overlays import MapOverlay, PlotPlan, cell_edges

Array = NDArray[np.float64]
PLOT_HINT = "pip install 'vehstab[plot]'"
PLOT_SUFFIXES = (".png", ".svg", ".pdf")
ERROR_CATEGORY = ("error", "#9e9e9e")
# verdict -> (label, colour), per layer.
DEFAULT_PALETTE = {Verdict.UNSTABLE: ("unstable", "#e4572e"), Verdict.INCONCLUSIVE: ("inconclusive", "#a06cd5"),
                   Verdict.SPECTRALLY_STABLE: ("spectrally stable", "#f3b61f"),
                   Verdict.LYAPUNOV_STABLE: ("Lyapunov stable", "#4daa57"),
                   Verdict.ASYMPTOTICALLY_STABLE: ("asymptotically stable", "#1f78b4")}
PALETTES = {"ideal": DEFAULT_PALETTE,
            "dissipative": {Verdict.UNSTABLE: ("unstable (forced)", "#c2185b"),
                            Verdict.INCONCLUSIVE: ("inconclusive (undamped mode)", "#8d99ae"),
                            Verdict.ASYMPTOTICALLY_STABLE: ("asymptotically stable", "#1f78b4")}}
GROWTH_LABELS = {"dissipative": "forced growth rate max Re λ"}
UNITS = {"kg/m^3": "kg/m³", "m/s^2": "m/s²", "kg m^2": "kg m²", "m^2": "m²", "kg m^2/s": "kg m²/s"}
LEGEND_WIDTH = {3: 48, 2: 64}     # characters per legend line, by legend columns (8 in wide, 8 pt)


def categories(layer: Layer) -> dict[int, tuple[str, str]]:
    """Code -> (label, colour) of every verdict of ``layer``, and of a failed point."""
    palette = PALETTES.get(layer.name, DEFAULT_PALETTE)
    return {ERROR_CODE: ERROR_CATEGORY, **{code: palette.get(v, DEFAULT_PALETTE[v])
                                           for code, v in layer.table.by_code.items()}}


def _style(condition: Any) -> Any:
    """A condition that only suffices for stability is dashed; the others are solid."""
    return "--" if condition.role == "sufficient" else "-"


def _label(theorem: str, condition: Any) -> str:
    """e.g. 'Theorem 2: m g l = (1/m_k - 1/m3) P_k^2 (pitch)', the condition at equality."""
    return f"{theorem.replace('leonard1997-theorem', 'Theorem ')}: {condition.expr.replace(' > ', ' = ', 1)}"


def _matplotlib() -> Any:
    """``matplotlib.lines`` after checking matplotlib is installed.  Figures are built with
    the object API on an Agg canvas, so no global pyplot state or GUI backend is touched."""
    try:
        import matplotlib.lines
    except ImportError:
        raise ConfigError(f"--plot needs matplotlib, which is not installed; {PLOT_HINT}") from None
    return matplotlib.lines


def check_plot_path(path: str) -> None:
    """Refuse an output name matplotlib would not write (before the sweep runs)."""
    if os.path.splitext(path)[1].lower() not in PLOT_SUFFIXES:
        raise ConfigError(f"--plot {path!r}: expected a file name ending in {', '.join(PLOT_SUFFIXES)}")
    _matplotlib()


def _unit(grid: SweepGrid, name: str) -> str:
    """The display unit of a swept parameter, as the grid's vehicle decides it (a gain's)."""
    unit = lookup_parameter(name).bind(grid.vehicle).unit
    return UNITS.get(unit, unit)


def axis_label(name: str, vehicle: Any = None) -> str:
    p = lookup_parameter(name) if vehicle is None else lookup_parameter(name).bind(vehicle)
    label = p.label if vehicle is None else p.label_for(vehicle)
    return f"{label} ({UNITS.get(p.unit, p.unit)})"


def error_legend(result: Any, plan: PlotPlan) -> str:
    """The legend text of the failed (grey) cells on the plotted slice: what failed, by
    ``stability.results.ERROR_LABELS``, and the fix where one is known (e.g. non-physical)."""
    codes = np.unique(np.asarray(result.error_code.reshape(result.grid.shape)[plan.index]))
    labels = sorted({ERROR_LABELS[int(c)] for c in codes if c >= 0})
    if not labels:
        return ERROR_CATEGORY[0]
    fixes = [ERROR_FIXES[int(c)].split(" (")[0] for c in codes if int(c) in ERROR_FIXES]
    text = "no verdict: " + "; ".join(labels) if len(labels) > 1 else labels[0]
    return text + "".join(f"\n(fix: {f})" for f in fixes)


def _legend_handles(error_label: str, layer: Layer, verdicts: Any) -> list[Any]:
    """A patch for each verdict code that occurs in ``verdicts`` (the plotted slice), the
    failed points' among them: a legend lists what the map shows, not every verdict the
    layer has."""
    from matplotlib.patches import Patch

    present = set(np.unique(np.asarray(verdicts)).tolist())
    return [Patch(facecolor=colour, edgecolor="0.3", label=error_label if code == ERROR_CODE else label)
            for code, (label, colour) in sorted(categories(layer).items(), reverse=True) if code in present]


TITLE_WIDTH = 95        # characters of a 10-point title line across the default figure


def _title(grid: SweepGrid, plan: PlotPlan, theorem: str | None, layer: Layer) -> str:
    fixed = ", ".join(f"{name} = {value:.4g} {_unit(grid, name)}" for name, value in plan.fixed.items())
    head = [grid.vehicle.name or "unnamed vehicle"]
    if theorem:
        head.append(f"{theorem.replace('leonard1997-theorem', 'Leonard (1997) Theorem ')} applies")
    if not layer.hamiltonian:
        head.append(layer.title)
    joined = "  ·  ".join(head)
    lines = [joined] if len(joined) <= TITLE_WIDTH else head       # one line while it fits the figure
    lines.append(grid.describe_motion())
    if fixed:
        lines.append(f"slice: {fixed}")
    return "\n".join(lines)


def _map_1d(ax: Any, result: Any, grid: SweepGrid, plan: PlotPlan, overlay: MapOverlay, layer: Layer) -> list:
    from matplotlib.lines import Line2D

    name = plan.free[0]
    x = grid.axes[grid.names.index(name)].values
    order = np.argsort(x)
    x = x[order]
    verdict = np.asarray(result.gridded(layer.verdict_column)[plan.index])[order]
    growth = np.asarray(result.gridded(layer.growth_column)[plan.index])[order]
    colours = categories(layer)
    edges = cell_edges(x)
    start = 0
    for i in range(1, len(x) + 1):
        if i == len(x) or verdict[i] != verdict[start]:
            ax.axvspan(edges[start], edges[i], color=colours[int(verdict[start])][1], alpha=0.45, lw=0)
            start = i
    ax.plot(x, growth, color="black", lw=1.6, marker="o" if len(x) <= 40 else None, ms=3,
            label=GROWTH_LABELS.get(layer.name, "growth rate max Re λ"))
    ax.set_xlim(edges[0], edges[-1])
    ax.set_ylim(bottom=min(0.0, float(np.nanmin(growth, initial=0.0))))
    ax.set_xlabel(axis_label(name, grid.vehicle))
    ax.set_ylabel("growth rate, max Re λ (1/s)")
    handles = [*_legend_handles(error_legend(result, plan), layer, verdict), *ax.get_legend_handles_labels()[0]]
    unit = _unit(grid, name)
    for condition, roots in overlay.roots:
        style = _style(condition) if _style(condition) != "-" else (0, (5, 2))
        for r in roots:
            ax.axvline(r, color="black", ls=style, lw=1.2)
        if roots:
            text = ", ".join(f"{r:.4g}" for r in roots)
            handles.append(Line2D([], [], color="black", ls=style,
                                  label=f"{_label(overlay.theorem, condition)}\n(closed form: {name} = {text} {unit})"))
    return handles


def _map_2d(ax: Any, result: Any, grid: SweepGrid, plan: PlotPlan, overlay: MapOverlay, layer: Layer) -> list:
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.lines import Line2D

    xname, yname = plan.free
    x = grid.axes[grid.names.index(xname)].values
    y = grid.axes[grid.names.index(yname)].values
    ox, oy = np.argsort(x), np.argsort(y)                               # list axes may be unsorted
    x, y = x[ox], y[oy]
    verdict = np.asarray(result.gridded(layer.verdict_column)[plan.index])[np.ix_(ox, oy)]     # (nx, ny)
    colours = categories(layer)
    codes = sorted(colours)
    # The codes need not be consecutive (one code table for every layer): draw their ranks.
    rank = np.searchsorted(codes, verdict)
    cmap = ListedColormap([colours[c][1] for c in codes])
    norm = BoundaryNorm(np.arange(-0.5, len(codes)), cmap.N)
    xe, ye = cell_edges(x), cell_edges(y)
    ax.pcolormesh(xe, ye, rank.T, cmap=cmap, norm=norm, shading="flat", rasterized=True)
    ax.set_xlabel(axis_label(xname, grid.vehicle))
    ax.set_ylabel(axis_label(yname, grid.vehicle))
    handles = _legend_handles(error_legend(result, plan), layer, verdict)
    if not layer.hamiltonian:
        handles.append(_config_point(ax, grid, xname, yname))
    if overlay.flags is not None:
        from vehstab.output.mechanism_map import draw_mechanisms

        handles += draw_mechanisms(ax, overlay.flags, layer, verdict, x, y, xe, ye)
    for curve in overlay.curves:
        f = np.ma.masked_invalid(curve.values)
        if f.count() and f.min() < 0 < f.max():
            gx, gy = np.broadcast_arrays(curve.x, curve.y)
            ax.contour(gx, gy, f, levels=[0.0], colors="black", linewidths=1.8, linestyles=_style(curve.condition))
            handles.append(Line2D([], [], color="black", lw=1.8, ls=_style(curve.condition),
                                  label=f"{_label(curve.theorem, curve.condition)} (closed form)"))
    return handles


def _config_point(ax: Any, grid: SweepGrid, xname: str, yname: str) -> Any:
    """Mark the config's own values of the two plotted parameters (the design being judged)."""
    from matplotlib.lines import Line2D

    x0, y0 = (lookup_parameter(n).value_in(grid.vehicle, grid.motion) for n in (xname, yname))
    label = f"the config: {x0:.4g} {_unit(grid, xname)}, {y0:.4g} {_unit(grid, yname)}"
    (xs, ys) = (grid.axes[grid.names.index(n)].values for n in (xname, yname))
    if not (xs.min() <= x0 <= xs.max() and ys.min() <= y0 <= ys.max()):
        # Outside the grid: named, not drawn, so that the map keeps the grid's extent.
        return Line2D([], [], marker="*", ms=14, color="white", mec="black", ls="none",
                      label=f"{label} (outside the map)")
    (marker,) = ax.plot([x0], [y0], marker="*", ms=14, color="white", mec="black", ls="none", label=label)
    return marker


def _theorem_summary(result: Any, plan: PlotPlan, theorem: str, layer: Layer) -> Any:
    """A legend line saying what the closed form concludes where it applies (the curve
    alone cannot show "unstable everywhere", e.g. Theorem 2 along the long axis)."""
    from matplotlib.lines import Line2D

    applies = np.asarray(result.gridded("theorem")[plan.index]) == THEOREM_IDS.index(theorem)
    codes = np.unique(np.asarray(result.gridded("theorem_verdict")[plan.index])[applies])
    agree = np.mean((np.asarray(result.gridded("verdict")[plan.index]) ==
                     np.asarray(result.gridded("theorem_verdict")[plan.index]))[applies])
    name = theorem.replace("leonard1997-theorem", "Theorem ")
    if len(codes) == 1:
        text = f"{name} (closed form): {categories(layer)[int(codes[0])][0]} wherever it applies here"
    else:
        text = f"{name} (closed form) applies on {applies.mean():.0%} of the points"
    return Line2D([], [], ls="none", label=f"{text}; agrees with the numerics on {agree:.1%}")


def plot_map(result: Any, plan: PlotPlan, overlay: MapOverlay, path: str, layer: Layer) -> Any:
    """Draw the stability map of ``result`` (a ``GriddedResult``) with the verdicts of
    ``layer`` and ``overlay`` (``sweep.overlays.map_overlay``) to ``path`` atomically;
    returns the Figure."""
    _matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    grid = result.grid
    fig = Figure(figsize=(8.0, 6.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw = _map_1d if len(plan.free) == 1 else _map_2d
    handles = draw(ax, result, grid, plan, overlay, layer)
    if overlay.theorem:
        handles.append(_theorem_summary(result, plan, overlay.theorem, layer))
    ax.set_title(_title(grid, plan, overlay.theorem, layer), fontsize=10)
    ncol = 3 if len(handles) <= 6 else 2
    for h in handles:             # a legend wider than the figure is clipped at both sides
        h.set_label("\n".join(textwrap.fill(line, LEGEND_WIDTH[ncol]) for line in h.get_label().split("\n")))
    fig.legend(handles=handles, loc="outside lower center", ncol=ncol,
               fontsize=8, frameon=False)
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    with atomic_path(path, "--plot") as tmp:
        fig.savefig(tmp, format=ext, dpi=150)
    return fig
