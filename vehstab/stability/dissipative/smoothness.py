"""Where the forced linearisation exists: the motion's velocities and the forces' kinks.

The forced linearisation needs dF/dnu at nu_e, and some forces are not differentiable
everywhere: a fin's lift -k |u| c (c its cross-flow, docs/physics.md, "Hydrodynamic forces,
fins and thrust") has the one-sided derivatives dF/du = -+k c at u = 0, and a term c |v| R
has +-c R at v = 0 (``forces.kinks``).  Whether u_e is 0 must then be known exactly, not
read off a velocity rebuilt from (Pi, P) through the inverse inertia, which leaves
u ~ 1e-18 m/s where the motion has u = 0 and would make sign(u) decide the verdict.

* ``motion_nu``: nu_e in SNAME order from the velocities the family gave (exact), or, where
  it gave none (a momentum state, a refined state), from the rebuilt ones with components at
  round-off of |nu| set to 0;
* ``one_sided``: at a kink, the forced spectrum from each side (the one-sided Jacobians,
  ``hydro_force_jacobian(zero_sign=+-1)``).  A kink is ``inconclusive``, whichever side would
  win the average of the two, unless one side proves instability: a real growing mode that
  stays on its own side (``one_sided``'s docstring), which is ``unstable``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics
from vehstab.physics.forces import Hydrodynamics, hydro_force_jacobian
from vehstab.physics.mass_properties import MassProperties
from vehstab.physics.scaling import froude_time
from vehstab.stability.results import Points

Array = NDArray[np.float64]

# A rebuilt velocity component (Froude-scaled: v tau / a, Omega tau) at most this fraction
# of |nu| counts as 0.  (Pi, P) -> (Omega, v) costs ~eps cond(G) |nu|: 3e-18 m/s of 2.2 m/s
# (1.4e-18) for the rise of tests/test_fin_kinks.py; a refined state is an equilibrium to a
# relative residual of ~1e-14, and its velocities no better.  No motion a user means has a
# component 1e-12 of the others.
VELOCITY_RTOL = 1e-12


def motion_nu(mp: MassProperties, velocities: Array, exact: NDArray[np.bool_]) -> Array:
    """nu_e = (u, v, w, p, q, r), (N, 6), from the points' (Omega, v) (N, 6): as given where
    ``exact``, else with the components within VELOCITY_RTOL of |nu| (Froude-scaled) set to 0."""
    nu = np.concatenate([velocities[:, 3:6], velocities[:, 0:3]], axis=-1)
    tau, a = froude_time(mp), mp.length_scale
    unit = np.concatenate([np.repeat((tau / a)[:, None], 3, -1), np.repeat(tau[:, None], 3, -1)], axis=-1)
    scaled = np.abs(nu) * unit
    size = np.max(scaled, axis=-1, keepdims=True)
    return np.where(~exact[:, None] & (scaled <= VELOCITY_RTOL * size), 0.0, nu) + 0.0


@dataclass
class OneSided:
    """The one-sided linearisations at K kinked points: ``growth`` (K, 2), their largest
    real parts for d|x|/dx = +1 and -1 at the kink; ``proven`` (K,), where one side proves
    instability (``one_sided``), with that side (``side``: +1, -1; 0 where none proves it),
    its ``eigenvalues`` (K, m) and ``growth_rate`` (K,) (NaN elsewhere)."""

    growth: Array
    proven: NDArray[np.bool_]
    side: NDArray[np.int8]
    eigenvalues: NDArray[np.complex128]
    growth_rate: Array


def points_nu(points: Points) -> Array:
    """nu_e (N, 6), SNAME order, of a batch: the motion's own velocities (``motion_nu``)."""
    if points.velocities is None:
        return dynamics.sname_velocities(points.mp, points.state[:, :6])
    return motion_nu(points.mp, points.velocities, points.exact_velocities)


def one_sided(assemble: Callable, velocity_map: Array, hydro: Hydrodynamics, rho: Array, nu: Array,
              terms: list[tuple[int, NDArray[np.bool_]]], growth_rtol: float) -> OneSided:
    """The forced spectrum from either side of a kink, at K points.

    ``assemble(d_f)`` gives (Z^T L Z (K, m, m), the scales d (K, n), Q or None) of the
    restricted forced linearisation for dF/dnu (``layer.restricted_forced_linearisation``);
    ``velocity_map`` (K, 6, 6) is dnu/d(Pi, P); ``terms`` gives, per kinking term
    (``forces.kinks``), the velocity whose |.| kinks and the points (K,) where it does.

    With side s = +1 (or -1), the one-sided Jacobian A_s is the linearisation of the field in
    the open region where every kinked velocity has the sign s; there the field is smooth (a
    polynomial with |x| = s x).  If A_s's eigenvalue of largest real part is real, simple and
    beyond growth_rtol ||A_s||_F, and its eigenvector e moves every kinked velocity the same
    way, then +e or -e points into that region: the branch of A_s's strong unstable manifold
    along it lies in the region, where it is a trajectory of the true field leaving mu_e, so
    the motion is unstable (``proven``).  Otherwise the two sides decide nothing.
    """
    k_pts = nu.shape[0]
    kinked_vars = np.zeros(nu.shape, bool)
    for k, where in terms:
        kinked_vars[where, k] = True
    out = OneSided(np.full((k_pts, 2), np.nan), np.zeros(k_pts, bool), np.zeros(k_pts, np.int8),
                   np.full((k_pts, 9), np.nan + 0j), np.full(k_pts, np.nan))
    for col, side in enumerate((1.0, -1.0)):
        restricted, d, q = assemble(hydro_force_jacobian(hydro, rho, nu, zero_sign=side))
        m = restricted.shape[-1]
        finite = np.flatnonzero(np.all(np.isfinite(restricted), axis=(-2, -1)))
        if finite.size == 0:
            continue
        w, vec = np.linalg.eig(restricted[finite])
        order = np.argsort(-w.real, axis=-1)
        w_sorted = np.take_along_axis(w, order, axis=-1)
        lead, second = w_sorted[:, 0], (w_sorted[:, 1] if m > 1 else np.full(finite.size, -np.inf))
        out.growth[finite, col] = lead.real
        tol = growth_rtol * np.linalg.norm(restricted[finite], axis=(-2, -1))
        simple_real = (np.abs(lead.imag) <= tol) & (lead.real > tol) & (lead.real - second.real > tol)
        zeta = np.take_along_axis(vec, order[:, None, :1], axis=-1)[..., 0].real             # (k, m)
        if q is not None:                                                                     # Z zeta
            zeta = np.concatenate([zeta[:, 0:6], np.einsum("kij,kj->ki", q[finite], zeta[:, 6:8])], axis=-1)
        delta_nu = np.einsum("kij,kj->ki", velocity_map[finite], (zeta * d[finite])[:, 0:6])
        size = np.max(np.abs(delta_nu), axis=-1, keepdims=True)
        moved = np.where(kinked_vars[finite], np.sign(np.where(np.abs(delta_nu) > 1e-9 * size, delta_nu, 0.0)), 0.0)
        count = kinked_vars[finite].sum(axis=-1)
        one_way = (count > 0) & ((moved.sum(axis=-1) == count) | (-moved.sum(axis=-1) == count))
        proven = simple_real & one_way & ~out.proven[finite]
        where = finite[proven]
        out.proven[where] = True
        out.side[where] = int(side)
        out.eigenvalues[where, :m] = w[proven]
        out.growth_rate[where] = lead.real[proven]
    return out
