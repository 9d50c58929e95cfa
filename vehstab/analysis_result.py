"""What the analysis pipeline returns: ``BatchAnalysis`` (and ``TheoremBatch``, the
closed-form checks alone), as flat arrays over a batch of points.

A point that gets no verdict carries an ``error_code``: an index into ``ERRORS`` (the
message), ``ERROR_LABELS`` (a few words, where a verdict would stand) and, where a fix is
known, ``ERROR_FIXES``.  ``theorem`` indexes ``THEOREM_IDS``.  The pipeline that fills
these arrays is ``vehstab.analysis``, which re-exports every name defined here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics
from vehstab.physics.mass_properties import MassProperties
from vehstab.stability.dissipative import DissipativeBatch
from vehstab.stability.scaling import froude_time, state_scales
from vehstab.stability.theorems import THEOREMS
from vehstab.stability.verdict import Tolerances

Array = NDArray[np.float64]


@dataclass
class BatchAnalysis:
    """Everything ``classify`` computed, as flat arrays over N points (SI units).

    ``eigenvalues`` is (N, 9), padded with NaN beyond ``n_eigenvalues``; the structural
    zeros are not in it but counted in ``structural_zeros``.  ``conserved_set`` indexes
    ``conserved_names`` (the conserved quantities used); ``multipliers`` is (N, 5),
    NaN-padded in the same order.  ``theorem`` indexes ``THEOREM_IDS`` (-1: none applies);
    ``theorem_lhs``/``theorem_rhs``/``theorem_holds`` are (N, 3), NaN-padded.
    ``error_code`` indexes ``ERRORS`` (-1: no error).  ``dissipative`` is the layer of
    ``stability.dissipative`` when the vehicle has hydrodynamics, else None.  No per-point
    Python objects, so chunks of a sweep stay array operations.
    """

    mp: MassProperties
    state: Array
    model_dim: NDArray[np.int64]
    residual: Array
    eigenvalues: NDArray[np.complex128]
    n_eigenvalues: NDArray[np.int64]
    structural_zeros: NDArray[np.int64]
    orbit_dim: NDArray[np.int64]
    growth_rate: Array
    growth_tol: Array
    margin: Array
    definite: NDArray[np.int8]
    free_multipliers: NDArray[np.int64]
    exhaustive: NDArray[np.bool_]
    multiplier_limit: NDArray[np.bool_]
    near_degenerate: NDArray[np.bool_]
    multipliers: Array
    conserved_set: NDArray[np.int64]
    conserved_names: list
    infeasible: str
    theorem: NDArray[np.int64]
    theorem_lhs: Array
    theorem_rhs: Array
    theorem_holds: NDArray[np.bool_]
    theorem_verdict: NDArray[np.int8]
    verdict: NDArray[np.int8]
    error_code: NDArray[np.int64]
    tolerances: Tolerances = field(default_factory=Tolerances)
    dissipative: DissipativeBatch | None = None
    batch_shape: tuple[int, ...] = ()

    def __len__(self) -> int:
        return self.verdict.shape[0]

    @property
    def dissipative_verdict(self) -> NDArray[np.int8] | None:
        """``dissipative.DISSIPATIVE_CODES`` per point (-1 failed); None without hydrodynamics."""
        return None if self.dissipative is None else self.dissipative.verdict

    @property
    def dissipative_growth_rate(self) -> Array | None:
        """Largest real part of the forced spectrum (1/s); None without hydrodynamics."""
        return None if self.dissipative is None else self.dissipative.growth_rate

    def conserved(self, i: int) -> tuple[str, ...]:
        return self.conserved_names[self.conserved_set[i]] if self.conserved_set[i] >= 0 else ()

    def theorem_id(self, i: int) -> str | None:
        return THEOREM_IDS[self.theorem[i]] if self.theorem[i] >= 0 else None

    def error(self, i: int) -> str | None:
        code = int(self.error_code[i])
        if code < 0:
            return None
        if code == RESIDUAL_ERROR:
            return residual_message(self.mp.take(np.array([i])), self.state[i:i + 1, :int(self.model_dim[i])],
                                    self.tolerances.residual_rtol)
        if code == INFEASIBLE_ERROR:
            return self.infeasible
        return ERRORS[code]

    def error_label(self, i: int) -> str | None:
        """``ERROR_LABELS`` of point i, or None if it was classified."""
        code = int(self.error_code[i])
        return ERROR_LABELS[code] if code >= 0 else None

    def input_error(self, i: int) -> bool:
        """Whether point i failed because of its inputs (not a numerical failure)."""
        return int(self.error_code[i]) in (NONFINITE_INPUT_ERROR, RESIDUAL_ERROR, INFEASIBLE_ERROR,
                                           NONPHYSICAL_ERROR, NONPHYSICAL_ADDED_MASS_ERROR)


@dataclass
class TheoremBatch:
    """The closed-form checks alone, for points where the spectrum is not needed."""

    theorem: NDArray[np.int64]
    theorem_lhs: Array
    theorem_rhs: Array
    theorem_holds: NDArray[np.bool_]
    theorem_verdict: NDArray[np.int8]


THEOREM_IDS = tuple(THEOREMS)
ERRORS = ("non-finite mass properties (check the magnitudes of the inputs)",
          "non-finite linearisation or spectrum",
          "the state is not a relative equilibrium",
          "no relative equilibrium of this family at these parameters",
          "non-physical: kinetic energy not positive definite: (m l)^2 >= I1 m2 or I2 m1, i.e. the body "
          "inertia about the CB is too small for this CG offset; fix: an explicit inertia that includes m l^2 "
          "about b1 and b2",
          "non-physical: kinetic energy not positive definite: the generalized inertia [[J, D], [D^T, M]] with "
          "these added-mass coefficients has an eigenvalue <= 0 (a coupling too large for the inertias it "
          "couples, a coefficient of the wrong sign, or a CG offset the body inertia cannot carry)")
NONFINITE_INPUT_ERROR, NONFINITE_RESULT_ERROR, RESIDUAL_ERROR, INFEASIBLE_ERROR, NONPHYSICAL_ERROR = 0, 1, 2, 3, 4
NONPHYSICAL_ADDED_MASS_ERROR = 5
# What a failed point is, in a few words, where a verdict would stand (boundary's
# "below -> above", map legends); and what fixes it, where that is known.
ERROR_LABELS = ("non-finite mass properties", "computation failed", "no equilibrium", "no equilibrium",
                "non-physical: kinetic energy not positive definite",
                "non-physical: kinetic energy not positive definite with these added-mass coefficients")
ERROR_FIXES = {NONPHYSICAL_ERROR: "an explicit inertia that includes m l^2 about b1 and b2 (inertia: uniform is "
                                  "the ellipsoid's own inertia about the CB, which does not grow with the CG offset)",
               NONPHYSICAL_ADDED_MASS_ERROR: "added-mass couplings smaller than the inertias they couple, and "
                                             "diagonal coefficients of the physical (negative) sign"}
MAX_CONSERVED = 5          # at most: Pi.P, |P|^2 and Pi1..3 (kirchhoff-6, a sphere)
_EQUATIONS = ("Pi_dot = Pi x Omega + P x v - m g l Gamma x e3", "P_dot = P x Omega", "Gamma_dot = Gamma x Omega")


def residual_message(mp: MassProperties, mu: Array, rtol: float) -> str:
    """Which equation of motion fails at mu (one point), and by how much (scaled)."""
    d, _ = state_scales(mp, mu.shape[-1])
    f = (dynamics.vector_field(mp, mu) / d * froude_time(mp)[:, None])[0]
    scale = 1.0 + float(np.sum((mu / d) ** 2))
    blocks = [float(np.linalg.norm(f[3 * b:3 * b + 3])) / scale for b in range(mu.shape[-1] // 3)]
    worst = int(np.argmax(blocks))
    raw = dynamics.vector_field(mp, mu)[0, 3 * worst:3 * worst + 3]
    return (f"the state is not a relative equilibrium: {_EQUATIONS[worst]} is not zero "
            f"(got {np.array2string(raw, precision=4)} in SI units, {blocks[worst]:.3g} scaled; "
            f"tolerance {rtol:g}); set refine: true to solve for the nearest equilibrium")
