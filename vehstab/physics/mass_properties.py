"""Mass properties of a vehicle: M, J, D, the inverse blocks A, B, C, and m g l.

Batched over leading axes; SI units throughout (Leonard 1997, section 2).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.added_mass import added_mass, displaced_mass
from vehstab.physics.forces import SNAME_TO_BODY
from vehstab.physics.vehicle import Vehicle
from vehstab.repeats import distinct_rows

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MassProperties:
    """Everything the dynamics needs, as arrays with a common batch shape ``(...)``.

    Attributes
    ----------
    mass, displaced_mass
        m and m_f = rho (4/3) pi a1 a2 a3, kg, shape (...).
    added_masses, added_inertias
        The diagonal of M_A: Lamb's (A, B, C) in kg and (P, Q, R) in kg m^2, or the
        config's (-X_udot, -Y_vdot, -Z_wdot) and (-K_pdot, -M_qdot, -N_rdot), (..., 3).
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
        that Omega = A Pi + B^T P and v = B Pi + C P (docs/physics.md, "Energy, momenta and equations").
    inertia_matrix
        The generalized inertia G = [[J, D], [D^T, M]] in (Omega, v) order, shape
        (..., 6, 6): (Pi, P) = G (Omega, v), with J = J_b + M_A(pqr, pqr),
        M = m I + M_A(uvw, uvw), D = m l hat(e3) + M_A(pqr, uvw).  ``mass_diag`` and
        ``inertia_diag`` are the diagonals of M and J (all of them in Leonard's case).
    positive_definite
        Whether G is positive definite (the kinetic energy is), bool (...).
    rotation_asymmetry, leonard_coupling
        ``rotation_asymmetry`` (..., 3) and ``leonard_coupling`` (...) of G, dimensionless:
        computed once per vehicle, compared with ``Tolerances.symmetry_rtol`` by
        ``integrals.symmetry_axes`` and ``theorems.leonard_structure``.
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
    inertia_matrix: Array
    positive_definite: NDArray[np.bool_]
    rotation_asymmetry: Array
    leonard_coupling: Array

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


def sname_to_body(added_sname: Array) -> Array:
    """A 6x6 matrix in SNAME order (u, v, w, p, q, r) -> the same in (Omega, v) order.

    With nu = (v, Omega), the blocks swap: [[X_vv, X_vO], [X_Ov, X_OO]] ->
    [[X_OO, X_Ov], [X_vO, X_vv]]; its inverse is the same permutation.
    """
    return np.asarray(added_sname, dtype=float)[..., SNAME_TO_BODY, :][..., :, SNAME_TO_BODY]


def rigid_body_inertia(mass: Array, body_inertia: Array, cg_offset: Array) -> Array:
    """[[J_b, m l hat(e3)], [(m l hat(e3))^T, m I]] in (Omega, v) order, shape (..., 6, 6).

    SNAME's M_RB = [[m I, -m hat(r_G)], [m hat(r_G), J_b]] with r_G = l e3, permuted:
    m l at (q, u) and -m l at (p, v) (docs/physics.md, "Energy, momenta and equations").
    """
    shape = np.broadcast_shapes(np.shape(mass), np.shape(cg_offset), np.shape(body_inertia)[:-1])
    out = np.zeros(shape + (6, 6))
    out[..., 0:3, 0:3] = np.asarray(body_inertia, dtype=float)[..., None, :] * np.eye(3)
    out[..., 3:6, 3:6] = np.asarray(mass, dtype=float)[..., None, None] * np.eye(3)
    d = (np.asarray(mass, dtype=float) * cg_offset)[..., None, None] * hat(np.array([0.0, 0.0, 1.0]))
    out[..., 0:3, 3:6] = d
    out[..., 3:6, 0:3] = np.swapaxes(d, -1, -2)
    return out


def _inv3(x: Array) -> Array:
    """Batched inverse of 3x3 matrices with a positive diagonal, by the adjugate of the
    diagonally scaled y = S^-1 x S^-1 (S = diag(sqrt(x_jj))): x^-1 = S^-1 adj(y)/det(y) S^-1.
    Closed form, so 1e5 matrices cost a few array operations instead of 1e5 LAPACK calls;
    the scaling keeps the cofactors O(1) (an inertia of 1e-300 does not underflow); a
    singular matrix gives inf/NaN at its own point, never an exception."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        s = 1.0 / np.sqrt(np.diagonal(x, axis1=-2, axis2=-1))
        y = s[..., :, None] * x * s[..., None, :]
        (a, b, c), (d, e, f), (g, h, i) = np.moveaxis(y, (-2, -1), (0, 1))
        cof = np.empty((3, 3) + x.shape[:-2])        # components first: contiguous arithmetic
        cof[0, 0], cof[0, 1], cof[0, 2] = e * i - f * h, c * h - b * i, b * f - c * e
        cof[1, 0], cof[1, 1], cof[1, 2] = f * g - d * i, a * i - c * g, c * d - a * f
        cof[2, 0], cof[2, 1], cof[2, 2] = d * h - e * g, b * g - a * h, a * e - b * d
        cof /= a * cof[0, 0] + b * cof[1, 0] + c * cof[2, 0]
        return s[..., :, None] * np.moveaxis(cof, (0, 1), (-2, -1)) * s[..., None, :]


def _sym(x: Array) -> Array:
    return 0.5 * (x + np.swapaxes(x, -1, -2))


def _positive_definite3(x: Array) -> NDArray[np.bool_]:
    """Sylvester's criterion on diag(x)^-1/2 x diag(x)^-1/2 (unit-free), batched symmetric 3x3."""
    diag = np.diagonal(x, axis1=-2, axis2=-1)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        # y_jk = x_jk / sqrt(x_jj) / sqrt(x_kk), so y_jj = 1 (no product of two diagonal
        # entries, which would underflow for an inertia of 1e-300).
        s = 1.0 / np.sqrt(diag)
        y01 = x[..., 0, 1] * s[..., 0] * s[..., 1]
        y02 = x[..., 0, 2] * s[..., 0] * s[..., 2]
        y12 = x[..., 1, 2] * s[..., 1] * s[..., 2]
        minor2 = 1.0 - y01 * y01
        det = minor2 - y02 * y02 - y12 * y12 + 2.0 * y01 * y02 * y12
    return np.all(diag > 0, axis=-1) & (minor2 > 0) & (det > 0)


def inverse_blocks(inertia_matrix: Array) -> tuple[Array, Array, Array, NDArray[np.bool_]]:
    """A, B, C of [[J, D], [D^T, M]]^-1 = [[A, B^T], [B, C]] for any symmetric generalized
    inertia, shape (..., 6, 6) -> three (..., 3, 3), and whether it is positive definite.

    A = (J - D M^-1 D^T)^-1, B = -M^-1 D^T A and C = (M - D^T J^-1 D)^-1, evaluated as
    M^-1 + M^-1 D^T A D M^-1 = M^-1 - B (M^-1 D^T)^T (Schur complements and the block
    inverse; docs/physics.md, "Energy, momenta and equations").  G is positive definite iff M and its Schur complement
    J - D M^-1 D^T are.  Leonard's diagonal case is this formula on a diagonal J, M and
    D = m l hat(e3).
    """
    j, d, m = inertia_matrix[..., 0:3, 0:3], inertia_matrix[..., 0:3, 3:6], inertia_matrix[..., 3:6, 3:6]
    m_inv = _sym(_inv3(m))
    m_inv_dt = m_inv @ np.swapaxes(d, -1, -2)                 # M^-1 D^T
    schur = _sym(j - d @ m_inv_dt)
    a = _sym(_inv3(schur))
    b = -m_inv_dt @ a
    c = _sym(m_inv - b @ np.swapaxes(m_inv_dt, -1, -2))
    positive = _positive_definite3(m) & _positive_definite3(schur)
    return a, b, c, positive


def rotation_asymmetry(inertia_matrix: Array) -> Array:
    """How far G is from invariance under rotations about each body axis, (..., 3).

    For b_i: max over entries of |[G, E_i]| / scale, with E_i = diag(hat(e_i), hat(e_i))
    the generator of rotations about b_i, and scale max(G_aa, G_bb) inside J and M,
    sqrt(max J_aa * max M_bb) in D.  Zero iff J, D and M all commute with hat(e_i); in
    Leonard's diagonal case it is |m_j - m_k| / max(m_j, m_k) and the same for I.
    """
    g = inertia_matrix
    diag = np.diagonal(g, axis1=-2, axis2=-1)
    scale = np.maximum(diag[..., :, None], diag[..., None, :])
    cross = np.sqrt(np.max(diag[..., 0:3], axis=-1) * np.max(diag[..., 3:6], axis=-1))[..., None, None]
    scale[..., 0:3, 3:6] = cross
    scale[..., 3:6, 0:3] = cross
    out = np.empty(g.shape[:-2] + (3,))
    for i in range(3):
        # E_i is an antisymmetric signed permutation of 4 coordinates (E[src[b], b] = sign[b]),
        # so G E and E G = -(G E)^T (G symmetric) are gathers of G's columns, not matmuls.
        src, sign = _GENERATORS[i]
        ge = g[..., :, src] * sign
        with np.errstate(divide="ignore", invalid="ignore"):
            out[..., i] = np.max(np.abs(ge + np.swapaxes(ge, -1, -2)) / scale, axis=(-2, -1))
    return out


def _generator_columns(i: int) -> tuple[NDArray[np.intp], Array]:
    """For E = diag(hat(e_i), hat(e_i)): the row src[b] holding column b's entry, and its
    sign (0 for the two columns of the axis itself)."""
    e = np.kron(np.eye(2), hat(np.eye(3)[i]))
    src = np.argmax(np.abs(e), axis=0)
    return src, e[src, np.arange(6)]


def leonard_coupling(inertia_matrix: Array, added_sname: Array) -> Array:
    """How far G is from Leonard's structure (diagonal J and M, D = m l hat(e3)), (...):
    max over the other entries of |G_ab| / sqrt(G_aa G_bb).  The rigid body has that
    structure exactly, so only M_A's off-diagonal entries count; they are taken on M_A's
    own (usually unbatched) shape, and Lamb's diagonal M_A gives 0 without batch work."""
    off = np.abs(sname_to_body(added_sname)) * (1.0 - np.eye(6))
    shape = inertia_matrix.shape[:-2]
    if not np.any(off):
        return np.zeros(shape)
    diag = np.diagonal(inertia_matrix, axis1=-2, axis2=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = off / np.sqrt(np.abs(diag[..., :, None] * diag[..., None, :]))
    return np.max(np.where(ratio == ratio, ratio, np.inf), axis=(-2, -1))


def kinetic_energy_margin(inertia_matrix: Array) -> Array:
    """Smallest eigenvalue of S G S with S = diag(G)^-1/2, shape (...), dimensionless.

    G = [[J, D], [D^T, M]] is positive definite (the kinetic energy is) iff this is > 0;
    the diagonal scaling makes the number independent of units.  NaN for non-finite G.
    """
    flat = inertia_matrix.reshape((-1, 6, 6))
    diag = np.diagonal(flat, axis1=-2, axis2=-1)
    out = np.full(flat.shape[0], np.nan)
    ok = np.all(np.isfinite(flat), axis=(-2, -1))
    out[ok & np.any(diag <= 0, axis=-1)] = -np.inf
    ok &= np.all(diag > 0, axis=-1)
    s = 1.0 / np.sqrt(diag[ok])
    out[ok] = np.linalg.eigvalsh(s[:, :, None] * flat[ok] * s[:, None, :])[:, 0]
    return out.reshape(inertia_matrix.shape[:-2])


def positive_kinetic_energy(mp: MassProperties) -> NDArray[np.bool_]:
    """Whether [[J, D], [D^T, M]] is positive definite (M and J - D M^-1 D^T are).

    Without it the model is unphysical: e.g. a body whose inertia about the CB lacks the
    parallel-axis term m l^2, or added-mass couplings larger than the masses they couple.
    ``kinetic_energy_margin`` gives the unit-free smallest eigenvalue, for messages.
    """
    return mp.positive_definite


# A flat batch at least this large is first reduced to its distinct vehicles (see
# ``mass_properties``): below it the bookkeeping costs more than it saves.
DISTINCT_MIN = 256
_MASS_FIELDS = ("semiaxes", "fluid_density", "gravity", "mass", "cg_offset", "inertia", "added_mass")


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

    A flat batch of ``DISTINCT_MIN`` points or more that holds at most half as many
    distinct vehicles (a sweep block over cg_offset x speed repeats each vehicle for every
    speed) is computed on the distinct ones and gathered: the same elementwise arithmetic
    on the same inputs, so the same bits (tests/test_dynamics.py).
    """
    shape = vehicle.batch_shape()
    if len(shape) == 1 and shape[0] >= DISTINCT_MIN:
        distinct = _distinct(vehicle, shape[0])
        if distinct is not None:
            return _mass_properties(distinct[0]).take(distinct[1])
    return _mass_properties(vehicle)


def _distinct(vehicle: Vehicle, n: int) -> tuple[Vehicle, NDArray[np.intp]] | None:
    """The distinct vehicles of a flat batch of n and the index of each point's, or None
    when more than n / 2 are distinct.  Only the fields mass properties depend on count;
    equal means the same bits."""
    varying = {name: np.asarray(getattr(vehicle, name), dtype=float) for name in _MASS_FIELDS
               if getattr(vehicle, name) is not None}
    trailing = {"semiaxes": 1, "inertia": 1, "added_mass": 2}
    varying = {name: v for name, v in varying.items() if v.ndim > trailing.get(name, 0)}
    if not varying:                      # only the hydrodynamics vary: one vehicle
        return replace(vehicle, hydrodynamics=None, control=None, cg_offset=np.reshape(vehicle.cg_offset, (1,))), \
            np.zeros(n, np.intp)
    columns = [np.broadcast_to(v, (n,) + v.shape[v.ndim - trailing.get(name, 0):]).reshape(n, -1)
               for name, v in varying.items()]
    found = distinct_rows(*columns)
    if found is None or 2 * len(found[0]) > n:
        return None
    first, inverse = found
    fields = {name: np.broadcast_to(v, (n,) + v.shape[v.ndim - trailing.get(name, 0):])[first]
              for name, v in varying.items()}
    return replace(vehicle, hydrodynamics=None, control=None, **fields), inverse


def _mass_properties(vehicle: Vehicle) -> MassProperties:
    """``mass_properties`` on the vehicle's own batch shape."""
    shape = vehicle.batch_shape()
    semiaxes = np.broadcast_to(np.asarray(vehicle.semiaxes, dtype=float), shape + (3,))
    rho = np.broadcast_to(np.asarray(vehicle.fluid_density, dtype=float), shape)
    m_f = displaced_mass(semiaxes, rho)
    mass = m_f if vehicle.mass is None else np.broadcast_to(np.asarray(vehicle.mass, dtype=float), shape)
    added = added_mass_matrix(vehicle, shape)
    if vehicle.inertia is None:
        body = uniform_inertia(semiaxes, mass)
    else:
        body = np.broadcast_to(np.asarray(vehicle.inertia, dtype=float), shape + (3,))
    cg = np.broadcast_to(np.asarray(vehicle.cg_offset, dtype=float), shape)
    g = np.broadcast_to(np.asarray(vehicle.gravity, dtype=float), shape)
    inertia = rigid_body_inertia(mass, body, cg) + sname_to_body(added)
    a, b, c, positive = inverse_blocks(inertia)
    diag = np.diagonal(inertia, axis1=-2, axis2=-1)
    asymmetry, coupling = _structure(vehicle)
    return MassProperties(
        mass=np.array(mass), displaced_mass=np.array(m_f),
        added_masses=np.diagonal(added[..., 0:3, 0:3], axis1=-2, axis2=-1).copy(),
        added_inertias=np.diagonal(added[..., 3:6, 3:6], axis1=-2, axis2=-1).copy(),
        body_inertia=np.array(body), mass_diag=diag[..., 3:6].copy(), inertia_diag=diag[..., 0:3].copy(),
        cg_offset=np.array(cg), mgl=mass * g * cg, gravity=np.array(g),
        length_scale=np.max(semiaxes, axis=-1), inv_a=a, inv_b=b, inv_c=c,
        inertia_matrix=inertia, positive_definite=positive,
        rotation_asymmetry=np.broadcast_to(asymmetry, shape + (3,)).copy(),
        leonard_coupling=np.broadcast_to(coupling, shape).copy(),
    )


def _structure(vehicle: Vehicle) -> tuple[Array, Array]:
    """``rotation_asymmetry`` and ``leonard_coupling`` of G without the CG's m l hat(e3),
    on the batch shape of what they depend on (mass, body inertia, M_A), not the CG
    offset's: a sweep of cg_offset or speed computes them once.

    Leaving out m l hat(e3) changes nothing that is used: it commutes with rotations about
    b3, and it breaks the symmetry about b1 and b2 only when l != 0, where gravity breaks
    it anyway (``integrals.symmetry_axes`` drops those axes in 9-D); it is part of
    Leonard's structure by definition.
    """
    own = np.broadcast_shapes(np.shape(vehicle.semiaxes)[:-1], np.shape(vehicle.fluid_density),
                              _own_added_shape(vehicle), *(() if vehicle.mass is None else (np.shape(vehicle.mass),)),
                              *(() if vehicle.inertia is None else (np.shape(vehicle.inertia)[:-1],)))
    semiaxes = np.broadcast_to(np.asarray(vehicle.semiaxes, dtype=float), own + (3,))
    m_f = displaced_mass(semiaxes, np.broadcast_to(np.asarray(vehicle.fluid_density, dtype=float), own))
    mass = m_f if vehicle.mass is None else np.broadcast_to(np.asarray(vehicle.mass, dtype=float), own)
    body = uniform_inertia(semiaxes, mass) if vehicle.inertia is None else np.broadcast_to(
        np.asarray(vehicle.inertia, dtype=float), own + (3,))
    added = added_mass_matrix(vehicle, own)
    free = rigid_body_inertia(mass, body, np.zeros(own)) + sname_to_body(added)
    return rotation_asymmetry(free), leonard_coupling(free, added)


def _own_added_shape(vehicle: Vehicle) -> tuple[int, ...]:
    """The batch shape M_A varies over: the config's matrix, or Lamb's semiaxes and density."""
    if vehicle.added_mass is not None:
        return np.shape(vehicle.added_mass)[:-2]
    return np.broadcast_shapes(np.shape(vehicle.semiaxes)[:-1], np.shape(vehicle.fluid_density))


def added_mass_matrix(vehicle: Vehicle, shape: tuple[int, ...] | None = None) -> Array:
    """M_A in SNAME order (u, v, w, p, q, r), (shape, 6, 6), kg, kg m, kg m^2: the
    vehicle's -[[X_udot, ...], ...], or Lamb's diag(A, B, C, P, Q, R).  ``shape``
    defaults to the vehicle's batch shape.

    Lamb's values depend on the semiaxes and density only: they are computed on their own
    (usually much smaller) broadcast shape, then broadcast, so that sweeping speed or
    cg_offset does not repeat the quadrature at every point.
    """
    shape = vehicle.batch_shape() if shape is None else shape
    if vehicle.added_mass is not None:
        return np.broadcast_to(np.asarray(vehicle.added_mass, dtype=float), shape + (6, 6))
    own = np.broadcast_shapes(np.shape(vehicle.semiaxes)[:-1], np.shape(vehicle.fluid_density))
    added_m, added_i = added_mass(np.broadcast_to(np.asarray(vehicle.semiaxes, dtype=float), own + (3,)),
                                  np.broadcast_to(np.asarray(vehicle.fluid_density, dtype=float), own))
    diag = np.concatenate([added_m, added_i], axis=-1)
    return np.broadcast_to(diag[..., None, :] * np.eye(6), shape + (6, 6))


_GENERATORS = tuple(_generator_columns(i) for i in range(3))
