"""What the margins' two paths (``margins_modal``, ``margins_direct``) share: candidate roots
from the eigenvalues near an axis, their compaction and deduplication, the zeros of a SISO
system in state space, and the phase margin at a gain crossover of T (``margins``' docstring
has the conventions)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehstab.repeats import distinct_values

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

EPS = np.finfo(float).eps
# A Markov parameter |c A^k b| <= MARKOV_RTOL ||c A^k|| ||b|| counts as zero.
MARKOV_RTOL = 1e-11
# Candidates: eigenvalues within CANDIDATE_RTOL (relative) of the non-positive real axis
# (of the imaginary axis in the direct path); Newton decides which are roots.
CANDIDATE_RTOL = 1e-4
# Two refined roots closer than DUPLICATE_RTOL (relative) are one.
DUPLICATE_RTOL = 1e-9
# The level-set test of the disk margin is at max D found * (1 + LEVEL_RTOL).
LEVEL_RTOL = 1e-9
LEVEL_ITERATIONS = 30
NEWTON_STEPS = 10


def mv(a: Array, x: Array) -> Array:
    """Batched matrix-vector product (P, n, n) @ (P, n)."""
    return np.einsum("pij,pj->pi", a, x)


def vm(x: Array, a: Array) -> Array:
    """Batched row-vector-matrix product (P, n) @ (P, n, n)."""
    return np.einsum("pi,pij->pj", x, a)


def compact(key: Array, *others: Array) -> tuple[Array, ...]:
    """Rows of ``key`` sorted ascending with NaN last, and ``others`` in the same order (NaN
    beside a NaN key); the columns trimmed to the largest count of finite keys."""
    order = np.argsort(key, axis=1)
    key = np.take_along_axis(key, order, axis=1)
    others = tuple(np.where(np.isfinite(key), np.take_along_axis(o, order, axis=1), np.nan) for o in others)
    width = int(np.isfinite(key).sum(axis=1).max(initial=0))
    return (key[:, :width],) + tuple(o[:, :width] for o in others)


def deduplicate(key: Array, *others: Array, rtol: float = DUPLICATE_RTOL) -> tuple[Array, ...]:
    """``compact`` after removing keys within ``rtol`` of the previous one (and the entries
    of ``others`` beside them)."""
    key, *others = compact(key, *others)
    if key.shape[1] > 1:
        prev = key[:, :-1]
        dup = np.zeros(key.shape, bool)
        with np.errstate(invalid="ignore"):
            dup[:, 1:] = np.abs(key[:, 1:] - prev) <= rtol * np.maximum(np.abs(key[:, 1:]),
                                                                                   np.abs(prev))
        key = np.where(dup, np.nan, key)
        others = [np.where(dup, np.nan, o) for o in others]
    return compact(key, *others)


def near_axis_starts(mu: CArray, scale: Array, *, axis: str, rtol: float = CANDIDATE_RTOL) -> Array:
    """Starting points on the axis from eigenvalues: for axis 'real' the non-positive real
    axis of z, for 'imag' the non-negative imaginary axis of s (returned as w = Im s).  An
    eigenvalue within CANDIDATE_RTOL of the axis gives its projection; a near-axis
    conjugate pair (a nearly double root, split by round-off) also gives the projection
    +- its distance, the two real roots it may stand for.  (P, 3 n) with NaN."""
    if axis == "imag":
        mu = -1j * mu                     # s = jw  ->  w on the real axis
        along, off = mu.real, mu.imag
        ok = along >= -rtol * np.abs(mu) - EPS * scale[:, None]
    else:
        along, off = mu.real, mu.imag
        ok = along <= rtol * np.abs(mu) + EPS * scale[:, None]
    near = ok & (np.abs(off) <= rtol * (np.abs(mu) + EPS * scale[:, None]))
    spread = np.abs(off)
    starts = np.concatenate([along, along - spread, along + spread], axis=1)
    keep = np.concatenate([near, near & (spread > 0), near & (spread > 0)], axis=1)
    return np.where(keep, starts, np.nan)


def zeros_proper(a: Array, b: Array, c: Array, d: Array) -> CArray:
    """The zeros of d + c (sI - A)^-1 b (d != 0): eig(A - b c / d).  (P, n)."""
    return np.linalg.eigvals(a - b[:, :, None] * c[:, None, :] / d[:, None, None])


def zeros_strict(a: Array, b: Array, c: Array) -> CArray:
    """The invariant zeros of c (sI - A)^-1 b, (P, n) NaN-padded.

    With relative degree r (c A^k b = 0 for k < r - 1, MARKOV_RTOL), the zero dynamics keep
    y = y' = ... = y^(r-1) = 0: x in K = ker [c; cA; ...; cA^(r-1)] and u = -c A^r x / (c A^(r-1) b),
    so the zeros are eig(V^T (A - b c A^r / (c A^(r-1) b)) V) for an orthonormal basis V of K
    (n - r of them).  A T that is zero to round-off has none.
    """
    p, n = b.shape
    out = np.full((p, n), np.nan + 0j)
    rows = [c]
    degree = np.zeros(p, int)
    nb = np.linalg.norm(b, axis=1)
    for k in range(n):
        h = np.sum(rows[k] * b, axis=1)
        new = (degree == 0) & (np.abs(h) > MARKOV_RTOL * np.linalg.norm(rows[k], axis=1) * nb)
        degree[new] = k + 1
        rows.append(vm(rows[k], a))
        if np.all(degree > 0):
            break
    for r in distinct_values(degree[degree > 0]):
        sel = degree == r
        if r >= n:
            continue                                  # relative degree n: no finite zero
        obs = np.stack(rows[:r], axis=1)[sel]         # (S, r, n)
        q, _ = np.linalg.qr(np.swapaxes(obs, 1, 2), mode="complete")
        basis = q[:, :, r:]
        h = np.sum(rows[r - 1][sel] * b[sel], axis=1)
        az = a[sel] - b[sel][:, :, None] * rows[r][sel][:, None, :] / h[:, None, None]
        out[np.flatnonzero(sel)[:, None], np.arange(n - r)] = np.linalg.eigvals(np.swapaxes(basis, 1, 2) @ az @ basis)
    return out


def crossover_phase_margin(y: Array) -> Array:
    """180 + arg L in degrees, in (-180, 180], at a crossover where T = 1/2 + j y."""
    with np.errstate(invalid="ignore"):
        pm = 180.0 + np.degrees(2 * np.arctan(2 * y))
    return np.where(pm > 180.0, pm - 360.0, pm)
