"""The dissipative verdict: asymptotic stability of the forced system.

The second verdict layer (docs/physics.md, "The dissipative verdict").  At each relative
equilibrium mu_e of the ideal fluid, the body-fixed thrust and torque (tau_c, f_c) =
-F(nu_e) hold the motion (``holding_forces``), and the forced linearisation is

    L = D(Lambda grad H)(mu_e) + [[dtau/dnu], [df/dnu]] dnu/dmu      (``dynamics.jacobian``).

Structural zeros: with forces, only |Gamma|^2 stays conserved.  In 9-D, L maps R^9 into
the tangent space of the sphere |Gamma| = 1, so with Z an orthonormal basis of
ker(0, 0, Gamma^T), eig(L) = eig(Z^T L Z) plus one zero.  With l = 0, Gamma decouples
and the 6-D (Pi, P) system is used, which has no structural zero.  Verdicts:

* ``asymptotically_stable``: every eigenvalue of the restricted L has Re < -tol
  (Lyapunov's indirect method: nonlinear, local, exponential);
* ``unstable``: one has Re > tol;
* ``inconclusive``: the largest real part is within tol of 0; the mode that nothing
  damps (or that grows) is named from its eigenvector by the modes' labelling rule.
  Points where a growth the tolerances cannot see exceeds ``spectrum.RATE_RTOL`` times the
  forced motion's own rate are marked ill-conditioned (``Spectrum.ill_conditioned``); an
  asymptotically stable point never is, since each of its eigenvalues is below minus its
  own tolerance.

Everything is batched over one flat axis N; SI units.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics
from vehstab.physics.checks import check_tolerances
from vehstab.physics.forces import Hydrodynamics, broadcast_hydro, hydro_force, hydro_force_jacobian, kinks, take_hydro
from vehstab.physics.mass_properties import MassProperties
from vehstab.physics.scaling import balanced_scales, force_rate, froude_time, motion_rate
from vehstab.physics.vehicle import Vehicle
from vehstab.stability.closed_form import ClosedFormResult, decide as decide_closed_form
from vehstab.stability.dissipative import fast as dissipative_fast
from vehstab.stability.dissipative.closed_form import CLOSED_FORMS, THRESHOLD_FORMS
from vehstab.stability.dissipative.smoothness import one_sided, points_nu
from vehstab.stability.modes.modes import dof_energy_shares, label_from_shares
from vehstab.stability.protocol import Column, Layer, layer_growth, layer_verdicts
from vehstab.stability.results import BatchAnalysis, LayerResult, Points, Spectrum
from vehstab.stability.spectrum import CONDITIONED_RTOL, RATE_RTOL, _eigvals, conditioned_tols, hidden_growth
from vehstab.stability.verdicts import ERROR_CODE, DecisionTable, Verdict

Array = NDArray[np.float64]

# Worst to best (codes: unstable 0, inconclusive 1, asymptotically_stable 4).
TABLE = DecisionTable("dissipative", (Verdict.UNSTABLE, Verdict.INCONCLUSIVE, Verdict.ASYMPTOTICALLY_STABLE))


@dataclass(frozen=True)
class DissipativeTolerances:
    """Named, problem-scaled tolerances of the dissipative layer.

    Attributes
    ----------
    growth_rtol
        An eigenvalue is growing (decaying) when Re(lambda) > tol (< -tol), with
        tol = growth_rtol * ||Z^T L Z||_F in the balanced coordinates of
        ``scaling.balanced_scales`` (1/s).  The forced spectrum is generically simple, with
        round-off ~1e-15 ||L||; 1e-7 still clears the ~1e-8 of a defective eigenvalue in
        the zero-force limit (the ideal fluid's Jordan blocks at rest).  Within tol of 0 a
        real part beyond ``spectrum.CONDITIONED_RTOL`` kappa ||Z^T L Z||_F is still certain
        in sign (``spectrum.conditioned_tols``: next to the edge of positive kinetic energy).
    condition_rtol
        A closed-form condition lhs > rhs is an equality when |lhs - rhs| <= condition_rtol
        * max(|lhs|, |rhs|, scale), with scale the condition's natural size.
    structure_rtol
        The closed form needs decoupled equations: entries of the inverse inertia and of
        dF/dnu outside its blocks count as zero below structure_rtol times the block's
        scale (dimensionless, in Froude units).
    fin_axis_rtol
        The fin formula holds for motion along +-b1 at small incidence: off-axis speed
        (v, w and a Omega) above fin_axis_rtol * |u|, or u = 0, puts it out of range.
    mode_rtol
        An undamped eigenvector is an ``orientation`` mode when its scaled velocity
        components are all below mode_rtol times its Gamma component.
    """

    growth_rtol: float = 1e-7
    condition_rtol: float = 1e-9
    structure_rtol: float = 1e-12
    fin_axis_rtol: float = 1e-6
    mode_rtol: float = 1e-6

    def __post_init__(self) -> None:
        check_tolerances(self)          # a number in (0, 1) each (physics.checks)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass
class DissipativeResult(LayerResult):
    """The dissipative layer over N points: ``LayerResult`` (its closed form is the
    Routh-Hurwitz check, ``closed_form.CLOSED_FORMS``) plus ``thrust`` (N, 6), the holding
    (X, Y, Z, K, M, N) in N and N m; ``mode_shares`` (N, 6), the energy shares of the
    leading mode of unstable and inconclusive points (``mode_name``; NaN otherwise); and
    ``fin_out_of_range`` (``FIN_*``).  ``kinked`` marks the points where the forces are not
    differentiable at nu_e (``forces.kinks``); ``kink_terms`` lists (what kinks, the velocity
    whose |.| kinks, the indices of its points), ``one_sided`` (N, 2) the largest real parts of the one-sided
    linearisations there, and ``kink_unstable`` the side (+1: the kinked velocities
    positive, -1: negative) that proves instability at a kinked point, 0 where none does
    (``smoothness.one_sided``): the first are unstable, the others inconclusive."""

    thrust: Array
    mode_shares: Array
    fin_out_of_range: NDArray[np.int8]
    kinked: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))
    kink_terms: list = field(default_factory=list)
    one_sided: Array = field(default_factory=lambda: np.zeros((0, 2)))
    kink_unstable: NDArray[np.int8] = field(default_factory=lambda: np.zeros(0, np.int8))


def decide(growth: Array, growth_tol: Array) -> NDArray[np.int8]:
    """Codes (``TABLE``): Re_max > tol unstable, Re_max < -tol asymptotically stable, else
    inconclusive."""
    codes = TABLE.full(growth.shape[0], Verdict.INCONCLUSIVE)
    codes[growth < -growth_tol] = TABLE.code(Verdict.ASYMPTOTICALLY_STABLE)
    codes[growth > growth_tol] = TABLE.unstable
    return codes


def decide_spectrum(restricted: Array, growth: Array, finite: NDArray[np.bool_], frobenius: Array,
                    growth_rtol: float, rate: Array) -> tuple[NDArray[np.int8], Array, Array, NDArray[np.bool_]]:
    """The forced verdict (``TABLE``) of restricted state matrices (N, m, m) whose largest
    real part is ``growth``, with the tolerance it was decided by, the hidden growth and
    where ill-conditioning made it inconclusive; the forced system's and the forced closed
    loop's one rule.

    * Re_max beyond growth_rtol ||Z^T L Z||_F of zero decides (``decide``); within it, a
      real part certain in sign by its own conditioning still decides (next to the edge of
      positive kinetic energy ||Z^T L Z||_F diverges and the tolerance with it, while the
      slow modes stay well conditioned), and the point reports that eigenvalue's bound as
      its growth_tol, so that modes and notes agree.
    * No stable verdict without margin (as in the ideal layer): where a growth the
      tolerances cannot see (``spectrum.hidden_growth``; 0 at an asymptotically stable
      point, whose every eigenvalue is certain) exceeds ``spectrum.RATE_RTOL`` times the
      system's own ``rate`` (1/s), the point is inconclusive.
    """
    growth_tol = growth_rtol * np.where(finite, frobenius, np.nan)
    candidate = finite & (np.abs(growth) <= growth_tol) & (np.abs(growth) > CONDITIONED_RTOL * frobenius)
    growing, decaying = conditioned_tols(restricted, frobenius, candidate, growth_tol)
    decided_tol = np.where(np.isnan(growing), np.where(np.isnan(decaying), growth_tol, decaying), growing)
    codes = decide(growth, decided_tol)
    base_tol = growth_rtol * frobenius
    hidden = hidden_growth(restricted, frobenius, base_tol, finite & (codes == TABLE.inconclusive)
                           & (base_tol > RATE_RTOL * rate))
    ill = (codes != TABLE.unstable) & (hidden > RATE_RTOL * rate)
    codes[ill] = TABLE.inconclusive
    return codes, decided_tol, hidden, ill


def sphere_tangent_basis(gamma: Array) -> Array:
    """Orthonormal Q (N, 3, 2) of the plane normal to Gamma; Z = diag(I6, Q) is then an
    orthonormal basis of ker(0, 0, Gamma^T) in R^9.

    The plane is spanned by e = Gamma x t / |Gamma x t| and Gamma^ x e, with t the unit
    axis least aligned with Gamma (so |Gamma x t| >= sqrt(2/3) |Gamma|).
    """
    unit = gamma / np.linalg.norm(gamma, axis=-1, keepdims=True)
    t = np.zeros_like(unit)
    t[np.arange(gamma.shape[0]), np.argmin(np.abs(unit), axis=-1)] = 1.0
    e1 = dynamics.cross(unit, t)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    return np.stack([e1, dynamics.cross(unit, e1)], axis=-1)


def holding_forces(mp: MassProperties, hydro: Hydrodynamics, rho: Array, mu: Array,
                   nu: Array | None = None) -> tuple[Array, Array]:
    """The holding thrust (N, 6), -F(nu_e), at equilibria mu (N, n), and dF/dnu (N, 6, 6)
    there (rows X..N, columns u..r); nu_e (N, 6) is the motion's own (``smoothness.motion_nu``)
    where given, else rebuilt from mu."""
    nu = dynamics.sname_velocities(mp, mu) if nu is None else nu
    thrust = -hydro_force(hydro, rho, nu) + 0.0                # + 0.0: no -0.0 in the output
    return thrust, hydro_force_jacobian(hydro, rho, nu)


def restricted_forced_linearisation(mp: MassProperties, mu: Array, d_f: Array) -> tuple[Array, Array, Array | None]:
    """Z^T L Z of the forced linearisation L = ``dynamics.jacobian`` + ``force_jacobian``
    in balanced coordinates, the scales d (N, n), and Q of Z = diag(I6, Q) (None in 6-D,
    where Z = I).

    Assembled from ``dynamics.jacobian_blocks`` and ``dynamics.force_rows`` without the
    (N, 9, 9) matrix: with Q (N, 3, 2) spanning Gamma's normal plane, Z^T L Z =
    [[L_66, L_6G Q], [Q^T L_G6, Q^T L_GG Q]], and L_6G has only its Pi rows
    (m g l hat(e3)).  The balanced scaling D^-1 (.) D is applied after the restriction:
    Gamma's three scales are equal (``balanced_scales``: 1), so D commutes with Z.
    (tests/test_hydrodynamics.py checks it against the product of the dense matrices.)
    """
    n = mu.shape[-1]
    d, _ = balanced_scales(mp, n)
    blocks = dynamics.jacobian_blocks(mp, mu)
    m = 6 if n == 6 else 8
    out = np.empty(mu.shape[:-1] + (m, m))
    out[:, 0:3, 0:3], out[:, 0:3, 3:6] = blocks[(0, 0)], blocks[(0, 1)]
    out[:, 3:6, 0:3], out[:, 3:6, 3:6] = blocks[(1, 0)], blocks[(1, 1)]
    out[:, 0:6, 0:6] += dynamics.force_rows(mp, d_f)
    q = None
    scale = d
    if n == 9:
        q = sphere_tangent_basis(mu[:, 6:9])
        qt = np.swapaxes(q, -1, -2)
        out[:, 0:3, 6:8] = blocks[(0, 2)] @ q
        out[:, 3:6, 6:8] = 0.0
        out[:, 6:8, 0:3], out[:, 6:8, 3:6] = qt @ blocks[(2, 0)], qt @ blocks[(2, 1)]
        out[:, 6:8, 6:8] = qt @ blocks[(2, 2)] @ q
        scale = d[:, 0:8]                                     # (d_Pi, d_P, d_Gamma, d_Gamma)
    out *= scale[:, None, :] / scale[:, :, None]
    return out, d, q


def leading_mode(mp: MassProperties, restricted: Array, d: Array, kernel: Array | None,
                 mode_rtol: float) -> Array:
    """Energy shares (N, 6) of the eigenvector of the largest real part, by the labelling
    measure of the modes (``modes.dof_energy_shares``); NaN for a mode without velocity
    (Gamma alone: ``orientation``).

    The eigenvector is taken back to SI (delta mu = d * Z zeta) and its velocities
    (delta Omega, delta v) = dnu/dmu delta mu compared in Froude units (v tau / a, Omega tau)
    with its Gamma part, to tell an orientation mode.
    """
    if restricted.shape[0] == 0:
        return np.zeros((0, 6))
    eig, vec = np.linalg.eig(restricted)
    lead = np.argmax(eig.real, axis=-1)
    zeta = np.take_along_axis(vec, lead[:, None, None], axis=-1)[..., 0]
    if kernel is not None:                       # Z zeta with Z = diag(I6, Q)
        zeta = np.concatenate([zeta[:, 0:6], np.einsum("nij,nj->ni", kernel, zeta[:, 6:8])], axis=-1)
    delta = zeta * d
    omega, v = dynamics.velocities(mp, delta)
    shares = dof_energy_shares(mp, omega, v)
    if delta.shape[-1] == 9:
        tau, a = froude_time(mp), mp.length_scale
        weight = np.abs(np.concatenate([v * (tau / a)[:, None], omega * tau[:, None]], axis=-1))
        gamma = np.linalg.norm(np.abs(delta[:, 6:9]), axis=-1)
        shares[np.max(weight, axis=-1) < mode_rtol * gamma] = np.nan
    return shares


def mode_name(shares: Array) -> str:
    """The label of a mode from ``leading_mode``'s shares (as the modes are labelled)."""
    return "orientation" if np.any(np.isnan(shares)) else label_from_shares(shares)


FIN_IN_RANGE, FIN_NO_FLOW, FIN_OFF_AXIS = 0, 1, 2
THRUST_ROUNDOFF = 64 * np.finfo(float).eps    # relative to the largest holding component


def fin_out_of_range(mp: MassProperties, hydro: Hydrodynamics, nu: Array, rtol: float) -> NDArray[np.int8]:
    """Where a model with fins is used off its range (docs/physics.md, "Hydrodynamic forces,
    fins and thrust": the fin formula is for motion along +-b1): ``FIN_NO_FLOW`` at rest (no lift, and none is missing),
    ``FIN_OFF_AXIS`` where the off-axis speed (v, w, a Omega) is above rtol |u| (broadside
    or spinning, where real fins would feel cross-flow the formula leaves out).  ``nu`` is
    nu_e (N, 6) in SNAME order."""
    out = np.full(nu.shape[0], FIN_IN_RANGE, np.int8)
    if not hydro.fins:
        return out
    v, omega = nu[:, 0:3], nu[:, 3:6]
    off = np.sqrt(v[:, 1] ** 2 + v[:, 2] ** 2 + np.sum(omega**2, axis=-1) * mp.length_scale**2)
    out[off > rtol * np.abs(v[:, 0])] = FIN_OFF_AXIS
    out[(v[:, 0] == 0) & (off == 0)] = FIN_NO_FLOW
    return out


def analyse(vehicle: Vehicle, points: Points, tol: DissipativeTolerances | None = None,
            fast: bool = False) -> DissipativeResult:
    """The dissipative layer at the points of ``points`` that have no error (9-D or 6-D by
    ``model_dim``); the others are left as errors.

    The leading mode of unstable and inconclusive points is kept (``mode_shares``; an
    eigenvector solve per point, which a sweep does without).  With ``fast`` (the sweep)
    the spectrum of points whose restricted linearisation splits by the x-z reflection
    comes from ``dissipative.fast`` where it decides: the same verdicts and growth rates to
    within growth_tol / BAND, the eigenvalues in another order; and only what a sweep's
    rows carry is computed (verdict, growth rate and its tolerance, with the holding thrust
    they need): no leading mode, fin-range flag or closed form (``closed_form`` None).
    """
    tol = tol or DissipativeTolerances()
    n_pts = len(points)
    shape = points.batch_shape
    rho = np.broadcast_to(np.asarray(vehicle.fluid_density, dtype=float), shape).reshape(-1)
    hydro = broadcast_hydro(vehicle.hydrodynamics, shape)
    out = DissipativeResult(TABLE, TABLE.full(n_pts), Spectrum.empty(n_pts),
                            None if fast else ClosedFormResult.empty(tuple(CLOSED_FORMS.values()), n_pts), tol,
                            np.full((n_pts, 6), np.nan), np.full((n_pts, 6), np.nan), np.zeros(n_pts, np.int8),
                            np.zeros(n_pts, bool), [], np.full((n_pts, 2), np.nan), np.zeros(n_pts, np.int8))
    nu = points_nu(points)
    for n in (6, 9):
        idx = np.flatnonzero(points.ok & (points.model_dim == n))
        if idx.size == n_pts:                         # one model everywhere: no copies
            _analyse_model(points.mp, hydro, rho, points.state[:, :n], nu, idx, tol, out, fast)
        elif idx.size:
            _analyse_model(points.mp.take(idx), take_hydro(hydro, idx), rho[idx], points.state[idx, :n], nu[idx],
                           idx, tol, out, fast)
    return out


def _analyse_model(mp: MassProperties, hydro: Hydrodynamics, rho: Array, mu: Array, nu: Array,
                   idx: NDArray[np.intp], tol: DissipativeTolerances, out: DissipativeResult,
                   fast: bool = False) -> None:
    """Spectrum, verdict, undamped mode and closed form for points of one model."""
    thrust, dnu = holding_forces(mp, hydro, rho, mu, nu)
    # F(nu_e) carries round-off (its terms cancel, and a rebuilt nu_e has ~1e-17 of it):
    # a holding-thrust component at that level is 0.
    size = np.max(np.abs(thrust), axis=-1, keepdims=True)
    thrust = np.where(np.abs(thrust) <= THRUST_ROUNDOFF * size, 0.0, thrust)
    restricted, d, kernel = restricted_forced_linearisation(mp, mu, dnu)
    m = restricted.shape[-1]
    finite = np.all(np.isfinite(restricted), axis=(-2, -1))
    frobenius = np.sqrt(np.einsum("nij,nij->n", restricted, restricted))
    growth_tol = tol.growth_rtol * np.where(finite, frobenius, np.nan)
    if fast:
        res = dissipative_fast.split_spectrum(restricted, kernel, frobenius, growth_tol)
        eig, growth = res.eigenvalues, res.growth_rate
        rest = np.flatnonzero(~res.decided)
        if rest.size:
            eig[rest] = _eigvals(restricted[rest])
            growth[rest] = np.max(eig[rest].real, axis=-1)
    else:
        eig = _eigvals(restricted)
        growth = np.max(eig.real, axis=-1)
    rate = np.maximum(motion_rate(mp, *dynamics.velocities(mp, mu)), force_rate(mp, dnu))
    codes, growth_tol, hidden, ill = decide_spectrum(restricted, growth, finite, frobenius, tol.growth_rtol, rate)
    # Where the forces are not differentiable at nu_e, no linearisation exists: the point is
    # inconclusive unless one side proves instability (``smoothness``).
    kinked, terms = kinks(hydro, rho, nu)
    codes[kinked] = TABLE.inconclusive
    sub = np.flatnonzero(kinked & finite)
    if sub.size:
        sub_mp = mp.take(sub)
        sides = one_sided(lambda d_f: restricted_forced_linearisation(sub_mp, mu[sub], d_f),
                          dynamics.velocity_jacobian(sub_mp), take_hydro(hydro, sub), rho[sub], nu[sub],
                          [(k, where[sub]) for _, k, where in terms], tol.growth_rtol)
        out.one_sided[idx[sub]] = sides.growth
        out.kink_unstable[idx[sub]] = sides.side
        proven = sub[sides.proven]
        codes[proven] = TABLE.unstable
        growth[proven] = sides.growth_rate[sides.proven]
        eig[proven] = sides.eigenvalues[sides.proven, :eig.shape[-1]]
    # An overflowed scale (||Z^T L Z||_F = inf from coefficients of 1e155) makes every
    # tolerance infinite and the verdict vacuous: a failed point, as in the ideal layer.
    codes[~(finite & np.isfinite(growth) & np.isfinite(growth_tol))] = ERROR_CODE
    out.thrust[idx] = thrust
    out.spectrum.store(idx, eig, mu.shape[-1] - m, growth, growth_tol)
    out.spectrum.rate_scale[idx], out.spectrum.hidden_growth[idx] = rate, hidden
    out.spectrum.ill_conditioned[idx] = ill & (codes != ERROR_CODE)
    out.kinked[idx] = kinked & (codes != ERROR_CODE)
    out.kink_terms.extend((what, k, idx[where & (codes != ERROR_CODE)]) for what, k, where in terms)
    out.verdict[idx] = codes
    if fast:
        return          # a sweep's rows carry the verdict and growth rate, nothing below
    # The mode that grows, or that nothing damps, is named in the notes.
    lead = np.flatnonzero((codes == TABLE.inconclusive) | (codes == TABLE.unstable))
    if lead.size:
        out.mode_shares[idx[lead]] = leading_mode(mp.take(lead), restricted[lead], d[lead],
                                                  None if kernel is None else kernel[lead], tol.mode_rtol)
    out.fin_out_of_range[idx] = fin_out_of_range(mp, hydro, nu, tol.fin_axis_rtol)
    for k, form in enumerate(CLOSED_FORMS.values()):
        check = form.check(mp, mu, dnu, tol.structure_rtol)
        cf_codes, holds = decide_closed_form(form, check, tol.condition_rtol, TABLE)
        out.closed_form.record(k, check, cf_codes, holds, check.applies & (codes != ERROR_CODE), idx)



class DissipativeLayer(Layer):
    """The dissipative layer in the registry (``stability.protocol.Layer``); present for a
    vehicle with hydrodynamics."""

    name = "dissipative"
    table = TABLE
    title = "dissipative verdict (damping, fins, holding thrust)"
    needs = "hydrodynamics"
    verdict_column = "dissipative_verdict"
    growth_column = "dissipative_growth_rate"
    COLUMNS = (
        Column("dissipative_verdict", "verdict", layer_verdicts,
               {"units": "1", "comment": "verdict of the forced system (damping, fins, holding thrust)"}, TABLE.words),
        Column("dissipative_growth_rate", "float", layer_growth,
               {"long_name": "largest real part of the forced spectrum", "units": "1/s"}),
    )
    sign_method = "growth-root"
    sign_edge = None
    polish = True
    polish_from = (Verdict.UNSTABLE, Verdict.ASYMPTOTICALLY_STABLE)
    polish_power = 0                  # estimated: linear at a damped mode, sqrt at an undamped one
    hamiltonian = False

    def columns(self, vehicle: object, margins: bool = True) -> tuple[Column, ...]:
        return self.COLUMNS                        # no loop margins among them

    def present(self, vehicle: Vehicle) -> bool:
        return vehicle.hydrodynamics is not None

    def default_tolerances(self) -> DissipativeTolerances:
        return DissipativeTolerances()

    def analyse(self, vehicle: Vehicle, points: Points, tolerances: DissipativeTolerances | None,
                fast: bool, margins: bool = True) -> DissipativeResult:
        return analyse(vehicle, points, tolerances, fast)   # no loop margins to leave out

    def bisection_value(self, result: DissipativeResult) -> Array:
        return result.growth_rate

    def bisects_on_sign(self, code_a: NDArray[np.int64], code_b: NDArray[np.int64], value_a: Array,
                        value_b: Array) -> NDArray[np.bool_]:
        """Between asymptotically stable and unstable, the growth rate crosses zero."""
        pair = [TABLE.code(Verdict.ASYMPTOTICALLY_STABLE), TABLE.unstable]
        return (np.isin(code_a, pair) & np.isin(code_b, pair) & (code_a != code_b)
                & np.isfinite(value_a) & np.isfinite(value_b))

    def threshold_forms(self, batch: BatchAnalysis, vehicle: Vehicle) -> ClosedFormResult:
        """The verdict's closed form and, at points where none applies, the first of
        ``THRESHOLD_FORMS`` that does: a condition whose root is a threshold but which
        decides no verdict (e.g. det(-L)'s sway-yaw factor with l != 0).  Its dF/dnu is that
        of the holding forces, as in the verdict."""
        d = batch.layers[self.name]
        own = d.closed_form
        n = len(batch)
        forms = own.forms + tuple(THRESHOLD_FORMS.values())
        out = ClosedFormResult.empty(forms, n)
        out.index[:], out.verdict[:] = own.index, own.verdict
        c = own.lhs.shape[-1]
        out.lhs[:, :c], out.rhs[:, :c], out.holds[:, :c] = own.lhs, own.rhs, own.holds
        todo = np.flatnonzero((out.index < 0) & (d.verdict != ERROR_CODE))
        if todo.size == 0:
            return out
        shape = batch.batch_shape
        points = batch.points
        mp, mu, nu = points.mp.take(todo), points.state[todo], points_nu(points)[todo]
        hydro = take_hydro(broadcast_hydro(vehicle.hydrodynamics, shape), todo)
        rho = np.broadcast_to(np.asarray(vehicle.fluid_density, dtype=float), shape).reshape(-1)[todo]
        models = points.model_dim[todo]
        for k, form in enumerate(THRESHOLD_FORMS.values()):
            for n_dim in (6, 9):
                sub = np.flatnonzero((models == n_dim) & (out.index[todo] < 0))
                if sub.size == 0:
                    continue
                sub_mp, sub_mu = mp.take(sub), mu[sub, :n_dim]
                _, dnu = holding_forces(sub_mp, take_hydro(hydro, sub), rho[sub], sub_mu, nu[sub])
                check = form.check(sub_mp, sub_mu, dnu, d.tolerances.structure_rtol)
                codes, holds = decide_closed_form(form, check, d.tolerances.condition_rtol, TABLE)
                out.record(len(own.forms) + k, check, codes, holds, check.applies, todo[sub])
        return out


LAYER = DissipativeLayer()
