"""The Lie-Poisson equations of the vehicle (Leonard 1997, sections 2-3).

Two models share one set of formulas, told apart by the state's last axis:

* ``leonard-9``: mu = (Pi, P, Gamma) in R^9, for l != 0;
* ``kirchhoff-6``: mu = (Pi, P) in R^6 (Kirchhoff's equations on se(3)*), for l = 0,
  where gravity drops out.

Pi is the angular impulse (kg m^2/s), P the linear impulse (kg m/s), Gamma the direction
of gravity in body axes (dimensionless).  Every function is batched over leading axes of
``mu`` broadcasting against the batch shape of the ``MassProperties``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vehstab.physics.forces import SNAME_TO_BODY, ForceModel, Hydrodynamics, force_model, hydro_force_jacobian
from vehstab.physics.mass_properties import MassProperties, hat

Array = NDArray[np.float64]
E3 = np.array([0.0, 0.0, 1.0])

MODELS = {6: "kirchhoff-6", 9: "leonard-9"}


def _split(mu: Array) -> tuple[Array, Array, Array | None]:
    return mu[..., 0:3], mu[..., 3:6], (mu[..., 6:9] if mu.shape[-1] == 9 else None)


def _mv(m: Array, x: Array) -> Array:
    """m x over the last axes, batched.  On a batch of states, einsum, whose inner loop is
    ~4x faster per 3 x 3 product than a stacked matmul, and gives the same bits at a point
    whatever the batch around it (chunks of a sweep agree bit for bit).  On one state
    (x of shape (3,)), ``ndarray.dot``, matmul's gemv without its ~0.6 us of dispatch
    (einsum's call costs ~2x more), since ``vector_field`` runs ~10^5 times in one
    simulation."""
    if x.ndim >= 2:
        return np.einsum("...ij,...j->...i", m, x)
    return m.dot(x)


def velocities(mp: MassProperties, mu: Array) -> tuple[Array, Array]:
    """Omega = A Pi + B^T P (rad/s) and v = B Pi + C P (m/s)."""
    pi, p = mu[..., 0:3], mu[..., 3:6]
    omega = _mv(mp.inv_a, pi) + _mv(mp.inv_b.swapaxes(-1, -2), p)
    v = _mv(mp.inv_b, pi) + _mv(mp.inv_c, p)
    return omega, v


_NEXT, _AFTER = np.array([1, 2, 0]), np.array([2, 0, 1])


def cross(a: Array, b: Array) -> Array:
    """a x b over the last axis, component-wise: (a x b)_i = a_{i+1} b_{i+2} - a_{i+2} b_{i+1}.

    Batched over leading axes (which broadcast).  ``np.cross`` costs ~20 us per call on a
    single 3-vector (argument checks, axis moves); this costs ~5 us, and ``vector_field``
    calls it once for all of its products.
    """
    return a[..., _NEXT] * b[..., _AFTER] - a[..., _AFTER] * b[..., _NEXT]


@dataclass(frozen=True)
class Forcing:
    """Body-frame forces beyond the ideal fluid (docs/physics.md, "Hydrodynamic forces, fins and thrust").

    ``hydro`` gives F(nu); ``rho`` is the fluid density (kg/m^3) its fins need; ``thrust``
    is the constant body-fixed force and torque (X, Y, Z, K, M, N) of the propulsor, in N
    and N m, shape (..., 6): the one that holds a steady motion is -F(nu_e)
    (``stability.dissipative.layer.holding_forces``).
    """

    hydro: Hydrodynamics
    rho: ArrayLike
    thrust: ArrayLike = 0.0

    @property
    def force(self) -> ForceModel:
        """F(nu) of ``hydro`` at ``rho`` (``forces.force_model``), laid out on first use and
        kept: a simulation evaluates it ~10^5 times."""
        cached = self.__dict__.get("_force")
        if cached is None:
            cached = force_model(self.hydro, self.rho)
            object.__setattr__(self, "_force", cached)
        return cached


# Gamma_dot = Gamma x Omega counts as zero below this times |Gamma| |Omega| (round-off of
# a state given to ~1e-16; the same threshold the controller's psi_dot test uses).
ATTITUDE_RTOL = 1e-9


def attitude_turns(omega: Array, gamma: Array, rate: ArrayLike = 0.0) -> NDArray[np.bool_]:
    """Where Gamma_dot = Gamma x Omega (Leonard 1997, eq. (14)) is not zero beyond
    ATTITUDE_RTOL |Gamma| max(|Omega|, rate): the body turns relative to gravity, so
    anything that reads Gamma (gravity's moment for l != 0, a controller's phi, theta, psi
    or z, a potential shaping W(Gamma)) has no steady value there and the motion is no
    equilibrium.

    Parameters
    ----------
    omega
        Body angular velocity Omega, rad/s, (..., 3).
    gamma
        Direction of gravity in body axes, (..., 3).
    rate
        The motion's own rate, 1/s (e.g. |v| / a): an Omega recovered from momenta carries
        round-off of that size (a cruise's 1e-17 rad/s), which is no turning.

    Returns
    -------
    NDArray[bool]
        (...), True where the attitude turns.
    """
    omega, gamma = np.asarray(omega, dtype=float), np.asarray(gamma, dtype=float)
    turning = np.linalg.norm(cross(gamma, omega), axis=-1)
    scale = np.maximum(np.linalg.norm(omega, axis=-1), np.asarray(rate, dtype=float))
    return turning > ATTITUDE_RTOL * np.linalg.norm(gamma, axis=-1) * scale


def sname_velocities(mp: MassProperties, mu: Array) -> Array:
    """nu = (u, v, w, p, q, r) = (v, Omega), shape (..., 6)."""
    omega, v = velocities(mp, mu)
    return np.concatenate([v, omega], axis=-1)


def force_term(mp: MassProperties, forcing: Forcing, mu: Array, nu: Array | None = None) -> Array:
    """The forced part of mu_dot: (tau + tau_c, f + f_c) in the (Pi, P) rows, 0 for Gamma.

    ``nu`` may pass ``sname_velocities(mp, mu)`` when the caller has it.
    """
    nu = sname_velocities(mp, mu) if nu is None else nu
    total = forcing.force(nu) + np.asarray(forcing.thrust, dtype=float)
    rows = total.take(SNAME_TO_BODY, axis=-1)      # (X, Y, Z, K, M, N) -> the (Pi, P) rows
    if mu.shape[-1] == 9:
        rows = np.concatenate([rows, np.zeros_like(rows[..., 0:3])], axis=-1)
    return rows


def force_jacobian(mp: MassProperties, forcing: Forcing, mu: Array, d_f: Array | None = None) -> Array:
    """d(force_term)/dmu = [[dtau/dnu], [df/dnu]] dnu/d(Pi, P), shape (..., n, n), 1/s.

    dnu/d(Pi, P) = [[B, C], [A, B^T]] (v = B Pi + C P over Omega = A Pi + B^T P); the
    thrust is constant, and F does not depend on Gamma.  ``d_f`` may pass dF/dnu
    (``hydro_force_jacobian`` at ``sname_velocities(mp, mu)``) when the caller has it.
    """
    n = mu.shape[-1]
    if d_f is None:
        d_f = hydro_force_jacobian(forcing.hydro, forcing.rho, sname_velocities(mp, mu))    # (..., 6, 6)
    rows = force_rows(mp, d_f)
    if n == 6:
        return rows
    out = np.zeros(rows.shape[:-2] + (n, n))
    out[..., 0:6, 0:6] = rows
    return out


def velocity_jacobian(mp: MassProperties) -> Array:
    """dnu/d(Pi, P) = [[B, C], [A, B^T]], (..., 6, 6): rows nu = (u, v, w, p, q, r) in SNAME
    order (v = B Pi + C P over Omega = A Pi + B^T P), columns (Pi, P)."""
    a, b, c = mp.inv_a, mp.inv_b, mp.inv_c
    return np.concatenate([np.concatenate([b, c], axis=-1),
                           np.concatenate([a, np.swapaxes(b, -1, -2)], axis=-1)], axis=-2)


def force_rows(mp: MassProperties, d_f: Array) -> Array:
    """The (Pi, P) rows of ``force_jacobian``, (..., 6, 6): dF/dnu (rows X..N, columns
    u..r) reordered to (K, M, N, X, Y, Z) and times dnu/d(Pi, P) (``velocity_jacobian``)."""
    return d_f[..., SNAME_TO_BODY, :] @ velocity_jacobian(mp)


def hamiltonian(mp: MassProperties, mu: Array) -> Array:
    """H = 1/2 (Pi.A Pi + 2 Pi.B^T P + P.C P) - m g l Gamma.e3, in J (docs/physics.md,
    "Energy, momenta and equations")."""
    pi, p, gamma = _split(mu)
    omega, v = velocities(mp, mu)
    h = 0.5 * (np.sum(pi * omega, axis=-1) + np.sum(p * v, axis=-1))
    if gamma is not None:
        h = h - mp.mgl * gamma[..., 2]
    return h


def gradient(mp: MassProperties, mu: Array) -> Array:
    """grad H = (Omega, v, -m g l e3) (the last block only in 9-D)."""
    omega, v = velocities(mp, mu)
    parts = [omega, v]
    if mu.shape[-1] == 9:
        parts.append(-mp.mgl[..., None] * np.broadcast_to(E3, omega.shape))
    return np.concatenate(parts, axis=-1)


def hessian(mp: MassProperties, n: int) -> Array:
    """Hess H = [[A, B^T, 0], [B, C, 0], [0, 0, 0]] (H is linear in Gamma), (..., n, n)."""
    out = np.zeros(mp.batch_shape + (n, n))
    out[..., 0:3, 0:3] = mp.inv_a
    out[..., 0:3, 3:6] = np.swapaxes(mp.inv_b, -1, -2)
    out[..., 3:6, 0:3] = mp.inv_b
    out[..., 3:6, 3:6] = mp.inv_c
    return out


def poisson_tensor(mu: Array) -> Array:
    """Lambda(mu) = [[Pi^, P^, Gamma^], [P^, 0, 0], [Gamma^, 0, 0]] (9-D), or the 6-D block."""
    n = mu.shape[-1]
    out = np.zeros(mu.shape[:-1] + (n, n))
    for k in range(n // 3):
        block = hat(mu[..., 3 * k:3 * k + 3])
        out[..., 0:3, 3 * k:3 * k + 3] = block
        if k > 0:
            out[..., 3 * k:3 * k + 3, 0:3] = block
    return out


# The cross products of mu_dot, as (block of mu) x (block of w = (Omega, v)): Pi x Omega and
# P x v feed Pi_dot; P x Omega is P_dot; Gamma x Omega is Gamma_dot.  As flat indices into
# z = (mu, w), rolled by one and two components, so that every product is one ``cross``
# formula on gathered components, (a x b)_i = a_{i+1} b_{i+2} - a_{i+2} b_{i+1}: the rows
# (a_{i+1}, a_{i+2}, b_{i+2}, b_{i+1}), one gather for all of them.
_PRODUCTS = {6: ((0, 0), (1, 1), (1, 0)), 9: ((0, 0), (1, 1), (1, 0), (2, 0))}
_GATHER = {n: np.stack([np.concatenate([offset + 3 * pair[side] + roll for pair in pairs])
                        for side, roll, offset in ((0, _NEXT, 0), (0, _AFTER, 0), (1, _AFTER, n), (1, _NEXT, n))])
           for n, pairs in _PRODUCTS.items()}
_GRAVITY_SIGNS = np.array([-1.0, 1.0])


def momentum_rates(mu: Array, omega: Array, v: Array) -> Array:
    """The ideal-fluid terms of mu_dot without gravity, at the velocities (Omega, v):
    (Pi x Omega + P x v, P x Omega), and Gamma x Omega in 9-D (Leonard 1997, eq. (14)).

    All cross products are taken at once on gathered components (``_GATHER``).
    """
    if mu.shape[:-1] != omega.shape[:-1]:           # one state of a batch of vehicles
        mu = np.broadcast_to(mu, np.broadcast_shapes(mu.shape[:-1], omega.shape[:-1]) + mu.shape[-1:])
        omega, v = (np.broadcast_to(x, mu.shape[:-1] + (3,)) for x in (omega, v))
    z = np.concatenate((mu, omega, v), axis=-1).take(_GATHER[mu.shape[-1]], axis=-1)
    pairs = z[..., 0:2, :] * z[..., 2:4, :]
    products = pairs[..., 0, :] - pairs[..., 1, :]
    return np.concatenate((products[..., 3:6] + products[..., 0:3], products[..., 6:]), axis=-1)


def vector_field(mp: MassProperties, mu: Array, forcing: Forcing | None = None,
                 at: tuple[Array, Array] | None = None) -> Array:
    """mu_dot = Lambda(mu) grad H: Pi_dot = Pi x Omega + P x v - m g l Gamma x e3,
    P_dot = P x Omega, Gamma_dot = Gamma x Omega (Leonard 1997, eq. (14)); with
    ``forcing``, plus (tau(nu) + tau_c, f(nu) + f_c) (``force_term``).

    The cross products are ``momentum_rates``, taken at once on gathered components, since
    a simulation calls this ~10^5 times on a single state, where numpy's per-call overhead
    dominates.  -m g l Gamma x e3 = m g l (-Gamma2, Gamma1, 0).  ``at`` may pass
    ``velocities(mp, mu)`` when the caller has them (the closed loop needs them too).
    """
    n = mu.shape[-1]
    omega, v = velocities(mp, mu) if at is None else at
    out = momentum_rates(mu, omega, v)
    if n == 9:
        out[..., 0:2] += mp.mgl[..., None] * (mu[..., 7:5:-1] * _GRAVITY_SIGNS)
    if forcing is None:
        return out
    return out + force_term(mp, forcing, mu, np.concatenate((v, omega), axis=-1))


def jacobian_blocks(mp: MassProperties, mu: Array) -> dict[tuple[int, int], Array]:
    """The nonzero 3 x 3 blocks of D(Lambda grad H)(mu), keyed by (row, column) block:
    0 = Pi, 1 = P, 2 = Gamma (the last only in 9-D); shapes (..., 3, 3), in 1/s.

    d(a x b) = -hat(b) da + hat(a) db with Omega, v linear in (Pi, P); gravity's term
    -m g l Gamma x e3 contributes +m g l hat(e3) to dPi_dot/dGamma.  ``jacobian``
    assembles them; the dissipative layer restricts them to the sphere |Gamma| = 1
    without the zero blocks.
    """
    pi, p, gamma = _split(mu)
    omega, v = velocities(mp, mu)
    a, b = mp.inv_a, mp.inv_b
    bt, c = np.swapaxes(b, -1, -2), mp.inv_c
    h_pi, h_p, h_om, h_v = hat(pi), hat(p), hat(omega), hat(v)
    blocks = {(0, 0): -h_om + h_pi @ a + h_p @ b, (0, 1): h_pi @ bt - h_v + h_p @ c,
              (1, 0): h_p @ a, (1, 1): -h_om + h_p @ bt}
    if gamma is not None:
        h_g = hat(gamma)
        blocks[(0, 2)] = np.broadcast_to(mp.mgl[..., None, None] * hat(E3), h_g.shape)
        blocks[(2, 0)], blocks[(2, 1)], blocks[(2, 2)] = h_g @ a, h_g @ bt, -h_om
    return blocks


def jacobian(mp: MassProperties, mu: Array, forcing: Forcing | None = None) -> Array:
    """Analytic Jacobian D(Lambda grad H)(mu), shape (..., n, n), in 1/s, plus
    ``force_jacobian`` with ``forcing``: the blocks of ``jacobian_blocks``."""
    n = mu.shape[-1]
    shape = np.broadcast_shapes(mu.shape[:-1], mp.batch_shape)
    out = np.zeros(shape + (n, n))
    for (i, j), block in jacobian_blocks(mp, mu).items():
        out[..., 3 * i:3 * i + 3, 3 * j:3 * j + 3] = block
    return out if forcing is None else out + force_jacobian(mp, forcing, mu)
