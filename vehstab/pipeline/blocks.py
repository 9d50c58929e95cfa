"""Blocks of a batch: how every batched computation keeps its memory bounded.

``classify`` makes temporaries of about 10-30 kB a point (Jacobians, eigenvectors, the
closed loop's margins), so a batch is classified in blocks of ``CLASSIFY_BLOCK`` points
and only the results are kept.  There is one blocking for every caller:

* ``Blocks``: the ``(start, stop)`` ranges of flat indices, lazily (like ``range``); the
  sweep's chunks (``sweep.chunks.ChunkBounds``) are these with the ``--chunk-size``
  checks, and a chunk is classified in these blocks (``sweep.engine``);
* ``FlatBatch``: a vehicle and a motion whose fields are arrays, broadcast once and
  flattened, so that block ``start..stop`` is a sub-batch of views (``take``); the array
  API (``pipeline.analysis.classify`` and ``analyze``) runs through it.

The results at a point depend only on that point, so blocked results are the unblocked
ones (tests/test_api.py).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Iterator, Sequence, overload

import numpy as np

from vehstab.physics.control import broadcast_control, take_control
from vehstab.physics.forces import broadcast_hydro, take_hydro
from vehstab.physics.vehicle import Vehicle

# Points per ``classify`` call: a chunk of 50,000 points makes (N, 6, 6) temporaries of
# 14 MB, which fall out of cache; blocks of 8,192 ran ~30% faster, and 4,096 another
# 4-20% (ideal fluid) and 14-16% (with hydrodynamics, whose (N, 8, 8) temporaries are
# larger), CPU time, medians of 5 alternated with 2,048 and 8,192.
CLASSIFY_BLOCK = 4_096
Block = tuple[int, int]
# Fields of a Vehicle that may carry a batch, and their trailing (per-point) dimensions.
VEHICLE_FIELDS = {"semiaxes": 1, "fluid_density": 0, "gravity": 0, "mass": 0, "cg_offset": 0, "inertia": 1,
                  "added_mass": 2}
VECTOR_FAMILIES = ("state",)            # motion families whose parameters are 3-vectors (a trailing axis)


class Blocks(Sequence[Block]):
    """Consecutive ``(start, stop)`` blocks of ``range(first, size)``, ``block`` long (the
    last one shorter), computed on demand: 10^12 points cost nothing until they run."""

    def __init__(self, size: int, block: int = CLASSIFY_BLOCK, first: int = 0) -> None:
        if block < 1:
            raise ValueError(f"a block must hold at least one point (got {block})")
        self.size, self.block, self.first = int(size), int(block), int(first)
        self._starts = range(self.first, self.size, self.block)

    def __len__(self) -> int:
        return len(self._starts)

    @overload
    def __getitem__(self, index: int) -> Block: ...

    @overload
    def __getitem__(self, index: slice) -> list[Block]: ...

    def __getitem__(self, index: int | slice) -> Block | list[Block]:
        if isinstance(index, slice):
            return [self._block(s) for s in self._starts[index]]
        return self._block(self._starts[index])

    def _block(self, start: int) -> Block:
        return start, min(start + self.block, self.size)

    def __iter__(self) -> Iterator[Block]:
        return (self._block(s) for s in self._starts)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Blocks):
            return (self.size, self.block, self.first) == (other.size, other.block, other.first)
        if isinstance(other, (list, tuple)):
            return len(self) == len(other) and all(a == tuple(b) for a, b in zip(self, other))
        return NotImplemented

    def __repr__(self) -> str:
        return f"{type(self).__name__}(size={self.size}, block={self.block}, first={self.first})"


def motion_shape(motion: Any) -> tuple[int, ...]:
    """The batch shape of a motion's parameters (``()`` for one point)."""
    trailing = 1 if motion.family in VECTOR_FAMILIES else 0
    shapes = [np.shape(x)[:np.ndim(x) - trailing] for x in motion.parameters().values()]
    return np.broadcast_shapes(*shapes) if shapes else ()


def batch_shape(vehicle: Vehicle, motion: Any) -> tuple[int, ...]:
    """The shape a vehicle's and a motion's fields broadcast to (a ValueError where they
    do not), without broadcasting anything."""
    return tuple(np.broadcast_shapes(vehicle.batch_shape(), motion_shape(motion)))


def _flat(value: Any, shape: tuple[int, ...], trailing: int) -> Any:
    """A field broadcast to ``shape`` and flattened to one batch axis; a field without a
    batch of its own stays as it is (no copy per point of a shared value)."""
    arr = np.asarray(value)
    if arr.ndim <= trailing:
        return value
    tail = arr.shape[arr.ndim - trailing:]
    return np.broadcast_to(arr, shape + tail).reshape((-1,) + tail)


def _take(value: Any, trailing: int, index: slice | int) -> Any:
    arr = np.asarray(value)
    if arr.ndim <= trailing:
        return value
    picked = arr[index]
    return picked.item() if picked.ndim == 0 else picked


def _map_vehicle(vehicle: Vehicle, field: Callable[[Any, int], Any], hydro: Callable[[Any], Any],
                 control: Callable[[Any], Any]) -> Vehicle:
    """``vehicle`` with ``field(value, trailing)`` applied to each array field of
    ``VEHICLE_FIELDS``, ``hydro`` to its hydrodynamics and ``control`` to its control."""
    fields: dict[str, Any] = {name: field(getattr(vehicle, name), trailing)
                              for name, trailing in VEHICLE_FIELDS.items() if getattr(vehicle, name) is not None}
    if vehicle.hydrodynamics is not None:
        fields["hydrodynamics"] = hydro(vehicle.hydrodynamics)
    if vehicle.control is not None:
        fields["control"] = control(vehicle.control)
    return dataclasses.replace(vehicle, **fields)


@dataclasses.dataclass(frozen=True)
class FlatBatch:
    """A vehicle and a motion broadcast together and flattened (C order) to ``size``
    points of batch ``shape``; ``take`` gives the sub-batch of a block, as views."""

    shape: tuple[int, ...]
    vehicle: Vehicle
    motion: Any

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    @classmethod
    def of(cls, vehicle: Vehicle, motion: Any) -> "FlatBatch":
        """Broadcast once: the blocks then cost no copies (a ValueError where the
        shapes do not broadcast)."""
        shape = batch_shape(vehicle, motion)
        flat = _map_vehicle(vehicle, lambda value, trailing: _flat(value, shape, trailing),
                            lambda hydro: broadcast_hydro(hydro, shape), lambda control: broadcast_control(control, shape))
        trailing = 1 if motion.family in VECTOR_FAMILIES else 0
        params = {key: _flat(value, shape, trailing) for key, value in motion.parameters().items()}
        return cls(tuple(shape), flat, dataclasses.replace(motion, **params))

    def take(self, start: int, stop: int) -> tuple[Vehicle, Any]:
        """The vehicle and motion of points ``start..stop-1``."""
        return self.vehicle_at(slice(start, stop)), self.motion_at(slice(start, stop))

    def vehicle_at(self, index: slice | int) -> Vehicle:
        """The vehicle of a block (a slice) or of one point (an int: scalar fields)."""
        return _map_vehicle(self.vehicle, lambda value, trailing: _take(value, trailing, index),
                            lambda hydro: take_hydro(hydro, index), lambda control: take_control(control, index))

    def motion_at(self, index: slice | int) -> Any:
        trailing = 1 if self.motion.family in VECTOR_FAMILIES else 0
        return dataclasses.replace(self.motion, **{key: _take(value, trailing, index)
                                                   for key, value in self.motion.parameters().items()})
