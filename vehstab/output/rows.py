"""Row writers for ``vehstab sweep``: JSONL, CSV and a rich table, plus atomic output.

A row is one grid point: the swept parameter values, then ``verdict``, ``growth_rate``
(1/s), ``margin``, ``theorem``, ``theorem_verdict``, then -- only for a vehicle with
hydrodynamics -- ``dissipative_verdict`` and ``dissipative_growth_rate`` (1/s), and
``error`` (schema in docs/sweep.md).  Without hydrodynamics the rows are unchanged.
Writers take ``ChunkResult`` objects in grid order and stream: JSONL and CSV flush after
every chunk.  JSON and CSV go through the standard library, never through rich.
"""

from __future__ import annotations

import csv
import json
import math
import os
import sys
import tempfile
from contextlib import contextmanager
from typing import IO, Any, Iterator, Sequence

import numpy as np

from vehstab.analysis import THEOREM_IDS
from vehstab.stability.dissipative import DISSIPATIVE_BY_CODE
from vehstab.stability.verdict import VERDICT_BY_CODE

ROW_SCHEMA_VERSION = 1
RESULT_FIELDS = ("verdict", "growth_rate", "margin", "theorem", "theorem_verdict", "error")
DISSIPATIVE_FIELDS = ("dissipative_verdict", "dissipative_growth_rate")
VERDICT_NAMES = {code: v.value for code, v in VERDICT_BY_CODE.items()}
DISSIPATIVE_NAMES = {code: v.value for code, v in DISSIPATIVE_BY_CODE.items()}
TABLE_MAX_ROWS = 200


def row_fields(parameters: Sequence[str], dissipative: bool = False) -> list[str]:
    """Column names: the swept parameters in ``--grid`` order, then the results (with the
    dissipative layer's before ``error`` when the vehicle has hydrodynamics)."""
    results = [*RESULT_FIELDS[:-1], *(DISSIPATIVE_FIELDS if dissipative else ()), RESULT_FIELDS[-1]]
    return [*parameters, *results]


def _floats(x: np.ndarray) -> list[float | None]:
    return [v if math.isfinite(v) else None for v in x.tolist()]


def chunk_rows(chunk: Any) -> list[dict[str, Any]]:
    """The rows of a ``ChunkResult`` as JSON-ready dicts (non-finite numbers -> None)."""
    columns: dict[str, list[Any]] = {name: _floats(v) for name, v in chunk.values.items()}
    columns["verdict"] = [VERDICT_NAMES.get(c) for c in chunk.verdict.tolist()]
    columns["growth_rate"] = _floats(chunk.growth_rate)
    columns["margin"] = _floats(chunk.margin)
    columns["theorem"] = [THEOREM_IDS[t] if t >= 0 else None for t in chunk.theorem.tolist()]
    columns["theorem_verdict"] = [VERDICT_NAMES.get(c) for c in chunk.theorem_verdict.tolist()]
    if chunk.dissipative_verdict is not None:
        columns["dissipative_verdict"] = [DISSIPATIVE_NAMES.get(c) for c in chunk.dissipative_verdict.tolist()]
        columns["dissipative_growth_rate"] = _floats(chunk.dissipative_growth_rate)
    errors = [None] * len(chunk)
    for i, message in chunk.errors.items():
        errors[i] = message
    columns["error"] = errors
    names = list(columns)
    return [dict(zip(names, values)) for values in zip(*columns.values())]


class JsonlWriter:
    """One JSON object per line; flushed after every chunk so readers see rows early."""

    def __init__(self, stream: IO[str], parameters: Sequence[str], total: int, dissipative: bool = False) -> None:
        self.stream = stream

    def write(self, chunk: Any) -> None:
        lines = [json.dumps(row, allow_nan=False, ensure_ascii=False) for row in chunk_rows(chunk)]
        self.stream.write("\n".join(lines) + "\n")
        self.stream.flush()

    def close(self) -> None:
        self.stream.flush()


class CsvWriter:
    """A header row, then one row a point; None is an empty field.  Flushed per chunk."""

    def __init__(self, stream: IO[str], parameters: Sequence[str], total: int, dissipative: bool = False) -> None:
        self.stream = stream
        self.fields = row_fields(parameters, dissipative)
        self.writer = csv.writer(stream, lineterminator="\n")
        self.writer.writerow(self.fields)

    def write(self, chunk: Any) -> None:
        self.writer.writerows([["" if v is None else v for v in row.values()] for row in chunk_rows(chunk)])
        self.stream.flush()

    def close(self) -> None:
        self.stream.flush()


class TableWriter:
    """A rich table of every row for small grids; beyond ``TABLE_MAX_ROWS`` rows, a summary
    of each verdict's count and the parameter ranges its points occupy (bounded memory).
    With hydrodynamics the summary counts each (ideal, dissipative) pair of verdicts."""

    def __init__(self, stream: IO[str], parameters: Sequence[str], total: int, dissipative: bool = False) -> None:
        self.stream, self.parameters, self.total = stream, list(parameters), total
        self.dissipative = dissipative
        self.rows: list[dict[str, Any]] = []
        self.counts: dict[tuple, int] = {}
        self.ranges: dict[tuple, list[tuple[float, float]]] = {}

    def _keys(self, chunk: Any) -> np.ndarray:
        """Per point, the verdict code (and the dissipative one), as rows of an int array."""
        keys = [chunk.verdict.astype(np.int64)]
        if self.dissipative:
            keys.append(chunk.dissipative_verdict.astype(np.int64))
        return np.stack(keys, axis=-1)

    def write(self, chunk: Any) -> None:
        if self.total <= TABLE_MAX_ROWS:
            self.rows.extend(chunk_rows(chunk))
            return
        keys = self._keys(chunk)
        for key in np.unique(keys, axis=0).tolist():
            sel = np.all(keys == key, axis=-1)
            name = (VERDICT_NAMES.get(key[0]), *(DISSIPATIVE_NAMES.get(k) for k in key[1:]))
            self.counts[name] = self.counts.get(name, 0) + int(sel.sum())
            new = [(float(chunk.values[p][sel].min()), float(chunk.values[p][sel].max())) for p in self.parameters]
            old = self.ranges.get(name, new)
            self.ranges[name] = [(min(a[0], b[0]), max(a[1], b[1])) for a, b in zip(old, new)]

    def close(self) -> None:
        from rich.console import Console

        from vehstab.output.table import VERDICT_STYLE

        console = Console(file=self.stream, highlight=False, soft_wrap=False,
                          width=None if self.stream.isatty() else 160)
        console.print(self._rows_table(VERDICT_STYLE) if self.total <= TABLE_MAX_ROWS
                      else self._summary_table(VERDICT_STYLE))

    def _rows_table(self, styles: dict) -> Any:
        from rich.table import Table
        from rich.text import Text

        t = Table(title="Sweep", title_justify="left")
        numeric = (*self.parameters, "growth_rate", "margin", "dissipative_growth_rate")
        for name in row_fields(self.parameters, self.dissipative):
            t.add_column(name, justify="right" if name in numeric else "left")
        for row in self.rows:
            cells = []
            for key, v in row.items():
                text = "—" if v is None else (format(v, ".4g") if isinstance(v, float) else str(v))
                if key == "theorem" and v:
                    text = v.replace("leonard1997-theorem", "Thm ")
                styled = key in ("verdict", "dissipative_verdict")
                cells.append(Text(text, style=styles.get(v, "") if styled else ""))
            t.add_row(*cells)
        return t

    def _summary_table(self, styles: dict) -> Any:
        from rich.table import Table
        from rich.text import Text

        t = Table(title=f"Sweep summary: {self.total:,} grid points (more than {TABLE_MAX_ROWS}, so verdict "
                        "counts per region instead of rows; use --format jsonl, csv or netcdf for every row)",
                  title_justify="left")
        t.add_column("verdict")
        if self.dissipative:
            t.add_column("dissipative verdict")
        t.add_column("points", justify="right")
        t.add_column("share", justify="right")
        for p in self.parameters:
            t.add_column(f"{p} range", justify="right")
        order = ["lyapunov_stable", "spectrally_stable", "asymptotically_stable", "inconclusive", "unstable", None]
        for key in sorted(self.counts, key=lambda k: [order.index(v) for v in k]):
            n = self.counts[key]
            ranges = [f"{lo:.4g} … {hi:.4g}" for lo, hi in self.ranges[key]]
            names = [Text(v or "error", style=styles.get(v, "")) for v in key]
            t.add_row(*names, f"{n:,}", f"{n / self.total:.1%}", *ranges)
        return t


ROW_WRITERS = {"jsonl": JsonlWriter, "csv": CsvWriter, "table": TableWriter}


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[str]:
    """A temporary file name beside ``path``; renamed onto ``path`` only on success.

    Readers never see a half-written file, and a failed run leaves the old file alone.
    Special files (``/dev/null``, FIFOs) are written in place.
    """
    target = os.path.abspath(os.fspath(path))
    if os.path.exists(target) and not os.path.isfile(target):
        yield target                      # /dev/null, a FIFO: nothing to replace
        return
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(target), prefix=f".{os.path.basename(target)}.",
                               suffix=".tmp")
    os.close(fd)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)     # mkstemp's 0600 is not what a user expects
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


@contextmanager
def open_output(path: str | None) -> Iterator[IO[str]]:
    """A text stream: ``path`` written atomically, or stdout when ``path`` is None or ``-``."""
    if path is None or path == "-":
        yield sys.stdout
        sys.stdout.flush()
        return
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="") as stream:
            yield stream
