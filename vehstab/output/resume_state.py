"""The state of a resumable sweep, checked before anything in it is trusted.

A state is ``.NAME.resume.json`` beside a ``sweep --resume -o NAME`` (``output.resume``).
It is a file on disk, which a user may edit and a crash or a bad disk may damage, so on
``--resume`` every field is checked (``parse_state``) and so are the partial rows it points
at (``verify_partial``):

* types and ranges: ``points`` a whole number from 0 to the grid's size, ``bytes`` a whole
  number from 0, ``sha256`` 64 hexadecimal digits, ``counts`` whole numbers from 0 per
  layer and verdict word of this run (booleans are not numbers), ``requirements_failed``
  a whole number from 0 to ``points``;
* ``failures``, the failed points so far (``sweep.failures.FailureTally.state``): their
  number ``points``, from 0 to the state's ``points``, and each way of failing (``kinds``):
  a ``label`` this run can record (once each), its ``numerical`` flag as that label has
  it, a ``count`` from 1 to the failed points, the ``first`` failed point's flat index
  (below the state's ``points``) and its ``message``; the failed points no more than the
  counts' sum and no fewer than any one count, and none without a kind;
* the run: the fingerprint, the grid's size, every layer's counts adding up to ``points``;
* the partial rows: at least ``bytes`` long, their first ``bytes`` bytes ending a row,
  holding exactly ``points`` rows (and a CSV header), and hashing to ``sha256``, the
  SHA-256 the run recorded of the rows it kept.

Anything else is refused with exit 2 (``ConfigError``), saying what is wrong and that a
run without ``--resume`` starts over.
"""

from __future__ import annotations

import csv
import hashlib
import io
import os
import re
from dataclasses import dataclass
from typing import Any, BinaryIO, Collection, Mapping, Optional

from vehstab.errors import ConfigError

STATE_VERSION = 4                  # 2: counts per verdict layer; 3: a checksum of the kept rows;
#                                    4: the failed points and the points that failed requirements
# The formats that resume, and the header lines their rows start with.
HEADER_LINES = {"jsonl": 0, "csv": 1}
START_OVER = "run without --resume to start over"
_FIELDS = ("state_version", "fingerprint", "output", "points", "total", "bytes", "sha256", "counts", "failures",
           "requirements_failed", "vehstab")
_KIND_FIELDS = ("label", "numerical", "count", "first", "message")
NO_FAILURES: Mapping[str, Any] = {"points": 0, "kinds": []}       # the failures of no points
_HEX64 = re.compile(r"[0-9a-f]{64}")
_BLOCK = 1 << 20


@dataclass(frozen=True)
class ResumeState:
    """What a checked state says: the first ``points`` points' rows are the partial file's
    first ``bytes`` bytes, whose SHA-256 is ``sha256``; ``counts`` tallies their verdicts,
    ``failures`` their failed points (``FailureTally.state``) and ``requirements_failed``
    the points at which a control requirement failed."""

    points: int
    bytes: int
    sha256: str
    counts: dict[str, dict[str, int]]
    failures: dict[str, Any]
    requirements_failed: int


def _whole(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


class StateCheck:
    """Refusals of one state file, all in the same words."""

    def __init__(self, state_path: str, partial: str) -> None:
        self.state_path, self.partial = state_path, partial

    def damaged(self, what: str) -> ConfigError:
        return ConfigError(f"--resume: the state of the interrupted run {self.state_path!r} is damaged: {what}, so "
                           f"the run cannot be continued; expected the state vehstab wrote, or {START_OVER}")

    def changed_rows(self, what: str) -> ConfigError:
        return ConfigError(f"--resume: the partial rows {self.partial!r} do not match the state "
                           f"{self.state_path!r}: {what}, so they cannot be continued; expected them untouched, or "
                           f"{START_OVER}")

    def whole(self, state: Mapping[str, Any], key: str, high: Optional[int] = None) -> int:
        value = state[key]
        top = "" if high is None else f" to {high:,}"
        if not _whole(value) or value < 0 or (high is not None and value > high):
            raise self.damaged(f"{key!r} must be a whole number from 0{top} (got {value!r})")
        return int(value)


def check_fields(state: Mapping[str, Any], check: StateCheck) -> None:
    """The fields a state must have, of the types vehstab writes (before the fingerprint
    is compared, so that a refusal never trips over a damaged number)."""
    missing = [k for k in _FIELDS if k not in state]
    if missing:
        raise check.damaged(f"it has no {missing[0]!r}")
    unknown = sorted(set(state) - set(_FIELDS))
    if unknown:
        raise check.damaged(f"it has an unknown key {unknown[0]!r}")
    for key in ("fingerprint", "output", "vehstab"):
        if not isinstance(state[key], str):
            raise check.damaged(f"{key!r} must be a string (got {state[key]!r})")
    for key in ("points", "total", "bytes"):
        check.whole(state, key)
    if not isinstance(state["sha256"], str) or not _HEX64.fullmatch(state["sha256"]):
        raise check.damaged(f"'sha256' must be 64 hexadecimal digits (got {state['sha256']!r})")


def parse_state(state: Mapping[str, Any], check: StateCheck, total: int,
                words: Optional[Mapping[str, Collection[str]]],
                labels: Optional[Mapping[str, bool]] = None) -> ResumeState:
    """A state of this run (fingerprint already compared) as a ``ResumeState``: the grid's
    size, ``points`` within it, the counts of ``words`` (layer -> its verdict words;
    None: not checked) adding up to ``points`` in every layer, and failures of ``labels``
    (label -> whether it is numerical; None: not checked) among those points."""
    if state["total"] != total:
        raise check.damaged(f"'total' is {state['total']:,}, but the grid has {total:,} points")
    points = check.whole(state, "points", total)
    counts = _counts(state["counts"], check, points, words)
    failures = _failures(state["failures"], check, points, labels)
    return ResumeState(points, check.whole(state, "bytes"), state["sha256"], counts, failures,
                       check.whole(state, "requirements_failed", points))


def _counts(counts: Any, check: StateCheck, points: int,
            words: Optional[Mapping[str, Collection[str]]]) -> dict[str, dict[str, int]]:
    if not isinstance(counts, dict) or not all(isinstance(t, dict) for t in counts.values()):
        raise check.damaged(f"'counts' must map each layer to its verdict counts (got {counts!r})")
    for layer, tally in counts.items():
        if words is not None and layer not in words:
            raise check.damaged(f"'counts' has a layer {layer!r} this run does not have")
        for word, n in tally.items():
            if words is not None and word not in words[layer]:
                raise check.damaged(f"'counts' of {layer} has a verdict {word!r} that layer does not have")
            if not _whole(n) or n < 0:
                raise check.damaged(f"'counts' of {layer} {word} must be a whole number from 0 (got {n!r})")
        if sum(tally.values()) != points:
            raise check.damaged(f"the counts of {layer} add up to {sum(tally.values()):,}, not to the "
                                f"{points:,} points done")
    if points and words is not None and set(counts) != set(words):
        raise check.damaged(f"'counts' has no layer {sorted(set(words) - set(counts))[0]!r}")
    return {layer: dict(tally) for layer, tally in counts.items()}


def _failures(failures: Any, check: StateCheck, points: int,
              labels: Optional[Mapping[str, bool]]) -> dict[str, Any]:
    if not isinstance(failures, dict) or set(failures) != {"points", "kinds"} or not isinstance(failures["kinds"], list):
        raise check.damaged(f"'failures' must hold the failed 'points' and the list of their 'kinds' (got "
                            f"{failures!r})")
    failed = failures["points"]
    if not _whole(failed) or failed < 0 or failed > points:
        raise check.damaged(f"'failures' 'points' must be a whole number from 0 to the {points:,} points done "
                            f"(got {failed!r})")
    kinds, seen = failures["kinds"], set()
    for kind in kinds:
        if not isinstance(kind, dict) or set(kind) != set(_KIND_FIELDS):
            raise check.damaged(f"each of the 'failures' 'kinds' must hold {', '.join(map(repr, _KIND_FIELDS))} "
                                f"(got {kind!r})")
        label = kind["label"]
        if not isinstance(label, str) or (labels is not None and label not in labels):
            raise check.damaged(f"'failures' has a label {label!r} this run does not have")
        if label in seen:
            raise check.damaged(f"'failures' has the label {label!r} twice")
        seen.add(label)
        numerical = labels[label] if labels is not None else kind["numerical"]
        if not isinstance(kind["numerical"], bool) or kind["numerical"] != numerical:
            raise check.damaged(f"'failures' of {label!r}: 'numerical' must be {str(numerical).lower()} (got "
                                f"{kind['numerical']!r})")
        count, first = kind["count"], kind["first"]
        if not _whole(count) or not 1 <= count <= failed:
            raise check.damaged(f"'failures' of {label!r}: 'count' must be a whole number from 1 to the {failed:,} "
                                f"failed points (got {count!r})")
        if not _whole(first) or not 0 <= first < points:
            raise check.damaged(f"'failures' of {label!r}: 'first' must be the index of one of the {points:,} "
                                f"points done (got {first!r})")
        if not isinstance(kind["message"], str):
            raise check.damaged(f"'failures' of {label!r}: 'message' must be a string (got {kind['message']!r})")
    if failed > sum(kind["count"] for kind in kinds):
        raise check.damaged(f"'failures' counts {failed:,} failed points, more than its kinds hold "
                            f"({sum(kind['count'] for kind in kinds):,})")
    return {"points": failed, "kinds": [dict(kind) for kind in kinds]}


class _Prefix(io.RawIOBase):
    """The first ``size`` bytes of a binary file, hashed (SHA-256) as they are read."""

    def __init__(self, source: BinaryIO, size: int) -> None:
        self.source, self.left = source, size
        self.digest = hashlib.sha256()
        self.last = b""

    def readable(self) -> bool:
        return True

    def readinto(self, buffer: Any) -> int:
        data = self.source.read(min(len(buffer), self.left, _BLOCK))
        n = len(data)
        buffer[:n] = data
        self.left -= n
        self.digest.update(data)
        if data:
            self.last = data[-1:]
        return n


def _rows(prefix: _Prefix, form: str) -> int:
    """The records in the prefix: lines for JSONL, CSV records (a quoted field may hold a
    newline) for CSV."""
    if form == "csv":
        return sum(1 for _ in csv.reader(io.TextIOWrapper(io.BufferedReader(prefix), encoding="utf-8",
                                                          errors="replace", newline="")))
    lines = 0
    while True:
        block = prefix.read(_BLOCK)
        if not block:
            return lines
        lines += block.count(b"\n")


def verify_partial(state: ResumeState, form: str, check: StateCheck) -> Any:
    """Check the partial rows (``check.partial``) against ``state``: long enough, their
    first ``state.bytes`` bytes ending a row, holding ``state.points`` rows and hashing to
    ``state.sha256``.  Returns the (hashlib) hash of those bytes, for the run to go on from."""
    try:
        with open(check.partial, "rb") as source:
            size = os.fstat(source.fileno()).st_size
            if size < state.bytes:
                raise check.changed_rows(f"they hold {size:,} bytes, fewer than the {state.bytes:,} the state "
                                         "records")
            prefix = _Prefix(source, state.bytes)
            rows = _rows(prefix, form) - HEADER_LINES[form]
    except OSError as exc:
        raise check.changed_rows(f"they cannot be read ({exc.strerror or exc})") from None
    if prefix.digest.hexdigest() != state.sha256:
        raise check.changed_rows(f"their first {state.bytes:,} bytes are not the ones the run kept (their "
                                 "SHA-256 differs from the state's)")
    if state.bytes and prefix.last != b"\n" or rows != state.points:
        raise check.changed_rows(f"their first {state.bytes:,} bytes hold {max(rows, 0):,} complete rows, not the "
                                 f"{state.points:,} points the state records")
    return prefix.digest
