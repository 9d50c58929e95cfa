"""Batched body-frame Krein summary over a whole ``BatchAnalysis`` (for stability maps).

The per-point report (``modes.find_modes``) also labels and normalises every mode; a map
only needs two flags per point, computed here with stacked eigen-decompositions from the
same ``modes.point_problem`` algebra, batched:

* ``negative_energy``: on the imaginary axis, modes of both energy signs exist on the leaf
  (the minority sign is the negative-energy one that dissipation can destabilise);
* ``complex_lead``: the fastest-growing eigenvalue has an imaginary part (a quartet: a
  Hamiltonian-Hopf side) rather than being real (a divergence side).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics
from vehstab.stability.energy_casimir import multipliers
from vehstab.stability.modes.modes import (LEAF_RTOL, SIGN_RTOL, body_frame, group_from_names, integral_hessian,
                                     krein_energies)
from vehstab.physics.scaling import scaled_pieces
from vehstab.stability.results import BatchAnalysis
from vehstab.stability.spectrum import restricted_linearisation

Array = NDArray[np.float64]


def _body_frame_s(mp: Any, mu: Array, group: tuple, rank: int) -> tuple[Array, Array, Array, Array]:
    """Kernel Z, M = Z^T L Z, S_body and the scales d for points sharing group and rank
    (``scaling.scaled_pieces`` and ``modes.body_frame``, batched)."""
    pc = scaled_pieces(mp, mu, group)
    kernel = pc["u"][..., rank:]
    lam, free, _ = multipliers(pc["grad_h"], pc["u"], pc["s"], pc["vt"], rank)
    lam = body_frame(lam, free, group)
    zt = np.swapaxes(kernel, -1, -2)
    s_body = zt @ (pc["hess_h"] - integral_hessian(lam, pc["quad"], 1.0 / pc["sizes"], pc["dd"])) @ kernel
    return kernel, restricted_linearisation(pc["jac"], kernel), s_body, pc["d"]


def krein_flags(batch: BatchAnalysis) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(negative_energy, complex_lead), shape (N,), for every point of ``batch`` (its ideal layer)."""
    points, ideal = batch.points, batch.ideal
    cert, growth_tol = ideal.certificate, ideal.growth_tol
    n_pts = len(batch)
    negative = np.zeros(n_pts, bool)
    complex_lead = np.zeros(n_pts, bool)
    ok = points.ok
    keys = np.stack([points.model_dim, cert.conserved_set, ideal.spectrum.structural_zeros], axis=-1)
    for key in np.unique(keys[ok], axis=0):
        n, cset, rank = (int(k) for k in key)
        idx = np.flatnonzero(ok & np.all(keys == key, axis=-1))
        group = group_from_names(cert.conserved_names[cset], n)
        mp, mu = points.mp.take(idx), points.state[idx, :n]
        kernel, m, s, d = _body_frame_s(mp, mu, group, rank)
        if not m.shape[-1]:
            continue
        w, y = np.linalg.eig(m)
        tol = growth_tol[idx][:, None]
        lead = np.take_along_axis(w, np.argmax(w.real, axis=-1)[:, None], axis=-1)[:, 0]
        complex_lead[idx] = np.abs(lead.imag) > growth_tol[idx]
        # On the leaf: Z y in range(d^-1 Lambda).
        lu, ls, _ = np.linalg.svd(dynamics.poisson_tensor(mu) / d[:, :, None])
        mask = ls > LEAF_RTOL * np.maximum(ls[:, :1], np.finfo(float).tiny)
        v = kernel @ y
        proj = lu @ (mask[:, :, None] * (np.swapaxes(lu, -1, -2) @ v))
        off = np.linalg.norm(v - proj, axis=-2) / np.linalg.norm(v, axis=-2)
        energy = krein_energies(s, y)
        axis = (np.abs(w.real) <= tol) & (w.imag > tol) & (off <= LEAF_RTOL)
        negative[idx] = np.any(axis & (energy > SIGN_RTOL), -1) & np.any(axis & (energy < -SIGN_RTOL), -1)
    return negative, complex_lead
