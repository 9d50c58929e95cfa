"""The verdict words of every layer, and the decision-table protocol each layer instantiates.

A *verdict layer* (``stability.layers``) answers one question about a steady motion:
the ideal fluid's (Leonard's model: Lyapunov or spectral stability), the forced system's
(damping, fins and thrust: asymptotic stability), or the closed loop's.  Each layer reaches
a subset of one vocabulary, ``Verdict``, listed in its ``DecisionTable``, and records its
verdicts in arrays as integer codes.  There is one code table for every layer
(``VERDICT_CODES``; ``ERROR_CODE`` for a point that failed), so a code means the same
verdict wherever it is read.  docs/physics.md, "Stability and the verdicts", says what
each word proves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.repeats import distinct_values


class Verdict(str, Enum):
    """What vehstab concludes about a steady motion (docs/physics.md, "Stability and the verdicts").

    * ``lyapunov_stable``: an energy-Casimir certificate exists (a definite restricted
      Hessian), which proves Lyapunov stability in the reduced space;
    * ``spectrally_stable``: every eigenvalue lies on the imaginary axis (within
      tolerance) but no certificate was found; this does not prove Lyapunov stability;
    * ``asymptotically_stable``: every eigenvalue of a forced (damped) linearisation has a
      negative real part beyond tolerance: a local, exponential, nonlinear result
      (Lyapunov's indirect method);
    * ``unstable``: an eigenvalue has a positive real part beyond tolerance; spectral
      instability implies Lyapunov instability;
    * ``inconclusive``: the numbers cannot decide: a boundary case, where the margin and
      the largest real part both vanish within tolerance, or a mode nothing damps.
    """

    LYAPUNOV_STABLE = "lyapunov_stable"
    SPECTRALLY_STABLE = "spectrally_stable"
    ASYMPTOTICALLY_STABLE = "asymptotically_stable"
    UNSTABLE = "unstable"
    INCONCLUSIVE = "inconclusive"

    @property
    def code(self) -> int:
        """The integer code of this verdict in arrays, sweep grids and netCDF files, the same
        in every layer (``VERDICT_CODES``: unstable 0, inconclusive 1, spectrally_stable 2,
        lyapunov_stable 3, asymptotically_stable 4)."""
        return VERDICT_CODES[self]

    @classmethod
    def from_code(cls, code: object) -> "Verdict | None":
        """The verdict of an integer code of any layer; None for ``ERROR_CODE`` (-1, a point
        that failed).  ``df["verdict"].map(Verdict.from_code)`` decodes a column of codes."""
        return verdict_of(int(code))  # type: ignore[arg-type]


ERROR_CODE = -1                # a point whose computation failed, in every layer
# The integer code of each verdict, in every layer (arrays, sweep grids, netCDF flags).
VERDICT_CODES: dict[Verdict, int] = {Verdict.UNSTABLE: 0, Verdict.INCONCLUSIVE: 1, Verdict.SPECTRALLY_STABLE: 2,
                                     Verdict.LYAPUNOV_STABLE: 3, Verdict.ASYMPTOTICALLY_STABLE: 4}
VERDICT_BY_CODE: dict[int, Verdict] = {code: v for v, code in VERDICT_CODES.items()}


def verdict_of(code: int) -> Verdict | None:
    """The verdict of an integer code (``VERDICT_CODES``); None for ``ERROR_CODE``."""
    return None if int(code) == ERROR_CODE else VERDICT_BY_CODE[int(code)]


@dataclass(frozen=True)
class DecisionTable:
    """The verdicts one layer can reach, worst first, with their codes (``VERDICT_CODES``).

    ``ERROR_CODE`` marks a failed point.  Arrays of codes are what a batch carries (no
    per-point Python objects); ``verdict`` decodes one.
    """

    layer: str
    verdicts: tuple[Verdict, ...]
    codes: dict[Verdict, int] = field(init=False, repr=False)
    by_code: dict[int, Verdict] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "codes", {v: VERDICT_CODES[v] for v in self.verdicts})
        object.__setattr__(self, "by_code", {VERDICT_CODES[v]: v for v in self.verdicts})

    def code(self, verdict: Verdict) -> int:
        return self.codes[verdict]

    def verdict(self, code: int) -> Verdict | None:
        """The verdict of ``code``; None for ``ERROR_CODE``."""
        return None if int(code) == ERROR_CODE else self.by_code[int(code)]

    def names(self, codes: NDArray[np.integer]) -> list[str | None]:
        """The verdict words of an array of codes (None where a point failed)."""
        table = {c: (None if c == ERROR_CODE else self.by_code[c].value) for c in distinct_values(codes).tolist()}
        return [table[c] for c in np.asarray(codes).tolist()]

    @property
    def words(self) -> dict[int, str]:
        """Code -> verdict word, for writers."""
        return {code: v.value for code, v in self.by_code.items()}

    @property
    def unstable(self) -> int:
        return self.codes[Verdict.UNSTABLE]

    @property
    def inconclusive(self) -> int:
        return self.codes[Verdict.INCONCLUSIVE]

    def full(self, n: int, verdict: Verdict | None = None) -> NDArray[np.int8]:
        """An (n,) code array filled with ``verdict`` (None: ``ERROR_CODE``)."""
        return np.full(n, ERROR_CODE if verdict is None else self.codes[verdict], dtype=np.int8)


def flag_attrs(variable: str, flags: list[int], meanings: list[str]) -> dict[str, Any]:
    """CF flag attributes of an integer-coded variable: ``flag_values``, the space-separated
    ``flag_meanings`` and a readable ``legend`` ("-1: error, 0: unstable, ...")."""
    legend = ", ".join(f"{f}: {m}" for f, m in zip(flags, meanings))
    return {"long_name": variable, "flag_values": np.array(flags, dtype=np.int8),
            "flag_meanings": " ".join(m.replace(" ", "_") for m in meanings), "legend": legend}
