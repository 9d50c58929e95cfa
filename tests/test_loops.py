"""``vehstab loops``: the frequency responses and their marks, checked against the loop
transfer function built here from ``linearize --open-loop`` (L_j = K_j (jwI - A0_j)^-1 B_j,
A0_j = A_open - sum_{i != j} B_i K_i), and against ``analyze``'s margins."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vehstab.cli.app import app

ROOT = Path(__file__).resolve().parent.parent
AUTOPILOT = str(ROOT / "configs" / "remus100_autopilot.yaml")
runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, list(args))


def _json(*args: str) -> dict:
    res = run(*args)
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def _loop_function(plant: dict, loop: str):
    """L(jw) of actuator ``loop`` with the other loops closed, from the open-loop matrices."""
    a, b, k = np.array(plant["A"]), np.array(plant["B"]), np.array(plant["K"])
    j = plant["inputs"].index(loop)
    others = [i for i in range(b.shape[1]) if i != j]
    a0 = a - b[:, others] @ k[others, :]

    def el(w: float) -> complex:
        return complex(k[j] @ np.linalg.solve(1j * w * np.eye(len(a)) - a0, b[:, j]))
    return el


@pytest.fixture(scope="module", params=["cruise-0.5", "cruise-1.0", "cruise-1.5"])
def documents(request):
    motion = request.param
    return (_json("loops", AUTOPILOT, "-e", motion, "-f", "json"), _json("analyze", AUTOPILOT, "-e", motion, "-f", "json"),
            _json("linearize", AUTOPILOT, "-e", motion, "--open-loop"))


def test_marks_are_analyzes_margins_and_sit_where_L_says(documents) -> None:
    loops, analysis, plant = documents
    assert loops["schema_version"] == 1
    margins = {m["actuator"]: m for m in analysis["results"][0]["closed_loop"]["margins"]}
    assert [x["loop"] for x in loops["loops"]] == list(margins)
    for loop in loops["loops"]:
        m, marks, el = margins[loop["loop"]], loop["marks"], _loop_function(plant, loop["loop"])
        assert [c["frequency"] for c in marks["gain_crossovers"]] == m["crossover_frequencies"]
        assert marks["phase_margin"] == m["phase_margin"]
        assert marks["phase_margin_frequency"] == m["phase_margin_frequency"]
        assert marks["delay_margin"] == m["delay_margin"]
        assert marks["disk_margin"]["alpha"] == m["disk_margin"]["alpha"]
        assert marks["disk_margin"]["gain"] == m["disk_margin"]["gain"]
        sides = {c["side"]: c for c in marks["phase_crossings"]}
        assert {s: sides[s]["gain_factor"] if s in sides else None for s in ("lower", "upper")} == m["gain_margin"]
        for c in marks["gain_crossovers"]:                      # |L| = 1, arg L = PM - 180 there
            value = el(c["frequency"])
            assert abs(abs(value) - 1.0) <= 1e-9
            assert abs((math.degrees(math.atan2(value.imag, value.real)) - c["phase_deg"] + 180) % 360 - 180) <= 1e-7
        for c in marks["phase_crossings"]:                      # arg L = -180, k = -1/L there
            value = el(c["frequency"])
            assert abs(value.imag) <= 1e-9 * abs(value) and value.real < 0
            assert -1.0 / value.real == pytest.approx(c["gain_factor"], rel=1e-9)
            assert c["magnitude_db"] == pytest.approx(20 * math.log10(abs(value)), abs=1e-8)


def test_curves_are_L_S_and_T(documents) -> None:
    loops, _, plant = documents
    for loop in loops["loops"]:
        el = _loop_function(plant, loop["loop"])
        w = np.array(loop["frequency"])
        assert np.all(np.diff(w) > 0)
        got = np.array(loop["L"]["real"]) + 1j * np.array(loop["L"]["imag"])
        for k in range(0, len(w), 37):
            want = el(w[k])
            assert abs(got[k] - want) <= 1e-8 * max(abs(want), 1.0)
            assert loop["L"]["magnitude_db"][k] == pytest.approx(20 * math.log10(abs(want)), abs=1e-7)
            assert loop["S"]["magnitude_db"][k] == pytest.approx(-20 * math.log10(abs(1 + want)), abs=1e-7)
            assert loop["T"]["magnitude_db"][k] == pytest.approx(20 * math.log10(abs(want / (1 + want))), abs=1e-7)
        phase = np.radians(loop["L"]["phase_deg"])
        assert np.allclose(np.exp(1j * phase), got / np.abs(got), atol=1e-9)
        assert np.all(np.abs(np.diff(loop["L"]["phase_deg"])) < 90)          # unwrapped, and dense enough


def test_grid_covers_every_mark_and_mode(documents) -> None:
    loops, analysis, plant = documents
    poles = np.abs([complex(*z) for z in analysis["results"][0]["closed_loop"]["eigenvalues"]])
    poles = poles[poles > 1e-9 * poles.max()]
    for loop in loops["loops"]:
        w = np.array(loop["frequency"])
        assert w[0] <= poles.min() / 10 and w[-1] >= poles.max() * 10
        marks = [c["frequency"] for c in loop["marks"]["gain_crossovers"] + loop["marks"]["phase_crossings"]]
        for f in marks:
            assert f in loop["frequency"]
            near = np.abs(np.log10(w / f)) < 0.05
            assert near.sum() >= 20                              # dense near each mark


def test_L_avoids_the_disk_and_touches_it(documents) -> None:
    """The disk's geometry, checked two ways: on its boundary |S - 1/2| = 1/alpha (S = 1/(1+L)),
    and the curve stays out of it, touching it at the peak of |S - 1/2| (found here on a fine
    grid around the response's own largest value)."""
    loops, _, plant = documents
    for loop in loops["loops"]:
        d = loop["marks"]["disk_margin"]
        alpha = d["alpha"]
        assert d["excluded"] == ("inside" if alpha < 2 else "outside")
        theta = np.linspace(0, 2 * np.pi, 97)
        boundary = d["centre"] + d["radius"] * np.exp(1j * theta)
        assert np.allclose(np.abs(1 / (1 + boundary) - 0.5), 1 / alpha, rtol=1e-12)
        h = alpha / 2
        assert d["diameter"] == pytest.approx([-(1 + h) / (1 - h), -(1 - h) / (1 + h)], rel=1e-12)
        el = _loop_function(plant, loop["loop"])
        got = np.array(loop["L"]["real"]) + 1j * np.array(loop["L"]["imag"])
        distance = np.abs(got - d["centre"])
        assert np.all(distance >= d["radius"] * (1 - 1e-9))
        w = np.array(loop["frequency"])
        k = int(np.argmin(distance))
        fine = np.linspace(w[max(k - 1, 0)], w[min(k + 1, len(w) - 1)], 2001)
        closest = min(abs(el(x) - d["centre"]) for x in fine)
        assert closest == pytest.approx(d["radius"], rel=1e-6)


def test_table_and_loop_selection() -> None:
    res = run("loops", AUTOPILOT, "-e", "cruise-1.0", "--loop", "stern")
    assert res.exit_code == 0, res.output
    assert "stern" in res.stdout and "rudder" not in res.stdout
    assert "77.84°" in res.stdout
    doc = _json("loops", AUTOPILOT, "-e", "cruise-1.0", "--loop", "rudder", "-f", "json")
    assert [x["loop"] for x in doc["loops"]] == ["rudder"]


@pytest.mark.parametrize("args, message", [
    (["--loop", "elevator"], "--loop: no loop named 'elevator'"),
    ([], "has 3 equilibria"),
    (["--plot", "x.gif"], "--plot"),
])
def test_bad_input_exits_2(args, message) -> None:
    extra = [] if args == [] else ["-e", "cruise-1.0"]
    res = run("loops", AUTOPILOT, *extra, *args)
    assert res.exit_code == 2
    assert message in res.stderr


def test_unstable_closed_loop_is_refused(tmp_path: Path) -> None:
    text = Path(AUTOPILOT).read_text().replace("rudder: {psi: 0.8, r: 4, int_psi: 0.04}", "rudder: {psi: 0.001, r: 0.001}")
    config = tmp_path / "weak.yaml"
    config.write_text(text)
    res = run("loops", str(config), "-e", "cruise-1.0")
    assert res.exit_code == 2
    assert "not asymptotically stable" in res.stderr


@pytest.mark.slow
def test_plot_is_written(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "loops.png"
    res = run("loops", AUTOPILOT, "-e", "cruise-1.0", "--plot", str(out))
    assert res.exit_code == 0, res.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("alpha", [0.3, 1.0, 1.83, 2.5, 3.9])
def test_disk_geometry_is_the_level_set_of_S(alpha: float) -> None:
    """The excluded region of ``frequency.disk_exclusion`` is {L : |1/(1+L) - 1/2| >= 1/alpha}
    (the definition the margins kernel uses): its circle is that level set, and a point on
    the excluded side is beyond it (the centre for alpha < 2; for alpha > 2 a far point and
    L = 0, so that a strictly proper loop, L -> 0, always has alpha <= 2), one on the other
    side within it (L = 0 for alpha < 2, the centre for alpha > 2)."""
    from vehstab.stability.closed_loop.frequency import disk_diameter, disk_exclusion

    centre, radius, inside = (float(x) for x in disk_exclusion(np.array(alpha)))
    assert bool(inside) == (alpha < 2)
    circle = centre + radius * np.exp(1j * np.linspace(0, 2 * np.pi, 181))
    assert np.allclose(np.abs(1 / (1 + circle) - 0.5), 1 / alpha, rtol=1e-12)
    left, right = (float(x) for x in disk_diameter(np.array(alpha)))
    assert {round(left, 12), round(right, 12)} == {round(centre - radius, 12), round(centre + radius, 12)}

    def level(el: complex) -> float:
        return abs(1 / (1 + el) - 0.5)
    if alpha < 2:
        assert level(centre) >= 1 / alpha and level(0.0) < 1 / alpha
    else:
        assert level(-1e6) >= 1 / alpha and level(0.0) >= 1 / alpha and level(centre) < 1 / alpha


@pytest.mark.slow
def test_a_delayed_loop_is_L_times_its_delay_and_its_marks_sit_on_it(tmp_path: Path) -> None:
    """Only the rudder delayed (0.05 s): with the stern loop closed without delay the rudder's
    broken loop is exactly e^(-jwT) L(jw) of the delay-free loop (built here from linearize's
    open-loop plant); its crossovers keep |L| = 1 and sit at PM - 180 deg, and the phase
    crossings the delay makes sit at -180 deg with k = -1/L."""
    text = Path(AUTOPILOT).read_text()
    assert text.count("{name: rudder, fin: rudder, limit: 30}") == 1
    cfg = tmp_path / "delayed.yaml"
    cfg.write_text(text.replace("{name: rudder, fin: rudder, limit: 30}", "{name: rudder, fin: rudder, limit: 30, "
                                "delay: 0.05}"))
    doc = _json("loops", str(cfg), "-e", "cruise-1.0", "-f", "json", "--loop", "rudder")
    el = _loop_function(_json("linearize", AUTOPILOT, "-e", "cruise-1.0", "--open-loop"), "rudder")
    (loop,) = doc["loops"]
    w = np.array(loop["frequency"])
    curve = np.array(loop["L"]["real"]) + 1j * np.array(loop["L"]["imag"])
    hand = np.array([el(x) for x in w]) * np.exp(-0.05j * w)
    assert np.max(np.abs(curve - hand) / np.abs(hand)) <= 1e-8
    marks = loop["marks"]
    assert any(c["side"] == "upper" for c in marks["phase_crossings"])       # the delay makes one
    for c in marks["gain_crossovers"]:
        value = el(c["frequency"]) * np.exp(-0.05j * c["frequency"])
        assert abs(abs(value) - 1.0) <= 1e-9
        assert abs((math.degrees(math.atan2(value.imag, value.real)) - c["phase_deg"] + 180) % 360 - 180) <= 1e-7
    for c in marks["phase_crossings"]:
        value = el(c["frequency"]) * np.exp(-0.05j * c["frequency"])
        assert abs(value.imag) <= 1e-7 * abs(value) and value.real < 0
        assert -1.0 / value.real == pytest.approx(c["gain_factor"], rel=1e-7)
