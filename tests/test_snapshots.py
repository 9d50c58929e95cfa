"""Every output of the snapshot corpus (``tests/snapshot_cases.py``) is unchanged.

Words, keys and orders must be the same; numbers are compared at the accuracy they carry
(``tests/comparison.py``): JSON documents by structure, at the spectral floor of each
result, and text, CSV and JSONL rows by their words with numbers at a floor set by the
largest number printed.  So a machine whose BLAS kernel rounds differently still passes,
while a changed verdict, column, note, order or digit that a user reads does not.  On the
machine that wrote the snapshots the outputs are byte-identical, which
``VEHSTAB_SNAPSHOT_EXACT=1`` asserts.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from comparison import assert_document_close, assert_text_close
from shared_solves import share_solves
from snapshot_cases import CASES, SNAPSHOTS, snapshot_text


def assert_same_output(actual: str, expected: str, name: str, exact: bool = False) -> None:
    if actual == expected or exact:
        assert actual == expected, f"{name}: output differs from tests/snapshots/{name}"
        return
    head_a, _, body_a = actual.partition("\n")
    head_e, _, body_e = expected.partition("\n")
    assert head_a == head_e, f"{name}: {head_a} != {head_e}"          # the exit code
    if name.endswith(".json") and not name.endswith(".nc.json") and body_e.strip():   # netCDF: values by repr
        try:
            parsed = json.loads(body_a)
        except json.JSONDecodeError:
            raise AssertionError(f"{name}: the output is not JSON") from None
        assert_document_close(parsed, json.loads(body_e), name)
    else:
        assert_text_close(body_a, body_e, name)


# A boundary case is written in three formats from one solve: the three are one test, which
# runs the command once per format (arguments, config, writer and exit code each time) but
# computes each solve once (tests/shared_solves.py).
BOUNDARY_FORMATS = ("table", "json", "csv")
BOUNDARY_CASES = sorted({n.rsplit(".", 1)[0] for n in CASES if n.startswith("boundary-")})
assert all(f"{case}.{fmt}" in CASES for case in BOUNDARY_CASES for fmt in BOUNDARY_FORMATS)


def _check(name: str, tmp_path: Path) -> None:
    expected = (SNAPSHOTS / name).read_text()
    assert_same_output(snapshot_text(name, tmp_path), expected, name,
                       exact=bool(os.environ.get("VEHSTAB_SNAPSHOT_EXACT")))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(n for n in CASES if not n.startswith("boundary-")))
def test_snapshot(name: str, tmp_path: Path) -> None:
    _check(name, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("case", BOUNDARY_CASES)
def test_boundary_snapshots(case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``{case}.table``, ``.json`` and ``.csv``, each compared as test_snapshot compares it."""
    repeats = share_solves(monkeypatch)
    failures = []
    for fmt in BOUNDARY_FORMATS:
        try:
            _check(f"{case}.{fmt}", tmp_path)
        except AssertionError as exc:
            failures.append(str(exc))
    assert not failures, "\n".join(failures)
    n = len(repeats) // len(BOUNDARY_FORMATS)
    assert n and repeats == [False] * n + [True] * (len(repeats) - n)      # solved once per equilibrium


def test_every_snapshot_has_a_case() -> None:
    assert sorted(p.name for p in SNAPSHOTS.iterdir()) == sorted(CASES)


def test_comparison_can_fail() -> None:
    """A changed word, number or order is caught; a last-bit difference is not."""
    assert_same_output("exit 0\ngrowth 1.0000000000000002 1/s", "exit 0\ngrowth 1.0 1/s", "x")
    assert_same_output("exit 0\n| 1 | 1e-15 |", "exit 0\n| 1 |     0 |", "x")             # round-off at scale 1
    with pytest.raises(AssertionError):
        assert_same_output("exit 0\n| 1 | 1e-11 |", "exit 0\n| 1 |     0 |", "x")
    with pytest.raises(AssertionError):
        assert_same_output("exit 0\ngrowth 1.000001 1/s", "exit 0\ngrowth 1.0 1/s", "x")
    with pytest.raises(AssertionError):
        assert_same_output("exit 0\nunstable 1.0", "exit 0\ninconclusive 1.0", "x")
    with pytest.raises(AssertionError):
        assert_same_output("exit 1\nunstable 1.0", "exit 0\nunstable 1.0", "x")
    doc = {"eigenvalues": [[1e-3, 0.0], [0.0, 5.0], [0.0, -5.0]], "growth_rate": 1e-3}
    moved = {"eigenvalues": [[1e-3 * (1 + 1e-6), 0.0], [4e-16, 5.0], [4e-16, -5.0]], "growth_rate": 1e-3}
    assert_same_output("exit 0\n" + json.dumps(doc | {"growth_rate": 1e-3 + 1e-16}), "exit 0\n" + json.dumps(doc), "x.json")
    with pytest.raises(AssertionError):                      # a growth rate moved by 1e-6 relative
        assert_same_output("exit 0\n" + json.dumps(moved), "exit 0\n" + json.dumps(doc), "x.json")
    swapped = doc | {"eigenvalues": [doc["eigenvalues"][i] for i in (0, 2, 1)]}
    with pytest.raises(AssertionError):                      # a swapped pair
        assert_same_output("exit 0\n" + json.dumps(swapped), "exit 0\n" + json.dumps(doc), "x.json")
