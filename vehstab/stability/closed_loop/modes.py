"""Named closed-loop modes: every eigenvalue of the forced closed loop (a conjugate pair once)
with its natural frequency, damping ratio, time constant and period, the participation of
each state and of each actuator loop, and a name (docs/autopilot.md, "Closed-loop modes").

Participation of states (Perez-Arriaga, Verghese & Schweppe 1982).  With right eigenvectors
V and left ones W = V^-1 of the closed loop's state matrix, the participation of state k in
mode i is p_ki = V_ki W_ik: it sums to 1 over k, it does not change when an eigenvector is
rescaled (W's row rescales inversely) and it is the sensitivity d lambda_i / d A_kk, so no
unit decides it (a diagonal change of units cancels in V_ki W_ik).  It is computed in the
physical coordinates xi = (u, v, w, p, q, r[, phi, theta], extra states): the balanced,
restricted eigenvectors y are mapped by K = d xi / dy (the velocities nu = dnu/d(Pi, P), the
roll and pitch angles phi = atan2(Gamma2, Gamma3), theta = -asin Gamma1 on |Gamma| = 1), and
W by K^-1, so that sum_k p_ki = 1 still holds exactly.  The share of state k is
|p_ki| / sum_j |p_ji|.  A group (roll = p and phi, a servo's deflection and rate) sums its
states' shares; a group's complex sum, unlike its members', is the same in any coordinates
of the group.

Participation of loops.  Scaling actuator j's gains by kappa_j moves lambda_i by
s_ij = d lambda_i / d kappa_j = -(W b_j)_i (c_j V)_i at kappa = 1 (b_j the actuator's input
column, c_j = G_j C its law's row: the residue of the loop broken at j), in 1/s per unit
relative gain.  The loop's share is |s_ij| / sum_l |s_il|, and the mode's ``loop`` the loop
of the largest share (None where no loop moves the mode).

Name (``mode_names``): the group of largest share (ties: the first in the order surge, sway,
heave, roll, pitch, yaw, then the extra states in ``Control.extra_states`` order) names the
mode when it is an extra state: "heading" (psi), "depth" (z), "int_X" (an integrator),
"servo NAME"; a body group joins every body group holding at least ``LABEL_SHARE`` of the
participation, in that order ("sway-yaw", "heave-pitch"), or is named alone.

Repeated and defective eigenvalues: the members of a repeated eigenvalue (within
``modes.CLUSTER_RTOL`` ||A||_F) share the participation of their eigenspace, sum_i V_ki W_ik
over the members (the diagonal of its spectral projector: the same in every basis of it, so
no LAPACK choice enters); a defective one (condition number above ``DEFECTIVE_COND``, or V
singular) has no participation, no loop and no name.

Order and determinism: modes come in ``spectrum.canonical_order`` (largest real part
first), a pair once with its positive imaginary part, so the first mode is the one that sets
the growth rate.  Nothing depends on LAPACK's order or on an eigenvector's phase or size.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics
from vehstab.physics.control import INTEGRAL_PREFIX, SERVO_PREFIX, SERVO_RATE_SUFFIX
from vehstab.physics.mass_properties import MassProperties
from vehstab.stability.closed_loop.model import LinearModel
from vehstab.repeats import same_rows
from vehstab.stability.eigensystem import Eigensystem, eigensystem
from vehstab.stability.modes.modes import CLUSTER_RTOL, DOF_NAMES, LABEL_SHARE, LEAD_RTOL
from vehstab.stability.spectrum import ORDER_RTOL, canonical_indices

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
BODY_STATES = ("u", "v", "w", "p", "q", "r", "phi", "theta")
_BODY_GROUP = {"u": "surge", "v": "sway", "w": "heave", "p": "roll", "q": "pitch", "r": "yaw", "phi": "roll",
               "theta": "pitch"}
# A loop moves a mode when its sensitivity exceeds this fraction of |lambda| + ||A||_F.
LOOP_RTOL = 1e-9
# A mode whose eigenvalue condition number |v| |w| (w v = 1) exceeds this is (nearly) defective
# (a Jordan block: heading and depth at rest, where nothing restores them): its eigenvector is
# not determined to better than ~eps * kappa^2, so it gets no participation and no name.
DEFECTIVE_COND = 1e6


def state_names(model: LinearModel) -> tuple[str, ...]:
    """The physical coordinates xi of the restricted model (module docstring)."""
    return BODY_STATES[:6 if model.n == 6 else 8] + model.extra


def state_group(state: str) -> str:
    """The group a state of ``state_names`` belongs to: a body DOF (``DOF_NAMES``), heading,
    depth, an integrator int_X, or "servo NAME" (its deflection and rate)."""
    if state in _BODY_GROUP:
        return _BODY_GROUP[state]
    if state.startswith(SERVO_PREFIX):
        base = state[len(SERVO_PREFIX):]
        return f"servo {base[:-len(SERVO_RATE_SUFFIX)] if base.endswith(SERVO_RATE_SUFFIX) else base}"
    if state.startswith(INTEGRAL_PREFIX):
        return state
    return {"psi": "heading", "z": "depth"}[state]


def group_names(states: tuple[str, ...]) -> tuple[str, ...]:
    """The groups of ``states`` in canonical order: body DOFs in SNAME order, then the extra
    states' groups in their order."""
    groups = [state_group(s) for s in states]
    body = [g for g in DOF_NAMES if g in groups]
    return tuple(body + list(dict.fromkeys(g for g in groups if g not in DOF_NAMES)))


def physical_map(mp: MassProperties, model: LinearModel) -> Array:
    """K = d xi / dy (N, m, m): from the balanced restricted coordinates y (x = D Z y) to
    xi = (nu, [phi, theta,] extras) (module docstring)."""
    z = model.tangent() * model.scales[:, :, None]                          # x = D Z y, (N, s, m)
    n, m = model.n, z.shape[-1]
    count = z.shape[0]
    rows = np.zeros((count, m, model.a_open.shape[-1]))
    rows[:, 0:6, 0:6] = dynamics.velocity_jacobian(mp)
    if n == 9:
        g = model.gamma / np.linalg.norm(model.gamma, axis=-1, keepdims=True)
        h2 = g[:, 1] ** 2 + g[:, 2] ** 2
        rows[:, 6, 7], rows[:, 6, 8] = g[:, 2] / h2, -g[:, 1] / h2          # d phi = (G3 dG2 - G2 dG3) / h^2
        rows[:, 7, 6] = -1.0 / np.sqrt(h2)                                   # d theta = -dG1 / sqrt(1 - G1^2)
    rows[:, m - len(model.extra):, n:] = np.eye(len(model.extra))
    return rows @ z


@dataclass(eq=False)
class ClosedLoopModes:
    """The modes of the closed loop at N points, padded to m (the restricted dimension).

    ``eigenvalues`` (N, m) complex, canonical order, a pair once (NaN padding after the
    ``count`` (N,) listed); ``states``, ``groups`` the names of the participation's axes;
    ``participation`` (N, m, len(states)) state shares, each mode's summing to 1;
    ``group_shares`` (N, m, len(groups)); ``loops`` the actuator names; ``loop_sensitivity``
    (N, m, len(loops)) complex d lambda / d kappa (1/s per unit relative gain);
    ``loop_shares`` (N, m, len(loops)); ``names`` (N, m) and ``loop`` (N, m) object;
    ``pair`` (N, m) True for a complex pair (|Im lambda| above ``spectrum.ORDER_RTOL`` max |lambda|,
    the floor below which the canonical order counts an eigenvalue as real).
    """

    eigenvalues: CArray
    count: NDArray[np.int64]
    states: tuple[str, ...]
    groups: tuple[str, ...]
    participation: Array
    group_shares: Array
    loops: tuple[str, ...]
    loop_sensitivity: CArray
    loop_shares: Array
    names: NDArray[np.object_]
    loop: NDArray[np.object_]
    pair: NDArray[np.bool_]

    def __eq__(self, other: object) -> bool:
        """Equal field by field, arrays exactly (NaN padding equal to NaN padding)."""
        if not isinstance(other, ClosedLoopModes):
            return NotImplemented
        for name in vars(self):
            a, b = getattr(self, name), getattr(other, name)
            if isinstance(a, np.ndarray):
                same = a.shape == np.shape(b) and (a.tolist() == b.tolist() if a.dtype == object
                                                   else np.array_equal(a, b, equal_nan=True))
            else:
                same = a == b
            if not same:
                return False
        return True

    def at(self, i: int) -> "ClosedLoopModes":
        """Point i alone (a batch of one), its padding cut off."""
        k = int(self.count[i])
        return ClosedLoopModes(self.eigenvalues[i:i + 1, :k], self.count[i:i + 1], self.states, self.groups,
                               self.participation[i:i + 1, :k], self.group_shares[i:i + 1, :k], self.loops,
                               self.loop_sensitivity[i:i + 1, :k], self.loop_shares[i:i + 1, :k],
                               self.names[i:i + 1, :k], self.loop[i:i + 1, :k], self.pair[i:i + 1, :k])


def _leading(shares: Array) -> NDArray[np.intp]:
    """The first index (last axis) whose share is within LEAD_RTOL of the largest."""
    top = np.max(shares, axis=-1, keepdims=True)
    return np.argmax(shares >= (1.0 - LEAD_RTOL) * top, axis=-1)


def _left_vectors(a: Array, w: CArray, v: CArray, inverse: CArray,
                  regular: NDArray[np.bool_]) -> tuple[CArray, NDArray[np.bool_]]:
    """Left eigenvectors W (N, m, m), rows normalised to W_i V_i = 1, and where V is singular
    (a defective eigenvalue): V^-1 (``inverse``) where V is ``regular``, else each row the
    left null vector of A - lambda_i I (the last left singular vector); (N,) True at the
    singular points."""
    out = inverse.copy()
    for n in np.flatnonzero(~regular):
        for i, lam in enumerate(w[n]):
            u, _, _ = np.linalg.svd(a[n] - lam * np.eye(a.shape[-1]))
            row = u[:, -1].conj()
            dot = row @ v[n, :, i]
            out[n, i] = row / dot if dot != 0 else np.full(a.shape[-1], np.nan)
    return out, ~regular


def _clusters(w: CArray, scale: Array) -> NDArray[np.intp]:
    """(N, m): the index of each eigenvalue's cluster (consecutive in canonical order, within
    ``modes.CLUSTER_RTOL`` ||A||_F of the previous one)."""
    step = np.abs(np.diff(w, axis=-1)) > CLUSTER_RTOL * scale[:, None]
    return np.concatenate([np.zeros((w.shape[0], 1), np.intp), np.cumsum(step, axis=-1)], axis=-1)


def mode_names(group_shares: Array, groups: tuple[str, ...]) -> NDArray[np.object_]:
    """The name of each mode from its group shares (..., len(groups)): the rule of the module
    docstring.  Each distinct choice of groups is named once (a sweep's 10^4 lead modes have a
    handful), not each mode."""
    lead = _leading(group_shares)
    body = np.array([g in DOF_NAMES for g in groups], bool)
    chosen = body & (group_shares >= LABEL_SHARE)
    alone = ~body[lead] | ~chosen.any(axis=-1)
    chosen = np.where(alone[..., None], np.arange(len(groups)) == lead[..., None], chosen)
    flat = chosen.reshape(-1, len(groups))
    out = np.empty(len(flat), object)
    for members in same_rows(flat):
        out[members] = "-".join(g for g, on in zip(groups, flat[members[0]]) if on)
    return out.reshape(lead.shape)


def _real_solve(a: Array, b: CArray) -> CArray:
    """a \\ b for real a (N, m, m) and complex b (N, m, r): one real solve of [Re b, Im b],
    the factors of a real matrix, not of its complex copy (about a quarter of the flops)."""
    r = b.shape[-1]
    x = np.linalg.solve(a, np.concatenate([b.real, b.imag], axis=-1))
    return x[..., :r] + 1j * x[..., r:]


def closed_loop_modes(mp: MassProperties, model: LinearModel, restricted: Array, controlled: tuple[int, ...],
                      actuator_names: tuple[str, ...], lead_only: bool = False,
                      system: Eigensystem | None = None) -> ClosedLoopModes:
    """The named modes of the closed loops ``restricted`` (N, m, m), the balanced restricted
    state matrices of ``model`` (``LinearModel.restricted(a_closed)``), with the loops of the
    actuators ``controlled`` (indices into the model's inputs, named ``actuator_names``);
    ``lead_only``: name and place only the first (deciding) mode (a sweep's column);
    ``system``: ``eigensystem(restricted)`` if the caller has it."""
    count = restricted.shape[0]
    system = eigensystem(restricted) if system is None else system
    order = canonical_indices(system.values)
    w = np.take_along_axis(system.values, order, axis=-1)
    norm = np.linalg.norm(restricted, axis=(-2, -1))
    cluster = _clusters(w, norm)
    if lead_only:
        # Only the first mode is named: the eigenvectors of its cluster are all it needs.
        width = int(np.max(np.sum(cluster == cluster[:, :1], axis=-1), initial=1))
        order, w, cluster = order[:, :width], w[:, :width], cluster[:, :width]
    m = w.shape[-1]
    v = np.take_along_axis(system.right, order[:, None, :], axis=-1)
    left, singular = _left_vectors(restricted, w, v, np.take_along_axis(system.left, order[:, :, None], axis=-2),
                                   system.regular)                            # rows: W V = I
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.linalg.norm(v, axis=-2) * np.linalg.norm(left, axis=-1)
    # A repeated eigenvalue has no preferred eigenvectors: its members share the participation
    # of its eigenspace (the diagonal of its spectral projector, sum_i V_ki W_ik, the same in
    # any basis of it).  Defective ones (ill-conditioned), or repeated ones where V is singular
    # (no basis to trust), get none.
    same = cluster[:, 1:] == cluster[:, :-1]                                   # neighbours in one cluster
    repeated = np.zeros(cluster.shape, bool)
    repeated[:, 1:] |= same
    repeated[:, :-1] |= same
    defective = ~(kappa <= DEFECTIVE_COND) | (repeated & singular[:, None])
    for _ in range(2):                              # a defective member makes its whole cluster so
        for j in range(1, cluster.shape[1]):
            defective[:, j] |= same[:, j - 1] & defective[:, j - 1]
        for j in range(cluster.shape[1] - 2, -1, -1):
            defective[:, j] |= same[:, j] & defective[:, j + 1]
    k = physical_map(mp, model)
    # V_xi = K V and W_xi = W K^-1, whose transpose is the solve K^T \ W^T.
    p = (k @ v) * _real_solve(np.swapaxes(k, -1, -2), np.swapaxes(left, -1, -2))       # (N, states, modes)
    for n, i in zip(*np.nonzero(repeated & ~defective)):
        p[n, :, i] = p[n][:, cluster[n] == cluster[n, i]].sum(axis=-1)
    p = np.abs(p)
    shares = np.swapaxes(p / np.maximum(p.sum(axis=-2, keepdims=True), np.finfo(float).tiny), -1, -2)
    shares[defective] = np.nan
    states = state_names(model)
    groups = group_names(states)
    member = np.array([[state_group(s) == g for g in groups] for s in states], float)
    group_shares = shares @ member
    sens = np.zeros((count, m, len(controlled)), complex)
    for j, a in enumerate(controlled):
        b, c = model.restricted_loop(a)
        sens[:, :, j] = -np.einsum("nij,nj->ni", left, b) * np.einsum("nj,nji->ni", c, v)
    size = np.abs(sens).sum(axis=-1, keepdims=True)
    scale = np.abs(w)[..., None] + np.linalg.norm(restricted, axis=(-2, -1))[:, None, None]
    moved = (size > LOOP_RTOL * scale) & ~defective[..., None]
    loop_shares = np.where(moved, np.abs(sens) / np.where(moved, size, 1.0), 0.0)
    loop_shares[defective] = np.nan
    sens[defective] = np.nan
    loops = tuple(actuator_names[a] for a in controlled)
    # A pair once: drop the member of negative imaginary part (canonical order puts it right
    # after its partner), then pack the listed modes first.
    floor = ORDER_RTOL * np.max(np.abs(w), axis=-1, keepdims=True)
    keep = w.imag >= -floor
    pack = np.argsort(~keep, axis=-1, kind="stable")

    def take(x: np.ndarray) -> np.ndarray:
        return np.take_along_axis(x, pack.reshape(pack.shape + (1,) * (x.ndim - 2)), axis=1)

    listed = np.take_along_axis(keep, pack, axis=-1)
    group_shares, loop_shares, moved = take(group_shares), take(loop_shares), take(moved)[..., 0]
    named = listed & ~take(defective)
    if lead_only:
        named[:, 1:] = False
    names = np.full((count, m), None, object)
    with np.errstate(invalid="ignore"):
        names[:, :1 if lead_only else m] = mode_names(np.nan_to_num(group_shares[:, :1 if lead_only else m]),
                                                      groups)
    loop = np.full((count, m), None, object)
    if loops:
        carried = named & moved
        loop[carried] = np.array(loops, object)[_leading(loop_shares)[carried]]
    return ClosedLoopModes(np.where(listed, take(w), np.nan + 0j), listed.sum(axis=-1), states, groups,
                           take(shares), group_shares, loops, take(sens), loop_shares,
                           np.where(named, names, None), loop, listed & (take(w).imag > floor))


def delayed_mode_names(mp: MassProperties, model: LinearModel, rows: NDArray[np.intp], right: CArray, left: CArray,
                       root: CArray, loops: Any, loop_names: tuple[str, ...]) -> tuple[list[Any], list[Any]]:
    """The name and loop of the rightmost root of the delay equation at the points ``rows`` of
    ``model``: the rule of ``closed_loop_modes``, with the right and left null vectors v, w of
    Delta(s) (w Delta = 0 = Delta v, ``delayed.RightmostRoots.mode``) in place of the
    eigenvectors.  Without delays Delta(s) = sI - A and they are the eigenvectors, so the
    participation (K v)_k (w K^-1)_k is the same; a loop's share is that of
    |d s / d kappa_j| ~ |w b_j| |c_j v| e^(-Re s T_j) (its gains scaled by kappa_j)."""
    if rows.size == 0:
        return [], []
    k = physical_map(mp.take(rows), _rows_of(model, rows))
    p = np.abs(np.einsum("nij,nj->ni", k, right) * np.einsum("ni,nij->nj", left, np.linalg.inv(k)))
    shares = p / np.maximum(p.sum(axis=-1, keepdims=True), np.finfo(float).tiny)
    states = state_names(model)
    groups = group_names(states)
    member = np.array([[state_group(s) == g for g in groups] for s in states], float)
    names = list(mode_names(shares @ member, groups))
    b, c, t = loops.b[rows], loops.c[rows], loops.delays[rows]
    size = (np.abs(np.einsum("ni,nik->nk", left, b)) * np.abs(np.einsum("nki,ni->nk", c, right))
            * np.exp(-root.real[:, None] * t))
    scale = np.abs(root) + np.linalg.norm(loops.a_open[rows], axis=(-2, -1))
    lead = _leading(size)
    loop = [loop_names[int(lead[i])] if size[i].sum() > LOOP_RTOL * scale[i] else None for i in range(len(rows))]
    return names, loop


def _rows_of(model: LinearModel, rows: NDArray[np.intp]) -> LinearModel:
    """The points ``rows`` of ``model`` (its per-point arrays taken, the rest shared)."""
    count = model.a_open.shape[0]
    values = {f.name: getattr(model, f.name) for f in fields(model) if f.init}
    return type(model)(**{name: (v[rows] if isinstance(v, np.ndarray) and v.ndim and v.shape[0] == count else v)
                          for name, v in values.items()})
