"""Where a run starts: mu_e plus a random perturbation, optionally on the Casimir level set.

``initial_state`` draws the perturbation in the scaled coordinates of
``stability.scaling.state_scales`` and, on the level set, projects it back onto the
Casimirs' values at mu_e with the closed-form projections of ``LEVEL_SET_PROJECTIONS``
(Leonard's 9-D model and Kirchhoff's 6-D one).  ``casimir_values`` is also the
conservation check of ``simulation.evidence.drifts``.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import NumericalError
from vehstab.physics import integrals
from vehstab.simulation.settings import LEVEL_SET_RTOL

Array = NDArray[np.float64]


def _project_leonard(z: Array, target: dict[str, float]) -> Array:
    """Onto |Gamma|^2, P.Gamma, |P|^2 = target: rescale Gamma, then set P's components
    along and across Gamma, keeping the direction of the transverse part."""
    pi, p, g = z[0:3], z[3:6], z[6:9]
    g = g * math.sqrt(target["|Gamma|^2"]) / np.linalg.norm(g)
    gg = float(g @ g)
    along = target["P.Gamma"] / gg * g
    across = p - (p @ g) / gg * g
    need = max(target["|P|^2"] - target["P.Gamma"] ** 2 / gg, 0.0)
    across = _with_norm(across, math.sqrt(need))
    return np.concatenate([pi, along + across, g])


def _project_kirchhoff(z: Array, target: dict[str, float]) -> Array:
    """Onto |P|^2, Pi.P = target: rescale P, then move Pi along P."""
    pi, p = z[0:3], z[3:6]
    p = _with_norm(p, math.sqrt(max(target["|P|^2"], 0.0)))
    pp = float(p @ p)
    if pp > 0.0:
        pi = pi + (target["Pi.P"] - pi @ p) / pp * p
    return np.concatenate([pi, p])


def _with_norm(x: Array, norm: float) -> Array:
    length = float(np.linalg.norm(x))
    if norm == 0.0:
        return np.zeros_like(x)
    if length == 0.0:
        raise NumericalError("the random perturbation has no component across the constraint; try another seed")
    return x * (norm / length)


# Closed forms rather than Gauss-Newton: at P = 0 (rest) the constraint |P|^2 = 0 has a
# double root, where Newton converges only linearly and the gradients are dependent.
LEVEL_SET_PROJECTIONS: dict[int, Callable[[Array, dict[str, float]], Array]] = {
    9: _project_leonard, 6: _project_kirchhoff,
}


def casimir_values(mu_scaled: Array) -> dict[str, Array]:
    """The Casimirs of the model (by name) at scaled states (..., n)."""
    cas = integrals.casimirs(mu_scaled.shape[-1])
    vals = integrals.values(cas, mu_scaled)
    return {c.name: vals[..., k] for k, c in enumerate(cas)}


def initial_state(mu_e: Array, scales: Array, perturbation: float, rng: np.random.Generator,
                  on_level_set: bool) -> Array:
    """mu_e + delta in SI units, with |delta|_d = perturbation * max(1, |mu_e|_d) before
    projection; on the level set the point is then projected back onto the Casimirs'
    values at mu_e (to LEVEL_SET_RTOL, relative to max(|C|, 1) in scaled coordinates)."""
    z_e = mu_e / scales
    direction = rng.standard_normal(z_e.shape)
    delta = direction * (perturbation * max(1.0, float(np.linalg.norm(z_e))) / np.linalg.norm(direction))
    z0 = z_e + delta
    if on_level_set:
        target = {k: float(v) for k, v in casimir_values(z_e).items()}
        z0 = LEVEL_SET_PROJECTIONS[z_e.shape[-1]](z0, target)
        got = casimir_values(z0)
        if any(abs(float(got[k]) - v) > LEVEL_SET_RTOL * max(abs(v), 1.0) for k, v in target.items()):
            raise NumericalError("projection onto the Casimir level set failed")
    return z0 * scales
