"""Added mass and added inertia of an ellipsoid in an ideal fluid (Lamb 1932, section 373).

All functions are batched: ``semiaxes`` has shape ``(..., 3)`` and results carry the same
leading axes.  Lengths in m, densities in kg/m^3, masses in kg, inertias in kg m^2.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import ArrayLike, NDArray
from vehstab.physics.elliptic import carlson_rd

# Trapezoid rule in u = log(lambda / s) for the K integral.  The integrand is analytic in a
# strip of half-width pi around the real u axis (its branch points sit at
# lambda = -a_i^2), so the error falls like exp(-2 pi^2 / h): h = 0.3 gives < 1e-28.
_QUAD_STEP = 0.3
# Truncation: below the smallest a_i^2 the integrand*lambda falls like lambda (e^-37 ~ 1e-16);
# above the largest like lambda^(-5/2) (e^(-2.5*15) ~ 1e-16).
_QUAD_LOW, _QUAD_HIGH = 37.0, 15.0


def displaced_mass(semiaxes: ArrayLike, fluid_density: ArrayLike) -> NDArray[np.float64]:
    """Mass of displaced fluid, m_f = rho (4/3) pi a1 a2 a3, in kg."""
    a = np.asarray(semiaxes, dtype=float)
    return np.asarray(fluid_density, dtype=float) * (4.0 / 3.0) * np.pi * np.prod(a, axis=-1)


def lamb_coefficients(semiaxes: ArrayLike) -> NDArray[np.float64]:
    """Lamb's alpha0, beta0, gamma0, shape ``(..., 3)``.

    alpha0 = a1 a2 a3 int_0^inf dl / ((a1^2 + l) Delta(l)) = (2/3) a1 a2 a3 R_D(a2^2, a3^2, a1^2),
    and cyclically (Lamb 1932, section 373; Leonard 1997, Appendix B).  They sum to 2.
    """
    a = np.asarray(semiaxes, dtype=float)
    # Work with semiaxes scaled to O(1): R_D is homogeneous of degree -3/2, the product
    # a1 a2 a3 of degree 3, so alpha0 is scale free and the scaling avoids overflow.
    a = a / np.max(a, axis=-1, keepdims=True)
    x = a**2
    vol = (2.0 / 3.0) * np.prod(a, axis=-1)
    out = np.empty_like(a)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        out[..., i] = vol * carlson_rd(x[..., j], x[..., k], x[..., i])
    return out


def _k_integral(semiaxes: NDArray[np.float64], axis: int) -> NDArray[np.float64]:
    """K_i = a1 a2 a3 int_0^inf dl / ((a_j^2 + l)(a_k^2 + l) Delta(l)) for axis i, scale free.

    This is (gamma0 - beta0) / (a2^2 - a3^2) for i = 1 without the cancellation of the
    difference (docs/physics.md, "Added mass").  Evaluated by the trapezoid rule in log(l),
    which converges geometrically for this analytic integrand; semiaxes must be scaled so
    that max(a) = 1.  Every point uses nodes lo + h*i with the same step h, up to its own
    upper limit, so a point's value does not depend on the rest of the batch.
    """
    x = semiaxes**2
    j, k = (axis + 1) % 3, (axis + 2) % 3
    lo = np.log(np.min(x, axis=-1)) - _QUAD_LOW
    hi = np.log(np.max(x, axis=-1)) + _QUAD_HIGH
    count = np.ceil((hi - lo) / _QUAD_STEP).astype(int) + 1
    n = int(np.max(count, initial=1))
    u = lo[..., None] + _QUAD_STEP * np.arange(n)               # (..., n)
    lam = np.exp(u)
    xs = x[..., None, :]
    integrand = lam / (np.sqrt((xs[..., 0] + lam) * (xs[..., 1] + lam) * (xs[..., 2] + lam))
                       * (x[..., j, None] + lam) * (x[..., k, None] + lam))
    # Nodes past a point's own limit contribute exact zeros, which leave a sequential sum
    # (cumsum) unchanged; numpy's pairwise np.sum would regroup with the length.  Both
    # ends are below 1e-16 of the peak, so plain trapezoid weights suffice.
    integrand = np.where(np.arange(n) < count[..., None], integrand, 0.0)
    return np.prod(semiaxes, axis=-1) * _QUAD_STEP * np.cumsum(integrand, axis=-1)[..., -1]


def added_mass(semiaxes: ArrayLike, fluid_density: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Added masses (A, B, C) and added inertias (P, Q, R) of an ellipsoid.

    One ellipsoid (semiaxes (3,), a scalar density) is computed once and remembered
    (``_added_mass_of_one``): a sweep over speed or cg_offset asks for it in every block.

    A = alpha0 / (2 - alpha0) m_f and cyclically.  The added inertia about b1 is
    P = (m_f / 5) (a2^2 - a3^2) K1 / (2 - (a2^2 + a3^2) K1), the cancellation-free form of
    Lamb's (m_f/5)(a2^2-a3^2)^2 (gamma0-beta0) / (2(a2^2-a3^2) + (a2^2+a3^2)(beta0-gamma0)),
    with Q and R cyclic.  P -> 0 continuously as a2 -> a3.

    Parameters
    ----------
    semiaxes
        (..., 3) semiaxes in m.
    fluid_density
        rho in kg/m^3, broadcasting against the batch shape.

    Returns
    -------
    added_masses, added_inertias
        Each of shape (..., 3): (A, B, C) in kg and (P, Q, R) in kg m^2.
    """
    a, rho = np.asarray(semiaxes, dtype=float), np.asarray(fluid_density, dtype=float)
    if a.shape == (3,) and rho.shape == ():
        masses, inertias = _added_mass_of_one(*a.tolist(), float(rho))
        return masses.copy(), inertias.copy()
    return _added_mass(a, rho)


@functools.lru_cache(maxsize=256)
def _added_mass_of_one(a1: float, a2: float, a3: float, rho: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    return _added_mass(np.array([a1, a2, a3]), np.array(rho))


def _added_mass(a: NDArray[np.float64], fluid_density: NDArray[np.float64]) -> tuple[NDArray[np.float64],
                                                                                       NDArray[np.float64]]:
    """``added_mass`` of a batch."""
    m_f = displaced_mass(a, fluid_density)
    coeff = lamb_coefficients(a)
    masses = coeff / (2.0 - coeff) * m_f[..., None]
    scale = np.max(a, axis=-1, keepdims=True)
    unit = a / scale
    x = unit**2
    inertias = np.empty(np.broadcast_shapes(a.shape, np.shape(m_f) + (3,)))
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        kk = _k_integral(unit, i)
        # a_j - a_k is formed from the unscaled semiaxes, where it is exact for close values
        # (Sterbenz); scaling first would round it and spoil the cancellation-free form.
        dx = (a[..., j] - a[..., k]) * (a[..., j] + a[..., k]) / scale[..., 0] ** 2
        inertias[..., i] = m_f / 5.0 * scale[..., 0] ** 2 * dx * dx * kk / (2.0 - (x[..., j] + x[..., k]) * kk)
    return masses, inertias


def lamb_k_factors(semiaxes: ArrayLike) -> NDArray[np.float64]:
    """Lamb's k1, k2, k3 (added mass over m_f) and k1', k2', k3' (added inertia over the
    displaced fluid's inertia about the same axis), shape (..., 6).  Dimensionless."""
    a = np.asarray(semiaxes, dtype=float)
    masses, inertias = added_mass(a, 1.0)
    m_f = displaced_mass(a, 1.0)[..., None]
    x = a**2
    fluid_inertia = m_f / 5.0 * np.stack([x[..., 1] + x[..., 2], x[..., 0] + x[..., 2], x[..., 0] + x[..., 1]], axis=-1)
    return np.concatenate([masses / m_f, inertias / fluid_inertia], axis=-1)
