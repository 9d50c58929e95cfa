"""Mass properties of a vehicle: M, J, D, the inverse blocks A, B, C, and m g l.

Batched over leading axes; SI units throughout (Leonard 1997, section 2).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.added_mass import added_mass, displaced_mass
from vehstab.physics.vehicle import Vehicle

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MassProperties:
    """Everything the dynamics needs, as arrays with a common batch shape ``(...)``.

    Attributes
    ----------
    mass, displaced_mass
        m and m_f = rho (4/3) pi a1 a2 a3, kg, shape (...).
    added_masses, added_inertias
        Lamb's (A, B, C) in kg and (P, Q, R) in kg m^2, shape (..., 3).
    body_inertia
        diag of J_b about the CB, kg m^2, shape (..., 3).
    mass_diag, inertia_diag
        m_i = m + added mass, I_i = J_b,i + added inertia: M = diag(m_i), J = diag(I_i).
    cg_offset, mgl
        l in m and m g l in N m (> 0 bottom-heavy), shape (...).
    gravity, length_scale
        g in m/s^2; the largest semiaxis in m (used only to scale coordinates).
    inv_a, inv_b, inv_c
        The blocks of [[J, D], [D^T, M]]^-1 = [[A, B^T], [B, C]], shape (..., 3, 3), so
        that Omega = A Pi + B^T P and v = B Pi + C P (physics.md, "Inverse").
    """

    mass: Array
    displaced_mass: Array
    added_masses: Array
    added_inertias: Array
    body_inertia: Array
    mass_diag: Array
    inertia_diag: Array
    cg_offset: Array
    mgl: Array
    gravity: Array
    length_scale: Array
    inv_a: Array
    inv_b: Array
    inv_c: Array

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return self.mass.shape

    def broadcast_to(self, shape: tuple[int, ...]) -> "MassProperties":
        """Every field broadcast (read-only views) to batch shape ``shape``."""
        return MassProperties(**{f.name: np.broadcast_to(getattr(self, f.name),
                                                          shape + getattr(self, f.name).shape[len(self.batch_shape):])
                                 for f in fields(self)})

    def take(self, index: NDArray[np.intp] | NDArray[np.bool_]) -> "MassProperties":
        """The sub-batch selected by ``index`` along the flattened batch axis."""
        return MassProperties(**{f.name: getattr(self, f.name)[index] for f in fields(self)})


def uniform_inertia(semiaxes: NDArray[np.float64], mass: NDArray[np.float64]) -> Array:
    """Inertia of a homogeneous solid ellipsoid about its centre, m/5 (a_j^2 + a_k^2)."""
    x = np.asarray(semiaxes, dtype=float) ** 2
    sums = np.stack([x[..., 1] + x[..., 2], x[..., 0] + x[..., 2], x[..., 0] + x[..., 1]], axis=-1)
    return np.asarray(mass, dtype=float)[..., None] / 5.0 * sums


def hat(x: NDArray[np.float64]) -> Array:
    """The hat map: hat(x) @ y == cross(x, y); shape (..., 3) -> (..., 3, 3)."""
    x = np.asarray(x, dtype=float)
    out = np.zeros(x.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -x[..., 2], x[..., 1]
    out[..., 1, 0], out[..., 1, 2] = x[..., 2], -x[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -x[..., 1], x[..., 0]
    return out


def inverse_blocks(inertia_diag: Array, mass_diag: Array, mass: Array, cg_offset: Array) -> tuple[Array, Array, Array]:
    """A, B, C of [[J, D], [D^T, M]]^-1 with D = m l hat(e3) (physics.md).

    A = (J - D M^-1 D^T)^-1, C = (M - D^T J^-1 D)^-1, B = -M^-1 D^T A.  With J and M
    diagonal, D couples only (Omega1, v2) and (Omega2, v1), so the inverse is solved in
    closed form per 2x2 pair rather than by a batched 6x6 inversion.
    """
    shape = mass.shape
    ml = mass * cg_offset
    i1, i2, i3 = np.moveaxis(inertia_diag, -1, 0)
    m1, m2, m3 = np.moveaxis(mass_diag, -1, 0)
    # D = ml * hat(e3) = ml [[0,-1,0],[1,0,0],[0,0,0]]:  Pi1 = I1 W1 - ml v2, P2 = -ml W1 + m2 v2,
    # Pi2 = I2 W2 + ml v1, P1 = ml W2 + m1 v1.
    det_12 = i1 * m2 - ml**2          # pair (Omega1, v2)
    det_21 = i2 * m1 - ml**2          # pair (Omega2, v1)
    a = np.zeros(shape + (3, 3))
    b = np.zeros(shape + (3, 3))
    c = np.zeros(shape + (3, 3))
    a[..., 0, 0], a[..., 1, 1], a[..., 2, 2] = m2 / det_12, m1 / det_21, 1.0 / i3
    c[..., 0, 0], c[..., 1, 1], c[..., 2, 2] = i2 / det_21, i1 / det_12, 1.0 / m3
    # v = B Pi + C P:  v2 = (ml Pi1 + I1 P2)/det_12,  v1 = (-ml Pi2 + I2 P1)/det_21
    b[..., 1, 0] = ml / det_12
    b[..., 0, 1] = -ml / det_21
    return a, b, c


def positive_kinetic_energy(mp: MassProperties) -> NDArray[np.bool_]:
    """Whether [[J, D], [D^T, M]] is positive definite: (m l)^2 < I1 m2 and I2 m1.

    J and M are positive, and D couples only the pairs (Omega1, v2) and (Omega2, v1), so
    these two 2x2 determinants decide.  Without it the model is unphysical (a body whose
    inertia about the CB lacks the parallel-axis term m l^2).
    """
    ml2 = (mp.mass * mp.cg_offset) ** 2
    return (mp.inertia_diag[..., 0] * mp.mass_diag[..., 1] > ml2) & (mp.inertia_diag[..., 1] * mp.mass_diag[..., 0] > ml2)


def mass_properties(vehicle: Vehicle) -> MassProperties:
    """Compute the mass properties of ``vehicle`` (any batch shape).

    Parameters
    ----------
    vehicle
        Semiaxes (..., 3) m, fluid density kg/m^3, gravity m/s^2, mass kg or None
        (neutral), cg_offset m, inertia (..., 3) kg m^2 or None (uniform ellipsoid).

    Returns
    -------
    MassProperties
        All fields broadcast to the vehicle's batch shape.
    """
    shape = vehicle.batch_shape()
    semiaxes = np.broadcast_to(np.asarray(vehicle.semiaxes, dtype=float), shape + (3,))
    rho = np.broadcast_to(np.asarray(vehicle.fluid_density, dtype=float), shape)
    m_f = displaced_mass(semiaxes, rho)
    mass = m_f if vehicle.mass is None else np.broadcast_to(np.asarray(vehicle.mass, dtype=float), shape)
    # The added mass depends on the semiaxes and density only: compute it on their own
    # (usually much smaller) broadcast shape, then broadcast, so that sweeping speed or
    # cg_offset does not repeat the quadrature at every point.
    own = np.broadcast_shapes(np.shape(vehicle.semiaxes)[:-1], np.shape(vehicle.fluid_density))
    added_m, added_i = added_mass(np.broadcast_to(np.asarray(vehicle.semiaxes, dtype=float), own + (3,)),
                                  np.broadcast_to(np.asarray(vehicle.fluid_density, dtype=float), own))
    added_m = np.broadcast_to(added_m, shape + (3,))
    added_i = np.broadcast_to(added_i, shape + (3,))
    if vehicle.inertia is None:
        body = uniform_inertia(semiaxes, mass)
    else:
        body = np.broadcast_to(np.asarray(vehicle.inertia, dtype=float), shape + (3,))
    mass_diag = mass[..., None] + added_m
    inertia_diag = body + added_i
    cg = np.broadcast_to(np.asarray(vehicle.cg_offset, dtype=float), shape)
    g = np.broadcast_to(np.asarray(vehicle.gravity, dtype=float), shape)
    a, b, c = inverse_blocks(inertia_diag, mass_diag, mass, cg)
    return MassProperties(
        mass=np.array(mass), displaced_mass=np.array(m_f), added_masses=added_m, added_inertias=added_i,
        body_inertia=np.array(body), mass_diag=mass_diag, inertia_diag=inertia_diag,
        cg_offset=np.array(cg), mgl=mass * g * cg, gravity=np.array(g),
        length_scale=np.max(semiaxes, axis=-1), inv_a=a, inv_b=b, inv_c=c,
    )
