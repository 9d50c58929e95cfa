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

Pure numpy; SI units (1/s).  Each point has its own delays and degrees; the Newton refinements
of a batch of points (``rightmost_roots_many``) run together, each point's as if alone.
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
    return _deltas(np.array([s], complex), *_each(1, a0, delayed, delays))[0]


def residuals(s: CArray, a0: Array, delayed: Array, delays: Array, size: float) -> Array:
    """sigma_min(Delta(s)) / (|s| + ||A0||_2 + sum ||A_k||_2) at each s (n,): zero at a root;
    ``size`` the sum of norms (``matrix_size``)."""
    s = np.asarray(s, complex)
    return _residuals(s, *_each(len(s), a0, delayed, delays), np.full(len(s), float(size)))


def _each(n: int, a0: Array, delayed: Array, delays: Array) -> tuple[Array, Array, Array]:
    """One system's matrices as those of each of n starts (views, no copies)."""
    return (np.broadcast_to(a0, (n,) + a0.shape), np.broadcast_to(delayed, (n,) + delayed.shape),
            np.broadcast_to(delays, (n,) + delays.shape))


def _residuals(s: CArray, a0: Array, delayed: Array, delays: Array, size: Array) -> Array:
    """``residuals`` with a system per s: ``a0`` (n, d, d), ``delayed`` (n, K, d, d),
    ``delays`` (n, K), ``size`` (n,)."""
    out = np.full(s.shape, np.nan)
    live = np.isfinite(s)
    if live.any():
        sigma = np.linalg.svd(_deltas(s[live], a0[live], delayed[live], delays[live]), compute_uv=False)[:, -1]
        out[live] = sigma / (np.abs(s[live]) + size[live])
    return out


def matrix_size(a0: Array, delayed: Array) -> float:
    """||A0||_2 + sum ||A_k||_2, the scale of ``residuals``."""
    return float(np.linalg.norm(a0, 2) + sum(np.linalg.norm(a, 2) for a in delayed))


def _deltas(s: CArray, a0: Array, delayed: Array, delays: Array) -> CArray:
    """Delta(s_i) of system i (``_residuals``' arrays) at each s_i."""
    e = np.exp(-s[:, None] * delays)
    return s[:, None, None] * np.eye(a0.shape[-1]) - a0 - np.einsum("nk,nkij->nij", e, delayed)


def _newton(s: CArray, a0: Array, delayed: Array, delays: Array, size: Array) -> tuple[CArray, Array]:
    """Newton on det Delta from each start of ``s`` (n,), all at once, with a system per
    start (``_residuals``' arrays): the iterates and their residuals (``residuals``).  A
    start stops where its step falls to round-off, where Delta(s) is singular (s is a root)
    or where the step is not finite; its iterates are those of its system alone (every
    matrix is solved on its own)."""
    s = np.array(s, complex)
    eye = np.eye(a0.shape[-1])
    live = np.ones(len(s), bool)
    for _ in range(NEWTON_STEPS):
        idx = np.flatnonzero(live)
        if not idx.size:
            break
        e = np.exp(-s[idx, None] * delays[idx])
        delta = _deltas(s[idx], a0[idx], delayed[idx], delays[idx])
        slope = eye + np.einsum("nk,nkij->nij", delays[idx] * e, delayed[idx])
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
    return s, _residuals(s, a0, delayed, delays, size)


def _candidates(a0: Array, delayed: Array, delays: Array, n: int, count: int, scale: float) -> CArray:
    """The starts of the collocation of degree n: its 2 count rightmost eigenvalues, a
    conjugate pair by its member of positive imaginary part."""
    candidates = np.linalg.eigvals(generator_matrix(a0, delayed, delays, n))
    candidates = candidates[np.argsort(-candidates.real, kind="stable")][:2 * count]
    return candidates[candidates.imag >= -1e-12 * scale]


def _collected(refined: CArray, res: Array, system: tuple[Array, Array, Array], count: int, size: float,
               scale: float) -> tuple[CArray, Array]:
    """The ``count`` rightmost of the refined starts that are roots (NaN where fewer), each
    once, with its conjugate, in canonical order, and their residuals."""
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
        res_out = residuals(out, *system, size)
    return out, res_out


def _refined_many(systems: list[tuple[Array, Array, Array]], n: int, count: int, sizes: list[float],
                  scales: list[float]) -> list[tuple[CArray, Array]]:
    """``_collected`` of each system from the collocation of degree n, the Newton refinement
    of every system's starts in one batch per shape (number of delays, dimension; each start's
    iterates are its system's alone)."""
    starts = [_candidates(*system, n, count, scale) for system, scale in zip(systems, scales)]
    out: list[tuple[CArray, Array]] = [None] * len(systems)          # type: ignore[list-item]
    for shape in dict.fromkeys(system[1].shape for system in systems):
        group = [i for i, system in enumerate(systems) if system[1].shape == shape]
        owner = np.concatenate([np.full(len(starts[i]), j, np.intp) for j, i in enumerate(group)])
        stacked = [np.stack([systems[i][part] for i in group])[owner] for part in range(3)]
        size = np.array([sizes[i] for i in group])[owner]
        refined, res = _newton(np.concatenate([starts[i] for i in group]), *stacked, size)
        for j, i in enumerate(group):
            mine = owner == j
            out[i] = _collected(refined[mine], res[mine], systems[i], count, sizes[i], scales[i])
    return out


def _checked(a0: Array, delayed: Array, delays: Array) -> tuple[Array, Array, Array]:
    a0, delayed, delays = np.asarray(a0, float), np.asarray(delayed, float), np.asarray(delays, float)
    if delayed.shape[0] == 0 or not np.all(delays > 0):
        raise ValueError("rightmost_roots needs at least one delay, every one > 0")
    return a0, delayed, delays


def rightmost_roots(a0: Array, delayed: Array, delays: Array, count: int) -> DelayRoots:
    """The ``count`` rightmost characteristic roots of x_dot = A0 x + sum_k A_k x(t - T_k)
    (module docstring): ``a0`` (d, d), ``delayed`` (K, d, d), ``delays`` (K,) in s, all > 0."""
    return rightmost_roots_many([(a0, delayed, delays)], count)[0]


def rightmost_roots_many(systems: list[tuple[Array, Array, Array]], count: int) -> list[DelayRoots]:
    """``rightmost_roots`` of each (a0, delayed, delays) of ``systems``: each system's
    degrees and roots are its own, and the Newton refinements of all the
    systems still unsettled run together at each degree."""
    systems = [_checked(*system) for system in systems]
    sizes = [matrix_size(a0, delayed) for a0, delayed, _ in systems]   # two SVDs of d x d a system: once
    scales = [size + 1.0 / float(np.max(delays)) for size, (_, _, delays) in zip(sizes, systems)]
    out: list[DelayRoots | None] = [None] * len(systems)
    previous: list[tuple[CArray, Array] | None] = [None] * len(systems)
    pending = list(range(len(systems)))
    for n in NODES:
        if not pending:
            break
        found = _refined_many([systems[i] for i in pending], n, count, [sizes[i] for i in pending],
                              [scales[i] for i in pending])
        still = []
        for i, (roots, res) in zip(pending, found):
            last = previous[i]
            if last is not None and np.isfinite(roots[0]) and np.isfinite(last[0][0]) \
                    and abs(roots[0].real - last[0][0].real) <= AGREE_RTOL * scales[i]:
                out[i] = DelayRoots(roots, res, True, n, None)
            else:
                previous[i] = (roots, res)
                still.append(i)
        pending = still
    for i in pending:
        roots, res = previous[i]
        if not np.isfinite(roots[0]):
            reason = f"no candidate of the collocation (N up to {NODES[-1]}) refined to a characteristic root"
        else:
            reason = (f"the rightmost characteristic root did not settle between collocations of degree "
                      f"{', '.join(map(str, NODES))}")
        out[i] = DelayRoots(roots, res, False, NODES[-1], reason)
    return out                                                          # type: ignore[return-value]
