"""Row writers for ``vehstab sweep``: JSONL, CSV and a rich table, plus atomic output.

A row is one grid point: the swept parameter values, then the columns of every verdict
layer the vehicle has (``Layer.columns``, in registry order: ``verdict``, ``growth_rate``
(1/s), ``margin``, ``theorem``, ``theorem_verdict``, then -- only for a vehicle with
hydrodynamics -- ``dissipative_verdict`` and ``dissipative_growth_rate`` (1/s)), and
``error`` (schema in docs/sweep.md).  Without hydrodynamics the rows are unchanged.
Writers take ``ChunkResult`` objects in grid order and stream: JSONL and CSV flush after
every chunk.  JSON and CSV go through the standard library, never through rich.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from typing import IO, Any, Sequence

import numpy as np

from vehstab.repeats import distinct_values
from vehstab.stability.protocol import Column, Layer

ROW_SCHEMA_VERSION = 1
TABLE_MAX_ROWS = 200
SAMPLE = 64                 # values of a result column looked at for repeats (``_float_cells``)


@dataclass(frozen=True)
class RowSchema:
    """The result columns of a sweep's rows: every column of each layer the vehicle has, in
    order, and those layers (whose verdict columns are the headlines a summary counts)."""

    layers: tuple[Layer, ...]
    columns: tuple[Column, ...]

    @classmethod
    def of(cls, layers: Sequence[Layer], vehicle: Any = None) -> "RowSchema":
        return cls(tuple(layers), tuple(c for layer in layers for c in layer.columns(vehicle)))


def row_fields(parameters: Sequence[str], schema: RowSchema) -> list[str]:
    """Column names: the swept parameters in ``--grid`` order, then each layer's columns,
    then ``error``."""
    return [*parameters, *(c.name for c in schema.columns), "error"]


def grid_value_text(value: float) -> str:
    """A grid value as text: its repr, the shortest decimal that reads back as the same
    double, which is the decimal the ``--grid`` spec names (``sweep.grid.decimal_range``;
    docs/sweep.md, "Grid values").  The table writes it as JSON and CSV do, never cut to
    4 significant digits, so a table's row names the same grid point as the file's; a
    whole number without its ".0" (60, not 60.0), as the table writes numbers."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def _floats(x: np.ndarray) -> list[float | None]:
    return [v if math.isfinite(v) else None for v in x.tolist()]


def chunk_rows(chunk: Any, schema: RowSchema) -> list[dict[str, Any]]:
    """The rows of a ``ChunkResult`` as JSON-ready dicts (non-finite numbers -> None)."""
    columns: dict[str, list[Any]] = {name: _floats(v) for name, v in chunk.values.items()}
    for column in schema.columns:
        values = chunk.columns[column.name]
        columns[column.name] = (_floats(values) if column.kind == "float"
                                else [column.words.get(c) for c in values.tolist()])
    errors = [None] * len(chunk)
    for i, message in chunk.errors.items():
        errors[i] = message
    columns["error"] = errors
    names = list(columns)
    return [dict(zip(names, values)) for values in zip(*columns.values())]


def _float_cells(x: np.ndarray, null: str, repeats: bool = False) -> list[str]:
    """repr of every value (what json and csv write for a float: the shortest string that
    round-trips), ``null`` for NaN and +-inf; one Python call a column, not a row.

    A value is formatted once per run of equal bit patterns (-0.0 is not 0.0) when the
    column has at most half as many runs as values: a result that depends only on the
    slower grid axes (the open-loop growth rate, a loop the fast axis does not enter, an
    absent margin) repeats in runs, and comparing neighbours costs ~1/500 of formatting.
    Otherwise each distinct bit pattern is formatted once (a sort) for a grid axis
    (``repeats``: a few values, many times) or for a column that a sample of ``SAMPLE``
    values shows to repeat; most result columns (growth rates, margins) are distinct, and
    sorting them would cost more than it saves.
    """
    x = np.asarray(x, dtype=float)
    bits = x.view(np.int64)
    if len(x) > 1:
        heads = np.flatnonzero(np.concatenate([[True], bits[1:] != bits[:-1]]))
        if 2 * len(heads) <= len(x):
            table = _reprs(x[heads], null)
            lengths = np.diff(heads, append=len(x))
            return list(map(table.__getitem__, np.repeat(np.arange(len(heads)), lengths).tolist()))
    if repeats or _sample_repeats(bits):
        _, first, inverse = np.unique(bits, return_index=True, return_inverse=True)
        return list(map(_reprs(x[first], null).__getitem__, inverse.tolist()))
    return _reprs(x, null)


def _sample_repeats(bits: np.ndarray) -> bool:
    """Whether SAMPLE evenly spaced values of a column hold at most 3/4 as many distinct ones."""
    sample = bits[:: max(1, len(bits) // SAMPLE)][:SAMPLE]
    return len(sample) == SAMPLE and 4 * len(distinct_values(sample)) <= 3 * SAMPLE


def _reprs(x: np.ndarray, null: str) -> list[str]:
    cells = list(map(float.__repr__, x.tolist()))
    for i in np.flatnonzero(~np.isfinite(x)).tolist():
        cells[i] = null
    return cells


def _lines(separators: list[str], columns: list[list[str]], end: str) -> str:
    """separators[0] + columns[0][i] + separators[1] + ... + end, for every row i, joined:
    the cells are interleaved by slice assignment and joined once (no per-row format)."""
    n, width = len(columns[0]), 2 * len(columns)
    flat: list[str] = [end] * (n * (width + 1))
    for j, (separator, column) in enumerate(zip(separators, columns)):
        flat[2 * j::width + 1] = [separator] * n
        flat[2 * j + 1::width + 1] = column
    return "".join(flat)


def _code_cells(codes: np.ndarray, names: dict[int, str | None], encode: Any, null: str) -> list[str]:
    """The cell of each integer code, from a table built once per chunk."""
    table = {c: (null if names.get(c) is None else encode(names[c])) for c in distinct_values(codes).tolist()}
    return list(map(table.__getitem__, codes.tolist()))


def _cells(chunk: Any, schema: RowSchema, encode: Any, null: str) -> list[list[str]]:
    """Every column of a chunk as text cells, in ``row_fields`` order (the same values as
    ``chunk_rows``, already formatted)."""
    errors = [null] * len(chunk)
    for i, message in chunk.errors.items():
        errors[i] = null if message is None else encode(message)
    results = [_float_cells(chunk.columns[c.name], null) if c.kind == "float"
               else _code_cells(chunk.columns[c.name], c.words, encode, null) for c in schema.columns]
    return [*(_float_cells(v, null, repeats=True) for v in chunk.values.values()), *results, errors]


def _json_string(text: str) -> str:
    return json.dumps(text, ensure_ascii=False)


class JsonlWriter:
    """One JSON object per line; flushed after every chunk so readers see rows early.

    The lines are exactly ``json.dumps(row, allow_nan=False, ensure_ascii=False)`` of each
    ``chunk_rows`` row (tests/test_rows.py), formatted a column at a time: floats by their
    repr, non-finite numbers as null.
    """

    def __init__(self, stream: IO[str], parameters: Sequence[str], total: int, schema: RowSchema) -> None:
        self.stream, self.schema = stream, schema

    def write(self, chunk: Any) -> None:
        # The keys follow the chunk, as chunk_rows's do.
        keys = [f"{_json_string(name)}: " for name in row_fields(list(chunk.values), self.schema)]
        separators = ["{" + keys[0]] + [", " + key for key in keys[1:]]
        self.stream.write(_lines(separators, _cells(chunk, self.schema, _json_string, "null"), "}\n")
                          if len(chunk) else "\n")
        self.stream.flush()

    def close(self) -> None:
        self.stream.flush()


def _csv_field(text: str) -> str:
    """One field as ``csv.writer`` writes it (quoted only when it must be)."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([text, ""])
    return buf.getvalue()[:-2]


class CsvWriter:
    """A header row, then one row a point; None is an empty field.  Flushed per chunk.

    The rows are exactly what ``csv.writer`` writes for ``chunk_rows`` (floats by repr,
    None empty, minimal quoting), formatted a column at a time.
    """

    def __init__(self, stream: IO[str], parameters: Sequence[str], total: int, schema: RowSchema) -> None:
        self.stream, self.schema = stream, schema
        self.fields = row_fields(parameters, self.schema)
        csv.writer(stream, lineterminator="\n").writerow(self.fields)

    def write(self, chunk: Any) -> None:
        if len(chunk):
            columns = _cells(chunk, self.schema, _csv_field, "")
            self.stream.write(_lines([""] + [","] * (len(columns) - 1), columns, "\n"))
        self.stream.flush()

    def close(self) -> None:
        self.stream.flush()


class TableWriter:
    """A rich table of every row for small grids; beyond ``TABLE_MAX_ROWS`` rows, a summary
    of each verdict's count and the parameter ranges its points occupy (bounded memory).
    With several layers (hydrodynamics) the summary counts each tuple of their verdicts."""

    def __init__(self, stream: IO[str], parameters: Sequence[str], total: int, schema: RowSchema) -> None:
        self.stream, self.parameters, self.total = stream, list(parameters), total
        self.schema, self.layers = schema, list(schema.layers)
        self.rows: list[dict[str, Any]] = []
        self.counts: dict[tuple, int] = {}
        self.ranges: dict[tuple, list[tuple[float, float]]] = {}

    def _keys(self, chunk: Any) -> np.ndarray:
        """Per point, the verdict code of each layer, as rows of an int array."""
        return np.stack([chunk.columns[layer.verdict_column].astype(np.int64) for layer in self.layers], axis=-1)

    def write(self, chunk: Any) -> None:
        if self.total <= TABLE_MAX_ROWS:
            self.rows.extend(chunk_rows(chunk, self.schema))
            return
        keys = self._keys(chunk)
        for key in np.unique(keys, axis=0).tolist():
            sel = np.all(keys == key, axis=-1)
            name = tuple(layer.table.words.get(k) for layer, k in zip(self.layers, key))
            self.counts[name] = self.counts.get(name, 0) + int(sel.sum())
            new = [(float(chunk.values[p][sel].min()), float(chunk.values[p][sel].max())) for p in self.parameters]
            old = self.ranges.get(name, new)
            self.ranges[name] = [(min(a[0], b[0]), max(a[1], b[1])) for a, b in zip(old, new)]

    def close(self) -> None:
        from vehstab.output.console import console_width, table_console
        from vehstab.output.table import VERDICT_STYLE

        console = table_console(self.stream, console_width(self.stream), soft_wrap=False)
        if self.total > TABLE_MAX_ROWS:
            console.print(self._summary_table(VERDICT_STYLE))
        elif self._fits(console):
            console.print(self._rows_table(VERDICT_STYLE))
        else:
            self._print_blocks(console, VERDICT_STYLE)

    def _cell_texts(self) -> list[dict[str, str]]:
        """Each row's cells as the table shows them: grid values as decimals, floats to 4
        significant digits, a theorem as ``Thm 2``, a missing value as an em dash."""
        kinds = {c.name: c.kind for c in self.schema.columns}
        out = []
        for row in self.rows:
            cells = {}
            for key, v in row.items():
                text = "—" if v is None else (grid_value_text(v) if key in self.parameters else
                                              format(v, ".4g") if isinstance(v, float) else str(v))
                if kinds.get(key) == "form" and v:
                    text = v.replace("leonard1997-theorem", "Thm ")
                cells[key] = text
            out.append(cells)
        return out

    def _fits(self, console: Any) -> bool:
        """Whether the rows table fits the console without cutting a word: every cell and
        header but an error's is one word (a name, a number, a verdict) that rich would
        ellipsize rather than wrap, so each column needs its natural width; the error
        column wraps, down to its longest word (``console.column_extents``)."""
        from vehstab.output.console import column_extents, words

        spelled = words(console)
        names = row_fields(self.parameters, self.schema)
        extents = column_extents([(spelled(n), n == "error") for n in names],
                                 [[spelled(cells[n]) for n in names] for cells in self._cell_texts()])
        need = [low if name == "error" else natural for name, (low, natural) in zip(names, extents)]
        return sum(need) + 3 * len(extents) + 1 <= console.width

    def _print_blocks(self, console: Any, styles: dict) -> None:
        """The narrow layout: a block per grid point, its parameter values as the heading and
        one bullet per layer (``name=value`` pairs, which wrap between pairs, never inside
        one), then the error."""
        from vehstab.output.console import print_bullets

        headline = {layer.verdict_column for layer in self.layers}
        starts = {layer.verdict_column: layer.name for layer in self.layers}
        console.print("Sweep")
        for row, cells in zip(self.rows, self._cell_texts()):
            head = ", ".join(f"{p} = {cells[p]}" for p in self.parameters)
            groups: list[tuple[str, list[str]]] = []
            for c in self.schema.columns:
                if c.name in starts or not groups:
                    groups.append((starts.get(c.name, ""), []))
                text = str(row[c.name]) if c.kind == "form" and row[c.name] else cells[c.name]   # one word
                if c.name in headline and styles.get(row[c.name]):
                    text = f"[{styles[row[c.name]]}]{text}[/]"
                groups[-1][1].append(f"{c.name}={text}")
            items = [f"{name}: {', '.join(pairs)}" for name, pairs in groups]
            print_bullets(console, head, items + [f"error: {cells['error']}"])

    def _rows_table(self, styles: dict) -> Any:
        from rich.table import Table
        from rich.text import Text

        t = Table(title="Sweep", title_justify="left")
        kinds = {c.name: c.kind for c in self.schema.columns}
        numeric = (*self.parameters, *(name for name, kind in kinds.items() if kind == "float"))
        headline = {layer.verdict_column for layer in self.layers}
        for name in row_fields(self.parameters, self.schema):
            t.add_column(name, justify="right" if name in numeric else "left", no_wrap=name != "error")
        for row, cells in zip(self.rows, self._cell_texts()):
            t.add_row(*(Text(cells[key], style=styles.get(v, "") if key in headline else "")
                        for key, v in row.items()))
        return t

    def _summary_table(self, styles: dict) -> Any:
        from rich.table import Table
        from rich.text import Text

        t = Table(title=f"Sweep summary: {self.total:,} grid points (more than {TABLE_MAX_ROWS}, so verdict "
                        "counts per region instead of rows; use --format jsonl, csv or netcdf for every row)",
                  title_justify="left")
        for k, layer in enumerate(self.layers):
            t.add_column("verdict" if k == 0 else f"{layer.name} verdict")
        t.add_column("points", justify="right")
        t.add_column("share", justify="right")
        for p in self.parameters:
            t.add_column(f"{p} range", justify="right")
        order = ["lyapunov_stable", "spectrally_stable", "asymptotically_stable", "inconclusive", "unstable", None]
        for key in sorted(self.counts, key=lambda k: [order.index(v) for v in k]):
            n = self.counts[key]
            ranges = [f"{grid_value_text(lo)} … {grid_value_text(hi)}" for lo, hi in self.ranges[key]]
            names = [Text(v or "error", style=styles.get(v, "")) for v in key]
            t.add_row(*names, f"{n:,}", f"{n / self.total:.1%}", *ranges)
        return t


ROW_WRITERS = {"jsonl": JsonlWriter, "csv": CsvWriter, "table": TableWriter}
