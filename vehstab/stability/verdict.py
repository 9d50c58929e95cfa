"""Verdicts, their integer codes, and the named tolerances that decide them."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.integrals import SYMMETRY_RTOL


class Verdict(str, Enum):
    """What vehstab concludes about a relative equilibrium (physics.md, "Stability").

    * ``lyapunov_stable``: an energy-Casimir certificate exists (a definite restricted
      Hessian), which proves Lyapunov stability in the reduced space.
    * ``spectrally_stable``: every eigenvalue lies on the imaginary axis (within
      tolerance) but no certificate was found; this does not prove Lyapunov stability.
    * ``unstable``: an eigenvalue has a positive real part beyond tolerance; spectral
      instability implies Lyapunov instability.
    * ``inconclusive``: a boundary case, where the best definiteness margin and the
      largest real part both vanish within tolerance (e.g. the paper's equality cases).
    """

    LYAPUNOV_STABLE = "lyapunov_stable"
    SPECTRALLY_STABLE = "spectrally_stable"
    UNSTABLE = "unstable"
    INCONCLUSIVE = "inconclusive"


# Integer codes for arrays and gridded output, ordered from worst to best; -1 marks a
# point whose computation failed.
VERDICT_CODES: dict[Verdict, int] = {
    Verdict.UNSTABLE: 0,
    Verdict.INCONCLUSIVE: 1,
    Verdict.SPECTRALLY_STABLE: 2,
    Verdict.LYAPUNOV_STABLE: 3,
}
ERROR_CODE = -1
VERDICT_BY_CODE: dict[int, Verdict] = {code: v for v, code in VERDICT_CODES.items()}


@dataclass(frozen=True)
class Tolerances:
    """Named, problem-scaled tolerances; every result reports the values it used.

    Attributes
    ----------
    growth_rtol
        An eigenvalue counts as unstable when Re(lambda) > growth_rtol * ||L||_F, where L
        is the linearisation restricted to the conserved-quantity level set, in scaled
        coordinates (1/s).  1e-6 sits above the ~1e-8 error of a defective (Jordan)
        eigenvalue at a boundary and far below the sqrt growth just past one.  A simple,
        well-conditioned eigenvalue below it still counts when its real part exceeds
        ``spectrum.CONDITIONED_RTOL`` kappa ||L||_F (``spectrum.conditioned_growth_tol``).
    margin_tol
        The energy-Casimir margin (smallest eigenvalue of the restricted Hessian over the
        Hessian's scale, dimensionless) certifies definiteness when above this, and
        |margin| below it is a boundary.  The margin is computed to ~1e-15; at a relative
        distance 1e-6 from a theorem's boundary it is ~1e-9, well clear of 1e-10.
    rank_tol
        Singular values of the scaled gradient matrix of the conserved quantities below
        this count as zero (dependent gradients, nongeneric points).
    span_rtol
        grad H counts as lying in the span of the conserved gradients when the
        least-squares residual is at most span_rtol * |grad H| (scaled).
    residual_rtol
        A built state is a relative equilibrium when |mu_dot| * tau is at most
        residual_rtol * (1 + |mu|^2) in scaled coordinates.
    symmetry_rtol
        Relative difference under which m_j = m_k and I_j = I_k count as equal when
        detecting axes of symmetry (and the extra integral Pi_i).
    theorem_rtol
        A closed-form condition lhs > rhs is an equality (boundary) when
        |lhs - rhs| <= theorem_rtol * max(|lhs|, |rhs|).
    """

    growth_rtol: float = 1e-6
    margin_tol: float = 1e-10
    rank_tol: float = 1e-9
    span_rtol: float = 1e-8
    residual_rtol: float = 1e-10
    symmetry_rtol: float = SYMMETRY_RTOL
    theorem_rtol: float = 1e-9

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def decide(growth: NDArray[np.float64], growth_tol: NDArray[np.float64], margin: NDArray[np.float64],
           margin_tol: float) -> NDArray[np.int8]:
    """Verdict codes from the largest real part and the energy-Casimir margin.

    A NaN margin means no certificate could be attempted (grad H outside the span of the
    conserved gradients); such a point is at best spectrally stable.
    """
    unstable = growth > growth_tol
    certified = margin > margin_tol
    boundary = np.abs(margin) <= margin_tol
    codes = np.full(growth.shape, VERDICT_CODES[Verdict.SPECTRALLY_STABLE], dtype=np.int8)
    codes[boundary] = VERDICT_CODES[Verdict.INCONCLUSIVE]
    codes[certified] = VERDICT_CODES[Verdict.LYAPUNOV_STABLE]
    codes[unstable] = VERDICT_CODES[Verdict.UNSTABLE]
    return codes
