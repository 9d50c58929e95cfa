"""Leonard's closed-form stability conditions (Theorems 1-3), as cross-checks of the ideal layer.

``THEOREMS`` maps an id to a ``closed_form.ClosedForm`` whose check returns, for a batch,
where the theorem's hypotheses hold and the two sides of each condition lhs > rhs.  Every
theorem needs Leonard's structure of the generalized inertia (``leonard_structure``):
diagonal J and M, D = m l hat(e3).  Conditions and their corrected signs follow
docs/physics.md ("Leonard's theorems"), which fixes the OCR text of Theorem 2.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.dynamics import velocities
from vehstab.physics.integrals import symmetry_axes
from vehstab.physics.mass_properties import MassProperties
from vehstab.stability.closed_form import ClosedForm, ClosedFormCheck, Condition
from vehstab.stability.verdicts import Verdict

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]


def _component(a: Array, idx: NDArray[np.int64]) -> Array:
    """a[..., idx] with a per-point index."""
    return np.take_along_axis(a, idx[..., None], axis=-1)[..., 0]


_AXIAL_RTOL = 1e-12


def leonard_structure(mp: MassProperties, rtol: float) -> Mask:
    """Where the generalized inertia has the structure Theorems 1-3 assume, (...) mask:
    J and M diagonal and D = m l hat(e3), each other entry of G within rtol of
    sqrt(G_aa G_bb).  Added-mass couplings (Y_rdot, Z_qdot, ...) break it; the theorems'
    closed forms then do not apply, and the numerics alone decide."""
    return mp.leonard_coupling <= rtol


def axial_axis(mp: MassProperties, mu: Array) -> NDArray[np.int64]:
    """The body axis b_k (0, 1, 2) along which Omega and v both lie, with Gamma = e3 in
    9-D; -1 when the state is not of that form.  Read off the state, so the theorems
    apply to any family that produces such a state.  Omega is weighed by the length
    scale a so that both terms are speeds (m/s)."""
    omega, v = velocities(mp, mu)
    weight = np.abs(omega) * mp.length_scale[..., None] + np.abs(v)
    k = np.argmax(weight, axis=-1)
    total = weight.sum(axis=-1)
    off = total - np.take_along_axis(weight, k[..., None], axis=-1)[..., 0]
    ok = off <= _AXIAL_RTOL * total
    if mu.shape[-1] == 9:
        ok &= np.all(np.abs(mu[..., 6:9] - np.array([0.0, 0.0, 1.0])) <= _AXIAL_RTOL, axis=-1)
    return np.where(ok, k, -1)


def theorem_1(mp: MassProperties, axis: NDArray[np.int64], mu: Array, symmetry_rtol: float) -> ClosedFormCheck:
    """Coincident centres, axisymmetric about the motion axis b_k, P_k != 0:
    stable if (Pi_k / P_k)^2 > 4 I_perp (1/m_k - 1/m_perp); unstable if reversed.
    Stated for b3 in the paper; any axis by relabelling."""
    k = np.maximum(axis, 0)
    j = (k + 1) % 3
    m_k, m_j = _component(mp.mass_diag, k), _component(mp.mass_diag, j)
    i_j = _component(mp.inertia_diag, j)
    pi_k, p_k = _component(mu[..., 0:3], k), _component(mu[..., 3:6], k)
    # The same symmetry test that adds the integral Pi_k to the energy-Casimir test.
    symmetric = _component(symmetry_axes(mp, 6, symmetry_rtol), k)
    applies = (mp.cg_offset == 0) & (axis >= 0) & symmetric & (p_k != 0) & leonard_structure(mp, symmetry_rtol)
    with np.errstate(divide="ignore", invalid="ignore"):
        lhs = np.where(p_k != 0, (pi_k / np.where(p_k != 0, p_k, 1.0)) ** 2, np.nan)
    rhs = 4.0 * i_j * (1.0 / m_k - 1.0 / m_j)
    return ClosedFormCheck(applies, lhs[..., None], rhs[..., None], (4.0 * i_j / m_k)[..., None])


def theorem_2(mp: MassProperties, axis: NDArray[np.int64], mu: Array, symmetry_rtol: float) -> ClosedFormCheck:
    """l != 0, Gamma = e3, translation along horizontal b_k (k = 1, 2) without spin:
    stable if m_k > m_j, m g l > 0 and m g l > (1/m_k - 1/m3) P_k^2 (docs/physics.md, "Leonard's theorems")."""
    k = np.where(axis == 1, 1, 0)
    j = 1 - k
    m_k, m_j, m3 = _component(mp.mass_diag, k), _component(mp.mass_diag, j), mp.mass_diag[..., 2]
    p_k = _component(mu[..., 3:6], k)
    omega, v = velocities(mp, mu)
    no_spin = np.linalg.norm(omega, axis=-1) * mp.length_scale <= _AXIAL_RTOL * np.linalg.norm(v, axis=-1)
    applies = ((mp.cg_offset != 0) & (axis >= 0) & (axis != 2) & (p_k != 0) & no_spin
               & leonard_structure(mp, symmetry_rtol))
    lhs = np.stack([m_k, mp.mgl, mp.mgl], axis=-1)
    rhs = np.stack([m_j, np.zeros_like(m_k), (1.0 / m_k - 1.0 / m3) * p_k**2], axis=-1)
    moment = mp.mass * mp.gravity * mp.length_scale                 # m g a, N m
    scale = np.stack([m_k, moment, np.maximum(moment, p_k**2 / m_k)], axis=-1)
    return ClosedFormCheck(applies, lhs, rhs, scale)


def theorem_3(mp: MassProperties, axis: NDArray[np.int64], mu: Array, symmetry_rtol: float) -> ClosedFormCheck:
    """l != 0, axisymmetric about b3, rising or falling along b3 with spin.

    Two conditions, because the spin enters only one of them:

    * spectral: m g l > (1/m3 - 1/m1) P3^2 - Pi3^2 / (4 (I1 - m^2 l^2 / m1)), with
      I1 - m^2 l^2/m1 = 1/A11 (docs/physics.md, "Leonard's theorems"); reversed, the motion
      is spectrally unstable;
    * energy-Casimir: m g l > (1/m3 - 1/m1) P3^2 (Leonard's eq. (46)).  The genuine
      integrals (Casimirs and Pi3) have spin-independent Hessians at this nongeneric
      point, so this spin-free condition is all they certify; between the two the motion
      is spectrally stable through gyroscopic coupling.  The paper's Fig. 4 states the
      first condition as stability; without the sub-Casimirs, which are not conserved off
      the stratum P || Gamma, that is not proven here ("Corrections to the paper").
    """
    m1, _, m3 = np.moveaxis(mp.mass_diag, -1, 0)
    applies = ((mp.cg_offset != 0) & (axis == 2) & symmetry_axes(mp, 9, symmetry_rtol)[..., 2]
               & leonard_structure(mp, symmetry_rtol))
    i_eff = 1.0 / mp.inv_a[..., 0, 0]
    munk = (1.0 / m3 - 1.0 / m1) * mu[..., 5] ** 2
    spectral_rhs = munk - mu[..., 2] ** 2 / (4.0 * i_eff)
    moment = np.maximum.reduce([mp.mass * mp.gravity * mp.length_scale, mu[..., 5] ** 2 / m3,
                                mu[..., 2] ** 2 / i_eff])
    return ClosedFormCheck(applies, np.stack([mp.mgl, mp.mgl], axis=-1), np.stack([spectral_rhs, munk], axis=-1),
                           np.stack([moment, moment], axis=-1))


def _theorem(number: int, check, *conditions: Condition) -> ClosedForm:
    # A theorem proves Lyapunov stability when its conditions hold; where only a sufficient
    # condition fails (Theorem 3's band) the motion is spectrally stable at best.
    return ClosedForm(f"leonard1997-theorem{number}", conditions, check, Verdict.LYAPUNOV_STABLE,
                      Verdict.SPECTRALLY_STABLE)


THEOREMS: dict[str, ClosedForm] = {form.id: form for form in (
    _theorem(1, theorem_1, Condition("spin", "(Pi_k/P_k)^2 > 4 I_perp (1/m_k - 1/m_perp)")),
    _theorem(2, theorem_2, Condition("axis", "m_k > m_j (not the longer horizontal axis)"),
             Condition("bottom-heavy", "m g l > 0 (bottom-heavy)"),
             Condition("pitch", "m g l > (1/m_k - 1/m3) P_k^2 (pitch)")),
    _theorem(3, theorem_3,
             Condition("spectral", "m g l > (1/m3 - 1/m1) P3^2 - Pi3^2 / (4 (I1 - m^2 l^2/m1)) (spectral)",
                       "necessary"),
             Condition("energy-casimir", "m g l > (1/m3 - 1/m1) P3^2 (energy-Casimir, eq. (46))", "sufficient")),
)}
THEOREM_IDS = tuple(THEOREMS)
