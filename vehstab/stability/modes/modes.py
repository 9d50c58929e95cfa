"""Modes of a steady motion: frequency, growth, kind, Krein (energy) sign, label and shape.

Everything is computed from the pieces the pipeline already forms (docs/physics.md, "Modes and
Krein signatures"), in the balanced coordinates of ``scaling.balanced_scales``:

* the restricted linearisation M = Z^T L Z on the common kernel Z of the conserved
  gradients (``spectrum.restricted_linearisation``);
* the restricted second variation S = Z^T Hess(H - sum_k lambda_k g_k) Z, whose quadratic
  form the linearised flow conserves (M^T S + S M = 0 for every admissible lambda).

The energy sign of a mode lambda = i omega (omega > 0, eigenvector y) is sign(y* S y).
Casimir-only free multipliers do not change it: their zero-gradient combination is
constant on the leaf, so its Hessian vanishes on the leaf's tangent, which holds every
eigenvector of a nonzero eigenvalue.  A free multiplier that moves a symmetry integral
(Pi_i) does: that is a frame rotating about b_i.  The *body frame* takes the multipliers
whose symmetry components are zero where the family allows it (Pi3's own multiplier at
l != 0 is fixed, but its Hessian is zero, so it does not enter S).

Eigenvalues of M that vanish are not listed: rank(G) structural zeros are not in M at all,
and at a nongeneric point (P || Gamma) dim Z - dim(T_leaf cap Z) more zeros point off the
symplectic leaf (``transverse_zeros``).  Zeros that remain inside the leaf are ``neutral``
modes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics, integrals
from vehstab.physics.mass_properties import MassProperties
from vehstab.physics.scaling import scaled_pieces
from vehstab.stability.energy_casimir import energy_casimir_margin, multipliers
from vehstab.stability.spectrum import restricted_linearisation

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")      # SNAME order u v w p q r
LABEL_SHARE = 0.25          # a DOF names the mode when it carries >= 25 % of its kinetic energy
SIGN_RTOL = 1e-8            # |y* S y| below this * |S y| |y|: no sign (Krein-null: a collision)
CLUSTER_RTOL = 1e-7         # eigenvalues closer than this * ||M|| share an eigenspace
SHAPE_RTOL = 1e-10          # shape components below this * the block's largest are printed as 0
LEAD_RTOL = 1e-6            # energy shares within this of the largest tie: the first (SNAME order) leads
LEAF_RTOL = 1e-6            # an eigenvector farther than this from range Lambda leaves the leaf


@dataclass
class PointProblem:
    """The scaled linear problem at one equilibrium (balanced coordinates, see module doc).

    ``frame_s`` is the free-direction Hessian S1_j = -Z^T Hess(sum_k N_kj g_k) Z of each
    free multiplier direction j; ``sym_free`` says which of them move a symmetry integral.
    """

    mp: MassProperties
    mu: Array
    group: tuple
    d: Array
    e_ref: float
    sizes: Array
    kernel: Array
    jac: Array
    restricted: Array
    s_body: Array
    lam_body: Array
    free: Array
    frame_s: list = field(default_factory=list)
    sym_free: list = field(default_factory=list)
    leaf: Array | None = None
    hess_h: Array | None = None
    dd: Array | None = None
    in_span: bool = True

    @property
    def scale(self) -> float:
        """||M||_F, the scale of the eigenvalues (1/s)."""
        return float(np.linalg.norm(self.restricted))


def integral_hessian(c: Array, quad: Array, weights: Array, dd: Array) -> Array:
    """sum_k c_k (Hessian of the k-th scaled integral), batched (N, n, n): Q_k * dd * weights_k,
    as in the energy-Casimir test."""
    return np.einsum("nk,kij->nij", c * weights, quad) * dd


def body_frame(lam: Array, free: Array, group: tuple) -> Array:
    """Multipliers (N, K) of the body frame: along the free directions (N, K, k), cancel the
    symmetry integrals' multipliers in the least-squares sense (no rotating frame)."""
    sym = np.array([not g.casimir for g in group])
    if not (free.shape[-1] and sym.any()):
        return lam
    t = -np.einsum("nij,nj->ni", np.linalg.pinv(free[:, sym, :]), lam[:, sym])
    return lam + np.einsum("nkj,nj->nk", free, t)


def point_problem(mp: MassProperties, mu: Array, group: tuple, rank_tol: float,
                  span_rtol: float = 1e-8, shaping: Any = None) -> PointProblem:
    """Assemble ``PointProblem`` for one point (``mp`` a batch of one, ``mu`` (n,)) from
    ``scaling.scaled_pieces``, the SVD kernel and ``energy_casimir.multipliers`` (of the
    shaped Hamiltonian with ``shaping``)."""
    mu2 = mu[None, :]
    pc = scaled_pieces(mp, mu2, group, shaping)
    d, dd, quad = pc["d"], pc["dd"], pc["quad"]
    r = int(np.sum(pc["s"] > rank_tol, axis=-1)[0])
    kernel = pc["u"][..., r:]
    lam, free, resid = multipliers(pc["grad_h"], pc["u"], pc["s"], pc["vt"], r)
    lam = body_frame(lam, free, group)
    weights = 1.0 / pc["sizes"]
    z = kernel[0]
    lu, ls, _ = np.linalg.svd(dynamics.poisson_tensor(mu2)[0] / d[0][:, None])
    leaf = lu[:, :int(np.sum(ls > LEAF_RTOL * max(ls[0], np.finfo(float).tiny)))]
    restrict = lambda m: z.T @ m[0] @ z                                 # noqa: E731
    s_body = restrict(pc["hess_h"] - integral_hessian(lam, quad, weights, dd))
    frame_s = [-restrict(integral_hessian(free[..., j], quad, weights, dd)) for j in range(free.shape[-1])]
    sym = np.array([not g.casimir for g in group])
    sym_free = [bool(np.any(np.abs(free[0][sym, j]) > 1e-9)) for j in range(free.shape[-1])]
    return PointProblem(mp=mp, mu=mu, group=group, d=d[0], e_ref=float(pc["e_ref"][0]), sizes=pc["sizes"][0],
                        kernel=z, jac=pc["jac"][0], restricted=restricted_linearisation(pc["jac"], kernel)[0],
                        s_body=s_body, leaf=leaf, lam_body=lam[0], free=free[0], frame_s=frame_s, sym_free=sym_free,
                        hess_h=pc["hess_h"], dd=dd, in_span=bool(resid[0] <= span_rtol))


def group_from_names(names: tuple[str, ...], n: int) -> tuple:
    """The conserved set a result used, rebuilt from its names (``BatchAnalysis.conserved``)."""
    axes = tuple(f"Pi{k + 1}" in names for k in range(3))
    return integrals.conserved_set(n, axes)


# --------------------------------------------------------------------------- eigen-structure

@dataclass(frozen=True)
class Mode:
    """One mode: eigenvalue (1/s), right eigenvector y in Z coordinates, energy e = y* S y / (||S|| |y|^2)."""

    eigenvalue: complex
    vector: CArray
    energy: float | None
    kind: str


def krein_energies(s: Array, y: CArray) -> Array:
    """Re(y* S y) / (|S y| |y|) of each column of y, batched: s (..., n, n), y (..., n, m).

    The cosine between y and S y, so the scale of the mode does not enter: a slow mode's
    energy y* S y is proportional to its frequency, but so is |S y|; it vanishes only where
    y is Krein-null (a collision), which ``SIGN_RTOL`` detects."""
    sy = s @ y
    norm = np.linalg.norm(sy, axis=-2) * np.linalg.norm(y, axis=-2)
    return np.real(np.sum(y.conj() * sy, axis=-2)) / np.where(norm > 0, norm, 1.0)


def _on_axis_cluster(w: CArray, y: CArray, s: Array, members: NDArray[np.intp], secondary: Array) -> list[Mode]:
    """Diagonalise the Krein form y* S y on one eigenspace of on-axis eigenvalues (and,
    where it leaves a choice, ``secondary``: see ``_diagonalised_cluster``)."""
    basis = y[:, members]
    if len(members) == 1:
        return [Mode(complex(w[members[0]]), basis[:, 0], float(krein_energies(s, basis)[0]), "oscillation")]
    try:
        return _diagonalised_cluster(w[members], basis, s, secondary)
    except np.linalg.LinAlgError:
        # A defective eigenvalue (a collision exactly at this point): no basis to diagonalise.
        return [Mode(complex(w[members[k]]), basis[:, k], float(e), "oscillation")
                for k, e in enumerate(krein_energies(s, basis))]


def _diagonalised_cluster(w: CArray, basis: CArray, s: Array, secondary: Array) -> list[Mode]:
    """S-orthogonal modes of one eigenspace: the generalised Hermitian problem
    form c = e gram c, then, inside each set of equal energies e (where any unitary mix is
    as good, e.g. the two tilts of an axisymmetric vehicle), the eigenvectors of
    ``secondary``, so that the basis (and so labels and shapes) does not depend on the
    basis LAPACK happened to return."""
    form = basis.conj().T @ s @ basis
    form = 0.5 * (form + form.conj().T)
    gram = basis.conj().T @ basis
    chol = np.linalg.cholesky(gram)
    inv = np.linalg.inv(chol)
    vals, vecs = np.linalg.eigh(inv @ form @ inv.conj().T)
    vectors = basis @ (inv.conj().T @ vecs)          # gram-orthonormal: V* V = I
    start, size = 0, max(float(np.max(np.abs(vals))), np.finfo(float).tiny)
    while start < len(vals):
        stop = start + 1
        while stop < len(vals) and vals[stop] - vals[start] <= CLUSTER_RTOL * size:
            stop += 1
        if stop - start > 1:
            vectors[:, start:stop] = _canonical_basis(vectors[:, start:stop], secondary)
        start = stop
    energy = krein_energies(s, vectors)
    return [Mode(complex(np.mean(w)), vectors[:, k], float(energy[k]), "oscillation") for k in range(basis.shape[1])]


def _canonical_basis(block: CArray, secondary: Array) -> CArray:
    """An orthonormal basis of span(block) made of eigenvectors of the form ``secondary``
    restricted to it: unique up to phases where those eigenvalues are distinct."""
    q, _ = np.linalg.qr(block)
    t = q.conj().T @ secondary @ q
    _, rotation = np.linalg.eigh(0.5 * (t + t.conj().T))
    return q @ rotation


def dof_form(problem: PointProblem) -> Array:
    """sum_k (k + 1) E_k: the kinetic energy of DOF k (SNAME order: m_i |dv_i|^2, then
    I_i |dOmega_i|^2) weighted by its rank, as a symmetric form on restricted coordinates.
    Its eigenvectors inside a degenerate eigenspace separate the DOFs as far as they go."""
    n = problem.mu.shape[0]
    rows = np.zeros((6, n))
    rows[:, 0:6] = dynamics.velocity_jacobian(problem.mp)[0]         # (dv, dOmega) = dnu/d(Pi, P) (dPi, dP)
    maps = rows @ (problem.d[:, None] * problem.kernel)            # (6, m): y -> (dv, dOmega)
    weights = np.arange(1, 7) * np.concatenate([problem.mp.mass_diag[0], problem.mp.inertia_diag[0]])
    return maps.T @ (weights[:, None] * maps)


def _off_leaf(problem: PointProblem, y: CArray) -> Array:
    """Relative distance of each eigenvector Z y from the leaf's tangent T = range d^-1 Lambda."""
    v = problem.kernel @ y
    resid = v - problem.leaf @ (problem.leaf.conj().T @ v)
    return np.linalg.norm(resid, axis=0) / np.maximum(np.linalg.norm(v, axis=0), np.finfo(float).tiny)


def find_modes(problem: PointProblem, growth_tol: float, s: Array | None = None) -> tuple[list[Mode], int]:
    """The modes on the symplectic leaf (one per pair, quartet or neutral zero), and the
    number of eigenvalues of M whose eigenvectors leave the leaf (at a nongeneric point
    they rotate at the spin rate, or are zeros at rest).  ``s`` is the second variation
    that defines the signs (body frame by default)."""
    s = problem.s_body if s is None else s
    m = problem.restricted
    if not m.shape[0]:
        return [], 0
    w, y = np.linalg.eig(m)
    scale = max(problem.scale, np.finfo(float).tiny)
    zero = np.abs(w) <= growth_tol
    off = (_off_leaf(problem, y) > LEAF_RTOL) & ~zero
    expected = transverse_count(problem)
    modes: list[Mode] = []
    axis = ~zero & ~off & (np.abs(w.real) <= growth_tol) & (w.imag > 0)
    done = np.zeros(len(w), bool)
    for i in np.flatnonzero(axis):
        if done[i]:
            continue
        members = np.flatnonzero(axis & ~done & (np.abs(w - w[i]) <= CLUSTER_RTOL * scale))
        done[members] = True
        modes.extend(_on_axis_cluster(w, y, s, members, dof_form(problem)))
    growing = ~zero & ~off & (w.real > growth_tol) & (w.imag >= -growth_tol)
    for i in np.flatnonzero(growing):
        if done[i]:
            continue
        members = np.flatnonzero(growing & ~done & (np.abs(w - w[i]) <= CLUSTER_RTOL * scale))
        done[members] = True
        # A repeated root (e.g. the two tilts of an axisymmetric riser) has no preferred
        # eigenvectors: take the canonical basis of its eigenspace.
        basis = y[:, members] if len(members) == 1 else _canonical_basis(y[:, members], dof_form(problem))
        kind = "divergence" if abs(w[i].imag) <= growth_tol else "unstable_oscillation"
        modes.extend(Mode(complex(w[i].real, abs(w[i].imag)), basis[:, k], None, kind) for k in range(len(members)))
    neutral = max(int(zero.sum()) - max(expected - int(off.sum()), 0), 0)
    for i in np.flatnonzero(zero)[np.argsort(_off_leaf(problem, y[:, zero]))][:neutral]:
        modes.append(Mode(0j, y[:, i], None, "neutral"))
    modes.sort(key=lambda mode: (-mode.eigenvalue.imag, -mode.eigenvalue.real))
    return modes, max(expected, int(off.sum()))


def energy_sign(energy: float | None) -> int | None:
    if energy is None or abs(energy) <= SIGN_RTOL:
        return None
    return 1 if energy > 0 else -1


def transverse_count(problem: PointProblem) -> int:
    """dim Z - dim(T cap Z): the directions of Z that leave the symplectic leaf.

    T = range Lambda(mu_e); T cap Z loses one dimension per independent symmetry vector
    field X_g = Lambda grad g (grad g . Lambda x = -X_g . x); zero at a generic point.
    """
    lam_t = dynamics.poisson_tensor(problem.mu[None, :])[0]
    fields = np.array([lam_t @ integrals.gradients((g,), problem.mu[None, :])[0, :, 0] / problem.d
                       for g in problem.group if not g.casimir]).reshape(-1, problem.mu.shape[0])
    lost = int(np.sum(np.linalg.svd(fields, compute_uv=False) > LEAF_RTOL * problem.e_ref)) if len(fields) else 0
    lost = min(lost, len(fields))
    return max(problem.kernel.shape[1] - (problem.leaf.shape[1] - lost), 0)


# --------------------------------------------------------------------------- labels and shapes

def si_vector(problem: PointProblem, y: CArray) -> CArray:
    """A mode's state perturbation in SI units, delta mu = d * Z y."""
    return problem.d * (problem.kernel @ y)


def mode_velocities(problem: PointProblem, y: CArray) -> tuple[CArray, CArray, CArray | None]:
    """(delta Omega, delta v, delta Gamma) of a mode; Omega and v are linear in (Pi, P)."""
    dmu = si_vector(problem, y)
    d_omega, d_v = dynamics.velocities(problem.mp, dmu[None, :])
    return d_omega[0], d_v[0], (dmu[6:9] if dmu.shape[0] == 9 else None)


def dof_energy_shares(mp: MassProperties, d_omega: CArray, d_v: CArray) -> Array:
    """Kinetic-energy share of each DOF (surge, sway, heave, roll, pitch, yaw) of modes with
    velocities (..., 3): m_i |dv_i|^2 and I_i |dOmega_i|^2 over their sum (0 where the
    mode has no velocity).  Batched; the one labelling measure of both verdict layers."""
    parts = np.concatenate([mp.mass_diag * np.abs(d_v) ** 2, mp.inertia_diag * np.abs(d_omega) ** 2], axis=-1)
    total = parts.sum(axis=-1, keepdims=True)
    return parts / np.where(total > 0, total, 1.0)


def label_from_shares(shares: Array, names: tuple[str, ...] = DOF_NAMES) -> str:
    """Every DOF carrying at least ``LABEL_SHARE`` of the energy, in SNAME order, joined by
    '-' (e.g. 'sway-yaw'); the largest alone if none does."""
    chosen = [k for k in range(6) if shares[k] >= LABEL_SHARE] or [int(np.argmax(shares))]
    return "-".join(names[k] for k in chosen)


def energy_shares(problem: PointProblem, y: CArray) -> Array:
    """``dof_energy_shares`` of one mode of ``problem``."""
    d_omega, d_v, _ = mode_velocities(problem, y)
    return dof_energy_shares(problem.mp, d_omega[None], d_v[None])[0]     # mp: a batch of one


def mode_label(problem: PointProblem, y: CArray) -> str:
    """``label_from_shares`` of the mode; rotation about the axis the motion spins about
    is called 'spin'."""
    shares = energy_shares(problem, y)
    omega_e, _ = dynamics.velocities(problem.mp, problem.mu[None, :])
    names = list(DOF_NAMES)
    spin_axis = int(np.argmax(np.abs(omega_e[0])))
    if np.abs(omega_e[0, spin_axis]) > 1e-9 * (1.0 + np.linalg.norm(omega_e[0])) and \
            np.sum(np.abs(omega_e[0]) > 1e-9 * np.linalg.norm(omega_e[0])) == 1:
        names[3 + spin_axis] = "spin"
    return label_from_shares(shares, tuple(names))


def mode_shape(problem: PointProblem, y: CArray) -> dict[str, list]:
    """The eigenvector in the body frame, {Omega (rad/s), v (m/s), Gamma}, as [re, im] pairs,
    scaled to a kinetic energy 1/2 Re(dPi* dOmega + dP* dv) of 1 J and rotated in phase so
    that the velocity component with the largest energy share is real and positive.

    Shares within ``LEAD_RTOL`` of the largest tie (a circular mode of an axisymmetric
    vehicle shares its energy equally between two DOFs, and round-off picks either), and
    the first of them in SNAME order leads, so the phase does not depend on the BLAS."""
    d_omega, d_v, d_gamma = mode_velocities(problem, y)
    dmu = si_vector(problem, y)
    energy = 0.5 * float(np.real(np.vdot(dmu[0:3], d_omega) + np.vdot(dmu[3:6], d_v)))
    shares = energy_shares(problem, y)
    k = int(np.flatnonzero(shares >= (1.0 - LEAD_RTOL) * np.max(shares))[0])
    lead = np.concatenate([d_v, d_omega])[k]
    factor = (np.conj(lead) / abs(lead) if abs(lead) > 0 else 1.0) / np.sqrt(max(energy, np.finfo(float).tiny))
    def pairs(z: CArray) -> list[list[float]]:
        z = z * factor
        # Round-off (e.g. 1e-17 in a decoupled block) is printed as 0, relative to the block's size.
        floor = SHAPE_RTOL * float(np.max(np.abs(z), initial=0.0))
        return [[float(c.real) if abs(c.real) > floor else 0.0, float(c.imag) if abs(c.imag) > floor else 0.0]
                for c in z]
    return {"Omega": pairs(d_omega), "v": pairs(d_v), "Gamma": None if d_gamma is None else pairs(d_gamma)}


def mode_dict(problem: PointProblem, mode: Mode) -> dict:
    """The JSON layout of one mode (docs/modes.md)."""
    growth = mode.eigenvalue.real if mode.kind != "oscillation" else 0.0
    out = {"frequency": abs(mode.eigenvalue.imag), "growth_rate": growth,
           "kind": mode.kind, "energy_sign": energy_sign(mode.energy),
           "label": mode_label(problem, mode.vector), "shape": mode_shape(problem, mode.vector)}
    return out


# --------------------------------------------------------------------------- certificate frame

def certificate_frame(problem: PointProblem, margin_tol: float) -> dict | None:
    """The rotating frame of a certificate that needed a free symmetry multiplier, or None.

    Re-runs ``energy_casimir_margin`` on this point; when its best multipliers differ from
    the body frame's in a symmetry component, the frame rotates about b_i at that
    multiplier's value lambda_Pi_i (rad/s: H over Pi_i) and S is S_body + sum_j t_j S1_j.
    """
    if not problem.free.shape[-1] or not any(problem.sym_free):
        return None
    w = np.linalg.eigvalsh(problem.s_body)
    if len(w) and max(w[0], -w[-1]) > margin_tol * np.linalg.norm(problem.s_body):
        return None             # the body frame is definite already: no rotating frame was needed
    quad, _ = integrals.stack(problem.group)
    weights = 1.0 / problem.sizes
    ec = energy_casimir_margin(problem.hess_h, problem.kernel[None], problem.lam_body[None], problem.free[None],
                               quad, weights[None], problem.dd, np.array([problem.in_span]))
    if not (ec.margin[0] > margin_tol):
        return None
    lam_best = ec.multipliers[0]
    t, *_ = np.linalg.lstsq(problem.free, lam_best - problem.lam_body, rcond=None)
    sym = [k for k, g in enumerate(problem.group) if not g.casimir]
    rate = {problem.group[k].name: float(lam_best[k] * problem.e_ref / problem.sizes[k]) for k in sym}
    if ec.limit[0]:
        return None             # the supremum is a limit t -> inf: no finite frame to report
    s_frame = problem.s_body + sum(t[j] * problem.frame_s[j] for j in range(len(t)))
    return {"rotation_rate": rate, "s": s_frame}
