"""The ideal-fluid verdict: Leonard's model, by the spectrum and the energy-Casimir test.

At each relative equilibrium the linearisation is restricted to the level set of the
conserved quantities (Casimirs and symmetry integrals), its spectrum computed with the
structural zeros removed (``stability.spectrum``), and the energy-Casimir certificate
sought over the whole family of multipliers (``stability.energy_casimir``); Leonard's
Theorems 1-3 (``theorems``) cross-check the result where they apply.  The decision table
(docs/physics.md, "Stability and the verdicts"):

* ``unstable``: the largest real part exceeds its tolerance;
* ``lyapunov_stable``: otherwise, a certificate with margin above ``margin_tol``;
* ``inconclusive``: |margin| within ``margin_tol`` (a boundary), or a certificate found
  only because ``rank_tol`` treats the state as degenerate, or a stable verdict without
  margin: a growth the tolerances cannot see (``spectrum.hidden_growth``) above
  ``spectrum.RATE_RTOL`` times the motion's own rate (``scaling.motion_rate``);
* ``spectrally_stable``: otherwise (no certificate exists or none was found).

Points sharing a model and a conserved set are computed together; with ``fast`` (the
sweep), generic leonard-9 points go through ``fast.analyse_fast`` first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehstab.physics import dynamics, integrals
from vehstab.physics.control import Shaping
from vehstab.physics.mass_properties import MassProperties
from vehstab.physics.scaling import motion_rate, scaled_pieces
from vehstab.repeats import distinct_values
from vehstab.stability.closed_form import ClosedFormResult, decide as decide_closed_form
from vehstab.stability.energy_casimir import energy_casimir_margin, multipliers
from vehstab.stability.ideal.fast import BAND, analyse_fast
from vehstab.stability.ideal.fast import applies as fast_applies
from vehstab.stability.ideal.theorems import THEOREMS, axial_axis
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.protocol import Column, Layer, layer_growth, layer_verdicts
from vehstab.stability.results import NONFINITE_RESULT_ERROR, RESIDUAL_ERROR, LayerResult, Points, Spectrum
from vehstab.stability.spectrum import (CONDITIONED_RTOL, RATE_RTOL, conditioned_growth_tol, hidden_growth,
                                        restricted_linearisation, spectrum)
from vehstab.stability.verdicts import ERROR_CODE, DecisionTable, Verdict

Array = NDArray[np.float64]

# Worst to best (codes: unstable 0 ... lyapunov_stable 3).
TABLE = DecisionTable("ideal", (Verdict.UNSTABLE, Verdict.INCONCLUSIVE, Verdict.SPECTRALLY_STABLE,
                                Verdict.LYAPUNOV_STABLE))
MAX_CONSERVED = 5          # at most: Pi.P, |P|^2 and Pi1..3 (kirchhoff-6, a sphere)


def decide(growth: Array, growth_tol: Array, margin: Array, margin_tol: float) -> NDArray[np.int8]:
    """Verdict codes (``TABLE``) from the largest real part and the energy-Casimir margin.

    A NaN margin means no certificate could be attempted (grad H outside the span of the
    conserved gradients); such a point is at best spectrally stable.
    """
    unstable = growth > growth_tol
    certified = margin > margin_tol
    boundary = np.abs(margin) <= margin_tol
    codes = TABLE.full(growth.shape[0], Verdict.SPECTRALLY_STABLE)
    codes[boundary] = TABLE.inconclusive
    codes[certified] = TABLE.code(Verdict.LYAPUNOV_STABLE)
    codes[unstable] = TABLE.unstable
    return codes


@dataclass
class Certificate:
    """The energy-Casimir test at N points (flat arrays; ``energy_casimir`` for the method).

    ``margin`` is dimensionless (NaN: grad H outside the span of the conserved gradients,
    so no certificate can exist; +inf: the conserved quantities alone confine the motion);
    ``definite`` +1 / -1 / 0; ``multipliers`` (N, MAX_CONSERVED) in SI (H per unit of
    g_k), NaN-padded in the order of ``conserved(i)``; ``conserved_set`` indexes
    ``conserved_names``.  ``near_degenerate`` marks points that ``rank_tol`` treats as
    degenerate although they are not exactly: a margin found there is no certificate.
    """

    margin: Array
    definite: NDArray[np.int8]
    free_multipliers: NDArray[np.int64]
    exhaustive: NDArray[np.bool_]
    multiplier_limit: NDArray[np.bool_]
    near_degenerate: NDArray[np.bool_]
    multipliers: Array
    conserved_set: NDArray[np.int64]
    conserved_names: list[tuple[str, ...]]

    @classmethod
    def empty(cls, n: int) -> "Certificate":
        return cls(np.full(n, np.nan), np.zeros(n, np.int8), np.zeros(n, np.int64), np.ones(n, bool),
                   np.zeros(n, bool), np.zeros(n, bool), np.full((n, MAX_CONSERVED), np.nan), np.full(n, -1),
                   [])

    def conserved(self, i: int) -> tuple[str, ...]:
        """The names of the conserved quantities point i's test used."""
        return self.conserved_names[self.conserved_set[i]] if self.conserved_set[i] >= 0 else ()

    def certified(self, i: int, margin_tol: float) -> bool:
        """A certificate, not a margin found only at a near-degenerate point."""
        return bool(self.margin[i] > margin_tol and not self.near_degenerate[i])


@dataclass
class IdealResult(LayerResult):
    """The ideal layer over N points: ``LayerResult`` plus the energy-Casimir ``certificate``;
    its ``closed_form`` is Leonard's theorem that applies (``theorems.THEOREMS``)."""

    certificate: Certificate


def _near_degenerate(mu: Array, s: Array, rank: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Points whose conserved gradients were judged dependent by the tolerance but are not
    dependent exactly: e.g. creeping at 1e-12 m/s, which rank_tol treats as rest.

    A dependency is exact when the dropped singular values are round-off and the state has
    the structure that makes it so (P || Gamma exactly in 9-D; P = 0 or Pi || P in 6-D).
    Certificates found at such near-degenerate points do not carry over (the motion may be
    unstable at an undetectably small rate), so the pipeline does not claim them.
    """
    full = min(s.shape[-1], mu.shape[-1])
    dropped = np.where(rank < full, np.take_along_axis(s, np.minimum(rank, full - 1)[:, None], axis=-1)[:, 0], 0.0)
    roundoff = dropped <= 64 * np.finfo(float).eps * np.maximum(1.0, s[:, 0])
    p = mu[:, 3:6]
    if mu.shape[-1] == 9:
        structural = np.all(np.cross(p, mu[:, 6:9]) == 0, axis=-1)
    else:
        structural = np.all(p == 0, axis=-1) | np.all(np.cross(mu[:, 0:3], p) == 0, axis=-1)
    return (rank < full) & ~(roundoff & structural)


def _analyse_group(mp: MassProperties, mu: Array, group: tuple, tol: Tolerances, spec: Spectrum,
                   cert: Certificate, idx: NDArray[np.intp], fast: bool = False, shaping: Shaping | None = None) -> None:
    """Spectrum and energy-Casimir test for points sharing a model and conserved set.

    With ``fast``, leonard-9 points go through ``fast.analyse_fast`` first; the points it
    cannot decide with margin (and every other model) take the general path, and so do the
    points whose growth_tol is not clearly below RATE_RTOL times the motion's own rate: only
    the general path has the eigenvectors that ``spectrum.hidden_growth`` needs.
    """
    n = mu.shape[-1]
    rest = np.arange(idx.size)
    rate = motion_rate(mp, *dynamics.velocities(mp, mu))
    spec.rate_scale[idx] = rate
    if fast and shaping is None and fast_applies(group, n):
        res = analyse_fast(mp, mu, group, tol)
        res.decided &= (res.growth_rate >= BAND * res.growth_tol) | (res.growth_tol <= RATE_RTOL * rate / BAND)
        where = idx[res.decided]
        spec.store(where, res.eigenvalues[res.decided], n - res.eigenvalues.shape[-1], res.growth_rate[res.decided],
                   res.growth_tol[res.decided])
        cert.margin[where], cert.definite[where] = res.margin[res.decided], res.definite[res.decided]
        cert.multipliers[where, :len(group)] = res.multipliers[res.decided]
        # free_multipliers 0, exhaustive, no limit and near_degenerate False: the empty values.
        rest = np.flatnonzero(~res.decided)
    if rest.size:
        _analyse_general(mp.take(rest), mu[rest], group, tol, spec, cert, idx[rest], rate[rest], shaping)


def _analyse_general(mp: MassProperties, mu: Array, group: tuple, tol: Tolerances, spec: Spectrum,
                     cert: Certificate, idx: NDArray[np.intp], rate: Array, shaping: Shaping | None = None) -> None:
    """Spectrum and energy-Casimir test by the general path: SVD of the conserved
    gradients (any rank), LAPACK spectrum of Z^T L Z, the full multiplier family; both in
    the balanced coordinates of ``scaling.balanced_scales``.  With ``shaping``, of the
    shaped Hamiltonian (``scaling.scaled_pieces``)."""
    pc = scaled_pieces(mp, mu, group, shaping)
    e_ref, dd, jac, grad_h, hess_h = pc["e_ref"], pc["dd"], pc["jac"], pc["grad_h"], pc["hess_h"]
    sizes, quad, u, s, vt = pc["sizes"], pc["quad"], pc["u"], pc["s"], pc["vt"]
    rank = np.sum(s > tol.rank_tol, axis=-1)
    cert.near_degenerate[idx] = _near_degenerate(mu, s, rank)
    for r in distinct_values(rank):
        sel = rank == r
        where = idx[sel]
        kernel = u[sel][..., r:]
        restricted = restricted_linearisation(jac[sel], kernel)
        eig, growth, scale = spectrum(restricted)
        growth_tol = tol.growth_rtol * scale
        # A growth under growth_tol, certain by its own conditioning (next to the edge of
        # positive kinetic energy, where ||Z^T L Z||_F diverges): its bound is the tolerance.
        conditioned = conditioned_growth_tol(restricted, scale, (growth <= growth_tol)
                                             & (growth > CONDITIONED_RTOL * scale))
        used = np.where(np.isnan(conditioned), growth_tol, conditioned)
        spec.store(where, eig, r, growth, used)
        # What the tolerances could hide, where growth_tol alone is not small against the
        # motion's own rate (``analyse`` makes such a point inconclusive if it is not).
        spec.hidden_growth[where] = hidden_growth(restricted, scale, growth_tol,
                                                  (growth <= used) & (growth_tol > RATE_RTOL * rate[sel]))
        lam, free, resid = multipliers(grad_h[sel], u[sel], s[sel], vt[sel], int(r))
        in_span = resid <= tol.span_rtol
        ec = energy_casimir_margin(hess_h[sel], kernel, lam, free, quad, 1.0 / sizes[sel], dd[sel], in_span)
        cert.margin[where], cert.definite[where] = ec.margin, ec.definite
        cert.free_multipliers[where], cert.exhaustive[where] = ec.free, ec.exhaustive
        cert.multiplier_limit[where] = ec.limit
        # Back to SI: lambda_k in units of H / g_k.
        cert.multipliers[where, :quad.shape[0]] = ec.multipliers * e_ref[sel, None] / sizes[sel]


def analysable(points: Points) -> NDArray[np.bool_]:
    """Points with finite inputs and an equilibrium of the family: the ideal layer analyses
    them (a state that is not exactly an equilibrium too: its residual error is reported)."""
    return points.ok | (points.error_code == RESIDUAL_ERROR)


def certify(mp: MassProperties, state: Array, model_dim: NDArray[np.int64], member: NDArray[np.bool_],
            tol: Tolerances, fast: bool = False, shaping: Shaping | None = None,
            symmetric: NDArray[np.bool_] | None = None) -> tuple[Spectrum, Certificate]:
    """Spectrum and energy-Casimir test at the points of ``member``, grouped by model
    (``model_dim``) and conserved set: the Casimirs and the momentum integral of each axis
    about which the vehicle (and ``symmetric``, (N, 3), when given: e.g. the shaping) is
    axisymmetric.  With ``shaping``, of the shaped Hamiltonian."""
    n_pts = state.shape[0]
    spec, cert = Spectrum.empty(n_pts), Certificate.empty(n_pts)
    for n in (6, 9):
        inside = (model_dim == n) & member
        if not inside.any():
            continue
        axes = integrals.symmetry_axes(mp, n, tol.symmetry_rtol)
        if symmetric is not None:
            axes = axes & symmetric
        # Encode the symmetry-axes mask as 3 bits so grouping is a cheap integer unique.
        code = axes @ np.array([1, 2, 4])
        for key in distinct_values(code[inside]):
            idx = np.flatnonzero(inside & (code == key))
            group = integrals.conserved_set(n, tuple(bool(key >> b & 1) for b in range(3)))
            cert.conserved_set[idx] = len(cert.conserved_names)
            cert.conserved_names.append(tuple(item.name for item in group))
            whole = idx.size == n_pts                     # one group: no copies
            _analyse_group(mp if whole else mp.take(idx), state[:, :n] if whole else state[idx, :n], group, tol,
                           spec, cert, idx, fast, shaping)
    return spec, cert


def decide_certified(spec: Spectrum, cert: Certificate, tol: Tolerances) -> NDArray[np.int8]:
    """The four-word verdict (``TABLE``) of a spectrum and its energy-Casimir test (``certify``),
    the ideal fluid's and the shaped loop's one rule: ``decide``, then inconclusive where a
    certificate holds only at a nearly degenerate state (the rank tolerance made it), and
    where ill-conditioning leaves no margin: where a growth the tolerances cannot see is not
    small against the motion's own rate, neither a spectrum nor a certificate computed at
    that conditioning decides (``spectrum.RATE_RTOL``; sets ``spec.ill_conditioned``)."""
    verdict = decide(spec.growth_rate, spec.growth_tol, cert.margin, tol.margin_tol)
    verdict[cert.near_degenerate & (verdict == TABLE.code(Verdict.LYAPUNOV_STABLE))] = TABLE.inconclusive
    spec.ill_conditioned[:] = (verdict != TABLE.unstable) & (spec.hidden_growth > RATE_RTOL * spec.rate_scale)
    verdict[spec.ill_conditioned] = TABLE.inconclusive
    return verdict


def analyse(points: Points, tol: Tolerances, fast: bool = False) -> IdealResult:
    """The ideal layer at every analysable point; marks the points whose spectrum or
    tolerance came out non-finite (``NONFINITE_RESULT_ERROR`` in ``points``)."""
    mp, state = points.mp, points.state
    finite = analysable(points)
    spec, cert = certify(mp, state, points.model_dim, finite, tol, fast)
    verdict = decide_certified(spec, cert, tol)
    # An overflowed scale (e.g. a speed of 1e200) would make every tolerance infinite and
    # every verdict vacuous: that is a failed point, not a stable one.
    nonfinite = ~np.isfinite(spec.growth_rate) | ~np.isfinite(spec.growth_tol) | np.isnan(points.residual)
    points.fail(nonfinite & finite, NONFINITE_RESULT_ERROR)
    failed = ~points.ok
    verdict[failed] = ERROR_CODE
    spec.ill_conditioned[failed] = False
    closed = closed_forms(mp, state, points.model_dim, tol)
    closed.forget(failed)                    # no cross-check of a point that failed
    return IdealResult(TABLE, verdict, spec, closed, tol, cert)


def closed_forms(mp: MassProperties, state: Array, model_dim: NDArray[np.int64], tol: Tolerances) -> ClosedFormResult:
    """Evaluate every registered theorem; at most one applies to a given state."""
    n = state.shape[0]
    forms = tuple(THEOREMS.values())
    out = ClosedFormResult.empty(forms, n)
    with np.errstate(all="ignore"):
        six = model_dim[:, None] == 6
        mu = np.where(six, np.concatenate([state[:, :6], np.zeros((n, 3))], axis=1), state)
        axis = axial_axis(mp, state)
        for k, form in enumerate(forms):
            check = form.check(mp, axis, mu, tol.symmetry_rtol)
            codes, holds = decide_closed_form(form, check, tol.theorem_rtol, TABLE)
            out.record(k, check, codes, holds, check.applies)
    return out


def _margin(result: IdealResult) -> Array:
    return result.certificate.margin


def _theorem(result: IdealResult) -> NDArray[np.int64]:
    return result.closed_form.index


def _theorem_verdict(result: IdealResult) -> NDArray[np.int8]:
    return np.where(result.closed_form.index >= 0, result.closed_form.verdict, ERROR_CODE)


class IdealLayer(Layer):
    """The ideal layer in the registry (``stability.protocol.Layer``)."""

    name = "ideal"
    table = TABLE
    title = "ideal-fluid verdict"
    needs = ""
    verdict_column = "verdict"
    growth_column = "growth_rate"
    COLUMNS = (
        Column("verdict", "verdict", layer_verdicts, {"units": "1"}, TABLE.words),
        Column("growth_rate", "float", layer_growth,
               {"long_name": "largest real part of the restricted spectrum", "units": "1/s"}),
        Column("margin", "float", _margin,
               {"long_name": "energy-Casimir margin (smallest eigenvalue of the restricted Hessian "
                             "over its scale; > 0 certifies Lyapunov stability)", "units": "1"}),
        Column("theorem", "form", _theorem, {"units": "1"}, dict(enumerate(THEOREMS)), missing="none"),
        Column("theorem_verdict", "verdict", _theorem_verdict,
               {"units": "1", "comment": "verdict of Leonard's closed form; -1 where none applies"}, TABLE.words,
               missing="none"),
    )
    sign_method = "margin"
    sign_edge = Verdict.LYAPUNOV_STABLE
    polish = True
    polish_from = (Verdict.UNSTABLE,)
    polish_power = 2
    hamiltonian = True

    def columns(self, vehicle: object, margins: bool = True) -> tuple[Column, ...]:
        return self.COLUMNS                        # no loop margins among them

    def present(self, vehicle: object) -> bool:
        return True

    def default_tolerances(self) -> Tolerances:
        return Tolerances()

    def analyse(self, vehicle: object, points: Points, tolerances: Tolerances, fast: bool,
                margins: bool = True) -> IdealResult:
        return analyse(points, tolerances, fast)   # no loop margins to leave out

    def bisection_value(self, result: IdealResult) -> Array:
        return result.certificate.margin

    def forms_without_spectrum(self, points: Points, tolerances: Tolerances) -> ClosedFormResult:
        return closed_forms(points.mp, points.state, points.model_dim, tolerances)

    def bisects_on_sign(self, code_a: NDArray[np.int64], code_b: NDArray[np.int64], value_a: Array,
                        value_b: Array) -> NDArray[np.bool_]:
        """The margin is linear in the distance to a boundary that a certified side has."""
        lyapunov = TABLE.code(Verdict.LYAPUNOV_STABLE)
        return (((code_a == lyapunov) | (code_b == lyapunov)) & np.isfinite(value_a) & np.isfinite(value_b)
                & (np.sign(value_a) != np.sign(value_b)))


LAYER = IdealLayer()
