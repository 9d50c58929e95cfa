"""The worst case in the box: a bounded local search from the worst samples.

Samples alone miss a small unstable corner of a box.  From each of the ``starts`` worst
samples, a compass search (Kolda, Lewis and Torczon, SIAM Review 45, 2003) climbs the
chosen layer's growth rate in box coordinates x in [0, 1]^d: it tries x ± s e_k and
x ± (s/2) e_k for every parameter k (clipped to the box, so corners are reached), moves to
the best point that raises the growth rate by more than ``improve_atol`` (keeping the step
that found it), and divides s by 4 when none does, until s < ``MIN_STEP`` or
``MAX_ROUNDS`` rounds.  Each round's candidates of every start are one batch of
``sweep.engine.run_chunk``: the same classify as the samples.  (Trying two steps at once
halves the rounds; a classify call costs some 30 ms whatever its size, so rounds, not
points, are what the search spends.)  Points that fail
count as -inf.  The search is local and bounded: it finds a worse point near a bad sample,
not a proof that none is worse.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.robust.spec import UncertaintyBox
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.protocol import Layer
from vehstab.sweep.engine import ChunkResult, run_chunk
from vehstab.sweep.scattered import ScatteredPoints

Array = NDArray[np.float64]
FIRST_STEP = 0.125          # of each parameter's range
MIN_STEP = 1.0 / 1024
MAX_ROUNDS = 200
DEFAULT_STARTS = 8


def evaluate(vehicle: object, motion: object, box: UncertaintyBox, values: Array, tol: Tolerances) -> ChunkResult:
    """Classify the parameter vectors ``values`` (n, d) through the sweep engine's kernel."""
    return run_chunk(ScatteredPoints(vehicle, motion, box.names, values), tol, 0, len(values))


def growth_of(chunk: ChunkResult, layer: Layer) -> Array:
    """The layer's growth rates, -inf where a point failed (never the worst)."""
    g = np.asarray(chunk.columns[layer.growth_column], dtype=float)
    return np.where(np.isfinite(g), g, -np.inf)


@dataclass
class SearchResult:
    """The best point found (box coordinates ``x``, values, growth), the evaluations spent
    and the rounds run."""

    x: Array
    values: Array
    growth: float
    start_growth: float
    evaluations: int
    rounds: int


def local_search(vehicle: object, motion: object, box: UncertaintyBox, layer: Layer, tol: Tolerances,
                 starts: Array, start_growth: Array,
                 objective: Callable[[ChunkResult], Array] | None = None) -> SearchResult:
    """Compass search from each row of ``starts`` (box coordinates, values ``start_growth`` of
    the objective there) for the largest ``objective(chunk)`` (default: the layer's growth
    rate, ``growth_of``; a margin's search maximises minus the margin, -inf where undefined)."""
    objective = objective or (lambda chunk: growth_of(chunk, layer))
    x = np.array(starts, dtype=float)
    f = np.where(np.isfinite(start_growth), np.asarray(start_growth, dtype=float), -np.inf)
    d = box.dimension
    directions = np.concatenate([np.eye(d), -np.eye(d), np.eye(d) / 2, -np.eye(d) / 2])
    m = len(directions)
    step = np.full(len(x), FIRST_STEP)
    finite = f[np.isfinite(f)]
    improve_atol = 1e-9 * max(float(np.max(np.abs(finite))) if finite.size else 0.0, 1e-6)
    evaluations, rounds = 0, 0
    while rounds < MAX_ROUNDS:
        active = np.flatnonzero(step >= MIN_STEP)
        if active.size == 0:
            break
        rounds += 1
        cand = np.clip(x[active, None, :] + step[active, None, None] * directions[None], 0.0, 1.0)
        values = box.to_box(cand.reshape(-1, d))
        fc = objective(evaluate(vehicle, motion, box, values, tol)).reshape(len(active), m)
        evaluations += values.shape[0]
        best = np.argmax(fc, axis=1)                         # the first of equals: deterministic
        gain = fc[np.arange(len(active)), best]
        moved = gain > f[active] + improve_atol
        x[active[moved]] = cand[moved, best[moved]]
        f[active[moved]] = gain[moved]
        step[active[moved & (best >= 2 * d)]] /= 2           # the half step found it: keep that one
        step[active[~moved]] /= 4
    k = int(np.argmax(f))
    return SearchResult(x[k], box.to_box(x[k][None])[0], float(f[k]), float(np.max(start_growth)),
                        evaluations, rounds)
