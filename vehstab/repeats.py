"""Points of a batch that repeat one another, found once so that they are computed once.

* ``distinct_values``: ``np.unique`` of small keys, without its import of numpy.ma;
* ``same_rows``: rows of small keys (a pattern of zeros, a choice of modes) grouped by
  value, for the computations that go group by group (``eigensystem``'s block patterns);
* ``distinct_rows``: the points whose inputs are the same bit for bit, and ``once_each``:
  a batched computation in which each point is on its own (LAPACK's stacked calls,
  elementwise arithmetic) run once per distinct point and gathered, with the same bits.  A
  gain schedule is the case: the heading gain enters neither the bare vehicle (the
  open-loop layers, ``pipeline.analysis``; its mass properties, ``mass_properties``) nor
  the vertical plane of the closed loop (its blocks, ``eigensystem``, and its depth loop's
  margins, ``closed_loop.margins``).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.typing import NDArray


def same_rows(keys: NDArray[np.generic]) -> list[NDArray[np.intp]]:
    """The rows of ``keys`` (N, k) grouped by value: one ascending index array per distinct
    row.  A sweep's points mostly share one pattern, which is checked first; otherwise one
    lexicographic sort (``np.unique(axis=0)`` sorted the rows as structured records, about
    10 ms a 4,096-point block)."""
    if not len(keys):
        return []
    if (keys == keys[0]).all():
        return [np.arange(len(keys))]
    order = np.lexsort(keys.T[::-1])
    ordered = keys[order]
    starts = np.flatnonzero(np.any(ordered[1:] != ordered[:-1], axis=1)) + 1
    return [np.sort(part) for part in np.split(order, starts)]


def distinct_values(x: NDArray[np.generic]) -> NDArray[np.generic]:
    """``np.unique(x)``: the sorted distinct values of x.  numpy's plain ``unique`` (2.x)
    first asks whether x is a masked array, which imports numpy.ma (about 18 ms of every
    command's start); asking for the first indices as well skips that question."""
    return np.unique(x, return_index=True)[0]


def _splitmix64(n: int) -> NDArray[np.uint64]:
    """The first n outputs of the splitmix64 generator (seed 0): fixed well-mixed 64-bit
    words, without importing numpy.random (about 20 ms of every command's start)."""
    z = np.arange(1, n + 1, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


# Odd 64-bit multipliers of the row hash of ``distinct_rows``, fixed (the same on every run),
# repeated over a row longer than this.
_HASH = _splitmix64(1024) | np.uint64(1)


def distinct_rows(*arrays: NDArray[np.generic]) -> tuple[NDArray[np.intp], NDArray[np.intp]] | None:
    """The points whose inputs are the same bit for bit: ``(first, inverse)``, ``first`` the
    lowest index of each distinct point, with ``x[first][inverse]`` equal to every ``x`` of
    ``arrays`` (each (N, ...)); None where every point is distinct.

    float64, complex128 and int64 are compared by their bytes, smaller items (bool, int32)
    as float64, which holds them exactly; -0.0 and 0.0 count as distinct, which only costs a
    repeat.  A linear hash of each row's 64-bit words modulo 2^64 groups them (two rows that
    differ in one word always hash apart, the multipliers being odd), and an exact
    comparison confirms every group: a collision shares nothing."""
    n = len(arrays[0])
    if n < 2:
        return None
    words = np.concatenate([np.ascontiguousarray(x if x.dtype.itemsize % 8 == 0 else x.astype(float))
                            .reshape(n, -1).view(np.uint64) for x in map(np.asarray, arrays)], axis=1)
    key = words @ np.resize(_HASH, words.shape[1])        # wraps modulo 2^64
    order = np.argsort(key, kind="stable")
    ordered = key[order]
    new = np.ones(n, bool)
    new[1:] = ordered[1:] != ordered[:-1]
    if new.all():
        return None
    group = np.cumsum(new) - 1
    first = order[new]                                    # the lowest index of each group
    inverse = np.empty(n, np.intp)
    inverse[order] = group
    if not np.array_equal(words[first][inverse], words):  # a hash collision: no sharing
        return None
    return first, inverse


def once_each(compute: Callable[..., tuple], *arrays: NDArray[np.generic]) -> tuple:
    """``compute(*arrays)``, run at the distinct points of ``arrays`` only and gathered back:
    for a ``compute`` that takes and returns arrays by point (their leading axis) and does
    each point on its own, so that every row is what it is without the sharing."""
    repeated = distinct_rows(*arrays)
    if repeated is None:
        return compute(*arrays)
    first, inverse = repeated
    return tuple(x[inverse] for x in compute(*(x[first] for x in arrays)))
