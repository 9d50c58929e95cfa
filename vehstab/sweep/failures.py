"""Which points of a sweep failed, and why: a tally kept chunk by chunk.

A point fails in one of two ways, which the command line treats differently (README, "Exit
codes"):

* **for its inputs** (``stability.results.INPUT_ERRORS``): the grid crosses the edge of the
  model -- an inertia that cannot carry the CG offset, no relative equilibrium of the
  family, a state that is not one.  The point has no verdict in any layer, its row says why
  (``error``), and the sweep's answer stands;
* **numerically**: the computation failed at a valid point -- the point's own linearisation
  or spectrum is not finite (``ERRORS[NONFINITE_RESULT_ERROR]``), the engine isolated an
  exception there, or one layer alone failed (its verdict column is null beside the ideal
  layer's verdict: ``pipeline.analysis.analyse_isolated``).  That is a failure of the tool,
  not an answer, as it is for ``analyze`` (exit 3, once every output is written).

``FailureTally.add`` looks only at failed points (one ``np.unique`` a chunk), so a clean
sweep pays nothing for it.  ``RequirementTally`` counts the points at which one of the
config's control.requirements failed (``sweep --fail-on requirement``).

Both tallies are part of a resumable sweep's state (``output.resume``): ``state()`` is what a
checkpoint saves, ``restore`` what a resumed run starts from, so that its failure lines and
exit code are those of the whole grid, not of the points after the interruption.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from vehstab.repeats import distinct_values
from vehstab.stability.protocol import Layer
from vehstab.stability.results import ERROR_LABELS, INPUT_ERRORS, NONFINITE_RESULT_ERROR
from vehstab.stability.verdicts import ERROR_CODE

COMPUTATION_FAILED = ERROR_LABELS[NONFINITE_RESULT_ERROR]          # "computation failed"


def layer_failed_label(layer: Layer) -> str:
    """The label of points at which ``layer`` alone failed."""
    return f"the {layer.name} layer's computation failed"


@dataclass
class Failure:
    """One way points failed: ``label`` (an ``ERROR_LABELS`` entry, or ``the LAYER layer's
    computation failed``, as ``boundary`` says it), whether it is ``numerical``, how many
    points, and the first of them (its flat grid index and its message)."""

    label: str
    numerical: bool
    count: int = 0
    first: int = -1
    message: str = ""

    def note(self, index: int, message: str, count: int) -> None:
        if self.first < 0 or index < self.first:
            self.first, self.message = index, message
        self.count += count


class FailureTally:
    """The failures of a sweep's points so far, by label, in the order first met."""

    def __init__(self, layers: Sequence[Layer]) -> None:
        self.layers = tuple(layers)
        self.by_label: dict[str, Failure] = {}
        self.points = 0                        # points with any failure, each counted once

    @staticmethod
    def labels(layers: Sequence[Layer]) -> dict[str, bool]:
        """Every label a tally of ``layers`` may record, and whether it is numerical."""
        known = {label: code not in INPUT_ERRORS for code, label in enumerate(ERROR_LABELS)}
        return {**known, **{layer_failed_label(layer): True for layer in layers}}

    def state(self) -> dict[str, Any]:
        """The tally as JSON data: ``points`` and each way of failing (``kinds``, in the
        order first met) with its label, numerical flag, count, first index and message."""
        return {"points": self.points, "kinds": [asdict(f) for f in self.by_label.values()]}

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue from ``state()`` of an earlier run (a checked resume state)."""
        self.points = int(state["points"])
        self.by_label = {k["label"]: Failure(k["label"], bool(k["numerical"]), int(k["count"]), int(k["first"]),
                                             k["message"]) for k in state["kinds"]}

    def _failure(self, label: str, numerical: bool) -> Failure:
        return self.by_label.setdefault(label, Failure(label, numerical))

    def add(self, chunk: Any) -> None:
        """Count the failed points of a ``sweep.engine.ChunkResult``."""
        failed_point = np.zeros(len(chunk), bool)
        if chunk.errors:
            failed_point[list(chunk.errors)] = True
            codes = chunk.error_code
            if codes is None:                  # error codes not known: count them as failed computations
                for i in sorted(chunk.errors):
                    self._failure(COMPUTATION_FAILED, True).note(chunk.start + i, chunk.errors[i], 1)
            else:
                for code in distinct_values(codes[codes >= 0]).tolist():
                    where = np.flatnonzero(codes == code)
                    first = int(where[0])
                    self._failure(ERROR_LABELS[code], code not in INPUT_ERRORS).note(
                        chunk.start + first, chunk.errors.get(first, ERROR_LABELS[code]), len(where))
        any_failure = failed_point.copy()
        for layer in self.layers:
            alone = (chunk.columns[layer.verdict_column] == ERROR_CODE) & ~failed_point
            any_failure |= alone
            if alone.any():
                where = np.flatnonzero(alone)
                label = layer_failed_label(layer)
                self._failure(label, True).note(chunk.start + int(where[0]), f"{label} (its {layer.verdict_column} "
                                                "is null; the other layers' verdicts are kept)", len(where))
        self.points += int(np.count_nonzero(any_failure))

    @property
    def failures(self) -> list[Failure]:
        return list(self.by_label.values())

    @property
    def numerical(self) -> list[Failure]:
        return [f for f in self.by_label.values() if f.numerical]


class RequirementTally:
    """The points so far at which ``requirements_passed`` is ``fail`` (a config with
    control.requirements; none without)."""

    def __init__(self) -> None:
        from vehstab.stability.closed_loop.requirements import REQUIREMENT_WORDS

        self.fail_code = next(code for code, word in REQUIREMENT_WORDS.items() if word == "fail")
        self.failed = 0

    def add(self, chunk: Any) -> None:
        column = chunk.columns.get("requirements_passed")
        if column is not None:
            self.failed += int(np.count_nonzero(column == self.fail_code))
