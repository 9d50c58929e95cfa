"""Sweep engines: chunks of a grid through ``classify``, in process or on a Dask cluster.

A chunk is a half-open range ``[start, stop)`` of flat C-order grid indices.  The core's
answer at a point depends only on that point's parameters, so chunks are independent and
every engine returns bit-for-bit the same arrays; engines differ only in where
``run_chunk`` runs.  Results come back in grid order, so writers can stream them.
Memory is bounded by the chunk size (and, for Dask, by a small window of chunks in flight).
"""

from __future__ import annotations

import warnings
from collections import deque
from dataclasses import dataclass, field
from itertools import islice
from typing import Iterable, Iterator

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ConfigError, ModelError
from vehstab.pipeline import analysis
from vehstab.pipeline.blocks import CLASSIFY_BLOCK, Blocks      # points per classify call (why: there)
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.layers import present_layers
from vehstab.stability.protocol import Column
from vehstab.stability.results import NONFINITE_RESULT_ERROR, BatchAnalysis
from vehstab.stability.verdicts import ERROR_CODE
from vehstab.sweep.chunks import ChunkBounds
from vehstab.sweep.grid import SweepGrid


DEFAULT_CHUNK_SIZE = 50_000
DASK_HINT = "pip install 'vehstab[dask]'"
Chunk = tuple[int, int]


def sweep_columns(vehicle: object) -> list[Column]:
    """The result columns of every layer the vehicle has, in registry order (the ideal
    layer's verdict, growth_rate, margin, theorem, theorem_verdict; then, with
    hydrodynamics, dissipative_verdict and dissipative_growth_rate)."""
    return [column for layer in present_layers(vehicle) for column in layer.columns(vehicle)]


def _dtype(column: Column) -> type:
    return np.float64 if column.kind == "float" else np.int8


def _missing(column: Column, n: int) -> NDArray:
    """What a column holds at points that failed: NaN, or the error code -1."""
    return np.full(n, np.nan) if column.kind == "float" else np.full(n, ERROR_CODE, dtype=np.int8)


@dataclass
class ChunkResult:
    """Per-point results of one chunk (flat arrays of length ``stop - start``).

    ``columns`` holds ``sweep_columns`` by name: verdict codes of the column's layer (-1
    where the point failed), closed-form indices (-1: none applies) and floats.  ``errors``
    maps the local indices of failed points to messages, and ``error_code`` gives their
    ``stability.results.ERRORS`` index (-1: no error; None: not known).
    """

    start: int
    stop: int
    values: dict[str, NDArray[np.float64]]
    columns: dict[str, NDArray]
    errors: dict[int, str] = field(default_factory=dict)
    error_code: NDArray[np.int8] | None = None

    def __len__(self) -> int:
        return self.stop - self.start


def chunk_bounds(size: int, chunk_size: int = DEFAULT_CHUNK_SIZE, first: int = 0) -> ChunkBounds:
    """Split ``range(first, size)`` into consecutive ``(start, stop)`` chunks, lazily
    (``sweep.chunks.ChunkBounds``: a sequence computed on demand, not a list)."""
    return ChunkBounds(size, chunk_size, first)


def classify(vehicle: object, motion: object, tol: Tolerances) -> BatchAnalysis:
    """``analysis.classify`` with its fast path: the rows need no eigenvalue order, and
    the verdicts, growth rates and margins are the general path's (tests/test_fast_path.py)."""
    return analysis.classify(vehicle, motion, tol, fast=True)


def _classified(grid: SweepGrid, tol: Tolerances, start: int, stop: int) -> ChunkResult:
    """Classify ``start..stop-1`` in blocks of ``CLASSIFY_BLOCK`` points (the results do
    not depend on the blocking; small blocks keep the temporaries in cache)."""
    if stop - start <= CLASSIFY_BLOCK:
        return _classified_block(grid, tol, start, stop)
    return _concatenate([_classified_block(grid, tol, s, e) for s, e in Blocks(stop, CLASSIFY_BLOCK, start)])


def _classified_block(grid: SweepGrid, tol: Tolerances, start: int, stop: int) -> ChunkResult:
    vehicle, motion = grid.batch(start, stop)
    # Overflow at extreme inputs is reported per point (error rows), not as a warning
    # repeated for every chunk of a long sweep.
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        batch = classify(vehicle, motion, tol)
        # a loop over failed points only, to keep the core's own messages
        errors = {int(i): batch.error(int(i)) for i in np.flatnonzero(batch.error_code >= 0)}
    columns = {column.name: column.get(batch.layers[layer.name]).astype(_dtype(column), copy=False)
               for layer in present_layers(vehicle) for column in layer.columns(vehicle)}
    return ChunkResult(start, stop, grid.values_at(start, stop), columns, errors, batch.error_code.astype(np.int8))


def _failed(grid: SweepGrid, start: int, stop: int, message: str) -> ChunkResult:
    """A point at which ``classify`` raised: no verdict in any layer, the exception as its
    error, and the error code of a failed computation (not "no error", which the netCDF
    ``error_code``, the map legend and the failure tally would read as a verdict)."""
    n = stop - start
    columns = {column.name: _missing(column, n) for column in sweep_columns(grid.vehicle)}
    return ChunkResult(start, stop, grid.values_at(start, stop), columns, {i: message for i in range(n)},
                       np.full(n, NONFINITE_RESULT_ERROR, dtype=np.int8))


def _concatenate(parts: list[ChunkResult]) -> ChunkResult:
    cat = np.concatenate
    errors = {}
    for p in parts:
        errors.update({k + p.start - parts[0].start: v for k, v in p.errors.items()})
    return ChunkResult(parts[0].start, parts[-1].stop,
                       {k: cat([p.values[k] for p in parts]) for k in parts[0].values},
                       {k: cat([p.columns[k] for p in parts]) for k in parts[0].columns}, errors,
                       None if any(p.error_code is None for p in parts) else cat([p.error_code for p in parts]))


def run_chunk(grid: SweepGrid, tol: Tolerances, start: int, stop: int) -> ChunkResult:
    """Classify grid points ``start..stop-1``.

    ``classify`` already turns numerical failures into error codes.  Should it raise
    anyway (e.g. a LAPACK failure), the chunk is bisected so that only the offending
    points become error rows; a sweep is never killed by a point.  Invalid model input
    (``ModelError``, ``ConfigError``) is a usage error and propagates.
    """
    try:
        return _classified(grid, tol, start, stop)
    except (ModelError, ConfigError):
        raise
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        if stop - start == 1:
            return _failed(grid, start, stop, f"{type(exc).__name__}: {exc}")
        mid = (start + stop) // 2
        return _concatenate([run_chunk(grid, tol, start, mid), run_chunk(grid, tol, mid, stop)])


class EmbeddedEngine:
    """Runs the chunks one after the other in this process (no Dask import)."""

    name = "embedded"

    def run(self, grid: SweepGrid, tol: Tolerances, chunks: Iterable[Chunk]) -> Iterator[ChunkResult]:
        for start, stop in chunks:
            yield run_chunk(grid, tol, start, stop)

    def close(self) -> None:
        pass

    def __enter__(self) -> "EmbeddedEngine":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class DaskEngine:
    """Runs chunks on a Dask cluster: a new ``LocalCluster`` or an existing scheduler.

    At most ``window`` chunks are in flight; results are yielded in grid order, so
    memory stays bounded and the output is the same as the embedded engine's.
    """

    name = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise ConfigError(f"--workers/--scheduler need dask.distributed, which is not installed; "
                              f"{DASK_HINT}") from None
        from vehstab.sweep.scheduler import HINT, not_a_scheduler, probe_scheduler, quiet_dask_logs

        quiet_dask_logs()
        self.cluster = None
        if scheduler is not None:
            probe_scheduler(scheduler)          # a web server would hang Client or make it allocate EiB
            try:
                self.client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise ConfigError(f"--scheduler: cannot connect to {scheduler!r} ({exc}); {HINT}") from None
            except (MemoryError, EOFError, TypeError, KeyError) as exc:
                raise not_a_scheduler(scheduler, f"{type(exc).__name__} reading its answer") from None
        else:
            self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                        dashboard_address=None)
            self.client = Client(self.cluster)
        self.window = 2 * max(1, sum(self.client.nthreads().values())) + 1

    def run(self, grid: SweepGrid, tol: Tolerances, chunks: Iterable[Chunk]) -> Iterator[ChunkResult]:
        remote_grid = self.client.scatter(grid, broadcast=True)
        todo = iter(chunks)
        pending = deque(self.client.submit(run_chunk, remote_grid, tol, s, e, pure=False)
                        for s, e in islice(todo, self.window))
        try:
            while pending:
                result = pending.popleft().result()
                nxt = next(todo, None)
                if nxt is not None:
                    pending.append(self.client.submit(run_chunk, remote_grid, tol, *nxt, pure=False))
                yield result
        finally:
            for future in pending:
                future.cancel()

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def __enter__(self) -> "DaskEngine":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_engine(workers: int | None = None, scheduler: str | None = None) -> EmbeddedEngine | DaskEngine:
    """The embedded engine by default; Dask when ``workers`` or ``scheduler`` is given."""
    if workers is not None and scheduler is not None:
        raise ConfigError("--workers starts a local cluster and --scheduler connects to an existing one; "
                          "give one of them")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers must be >= 1 (got {workers})")
    if workers is None and scheduler is None:
        return EmbeddedEngine()
    return DaskEngine(workers, scheduler)


class GriddedResult:
    """The whole grid's results, filled chunk by chunk (for netCDF and maps).

    Holds one array of the grid's size per column of ``sweep_columns`` and the error codes
    (about 26 bytes a point; 35 with hydrodynamics, which add the dissipative verdict and
    growth rate), so it is only built when a gridded output is asked for; the row writers
    stream instead.
    """

    def __init__(self, grid: SweepGrid) -> None:
        n = grid.size
        self.grid = grid
        self.columns = sweep_columns(grid.vehicle)
        self.data = {column.name: _missing(column, n) for column in self.columns}
        self.error_code = np.full(n, -1, dtype=np.int8)    # for map legends; not a netCDF variable

    @property
    def variables(self) -> tuple[str, ...]:
        return tuple(self.data)

    def add(self, chunk: ChunkResult) -> None:
        for name, values in self.data.items():
            values[chunk.start:chunk.stop] = chunk.columns[name]
        if chunk.error_code is not None:
            self.error_code[chunk.start:chunk.stop] = chunk.error_code

    def gridded(self, name: str) -> np.ndarray:
        """Variable ``name`` shaped like the grid (a view)."""
        return self.data[name].reshape(self.grid.shape)
