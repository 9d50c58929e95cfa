"""Closed-form cross-checks: one protocol for Leonard's theorems and the Routh-Hurwitz forms.

A ``ClosedForm`` is an id, its conditions ``lhs > rhs`` (each with an id, a display text and
a role) and a batched ``check`` that says where the form's hypotheses hold and evaluates
both sides.  ``decide`` turns the sides into the verdict the form implies, in the codes of
the layer's ``DecisionTable``; ``ClosedFormResult`` holds a batch of them.  Notes, plots and
``vehstab boundary`` find a condition by its id, never by its text.

Roles (what a condition proves, docs/physics.md "Leonard's theorems"):

* ``both``: holding proves stability and failing proves instability;
* ``sufficient``: holding proves stability, failing proves nothing (Theorem 3's
  energy-Casimir condition);
* ``necessary``: failing proves instability, holding proves nothing (Theorem 3's
  spectral condition).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.stability.verdicts import ERROR_CODE, DecisionTable, Verdict

Array = NDArray[np.float64]
ROLES = ("both", "sufficient", "necessary")


@dataclass(frozen=True)
class Condition:
    """One condition lhs > rhs of a closed form: its id, display text and role."""

    id: str
    expr: str
    role: str = "both"


@dataclass(frozen=True)
class ClosedFormCheck:
    """A closed form evaluated on N points: where it applies, and each condition's sides.

    ``scale`` (N, c) is the natural size of each condition's terms (same units as lhs): an
    equality is |lhs - rhs| <= rtol * max(|lhs|, |rhs|, scale), so that a side that is
    exactly 0 (m g l at cg_offset 1e-15, a sphere's mass difference) still compares on a
    physical scale.
    """

    applies: NDArray[np.bool_]            # (N,)
    lhs: Array                            # (N, c)
    rhs: Array                            # (N, c)
    scale: Array                          # (N, c)


@dataclass(frozen=True)
class ClosedForm:
    """A registered closed form.

    ``stable`` is the verdict that all its stability conditions holding proves; ``default``
    the verdict where nothing is proven either way (Leonard's theorems: spectrally stable,
    when only a sufficient condition fails; Routh-Hurwitz: inconclusive).
    """

    id: str
    conditions: tuple[Condition, ...]
    check: Callable[..., ClosedFormCheck]
    stable: Verdict
    default: Verdict = Verdict.INCONCLUSIVE

    def condition(self, condition_id: str) -> int:
        """The index of the condition called ``condition_id``."""
        return [c.id for c in self.conditions].index(condition_id)


def decide(form: ClosedForm, check: ClosedFormCheck, rtol: float,
           table: DecisionTable) -> tuple[NDArray[np.int8], NDArray[np.bool_]]:
    """Verdict codes the form implies (meaningful where it applies) and, per condition,
    whether it holds strictly.

    A condition that may prove instability and fails strictly: unstable; else every
    condition that may prove stability holds strictly: ``form.stable``; else an equality:
    inconclusive; else ``form.default``.
    """
    size = np.maximum(np.maximum(np.abs(check.lhs), np.abs(check.rhs)), np.abs(check.scale))
    with np.errstate(invalid="ignore"):
        equal = np.abs(check.lhs - check.rhs) <= rtol * size
        holds = (check.lhs > check.rhs) & ~equal
        fails = (check.lhs < check.rhs) & ~equal
    roles = np.array([c.role for c in form.conditions])
    proves_stable = np.isin(roles, ("both", "sufficient"))
    proves_unstable = np.isin(roles, ("both", "necessary"))
    codes = table.full(check.applies.shape[0], form.default)
    codes[np.any(equal, axis=-1)] = table.inconclusive
    codes[np.all(holds[..., proves_stable], axis=-1)] = table.code(form.stable)
    codes[np.any(fails[..., proves_unstable], axis=-1)] = table.unstable
    return codes, holds


@dataclass
class ClosedFormResult:
    """The closed form that applies at each of N points, and what it says.

    ``index`` points into ``forms`` (-1: none applies); ``lhs``, ``rhs`` and ``holds`` are
    (N, c), NaN-padded beyond the form's conditions; ``verdict`` holds the layer's codes
    (``ERROR_CODE`` where no form applies).
    """

    forms: tuple[ClosedForm, ...]
    index: NDArray[np.int64]
    lhs: Array
    rhs: Array
    holds: NDArray[np.bool_]
    verdict: NDArray[np.int8]

    @classmethod
    def empty(cls, forms: tuple[ClosedForm, ...], n: int) -> "ClosedFormResult":
        c = max((len(f.conditions) for f in forms), default=0)
        return cls(forms, np.full(n, -1, np.int64), np.full((n, c), np.nan), np.full((n, c), np.nan),
                   np.zeros((n, c), bool), np.full(n, ERROR_CODE, np.int8))

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(f.id for f in self.forms)

    def form(self, i: int) -> ClosedForm | None:
        """The form that applies at point i, or None."""
        k = int(self.index[i])
        return self.forms[k] if k >= 0 else None

    def record(self, k: int, check: ClosedFormCheck, codes: NDArray[np.int8], holds: NDArray[np.bool_],
               select: NDArray[np.bool_], where: NDArray[np.intp] | None = None) -> None:
        """Store form k's evaluation at the points ``select`` of ``check`` (at rows ``where``
        of this result, when the check ran on a subset of its points)."""
        c = check.lhs.shape[-1]
        rows = np.flatnonzero(select) if where is None else where[select]
        self.index[rows] = k
        self.lhs[rows, :c], self.rhs[rows, :c] = check.lhs[select], check.rhs[select]
        self.holds[rows, :c], self.verdict[rows] = holds[select], codes[select]

    def forget(self, mask: NDArray[np.bool_]) -> None:
        """No closed form at the points of ``mask`` (points that failed)."""
        self.index[mask] = -1
        self.verdict[mask] = ERROR_CODE

    def take(self, index: NDArray[np.intp]) -> "ClosedFormResult":
        return ClosedFormResult(self.forms, self.index[index], self.lhs[index], self.rhs[index], self.holds[index],
                                self.verdict[index])
