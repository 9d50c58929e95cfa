"""The chunks of a sweep, generated lazily, and the size a sweep may have.

``ChunkBounds`` is the sequence of ``(start, stop)`` ranges of flat grid indices that a
sweep runs through: the one blocking of ``pipeline.blocks`` (which the array API uses
too), with ``--chunk-size``'s checks.  It is computed on demand, like ``range``, so a grid
of 10^12 points costs nothing until its chunks run (a list of them would take tens of GB
before the first point).  ``check_sweep_size`` refuses a grid larger than ``MAX_SWEEP_POINTS`` with the time
it would take, measured on a probe of its first points, unless the user asks for it
(``sweep --allow-large``).
"""

from __future__ import annotations

import time
from typing import Callable

from vehstab.errors import ConfigError
from vehstab.pipeline.blocks import Blocks

Chunk = tuple[int, int]
MAX_CHUNK_SIZE = 10_000_000        # a chunk's arrays are held at once: ~1 GB at this size
MAX_SWEEP_POINTS = 1_000_000_000   # beyond this, sweep asks for --allow-large (hours to years of work)
PROBE_POINTS = 2_048


class ChunkBounds(Blocks):
    """Consecutive ``(start, stop)`` chunks of ``range(first, size)``, ``chunk_size`` long
    (the last one shorter), computed on demand: ``pipeline.blocks.Blocks``, with the
    ``--chunk-size`` checks."""

    def __init__(self, size: int, chunk_size: int, first: int = 0) -> None:
        if chunk_size < 1:
            raise ConfigError(f"--chunk-size must be >= 1 (got {chunk_size})")
        if chunk_size > MAX_CHUNK_SIZE:
            raise ConfigError(f"--chunk-size must be at most {MAX_CHUNK_SIZE:,} (got {chunk_size:,}): a chunk's "
                              "results are held in memory at once; expected a smaller chunk")
        super().__init__(size, chunk_size, first)

    @property
    def chunk_size(self) -> int:
        return self.block

    def __repr__(self) -> str:
        return f"ChunkBounds(size={self.size}, chunk_size={self.chunk_size}, first={self.first})"


def duration_text(seconds: float) -> str:
    """A duration in the largest unit that keeps it above 1 (s, min, hours, days, years)."""
    for unit, length in (("years", 365.25 * 86400), ("days", 86400), ("hours", 3600), ("min", 60)):
        if seconds >= length:
            return f"{seconds / length:,.1f} {unit}"
    return f"{seconds:.1f} s"


def check_sweep_size(size: int, probe: Callable[[int], None], parallel: int = 1, allowed: bool = False) -> None:
    """Refuse a sweep of more than ``MAX_SWEEP_POINTS`` points unless ``allowed``.

    ``probe(n)`` classifies the grid's first n points; its rate, times ``parallel``
    workers, gives the estimate the message quotes.
    """
    if size >= 2 ** 63:
        raise ConfigError(f"the grid has {size:.3g} points, more than a 64-bit index can number; expected a "
                          f"coarser grid (at most {MAX_SWEEP_POINTS:,} points without --allow-large)")
    if size <= MAX_SWEEP_POINTS or allowed:
        return
    n = min(PROBE_POINTS, size)
    t0 = time.perf_counter()
    probe(n)
    rate = n / max(time.perf_counter() - t0, 1e-9) * max(1, parallel)
    raise ConfigError(f"the grid has {size:,} points: at the {rate:,.0f} points/s measured on its first {n:,}"
                      f"{f' (times {parallel} workers)' if parallel > 1 else ''}, the sweep would take about "
                      f"{duration_text(size / rate)}; expected at most {MAX_SWEEP_POINTS:,} points (a coarser "
                      "grid), or --allow-large to run it anyway")
