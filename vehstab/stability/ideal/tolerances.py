"""The named tolerances of the ideal layer (``layer``), with the reasons for their defaults."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from vehstab.physics.checks import check_tolerances
from vehstab.physics.integrals import SYMMETRY_RTOL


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

    Raises
    ------
    ModelError
        A tolerance that is not a number in (0, 1), naming it.
    """

    growth_rtol: float = 1e-6
    margin_tol: float = 1e-10
    rank_tol: float = 1e-9
    span_rtol: float = 1e-8
    residual_rtol: float = 1e-10
    symmetry_rtol: float = SYMMETRY_RTOL
    theorem_rtol: float = 1e-9

    def __post_init__(self) -> None:
        check_tolerances(self)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)
