"""The JSONL and CSV row writers: the column-at-a-time formatting writes exactly the
bytes of the row-at-a-time definition (``json.dumps`` / ``csv.writer`` of ``chunk_rows``),
and every float reads back bit for bit; non-finite numbers are null (JSON) or empty (CSV)."""

from __future__ import annotations

import csv
import io
import json
import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vehstab.output.rows import CsvWriter, JsonlWriter, RowSchema, chunk_rows, row_fields
from vehstab.stability.layers import LAYERS
from vehstab.sweep.engine import ChunkResult

SPECIAL = [0.0, -0.0, 1e-300, 5e-324, -1.7976931348623157e308, 0.1, 1 / 3, 2.0**60, 123456789.0, math.nan,
           math.inf, -math.inf, 1e16, 1e-7]
MESSAGES = ["the state is not a relative equilibrium: x, y", 'quoted "name"', "line\nbreak", "µ ≠ Γ", None]


def make_chunk(floats: list[float], codes: list[int], theorems: list[int], messages: dict[int, str | None],
               start: int = 7, dissipative: bool = False) -> ChunkResult:
    n = len(floats)
    x = np.array(floats, dtype=float)
    columns = {"verdict": np.array(codes, dtype=np.int8), "growth_rate": np.roll(x, 1), "margin": np.roll(x, 2),
               "theorem": np.array(theorems, dtype=np.int8), "theorem_verdict": np.array(codes[::-1], dtype=np.int8)}
    if dissipative:
        columns.update({"dissipative_verdict": np.array([min(c, 2) for c in codes], dtype=np.int8),
                        "dissipative_growth_rate": np.roll(x, 3)})
    return ChunkResult(start, start + n, {"speed": x, "semiaxes.0": x[::-1].copy()}, columns, messages)


def layers_of(chunk: ChunkResult) -> RowSchema:
    return RowSchema.of([LAYERS["ideal"], *([LAYERS["dissipative"]] if "dissipative_verdict" in chunk.columns else [])])


def reference_jsonl(chunk: ChunkResult) -> str:
    """The definition: one ``json.dumps`` a row."""
    return "\n".join(json.dumps(r, allow_nan=False, ensure_ascii=False)
                     for r in chunk_rows(chunk, layers_of(chunk))) + "\n"


def reference_csv(chunk: ChunkResult, parameters: list[str]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(row_fields(parameters, layers_of(chunk)))
    writer.writerows([["" if v is None else v for v in row.values()] for row in chunk_rows(chunk, layers_of(chunk))])
    return buf.getvalue()


def written(writer_type: type, chunk: ChunkResult) -> str:
    buf = io.StringIO()
    writer = writer_type(buf, list(chunk.values), len(chunk), layers_of(chunk))
    writer.write(chunk)
    writer.close()
    return buf.getvalue()


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def check(chunk: ChunkResult) -> None:
    jsonl = written(JsonlWriter, chunk)
    assert jsonl == reference_jsonl(chunk)
    assert written(CsvWriter, chunk) == reference_csv(chunk, list(chunk.values))
    # Round trip: every finite float comes back bit for bit, every non-finite one as null.
    for line, (speed, growth) in zip(jsonl.splitlines(), zip(chunk.values["speed"], chunk.columns["growth_rate"])):
        row = json.loads(line)
        for got, want in ((row["speed"], speed), (row["growth_rate"], growth)):
            assert (got is None) if not math.isfinite(want) else bits(got) == bits(float(want))
    rows = list(csv.DictReader(io.StringIO(written(CsvWriter, chunk))))
    for row, margin, (i, message) in zip(rows, chunk.columns["margin"], enumerate(rows)):
        assert (row["margin"] == "") if not math.isfinite(margin) else bits(float(row["margin"])) == bits(float(margin))
        assert row["error"] == (chunk.errors.get(i) or "")


def test_special_values_and_messages_match_the_definition() -> None:
    n = len(SPECIAL)
    codes = [(-1, 0, 1, 2, 3)[i % 5] for i in range(n)]
    theorems = [(-1, 0, 1, 2)[i % 4] for i in range(n)]
    messages = {i: MESSAGES[i % len(MESSAGES)] for i in range(0, n, 2)}
    check(make_chunk(SPECIAL, codes, theorems, messages))
    check(make_chunk(SPECIAL, codes, theorems, messages, dissipative=True))   # the hydrodynamics columns


def test_empty_chunk_writes_what_the_definition_writes() -> None:
    check(make_chunk([], [], [], {}))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True), st.integers(-1, 3), st.integers(-1, 2),
                          st.sampled_from(MESSAGES + [None] * 4)), min_size=1, max_size=40))
def test_random_rows_match_the_definition_and_round_trip(rows: list) -> None:
    floats, codes, theorems, messages = zip(*rows)
    check(make_chunk(list(floats), list(codes), list(theorems),
                     {i: m for i, m in enumerate(messages) if m is not None}))


def test_long_chunk_of_repeated_values_matches_the_definition() -> None:
    """A grid axis repeats its values: the writers then format each distinct value once,
    and must still tell -0.0 from 0.0 and write every NaN as null."""
    rng = np.random.default_rng(5)
    n = 500
    floats = list(rng.choice(np.array(SPECIAL), n))
    codes = list(rng.integers(-1, 4, n))
    theorems = list(rng.integers(-1, 3, n))
    check(make_chunk(floats, codes, theorems, {i: MESSAGES[i % 4] for i in range(0, n, 7)}))
    check(make_chunk(list(rng.standard_normal(n)), codes, theorems, {}))
    check(make_chunk(floats, codes, theorems, {i: MESSAGES[i % 4] for i in range(0, n, 5)}, dissipative=True))


def _sweep_table(width: int, charset: str, config: str, *grid: str) -> tuple[str, str]:
    """The sweep's rows table at ``width`` columns on a ``charset`` stream, and its CSV rows."""
    import os

    from typer.testing import CliRunner

    from vehstab.cli.app import app

    path = os.path.join(os.path.dirname(__file__), "..", "configs", config)
    args = ["sweep", path, "-e", "cruise-1.0", *(x for g in grid for x in ("--grid", g)), "-q"]
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)
    try:
        table = CliRunner(charset=charset).invoke(app, [*args, "-f", "table"])
        rows = CliRunner().invoke(app, [*args, "-f", "csv"])
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old
    assert table.exit_code == 0 and rows.exit_code == 0, (table.output, rows.output)
    return table.stdout_bytes.decode(charset), rows.stdout


@pytest.mark.parametrize("width", [60, 80, 120])
@pytest.mark.parametrize("charset", ["utf-8", "ascii"])
def test_the_rows_table_cuts_no_word_at_any_width(width: int, charset: str) -> None:
    """Issue 23 §5: at 80 columns a rows table of many columns ellipsized its verdict words
    ("asymptotically_stable" as "a…").  A table that does not fit its natural widths is
    laid out as a block per grid point; every word of the CSV rows is then printed whole."""
    out, rows = _sweep_table(width, charset, "remus100_autopilot.yaml", "control.gains.rudder.psi=0,0.02,0.8")
    assert max(len(line) for line in out.splitlines()) <= width
    assert "…" not in out and "..." not in out
    words = {w for line in out.splitlines() for w in line.replace(",", " ").replace("=", " ").split()}
    for row in csv.DictReader(io.StringIO(rows)):
        for key in ("verdict", "closed_loop_verdict", "dissipative_verdict", "theorem_verdict"):
            assert row[key] in words, (key, row[key], out)
        for key in ("closed_loop_growth_rate", "rudder_phase_margin"):
            if row[key]:
                assert format(float(row[key]), ".4g") in words, (key, out)
        assert "closed_loop_verdict" in words and "rudder_phase_margin" in words


def test_a_rows_table_that_fits_stays_a_table() -> None:
    out, rows = _sweep_table(80, "utf-8", "remus100.yaml", "speed=0.5,1")
    header = next(line for line in out.splitlines() if "verdict" in line)
    assert all(name in header for name in ("speed", "verdict", "growth_rate", "margin", "theorem_verdict"))
    assert len(out.splitlines()) == 7                  # title, 3 rule/header lines, 2 rows, bottom rule


def test_runs_and_repeats_of_results_match_the_definition() -> None:
    """A result column that depends only on the slower grid axes comes in runs of equal
    values, one on the faster axes repeats periodically: both are formatted once a value,
    and must still write each value of a run (NaNs of other payloads, -0.0 beside 0.0, the
    infinities) as the definition does."""
    nan_payload = struct.unpack("<d", struct.pack("<Q", 0x7FF8000000000123))[0]
    values = np.array(SPECIAL + [nan_payload, -math.nan, -0.0, 0.0])
    n = len(values)
    codes, theorems = [(-1, 0, 1, 2, 3)[i % 5] for i in range(n * 37)], [(-1, 0, 1)[i % 3] for i in range(n * 37)]
    check(make_chunk(list(np.repeat(values, 37)), codes, theorems, {}))              # runs of 37
    check(make_chunk(list(np.tile(values, 37)), codes, theorems, {}, dissipative=True))   # periodic
    runs = np.repeat(values, 37)
    runs[::5] = np.arange(len(runs[::5]))                                              # runs broken up
    check(make_chunk(list(runs), codes, theorems, {}))
