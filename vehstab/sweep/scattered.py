"""Scattered points: a list of parameter vectors on the sweep's batched kernel.

A ``SweepGrid`` numbers the points of a Cartesian product; a ``ScatteredPoints`` numbers
the rows of a table of parameter vectors (samples of an uncertainty box, the candidates
of a local search, any list a user gives).  Both answer the engine's three questions,
``vehicle``, ``size`` and ``batch(start, stop)`` (with ``values_at`` for the rows), so
``sweep.engine.run_chunk`` and its Dask back end classify either with the same
``classify``: there is no second copy of the physics.

``ScatteredPoints`` holds its table; ``robust.sampling.SobolPoints`` computes each chunk's
rows on demand, so that 10^6 samples cost no more memory than a chunk.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.vehicle import Vehicle
from vehstab.sweep.grid import apply_parameters

Array = NDArray[np.float64]


class PointSet:
    """What the sweep engine needs of a set of points (``SweepGrid`` is one): ``vehicle``,
    ``motion``, ``names``, ``size`` and ``values_at(start, stop)``, the parameter values of
    points ``start..stop-1`` by name (SI); ``batch`` is then the same for every set."""

    vehicle: Vehicle
    motion: object
    names: tuple[str, ...]

    @property
    def size(self) -> int:
        raise NotImplementedError

    def values_at(self, start: int, stop: int) -> dict[str, Array]:
        raise NotImplementedError

    def batch(self, start: int, stop: int) -> tuple[Vehicle, object]:
        """Vehicle and motion whose array fields hold points ``start..stop-1``."""
        return apply_parameters(self.vehicle, self.motion, self.values_at(start, stop))


@dataclass(frozen=True)
class ScatteredPoints(PointSet):
    """The config's vehicle and motion at the rows of ``values`` (N, len(names)), SI units,
    one column per parameter of ``sweep.parameters`` (checked by the caller: ``robust.spec``
    checks a box before any of its points is made)."""

    vehicle: Vehicle
    motion: object
    names: tuple[str, ...]
    values: Array

    def __post_init__(self) -> None:
        values = np.asarray(self.values, dtype=float)
        if values.ndim != 2 or values.shape[1] != len(self.names):
            raise ValueError(f"values must be (N, {len(self.names)}) (got shape {values.shape})")
        object.__setattr__(self, "values", values)

    @property
    def size(self) -> int:
        return int(self.values.shape[0])

    def values_at(self, start: int, stop: int) -> dict[str, Array]:
        return {name: self.values[start:stop, k].copy() for k, name in enumerate(self.names)}
