"""Every output of the snapshot corpus (``tests/snapshot_cases.py``) is unchanged.

The text must be the same; numbers are compared to 1e-10 relative (1e-13 absolute), so a
machine whose LAPACK rounds the last bit differently still passes, while a changed
verdict, column, note or digit that a user reads does not.  On the machine that wrote the
snapshots the outputs are byte-identical, which ``VEHSTAB_SNAPSHOT_EXACT=1`` asserts.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import pytest

from snapshot_cases import CASES, SNAPSHOTS, snapshot_text

_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def _tokens(text: str) -> tuple[list[str], list[str]]:
    """The text with every number replaced by a marker, and the numbers."""
    return _NUMBER.split(text), _NUMBER.findall(text)


def assert_same_output(actual: str, expected: str, name: str, exact: bool = False) -> None:
    if actual == expected or exact:
        assert actual == expected, f"{name}: output differs from tests/snapshots/{name}"
        return
    text_a, nums_a = _tokens(actual)
    text_e, nums_e = _tokens(expected)
    assert text_a == text_e, f"{name}: the text differs from tests/snapshots/{name}"
    for a, e in zip(nums_a, nums_e):
        if a != e:
            assert math.isclose(float(a), float(e), rel_tol=1e-10, abs_tol=1e-13), f"{name}: {a} != {e}"


@pytest.mark.parametrize("name", sorted(CASES))
def test_snapshot(name: str, tmp_path: Path) -> None:
    expected = (SNAPSHOTS / name).read_text()
    assert_same_output(snapshot_text(name, tmp_path), expected, name,
                       exact=bool(os.environ.get("VEHSTAB_SNAPSHOT_EXACT")))


def test_every_snapshot_has_a_case() -> None:
    assert sorted(p.name for p in SNAPSHOTS.iterdir()) == sorted(CASES)


def test_comparison_can_fail() -> None:
    """A changed word or number is caught; a last-bit difference is not."""
    assert_same_output("growth 1.0000000000000002 1/s", "growth 1.0 1/s", "x")
    with pytest.raises(AssertionError):
        assert_same_output("growth 1.1 1/s", "growth 1.0 1/s", "x")
    with pytest.raises(AssertionError):
        assert_same_output("unstable 1.0", "inconclusive 1.0", "x")
