"""The closed-loop verdict: the vehicle with its controller (``Vehicle.control``).

Two cases (docs/physics.md, "Feedback that keeps the structure", "Actuators and autopilots"):

* **Conservative** (energy shaping only: no hydrodynamics, no gains).  The closed loop is
  Lie-Poisson with the shaped Hamiltonian H_c = H + V + W: the ideal layer's test
  (``ideal.layer.certify`` with the shaping) gives the four-word verdict, with the
  energy-Casimir certificate of H_c and the shaped Theorem 2 (``closed_form``) as its
  cross-check.
* **Forced** (hydrodynamics, or actuators with gains).  The spectrum of the closed loop's
  linear model (``model``), restricted to |Gamma| = 1, decides as the dissipative layer
  does: ``asymptotically_stable``, ``unstable`` or ``inconclusive`` (with a real part
  certain in sign by its conditioning deciding next to the kinetic-energy edge).  The mode
  that grows or that nothing damps is named (heading, depth, an integrator, or the body
  modes' labels).  With shaping, the conservative part's certificate is reported as
  evidence, and whether the damping present decreases H_c to first order
  (``dissipation_rate``: the largest rate of the certificate's quadratic form under the
  force Jacobian, projected on the level set; <= 0 means it decreases).

Loop-at-a-time margins (``margins.loop_margins``) are computed for every actuator with
gains where the closed loop is asymptotically stable, unless the caller asks for the verdicts
alone (``margins=False``: ``vehstab boundary``); nothing of the verdict, the spectrum or the
mode's name depends on them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.physics.control import (EULER_ANGLES, GIMBAL_MARGIN, INTEGRAL_PREFIX, Control, Shaping,
                                     broadcast_control, gain_groups, take_control)
from vehstab.physics.forces import broadcast_hydro, kinks, take_hydro
from vehstab.physics.mass_properties import MassProperties
from vehstab.physics.vehicle import Vehicle
from vehstab.stability.closed_form import ClosedFormResult, decide as decide_closed_form
from vehstab.stability.closed_loop.closed_form import SHAPED_THEOREMS
from vehstab.stability.closed_loop.columns import loop_margin_columns, mode_columns
from vehstab.stability.closed_loop.delayed_loop import DelayedLoops, delayed_margins, delayed_verdicts
from vehstab.stability.closed_loop.model import LinearModel, linear_model, model_dim
from vehstab.stability.closed_loop.modes import closed_loop_modes, delayed_mode_names
from vehstab.stability.closed_loop.requirements import requirement_columns
from vehstab.stability.dissipative.layer import DissipativeTolerances, decide, decide_spectrum
from vehstab.stability.dissipative.smoothness import points_nu
from vehstab.stability.ideal.layer import Certificate, analysable, certify, decide_certified
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.protocol import Column, Layer, layer_growth, layer_verdicts
from vehstab.stability.results import LayerResult, Points, Spectrum
from vehstab.stability.eigensystem import Eigensystem, eigensystem
from vehstab.stability.verdicts import ERROR_CODE, DecisionTable, Verdict

Array = NDArray[np.float64]
TABLE = DecisionTable("closed_loop", (Verdict.UNSTABLE, Verdict.INCONCLUSIVE, Verdict.SPECTRALLY_STABLE,
                                      Verdict.LYAPUNOV_STABLE, Verdict.ASYMPTOTICALLY_STABLE))


@dataclass(frozen=True)
class ClosedLoopTolerances:
    """The closed loop's tolerances: the ideal layer's for the conservative case and the
    certificate, the dissipative layer's for the forced spectrum."""

    conservative: Tolerances = Tolerances()
    forced: DissipativeTolerances = DissipativeTolerances()

    def to_dict(self) -> dict[str, Any]:
        return {"conservative": self.conservative.to_dict(), "forced": self.forced.to_dict()}


@dataclass
class ClosedLoopResult(LayerResult):
    """The closed-loop layer over N points: ``LayerResult`` plus what only it computes.

    ``conservative`` (N,) True where the loop is the shaped Lie-Poisson system (four-word
    verdict); ``certificate``: the energy-Casimir test of H_c (None without shaping);
    ``model_dim`` (N,) 6 or 9; ``thrust`` (N, 6) the holding (X, Y, Z, K, M, N); ``mode``
    (N,) object: the name of the mode that sets the growth rate, the first of the forced loop's
    named modes (``closed_loop.modes``; None for a conservative loop or an error);
    ``margins``: actuator name -> ``margins.LoopMargins`` (only where the loop is
    asymptotically stable; None for every loop where ``analyse`` was given ``margins=False``);
    ``dissipation_rate`` (N,) 1/s (NaN where it does not apply);
    ``kinked`` (N,) True where a fin's force is not differentiable at the motion (inconclusive);
    ``gimbal_distance`` (N,) h = sqrt(Gamma2^2 + Gamma3^2) where the law reads an Euler
    angle (NaN elsewhere): below ``control.GIMBAL_MARGIN`` the verdict is inconclusive.
    ``delay_decision`` (N,) object: where a command is delayed, how the delay equation was
    decided (``delayed_loop``; its rightmost roots are then the spectrum), None elsewhere.
    """

    conservative: NDArray[np.bool_]
    certificate: Certificate | None
    model_dim: NDArray[np.int64]
    thrust: Array
    mode: NDArray[np.object_]
    margins: dict[str, Any]
    dissipation_rate: Array
    kinked: NDArray[np.bool_]
    gimbal_distance: Array
    mode_loop: NDArray[np.object_] | None = None      # (N,) the loop that carries ``mode`` (None: no loop moves it)
    modes: NDArray[np.object_] | None = None          # (N,) ``modes.ClosedLoopModes`` of one point (report only)
    delay_decision: NDArray[np.object_] | None = None  # (N,) how a delayed point's verdict was decided

    @property
    def bisection(self) -> Array:
        """The quantity ``boundary`` bisects on: the certificate's margin where conservative,
        the growth rate where forced."""
        margin = self.certificate.margin if self.certificate is not None else np.full(len(self.verdict), np.nan)
        return np.where(self.conservative, margin, self.growth_rate)


def _shaping_symmetry(shaping: Shaping | None, count: int) -> NDArray[np.bool_] | None:
    """(N, 3): the axes b_i about which V and W are invariant (K and W_q commute with
    hat(e_i), w along e_i), so that Pi_i stays an integral of the shaped loop."""
    if shaping is None:
        return None
    from vehstab.physics.mass_properties import hat

    out = np.ones((count, 3), bool)
    k = np.broadcast_to(np.asarray(shaping.kinetic, float), (count, 3, 3))
    q = np.broadcast_to(np.asarray(shaping.quadratic, float), (count, 3, 3))
    w = np.broadcast_to(np.asarray(shaping.linear, float), (count, 3))
    for i in range(3):
        e = hat(np.eye(3)[i])
        for m in (k, q):
            size = np.maximum(np.max(np.abs(m), axis=(-2, -1)), np.finfo(float).tiny)
            out[:, i] &= np.max(np.abs(m @ e - e @ m), axis=(-2, -1)) <= 1e-12 * size
        across = np.delete(w, i, axis=-1)
        out[:, i] &= np.max(np.abs(across), axis=-1) <= 1e-12 * np.maximum(np.max(np.abs(w), axis=-1),
                                                                             np.finfo(float).tiny)
    return out


def analyse(vehicle: Vehicle, points: Points, tol: ClosedLoopTolerances | None = None,
            fast: bool = False, margins: bool = True) -> ClosedLoopResult:
    """The closed-loop layer at the points of ``points`` that have no error, each group of
    ``gain_groups`` with its own non-zero gains; without ``margins``, no loop's margins."""
    tol = tol or ClosedLoopTolerances()
    n_pts = len(points)
    control = broadcast_control(vehicle.control, points.batch_shape)
    hydro = None if vehicle.hydrodynamics is None else broadcast_hydro(vehicle.hydrodynamics, points.batch_shape)
    rho = np.broadcast_to(np.asarray(vehicle.fluid_density, dtype=float), points.batch_shape).reshape(-1)
    groups = gain_groups(control, n_pts)
    dims, conservative = np.zeros(n_pts, np.int64), np.zeros(n_pts, bool)
    for idx, local in groups:
        dims[idx] = model_dim(points.mp.cg_offset[idx], local)
        conservative[idx] = hydro is None and not local.gains
    ok = points.ok
    certificate = None
    spec = Spectrum.empty(n_pts, 9 + len(control.extra_states))
    verdict = TABLE.full(n_pts)
    closed = ClosedFormResult.empty(tuple(SHAPED_THEOREMS.values()), n_pts)
    if control.shaping is not None or conservative.any():
        spec_c, certificate = certify(points.mp, loop_states(points, dims), dims, analysable(points) & ok,
                                      tol.conservative, shaping=control.shaping,
                                      symmetric=_shaping_symmetry(control.shaping, n_pts))
    if conservative.any():
        spec = spec_c if conservative.all() else spec.with_rows(spec_c, conservative)
        verdict[conservative] = decide_certified(spec_c, certificate, tol.conservative)[conservative]
        if control.shaping is not None:
            _shaped_closed_forms(points, control.shaping, tol.conservative, closed, ok & (dims == 9) & conservative)
    thrust = np.where(ok[:, None], 0.0, np.nan) * np.ones((n_pts, 6))     # no forces: no thrust
    out = ClosedLoopResult(TABLE, verdict, spec, closed, tol, conservative, certificate, dims,
                           thrust, np.full(n_pts, None, object),
                           {control.actuators[a].name: None for a in control.controlled}, np.full(n_pts, np.nan),
                           np.zeros(n_pts, bool), np.full(n_pts, np.nan), np.full(n_pts, None, object),
                           np.full(n_pts, None, object), np.full(n_pts, None, object))
    for group, local in groups:
        for n in (6, 9):
            idx = group[ok[group] & (dims[group] == n) & ~conservative[group]]
            if idx.size:
                _forced(points, local, hydro, rho, n, idx, tol, out, fast, margins)
    if certificate is not None and control.shaping is not None and hydro is not None and not fast:
        _dissipation_rates(points, control, hydro, rho, tol, out)
    out.verdict[~ok] = ERROR_CODE
    out.closed_form.forget(~ok)
    return out


def _dissipation_rates(points: Points, control: Control, hydro: Any, rho: Array, tol: ClosedLoopTolerances,
                       out: ClosedLoopResult) -> None:
    """Whether the damping present decreases the shaped loop's certificate to first order.

    At each certified point, with S the restricted second variation of H_c - sum lambda_k C_k
    (definite; its sign made positive) and M_d = Z^T L_d Z the force Jacobian's part of the
    linearisation, projected on the level set, d/dt (1/2 zeta^T S zeta) = zeta^T sym(S M_d)
    zeta: the largest rate (1/s) of the generalised problem sym(S M_d) x = rate S x.  A rate
    <= 0 means the forces decrease the certificate's energy in every direction, to first
    order; a positive one that some perturbation feeds it (docs/physics.md, "Feedback that
    keeps the structure": physical damping dissipates H, not H_c).
    """
    from vehstab.physics.dynamics import Forcing, force_jacobian
    from vehstab.stability.modes.modes import group_from_names, point_problem

    cert = out.certificate
    certified = np.flatnonzero(points.ok & (cert.margin > tol.conservative.margin_tol) & ~cert.near_degenerate)
    state = loop_states(points, out.model_dim)
    for i in certified:
        n = int(out.model_dim[i])
        mp = points.mp.take(np.array([i]))
        local = take_control(control, np.array([i]))
        problem = point_problem(mp, state[i, :n], group_from_names(cert.conserved(i), n), tol.conservative.rank_tol,
                                tol.conservative.span_rtol, local.shaping)
        s = problem.s_body * np.sign(cert.definite[i] or 1)
        jac = force_jacobian(mp, Forcing(take_hydro(hydro, np.array([i])), rho[i]), state[i:i + 1, :n])[0]
        m_d = problem.kernel.T @ (jac * problem.d[None, :] / problem.d[:, None]) @ problem.kernel
        w, v = np.linalg.eigh(s)
        if w[0] <= 0:
            continue                               # the body-frame form is not definite: no rate to report
        root = v / np.sqrt(w)
        sym = 0.5 * (s @ m_d + m_d.T @ s)
        out.dissipation_rate[i] = float(np.linalg.eigvalsh(root.T @ sym @ root)[-1])


def loop_states(points: Points, dims: NDArray[np.int64]) -> Array:
    """The points' states, Gamma = e3 where the ideal layer's 6-D state has none (l = 0)."""
    state = points.state.copy()
    six = points.model_dim == 6
    state[six, 6:9] = np.where(np.isfinite(state[six, 6:9]), state[six, 6:9], [0.0, 0.0, 1.0])
    return state


def _shaped_closed_forms(points: Points, shaping: Shaping, tol: Tolerances, closed: ClosedFormResult,
                         member: NDArray[np.bool_]) -> None:
    idx = np.flatnonzero(member)
    if idx.size == 0:
        return
    mp, mu = points.mp.take(idx), loop_states(points, np.full(len(points), 9))[idx]
    local = take_control(Control(shaping), idx).shaping
    for k, form in enumerate(closed.forms):
        with np.errstate(all="ignore"):
            check = form.check(mp, mu, local, tol.symmetry_rtol)
            codes, holds = decide_closed_form(form, check, tol.theorem_rtol, TABLE)
        closed.record(k, check, codes, holds, check.applies, idx)


def _forced(points: Points, control: Control, hydro: Any, rho: Array, n: int, idx: NDArray[np.intp],
            tol: ClosedLoopTolerances, out: ClosedLoopResult, fast: bool, margins: bool = True) -> None:
    """The forced closed loop at the points ``idx`` of model dimension n."""
    mp = points.mp.take(idx)
    mu = loop_states(points, out.model_dim)[idx, :n]
    local = take_control(control, idx)
    local_hydro = None if hydro is None else take_hydro(hydro, idx)
    nu = points_nu(points)[idx]                   # the motion's own velocities, not rebuilt from mu
    model = linear_model(mp, mu, local, local_hydro, rho[idx], nu)
    restricted = model.restricted(model.a_closed)
    finite = np.all(np.isfinite(restricted), axis=(-2, -1))
    frobenius = np.sqrt(np.einsum("nij,nij->n", restricted, restricted))
    # One decomposition for the verdict, the named modes and every loop's margins.
    system = eigensystem(restricted)
    eig = system.values.copy()
    growth = np.max(eig.real, axis=-1)
    # The forced system's rule, and its codes (one code table for every layer); the rate is
    # the motion's and its forces' (the feedback's own, through B, would grow with the
    # inverse inertia that ill-conditioning makes large).
    codes, growth_tol, hidden, ill = decide_spectrum(restricted, growth, finite, frobenius, tol.forced.growth_rtol,
                                                     model.rate)
    loops = _loops(model, local) if local.delayed else None
    delayed_modes = None
    if loops is not None:
        # Delayed commands: the delay equation's rightmost roots decide (``delayed_loop``).
        rows = np.flatnonzero(loops.delayed_at() & finite & np.isfinite(growth))
        if rows.size:
            roots, growth[rows], growth_tol[rows], converged, how, right, left = delayed_verdicts(
                loops, rows, restricted.shape[-1], tol.forced.growth_rtol, frobenius)
            codes[rows] = np.where(converged, decide(growth[rows], growth_tol[rows]), TABLE.inconclusive)
            eig[rows], hidden[rows], ill[rows] = roots, 0.0, False
            out.delay_decision[idx[rows]] = how
            delayed_modes = (rows, right, left, roots[:, 0])
    # Where a fin's lift is not differentiable at nu_e (u = 0 with cross-flow), the closed
    # loop has no linearisation either: inconclusive (``dissipative.smoothness``).
    kinked = np.zeros(len(idx), bool) if local_hydro is None else kinks(local_hydro, rho[idx], nu)[0]
    codes[kinked] = TABLE.inconclusive
    # Next to gimbal lock the law's Euler angles are ill-conditioned: the linearisation holds
    # only for attitude deviations well below h (``control.GIMBAL_MARGIN``).
    if n == 9 and any(g.signal.removeprefix(INTEGRAL_PREFIX) in EULER_ANGLES for g in local.gains):
        h = np.hypot(mu[:, 7], mu[:, 8]) / np.linalg.norm(mu[:, 6:9], axis=-1)
        out.gimbal_distance[idx] = h
        codes[h < GIMBAL_MARGIN] = TABLE.inconclusive
    codes[~(finite & np.isfinite(growth) & np.isfinite(growth_tol))] = ERROR_CODE
    out.verdict[idx] = codes
    out.spectrum.store(idx, eig, n + len(model.extra) - restricted.shape[-1], growth, growth_tol)
    out.spectrum.rate_scale[idx], out.spectrum.hidden_growth[idx] = model.rate, hidden
    out.spectrum.ill_conditioned[idx] = ill & (codes != ERROR_CODE)
    out.kinked[idx] = kinked & (codes != ERROR_CODE)
    out.thrust[idx] = model.thrust
    # The margins and the deciding mode's name are sweep columns, so they are computed on the
    # fast path too (the margins unless the caller wants verdicts alone); the full list of
    # named modes only for the report.
    if margins:
        stable = np.flatnonzero(codes == TABLE.code(Verdict.ASYMPTOTICALLY_STABLE))
        _margins(model, restricted[stable], system.take(stable), stable, idx, local, out, loops)
    delayed = np.zeros(len(idx), bool)
    if delayed_modes is not None:
        delayed[delayed_modes[0]] = True
    _named_modes(mp, model, restricted, system, (codes != ERROR_CODE) & ~delayed, idx, local, out, fast)
    if delayed_modes is not None:
        # The delay equation's rightmost root decides there: its mode is named by the same rule,
        # from the null vectors of Delta(s) (``modes.delayed_mode_names``); the delay-free
        # eigenvalues are not the loop's modes, so no list of named modes is given there.
        rows, right, left, root = delayed_modes
        keep = np.all(np.isfinite(right), axis=-1)
        names, loop = delayed_mode_names(mp, model, rows[keep], right[keep], left[keep], root[keep], loops,
                                         tuple(local.actuators[a].name for a in local.controlled))
        out.mode[idx[rows[keep]]], out.mode_loop[idx[rows[keep]]] = names, loop

def _named_modes(mp: MassProperties, model: LinearModel, restricted: Array, system: Eigensystem,
                 named: NDArray[np.bool_], idx: NDArray[np.intp], control: Control, out: ClosedLoopResult,
                 fast: bool) -> None:
    """The deciding mode's name and loop at the points ``named`` (``out.mode``,
    ``out.mode_loop``), and every named mode there unless ``fast`` (``out.modes``);
    ``system``: ``restricted``'s ``eigensystem``."""
    named = named & np.all(np.isfinite(system.values), axis=-1)
    if not named.any():
        return
    # The other points get the zero matrix's decomposition (V = I): no work, no failure.
    # Where every point is named (a sweep's usual block), nothing is replaced.
    safe, matrices = system, restricted
    if not named.all():
        eye, at = np.eye(restricted.shape[-1]), named[:, None, None]
        safe = Eigensystem(np.where(named[:, None], system.values, 0.0), np.where(at, system.right, eye),
                           np.where(at, system.left, eye), system.regular | ~named)
        matrices = np.where(at, restricted, 0.0)
    try:
        found = closed_loop_modes(mp, model, matrices, tuple(control.controlled),
                                  tuple(a.name for a in control.actuators), lead_only=fast, system=safe)
    except np.linalg.LinAlgError:
        return                    # names are evidence: their failure must not cost the verdict
    rows = np.flatnonzero(named)
    out.mode[idx[rows]] = found.names[rows, 0]
    out.mode_loop[idx[rows]] = found.loop[rows, 0]
    if not fast:
        for r in rows:
            out.modes[idx[r]] = found.at(int(r))


def _loops(model: LinearModel, control: Control) -> DelayedLoops:
    """The restricted loops of ``model`` with their delays (``delayed_loop``)."""
    loops = control.controlled
    pairs = [model.restricted_loop(a) for a in loops]
    b = np.stack([bc[0] for bc in pairs], axis=-1)
    c = np.stack([bc[1] for bc in pairs], axis=1)
    delays = control.delays((model.a_open.shape[0],))[:, list(loops)]
    return DelayedLoops(model.restricted(model.a_open), b, c, delays)


def _margins(model: LinearModel, restricted: Array, system: Eigensystem, stable: NDArray[np.intp],
             idx: NDArray[np.intp], control: Control, out: ClosedLoopResult,
             loops: DelayedLoops | None = None) -> None:
    """Loop-at-a-time margins of every actuator with gains, at the asymptotically stable points
    (``restricted``: the closed loop's restricted state matrices there, ``system`` their
    ``eigensystem``); where a command is delayed, from the frequency grid
    (``delayed_loop.delayed_margins``)."""
    if stable.size == 0 or not control.controlled:
        return
    from vehstab.stability.closed_loop import margins as margin_kernel

    if loops is not None:
        at = loops.delayed_at()[stable]
        if at.any():
            grid, rest = stable[at], stable[~at]
            mask = np.zeros(len(model.a_open), bool)
            mask[grid] = True
            for j, a in enumerate(control.controlled):
                name = control.actuators[a].name
                found = delayed_margins(loops, j, mask)
                found = type(found)(**{k: np.asarray(v)[grid] for k, v in vars(found).items()})
                out.margins[name] = _scatter(out.margins.get(name), found, idx[grid], len(out.verdict))
            restricted, system, stable = restricted[~at], system.take(np.flatnonzero(~at)), rest
            if stable.size == 0:
                return
    # On the tangent space of |Gamma| = 1 (balanced): the full model's structural zero would
    # read as a closed loop that is not asymptotically stable.  Every loop is broken from
    # this closed loop, so all read its one decomposition.
    for a in control.controlled:
        name = control.actuators[a].name
        b, c = (x[stable] for x in model.restricted_loop(a))
        out.margins[name] = _scatter(out.margins.get(name),
                                     margin_kernel.loop_margins(restricted, b, c, eig=system),
                                     idx[stable], len(out.verdict))


def _scatter(previous: Any, result: Any, rows: NDArray[np.intp], n: int) -> Any:
    """``result`` (a ``LoopMargins`` of the points ``rows``) placed in one over all n points
    (merged with ``previous``, another model dimension's), NaN elsewhere."""
    fields = {}
    for name, value in vars(result).items():
        value = np.asarray(value)
        old = None if previous is None else np.asarray(getattr(previous, name))
        width = value.shape[1:] if old is None else tuple(max(a, b) for a, b in zip(value.shape[1:], old.shape[1:]))
        full = np.full((n,) + width, np.nan if value.dtype.kind == "f" else False, dtype=value.dtype)
        if old is not None:
            full[(slice(None),) + tuple(slice(0, w) for w in old.shape[1:])] = old
        full[(rows,) + tuple(slice(0, w) for w in value.shape[1:])] = value
        fields[name] = full
    return type(result)(**fields)


def _certificate_margin(result: ClosedLoopResult) -> Array:
    cert = result.certificate
    return np.full(len(result.verdict), np.nan) if cert is None else cert.margin


def _margin_column(name: str, field: str) -> Any:
    def get(result: ClosedLoopResult) -> Array:
        margins = result.margins.get(name)
        return np.full(len(result.verdict), np.nan) if margins is None else getattr(margins, field)
    return get


class ClosedLoopLayer(Layer):
    """The closed-loop layer in the registry (``stability.protocol.Layer``); present for a
    vehicle with a ``control`` key."""

    name = "closed_loop"
    reads_control = True
    table = TABLE
    title = "closed-loop verdict (the vehicle with its controller)"
    needs = "control"
    sign_method = "growth-root"
    sign_edge = Verdict.LYAPUNOV_STABLE   # the conservative loop's certified side, bounded by the margin
    polish = True
    # The growth rate decides unstable (either loop) and asymptotically stable (the forced
    # one); it leaves zero like a square root in the conservative loop and linearly at a
    # damped mode of the forced one, so the power is read off at each threshold.
    polish_from = (Verdict.UNSTABLE, Verdict.ASYMPTOTICALLY_STABLE)
    polish_power = 0
    hamiltonian = False
    verdict_column = "closed_loop_verdict"
    growth_column = "closed_loop_growth_rate"

    def columns(self, vehicle: Vehicle, margins: bool = True) -> tuple[Column, ...]:
        """Verdict, growth rate, the shaping's margin, the named mode; then, unless ``margins``
        is False (a classification without them), each loop's margins and the requirements."""
        base = (Column("closed_loop_verdict", "verdict", layer_verdicts,
                       {"units": "1", "comment": "verdict of the vehicle with its controller"}, TABLE.words),
                Column("closed_loop_growth_rate", "float", layer_growth,
                       {"long_name": "largest real part of the closed-loop spectrum", "units": "1/s"}))
        control = vehicle.control
        if control.shaping is not None:
            base += (Column("closed_loop_margin", "float", _certificate_margin,
                            {"long_name": "energy-Casimir margin of the shaped Hamiltonian H_c "
                                          "(> 0: certified; evidence only where forces act)", "units": "1"}),)
        if not margins:
            return base + mode_columns(control)
        loops = [control.actuators[a].name for a in control.controlled]
        extra = []
        for name in loops:
            extra += [Column(f"{name}_gain_margin_lower", "float", _margin_column(name, "gain_lower"),
                             {"long_name": f"lower gain margin of the {name} loop (factor)", "units": "1"}),
                      Column(f"{name}_gain_margin_upper", "float", _margin_column(name, "gain_upper"),
                             {"long_name": f"upper gain margin of the {name} loop (factor)", "units": "1"}),
                      Column(f"{name}_phase_margin", "float", _margin_column(name, "phase_margin"),
                             {"long_name": f"phase margin of the {name} loop", "units": "degree"}),
                      *loop_margin_columns(name)]
        if control.requirements:
            extra += requirement_columns(control, TABLE.code(Verdict.ASYMPTOTICALLY_STABLE))
        return base + mode_columns(control) + tuple(extra)

    def present(self, vehicle: Vehicle) -> bool:
        return vehicle.control is not None

    def default_tolerances(self) -> ClosedLoopTolerances:
        return ClosedLoopTolerances()

    def analyse(self, vehicle: Vehicle, points: Points, tolerances: Any, fast: bool,
                margins: bool = True) -> ClosedLoopResult:
        return analyse(vehicle, points, tolerances, fast, margins)

    def bisection_value(self, result: ClosedLoopResult) -> Array:
        return result.bisection

    def sign_methods(self, code_a: NDArray[np.int64], code_b: NDArray[np.int64]) -> NDArray[np.str_]:
        """The certificate's margin next to a Lyapunov-stable side (the conservative loop), the
        growth rate's root between asymptotically stable and unstable (the forced one)."""
        lyapunov = TABLE.code(Verdict.LYAPUNOV_STABLE)
        return np.where((code_a == lyapunov) | (code_b == lyapunov), "margin", "growth-root")

    def bisects_on_sign(self, code_a: NDArray[np.int64], code_b: NDArray[np.int64], value_a: Array,
                        value_b: Array) -> NDArray[np.bool_]:
        """A certified side's margin is linear in the distance to its boundary; between
        asymptotically stable and unstable the growth rate crosses zero."""
        lyapunov, asymptotic = TABLE.code(Verdict.LYAPUNOV_STABLE), TABLE.code(Verdict.ASYMPTOTICALLY_STABLE)
        finite = np.isfinite(value_a) & np.isfinite(value_b) & (np.sign(value_a) != np.sign(value_b))
        certified = (code_a == lyapunov) | (code_b == lyapunov)
        forced = np.isin(code_a, [asymptotic, TABLE.unstable]) & np.isin(code_b, [asymptotic, TABLE.unstable]) \
            & (code_a != code_b)
        return finite & (certified | forced)


LAYER = ClosedLoopLayer()
