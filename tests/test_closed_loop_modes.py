"""Named closed-loop modes (``stability.closed_loop.modes``, ``closed_loop.modes`` in JSON)
against a closed loop built by hand in the test.

The independent model: the nonlinear closed loop (``feedback.closed_loop_rates``: the vehicle
with its fins, drag and holding thrust, the actuators driven by the law, heading, depth and
the integrators) differentiated by central differences, in the physical coordinates
xi = (u, v, w, p, q, r, phi, theta, psi, z, int_psi, int_z), reached from (Pi, P, Gamma) by
solving the generalized inertia and by phi = atan2(Gamma2, Gamma3), theta = -asin Gamma1.
Participation is checked as what it is, d lambda / d A_kk of that matrix (finite differences
of its eigenvalues), and a loop's sensitivity as d lambda / d kappa with every gain of the
loop scaled by kappa (finite differences of the nonlinear loop with scaled gains).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from vehstab.config import load_config
from vehstab.physics.equilibria import AxialMotion, axial_state
from vehstab.physics.forces import SNAME_TO_BODY
from vehstab.physics.mass_properties import mass_properties
from vehstab.pipeline.analysis import analyze
from vehstab.stability.closed_loop.model import linear_model
from vehstab.stability.closed_loop.modes import closed_loop_modes, mode_names
from tests.test_closed_loop import central_jacobian, nonlinear_closed_loop

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "configs" / "remus100_autopilot.yaml"
VEHICLE = load_config(CONFIG).vehicle
CONTROL = VEHICLE.control


def scaled(control, actuator: int, factor: float):
    gains = tuple(dataclasses.replace(g, value=g.value * factor) if g.actuator == actuator else g
                  for g in control.gains)
    return dataclasses.replace(control, gains=gains)


def hand_built(speed: float, control=CONTROL) -> tuple[np.ndarray, object, np.ndarray]:
    """A_xi (12, 12) of the nonlinear closed loop at the cruise, by central differences."""
    field, x0, mp, mu = nonlinear_closed_loop(VEHICLE, control, speed)
    inertia = mp.inertia_matrix[0][:, SNAME_TO_BODY]            # (Pi, P) = G nu, nu in SNAME order

    def x_of(xi: np.ndarray) -> np.ndarray:
        phi, theta = xi[6], xi[7]
        gamma = [-np.sin(theta), np.cos(theta) * np.sin(phi), np.cos(theta) * np.cos(phi)]
        return np.concatenate([inertia @ xi[0:6], gamma, xi[8:]])

    def xi_of(x: np.ndarray) -> np.ndarray:
        g = x[6:9] / np.linalg.norm(x[6:9])
        return np.concatenate([np.linalg.solve(inertia, x[0:6]), [np.arctan2(g[1], g[2]), -np.arcsin(g[0])], x[9:]])

    # f(x0) = 0, so d/dxi [dxi/dx(x) f(x(xi))] = dxi/dx . df/dx . dx/dxi at the motion.
    a_xi = central_jacobian(xi_of, x0) @ central_jacobian(field, x0) @ central_jacobian(x_of, xi_of(x0))
    return a_xi, mp, mu


def nearest(values: np.ndarray, target: complex) -> complex:
    return complex(values[np.argmin(np.abs(values - target))])


def layer_modes(speed: float, control=CONTROL):
    mp = mass_properties(dataclasses.replace(VEHICLE, cg_offset=np.array([VEHICLE.cg_offset])))
    mu = axial_state(mp, AxialMotion("c", 0, speed))
    model = linear_model(mp, mu, control, VEHICLE.hydrodynamics, np.array([VEHICLE.fluid_density]))
    restricted = model.restricted(model.a_closed)
    names = tuple(a.name for a in control.actuators)
    return closed_loop_modes(mp, model, restricted, tuple(control.controlled), names), model, restricted, mp


@pytest.mark.parametrize("speed", [0.5, 1.5])
def test_frequencies_damping_and_time_constants_are_those_of_the_hand_built_loop(speed: float) -> None:
    """Every listed mode is an eigenvalue of the hand-built A_xi (a pair once), and the JSON's
    omega_n, zeta, time constant and period are |lambda|, -Re/|lambda|, 1/|Re|, 2 pi/Im of it."""
    a_xi, _, _ = hand_built(speed)
    reference = np.linalg.eigvals(a_xi)
    (result,) = analyze(VEHICLE, [AxialMotion("c", 0, speed)])
    block = result.to_dict()["closed_loop"]
    modes = block["modes"]
    assert sum(2 if m["kind"] == "pair" else 1 for m in modes) == len(reference) == 12
    for m in modes:
        lam = complex(*m["eigenvalue"])
        ref = nearest(reference, lam)
        assert abs(ref - lam) <= 1e-6 * max(abs(ref), 1e-3), (lam, ref)
        assert m["natural_frequency"] == pytest.approx(abs(ref), rel=1e-5)
        assert m["damping_ratio"] == pytest.approx(-ref.real / abs(ref), rel=1e-5, abs=1e-9)
        assert m["time_constant"] == pytest.approx(1.0 / abs(ref.real), rel=1e-5)
        if m["kind"] == "pair":
            assert m["period"] == pytest.approx(2 * np.pi / abs(ref.imag), rel=1e-5)
        else:
            assert m["period"] is None and abs(ref.imag) <= 1e-6 * abs(ref)
    # Slowest first: the first mode sets the growth rate.
    assert modes[0]["eigenvalue"][0] == pytest.approx(max(reference.real), rel=1e-5)
    assert block["mode"] == modes[0]["name"] and block["mode_loop"] == modes[0]["loop"]


@pytest.mark.parametrize("speed", [0.5, 1.0])
def test_participation_is_the_eigenvalue_sensitivity_to_each_diagonal_entry(speed: float) -> None:
    """share_k = |d lambda/d A_kk| / sum_j |d lambda/d A_jj| of the hand-built A_xi (central
    differences of its eigenvalues), for every mode; and each mode's shares sum to 1."""
    a_xi, _, _ = hand_built(speed)
    modes, model, _, _ = layer_modes(speed)
    assert modes.states == ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "z", "int_psi", "int_z")
    for i in range(int(modes.count[0])):
        lam = complex(modes.eigenvalues[0, i])
        eps = 1e-6 * max(abs(lam), 1e-2)
        sens = np.array([(nearest(np.linalg.eigvals(a_xi + eps * np.diag(e)), lam)
                          - nearest(np.linalg.eigvals(a_xi - eps * np.diag(e)), lam)) / (2 * eps)
                         for e in np.eye(12)])
        np.testing.assert_allclose(np.sum(sens), 1.0, atol=1e-4)               # the identity sum_k p_k = 1
        np.testing.assert_allclose(modes.participation[0, i], np.abs(sens) / np.abs(sens).sum(), atol=2e-4)
        assert modes.participation[0, i].sum() == pytest.approx(1.0, abs=1e-12)
        assert modes.group_shares[0, i].sum() == pytest.approx(1.0, abs=1e-12)


def test_loop_sensitivity_is_the_eigenvalue_shift_under_a_scaled_loop_gain() -> None:
    """d lambda/d kappa of each loop (every gain of the actuator times kappa) against central
    differences of the hand-built loop with the gains scaled, at 1 m/s."""
    modes, _, _, _ = layer_modes(1.0)
    eps = 1e-4
    shifted = {j: [np.linalg.eigvals(hand_built(1.0, scaled(CONTROL, j, 1 + s * eps))[0]) for s in (1, -1)]
               for j in CONTROL.controlled}
    for i in range(int(modes.count[0])):
        lam = complex(modes.eigenvalues[0, i])
        for col, j in enumerate(CONTROL.controlled):
            fd = (nearest(shifted[j][0], lam) - nearest(shifted[j][1], lam)) / (2 * eps)
            got = complex(modes.loop_sensitivity[0, i, col])
            assert abs(got - fd) <= 1e-4 * max(abs(fd), 1e-2) + 1e-6, (i, j, got, fd)


def test_participation_does_not_depend_on_units_order_or_eigenvector_scale(monkeypatch) -> None:
    """Other balanced scales (a diagonal change of units), and eig returning its eigenvectors
    permuted and multiplied by arbitrary complex factors, give the same modes."""
    modes, model, restricted, mp = layer_modes(0.5)
    rng = np.random.default_rng(7)
    units = dataclasses.replace(model, scales=model.scales * rng.uniform(0.1, 10.0, model.scales.shape))
    names = tuple(a.name for a in CONTROL.actuators)
    again = closed_loop_modes(mp, units, units.restricted(units.a_closed), tuple(CONTROL.controlled), names)
    real_eig = np.linalg.eig

    def scrambled(matrix):
        w, v = real_eig(matrix)
        perm = rng.permutation(w.shape[-1])
        factor = rng.uniform(0.2, 5.0, w.shape[-1]) * np.exp(1j * rng.uniform(0, 2 * np.pi, w.shape[-1]))
        return w[..., perm], v[..., perm] * factor

    monkeypatch.setattr(np.linalg, "eig", scrambled)
    third = closed_loop_modes(mp, model, restricted, tuple(CONTROL.controlled), names)
    for other in (again, third):
        np.testing.assert_allclose(other.eigenvalues, modes.eigenvalues, rtol=1e-9)
        np.testing.assert_allclose(other.participation, modes.participation, atol=1e-9)
        np.testing.assert_allclose(other.loop_sensitivity, modes.loop_sensitivity, atol=1e-9 * np.abs(
            modes.loop_sensitivity).max())
        assert other.names.tolist() == modes.names.tolist() and other.loop.tolist() == modes.loop.tolist()


def test_the_slowest_mode_at_half_a_metre_per_second_is_the_depth_integrator() -> None:
    """Issue 24: at 0.5 m/s the slowest closed-loop mode is the lightly damped pair
    -0.0024 +- 0.0063i 1/s (period ~1000 s) that lives in the depth and its integrator
    (their shares, from the hand-built loop's eigenvalue sensitivities, hold over 90 %), moved
    by the stern loop alone; int_z holds the largest share, so it names the mode."""
    a_xi, _, _ = hand_built(0.5)
    reference = np.linalg.eigvals(a_xi)
    slow = reference[np.argmax(reference.real + 1e-12 * reference.imag)]
    eps = 1e-8
    sens = np.array([(nearest(np.linalg.eigvals(a_xi + eps * np.diag(e)), slow)
                      - nearest(np.linalg.eigvals(a_xi - eps * np.diag(e)), slow)) / (2 * eps) for e in np.eye(12)])
    share = np.abs(sens) / np.abs(sens).sum()
    assert share[9] + share[11] > 0.9 and np.argmax(share) == 11                 # z, int_z
    assert 900 < 2 * np.pi / abs(slow.imag) < 1100
    results = analyze(VEHICLE, [AxialMotion("c", 0, np.array([0.5, 1.0, 1.5]))])
    blocks = [r.to_dict()["closed_loop"] for r in results]
    assert [b["mode"] for b in blocks] == ["int_z"] * 3
    assert [b["mode_loop"] for b in blocks] == ["stern"] * 3
    lead = blocks[0]["modes"][0]
    assert lead["kind"] == "pair" and lead["eigenvalue"][1] == pytest.approx(abs(slow.imag), rel=1e-6)
    assert lead["loops"]["stern"]["share"] == pytest.approx(1.0, abs=1e-12)
    assert "the slowest is the int_z pair" in blocks[0]["notes"][0]


def test_the_name_rule() -> None:
    """The largest group names the mode when it is an extra state; body groups of at least
    25 % join in SNAME order; a tie goes to the first group in canonical order."""
    groups = ("surge", "sway", "heave", "roll", "pitch", "yaw", "heading", "int_psi", "servo rudder")
    cases = {(0, 0.4, 0, 0, 0, 0.35, 0.25, 0, 0): "sway-yaw",
             (0, 0.3, 0, 0, 0, 0, 0.4, 0.3, 0): "heading",
             (0, 0, 0, 0, 0, 0, 0.2, 0.4, 0.4): "int_psi",
             (0, 0, 0, 0, 0, 0, 0, 0.3, 0.7): "servo rudder",
             (0.2, 0.2, 0.2, 0.2, 0.2, 0, 0, 0, 0): "surge",
             (0, 0, 0.5, 0, 0.5, 0, 0, 0, 0): "heave-pitch"}
    shares = np.array(list(cases), float)
    assert mode_names(shares, groups).tolist() == list(cases.values())


def test_the_name_rule_per_mode_and_batched_agree() -> None:
    """mode_names names each distinct choice of groups once; every mode of a random batch
    (with ties: all shares equal) gets the name the rule gives it alone."""
    from vehstab.stability.modes.modes import DOF_NAMES, LABEL_SHARE, LEAD_RTOL

    groups = ("surge", "sway", "heave", "roll", "pitch", "yaw", "heading", "int_psi", "servo rudder")
    body = [g in DOF_NAMES for g in groups]

    def one(shares: np.ndarray) -> str:
        top = max(shares)
        lead = next(j for j, x in enumerate(shares) if x >= (1 - LEAD_RTOL) * top)
        if not body[lead]:
            return groups[lead]
        chosen = [j for j, x in enumerate(shares) if body[j] and x >= LABEL_SHARE] or [lead]
        return "-".join(groups[j] for j in chosen)

    rng = np.random.default_rng(4)
    shares = rng.dirichlet(np.full(len(groups), 0.5), size=(60, 5))
    shares[rng.random((60, 5)) < 0.2] = 1 / len(groups)
    names = mode_names(shares, groups)
    assert names.shape == (60, 5)
    assert all(names[i, j] == one(shares[i, j]) for i in range(60) for j in range(5))


def test_sweep_rows_say_the_depth_loop_sets_the_growth_below_045_m_s() -> None:
    """Issue 23 item 5: over speed x rudder psi gain the closed loop is unstable below
    0.45 m/s whatever the rudder gain, and the rows say why: the growing mode is the depth
    mode of the stern loop.  Checked on the hand-built loop at 0.4 m/s: its growing eigenvalue
    is real, holds its largest participation in z (d lambda/d A_zz), and scaling the rudder's
    gains does not move it (so no rudder gain can help).  Per loop, the delay margin is
    PM / w at the crossover that sets the phase margin where the loop crosses once."""
    import json

    from typer.testing import CliRunner

    from vehstab.cli.app import app

    res = CliRunner().invoke(app, ["sweep", str(CONFIG), "-e", "cruise-0.5", "--grid", "speed=0.4,0.5",
                                   "--grid", "control.gains.rudder.psi=0.2,3", "-f", "jsonl"])
    assert res.exit_code == 0, res.output
    rows = [json.loads(line) for line in res.stdout.splitlines() if line.strip()]
    slow = [r for r in rows if r["speed"] == 0.4]
    assert [r["closed_loop_verdict"] for r in slow] == ["unstable"] * 2
    assert [(r["closed_loop_mode"], r["closed_loop_mode_loop"]) for r in slow] == [("depth", "stern")] * 2
    assert slow[0]["closed_loop_growth_rate"] == pytest.approx(slow[1]["closed_loop_growth_rate"], rel=1e-9)
    a_xi, _, _ = hand_built(0.4)
    reference = np.linalg.eigvals(a_xi)
    grow = complex(reference[np.argmax(reference.real)])
    assert grow.real == pytest.approx(slow[0]["closed_loop_growth_rate"], rel=1e-5) and abs(grow.imag) < 1e-9
    eps = 1e-7
    sens = [abs(nearest(np.linalg.eigvals(a_xi + eps * np.diag(e)), grow) - grow) for e in np.eye(12)]
    assert int(np.argmax(sens)) == 9                                             # z
    rudder = nearest(np.linalg.eigvals(hand_built(0.4, scaled(CONTROL, 0, 1.5))[0]), grow)
    assert abs(rudder - grow) < 1e-9
    for r in (x for x in rows if x["speed"] == 0.5):
        assert r["closed_loop_mode"] == "int_z"
        for loop in ("rudder", "stern"):
            pm = np.radians(r[f"{loop}_phase_margin"])
            assert r[f"{loop}_delay_margin"] == pytest.approx(pm / r[f"{loop}_phase_margin_frequency"], rel=1e-9)
            assert 0 < r[f"{loop}_disk_margin"] < 2


def test_at_rest_the_repeated_zero_modes_are_left_unnamed() -> None:
    """At U = 0 the fins give no force: the heading, depth, integrators, surge and sway have no
    restoring term, and the hand-built loop has a repeated (defective) zero eigenvalue, whose
    eigenvectors are no basis to apportion participation by: those modes get no name and
    no participation; the roll and pitch pendulum pairs are named and are the hand-built
    loop's eigenvalues."""
    a_xi, _, _ = hand_built(0.0)
    reference = np.linalg.eigvals(a_xi)
    assert np.sum(np.abs(reference) < 1e-6) >= 8
    modes, _, _, _ = layer_modes(0.0)
    named = [(modes.names[0, i], complex(modes.eigenvalues[0, i])) for i in range(int(modes.count[0]))]
    assert [n for n, lam in named if abs(lam) > 1e-6] == ["roll", "pitch"]
    assert all(n is None for n, lam in named if abs(lam) <= 1e-6)
    for name, lam in named:
        if name is not None:
            assert abs(nearest(reference, lam) - lam) <= 1e-6 * abs(lam)
    zero = [i for i, (n, lam) in enumerate(named) if n is None]
    assert np.all(np.isnan(modes.participation[0, zero]))


@pytest.mark.parametrize("width", [60, 80, 120])
def test_the_closed_loop_modes_block_fits_the_terminal(width: int) -> None:
    """The analyze table's "Closed-loop modes" block names the slowest mode of each motion
    (int_z at every cruise speed, as the JSON says), within COLUMNS; a table from 80
    columns, one line per mode below."""
    from rich.cells import cell_len
    from typer.testing import CliRunner

    from vehstab.cli.app import app

    res = CliRunner().invoke(app, ["analyze", str(CONFIG)], env={"COLUMNS": str(width)})
    assert res.exit_code == 0, res.output
    text = res.stdout
    assert max(cell_len(line) for line in text.splitlines()) <= width
    block = text[text.index("Closed-loop modes"):text.index("Loop margins")]
    assert block.count("int_z") >= 3 and ("┃ mode" in block) == (width >= 80)
    assert "the slowest is the int_z pair" in " ".join(text.split())
