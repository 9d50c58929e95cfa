"""Comparing an output with its golden copy at the accuracy the output carries.

A golden file is written on one machine; another BLAS kernel rounds differently, so a
number is compared at the accuracy it was computed to, never more tightly (a golden that
only one kernel reproduces is a flaky test) and never so loosely that a real change passes:

* Words, keys, list lengths and orders are compared exactly.  Eigenvalue lists are in the
  canonical order of ``vehstab.stability.spectrum.canonical_order``, so a swapped pair or
  mode fails.
* A number is equal when within ``REL_TOL`` (1e-9) of the golden one relative, or within
  an absolute floor set by the scale of what it was computed from:

  - inside an object with an eigenvalue list (a result, a layer's block), ``SPECTRAL_RTOL``
    (1e-11) times its spectral scale S, the largest |lambda| of that list.  An eigenvalue of a
    matrix of norm ~S carries round-off ~eps S kappa; a real part that is zero in exact
    arithmetic (an on-axis mode of a Hamiltonian spectrum) comes out anywhere in
    +-1e-14 S, so comparing it relatively would test the last bits of round-off.
    1e-11 S leaves a factor ~50 for the condition numbers of the example spectra and
    still fails a growth rate of 1e-3 S moved by 1e-6 relative (1e-9 S).
  - elsewhere (text, sweep rows, a boundary document), ``TEXT_RTOL`` (1e-12) times the
    largest number the golden prints (the problem's scale: a grid value, a frequency, a
    threshold): there is no spectrum to take the scale from, so the printed scale stands
    for S.

An example: the oblate broadside-spinning motion's on-axis real parts are 0.0,
4.4e-16 and -4.5e-16 under three OpenBLAS kernels, with S = 7.95 1/s; the floor is 8e-11.
"""

from __future__ import annotations

import math
import re
from typing import Any

REL_TOL = 1e-9
SPECTRAL_RTOL = 1e-11
TEXT_RTOL = 1e-12
IGNORED_KEYS = frozenset({"vehstab_version", "source"})   # the machine's or the path's, not physics

_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
_SPACE = re.compile(r"[ \t]+")


def spectral_floor(node: dict) -> float | None:
    """SPECTRAL_RTOL times the largest |lambda| of ``node``'s own eigenvalue list, or None."""
    pairs = node.get("eigenvalues")
    if isinstance(pairs, list):
        sizes = [math.hypot(*z) for z in pairs if isinstance(z, list) and None not in z]
        if sizes:
            return SPECTRAL_RTOL * max(sizes)
    return None


def _largest_number(node: Any) -> float:
    if isinstance(node, dict):
        return max((_largest_number(v) for v in node.values()), default=0.0)
    if isinstance(node, list):
        return max((_largest_number(v) for v in node), default=0.0)
    if isinstance(node, (int, float)) and not isinstance(node, bool) and math.isfinite(node):
        return abs(float(node))
    return 0.0


def assert_document_close(actual: Any, expected: Any, path: str = "", floor: float | None = None) -> None:
    """``actual`` equals ``expected`` (parsed JSON) at the accuracy of the module doc: inside
    an object with an eigenvalue list at that list's spectral floor, elsewhere at the text
    rule with the document's largest number for the scale."""
    if floor is None:
        floor = TEXT_RTOL * _largest_number(expected)
    if isinstance(expected, dict):
        assert isinstance(actual, dict), f"{path}: {actual!r} is not an object"
        assert set(actual) == set(expected), f"{path}: keys differ: {sorted(set(actual) ^ set(expected))}"
        inner = spectral_floor(expected)
        for key in expected:
            if key not in IGNORED_KEYS:
                assert_document_close(actual[key], expected[key], f"{path}.{key}", floor if inner is None else inner)
    elif isinstance(expected, list):
        assert isinstance(actual, list), f"{path}: {actual!r} is not a list"
        assert len(actual) == len(expected), f"{path}: length {len(actual)} != {len(expected)}"
        for i, (a, e) in enumerate(zip(actual, expected)):
            assert_document_close(a, e, f"{path}[{i}]", floor)
    elif isinstance(expected, float) and isinstance(actual, (int, float)) and not isinstance(actual, bool):
        assert math.isclose(actual, expected, rel_tol=REL_TOL, abs_tol=floor), \
            f"{path}: {actual!r} != {expected!r} (absolute floor {floor:.3g})"
    else:
        assert type(actual) is type(expected) and actual == expected, f"{path}: {actual!r} != {expected!r}"


def _tokens(text: str) -> tuple[list[str], list[str]]:
    """The text with every number replaced by a marker and runs of blanks by one blank
    (a table's padding follows the widths of its numbers), and the numbers."""
    return [_SPACE.sub(" ", part) for part in _NUMBER.split(text)], _NUMBER.findall(text)


def assert_text_close(actual: str, expected: str, name: str) -> None:
    """``actual`` has ``expected``'s words and its numbers at the accuracy of the module doc."""
    if actual == expected:
        return
    text_a, nums_a = _tokens(actual)
    text_e, nums_e = _tokens(expected)
    assert text_a == text_e, f"{name}: the text differs"
    values = [abs(float(e)) for e in nums_e]
    floor = TEXT_RTOL * max((v for v in values if math.isfinite(v)), default=0.0)
    for a, e in zip(nums_a, nums_e):
        if a != e:
            assert math.isclose(float(a), float(e), rel_tol=REL_TOL, abs_tol=floor), f"{name}: {a} != {e}"
