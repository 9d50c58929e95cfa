"""Plain-language explanations attached to each result ("why this verdict")."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vehstab.report.numbers import rate_text
from vehstab.stability.dissipative.layer import FIN_NO_FLOW, FIN_OFF_AXIS, DissipativeResult, mode_name
from vehstab.stability.ideal.layer import IdealResult
from vehstab.stability.ideal.theorems import axial_axis, leonard_structure
from vehstab.stability.results import BatchAnalysis
from vehstab.stability.spectrum import RATE_RTOL
from vehstab.stability.verdicts import Verdict


def _energy_casimir_note(ec: dict[str, Any], exhaustive: bool, near_degenerate: bool) -> str:
    used = ", ".join(ec["conserved"])
    margin = ec["margin"]
    if not ec["gradient_in_span"]:
        return ("no certificate can exist: grad H is not a combination of the gradients of "
                f"{used} at this point (a nongeneric point without the symmetry that would supply "
                "the missing integral); sub-Casimirs are not used")
    if near_degenerate and margin > 0:
        return (f"not certified: H - sum(lambda_k g_k) is {ec['definite']} definite on the level set of {used} "
                f"(margin {margin:.3g}) only because rank_tol treats this state as degenerate")
    if math.isinf(margin) and margin > 0:
        return f"certified: the conserved quantities {used} alone confine every perturbation"
    if ec["certified"]:
        return (f"certified: H - sum(lambda_k g_k) is {ec['definite']} definite on the level set of "
                f"{used}; margin {margin:.3g}")
    text = f"no definite combination of H and {used} (best margin {margin:.3g})"
    if ec["free_multipliers"] > 1 and not exhaustive:
        text += f"; {ec['free_multipliers']} free multipliers were searched one at a time, so this is not exhaustive"
    return text


def _theorem_note(ideal: IdealResult, i: int, result: Any) -> list[str]:
    """Why Leonard's theorem that applies at point i says what it says, by condition id."""
    theorem = result.theorem
    closed = ideal.closed_form
    form = closed.form(i)
    notes = []
    if theorem["verdict"] == Verdict.INCONCLUSIVE.value:
        return [f"on the boundary of {form.id}: a condition holds with equality, which the paper's analysis "
                "does not cover"]
    sides = {c.id: (float(closed.lhs[i, k]), float(closed.rhs[i, k])) for k, c in enumerate(form.conditions)}
    failed = [c.id for k, c in enumerate(form.conditions) if not closed.holds[i, k]]
    axis = result.parameters.get("axis")
    for cid in failed:
        lhs, rhs = sides[cid]
        if cid == "axis":                                              # Theorem 2
            notes.append(f"translation along {axis}, the longer horizontal axis: the Munk moment "
                         "turns the body broadside (yaw), however far the CG is lowered (Leonard's Theorem 2)")
        elif cid == "bottom-heavy":
            notes.append("top-heavy: gravity's moment tips the vehicle over (a real eigenvalue pair)")
        elif cid == "pitch":
            notes.append(f"too fast for its bottom-heaviness: the Munk moment beats the righting moment in "
                         f"pitch (needs m g l > {rhs:.4g} N m; it has {lhs:.4g} N m)")
        elif cid == "spin":                                            # Theorem 1
            notes.append(f"not enough spin for the Munk moment (Leonard's Theorem 1): needs (Pi/P)^2 > "
                         f"4 I_perp (1/m_k - 1/m_perp) = {rhs:.4g} m^2; it has {lhs:.4g} m^2")
    if "spectral" in failed:                                           # Theorem 3
        lhs, rhs = sides["spectral"]
        notes.append("rising or falling too fast for its spin and bottom-heaviness (Leonard's Theorem 3): "
                     f"needs m g l > (1/m3 - 1/m1) P3^2 - Pi3^2 / (4 I_eff) = {rhs:.4g} N m; it has {lhs:.4g} N m")
    elif "energy-casimir" in failed:
        lhs, rhs = sides["energy-casimir"]
        notes.append("held by gyroscopic coupling only: the spectral condition of Theorem 3 holds, but the "
                     "condition the genuine integrals can certify needs m g l > (1/m3 - 1/m1) P3^2 = "
                     f"{rhs:.4g} N m; it has {lhs:.4g} N m")
    if not theorem["agrees"] and result.conditioning:
        notes.append(f"the closed form says {theorem['verdict']}; the numerics cannot decide at this conditioning "
                     "(ill-conditioned, above)")
    elif not theorem["agrees"]:
        notes.append(f"the closed form says {theorem['verdict']}, the numerics {result.verdict.value if result.verdict else 'error'}: "
                     "expected only within tolerance of a boundary")
    return notes


def result_notes(result: Any, batch: BatchAnalysis, i: int) -> list[str]:
    """The energy-Casimir note first, then the verdict's explanation and caveats."""
    ec = result.energy_casimir
    ideal = batch.ideal
    cert = ideal.certificate
    notes = [_energy_casimir_note(ec, bool(cert.exhaustive[i]), bool(cert.near_degenerate[i]))]
    if result.error:
        return notes + [f"computation failed: {result.error}"]
    growth = result.growth_rate
    verdict = result.verdict
    if verdict is Verdict.UNSTABLE:
        lead = max(result.eigenvalues, key=lambda z: z.real)
        kind = "a real eigenvalue" if abs(lead.imag) <= 1e-9 * abs(lead) else "an oscillatory mode"
        notes.append(f"spectrally unstable: {kind} grows at {growth:.4g} 1/s (e-folding time {1.0 / growth:.3g} s)")
    elif verdict is Verdict.SPECTRALLY_STABLE:
        notes.append("every eigenvalue is on the imaginary axis but no energy-Casimir certificate exists: "
                     "this is linear (spectral) stability only, and dissipation can destabilise motions held by "
                     "gyroscopic effects (Bloch et al. 1994)")
    elif verdict is Verdict.INCONCLUSIVE and result.conditioning:
        notes.append(ill_conditioned_note(result.conditioning, growth, result.tolerances["growth_tol"],
                                          result.eigenvalues,
                                          "a certificate" if ec["certified"] else "the spectrum"))
    elif verdict is Verdict.INCONCLUSIVE and cert.near_degenerate[i]:
        notes.append("within rank_tol of a degenerate state (e.g. nearly at rest) but not exactly at one: a "
                     "certificate of the degenerate state does not carry over, and the motion may be unstable at "
                     "an undetectably small rate")
    elif verdict is Verdict.INCONCLUSIVE:
        notes.append("boundary case: the definiteness margin and the largest real part both vanish within "
                     "tolerance; neither stability nor instability is proven (higher-order terms decide)")
    if result.theorem:
        notes.extend(_theorem_note(ideal, i, result))
    elif _theorem_blocked_by_couplings(batch, i):
        notes.append("no closed-form cross-check: Leonard's Theorems 1-3 assume diagonal J and M and "
                     "D = m l hat(e3), which this vehicle's added-mass couplings break; the spectrum and the "
                     "energy-Casimir test decide alone")
    if result.model == "leonard-9" and result.orbit_dimension < 6:
        notes.append(f"nongeneric (P parallel to Gamma): coadjoint orbit of dimension {result.orbit_dimension}; "
                     "sub-Casimirs are not used, since perturbations leave that stratum")
    elif result.model == "kirchhoff-6" and result.orbit_dimension < 4:
        notes.append(f"nongeneric (P = 0): coadjoint orbit of dimension {result.orbit_dimension}")
    speed = result.parameters.get("speed")
    axis = result.parameters.get("axis")
    if speed and axis is not None and not _is_major_axis(batch, i, axis):
        notes.append("not a streamlined motion (not along the major axis): the potential-flow model ignores "
                     "vortex shedding, which matters here (Leonard 1997, Remark 5)")
    return notes


def conditioning_dict(layer: Any, i: int) -> dict[str, Any] | None:
    """Why point i of a layer is inconclusive for ill-conditioning (``spectrum.hidden_growth``
    against ``spectrum.RATE_RTOL`` times the motion's own rate), or None where it is not."""
    spec = layer.spectrum
    if not spec.ill_conditioned[i]:
        return None
    return {"hidden_growth": float(spec.hidden_growth[i]), "rate_scale": float(spec.rate_scale[i]),
            "rate_rtol": RATE_RTOL}


# What makes a spectrum stiff, by whose spectrum it is: next to the edge of positive kinetic
# energy the inverse inertia diverges; a closed loop is stiff when its gains are large.
STIFF_BECAUSE = {
    "inertia": "as next to the edge of positive kinetic energy, where the inverse inertia diverges",
    "gains": "as when the controller's gains are large against the vehicle's own time scales, or next to the "
             "edge of positive kinetic energy",
}


def ill_conditioned_note(conditioning: dict[str, Any], growth: float, growth_tol: float, eigenvalues: list,
                         evidence: str, cause: str = "inertia") -> str:
    """Why a point is inconclusive for ill-conditioning: the growth its tolerances cannot
    see against the motion's own rate (``spectrum.hidden_growth``, ``scaling.motion_rate``);
    ``cause`` (a key of ``STIFF_BECAUSE``) says what makes such a spectrum stiff."""
    hidden, rate, rtol = conditioning["hidden_growth"], conditioning["rate_scale"], conditioning["rate_rtol"]
    stiff = max((abs(complex(*z)) if isinstance(z, (list, tuple)) else abs(z) for z in eigenvalues), default=0.0)
    return (f"ill-conditioned: a growth of up to {hidden:.3g} 1/s would go unseen here, and that is not small "
            f"against the motion's own rate, {rate:.3g} 1/s (the largest of |v|/a, |Omega| and sqrt(|m g l| / I); "
            f"a stable verdict needs at most {rtol:g} of it). The linearisation is stiff (|lambda| up to "
            f"{stiff:.3g} 1/s, growth_tol {growth_tol:.3g} 1/s), {STIFF_BECAUSE[cause]}; the largest real part "
            f"computed, {growth:.4g} 1/s, is neither confirmed nor excluded, and {evidence} at this conditioning "
            "is not claimed as stability")


def kink_note(kink: dict[str, Any], verdict: str, growth: float) -> str:
    """Why a motion where the forces are not differentiable is unstable or inconclusive
    (``stability.dissipative.smoothness``)."""
    up, down = kink["one_sided_growth_rates"]
    what = (f"the forces are not differentiable at this motion ({'; '.join(kink['terms'])}), so it has no "
            "linearisation; the one-sided ones (d|x|/dx = +1 and -1 at the kink) have largest real parts "
            f"{up:.4g} and {down:.4g} 1/s")
    if verdict == "unstable":
        side = f"{', '.join(kink['velocities'])} {'>' if kink['unstable_side'] > 0 else '<'} 0"
        return (f"unstable: {what}. On the side {side}, a real mode grows at "
                f"{growth:.4g} 1/s and stays on that side, where the field is smooth: perturbations along it grow")
    return f"inconclusive: {what}, and neither side has a growing real mode that stays on its own side"


def _theorem_blocked_by_couplings(batch: BatchAnalysis, i: int) -> bool:
    """An axial motion with P != 0 (where Theorems 1-3 speak) of a vehicle whose added-mass
    couplings break Leonard's structure."""
    points = batch.points
    mp = points.mp.take(np.array([i]))
    n = int(points.model_dim[i])
    mu = np.zeros((1, 9))
    mu[0, :n] = points.state[i, :n]
    return bool(not leonard_structure(mp, batch.ideal.tolerances.symmetry_rtol)[0] and np.any(mu[0, 3:6] != 0)
                and axial_axis(mp, mu if n == 9 else mu[:, :6])[0] >= 0)


def _is_major_axis(batch: BatchAnalysis, i: int, axis: str) -> bool:
    k = ("b1", "b2", "b3").index(axis)
    m = batch.points.mp.mass_diag[i]
    # The major axis has the least added mass (a_i > a_j <=> m_i < m_j).
    return bool(m[k] <= np.min(m) * (1 + batch.ideal.tolerances.symmetry_rtol))


def dissipative_notes(block: dict[str, Any], layer: DissipativeResult, i: int, ideal: Verdict | None) -> list[str]:
    """Why the dissipative verdict is what it is, and where its model is stretched."""
    verdict, growth = block["verdict"], block["growth_rate"]
    tol = float(layer.growth_tol[i])
    notes = []
    if verdict is None and ideal is None:
        return ["computation failed: the ideal-fluid layer failed at this point"]
    if verdict is None:
        return ["computation failed: the forced linearisation, or its scale, is not finite at this point (the "
                "hydrodynamic coefficients are too large for floating-point arithmetic at this motion; the "
                "ideal-fluid layer did not fail)"]
    if block.get("nondifferentiable"):
        notes.append(kink_note(block["nondifferentiable"], verdict, growth))
    elif verdict == "asymptotically_stable":
        notes.append(f"asymptotically stable: every mode decays, the slowest at {rate_text(growth)}")
    elif verdict == "unstable":
        lead = max((complex(*z) for z in block["eigenvalues"]), key=lambda z: z.real)
        kind = "a real eigenvalue" if abs(lead.imag) <= 1e-9 * abs(lead) else "an oscillatory mode"
        notes.append(f"unstable with the forces beyond the ideal fluid: {kind} ({mode_name(layer.mode_shares[i])}) "
                     f"grows at {rate_text(growth)}")
    elif block.get("conditioning"):
        notes.append("inconclusive: " + ill_conditioned_note(block["conditioning"], growth, tol, block["eigenvalues"],
                                                             "the spectrum"))
    else:
        mode = f"the {mode_name(layer.mode_shares[i])} mode"
        notes.append(f"inconclusive: nothing damps {mode} (largest Re lambda = {growth:.3g} 1/s, within "
                     f"{tol:.3g} 1/s of zero); add a derivative that acts on it to decide")
    thrust = np.asarray(block["thrust"] + block["torque"], dtype=float)
    if ideal is Verdict.LYAPUNOV_STABLE and verdict == "unstable":
        notes.append("the forces destabilise a motion the ideal fluid certifies: they do not conserve the Casimirs "
                     "the certificate uses, so its energy-Casimir function is no Lyapunov function here "
                     "(dissipation-induced instability, Bloch et al. 1994)")
    if np.any(thrust != 0):
        # Constant in the body frame, the thrust has no derivative: it holds the motion
        # but adds nothing to the linearisation (a world-fixed force would, through Gamma).
        notes.append("the holding thrust is body-fixed (a follower force): it holds the motion, and being constant "
                     "in the body frame it adds nothing to the linearisation")
    if layer.fin_out_of_range[i] == FIN_NO_FLOW:
        notes.append("at rest the fins give no lift (their lift is proportional to |u|): they neither damp nor "
                     "steer this motion")
    elif layer.fin_out_of_range[i] == FIN_OFF_AXIS:
        notes.append("the fin model is outside its range: it holds for motion along +-b1 at small incidence "
                     "(docs/physics.md), and this motion is not")
    cf = block["closed_form"]
    if cf is not None and cf["verdict"] != verdict:
        notes.append(f"the closed form {cf['id']} says {cf['verdict']}, the spectrum {verdict}: expected only "
                     "within tolerance of a boundary")
    return notes
