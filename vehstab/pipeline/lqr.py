"""Linear-quadratic regulator on an exported linear model (docs/physics.md, "Design by LQR").

For x_dot = A x + B u and the cost  integral of x^T Q x + u^T R u,  the law u = -K x with
K = R^-1 B^T P, P the stabilising solution of the continuous algebraic Riccati equation

    A^T P + P A - P B R^-1 B^T P + Q = 0                       (Kalman 1960)

(``scipy.linalg.solve_continuous_are``).  It exists exactly when (A, B) is stabilisable and
(A, Q^1/2) has no unobservable mode on or right of the imaginary axis; ``obstructions`` finds
the modes that break either condition (Hautus's rank tests), so that a design is refused
with the mode named rather than with LAPACK's failure.

The rank tests are made on the balanced model D^-1 A D, D^-1 B, D Q D (D the states'
``scales``), where a velocity, a rate and an angle are numbers of one size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from vehstab.stability.spectrum import canonical_order

Array = NDArray[np.float64]
# A mode is "on or right of the axis" where Re(lambda) >= -MARGINAL_RTOL * ||A_balanced||_2:
# an undamped mode (a heading or depth the plant does not hold, Re = 0 to round-off) counts.
MARGINAL_RTOL = 1e-9
# Hautus: [A - lambda I, B] (or [A - lambda I; Q^1/2]) loses rank where its smallest singular
# value is below RANK_RTOL times its norm.  A mode decoupled by symmetry (REMUS's yaw from
# the stern plane) gives ~1e-16; a weak coupling that a design can still use, 1e-6 and up.
RANK_RTOL = 1e-9


@dataclass(frozen=True)
class Obstruction:
    """A mode on or right of the axis that the design cannot stabilise: ``kind`` is
    ``"unreachable"`` (no actuator moves it) or ``"unseen"`` (no weight sees it);
    ``eigenvalue`` (1/s) and ``direction`` (the mode's shape over the states, balanced,
    unit norm)."""

    kind: str
    eigenvalue: complex
    direction: Array


def bryson(maxima: Array) -> Array:
    """Bryson's rule: diag(1 / max_i^2), 0 where ``maxima`` is inf (an unweighted state)."""
    maxima = np.asarray(maxima, float)
    return np.diag(np.where(np.isinf(maxima), 0.0, 1.0 / maxima**2))


def obstructions(a: Array, b: Array, q: Array, scales: Array) -> list[Obstruction]:
    """The modes of A with Re >= -MARGINAL_RTOL ||A|| that (A, B) cannot reach or that
    (A, Q^1/2) does not see, by Hautus's tests on the balanced model (module docstring).
    Repeated eigenvalues are tested once (a rank test holds for a whole eigenspace)."""
    d = np.asarray(scales, float)
    a_s = a * d[None, :] / d[:, None]
    b_s = b / d[:, None]
    q_s = q * d[:, None] * d[None, :]
    root = _psd_root(q_s)
    n = a.shape[0]
    eigenvalues = np.linalg.eigvals(a_s)
    size = max(np.linalg.norm(a_s, 2), np.finfo(float).tiny)
    marginal = eigenvalues[eigenvalues.real >= -MARGINAL_RTOL * size]
    out: list[Obstruction] = []
    seen: list[complex] = []
    for lam in sorted(marginal, key=lambda z: (-z.real, -z.imag)):
        if lam.imag < 0 or any(abs(lam - s) <= 1e-7 * size for s in seen):
            continue                                        # a conjugate or a repeat
        seen.append(lam)
        shifted = a_s - lam * np.eye(n)
        reach = np.hstack([shifted, b_s.astype(complex)])
        u, sv, _ = np.linalg.svd(reach)
        if sv[-1] <= RANK_RTOL * max(np.linalg.norm(reach, 2), 1.0):
            out.append(Obstruction("unreachable", complex(lam), np.abs(u[:, -1])))
        see = np.vstack([shifted, root.astype(complex)])
        _, sv, vh = np.linalg.svd(see)
        if sv[-1] <= RANK_RTOL * max(np.linalg.norm(see, 2), 1.0):
            out.append(Obstruction("unseen", complex(lam), np.abs(vh[-1])))
    return out


def _psd_root(q: Array) -> Array:
    """A square root S (S^T S = q) of a symmetric positive semidefinite q."""
    w, v = np.linalg.eigh(0.5 * (q + q.T))
    return (v * np.sqrt(np.clip(w, 0.0, None))).T


@dataclass(frozen=True)
class Regulator:
    """The LQR of (A, B, Q, R): ``gain`` K (inputs x states), ``riccati`` P (states x states,
    symmetric), ``closed_eigenvalues`` of A - B K (1/s, decreasing real part)."""

    gain: Array
    riccati: Array
    closed_eigenvalues: NDArray[np.complex128]


def regulator(a: Array, b: Array, q: Array, r: Array) -> Regulator:
    """K = R^-1 B^T P with P the stabilising solution of the CARE (module docstring).

    Raises ``np.linalg.LinAlgError`` (scipy's) where no stabilising solution is found; call
    ``obstructions`` first to refuse the designs that cannot have one, with their reason.
    """
    p = scipy.linalg.solve_continuous_are(a, b, q, r)
    p = 0.5 * (p + p.T)
    k = np.linalg.solve(r, b.T @ p)
    return Regulator(k, p, canonical_order(np.linalg.eigvals(a - b @ k)))
