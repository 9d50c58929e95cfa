"""Explicit states: conversion from velocities, and Newton refinement to an equilibrium.

``refine_state`` solves f(mu) = 0 together with |Gamma|^2 = 1 by Gauss-Newton with
minimum-norm steps (pseudo-inverse), over the components the user did not fix.  Minimum
-norm steps from the given state converge to a nearby equilibrium (to first order the
nearest one in the scaled coordinates of ``vehstab.physics.scaling``).  Batched.

Rest is an equilibrium too, and the field is quadratic in the velocities: with l = 0 (and
the fixed velocities zero) f(s x) = s^2 f(x), so every equilibrium lies on a ray, and a
Gauss-Newton step may as well shrink the state as turn it (x -> x / 2 solves the linearised
equations exactly); the same holds with Gamma held along e3.  An absolute residual test
then stops at a state shrunk 2^18 times, an equilibrium of nothing.  So:

* convergence is tested on the relative residual (``relative_residual``: the residual over
  the size of the terms that cancel in it);
* in that homogeneous case each step is solved within the hyperplane normal to the ray
  through the current state, and the state is put back on the sphere of the start's size;
* no step changes the velocities by more than ``_STEP`` of their size (a trust region);
* a result that converged but moved a component of (Omega, v) by more than ``_NEAR`` of
  that component's own scale (``moved_fraction``) is refused with a ``ModelError`` naming
  it; one that did not converge comes back as a NaN row (reported as infeasible).
"""

from __future__ import annotations

import re

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ModelError
from vehstab.physics import dynamics
from vehstab.physics.mass_properties import MassProperties

Array = NDArray[np.float64]

_MAX_STEPS = 60
# Relative residual (``relative_residual``: |mu_dot| over the size of the terms that cancel in
# it) at which the iteration stops, and the most a refined state may keep.  Gauss-Newton
# converges quadratically, to the ~1e-16 round-off of those terms.
_RTOL = 1e-14
_TOL = 1e-14          # the scaled residual at round-off
_ACCEPT_RTOL = 1e-12
# A refined state is "near the start" when no component of (Omega, v) moved by more than
# _NEAR of its own scale: its start value, in Froude units (Omega tau, v tau / a), but at
# least _FLOOR of the whole start (a component that is a perturbation, e.g. v2 = 1e-4 of a
# cruise, may be driven to 0).  One norm over all six would let the spin hide a 5.7-fold
# change of surge (issue 27); a collapse towards rest moves every component by all of it.
_NEAR = 0.2
_FLOOR = 0.1
COMPONENTS = ("omega[0]", "omega[1]", "omega[2]", "velocity[0]", "velocity[1]", "velocity[2]")
_UNITS = ("rad/s",) * 3 + ("m/s",) * 3
_STEP = 0.1           # the longest step of (Omega, v), as a fraction of their scaled size
_BLOCKS = {"velocity": ("omega", "velocity", "gravity_direction"), "momentum": ("Pi", "P", "gravity_direction")}


def _coupling(mp: MassProperties) -> Array:
    """The generalized inertia [[J, D], [D^T, M]]: (Pi, P) = coupling @ (Omega, v)."""
    return mp.inertia_matrix


def state_from_velocities(mp: MassProperties, omega: Array, v: Array, gamma: Array) -> Array:
    """(Pi, P, Gamma) from (Omega, v, Gamma): Pi = J Omega + D v, P = M v + D^T Omega."""
    momenta = np.einsum("...ij,...j->...i", _coupling(mp), np.concatenate([omega, v], axis=-1))
    return np.concatenate([momenta, gamma], axis=-1)


def fixed_mask(fixed: tuple[str, ...], velocity_form: bool) -> NDArray[np.bool_]:
    """(9,) mask of the fixed components, from names like "velocity" or "gravity_direction[2]"."""
    names = _BLOCKS["velocity" if velocity_form else "momentum"]
    mask = np.zeros(9, dtype=bool)
    for item in fixed:
        match = re.fullmatch(r"(\w+)(?:\[([0-2])\])?", item.strip())
        if not match or match.group(1) not in names:
            raise ModelError(f"fixed: unknown component {item!r}; expected one of {', '.join(names)}, "
                             "optionally with an index [0], [1] or [2]")
        block = names.index(match.group(1))
        if match.group(2) is None:
            mask[3 * block:3 * block + 3] = True
        else:
            mask[3 * block + int(match.group(2))] = True
    return mask


def relative_residual(mp: MassProperties, mu: Array, weight: Array) -> Array:
    """|mu_dot| over the size of the terms that cancel in it, (...), both block-scaled
    (``scaling.state_scales``, times tau): for Pi_dot = Pi x Omega + P x v - m g l Gamma x e3
    the size is |Pi| |Omega| + |P| |v| + |m g l| |Gamma|, for P_dot = P x Omega |P| |Omega|,
    for Gamma_dot = Gamma x Omega |Gamma| |Omega| (and |Gamma|^2 - 1 relative to 1).
    Unlike the scaled residual it does not vanish as the state shrinks towards rest; it is
    0 where both are 0."""
    from vehstab.physics.scaling import froude_time, state_scales

    d, _ = state_scales(mp, 9)
    tau = froude_time(mp)[..., None]
    omega, v = dynamics.velocities(mp, mu)
    size = lambda x: np.sqrt(np.sum(x * x, axis=-1, keepdims=True))          # noqa: E731
    pi, p, gamma = mu[..., 0:3], mu[..., 3:6], mu[..., 6:9]
    terms = np.concatenate([
        np.repeat(size(pi) * size(omega) + size(p) * size(v) + np.abs(mp.mgl)[..., None] * size(gamma), 3, -1),
        np.repeat(size(p) * size(omega), 3, -1), np.repeat(size(gamma) * size(omega), 3, -1)], axis=-1) / d * tau
    f = dynamics.vector_field(mp, mu) / d * tau
    norm_resid = np.sum(gamma**2, axis=-1, keepdims=True) - 1.0
    num = np.sqrt(np.sum((f * weight[..., :9]) ** 2, axis=-1) + (norm_resid[..., 0] * weight[..., 9]) ** 2)
    den = np.sqrt(np.sum((terms * weight[..., :9]) ** 2, axis=-1) + weight[..., 9] ** 2)
    return np.where(num == 0, 0.0, num / np.where(den > 0, den, 1.0))


def refine_state(mp: MassProperties, given: Array, fixed: tuple[str, ...], velocity_form: bool) -> Array:
    """Gauss-Newton on the free components until f(mu) = 0 and |Gamma| = 1, to a relative
    residual of ``_RTOL`` (``relative_residual``).

    ``given`` holds the user's variables, (Omega, v, Gamma) or (Pi, P, Gamma); the result
    is the state (Pi, P, Gamma).  Points that do not converge come back as NaN rows
    (reported as infeasible: no equilibrium near the start).

    Raises
    ------
    ModelError
        If a point converged to an equilibrium that is not near its start: some component
        of (Omega, v) moved by more than ``_NEAR`` of its own scale (``moved_fraction``).
    """
    from vehstab.physics.scaling import froude_time, state_scales

    mask = fixed_mask(fixed, velocity_form)
    free = ~mask
    shape = given.shape[:-1]
    mp_b = mp.broadcast_to(shape)
    d, _ = state_scales(mp_b, 9)
    tau = froude_time(mp_b)[..., None]
    six = (mp_b.cg_offset == 0)[..., None]
    weight = np.where(six, np.r_[np.ones(6), np.zeros(4)], 1.0)       # l = 0: Gamma is irrelevant
    coupling = _coupling(mp_b)
    # Variables x: (Omega, v, Gamma) or (Pi, P, Gamma), scaled to O(1).
    x = given.copy()
    if velocity_form:
        x_scale = np.concatenate([np.repeat(1.0 / tau, 3, -1), np.repeat(mp_b.length_scale[..., None] / tau, 3, -1),
                                  np.ones(shape + (3,))], axis=-1)
    else:
        x_scale = d
    to_state = np.zeros(shape + (9, 9))
    to_state[..., 6:, 6:] = np.eye(3)
    to_state[..., :6, :6] = coupling if velocity_form else np.eye(6)
    # Where every fixed (Omega, v) component is zero and gravity's moment drops out (l = 0,
    # or Gamma held with Gamma x e3 = 0), the equilibria form a cone: f(s x) has the terms
    # s^2 (Pi_dot, P_dot) and s Gamma x Omega, which vanish together.  The Newton step then
    # prefers to rescale along the ray through x (x -> x / 2 solves the linearised
    # equations exactly at l = 0), which leads to rest.
    fixed_motion = np.where(mask[:6], given[..., :6], 0.0)
    level = np.all(mask[6:]) & (given[..., 6] == 0) & (given[..., 7] == 0)
    homogeneous = ((six[..., 0] | level) & np.all(fixed_motion == 0, axis=-1))[..., None]
    ray = np.r_[np.ones(6), np.zeros(3)] * free
    start_size = np.sqrt(np.sum((x / x_scale * ray) ** 2, axis=-1, keepdims=True))
    for _ in range(_MAX_STEPS):
        mu = np.einsum("...ij,...j->...i", to_state, x)
        resid = np.concatenate([dynamics.vector_field(mp_b, mu) / d * tau,
                                (np.sum(mu[..., 6:] ** 2, axis=-1, keepdims=True) - 1.0)], axis=-1) * weight
        # Converged: relatively at round-off, or absolutely (scaled) at round-off and
        # relatively acceptable (a state shrunk towards rest is only the second half of that).
        relative = relative_residual(mp_b, mu, weight)
        if np.all((relative < _RTOL) | ((np.linalg.norm(resid, axis=-1) < _TOL) & (relative < _ACCEPT_RTOL))):
            break
        jac = dynamics.jacobian(mp_b, mu) / d[..., :, None] * tau[..., None] @ to_state
        norm_row = np.einsum("...i,...ij->...j", np.concatenate([np.zeros(shape + (6,)), 2.0 * mu[..., 6:]], axis=-1),
                             to_state)
        jac = np.concatenate([jac, norm_row[..., None, :]], axis=-2) * weight[..., None]
        jac_free = jac * x_scale[..., None, :] * free
        # Homogeneous: solve within the hyperplane normal to the ray through x (J P, with P
        # the projector onto it), where the equilibrium nearest the start is isolated.
        radial = x / x_scale * ray
        length = np.sqrt(np.sum(radial * radial, axis=-1, keepdims=True))
        unit = np.where(homogeneous & (length > 0), radial / np.where(length > 0, length, 1.0), 0.0)
        jac_free = jac_free - np.einsum("...ij,...j,...k->...ik", jac_free, unit, unit)
        step = -np.einsum("...ij,...j->...i", np.linalg.pinv(jac_free, rcond=1e-10), resid)
        # A trust region on the motion: no step changes the scaled (Omega, v) by more than
        # _STEP of their size, so that a far equilibrium (a fast screw motion from a slow
        # start) is not jumped to.  Gamma, on its sphere, may tilt freely.
        motion = np.r_[np.ones(6), np.zeros(3)]
        reach = _STEP * np.sqrt(np.sum((x / x_scale * motion) ** 2, axis=-1, keepdims=True))
        length = np.sqrt(np.sum((step * motion) ** 2, axis=-1, keepdims=True))
        step = step * np.where((length > reach) & (reach > 0), reach / np.where(length > 0, length, 1.0), 1.0)
        # Zeroed columns give (numerically) zero rows of the pseudo-inverse, but not
        # exactly: mask the step so fixed components keep their given values bit for bit.
        x = x + step * x_scale * free
        # Homogeneous: back onto the sphere of the start's size (the steps are normal to the
        # ray, so they only grow it), where the cone of equilibria is met near the start.
        moving = x / x_scale * ray
        size = np.sqrt(np.sum(moving * moving, axis=-1, keepdims=True))
        x = np.where(homogeneous & (size > 0), x - moving * x_scale + moving * x_scale * start_size
                     / np.where(size > 0, size, 1.0), x)
    mu = np.einsum("...ij,...j->...i", to_state, x)
    start = np.einsum("...ij,...j->...i", to_state, given)
    converged = relative_residual(mp_b, mu, weight) <= _ACCEPT_RTOL
    fraction = moved_fraction(mp_b, mu, start)
    far = converged & np.any(~(fraction <= _NEAR), axis=-1)
    if np.any(far):
        raise ModelError(_far_message(mp_b, mu, start, fraction, far))
    mu[~converged] = np.nan
    return mu


def _froude_velocities(mp: MassProperties, mu: Array) -> Array:
    """(Omega tau, v tau / a) of states mu, (..., 6), dimensionless (``scaling.froude_time``)."""
    from vehstab.physics.scaling import froude_time

    tau = froude_time(mp)[..., None]
    omega, v = dynamics.velocities(mp, mu)
    return np.concatenate([omega * tau, v * tau / mp.length_scale[..., None]], axis=-1)


def moved_fraction(mp: MassProperties, mu: Array, start: Array) -> Array:
    """How far each component of (Omega, v) moved from ``start`` to ``mu``, as a fraction of
    its own scale, (..., 6): |x_i - x0_i| / max(|x0_i|, _FLOOR |x0|), x = (Omega tau,
    v tau / a) in Froude units.  inf where the start is rest and the state is not."""
    x, x0 = _froude_velocities(mp, mu), _froude_velocities(mp, start)
    whole = np.linalg.norm(x0, axis=-1, keepdims=True)
    blocks = np.repeat(np.stack([np.linalg.norm(x0[..., :3], axis=-1), np.linalg.norm(x0[..., 3:], axis=-1)], -1), 3, -1)
    scale = np.maximum(blocks, _FLOOR * whole)
    moved = np.abs(x - x0)
    return np.where(scale > 0, moved / np.where(scale > 0, scale, 1.0), np.where(moved > 0, np.inf, 0.0))


def _far_message(mp: MassProperties, mu: Array, start: Array, fraction: Array, far: NDArray[np.bool_]) -> str:
    """The refusal of the first far point: its component that moved most, from and to."""
    index = tuple(int(i) for i in np.argwhere(far)[0]) if far.ndim else ()
    where = f" at batch point {index}" if far.size > 1 else ""
    k = int(np.argmax(np.where(np.isfinite(fraction[index]), fraction[index], np.finfo(float).max)))
    before = np.concatenate(dynamics.velocities(mp, start), axis=-1)[index]
    after = np.concatenate(dynamics.velocities(mp, mu), axis=-1)[index]
    return (f"refinement found no relative equilibrium near the given state{where}: the equilibrium it converged "
            f"to moves {COMPONENTS[k]} from {before[k]:.6g} to {after[k]:.6g} {_UNITS[k]} ({fraction[index][k]:.3g} "
            f"of that component's scale, at most {_NEAR:g} allowed: its start value in Froude units, or "
            f"{_FLOOR:g} of the whole start's); expected a state closer to a steady motion (e.g. the axial family "
            "for a translation with spin along one axis), or the components to keep in fixed")
