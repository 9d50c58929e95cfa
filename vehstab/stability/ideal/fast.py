"""The fast path of the stability tests, for the generic leonard-9 equilibrium.

The general path (``vehstab.pipeline.analysis``) takes an SVD of the conserved gradients, a
nonsymmetric eigensolver on Z^T L Z and dense (n, n) products.  Where the structure is
known it is not needed:

* the conserved gradients of leonard-9 have a closed-form kernel
  (``integrals.closed_kernel``), and where they are clearly independent (a lower bound on
  their smallest singular value far above ``rank_tol``) the multipliers are the unique
  least-squares solution, found by modified Gram-Schmidt (backward stable);
* Z^T L Z is Hamiltonian, so its spectrum is even and comes from a cubic in lambda^2
  (``spectrum.even_spectrum``);
* the scalings act on Z (9 x m) rather than on the 9 x 9 matrices.

Every quantity is the general path's, computed another way: the same verdict follows when
the point is not near a decision threshold.  ``decided`` marks the points whose growth
rate, margin, rank and span test are all far (a factor ``BAND``) from their thresholds;
the caller sends the others through the general path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics, integrals
from vehstab.physics.mass_properties import MassProperties, hat
from vehstab.stability.energy_casimir import fixed_margin
from vehstab.physics.scaling import balanced_scales
from vehstab.stability.spectrum import CONDITIONED_RTOL, even_spectrum
from vehstab.stability.ideal.tolerances import Tolerances

Array = NDArray[np.float64]

# A fast result decides only when each tested quantity is at least this factor away from
# its threshold: growth <= tol / BAND or >= BAND * tol, |margin| >= BAND * margin_tol, the
# span residual outside [span_rtol / BAND, BAND * span_rtol], and the gradients' smallest
# singular value above RANK_FLOOR.  The two paths agree to ~1e-12 of each scale, so a
# factor 10 is many orders of magnitude of safety.
BAND = 10.0
RANK_FLOOR = 1e-5
# The fast path's L = Lambda Hess(H - sum lambda_k C_k) holds at an equilibrium, where
# grad H is in the span of the Casimir gradients; it is used only where the relative
# residual of that fit is round-off (a built equilibrium has ~1e-16), far below span_rtol.
SPAN_FLOOR = 1e-12


@dataclass
class FastGroup:
    """Per-point results of the fast path (shapes (N,) unless stated)."""

    eigenvalues: NDArray[np.complex128]   # (N, m)
    growth_rate: Array
    growth_tol: Array
    margin: Array
    definite: NDArray[np.int8]
    multipliers: Array                    # (N, K), SI
    decided: NDArray[np.bool_]


def full_rank_multipliers(grads: Array, grad_h: Array) -> tuple[Array, Array, Array]:
    """Least-squares multipliers of grad H = G lambda for independent columns of G
    (N, n, K), by modified Gram-Schmidt on [G | grad H].

    Returns lambda (N, K), the relative residual |grad H - G lambda| / |grad H| (N,), and
    a lower bound on G's smallest singular value (N,): with R's diagonal r_kk,
    s_min^2 >= prod r_kk^2 / (||G||_F^2 / (K - 1))^(K - 1) (det G^T G = prod r_kk^2, and
    the other K - 1 eigenvalues of G^T G have a sum <= ||G||_F^2).
    """
    k = grads.shape[-1]
    q = np.swapaxes(grads, -1, -2).copy(order="C")               # (N, K, n), an owned copy
    r = np.zeros(grads.shape[:-2] + (k, k))
    b = np.array(grad_h, copy=True)
    c = np.zeros(grads.shape[:-2] + (k,))
    dot = lambda x, y: np.einsum("ni,ni->n", x, y)                # noqa: E731
    for j in range(k):
        r[:, j, j] = np.sqrt(dot(q[:, j], q[:, j]))
        q[:, j] /= r[:, j, j, None]
        for i in range(j + 1, k):
            r[:, j, i] = dot(q[:, j], q[:, i])
            q[:, i] -= r[:, j, i, None] * q[:, j]
        c[:, j] = dot(q[:, j], b)
        b -= c[:, j, None] * q[:, j]
    lam = np.zeros_like(c)
    for j in range(k - 1, -1, -1):
        lam[:, j] = (c[:, j] - np.sum(r[:, j, j + 1:] * lam[:, j + 1:], axis=-1)) / r[:, j, j]
    norm = np.sqrt(dot(grad_h, grad_h))
    residual = np.sqrt(dot(b, b)) / np.where(norm > 0, norm, 1.0)
    diag2 = np.prod(np.diagonal(r, axis1=-2, axis2=-1) ** 2, axis=-1)
    frob2 = np.einsum("nij,nij->n", grads, grads)
    s_min = np.sqrt(diag2 / (frob2 / max(k - 1, 1)) ** (k - 1)) if k > 1 else np.sqrt(frob2)
    return lam, residual, s_min


def applies(group: tuple, n: int) -> bool:
    """The fast path covers leonard-9 with the Casimirs alone (no symmetry integral): then
    Lambda kills every conserved gradient, which ``_fixed_multiplier_tests`` uses."""
    return n == 9 and [g.name for g in group] == ["P.Gamma", "|P|^2", "|Gamma|^2"]


def analyse_fast(mp: MassProperties, mu: Array, group: tuple, tol: Tolerances) -> FastGroup:
    """Spectrum and energy-Casimir test at leonard-9 points with the Casimirs as the
    conserved set (``applies``), where the multipliers are fixed (full rank).

    Same scaled coordinates, tolerances and definitions as the general path.  Points whose
    gradients are not clearly independent are not computed further (``decided`` False).
    """
    n_pts, m = mu.shape[0], 9 - len(group)
    d, e_ref = balanced_scales(mp, 9)
    sizes = integrals.reference_sizes(group, d)
    grads = d[:, :, None] * integrals.sparse_gradients(group, mu) / sizes[:, None, :]
    grad_h = dynamics.gradient(mp, mu) * d / e_ref[:, None]
    lam, residual, s_min = full_rank_multipliers(grads, grad_h)
    good = ((s_min > RANK_FLOOR) & np.all(np.isfinite(lam), axis=-1)
            & (residual <= min(SPAN_FLOOR, tol.span_rtol / BAND)))
    ok = np.flatnonzero(good)
    if 2 * ok.size >= n_pts:
        # Mostly good points: computing the few others too (their results are not used:
        # ``decided`` is False there) is cheaper than gathering and scattering the rest.
        res = _fixed_multiplier_tests(mp, mu, group, tol, d, e_ref, sizes, np.where(good[:, None], lam, 0.0))
        res.decided &= good
        return res
    res = FastGroup(np.full((n_pts, m), np.nan + 0j), *np.full((3, n_pts), np.nan), np.zeros(n_pts, np.int8),
                    np.full(lam.shape, np.nan), np.zeros(n_pts, bool))
    if ok.size:
        sub = _fixed_multiplier_tests(mp.take(ok), mu[ok], group, tol, d[ok], e_ref[ok], sizes[ok], lam[ok])
        for name in ("eigenvalues", "growth_rate", "growth_tol", "margin", "definite", "multipliers", "decided"):
            getattr(res, name)[ok] = getattr(sub, name)
    return res


def _cross_columns(a: Array, m: Array) -> Array:
    """hat(a) @ m for a (N, 3) and m (N, 3, 3): a x each column of m, by components."""
    a0, a1, a2 = a[:, 0, None], a[:, 1, None], a[:, 2, None]
    m0, m1, m2 = m[:, 0], m[:, 1], m[:, 2]
    return np.stack([a1 * m2 - a2 * m1, a2 * m0 - a0 * m2, a0 * m1 - a1 * m0], axis=1)


def _blocks(top_left: Array, top_right: Array, bottom_left: Array, bottom_right: Array) -> Array:
    """[[top_left, top_right], [bottom_left, bottom_right]] for (N, 3, 3) blocks."""
    out = np.empty(top_left.shape[:-2] + (6, 6))
    out[:, 0:3, 0:3], out[:, 0:3, 3:6] = top_left, top_right
    out[:, 3:6, 0:3], out[:, 3:6, 3:6] = bottom_left, bottom_right
    return out


def _restricted_hessian(mp: MassProperties, z: Array, d: Array, e_ref: Array, c: Array) -> tuple[Array, Array]:
    """S0 (N, 6, 6) on Z = diag(I3, Z') for multipliers c_k = lambda_k / size_k (see
    ``_fixed_multiplier_tests``), and ||Z^T Hess H Z||_F / E, the scale of its H part."""
    d_pi, d_p, d_g = d[:, 0:3], d[:, 3:6], d[:, 6:9]
    up, ug = d_p[:, :, None] * z[:, 0:3], d_g[:, :, None] * z[:, 3:6]
    upt, ugt = np.ascontiguousarray(np.swapaxes(up, -1, -2)), np.ascontiguousarray(np.swapaxes(ug, -1, -2))
    inv_e = (1.0 / e_ref)[:, None, None]
    s11 = d_pi[:, :, None] * mp.inv_a * d_pi[:, None, :] * inv_e
    s12 = d_pi[:, :, None] * (np.swapaxes(mp.inv_b, -1, -2) @ up) * inv_e
    cross = upt @ ug
    c_r = (upt @ mp.inv_c @ up) * inv_e
    s22 = c_r - 2.0 * c[:, 1, None, None] * (upt @ up) \
        - c[:, 0, None, None] * (cross + np.swapaxes(cross, -1, -2)) - 2.0 * c[:, 2, None, None] * (ugt @ ug)
    sq = lambda a: np.einsum("nij,nij->n", a, a)                 # noqa: E731
    return _blocks(s11, s12, np.swapaxes(s12, -1, -2), s22), np.sqrt(sq(s11) + 2.0 * sq(s12) + sq(c_r))


def _restricted_poisson(mu: Array, z: Array, d: Array) -> Array:
    """Z^T Lambda_s Z = [[X, Y], [-Y^T, 0]] (N, 6, 6), Lambda_s = D^-1 Lambda(mu) D^-1 (see
    ``_fixed_multiplier_tests``); Lambda's (P, Gamma) block is zero."""
    d_pi, d_p, d_g = d[:, 0:3], d[:, 3:6], d[:, 6:9]
    x = hat(mu[:, 0:3]) / (d_pi[:, :, None] * d_pi[:, None, :])
    y = (_cross_columns(mu[:, 3:6], z[:, 0:3] / d_p[:, :, None])
         + _cross_columns(mu[:, 6:9], z[:, 3:6] / d_g[:, :, None])) / d_pi[:, :, None]
    return _blocks(x, y, -np.swapaxes(y, -1, -2), np.zeros_like(x))


def _fixed_multiplier_tests(mp: MassProperties, mu: Array, group: tuple, tol: Tolerances, d: Array,
                            e_ref: Array, sizes: Array, lam: Array) -> FastGroup:
    """``analyse_fast`` at points in the span with independent gradients (multipliers lam).

    With Z = diag(I3, Z') (``integrals.closed_kernel``: the Pi axes, then Z' = [Zp; Zg] in
    the (P, Gamma) block), U_p = D_P Zp, U_g = D_G Zg, the restricted Hessian is

        S0 = [[D_Pi A D_Pi / E, D_Pi B^T U_p / E], [., U_p^T C U_p / E - 2 c2 U_p^T U_p
             - c1 (U_p^T U_g + U_g^T U_p) - 2 c3 U_g^T U_g]],   c_k = lambda_k / size_k,

    and, at an equilibrium, L = Lambda Hess(H - sum lambda_k C_k) (docs/physics.md, "Stability and the verdicts") with
    Lambda grad C_k = 0, so Z^T L_s Z = E (Z^T Lambda_s Z) S0, where
    Z^T Lambda_s Z = [[X, Y], [-Y^T, 0]], X = D_Pi^-1 Pi^ D_Pi^-1 and
    Y = D_Pi^-1 (P^ D_P^-1 Zp + Gamma^ D_G^-1 Zg): a 6 x 6 product of 3 x 3 blocks instead
    of the 9 x 9 Jacobian.  (The tests check both identities against the general path.)
    """
    z = integrals.casimir_kernel_block(mu, d)
    s0, h_norm = _restricted_hessian(mp, z, d, e_ref, lam / sizes)
    restricted = e_ref[:, None, None] * (_restricted_poisson(mu, z, d) @ s0)
    finite = np.all(np.isfinite(restricted), axis=(-2, -1)) & np.all(np.isfinite(s0), axis=(-2, -1))
    restricted[~finite] = 0.0
    s0[~finite] = 0.0
    eig, growth, scale, clear = even_spectrum(restricted)
    growth_tol = tol.growth_rtol * scale
    q_norms = integrals.hessian_norms(group, d) / sizes
    sigma = h_norm + np.sum(np.abs(lam) * q_norms, axis=-1)
    best, sign = fixed_margin(s0)
    margin = best / np.where(sigma > 0, sigma, 1.0)
    definite = np.where(margin > 0, sign, 0).astype(np.int8)
    # Below growth_tol the general path may still find a growth certain by its own
    # conditioning (``spectrum.conditioned_growth_tol``, never below CONDITIONED_RTOL * scale).
    not_growing = (growth <= growth_tol / BAND) & (growth <= CONDITIONED_RTOL * scale / BAND)
    decided = (finite & clear & (not_growing | (growth >= BAND * growth_tol))
               & (np.abs(margin) >= BAND * tol.margin_tol))
    multipliers = lam * e_ref[:, None] / sizes
    return FastGroup(eig, growth, growth_tol, margin, definite, multipliers, decided)
