"""Stability maps of a sweep (``vehstab sweep --plot``), drawn with matplotlib's Agg backend.

* 1-D: growth rate against the parameter, on background bands coloured by verdict.
* 2-D: verdict regions (a discrete ``pcolormesh``), like the stability-region figures of
  Leonard (1997).

``layer`` (``MAP_LAYERS``) picks whose verdicts are drawn: ``ideal`` (Leonard's model) or,
for a vehicle with hydrodynamics, ``dissipative`` (the forced system), in its own colours
and legend.

Where one of Leonard's theorems applies, its boundary is overlaid: the zero set of the
closed-form condition lhs - rhs (``BOUNDARIES``), evaluated from ``mass_properties`` on a
fine mesh of the plotted plane (a contour) or, in 1-D, root-found along the axis.  The
regions come from the spectrum and the energy-Casimir test, so the overlay is an
independent check drawn on top of them.  ``plan_plot`` validates ``--plot-slice`` before
any work and never imports matplotlib.
"""

from __future__ import annotations

import os
import textwrap
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from vehstab.analysis_result import ERROR_FIXES, ERROR_LABELS, THEOREM_IDS
from vehstab.errors import ConfigError
from vehstab.output.rows import atomic_path
from vehstab.physics.mass_properties import MassProperties, mass_properties
from vehstab.stability.dissipative import DISSIPATIVE_BY_CODE
from vehstab.stability.verdict import ERROR_CODE, VERDICT_BY_CODE
from vehstab.sweep.grid import SweepGrid, apply_parameters, lookup_parameter

Array = NDArray[np.float64]
PLOT_HINT = "pip install 'vehstab[plot]'"
PLOT_SUFFIXES = (".png", ".svg", ".pdf")
# verdict code -> (label, colour); error first so the codes -1..3 index the colormap
CATEGORIES = {ERROR_CODE: ("error", "#9e9e9e"), 0: ("unstable", "#e4572e"), 1: ("inconclusive", "#a06cd5"),
              2: ("spectrally stable", "#f3b61f"), 3: ("Lyapunov stable", "#4daa57")}
assert set(CATEGORIES) == {ERROR_CODE, *VERDICT_BY_CODE}
DISSIPATIVE_CATEGORIES = {ERROR_CODE: ("error", "#9e9e9e"), 0: ("unstable (forced)", "#c2185b"),
                          1: ("inconclusive (undamped mode)", "#8d99ae"),
                          2: ("asymptotically stable", "#1f78b4")}
assert set(DISSIPATIVE_CATEGORIES) == {ERROR_CODE, *DISSIPATIVE_BY_CODE}


@dataclass(frozen=True)
class MapLayer:
    """Which gridded variables a map draws, in which colours, and whether Leonard's closed
    forms (ideal-fluid theorems) belong on it."""

    name: str
    verdict: str
    growth: str
    categories: dict[int, tuple[str, str]]
    theorems: bool
    growth_label: str


MAP_LAYERS = {
    "ideal": MapLayer("ideal", "verdict", "growth_rate", CATEGORIES, True, "growth rate max Re λ"),
    "dissipative": MapLayer("dissipative", "dissipative_verdict", "dissipative_growth_rate",
                            DISSIPATIVE_CATEGORIES, False, "forced growth rate max Re λ"),
}
UNITS = {"kg/m^3": "kg/m³", "m/s^2": "m/s²", "kg m^2": "kg m²", "m^2": "m²", "kg m^2/s": "kg m²/s"}
MESH = 300
SAMPLES_1D = 2000
LEGEND_WIDTH = {3: 48, 2: 90}     # characters per legend line, by legend columns (8 in wide, 8 pt)


@dataclass(frozen=True)
class PlotPlan:
    """What to draw: free axes (1 or 2, in ``--grid`` order), the index into the gridded
    arrays, and the values of the parameters held fixed (slices and 1-value axes)."""

    free: tuple[str, ...]
    index: tuple[Any, ...]
    fixed: dict[str, float]


def plan_plot(grid: SweepGrid, slice_specs: Sequence[str] = ()) -> PlotPlan:
    """Resolve ``--plot-slice PARAM=VALUE`` (nearest grid value) against the grid.

    Raises
    ------
    ConfigError
        A slice names a parameter that is not swept, or is malformed; or more than two
        (or no) swept parameters remain free.
    """
    swept = {a.name: a for a in grid.axes}
    chosen: dict[str, int] = {}
    for spec in slice_specs:
        name, sep, text = spec.partition("=")
        name = name.strip()
        if not sep or name not in swept:
            raise ConfigError(f"--plot-slice {spec!r}: expected PARAM=VALUE with PARAM one of the swept "
                              f"parameters {', '.join(swept)}")
        if name in chosen:
            raise ConfigError(f"--plot-slice {spec!r}: {name} is already sliced; expected each parameter once")
        try:
            value = float(text)
        except ValueError:
            raise ConfigError(f"--plot-slice {spec!r}: VALUE is not a number (got {text!r})") from None
        if not np.isfinite(value):
            raise ConfigError(f"--plot-slice {spec!r}: VALUE must be finite")
        chosen[name] = int(np.argmin(np.abs(swept[name].values - value)))
    for a in grid.axes:
        if len(a.values) == 1:
            chosen.setdefault(a.name, 0)
    free = tuple(a.name for a in grid.axes if a.name not in chosen)
    if len(free) > 2:
        raise ConfigError(f"--plot draws one or two parameters, but {len(free)} swept parameters are free "
                          f"({', '.join(free)}); fix {len(free) - 2} of them with --plot-slice PARAM=VALUE "
                          "(the nearest grid value is used)")
    if not free:
        raise ConfigError("--plot needs a swept parameter with more than one value left free; "
                          "remove a --plot-slice or sweep more values")
    index = tuple(slice(None) if a.name in free else chosen[a.name] for a in grid.axes)
    fixed = {name: float(swept[name].values[i]) for name, i in chosen.items()}
    return PlotPlan(free, index, fixed)


# --------------------------------------------------------------------------- closed forms

Condition = tuple[str, str, Array]      # label, line style, lhs - rhs (> 0 on the stable side)


def _take(x: Array, k: int) -> Array:
    return x[..., k]


def _theorem1(mp: MassProperties, k: int, speed: Array, spin: Array) -> list[Condition]:
    """(Pi_k/P_k)^2 > 4 I_perp (1/m_k - 1/m_perp), times P_k^2 >= 0 so U = 0 is harmless."""
    j = (k + 1) % 3
    m, inertia = mp.mass_diag, mp.inertia_diag
    pi_k, p_k = _take(inertia, k) * spin, _take(m, k) * speed
    f = pi_k**2 - 4.0 * _take(inertia, j) * (1.0 / _take(m, k) - 1.0 / _take(m, j)) * p_k**2
    return [("Theorem 1: (Πₖ/Pₖ)² = 4 I⊥ (1/mₖ − 1/m⊥)", "-", f)]


def _theorem2(mp: MassProperties, k: int, speed: Array, spin: Array) -> list[Condition]:
    """Pitch: m g l > (1/m_k - 1/m3) P_k^2; drawn where m_k > m_j and m g l > 0 (elsewhere
    those conditions already make the motion unstable)."""
    m = mp.mass_diag
    p_k = _take(m, k) * speed
    f = mp.mgl - (1.0 / _take(m, k) - 1.0 / m[..., 2]) * p_k**2
    f = np.where((_take(m, k) > _take(m, 1 - k)) & (mp.mgl > 0), f, np.nan)
    return [("Theorem 2 pitch: m g l = (1/mₖ − 1/m₃) Pₖ²", "-", f)]


def _theorem3(mp: MassProperties, k: int, speed: Array, spin: Array) -> list[Condition]:
    """Spectral: m g l > (1/m3 - 1/m1) P3^2 - Pi3^2 / (4 I_eff), I_eff = 1/A11; and the
    energy-Casimir condition m g l > (1/m3 - 1/m1) P3^2 (Leonard eq. (46))."""
    m = mp.mass_diag
    munk = (1.0 / m[..., 2] - 1.0 / m[..., 0]) * (m[..., 2] * speed) ** 2
    gyro = (mp.inertia_diag[..., 2] * spin) ** 2 * mp.inv_a[..., 0, 0] / 4.0
    return [("Theorem 3 spectral: m g l = (1/m₃ − 1/m₁) P₃² − Π₃²/(4 I_eff)", "-", mp.mgl - munk + gyro),
            ("Theorem 3 energy–Casimir: m g l = (1/m₃ − 1/m₁) P₃²", "--", mp.mgl - munk)]


BOUNDARIES: dict[str, Callable[[MassProperties, int, Array, Array], list[Condition]]] = {
    "leonard1997-theorem1": _theorem1,
    "leonard1997-theorem2": _theorem2,
    "leonard1997-theorem3": _theorem3,
}


def boundary_conditions(grid: SweepGrid, theorem_id: str, values: dict[str, Array]) -> list[Condition]:
    """The closed-form conditions of ``theorem_id`` at the given parameter values."""
    vehicle, motion = apply_parameters(grid.vehicle, grid.motion, values)
    with np.errstate(all="ignore"):
        return BOUNDARIES[theorem_id](mass_properties(vehicle), int(grid.motion.axis),
                                      np.asarray(motion.speed, float), np.asarray(motion.spin, float))


def dominant_theorem(result: Any, plan: PlotPlan) -> str | None:
    """The theorem that applies on most of the plotted points (None if under half)."""
    codes = np.asarray(result.gridded("theorem")[plan.index]).ravel()
    if result.grid.motion.family != "axial":       # the closed forms below are in U and ω
        return None
    counts = np.bincount(codes[codes >= 0], minlength=len(THEOREM_IDS))
    if counts.sum() == 0 or counts.max() * 2 < codes.size:
        return None
    tid = THEOREM_IDS[int(np.argmax(counts))]
    return tid if tid in BOUNDARIES else None


def critical_values(grid: SweepGrid, theorem_id: str, name: str, lo: float, hi: float,
                    fixed: dict[str, float]) -> list[tuple[str, str, list[float]]]:
    """Roots in [lo, hi] of each closed-form condition along parameter ``name`` (1-D)."""
    from scipy.optimize import brentq

    x = np.linspace(lo, hi, SAMPLES_1D)
    const = {k: np.full(x.shape, v) for k, v in fixed.items()}
    out = []
    for c, (label, style, f) in enumerate(boundary_conditions(grid, theorem_id, {**const, name: x})):
        def at(t: float, c: int = c) -> float:
            point = {k: np.array([v]) for k, v in fixed.items()}
            return float(np.ravel(boundary_conditions(grid, theorem_id, {**point, name: np.array([t])})[c][2])[0])
        f = np.broadcast_to(f, x.shape)
        s = np.nan_to_num(np.sign(f))
        roots = [brentq(at, x[i], x[i + 1], xtol=1e-14 * max(1.0, abs(x[i])))
                 for i in np.flatnonzero(s[:-1] * s[1:] < 0)]
        roots += [x[i] for i in np.flatnonzero(s[1:-1] == 0) + 1
                  if s[i - 1] * s[i + 1] < 0 and np.isfinite(f[i])]
        out.append((label, style, sorted(float(r) for r in roots)))
    return out


# --------------------------------------------------------------------------- drawing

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


def axis_label(name: str, vehicle: Any = None) -> str:
    p = lookup_parameter(name)
    label = p.label if vehicle is None else p.label_for(vehicle)
    return f"{label} ({UNITS.get(p.unit, p.unit)})"


def _edges(values: Array) -> Array:
    """Cell edges around (possibly unevenly spaced, possibly decreasing) grid values."""
    if len(values) == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    mid = (values[1:] + values[:-1]) / 2.0
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


def error_legend(result: Any, plan: PlotPlan) -> str:
    """The legend text of the failed (grey) cells on the plotted slice: what failed, by
    ``analysis_result.ERROR_LABELS``, and the fix where one is known (e.g. non-physical)."""
    codes = np.unique(np.asarray(result.error_code.reshape(result.grid.shape)[plan.index]))
    labels = sorted({ERROR_LABELS[int(c)] for c in codes if c >= 0})
    if not labels:
        return CATEGORIES[ERROR_CODE][0]
    fixes = [ERROR_FIXES[int(c)].split(" (")[0] for c in codes if int(c) in ERROR_FIXES]
    text = "no verdict: " + "; ".join(labels) if len(labels) > 1 else labels[0]
    return text + "".join(f"\n(fix: {f})" for f in fixes)


def _legend_handles(error_label: str, layer: MapLayer) -> list[Any]:
    from matplotlib.patches import Patch

    return [Patch(facecolor=colour, edgecolor="0.3", label=error_label if code == ERROR_CODE else label)
            for code, (label, colour) in sorted(layer.categories.items(), reverse=True)]


def _title(grid: SweepGrid, plan: PlotPlan, theorem: str | None, layer: MapLayer) -> str:
    fixed = ", ".join(f"{name} = {value:.4g} {UNITS.get(lookup_parameter(name).unit, lookup_parameter(name).unit)}"
                      for name, value in plan.fixed.items())
    lines = [grid.vehicle.name or "unnamed vehicle", grid.describe_motion()]
    if theorem:
        lines[0] += f"  ·  {theorem.replace('leonard1997-theorem', 'Leonard (1997) Theorem ')} applies"
    if layer.name == "dissipative":
        lines[0] += "  ·  dissipative verdict (damping, fins, holding thrust)"
    if fixed:
        lines.append(f"slice: {fixed}")
    return "\n".join(lines)


def _map_1d(ax: Any, result: Any, grid: SweepGrid, plan: PlotPlan, theorem: str | None, layer: MapLayer) -> list:
    from matplotlib.lines import Line2D

    name = plan.free[0]
    x = grid.axes[grid.names.index(name)].values
    order = np.argsort(x)
    x = x[order]
    verdict = np.asarray(result.gridded(layer.verdict)[plan.index])[order]
    growth = np.asarray(result.gridded(layer.growth)[plan.index])[order]
    edges = _edges(x)
    start = 0
    for i in range(1, len(x) + 1):
        if i == len(x) or verdict[i] != verdict[start]:
            ax.axvspan(edges[start], edges[i], color=layer.categories[int(verdict[start])][1], alpha=0.45, lw=0)
            start = i
    ax.plot(x, growth, color="black", lw=1.6, marker="o" if len(x) <= 40 else None, ms=3,
            label=layer.growth_label)
    ax.set_xlim(edges[0], edges[-1])
    ax.set_ylim(bottom=min(0.0, float(np.nanmin(growth, initial=0.0))))
    ax.set_xlabel(axis_label(name, grid.vehicle))
    ax.set_ylabel("growth rate, max Re λ (1/s)")
    handles = [*_legend_handles(error_legend(result, plan), layer), *ax.get_legend_handles_labels()[0]]
    if theorem:
        for label, style, roots in critical_values(grid, theorem, name, float(x[0]), float(x[-1]), plan.fixed):
            unit = UNITS.get(lookup_parameter(name).unit, lookup_parameter(name).unit)
            for r in roots:
                ax.axvline(r, color="black", ls=style if style != "-" else (0, (5, 2)), lw=1.2)
            if roots:
                text = ", ".join(f"{r:.4g}" for r in roots)
                handles.append(Line2D([], [], color="black", ls=style if style != "-" else (0, (5, 2)),
                                          label=f"{label}\n(closed form: {name} = {text} {unit})"))
    return handles


def _map_2d(ax: Any, result: Any, grid: SweepGrid, plan: PlotPlan, theorem: str | None, layer: MapLayer) -> list:
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.lines import Line2D

    xname, yname = plan.free
    x = grid.axes[grid.names.index(xname)].values
    y = grid.axes[grid.names.index(yname)].values
    ox, oy = np.argsort(x), np.argsort(y)                               # list axes may be unsorted
    x, y = x[ox], y[oy]
    verdict = np.asarray(result.gridded(layer.verdict)[plan.index])[np.ix_(ox, oy)]     # (nx, ny)
    codes = sorted(layer.categories)
    cmap = ListedColormap([layer.categories[c][1] for c in codes])
    norm = BoundaryNorm(np.arange(codes[0] - 0.5, codes[-1] + 1.0), cmap.N)
    xe, ye = _edges(x), _edges(y)
    ax.pcolormesh(xe, ye, verdict.T, cmap=cmap, norm=norm, shading="flat", rasterized=True)
    ax.set_xlabel(axis_label(xname, grid.vehicle))
    ax.set_ylabel(axis_label(yname, grid.vehicle))
    handles = _legend_handles(error_legend(result, plan), layer)
    if layer.name == "dissipative":
        handles.append(_config_point(ax, grid, xname, yname))
    if layer.name == "ideal":
        from vehstab.output.mechanism_map import draw_mechanisms

        handles += draw_mechanisms(ax, grid, plan, verdict, x, y, xe, ye)
    if theorem:
        # x along columns, y along rows (contour's layout); broadcasting keeps the mass
        # properties at the size of the vehicle parameters that actually vary
        xs = np.linspace(xe.min(), xe.max(), MESH)[None, :]
        ys = np.linspace(ye.min(), ye.max(), MESH)[:, None]
        values = {k: np.array(v) for k, v in plan.fixed.items()}
        values.update({xname: xs, yname: ys})
        gx, gy = np.broadcast_arrays(xs, ys)
        for label, style, f in boundary_conditions(grid, theorem, values):
            f = np.ma.masked_invalid(np.broadcast_to(f, gx.shape))
            if f.count() and f.min() < 0 < f.max():
                ax.contour(gx, gy, f, levels=[0.0], colors="black", linewidths=1.8, linestyles=style)
                handles.append(Line2D([], [], color="black", lw=1.8, ls=style, label=f"{label} (closed form)"))
    return handles


def _config_point(ax: Any, grid: SweepGrid, xname: str, yname: str) -> Any:
    """Mark the config's own values of the two plotted parameters (the design being judged)."""
    x0, y0 = (lookup_parameter(n).value_in(grid.vehicle, grid.motion) for n in (xname, yname))
    (marker,) = ax.plot([x0], [y0], marker="*", ms=14, color="white", mec="black", ls="none",
                        label=f"the config: {x0:.4g} {UNITS.get(lookup_parameter(xname).unit, '')}, "
                              f"{y0:.4g} {UNITS.get(lookup_parameter(yname).unit, lookup_parameter(yname).unit)}")
    return marker


def _theorem_summary(result: Any, plan: PlotPlan, theorem: str) -> Any:
    """A legend line saying what the closed form concludes where it applies (the curve
    alone cannot show "unstable everywhere", e.g. Theorem 2 along the long axis)."""
    from matplotlib.lines import Line2D

    applies = np.asarray(result.gridded("theorem")[plan.index]) == THEOREM_IDS.index(theorem)
    codes = np.unique(np.asarray(result.gridded("theorem_verdict")[plan.index])[applies])
    agree = np.mean((np.asarray(result.gridded("verdict")[plan.index]) ==
                     np.asarray(result.gridded("theorem_verdict")[plan.index]))[applies])
    name = theorem.replace("leonard1997-theorem", "Theorem ")
    if len(codes) == 1:
        text = f"{name} (closed form): {CATEGORIES[int(codes[0])][0]} wherever it applies here"
    else:
        text = f"{name} (closed form) applies on {applies.mean():.0%} of the points"
    return Line2D([], [], ls="none", label=f"{text}; agrees with the numerics on {agree:.1%}")


def plot_map(result: Any, plan: PlotPlan, path: str, layer: str = "ideal") -> None:
    """Draw the stability map of ``result`` (a ``GriddedResult``) to ``path`` atomically,
    with the verdicts of ``layer`` (``MAP_LAYERS``)."""
    _matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    grid = result.grid
    chosen = MAP_LAYERS[layer]
    theorem = dominant_theorem(result, plan) if chosen.theorems else None
    fig = Figure(figsize=(8.0, 6.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw = _map_1d if len(plan.free) == 1 else _map_2d
    handles = draw(ax, result, grid, plan, theorem, chosen)
    if theorem:
        handles.append(_theorem_summary(result, plan, theorem))
    ax.set_title(_title(grid, plan, theorem, chosen), fontsize=10)
    ncol = 3 if len(handles) <= 6 else 2
    for h in handles:             # a legend wider than the figure is clipped at both sides
        h.set_label("\n".join(textwrap.fill(line, LEGEND_WIDTH[ncol]) for line in h.get_label().split("\n")))
    fig.legend(handles=handles, loc="outside lower center", ncol=ncol,
               fontsize=8, frameon=False)
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    with atomic_path(path, "--plot") as tmp:
        fig.savefig(tmp, format=ext, dpi=150)
