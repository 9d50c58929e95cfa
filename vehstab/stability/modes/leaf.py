"""Evidence at nongeneric points: the energy-Casimir test on the invariant set P || Gamma.

At a nongeneric equilibrium of leonard-9 (P || Gamma) the set N = {P x Gamma = 0} is
invariant (P_dot = P x Omega and Gamma_dot = Gamma x Omega turn P and Gamma together),
and on it the sub-Casimirs Pi.P and Pi.Gamma are conserved too (docs/physics.md,
"Casimirs and symmetry integrals").  For perturbations that stay in N, the energy-Casimir test may use
them: find lambda with grad H = sum_k lambda_k grad g_k over the Casimirs, the symmetry
integrals and the sub-Casimirs, and ask whether Hess(H - sum lambda_k g_k) is definite on
T_N cap ker(grad g_k^T), for some choice of the free multipliers.  With P = c Gamma at the
equilibrium, T_N = {(dPi, dP, dGamma): dP - c dGamma || Gamma} (7-D).

If it is definite, the motion is stable for perturbations that keep P || Gamma (Birtea &
Comanescu, arXiv 1411.4388; Leonard & Marsden, Physica D 105, 1997).  This is evidence,
not a certificate: a general perturbation leaves N, and the verdict stays spectral.

The free multipliers (several here) are searched jointly: lambda_min of the restricted
Hessian is concave in them, so a local maximum found by Nelder-Mead is global.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics, integrals
from vehstab.stability.energy_casimir import multipliers
from vehstab.stability.modes.modes import PointProblem, integral_hessian

Array = NDArray[np.float64]
_SEARCH_ITERATIONS = 4000


def _stratum_tangent(mu: Array) -> Array:
    """Columns spanning T_N at mu (SI): dPi free, dGamma free with dP = c dGamma, dP = Gamma."""
    p, gamma = mu[3:6], mu[6:9]
    c = float(p @ gamma) / float(gamma @ gamma)
    cols = np.zeros((9, 7))
    cols[0:3, 0:3] = np.eye(3)
    cols[3:6, 3:6] = c * np.eye(3)
    cols[6:9, 3:6] = np.eye(3)
    cols[3:6, 6] = gamma
    return cols


def _null_space(a: Array, rtol: float) -> Array:
    _, s, vt = np.linalg.svd(a)
    rank = int(np.sum(s > rtol * max(s[0] if len(s) else 0.0, np.finfo(float).tiny)))
    return vt[rank:].T


def stratum_margin(problem: PointProblem, rank_tol: float) -> float | None:
    """The best definiteness margin of the sub-Casimir energy-Casimir function on T_N
    (dimensionless, as ``energy_casimir_margin``), or None where the test does not apply."""
    from scipy.optimize import minimize

    mu = problem.mu
    if mu.shape[0] != 9 or np.linalg.norm(np.cross(mu[3:6], mu[6:9])) > rank_tol * max(np.linalg.norm(mu[3:6]), 1.0):
        return None
    group = tuple(problem.group) + integrals.sub_casimirs(9)
    d, mu2 = problem.d, mu[None, :]
    grads, sizes = integrals.scaled(group, mu2, d[None, :])
    quad, _ = integrals.stack(group)
    grad_h = dynamics.gradient(problem.mp, mu2)[0] * d / problem.e_ref
    u, s, vt = np.linalg.svd(grads, full_matrices=True)
    r = int(np.sum(s > rank_tol, axis=-1)[0])
    lam, free, resid = multipliers(grad_h[None], u, s, vt, r)
    if resid[0] > 1e-8:
        return None
    tangent, _ = np.linalg.qr(_stratum_tangent(mu) / d[:, None])
    basis = tangent @ _null_space(grads[0].T @ tangent, rank_tol)
    if not basis.shape[1]:
        return None
    basis, _ = np.linalg.qr(basis)
    weights = 1.0 / sizes[0]
    hess = problem.hess_h[0]
    restrict = lambda m: basis.T @ m @ basis                          # noqa: E731
    s0 = restrict(hess - integral_hessian(lam, quad, weights[None], problem.dd)[0])
    s1 = [-restrict(integral_hessian(free[..., j], quad, weights[None], problem.dd)[0]) for j in range(free.shape[-1])]
    sigma = np.linalg.norm(restrict(hess)) + float(np.sum(np.abs(lam[0]) * np.sqrt(
        np.einsum("kij,ij->k", quad**2, problem.dd[0] ** 2)) * weights))
    best = -np.inf
    for sign in (1.0, -1.0):
        def neg_lambda_min(t: Array) -> float:
            m = sign * (s0 + sum(tj * sj for tj, sj in zip(t, s1)))
            return -float(np.linalg.eigvalsh(m)[0])
        if not s1:
            best = max(best, -neg_lambda_min(np.zeros(0)))
            continue
        res = minimize(neg_lambda_min, np.zeros(len(s1)), method="Nelder-Mead",
                       options={"maxiter": _SEARCH_ITERATIONS, "xatol": 1e-12, "fatol": 1e-14})
        best = max(best, -float(res.fun))
    return best / sigma if sigma > 0 else None
