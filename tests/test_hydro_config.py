"""The optional ``hydrodynamics`` key: what it builds, and every refusal through the CLI.

Refusals follow the contract of test_reliability.py (exit 2, one positioned stderr line
``FILE:LINE:COL: key.path: what (got X); expected Y``, no traceback, nothing on stdout,
no output file), through ``analyze``, ``validate`` and ``sweep --output``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.test_reliability import assert_refused, invoke
from vehstab.config import load_config, parse_config
from vehstab.config.hydro import suggest_term
from vehstab.physics.forces import hydro_force, parse_term

ROOT = Path(__file__).resolve().parent.parent
FINNED = ROOT / "configs" / "remus100_finned.yaml"
H = "semiaxes: [0.8, 0.1, 0.1]\nhydrodynamics:\n"           # hydrodynamics' entries start at line 3
FIN = "  fins:\n    - name: rudder\n      plane: vertical\n"    # fin fields start at line 6

HYDRO_CASES = [
    # id, content, FILE:LINE:COL ("{f}" is the path), key path, what the message says
    ("not-a-mapping", H + "  7\n", "{f}:3:3", "hydrodynamics", ("must be a mapping", "(got 7)")),
    ("misspelled-key", H + "  derivativs:\n    Y_v: -1\n", "{f}:3:3", "hydrodynamics.derivativs",
     ("unknown key", "did you mean 'derivatives'?")),
    ("derivatives-list", H + "  derivatives: [Y_v]\n", "{f}:3:16", "hydrodynamics.derivatives",
     ("mapping of SNAME names", "(got a list of 1 item)")),
    ("force-letter", H + "  derivatives:\n    Q_v: -1\n", "{f}:4:5", "hydrodynamics.derivatives.Q_v",
     ("unknown force letter 'Q'", "(got 'Q_v')", "X, Y, Z, K, M or N")),
    ("velocity-symbol", H + "  derivatives:\n    Y_vx: -1\n", "{f}:4:5", "hydrodynamics.derivatives.Y_vx",
     ("unknown velocity symbol 'x'", "(got 'Y_vx')", "u, v, w, p, q, r")),
    ("no-underscore", H + "  derivatives:\n    Yv: -1\n", "{f}:4:5", "hydrodynamics.derivatives.Yv",
     ("not a derivative name", "did you mean 'Y_v'?")),
    ("lower-case", H + "  derivatives:\n    n_r: -1\n", "{f}:4:5", "hydrodynamics.derivatives.n_r",
     ("unknown force letter 'n'", "did you mean 'N_r'?")),
    ("unclosed-bars", H + "  derivatives:\n    X_u|u: -1\n", "{f}:4:5", "hydrodynamics.derivatives.X_u|u",
     ("unclosed |..|", "(got 'X_u|u')")),
    ("no-velocity", H + "  derivatives:\n    Y_: -1\n", "{f}:4:5", "hydrodynamics.derivatives.Y_",
     ("no velocity symbol", "(got 'Y_')")),
    ("added-mass", H + "  derivatives:\n    Y_vdot: -1\n", "{f}:4:5", "hydrodynamics.derivatives.Y_vdot",
     ("added mass", "(got 'Y_vdot')", "Y_v, N_r or X_u|u|")),
    ("value-text", H + "  derivatives:\n    Y_v: big\n", "{f}:4:10", "hydrodynamics.derivatives.Y_v",
     ("must be a number", "(got 'big')", "kg/s")),
    ("value-nan", H + "  derivatives:\n    N_r: .nan\n", "{f}:4:10", "hydrodynamics.derivatives.N_r",
     ("must be finite", "kg m^2/s")),
    ("value-bool", H + "  derivatives:\n    Y_v: yes\n", "{f}:4:10", "hydrodynamics.derivatives.Y_v",
     ("not a boolean",)),
    ("value-missing", H + "  derivatives:\n    Y_v:\n", "{f}:4:9", "hydrodynamics.derivatives.Y_v",
     ("missing value",)),
    ("fins-text", H + "  fins: rudder\n", "{f}:3:9", "hydrodynamics.fins", ("must be a list", "(got 'rudder')")),
    ("fin-text", H + "  fins:\n    - rudder\n", "{f}:4:7", "hydrodynamics.fins[0]",
     ("a fin must be a mapping", "(got 'rudder')")),
    ("fin-area-negative", H + FIN + "      area: -0.01\n      x: -0.6\n      lift_slope: 3\n", "{f}:6:13",
     "hydrodynamics.fins[0].area", ("must be >= 0", "(got -0.01)", "m^2")),
    ("fin-plane", H + "  fins:\n    - {plane: verticle, area: 0.1, x: -0.6, lift_slope: 3}\n", "{f}:4:15",
     "hydrodynamics.fins[0].plane", ("unknown value", "(got 'verticle')", "did you mean 'vertical'?",
                                     "vertical, horizontal")),
    ("fin-missing-area", H + FIN + "      x: -0.6\n      lift_slope: 3\n", "{f}:4:7", "hydrodynamics.fins[0].area",
     ("required key 'area' is missing",)),
    ("fin-missing-plane", H + "  fins:\n    - {area: 0.1, x: -0.6, lift_slope: 3}\n", "{f}:4:7",
     "hydrodynamics.fins[0].plane", ("required key 'plane' is missing", "vertical or horizontal")),
    ("fin-misspelled-field", H + FIN + "      area: 0.1\n      x: -0.6\n      lift_slop: 3\n", "{f}:8:7",
     "hydrodynamics.fins[0].lift_slop", ("unknown key", "did you mean 'lift_slope'?")),
    ("fin-slope-negative", H + FIN + "      area: 0.1\n      x: -0.6\n      lift_slope: -3\n", "{f}:8:19",
     "hydrodynamics.fins[0].lift_slope", ("must be >= 0", "(got -3)")),
    ("fin-x-text", H + FIN + "      area: 0.1\n      x: aft\n      lift_slope: 3\n", "{f}:7:10",
     "hydrodynamics.fins[0].x", ("must be a number", "(got 'aft')")),
    ("fin-duplicate-name", H + "  fins:\n    - {name: a, plane: vertical, area: 0.1, x: -0.6, lift_slope: 3}\n"
     "    - {name: a, plane: horizontal, area: 0.1, x: -0.6, lift_slope: 3}\n", "{f}:5:14",
     "hydrodynamics.fins[1].name", ("duplicate fin name", "hydrodynamics.fins[0]")),
]


@pytest.mark.parametrize("command", ("analyze", "validate", "sweep"))
@pytest.mark.parametrize("case_id, content, where, key, needles", HYDRO_CASES, ids=[c[0] for c in HYDRO_CASES])
def test_bad_hydrodynamics_is_refused(tmp_path: Path, command: str, case_id: str, content: str, where: str,
                                      key: str, needles: tuple[str, ...]) -> None:
    path = tmp_path / "vehicle.yaml"
    path.write_text(content, encoding="utf-8")
    out = tmp_path / "out.jsonl"
    args = [command, str(path)] + (["--grid", "speed=0:1:3", "-e", "surge", "--output", str(out), "--quiet"]
                                   if command == "sweep" else [])
    assert_refused(invoke(*args), where.format(f=path), key, needles)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["vehicle.yaml"]


def test_parse_message_is_the_physics_parser_s() -> None:
    """The config repeats parse_term's own explanation, so the two can never disagree."""
    with pytest.raises(ValueError) as info:
        parse_term("Q_v")
    expected = str(info.value).partition("; expected ")[2]
    res = invoke("validate", "-", stdin=H + "  derivatives:\n    Q_v: -1\n")
    assert res.stderr.rstrip().endswith("expected " + expected)


@pytest.mark.parametrize("name, close", [("y_v", "Y_v"), ("Yv", "Y_v"), ("N_R", "N_r"), ("x_u|U|", "X_u|u|"),
                                         ("Y_v", None), ("Q_v", None), ("Y_x", None)])
def test_suggestions_are_valid_names(name: str, close: str | None) -> None:
    assert suggest_term(name) == close
    if close is not None:
        parse_term(close)


def test_finned_config_builds_the_published_fins() -> None:
    """Four REMUS tail fins of 0.00665 m^2: 0.0133 m^2 per plane at x = -0.6827 m."""
    cfg = load_config(FINNED)
    hydro = cfg.vehicle.hydrodynamics
    assert [(f.name, f.plane) for f in hydro.fins] == [("rudder", "vertical"), ("elevator", "horizontal")]
    for fin in hydro.fins:
        assert (fin.area, fin.x, fin.lift_slope) == (2 * 0.00665, -0.6827, 3.12)
    assert {d.name: d.value for d in hydro.derivatives}["X_u|u|"] == -1.62


def test_configured_forces_are_the_formula() -> None:
    """The parsed model gives physics.md's fin lift and the SNAME terms, at a sample nu."""
    text = (H + "  derivatives:\n    Y_v: -7\n    X_u|u|: -2\n  fins:\n"
            "    - {plane: vertical, area: 0.02, x: -0.5, lift_slope: 3}\n")
    cfg = parse_config(text)
    rho = cfg.vehicle.fluid_density
    u, v, w, p, q, r = nu = np.array([-1.3, 0.2, 0.1, 0.05, -0.3, 0.4])
    lift = -0.5 * rho * 0.02 * 3 * abs(u) * (v - 0.5 * r)
    expected = [-2 * u * abs(u), -7 * v + lift, 0.0, 0.0, 0.0, -0.5 * lift]
    np.testing.assert_allclose(hydro_force(cfg.vehicle.hydrodynamics, rho, nu), expected, rtol=1e-12, atol=1e-12)


def test_without_the_key_there_is_no_force_model() -> None:
    assert parse_config("semiaxes: [1, 1, 1]\n").vehicle.hydrodynamics is None
    empty = parse_config("semiaxes: [1, 1, 1]\nhydrodynamics: {}\n").vehicle.hydrodynamics
    assert empty.derivatives == () and empty.fins == ()


def test_validate_names_the_hydrodynamics() -> None:
    res = invoke("validate", str(FINNED))
    assert res.exit_code == 0, res.stderr
    first, second = res.stdout.splitlines()
    assert first.startswith(f"{FINNED}: ok: ")
    assert second.startswith(f"{FINNED}: hydrodynamics: 1 derivative: X_u|u| = -1.62 ")
    for needle in ("X_u|u| = -1.62", "rudder (vertical, 0.0133 m^2 at x = -0.6827 m", "elevator (horizontal"):
        assert needle in second, second
    assert len(invoke("validate", str(ROOT / "configs" / "remus100.yaml")).stdout.splitlines()) == 1
