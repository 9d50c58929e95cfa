"""The ``closed_loop`` block of a result (docs/json.md), and why its verdict is what it is."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vehstab.physics.control import GIMBAL_MARGIN, nonzero_gains, take_control
from vehstab.physics.feedback import shaping_torque_jacobian
from vehstab.physics.forces import SNAME_TO_BODY, VELOCITY_NAMES
from vehstab.physics.scaling import state_scales
from vehstab.report.closed_loop_modes import mode_phrase, named_modes
from vehstab.report.notes import conditioning_dict, ill_conditioned_note
from vehstab.report.numbers import finite_or_none, rate_text
from vehstab.stability.closed_loop.layer import ClosedLoopResult
from vehstab.stability.results import BatchAnalysis
from vehstab.stability.verdicts import Verdict

# The simulation's default start (``simulation.settings.DEFAULT_PERTURBATION``): the torque
# law is quoted at a perturbation of this relative size in scaled coordinates.
TORQUE_PERTURBATION = 1e-3


def _margins(layer: ClosedLoopResult, i: int) -> list[dict[str, Any]]:
    rows = []
    for name, m in layer.margins.items():
        if m is None or not bool(np.asarray(m.stable)[i]):
            rows.append({"actuator": name, "gain_margin": {"lower": None, "upper": None}, "phase_margin": None,
                         "crossover_frequencies": [], "phase_margin_frequency": None, "delay_margin": None,
                         "disk_margin": {"alpha": None, "gain": [None, None], "phase": None}})
            continue
        crossings = [float(w) for w in np.asarray(m.crossovers)[i] if math.isfinite(w)]
        phases = np.asarray(m.phase_margins)[i]
        at = np.flatnonzero(phases == m.phase_margin[i])           # the crossover that sets the margin
        extra = {"frequency_grid": True} if bool(np.asarray(m.frequency_grid)[i]) else {}
        rows.append({"actuator": name, **extra,
                     "gain_margin": {"lower": float(m.gain_lower[i]), "upper": float(m.gain_upper[i])},
                     "phase_margin": float(m.phase_margin[i]), "crossover_frequencies": crossings,
                     "phase_margin_frequency": float(np.asarray(m.crossovers)[i][at[0]]) if at.size else None,
                     "delay_margin": float(m.delay_margin[i]),
                     "disk_margin": {"alpha": float(m.disk_alpha[i]), "gain": [float(g) for g in m.disk_gain[i]],
                                     "phase": float(m.disk_phase[i])}})
    return rows


def requirement_rows(layer: ClosedLoopResult, i: int, control: Any) -> list[dict[str, Any]]:
    """``closed_loop.requirements``: {loop, quantity, required, actual, passed} per requirement
    (loop null for the whole closed loop's; actual null where it is unbounded, passed true,
    or undefined, passed false: docs/json.md)."""
    from vehstab.stability.closed_loop.layer import TABLE
    from vehstab.stability.closed_loop.requirements import result_checks
    from vehstab.stability.verdicts import Verdict

    checks = result_checks(layer, control, TABLE.code(Verdict.ASYMPTOTICALLY_STABLE))
    return [{"loop": c.loop, "quantity": c.quantity, "required": c.required, "actual": float(c.actual[i]),
             "passed": bool(c.passed[i])} for c in checks]


def torque_law(batch: BatchAnalysis, layer: ClosedLoopResult, i: int, control: Any) -> dict[str, Any] | None:
    """The shaping torque's gain matrix dT/d(nu, Gamma) at the motion, N m per (m/s, rad/s,
    1): rows K, M, N; columns u v w p q r and Gamma1..3 (Gamma only in 9-D); and the largest
    torque it asks for at a perturbation of TORQUE_PERTURBATION in scaled coordinates."""
    if control is None or control.shaping is None:
        return None
    points = batch.points
    n = int(layer.model_dim[i])
    mp = points.mp.take(np.array([i]))
    mu = points.state[i:i + 1, :n].copy()
    if n == 9 and not np.all(np.isfinite(mu[:, 6:9])):
        mu[:, 6:9] = [0.0, 0.0, 1.0]
    jac = shaping_torque_jacobian(take_control(control, np.array([i])).shaping, mu)[0]      # (3, n) in mu
    # d(Pi, P)/dnu = G with its columns in SNAME order (nu = (v, Omega)).
    inertia = mp.inertia_matrix[0][:, SNAME_TO_BODY]
    per_nu = jac[:, 0:6] @ inertia
    columns = list(VELOCITY_NAMES) + (["Gamma1", "Gamma2", "Gamma3"] if n == 9 else [])
    matrix = np.concatenate([per_nu, jac[:, 6:9]], axis=-1) if n == 9 else per_nu
    d, _ = state_scales(mp, n)
    reference = max(1.0, float(np.linalg.norm(mu[0] / d[0])))
    peak = float(np.linalg.norm(jac * d[0][None, :], 2)) * TORQUE_PERTURBATION * reference
    return {"columns": columns, "rows": ["K", "M", "N"], "gains": matrix.tolist(),
            "torque_at_default_perturbation": peak}


def shaped_modes(batch: BatchAnalysis, layer: ClosedLoopResult, i: int, control: Any) -> list[dict[str, Any]] | None:
    """The modes of a conservative (shaped Lie-Poisson) closed loop with their body-frame
    energy signs (Krein signatures of H_c), as ``results[].modes`` lists the ideal fluid's;
    None for a forced loop."""
    if not bool(layer.conservative[i]) or layer.verdict_at(i) is None or layer.certificate is None:
        return None
    from vehstab.stability.modes.modes import find_modes, group_from_names, mode_dict, point_problem

    n = int(layer.model_dim[i])
    mu = batch.points.state[i, :n].copy()
    if n == 9 and not np.all(np.isfinite(mu[6:9])):
        mu[6:9] = [0.0, 0.0, 1.0]
    tol = layer.tolerances.conservative
    problem = point_problem(batch.points.mp.take(np.array([i])), mu,
                            group_from_names(layer.certificate.conserved(i), n), tol.rank_tol, tol.span_rtol,
                            take_control(control, np.array([i])).shaping)
    modes, _ = find_modes(problem, float(layer.growth_tol[i]))
    return [{key: value for key, value in mode_dict(problem, m).items() if key != "shape"} for m in modes]


CLOSED_LOOP_FAILURE = ("computation failed: the closed loop's linear model, its spectrum or its margins could not be "
                       "computed at this point (e.g. gains or shaping too large for floating-point arithmetic at this "
                       "motion); the ideal-fluid layer did not fail")


def closed_loop_dict(batch: BatchAnalysis, i: int, control: Any) -> dict[str, Any] | None:
    """The ``closed_loop`` block of point ``i``, or None for a vehicle without control."""
    layer = batch.layers.get("closed_loop")
    if layer is None:
        return None
    verdict = layer.verdict_at(i)
    cert = layer.certificate
    certificate = None
    if cert is not None:
        margin = float(cert.margin[i])
        certificate = {"certified": cert.certified(i, layer.tolerances.conservative.margin_tol), "margin": margin,
                       "conserved": list(cert.conserved(i)),
                       "multipliers": [float(x) for x in cert.multipliers[i, :len(cert.conserved(i))]]}
    closed = None
    form = layer.closed_form.form(i) if layer.closed_form is not None else None
    if form is not None:
        cf = layer.closed_form
        closed = {"id": form.id, "verdict": layer.table.verdict(cf.verdict[i]).value,
                  "conditions": [{"id": c.id, "expr": c.expr, "lhs": float(cf.lhs[i, k]), "rhs": float(cf.rhs[i, k]),
                                  "holds": bool(cf.holds[i, k])} for k, c in enumerate(form.conditions)]}
    rate = float(layer.dissipation_rate[i])
    out = {"verdict": None if verdict is None else verdict.value,
           "growth_rate": math.nan if verdict is None else float(layer.growth_rate[i]),
           "growth_tol": float(layer.growth_tol[i]),
           "margin": None if certificate is None else certificate["margin"],
           "eigenvalues": [[z.real, z.imag] for z in layer.spectrum.at(i)],
           "model": "leonard-9" if int(layer.model_dim[i]) == 9 else "kirchhoff-6",
           "extra_states": list(nonzero_gains(control).extra_states),
           "certificate": certificate, "closed_form": closed,
           "torque_law": torque_law(batch, layer, i, control),
           "thrust": layer.thrust[i, 0:3].tolist(), "torque": layer.thrust[i, 3:6].tolist(),
           "margins": _margins(layer, i),
           "dissipation": None if math.isnan(rate) else {"rate": rate, "decreases_energy": rate <= 0.0},
           "mode": layer.mode[i], "modes": shaped_modes(batch, layer, i, control)}
    if not bool(layer.conservative[i]):         # the forced loop's named modes (additive keys)
        out["modes"] = named_modes(layer, i)
        out["mode_loop"] = None if layer.mode_loop is None else layer.mode_loop[i]
    if control is not None and control.requirements:      # only where the config states requirements
        out["requirements"] = requirement_rows(layer, i, control)
    conditioning = conditioning_dict(layer, i)
    if conditioning is not None:                  # only where ill-conditioning made it inconclusive
        out["conditioning"] = conditioning
    if layer.kinked[i]:                           # only where the forces are not differentiable
        out["nondifferentiable"] = True
    h = float(layer.gimbal_distance[i])
    if h < GIMBAL_MARGIN:                         # only where the law's Euler angles are ill-conditioned
        out["near_gimbal_lock"] = {"distance": h, "margin": GIMBAL_MARGIN}
    delayed = delay_dict(layer, i, control)
    if delayed is not None:                       # only where a command is delayed
        out["delay"] = delayed
    out["notes"] = closed_loop_notes(out, layer, i, ideal_failed=not bool(batch.points.ok[i]))
    return finite_or_none(out)


def delay_dict(layer: ClosedLoopResult, i: int, control: Any) -> dict[str, Any] | None:
    """The ``delay`` block: each delayed actuator's delay (s) and how the delay equation was
    decided (``stability.closed_loop.delayed_loop``); None where no command is delayed."""
    decision = None if layer.delay_decision is None else layer.delay_decision[i]
    if decision is None:
        return None
    delays = {}
    for a in control.actuators:
        d = np.asarray(a.delay, float)
        value = float(d.reshape(-1)[i]) if d.size > 1 else float(d)
        if value > 0:
            delays[a.name] = value
    converged = not decision.startswith("inconclusive")
    return {"delays": delays, "decided_by": "delay_equation_roots", "converged": converged, "method": decision}


def closed_loop_notes(block: dict[str, Any], layer: ClosedLoopResult, i: int, ideal_failed: bool = True) -> list[str]:
    """Why the closed-loop verdict is what it is (``ideal_failed``: the point itself failed,
    so no layer has a verdict there)."""
    verdict, growth, mode = block["verdict"], block["growth_rate"], block["mode"]
    notes: list[str] = []
    if verdict is None and ideal_failed:
        return ["computation failed: the ideal-fluid layer failed at this point"]
    if verdict is None:
        return [CLOSED_LOOP_FAILURE]
    certificate = block["certificate"]
    conservative = bool(layer.conservative[i])
    if verdict == Verdict.LYAPUNOV_STABLE.value:
        notes.append("certified: the shaped Hamiltonian H_c = H + V + W minus the Casimirs is definite on their "
                     f"level set (margin {certificate['margin']:.3g}); the closed loop is Lie-Poisson, so this is "
                     "nonlinear (Lyapunov) stability of the vehicle with its controller")
    elif verdict == Verdict.SPECTRALLY_STABLE.value:
        notes.append("every eigenvalue of the shaped closed loop is on the imaginary axis, but H_c has no "
                     "certificate: linear stability only")
    elif block.get("near_gimbal_lock") and verdict == Verdict.INCONCLUSIVE.value:
        h = block["near_gimbal_lock"]["distance"]
        notes.append(f"inconclusive: b1 is {math.degrees(math.asin(min(h, 1.0))):.3g} deg from the vertical (h = "
                     f"sqrt(Gamma2^2 + Gamma3^2) = {h:.3g}), next to the gimbal lock of the law's Euler angles: "
                     "they and the heading rate are ill-conditioned there (d(phi, theta)/dGamma ~ 1/h), so the "
                     f"linearisation holds only for attitude deviations well below {h:.2g} rad; its spectrum "
                     f"(largest Re lambda = {growth:.3g} 1/s) decides nothing below h = {GIMBAL_MARGIN:g}; feed "
                     "back the body rates p, q, r instead")
    elif block.get("delay") and not block["delay"]["converged"]:
        notes.append(block["delay"]["method"] + "; the delayed closed loop's verdict is inconclusive")
    elif block.get("nondifferentiable"):
        notes.append("inconclusive: the forces are not differentiable at this motion (a fin at u = 0 with "
                     "cross-flow; the dissipative block names the terms), so the closed loop has no linearisation")
    elif block.get("conditioning"):
        notes.append("inconclusive: " + ill_conditioned_note(block["conditioning"], growth, block["growth_tol"],
                                                             block["eigenvalues"], "the closed-loop spectrum", "gains"))
    elif verdict == Verdict.ASYMPTOTICALLY_STABLE.value:
        lead = (block.get("modes") or [None])[0]
        slowest = f"; the slowest is {mode_phrase(lead)}" if lead else f", the slowest at {rate_text(growth)}"
        notes.append(f"asymptotically stable with its controller: every mode decays{slowest}")
    elif verdict == Verdict.UNSTABLE.value:
        where = f" ({mode})" if mode else ""
        lead = (block.get("modes") or [None])[0]
        where = f" ({mode}{', ' + block['mode_loop'] + ' loop' if block.get('mode_loop') else ''})" if mode else ""
        notes.append(f"unstable with its controller: a mode{where} grows at {rate_text(growth)}")
    else:
        lead = max((complex(*z) for z in block["eigenvalues"]), key=lambda z: z.real, default=0j)
        if abs(lead.imag) > block["growth_tol"]:
            # A pair on the axis, not a zero: an oscillation neither damped nor growing (as at
            # the gain where the loop changes stability, a Hopf crossing), not a continuum.
            what = (f"an oscillation at {abs(lead.imag):.4g} rad/s is on the imaginary axis to within the tolerance, "
                    "as where a gain or parameter takes the loop through a Hopf crossing")
        else:
            what = {"heading": "the heading is not regulated (no gain on psi makes it return)",
                    "depth": "the depth is not regulated: a continuum of equilibria in z"}.get(mode)
            if what is None and mode and mode.startswith("int_"):
                what = f"the {mode} has no restoring term: the closed loop keeps a continuum of equilibria"
        notes.append(f"inconclusive: nothing damps the {mode or 'slowest'} mode (largest Re lambda = {growth:.3g} "
                     f"1/s, within {block['growth_tol']:.3g} 1/s of zero)" + (f"; {what}" if what else ""))
    if block.get("delay") and block["delay"]["converged"]:
        which = ", ".join(f"{name} {t:.4g} s" for name, t in block["delay"]["delays"].items())
        margins = ("; the margins come from L(jw) e^(-jwT) on a refined frequency grid, each loop broken at its "
                   "command before its delay" if verdict == Verdict.ASYMPTOTICALLY_STABLE.value else "")
        notes.append(f"delayed commands ({which}): decided by the {block['delay']['method']}; the eigenvalues listed "
                     f"are those roots{margins}")
    if certificate is not None and not conservative:
        word = "certifies" if certificate["certified"] else "does not certify"
        notes.append(f"the conservative part (the shaped ideal fluid) {word} the motion: energy-Casimir margin "
                     f"{certificate['margin']:.3g} of H_c (evidence; the forced spectrum decides)")
    dissipation = block["dissipation"]
    if dissipation is not None:
        if dissipation["decreases_energy"]:
            notes.append("the damping present decreases the shaped loop's certificate to first order (rate "
                         f"{dissipation['rate']:.3g} 1/s)")
        else:
            notes.append("the damping present does not decrease H_c to first order: it feeds the certificate's "
                         f"energy at up to {dissipation['rate']:.3g} 1/s (physical damping dissipates H, not H_c), so "
                         "the certificate of the shaped ideal fluid does not carry over")
            if verdict == Verdict.UNSTABLE.value and certificate is not None and certificate["certified"]:
                notes.append("the damping destabilises a closed loop that the shaped ideal fluid certifies")
    cf = block["closed_form"]
    if cf is not None and cf["verdict"] != verdict:
        notes.append(f"the closed form {cf['id']} says {cf['verdict']}, the numerics {verdict}: expected only "
                     "within tolerance of a boundary")
    for m in block["margins"]:
        if m["phase_margin"] is None and verdict == Verdict.ASYMPTOTICALLY_STABLE.value and m["gain_margin"]["lower"] \
                is None and m["gain_margin"]["upper"] is None:
            continue
        if len(m["crossover_frequencies"]) > 1:
            freqs = ", ".join(f"{w:.4g}" for w in m["crossover_frequencies"])
            notes.append(f"the {m['actuator']} loop crosses |L| = 1 at {len(m['crossover_frequencies'])} frequencies "
                         f"({freqs} rad/s); its phase margin is the smallest there, {m['phase_margin']:.4g}°")
    return notes
