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
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from vehstab.repeats import once_each, same_rows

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

    @cached_property
    def conditioned(self) -> tuple[CArray, NDArray[np.float64]]:
        """V^-1 with zero rows where V is singular, and each eigenvalue's condition number
        |W_i| (the eigenvectors are unit vectors; inf where V is singular), made once for
        every loop broken from these matrices (``margins.loop_margins``)."""
        left = self.left if self.regular.all() else np.where(self.regular[:, None, None], self.left, 0.0)
        parts = np.ascontiguousarray(left).view(np.float64)     # (N, m, 2m): the rows, real and imaginary parts
        norms = np.sqrt(np.einsum("nij,nij->ni", parts, parts))       # a quarter of norm(axis=2)'s time
        return left, np.where(self.regular[:, None], norms, np.inf)

    def take(self, idx: NDArray[np.intp]) -> "Eigensystem":
        """The points ``idx`` (integer indices); itself, uncopied, where that is every point
        in order (a sweep whose every point is stable copies nothing)."""
        if len(idx) == len(self.values) and np.array_equal(idx, np.arange(len(idx))):
            return self
        return Eigensystem(self.values[idx], self.right[idx], self.left[idx], self.regular[idx])


def eigensystem(matrices: Array) -> Eigensystem:
    """The ``Eigensystem`` of stacked real matrices (N, m, m).

    A matrix whose states fall into groups with no entry between them (exact zeros: at a
    straight cruise the lateral and the vertical plane of an autopilot, two 6 x 6 blocks of
    its 12 x 12 closed loop) is decomposed block by block: the union of the blocks'
    eigenvalues, and V and V^-1 block-diagonal in those states, at about half the cost, and
    with the eigenvectors of one plane exactly zero on the other (not round-off).  The
    blocks are each point's own (points are grouped by their pattern of zeros), so a point's
    decomposition still does not depend on its batch.  One batched LAPACK call per group and
    block for the eigenvectors and one for the inverse, matrix by matrix only where a batch
    fails."""
    n, m = matrices.shape[0], matrices.shape[-1]
    values = np.full((n, m), np.nan + 0j)
    right = np.full((n, m, m), np.nan + 0j)
    left = np.full((n, m, m), np.nan + 0j)
    regular = np.zeros(n, bool)
    finite = np.flatnonzero(np.all(np.isfinite(matrices), axis=(-2, -1)))
    if not finite.size or not m:
        return Eigensystem(values, right, left, regular)
    pattern = matrices[finite] != 0
    for members in same_rows(np.packbits(pattern.reshape(len(finite), -1), axis=1)):
        rows = finite[members]
        blocks = _decoupled(pattern[members[0]])
        if len(blocks) > 1:
            right[rows] = 0.0
            left[rows] = 0.0
        ok = np.ones(len(rows), bool)
        start = 0
        for states in blocks:
            cols = np.arange(start, start + len(states))
            start += len(states)
            sub = matrices[np.ix_(rows, states, states)]
            w, v, inverse, fine = _decompose(sub)
            values[np.ix_(rows, cols)] = w
            _put(right, rows, states, cols, v)
            _put(left, rows, cols, states, inverse)
            ok &= fine
        regular[rows] = ok
    failed = np.isnan(values).any(axis=-1)
    values[failed], right[failed] = np.nan, np.nan
    left[~regular | failed], regular[failed] = np.nan, False
    return Eigensystem(values, right, left, regular)


def _put(out: CArray, rows: NDArray[np.intp], down: NDArray[np.intp], across: NDArray[np.intp], block: CArray) -> None:
    """out[rows][:, down, across] = block, through the flat (N, m m) view of ``out``: one
    2-D assignment, about a third of the time of the 3-D ``np.ix_`` one."""
    m = out.shape[-1]
    flat = (down[:, None] * m + across[None, :]).ravel()
    view = out.reshape(len(out), m * m)
    if len(rows) == len(out):                       # rows: distinct indices, so every point in order
        view[:, flat] = block.reshape(len(rows), -1)
    else:
        view[rows[:, None], flat[None, :]] = block.reshape(len(rows), -1)


def _decoupled(pattern: NDArray[np.bool_]) -> list[NDArray[np.intp]]:
    """The groups of states (ascending) between which ``pattern`` (m, m), the non-zero
    entries, has none either way: the connected components of its graph."""
    linked = pattern | pattern.T
    seen = np.zeros(len(linked), bool)
    out = []
    for first in range(len(linked)):
        if seen[first]:
            continue
        members, frontier = {first}, [first]
        while frontier:
            new = set(np.flatnonzero(linked[frontier].any(axis=0)).tolist()) - members
            members |= new
            frontier = list(new)
        seen[list(members)] = True
        out.append(np.array(sorted(members), np.intp))
    return out


def _decompose(matrices: Array) -> tuple[CArray, CArray, CArray, NDArray[np.bool_]]:
    """Eigenvalues, unit eigenvectors, their inverse and where it exists, of stacked finite
    matrices: batched, matrix by matrix where the batch fails (NaN where LAPACK cannot), and
    once for matrices that repeat (``repeats.once_each``)."""
    return once_each(_decompose_each, matrices)


def _decompose_each(matrices: Array) -> tuple[CArray, CArray, CArray, NDArray[np.bool_]]:
    """``_decompose`` of every matrix."""
    n, m = matrices.shape[0], matrices.shape[-1]
    values, right = np.full((n, m), np.nan + 0j), np.full((n, m, m), np.nan + 0j)
    try:
        values[:], right[:] = np.linalg.eig(matrices)
    except np.linalg.LinAlgError:
        for i in range(n):
            try:
                values[i], right[i] = np.linalg.eig(matrices[i])
            except np.linalg.LinAlgError:
                pass
    done = np.flatnonzero(np.isfinite(values).all(axis=-1))
    left, regular = np.full((n, m, m), np.nan + 0j), np.zeros(n, bool)
    left[done], regular[done] = batched_inverse(right[done])
    left[done[~regular[done]]] = np.nan
    regular &= np.all(np.isfinite(left), axis=(-2, -1))
    return values, right, left, regular


def batched_inverse(v: CArray) -> tuple[CArray, NDArray[np.bool_]]:
    """v^-1 of stacked matrices, and where it exists: one batched LAPACK call, matrix by
    matrix only where the batch fails (zeros at a singular matrix)."""
    try:
        return np.linalg.inv(v), np.ones(len(v), bool)
    except np.linalg.LinAlgError:
        out = np.zeros_like(v)
        ok = np.ones(len(v), bool)
        for i in range(len(v)):
            try:
                out[i] = np.linalg.inv(v[i])
            except np.linalg.LinAlgError:
                ok[i] = False
        return out, ok
