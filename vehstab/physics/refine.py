"""Explicit states: conversion from velocities, and Newton refinement to an equilibrium.

``refine_state`` solves f(mu) = 0 together with |Gamma|^2 = 1 by Gauss-Newton with
minimum-norm steps (pseudo-inverse), over the components the user did not fix.  Minimum
-norm steps from the given state converge to a nearby equilibrium (to first order the
nearest one in the scaled coordinates of ``vehstab.physics.scaling``).  Batched.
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
_TOL = 1e-14          # scaled residual at which the iteration stops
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


def refine_state(mp: MassProperties, given: Array, fixed: tuple[str, ...], velocity_form: bool) -> Array:
    """Gauss-Newton on the free components until f(mu) = 0 and |Gamma| = 1 (scaled).

    ``given`` holds the user's variables, (Omega, v, Gamma) or (Pi, P, Gamma); the result
    is the state (Pi, P, Gamma).  Points that do not converge come back as NaN rows
    (reported as infeasible).
    """
    from vehstab.physics.scaling import froude_time, state_scales

    free = ~fixed_mask(fixed, velocity_form)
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
    for _ in range(_MAX_STEPS):
        mu = np.einsum("...ij,...j->...i", to_state, x)
        resid = np.concatenate([dynamics.vector_field(mp_b, mu) / d * tau,
                                (np.sum(mu[..., 6:] ** 2, axis=-1, keepdims=True) - 1.0)], axis=-1) * weight
        if np.all(np.linalg.norm(resid, axis=-1) < _TOL):
            break
        jac = dynamics.jacobian(mp_b, mu) / d[..., :, None] * tau[..., None] @ to_state
        norm_row = np.einsum("...i,...ij->...j", np.concatenate([np.zeros(shape + (6,)), 2.0 * mu[..., 6:]], axis=-1),
                             to_state)
        jac = np.concatenate([jac, norm_row[..., None, :]], axis=-2) * weight[..., None]
        jac_free = jac * x_scale[..., None, :] * free
        step = -np.einsum("...ij,...j->...i", np.linalg.pinv(jac_free, rcond=1e-10), resid)
        # Zeroed columns give (numerically) zero rows of the pseudo-inverse, but not
        # exactly: mask the step so fixed components keep their given values bit for bit.
        x = x + step * x_scale * free
    mu = np.einsum("...ij,...j->...i", to_state, x)
    resid = np.linalg.norm(np.concatenate([dynamics.vector_field(mp_b, mu) / d * tau,
                                           np.sum(mu[..., 6:] ** 2, axis=-1, keepdims=True) - 1.0], axis=-1)
                           * weight, axis=-1)
    mu[resid > 1e3 * _TOL] = np.nan
    return mu
