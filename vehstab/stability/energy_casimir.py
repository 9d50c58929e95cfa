"""The energy-Casimir test with exact handling of free multipliers (docs/physics.md,
"Stability and the verdicts").

Given the scaled Hessian of H, the scaled gradient of H, the gradients of the conserved
quantities g_k and their (constant) Hessians Q_k, find multipliers with
grad H = sum_k lambda_k grad g_k.  When the gradients are dependent, the multipliers form
the affine family lambda_p + N t.  The test asks whether

    S(t) = Z^T (Hess H - sum_k (lambda_p + N t)_k Q_k) Z,

restricted to the common kernel Z of the gradients, is definite for some t.  That is
sufficient for Lyapunov stability (energy-Casimir with a quadratic Phi, by Finsler's
lemma).  lambda_min(S0 + t S1) is concave in t, so the one-parameter pencil is solved
exactly: by the kernel compression limit when S1 is semidefinite, and by bisection on the
slope over a provable bracket when S1 is indefinite.  No random search is used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehstab.repeats import distinct_values

Array = NDArray[np.float64]

_BISECTIONS = 64                 # halves the bracket 64 times: 5e-20 of it, below an ulp of t
_SLOPE_RTOL = 64 * np.finfo(float).eps    # a slope below this * ||S1|| is zero (round-off)
_NULL_RTOL = 1e-10               # eigenvalues of S1 below this * ||S1|| are its kernel
# Round-off in S0 is ~1e-16 * sigma (see ``energy_casimir_margin``): a margin this close to
# zero is zero, and its sign is not reported (``definite`` 0).  Without this floor an
# identically vanishing margin (a translating sphere) takes the sign of the last ulp of A,
# B, C, which no physics fixes.
_ROUNDOFF_MARGIN = 16 * np.finfo(float).eps


@dataclass(frozen=True)
class EnergyCasimirBatch:
    """Result of the test for a batch of N equilibria (arrays of shape (N,)).

    margin
        sup_t max(lambda_min(S(t)), -lambda_max(S(t))) / sigma, dimensionless; NaN when
        grad H is not in the span of the conserved gradients (no certificate can exist);
        +inf when the conserved quantities alone bound the motion.
    definite
        +1 positive definite, -1 negative definite at the best t, 0 neither.
    multipliers
        (N, K) the multipliers lambda at the best t; where the best is a limit
        t -> +-inf, the particular (minimum-norm) multipliers; NaN where no solution
        exists.
    limit
        (N,) True where the supremum is the limit t -> +-inf along a free direction.
    free
        Number of free multipliers (dimension of the family).
    exhaustive
        False when more than one free multiplier forced a one-at-a-time search.
    """

    margin: Array
    definite: NDArray[np.int8]
    multipliers: Array
    limit: NDArray[np.bool_]
    free: int
    exhaustive: bool


def _lambda_min(s: Array) -> Array:
    return np.linalg.eigvalsh(s)[..., 0]


def _compression_limit(a0: Array, a1: Array, vals: Array, vecs: Array) -> Array:
    """lim_{t->inf} lambda_min(a0 + t a1) for a1 PSD: lambda_min of a0 on ker(a1), or +inf."""
    out = np.full(a0.shape[0], np.inf)
    scale = np.max(np.abs(vals), axis=-1, keepdims=True)
    null = np.abs(vals) <= _NULL_RTOL * scale
    dims = null.sum(axis=-1)
    for dim in distinct_values(dims):
        if dim == 0:
            continue
        sel = dims == dim
        # eigh sorts ascending and a1 is PSD, so the kernel is the first `dim` columns.
        basis = vecs[sel][..., :dim]
        out[sel] = _lambda_min(np.swapaxes(basis, -1, -2) @ a0[sel] @ basis)
    return out


def _concave_max(a0: Array, a1: Array, lo: Array, hi: Array) -> tuple[Array, Array]:
    """Maximise the concave lambda_min(a0 + t a1) over [lo, hi], batched.

    Bisection on the sign of the slope v^T a1 v (v the eigenvector of lambda_min), which
    is the derivative where lambda_min is simple and jumps from + to - at a kink.  The
    root of the slope is well-conditioned (at a smooth maximum the slope crosses zero at
    the rate of the curvature; at a kink it jumps), whereas comparing values, as a golden
    section does, locates a smooth maximum only to ~sqrt(eps): the multipliers reported
    would be wherever the search stopped, and differ between BLAS kernels at 1e-8.  A
    slope within round-off of zero counts as zero, so a flat top gives its left end.
    """
    floor = _SLOPE_RTOL * np.linalg.norm(a1, axis=(-2, -1))
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        _, vecs = np.linalg.eigh(a0 + mid[:, None, None] * a1)
        v = vecs[..., :, 0]
        rising = np.einsum("ni,nij,nj->n", v, a1, v) > floor
        lo, hi = np.where(rising, mid, lo), np.where(rising, hi, mid)
    best = 0.5 * (lo + hi)
    return _lambda_min(a0 + best[:, None, None] * a1), best


def fixed_margin(s0: Array) -> tuple[Array, NDArray[np.int8]]:
    """max(lambda_min(S0), -lambda_max(S0)) and its sign (+1 positive, -1 negative side),
    for fixed multipliers: one symmetric eigenproblem decides both signs."""
    w = np.linalg.eigvalsh(s0)
    return np.maximum(w[:, 0], -w[:, -1]), np.where(w[:, 0] >= -w[:, -1], 1, -1).astype(np.int8)


def pencil_sup(a0: Array, a1: Array) -> tuple[Array, Array]:
    """sup_t lambda_min(a0 + t a1) and the t attaining it (+-inf for a limit), batched.

    a0, a1: (N, m, m) symmetric.  Exact case analysis on the spectrum of a1:
    a1 = 0: the value at t = 0; a1 semidefinite: the compression of a0 onto ker(a1) as
    t -> +-inf; a1 indefinite: lambda_min -> -inf both ways, and the maximiser lies in
    [-spread/w_max, spread/|w_min|] (spread = lambda_max(a0) - lambda_min(a0)), because
    outside it Weyl's inequality puts lambda_min below its value at t = 0.
    """
    n = a0.shape[0]
    value, best_t = np.empty(n), np.zeros(n)
    w0 = np.linalg.eigvalsh(a0)
    w1, v1 = np.linalg.eigh(a1)
    scale1 = np.max(np.abs(w1), axis=-1)
    scale0 = np.max(np.abs(w0), axis=-1)
    flat = scale1 <= _NULL_RTOL * np.maximum(scale0, np.finfo(float).tiny)
    tol = _NULL_RTOL * scale1
    psd = ~flat & (w1[:, 0] >= -tol)
    nsd = ~flat & ~psd & (w1[:, -1] <= tol)
    indefinite = ~(flat | psd | nsd)
    value[flat] = w0[flat, 0]
    if psd.any():
        value[psd] = _compression_limit(a0[psd], a1[psd], w1[psd], v1[psd])
        best_t[psd] = np.inf
    if nsd.any():
        value[nsd] = _compression_limit(a0[nsd], -a1[nsd], -w1[nsd][:, ::-1], v1[nsd][..., ::-1])
        best_t[nsd] = -np.inf
    if indefinite.any():
        spread = w0[indefinite, -1] - w0[indefinite, 0]
        lo = -spread / w1[indefinite, -1] - 1.0 / w1[indefinite, -1]
        hi = spread / -w1[indefinite, 0] + 1.0 / -w1[indefinite, 0]
        value[indefinite], best_t[indefinite] = _concave_max(a0[indefinite], a1[indefinite], lo, hi)
    return value, best_t


def multipliers(grad_h: Array, u: Array, s: Array, vt: Array, rank: int) -> tuple[Array, Array, Array]:
    """Minimum-norm multipliers lambda_p, the free directions N (N, K, k), and the relative
    residual of grad H = G lambda, from the SVD G = U diag(s) V^T of the gradient matrix."""
    ur, sr, vr = u[..., :rank], s[..., :rank], np.swapaxes(vt, -1, -2)[..., :rank]
    projection = np.einsum("...ij,...i->...j", ur, grad_h)
    lam = np.einsum("...kj,...j->...k", vr, projection / sr)
    fitted = np.einsum("...ij,...j->...i", ur, projection)
    norm = np.linalg.norm(grad_h, axis=-1)
    residual = np.linalg.norm(grad_h - fitted, axis=-1) / np.where(norm > 0, norm, 1.0)
    free = np.swapaxes(vt, -1, -2)[..., rank:]
    return lam, free, residual


def energy_casimir_margin(hess_h: Array, kernel: Array, lam: Array, free: Array, quad: Array,
                          weights: Array, dd: Array, in_span: NDArray[np.bool_]) -> EnergyCasimirBatch:
    """Definiteness margin of the restricted Hessian over the multiplier family.

    Parameters
    ----------
    hess_h
        (N, n, n) scaled Hessian of H.
    kernel
        (N, n, m) orthonormal basis Z of the common kernel of the conserved gradients.
    lam, free
        Particular multipliers (N, K) and free directions (N, K, k).
    quad, weights, dd
        (K, n, n) Hessians Q_k of the conserved quantities in SI, (N, K) the factors
        1/size_k and (N, n, n) outer(d, d): in the scaled coordinates the Hessian of the
        k-th scaled integral is Q_k * dd * weights_k.
    in_span
        (N,) whether grad H lies in the span of the gradients.
    """
    zt = np.swapaxes(kernel, -1, -2)
    restrict = lambda m: zt @ m @ kernel                       # noqa: E731

    def combination(c: Array) -> Array:
        """sum_k c_k * (Hessian of the k-th scaled integral), (N, n, n)."""
        return np.einsum("nk,kij->nij", c * weights, quad) * dd

    h_r = restrict(hess_h)
    s0 = h_r - restrict(combination(lam))
    # The scale of the terms of S0 (Frobenius norms: cheap, and within sqrt(m) of the
    # spectral norm), so that round-off in S0 is ~1e-16 * sigma.
    q_norms = np.sqrt(np.einsum("kij,nij->nk", quad**2, dd**2)) * weights
    sigma = np.linalg.norm(h_r, axis=(-2, -1)) + np.sum(np.abs(lam) * q_norms, axis=-1)
    k = free.shape[-1]
    n = hess_h.shape[0]
    t_best = np.zeros((n, k))
    if k == 0:
        best, sign = fixed_margin(s0)
    else:
        best = np.full(n, -np.inf)
        sign = np.zeros(n, dtype=np.int8)
        for j in range(k):
            s1 = -restrict(combination(free[..., j]))
            for sgn in (1, -1):
                value, t = pencil_sup(sgn * s0, sgn * s1)
                better = value > best
                best = np.where(better, value, best)
                sign = np.where(better, sgn, sign).astype(np.int8)
                t_best[better] = 0.0
                t_best[better, j] = t[better]
    margin = best / np.where(sigma > 0, sigma, 1.0)
    margin = np.where(np.abs(margin) <= _ROUNDOFF_MARGIN, 0.0, margin)
    margin = np.where(in_span, margin, np.nan)
    definite = np.where(margin > 0, sign, 0).astype(np.int8)
    limit = np.any(~np.isfinite(t_best), axis=-1)
    lam_best = lam + np.einsum("nkj,nj->nk", free, np.where(np.isfinite(t_best), t_best, 0.0)) if k else lam.copy()
    lam_best[~in_span] = np.nan
    return EnergyCasimirBatch(margin=margin, definite=definite, multipliers=lam_best, limit=limit, free=k,
                              exhaustive=k <= 1)
