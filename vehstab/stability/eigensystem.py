"""One eigendecomposition of stacked state matrices, shared by all who need it.

The closed loop's verdict (its eigenvalues), its named modes (right and left eigenvectors)
and every loop's margins (the modal form T(s) = sum t_i / (s - q_i), t_i = (c V)_i (V^-1 b)_i)
are all read off A = V diag(q) V^-1 of the same matrices.  Decomposing once instead of three
times is most of the closed-loop layer's cost on a sweep.  LAPACK decomposes each matrix of a
stack on its own, so a subset taken from the shared decomposition is bit for bit what the
subset would have given alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


@dataclass(frozen=True)
class Eigensystem:
    """``values`` (N, m) in LAPACK's order, ``right`` (N, m, m) its unit eigenvectors as
    columns, ``left`` (N, m, m) = V^-1 (rows W_i with W V = I), and ``regular`` (N,): V was
    inverted.  A matrix that is not finite or that LAPACK cannot decompose has NaN values and
    vectors; a singular V has NaN ``left`` and ``regular`` False."""

    values: CArray
    right: CArray
    left: CArray
    regular: NDArray[np.bool_]

    def take(self, idx: NDArray[np.intp]) -> "Eigensystem":
        """The points ``idx`` (integer indices); itself, uncopied, where that is every point
        in order (a sweep whose every point is stable copies nothing)."""
        if len(idx) == len(self.values) and np.array_equal(idx, np.arange(len(idx))):
            return self
        return Eigensystem(self.values[idx], self.right[idx], self.left[idx], self.regular[idx])


def eigensystem(matrices: Array) -> Eigensystem:
    """The ``Eigensystem`` of stacked real matrices (N, m, m); one batched LAPACK call each
    for the eigenvectors and the inverse, matrix by matrix only where the batch fails."""
    n, m = matrices.shape[0], matrices.shape[-1]
    values = np.full((n, m), np.nan + 0j)
    right = np.full((n, m, m), np.nan + 0j)
    left = np.full((n, m, m), np.nan + 0j)
    regular = np.zeros(n, bool)
    done = np.flatnonzero(np.all(np.isfinite(matrices), axis=(-2, -1)))
    try:
        values[done], right[done] = np.linalg.eig(matrices[done])
    except np.linalg.LinAlgError:
        ok = []
        for i in done:
            try:
                values[i], right[i] = np.linalg.eig(matrices[i])
                ok.append(i)
            except np.linalg.LinAlgError:
                pass
        done = np.array(ok, np.intp)
    try:
        left[done] = np.linalg.inv(right[done])
        regular[done] = True
    except np.linalg.LinAlgError:
        for i in done:
            try:
                left[i] = np.linalg.inv(right[i])
                regular[i] = True
            except np.linalg.LinAlgError:
                pass
    bad = regular & ~np.all(np.isfinite(left), axis=(-2, -1))
    left[bad], regular[bad] = np.nan, False
    return Eigensystem(values, right, left, regular)
