"""What a stability map shows, decided and computed here for ``output.maps``, which draws.

* ``plan_plot``: which swept parameters are plotted (``--plot-slice``), checked before
  any work (it never imports matplotlib);
* ``dominant_theorem``: the Leonard theorem that applies on most of the plotted points;
* ``theorem_curves`` (2-D): each of its conditions' lhs - rhs on a fine mesh of the plotted
  plane (``pipeline.analysis.closed_form_values``: the theorems' registry itself, so the
  overlay is the same closed form the results are checked against), whose zero set the
  map draws as a contour; computed in blocks of rows, so memory stays bounded;
* ``theorem_roots`` (1-D): the roots of each condition along the axis
  (``pipeline.boundary.condition_roots``);
* ``mechanism_flags`` (2-D, ideal layer): per cell, whether negative-energy modes exist
  and whether the fastest growth is complex (``stability.modes.signatures.krein_flags``),
  classified in blocks of ``pipeline.blocks.CLASSIFY_BLOCK`` points so memory stays bounded.

``map_overlay`` gathers them for one map; ``output.maps`` only draws what it returns.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any
import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ConfigError
from vehstab.pipeline.analysis import classify, closed_form_values
from vehstab.pipeline.boundary import condition_roots
from vehstab.stability.closed_form import Condition
from vehstab.stability.ideal.theorems import THEOREM_IDS
from vehstab.stability.modes.signatures import krein_flags
from vehstab.stability.protocol import Layer
from vehstab.pipeline.blocks import CLASSIFY_BLOCK, Blocks
from vehstab.sweep.grid import SweepGrid, apply_parameters

Array = NDArray[np.float64]
MESH = 300                   # mesh points per axis of a 2-D closed-form overlay
SAMPLES_1D = 2000            # samples along a 1-D axis before the roots are bisected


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


@dataclass(frozen=True)
class Curve:
    """A closed-form condition of ``theorem`` on the plotted plane: lhs - rhs (> 0 where it
    holds; NaN where the theorem does not apply) on the mesh ``x`` (1, MESH), ``y`` (MESH, 1)."""

    theorem: str
    condition: Condition
    x: Array
    y: Array
    values: Array


def cell_edges(values: Array) -> Array:
    """Cell edges around (possibly unevenly spaced, possibly decreasing) grid values."""
    if len(values) == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    mid = (values[1:] + values[:-1]) / 2.0
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


def dominant_theorem(theorem: NDArray[np.integer], family: str) -> str | None:
    """The theorem that applies on most of the plotted points (``theorem``: the gridded
    theorem indices of the plotted slice), None if under half, or for a family whose maps
    are not over the theorems' parameters."""
    codes = np.asarray(theorem).ravel()
    if family != "axial":
        return None
    counts = np.bincount(codes[codes >= 0], minlength=len(THEOREM_IDS))
    if counts.sum() == 0 or counts.max() * 2 < codes.size:
        return None
    return THEOREM_IDS[int(np.argmax(counts))]


def theorem_curves(grid: SweepGrid, theorem: str, fixed: dict[str, float], xname: str, yname: str,
                   x_range: tuple[float, float], y_range: tuple[float, float]) -> list[Curve]:
    """Each condition of ``theorem`` on a MESH x MESH mesh of the plotted plane, evaluated
    a block of rows (about ``pipeline.blocks.CLASSIFY_BLOCK`` points) at a time: the whole mesh at
    once built the mass properties and states of 90,000 vehicles, ~140 MB."""
    xs = np.linspace(*x_range, MESH)[None, :]
    ys = np.linspace(*y_range, MESH)[:, None]
    rows = max(1, CLASSIFY_BLOCK // MESH)
    conditions: list[Condition] = []
    out: list[Array] = []
    for start in range(0, MESH, rows):
        band = ys[start:start + rows]
        values = {k: np.array(v) for k, v in fixed.items()}
        values.update({xname: xs, yname: band})
        vehicle, motion = apply_parameters(grid.vehicle, grid.motion, values)
        for k, (condition, margin) in enumerate(closed_form_values(vehicle, motion, theorem)):
            if start == 0:
                conditions.append(condition)
                out.append(np.full((MESH, MESH), np.nan))
            out[k][start:start + band.shape[0]] = np.broadcast_to(margin, (band.shape[0], MESH))
    return [Curve(theorem, condition, xs, ys, values) for condition, values in zip(conditions, out)]


def theorem_roots(grid: SweepGrid, theorem: str, name: str, lo: float, hi: float,
                  fixed: dict[str, float]) -> list[tuple[Condition, list[float]]]:
    """The roots in [lo, hi] of each condition of ``theorem`` along parameter ``name``."""
    def build(p: Array, q: Array) -> tuple:
        return apply_parameters(grid.vehicle, grid.motion, {**{k: np.full(p.shape, v) for k, v in fixed.items()},
                                                            name: p})
    return condition_roots(build, lo, hi, theorem, SAMPLES_1D)


def mechanism_flags(grid: SweepGrid, fixed: dict[str, float], xname: str, yname: str, x: Array,
                    y: Array) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(negative_energy, complex_lead) on the plotted (x, y) plane, shape (nx, ny): one
    byte a cell each, the plane's coordinates made a block at a time."""
    nx, ny = len(x), len(y)
    negative, complex_lead = np.zeros(nx * ny, bool), np.zeros(nx * ny, bool)
    for start, stop in Blocks(nx * ny, CLASSIFY_BLOCK):
        cells = np.arange(start, stop)
        values = {k: np.full(cells.size, v) for k, v in fixed.items()}
        values.update({xname: x[cells // ny], yname: y[cells % ny]})
        block = slice(start, stop)
        negative[block], complex_lead[block] = krein_flags(classify(*apply_parameters(grid.vehicle, grid.motion,
                                                                                      values)))
    return negative.reshape(nx, ny), complex_lead.reshape(nx, ny)


@dataclass(frozen=True)
class MapOverlay:
    """Everything a map draws besides the verdicts: the theorem that applies (or None), its
    curves (2-D) or roots (1-D), and the mechanism flags (2-D, Hamiltonian layers), on the
    plotted plane's sorted axes ``x`` (and ``y``)."""

    theorem: str | None
    curves: list[Curve]
    roots: list[tuple[Condition, list[float]]]
    flags: tuple[NDArray[np.bool_], NDArray[np.bool_]] | None


def map_overlay(result: Any, plan: PlotPlan, layer: Layer) -> MapOverlay:
    """The overlay of the map of ``result`` (a ``GriddedResult``) for ``plan`` and ``layer``:
    Leonard's theorems and the mechanisms belong to a Hamiltonian layer's map only."""
    grid = result.grid
    theorem = (dominant_theorem(result.gridded("theorem")[plan.index], grid.motion.family)
               if layer.hamiltonian else None)
    axes = [np.sort(grid.axes[grid.names.index(name)].values) for name in plan.free]
    curves, roots, flags = [], [], None
    if len(plan.free) == 1:
        if theorem:
            roots = theorem_roots(grid, theorem, plan.free[0], float(axes[0][0]), float(axes[0][-1]), plan.fixed)
    else:
        xe, ye = cell_edges(axes[0]), cell_edges(axes[1])
        if theorem:
            curves = theorem_curves(grid, theorem, plan.fixed, *plan.free, (xe.min(), xe.max()), (ye.min(), ye.max()))
        if layer.hamiltonian:
            flags = mechanism_flags(grid, plan.fixed, *plan.free, *axes)
    return MapOverlay(theorem, curves, roots, flags)
