"""First-order growth of each mode under a small dissipation (dissipation-induced instability).

With the linearisation L (ideal fluid) and the probe's force Jacobian L' = d(force_term)/d mu
(``dynamics.force_jacobian``: the same force model the forced pipeline uses), the damped
linearisation is L + eps L'.  For a simple eigenvalue lambda with right and left eigenvectors
v, w (L v = lambda v, w* L = lambda w*),

    d lambda / d eps = w* L' v / (w* v)        (first-order perturbation theory),

and for an eigenvalue of multiplicity k the same with the k x k matrix (W* V)^-1 W* L' V,
whose diagonal is reported.  Re(d lambda/d eps) > 0 on the imaginary axis means the
dissipation destabilises the mode (Bloch, Krishnaprasad, Marsden & Ratiu 1994); it is the
negative-energy modes that can do so.

The probe is the config's own ``hydrodynamics`` when present (eps = 1 is the config), else
``default_probe``: roll and pitch damping only, K_p = -c I1 / tau, M_q = -c I2 / tau with
c = ``PROBE_FRACTION`` and tau = sqrt(a / g) the Froude time.  It applies no force and no
yaw moment, so P.Gamma, |P|^2, |Gamma|^2 and Pi3 stay conserved: only the energy decays.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics
from vehstab.physics.forces import Derivative, Hydrodynamics
from vehstab.stability.modes.modes import CLUSTER_RTOL, Mode, PointProblem
from vehstab.physics.scaling import froude_time

Array = NDArray[np.float64]
PROBE_FRACTION = 0.01          # default probe: 1 % of I_i / tau in roll and pitch
DESTABILISED_RTOL = 1e-9       # Re dlambda/deps above this * ||L'|| counts as destabilising


def default_probe(problem: PointProblem) -> tuple[Hydrodynamics, str]:
    """Roll and pitch damping of a problem-scaled size, and its description."""
    tau = float(froude_time(problem.mp)[0])
    inertia = problem.mp.inertia_diag[0]
    k_p, m_q = -PROBE_FRACTION * inertia[0] / tau, -PROBE_FRACTION * inertia[1] / tau
    hydro = Hydrodynamics(derivatives=(Derivative("K_p", k_p), Derivative("M_q", m_q)))
    text = (f"roll and pitch damping K_p = {k_p:.4g}, M_q = {m_q:.4g} kg m^2/s "
            f"({PROBE_FRACTION:g} I1/tau, {PROBE_FRACTION:g} I2/tau; tau = sqrt(a/g) = {tau:.4g} s)")
    return hydro, text


def probe_jacobian(problem: PointProblem, hydro: Hydrodynamics, rho: float) -> Array:
    """L' in the balanced coordinates of ``problem`` (1/s per unit eps)."""
    raw = dynamics.force_jacobian(problem.mp, dynamics.Forcing(hydro, rho), problem.mu[None, :])[0]
    return raw * problem.d[None, :] / problem.d[:, None]


def first_order_growth(problem: PointProblem, modes: list[Mode], d_jac: Array) -> list[complex | None]:
    """d lambda / d eps of each on-axis mode (None for the others), in 1/s per unit eps."""
    out: list[complex | None] = [None] * len(modes)
    scale = max(problem.scale, np.finfo(float).tiny)
    n = problem.jac.shape[0]
    done = [False] * len(modes)
    for i, mode in enumerate(modes):
        if mode.kind != "oscillation" or done[i]:
            continue
        members = [j for j, other in enumerate(modes) if other.kind == "oscillation" and not done[j]
                   and abs(other.eigenvalue - mode.eigenvalue) <= CLUSTER_RTOL * scale]
        lam = mode.eigenvalue
        v = np.stack([problem.kernel @ modes[j].vector for j in members], axis=-1)       # (n, k)
        u, _, _ = np.linalg.svd(problem.jac - lam * np.eye(n))
        w = u[:, -len(members):]                                                        # left null space
        reduced = np.linalg.solve(w.conj().T @ v, w.conj().T @ d_jac @ v)
        for k, j in enumerate(members):
            out[j] = complex(reduced[k, k])
            done[j] = True
    return out


def destabilised(growth: list[complex | None], d_jac: Array) -> list[bool]:
    tol = DESTABILISED_RTOL * max(float(np.linalg.norm(d_jac)), np.finfo(float).tiny)
    return [g is not None and g.real > tol for g in growth]
