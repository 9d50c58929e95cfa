"""The rightmost characteristic roots of a linear delay-differential equation

    x_dot(t) = A0 x(t) + sum_k A_k x(t - T_k),      T_k > 0,

whose characteristic equation is det Delta(s) = 0, Delta(s) = sI - A0 - sum_k A_k e^{-s T_k}
(docs/physics.md, "Delays"; the closed loop with delayed commands).

The equation is retarded (no delayed derivative), so only finitely many roots lie right of any
vertical line, and the rightmost decide stability.  They are found in two steps:

* **Candidates**: the eigenvalues of the spectral (Chebyshev collocation) discretisation of the
  equation's infinitesimal generator (Breda, Maset & Vermiglio, "Pseudospectral differencing
  methods for characteristic roots of delay differential equations", SIAM J. Sci. Comput.
  27(2), 2005).  The history enters only through A_k x(t - T_k), and a closed loop's A_k =
  -b_k c_k has rank one, so the generator is discretised on the state x(t) and the histories
  y_k(theta) = Q_k x(t + theta), theta in [-T_k, 0], of the factors A_k = P_k Q_k (a transport
  equation dy/dt = dy/dtheta with y_k(0) = Q_k x): with the N + 1 Chebyshev extremal nodes
  theta_j = T_k (cos(j pi / N) - 1) / 2 on each delay's own interval, x_dot = A0 x + sum_k
  P_k y_k(theta_N) and the nodes j >= 1 move by the differentiation matrix D.  Its
  eigenvalues are the characteristic roots of the same det Delta(s) discretised; the
  rightmost converge spectrally.  Size d + N sum rank(A_k), not (N + 1) d.
* **Refinement**: Newton's method on det Delta(s), s <- s - 1 / tr(Delta(s)^-1 Delta'(s)),
  Delta'(s) = I + sum_k T_k A_k e^{-s T_k}; a root is accepted where the smallest singular
  value of Delta(s) is below ROOT_RTOL times the size of its terms (|s| + ||A0|| + sum ||A_k||).

Convergence: the rightmost refined root of N = NODES[0] and of the next N must agree (to
AGREE_RTOL of the scale); otherwise N doubles, up to NODES[-1].  Where they never agree, or the
rightmost root does not refine, the result says so and the verdict is inconclusive.

Pure numpy; SI units (1/s); one point at a time (each point has its own delays).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehstab.stability.spectrum import canonical_order

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
NODES = (16, 32, 64)         # collocation degrees tried in turn
NEWTON_STEPS = 30
ROOT_RTOL = 1e-11            # sigma_min(Delta(s)) / (|s| + ||A0|| + sum ||A_k||) of an accepted root
AGREE_RTOL = 1e-8            # two discretisations agree where their rightmost roots are this close (x scale)
DUPLICATE_RTOL = 1e-7        # two refined roots this close (x scale) are one
FACTOR_RTOL = 1e-13          # singular values of A_k below this (relative) are round-off


@dataclass
class DelayRoots:
    """The rightmost characteristic roots of one delay equation.

    ``roots`` (count,) the rightmost refined roots in canonical order (NaN-padded where fewer
    refine), ``residual`` (count,) each one's sigma_min(Delta) / scale, ``converged``: the
    discretisations agreed and the rightmost root refined, ``nodes`` the collocation degree N
    that decided, ``reason`` why it did not converge (None where it did)."""

    roots: CArray
    residual: Array
    converged: bool
    nodes: int
    reason: str | None

    def mode(self, a0: Array, delayed: Array, delays: Array) -> tuple[CArray, CArray]:
        """The mode of the rightmost root: the right and left null vectors of Delta(roots[0])
        (d,) each, Delta v = 0 and w Delta = 0 (w a row)."""
        u, _, vh = np.linalg.svd(characteristic_matrix(complex(self.roots[0]), a0, delayed, delays))
        return np.conj(vh[-1]), np.conj(u[:, -1])


def chebyshev(n: int) -> tuple[Array, Array]:
    """The Chebyshev extremal nodes x_j = cos(j pi / n) on [-1, 1] and their differentiation
    matrix (Trefethen, Spectral Methods in MATLAB, ``cheb``)."""
    x = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.ones(n + 1)
    c[0] = c[-1] = 2.0
    c *= (-1.0) ** np.arange(n + 1)
    dx = x[:, None] - x[None, :] + np.eye(n + 1)
    d = np.outer(c, 1.0 / c) / dx
    d -= np.diag(d.sum(axis=1))
    return x, d


def lagrange_row(x: Array, point: float) -> Array:
    """The Lagrange basis of the nodes ``x`` (Chebyshev extremal) at ``point`` (barycentric form)."""
    n = len(x) - 1
    w = (-1.0) ** np.arange(n + 1)
    w[0] *= 0.5
    w[-1] *= 0.5
    diff = point - x
    hit = np.flatnonzero(diff == 0)
    if hit.size:
        out = np.zeros(n + 1)
        out[hit[0]] = 1.0
        return out
    terms = w / diff
    return terms / terms.sum()


def generator_matrix(a0: Array, delayed: Array, delays: Array, n: int) -> Array:
    """The collocation matrix of the generator on the delayed terms' histories (module
    docstring): A_k = P_k Q_k (rank r_k, from its SVD), y_k(theta) = Q_k x(t + theta) on
    [-T_k, 0] at the Chebyshev nodes theta_j = T_k (x_j - 1) / 2 (y_k(0) = Q_k x), so
    x_dot = A0 x + sum_k P_k y_k(-T_k) and y_k's nodes j >= 1 move by the differentiation
    matrix.  Size d + n sum r_k."""
    d = a0.shape[0]
    x, dmat = chebyshev(n)
    factors = []
    for a_k in delayed:
        u, sv, vt = np.linalg.svd(a_k)
        r = max(int(np.sum(sv > FACTOR_RTOL * sv[0])), 1) if sv[0] > 0 else 0
        factors.append((u[:, :r] * sv[:r], vt[:r]))
    size = d + n * sum(q.shape[0] for _, q in factors)
    out = np.zeros((size, size))
    out[:d, :d] = a0
    at = d
    for (p_k, q_k), t_k in zip(factors, delays):
        r = q_k.shape[0]
        if r == 0:
            continue
        scaled = dmat * (2.0 / float(t_k))        # d/dtheta, theta = T_k (x - 1) / 2
        block = slice(at, at + n * r)
        out[:d, at + (n - 1) * r:at + n * r] = p_k        # y_k at theta_n = -T_k
        out[block, :d] = np.kron(scaled[1:, 0:1], q_k)     # the node theta_0 = 0 is Q_k x
        out[block, block] = np.kron(scaled[1:, 1:], np.eye(r))
        at += n * r
    return out


def characteristic_matrix(s: complex, a0: Array, delayed: Array, delays: Array) -> CArray:
    """Delta(s) = sI - A0 - sum_k A_k e^{-s T_k}."""
    return characteristic_matrices(np.array([s], complex), a0, delayed, delays)[0]


def residuals(s: CArray, a0: Array, delayed: Array, delays: Array, size: float) -> Array:
    """sigma_min(Delta(s)) / (|s| + ||A0||_2 + sum ||A_k||_2) at each s (n,): zero at a root;
    ``size`` the sum of norms (``matrix_size``)."""
    s = np.asarray(s, complex)
    out = np.full(s.shape, np.nan)
    live = np.isfinite(s)
    if live.any():
        sigma = np.linalg.svd(characteristic_matrices(s[live], a0, delayed, delays), compute_uv=False)[:, -1]
        out[live] = sigma / (np.abs(s[live]) + size)
    return out


def matrix_size(a0: Array, delayed: Array) -> float:
    """||A0||_2 + sum ||A_k||_2, the scale of ``residuals``."""
    return float(np.linalg.norm(a0, 2) + sum(np.linalg.norm(a, 2) for a in delayed))


def characteristic_matrices(s: CArray, a0: Array, delayed: Array, delays: Array) -> CArray:
    """Delta(s) (n, d, d) at each s (n,)."""
    e = np.exp(-s[:, None] * delays[None, :])
    return s[:, None, None] * np.eye(a0.shape[0]) - a0 - np.einsum("nk,kij->nij", e, delayed)


def newton_roots(s: CArray, a0: Array, delayed: Array, delays: Array, size: float) -> tuple[CArray, Array]:
    """Newton on det Delta from each start of ``s`` (n,), all at once: the iterates and their
    residuals (``residuals``).  A start stops where its step falls to round-off, where
    Delta(s) is singular (s is a root) or where the step is not finite."""
    s = np.array(s, complex)
    eye = np.eye(a0.shape[0])
    live = np.ones(len(s), bool)
    for _ in range(NEWTON_STEPS):
        idx = np.flatnonzero(live)
        if not idx.size:
            break
        e = np.exp(-s[idx, None] * delays[None, :])
        delta = characteristic_matrices(s[idx], a0, delayed, delays)
        slope = eye + np.einsum("nk,kij->nij", delays[None, :] * e, delayed)
        trace = np.full(len(idx), np.nan + 0j)
        try:
            trace[:] = np.trace(np.linalg.solve(delta, slope), axis1=-2, axis2=-1)
        except np.linalg.LinAlgError:
            for i in range(len(idx)):
                try:
                    trace[i] = np.trace(np.linalg.solve(delta[i], slope[i]))
                except np.linalg.LinAlgError:
                    pass                                # Delta singular: s is a root
        moving = np.isfinite(trace) & (trace != 0)
        step = np.where(moving, 1.0 / np.where(moving, trace, 1.0), 0.0)
        s[idx] = s[idx] - step
        live[idx] = moving & (np.abs(step) > 1e-15 * np.maximum(np.abs(s[idx]), 1.0))
    real = np.abs(s.imag) <= 1e-13 * np.maximum(np.abs(s), 1.0)
    s[real] = s[real].real
    return s, residuals(s, a0, delayed, delays, size)


def _refined(a0: Array, delayed: Array, delays: Array, n: int, count: int, size: float) -> tuple[CArray, Array]:
    """The ``count`` rightmost refined roots from the collocation of degree n (NaN where fewer);
    ``size`` is ``matrix_size(a0, delayed)``."""
    candidates = np.linalg.eigvals(generator_matrix(a0, delayed, delays, n))
    candidates = candidates[np.argsort(-candidates.real, kind="stable")][:2 * count]
    scale = size + 1.0 / float(np.max(delays))
    candidates = candidates[candidates.imag >= -1e-12 * scale]     # a conjugate stands for its pair
    refined, res = newton_roots(candidates, a0, delayed, delays, size)
    roots: list[complex] = []
    for r, rr in zip(refined, res):
        if not rr <= ROOT_RTOL or any(abs(r - q) <= DUPLICATE_RTOL * scale for q in roots):
            continue
        roots.append(complex(r))
        if abs(r.imag) > 0:
            roots.append(complex(np.conj(r)))
    out = np.full(count, np.nan + 0j)
    res_out = np.full(count, np.nan)
    if roots:
        r = np.asarray(roots)
        order = np.argsort(-r.real, kind="stable")[:count]
        out[:len(order)] = r[order]
        out = canonical_order(out)
        res_out = residuals(out, a0, delayed, delays, size)
    return out, res_out


def rightmost_roots(a0: Array, delayed: Array, delays: Array, count: int) -> DelayRoots:
    """The ``count`` rightmost characteristic roots of x_dot = A0 x + sum_k A_k x(t - T_k)
    (module docstring): ``a0`` (d, d), ``delayed`` (K, d, d), ``delays`` (K,) in s, all > 0."""
    a0 = np.asarray(a0, float)
    delayed = np.asarray(delayed, float)
    delays = np.asarray(delays, float)
    if delayed.shape[0] == 0 or not np.all(delays > 0):
        raise ValueError("rightmost_roots needs at least one delay, every one > 0")
    size = matrix_size(a0, delayed)                   # two SVDs of d x d a point: made once
    scale = size + 1.0 / float(np.max(delays))
    previous = None
    for n in NODES:
        roots, res = _refined(a0, delayed, delays, n, count, size)
        if previous is not None and np.isfinite(roots[0]) and np.isfinite(previous[0]) \
                and abs(roots[0].real - previous[0].real) <= AGREE_RTOL * scale:
            return DelayRoots(roots, res, True, n, None)
        previous = roots
    if not np.isfinite(previous[0]):
        reason = f"no candidate of the collocation (N up to {NODES[-1]}) refined to a characteristic root"
    else:
        reason = (f"the rightmost characteristic root did not settle between collocations of degree "
                  f"{', '.join(map(str, NODES))}")
    return DelayRoots(previous, res, False, NODES[-1], reason)
