"""Bad input through the command line: every refusal is exit 2 and one positioned line.

The contract (README, "Exit codes"; conventions.md, "Errors"): exit 2, exactly one line on
stderr of the form ``vehstab: error: FILE:LINE:COL: key.path: what is wrong (got X);
expected Y``, no traceback, nothing on stdout, and no output file.  Each config case runs
through ``analyze``, ``validate`` and ``sweep --output`` (the one command with an output
file) in-process with typer's CliRunner; a handful also run as real subprocesses.

The config loader's own unit tests are in test_config.py; this file checks what a user sees.
Bugs found while writing this file were fixed in the core; their tests stay as regressions
(docstrings say what used to happen).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vehstab.cli.app import app

ROOT = Path(__file__).resolve().parent.parent
REMUS = str(ROOT / "configs" / "remus100.yaml")
PREFIX = "vehstab: error: "
runner = CliRunner()


def invoke(*args: str, stdin: str | bytes | None = None):
    return runner.invoke(app, list(args), input=stdin)


def assert_refused(res, where: str | None = None, key: str | None = None, needles: tuple[str, ...] = ()) -> str:
    """Exit 2, one stderr line ``vehstab: error: WHERE: KEY: ...; expected ...``, empty stdout.

    ``where`` is ``FILE:LINE:COL`` (or just ``FILE`` when the case has no position, in
    which case no position may follow it).  Returns the message after the prefix.
    """
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    assert res.exit_code == 2, (res.exit_code, res.stdout, res.stderr)
    assert res.stdout == "", res.stdout
    assert "Traceback" not in res.output
    lines = res.stderr.splitlines()
    assert len(lines) == 1, res.stderr
    line = lines[0]
    assert line.startswith(PREFIX), line
    body = line[len(PREFIX):]
    # "...; expected Y", or "...? expected Y" after a "did you mean 'x'?" hint.
    assert re.search(r"[;?] expected \S", body), body
    if where is not None:
        assert body.startswith(where + ": "), (where, body)
        rest = body[len(where) + 2:]
        if not re.search(r":\d+:\d+$", where):
            assert not re.match(r"\d+[:\s]", rest), body        # no position invented after FILE
        if key is not None:
            assert rest.startswith(key + ": "), (key, body)
    for needle in needles:
        assert needle in body, (needle, body)
    return body


# ----------------------------------------------------------------------------- config cases

E = "semiaxes: [1, 1, 1]\nequilibria:\n  - name: a\n"    # an equilibria prefix, entry at line 3

CONFIG_CASES = [
    # id, file content, position (FILE:LINE:COL, "{f}" is the path), key path, what the message says
    ("not-yaml-flow", "semiaxes: [1, 1\n", "{f}:2:1", None, ("invalid YAML", "expected ',' or ']'")),
    ("not-yaml-indent", "semiaxes: [1, 1, 1]\n name: x\n", "{f}:2:2", None, ("invalid YAML",)),
    ("not-yaml-quote", "name: 'unterminated\n", "{f}:2:1", None, ("invalid YAML",)),
    ("empty-file", "", "{f}", None, ("empty configuration",)),
    ("only-comments", "# nothing here\n\n", "{f}", None, ("empty configuration",)),
    ("top-level-list", "- 1\n- 2\n", "{f}:1:1", None, ("top level must be a mapping", "(got a list of 2 items)")),
    ("top-level-scalar", "42\n", "{f}:1:1", None, ("top level must be a mapping", "(got 42)")),
    ("top-level-text", "hello world\n", "{f}:1:1", None, ("top level must be a mapping", "(got 'hello world')")),
    ("binary-garbage", b"semiaxes: [1, 1, 1]\n\xff\xfe\x00\x89PNG\r\n\x1a\n", "{f}:2:1", None,
     ("not UTF-8", "0xff")),
    ("nul-byte", "semiaxes: [1, 1, 1]\x00\n", "{f}:1:20", None, ("invalid character", "U+0000")),
    ("unknown-key", "semiaxis: [1, 1, 1]\n", "{f}:1:1", "semiaxis", ("unknown key", "did you mean 'semiaxes'?")),
    ("unknown-motion-key", E + "    axis: b1\n    sped: 1\n", "{f}:5:5", "equilibria[0].sped",
     ("unknown key", "did you mean 'speed'?")),
    ("duplicate-key", "semiaxes: [1, 1, 1]\nsemiaxes: [2, 2, 2]\n", "{f}:2:1", "semiaxes",
     ("duplicate key", "first at line 1")),
    ("duplicate-motion-key", E + "    axis: b1\n    axis: b2\n", "{f}:5:5", "equilibria[0].axis", ("duplicate key",)),
    ("missing-semiaxes", "name: x\ncg_offset: 0.01\n", "{f}:1:1", "semiaxes", ("required key 'semiaxes' is missing",)),
    ("semiaxes-two", "semiaxes: [1, 1]\n", "{f}:1:11", "semiaxes", ("exactly 3", "(got a list of 2 items)")),
    ("semiaxes-four", "semiaxes: [1, 1, 1, 1]\n", "{f}:1:11", "semiaxes", ("exactly 3", "(got a list of 4 items)")),
    ("semiaxes-scalar", "semiaxes: 1\n", "{f}:1:11", "semiaxes", ("exactly 3", "(got 1)")),
    ("semiaxes-mapping", "semiaxes: {a: 1}\n", "{f}:1:11", "semiaxes", ("exactly 3", "(got a mapping)")),
    ("semiaxis-zero", "semiaxes: [1, 0, 1]\n", "{f}:1:15", "semiaxes[1]", ("must be > 0", "(got 0)")),
    ("semiaxis-negative", "semiaxes: [1, -0.5, 1]\n", "{f}:1:15", "semiaxes[1]", ("must be > 0", "(got -0.5)")),
    ("semiaxis-nan", "semiaxes: [1, .nan, 1]\n", "{f}:1:15", "semiaxes[1]", ("must be finite", "(got .nan)")),
    ("semiaxis-inf", "semiaxes: [1, .inf, 1]\n", "{f}:1:15", "semiaxes[1]", ("must be finite", "(got .inf)")),
    ("semiaxis-minus-inf", "semiaxes: [1, -.inf, 1]\n", "{f}:1:15", "semiaxes[1]", ("(got -.inf)",)),
    ("semiaxis-overflow", "semiaxes: [1, 1e999, 1]\n", "{f}:1:15", "semiaxes[1]", ("(got 1e999)",)),
    ("semiaxis-string", "semiaxes: [1, abc, 1]\n", "{f}:1:15", "semiaxes[1]", ("must be a number", "(got 'abc')")),
    ("semiaxis-quoted-number", "semiaxes: [1, '1.0', 1]\n", "{f}:1:15", "semiaxes[1]",
     ("must be a number", "(got '1.0')")),
    ("semiaxis-null", "semiaxes: [1, ~, 1]\n", "{f}:1:15", "semiaxes[1]", ("missing value",)),
    ("semiaxis-tiny", "semiaxes: [1e-30, 1, 1]\n", "{f}:1:12", "semiaxes[0]",
     ("(got 1e-30)", "between 1e-06 and 1e+06 m")),
    ("semiaxis-huge", "semiaxes: [1, 1, 1e30]\n", "{f}:1:18", "semiaxes[2]", ("(got 1e30)", "between 1e-06 and 1e+06")),
    ("semiaxis-octal", "semiaxes: [010, 1, 1]\n", "{f}:1:12", "semiaxes[0]", ("octal", "(got 010", "e.g. 10")),
    ("density-tiny", "semiaxes: [1, 1, 1]\nfluid_density: 1e-12\n", "{f}:2:16", "fluid_density",
     ("(got 1e-12)", "between 0.001 and 100000 kg/m^3")),
    ("density-negative", "semiaxes: [1, 1, 1]\nfluid_density: -1025\n", "{f}:2:16", "fluid_density",
     ("must be > 0", "(got -1025)")),
    ("gravity-zero", "semiaxes: [1, 1, 1]\ngravity: 0\n", "{f}:2:10", "gravity", ("must be > 0", "(got 0)")),
    ("cg-nan", "semiaxes: [1, 1, 1]\ncg_offset: .nan\n", "{f}:2:12", "cg_offset", ("must be finite", "(got .nan)")),
    ("cg-string", "semiaxes: [1, 1, 1]\ncg_offset: 2 cm\n", "{f}:2:12", "cg_offset", ("must be a number", "(got '2 cm')")),
    ("speed-inf", E + "    axis: b1\n    speed: .inf\n", "{f}:5:12", "equilibria[0].speed", ("must be finite",)),
    ("speed-nan", E + "    axis: b1\n    speed: -.nan\n", "{f}:5:12", "equilibria[0].speed", ("must be finite",)),
    ("spin-string", E + "    axis: b3\n    spin: fast\n", "{f}:5:11", "equilibria[0].spin",
     ("must be a number", "(got 'fast')")),
    *[(f"bool-{w}", f"semiaxes: [1, 1, 1]\ncg_offset: {w}\n", "{f}:2:12", "cg_offset",
       ("not a boolean", f"(got {w})")) for w in ("yes", "no", "on", "off")],
    ("bool-in-list", "semiaxes: [1, yes, 1]\n", "{f}:1:15", "semiaxes[1]", ("not a boolean",)),
    ("mass-far", "semiaxes: [1, 1, 1]\nmass: 1000\n", "{f}:2:7", "mass",
     ("1000 kg", "4294 kg", "within 2 %", "between 4208 and 4379 kg")),
    ("mass-far-above", "semiaxes: [1, 1, 1]\nmass: 4400\n", "{f}:2:7", "mass", ("4400 kg", "4294 kg")),
    ("mass-word", "semiaxes: [1, 1, 1]\nmass: heavy\n", "{f}:2:7", "mass", ("'neutral' or a number",)),
    ("axis-invalid", E + "    axis: b4\n", "{f}:4:11", "equilibria[0].axis", ("unknown axis", "(got 'b4')", "b1, b2, b3")),
    ("axis-missing", E + "    speed: 1\n", "{f}:3:5", "equilibria[0].axis", ("required key 'axis' is missing",)),
    ("horizontal-spin-b1", "semiaxes: [1, 1, 1]\ncg_offset: 0.02\nequilibria:\n  - name: a\n    axis: b1\n"
     "    spin: 1\n", "{f}:6:11", "equilibria[0].spin", ("not a relative equilibrium", "(got 1 rad/s)")),
    ("horizontal-spin-b2-top-heavy", "semiaxes: [1, 1, 1]\ncg_offset: -0.02\nequilibria:\n  - name: a\n"
     "    axis: b2\n    spin: -0.5\n", "{f}:6:11", "equilibria[0].spin", ("not a relative equilibrium",)),
    ("duplicate-names", E + "    axis: b1\n  - name: a\n    axis: b2\n", "{f}:5:11", "equilibria[1].name",
     ("duplicate equilibrium name", "(got 'a')", "already used by equilibria[0]")),
    ("equilibria-empty", "semiaxes: [1, 1, 1]\nequilibria: []\n", "{f}:2:13", "equilibria", ("non-empty list",)),
    ("inertia-triangle", "semiaxes: [1, 1, 1]\ninertia: [1, 1, 3]\n", "{f}:2:10", "inertia",
     ("triangle inequality", "I1 + I2 = 2 < I3 = 3")),
    ("inertia-zero", "semiaxes: [1, 1, 1]\ninertia: [0, 1, 1]\n", "{f}:2:11", "inertia[0]", ("must be > 0", "(got 0)")),
    ("inertia-negative", "semiaxes: [1, 1, 1]\ninertia: [1, -2, 1]\n", "{f}:2:14", "inertia[1]",
     ("must be > 0", "(got -2)")),
    ("inertia-word", "semiaxes: [1, 1, 1]\ninertia: solid\n", "{f}:2:10", "inertia", ("'uniform' or a list",)),
    ("yaml-tag", "semiaxes: !!python/tuple [1, 1, 1]\n", "{f}:1:11", "semiaxes", ("unsupported YAML tag",)),
    ("two-documents", "semiaxes: [1, 1, 1]\n---\nsemiaxes: [2, 2, 2]\n", "{f}:2:1", None, ("invalid YAML",)),
]

COMMANDS = ("analyze", "validate", "sweep")


def _command_args(command: str, path: str, out: Path) -> list[str]:
    if command == "sweep":
        return ["sweep", path, "--grid", "speed=0:1:3", "--output", str(out), "--quiet"]
    return [command, path]


def _write(tmp_path: Path, content: str | bytes) -> Path:
    path = tmp_path / "vehicle.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("case_id, content, where, key, needles", CONFIG_CASES, ids=[c[0] for c in CONFIG_CASES])
def test_bad_config_is_refused(tmp_path: Path, command: str, case_id: str, content: str | bytes, where: str,
                               key: str | None, needles: tuple[str, ...]) -> None:
    path = _write(tmp_path, content)
    out = tmp_path / "out.jsonl"
    res = invoke(*_command_args(command, str(path), out))
    assert_refused(res, where.format(f=path), key, needles)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["vehicle.yaml"]     # nothing else written


@pytest.mark.parametrize("command", COMMANDS)
def test_directory_is_refused(tmp_path: Path, command: str) -> None:
    folder = tmp_path / "configs.yaml"
    folder.mkdir()
    out = tmp_path / "out.jsonl"
    res = invoke(*_command_args(command, str(folder), out))
    assert_refused(res, str(folder), None, ("is a directory", f"(got {str(folder)!r})"))
    assert not out.exists()


@pytest.mark.parametrize("command", COMMANDS)
def test_missing_file_is_refused(tmp_path: Path, command: str) -> None:
    missing = tmp_path / "nope.yaml"
    out = tmp_path / "out.jsonl"
    res = invoke(*_command_args(command, str(missing), out))
    assert_refused(res, str(missing), None, ("file not found", "readable YAML file"))
    assert not out.exists()


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="running as root: chmod 000 does not stop root from reading the file")
def test_unreadable_file_is_refused(tmp_path: Path) -> None:
    path = _write(tmp_path, "semiaxes: [1, 1, 1]\n")
    path.chmod(0)
    try:
        assert_refused(invoke("analyze", str(path)), str(path), None, ("permission denied",))
    finally:
        path.chmod(0o644)


@pytest.mark.parametrize("stdin", ["", "   \n\n", b"", "# only a comment\n"], ids=["empty", "blank", "bytes", "comment"])
@pytest.mark.parametrize("command", ["analyze", "validate"])
def test_empty_stdin_is_refused(command: str, stdin: str | bytes) -> None:
    assert_refused(invoke(command, "-", stdin=stdin), "<stdin>", None, ("empty configuration",))


def test_stdin_error_has_position() -> None:
    res = invoke("analyze", "-", stdin="semiaxes: [1, 1, 1]\nspeed: 1\n")
    assert_refused(res, "<stdin>:2:1", "speed", ("unknown key",))


def test_stdin_binary_garbage_is_refused() -> None:
    res = invoke("analyze", "-", stdin=b"\x89PNG\r\n\x1a\n\x00\x00\xff")
    assert_refused(res, "<stdin>:1:1", None, ("not UTF-8", "0x89"))


# ----------------------------------------------------------------------------- accepted edge values


@pytest.mark.parametrize("text", [
    "semiaxes: [1e-3, 2e-3, 1.5e-3]\n",
    "semiaxes: [1E-3, 1e+0, 1.0e-1]\ncg_offset: 1e-4\n",
    "semiaxes: [1e-6, 1e-6, 1e-6]\n",                     # both ends of the documented range
    "semiaxes: [1e6, 1e6, 1e6]\nfluid_density: 1e-3\n",
])
def test_exponent_and_range_edges_are_accepted(tmp_path: Path, text: str) -> None:
    path = _write(tmp_path, text)
    res = invoke("analyze", str(path), "--format", "json")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert [r["name"] for r in doc["results"]] == ["rest", "surge", "sway", "heave"]
    assert all(r["verdict"] in ("lyapunov_stable", "spectrally_stable", "unstable", "inconclusive")
               for r in doc["results"])
    res = invoke("validate", str(path))
    assert res.exit_code == 0 and res.stdout.startswith(f"{path}: ok: ")


def test_mass_within_two_percent_is_accepted_with_a_note(tmp_path: Path) -> None:
    path = _write(tmp_path, "semiaxes: [1, 1, 1]\nmass: 4300\n")
    res = invoke("validate", str(path))
    assert res.exit_code == 0
    assert "note: mass 4300 kg differs from the displaced mass" in res.stderr


# ----------------------------------------------------------------------------- command-line values


def test_unknown_equilibrium_name_is_refused() -> None:
    body = assert_refused(invoke("analyze", REMUS, "--equilibrium", "nope"), None, None,
                          ("--equilibrium", "'nope'", "'rest'", "'cruise-1.5'"))
    assert body.startswith("--equilibrium: ")


def test_second_unknown_equilibrium_name_is_refused() -> None:
    assert_refused(invoke("analyze", REMUS, "-e", "rest", "-e", "Rest"), None, None, ("'Rest'",))


@pytest.mark.parametrize("axis", ["b7", "b0", "B1", "x", " b1"])
def test_ad_hoc_unknown_axis_is_refused(axis: str) -> None:
    body = assert_refused(invoke("analyze", REMUS, "--axis", axis), None, None,
                          (f"(got {axis!r})", "one of b1, b2, b3"))
    assert body.startswith("--axis: unknown axis")


def test_ad_hoc_empty_axis_is_refused() -> None:
    """Regression: --axis '' used to be read as b1 (`axis or 'b1'`) and analysed, exit 0."""
    assert_refused(invoke("analyze", REMUS, "--axis", ""), None, None, ("(got '')", "one of b1, b2, b3"))


FLAG_FORM = [(["--axis", "b2", "--spin", "1"], "--spin: ", "(got 1"),
             (["-e", "rest", "--speed", "1"], "--equilibrium: ", "(got")]


@pytest.mark.parametrize("args, key, got", FLAG_FORM, ids=["horizontal-spin", "exclusive-flags"])
def test_flag_errors_have_the_documented_form(args: list[str], key: str, got: str) -> None:
    """Regression: these flag errors used to lack the flag name, (got X) and 'expected'."""
    body = assert_refused(invoke("analyze", REMUS, *args), None, None, (got,))
    assert body.startswith(key)


NON_FINITE = [("--speed", "nan"), ("--speed", "inf"), ("--speed", "-inf"), ("--spin", "nan"), ("--spin", "inf")]


@pytest.mark.parametrize("flag, value", NON_FINITE, ids=[f"{f}={v}" for f, v in NON_FINITE])
def test_ad_hoc_non_finite_value_is_refused(flag: str, value: str) -> None:
    """Regression: --speed/--spin nan or inf used to give exit 0 with an error row (verdict null)."""
    res = invoke("analyze", REMUS, "--axis", "b3", flag, value, "--format", "json")
    assert_refused(res, None, None, (flag, "finite", f"(got {value})"))


USAGE = [["--speed", "fast"], ["--format", "xml"], ["--fail-on", "maybe"], ["--spin"], ["--bogus"]]


@pytest.mark.parametrize("args", USAGE, ids=["speed-text", "format-xml", "fail-on-unknown", "missing-value",
                                             "unknown-option"])
def test_usage_error_is_one_line(args: list[str]) -> None:
    """Regression: click usage errors used to print 4 lines (Usage/Try/blank/Error) on stderr."""
    res = invoke("analyze", REMUS, *args)
    assert res.exit_code == 2 and res.stdout == "" and "Traceback" not in res.output
    assert len(res.stderr.splitlines()) == 1, res.stderr
    assert res.stderr.startswith("vehstab: usage error: ")


def test_missing_config_argument_is_one_usage_line() -> None:
    res = invoke("analyze")
    assert res.exit_code == 2 and res.stdout == ""
    assert res.stderr.splitlines() == ["vehstab: usage error: Missing argument 'CONFIG'. "
                                       "(see 'vehstab analyze --help')"]


# ----------------------------------------------------------------------------- loader and model limits


@pytest.mark.parametrize("key", ['"semi\\naxes"', '"a\\u2028b"', '"\\x85"', '"x\\ry"'])
def test_key_with_line_break_still_gives_one_line(tmp_path: Path, key: str) -> None:
    """Regression: a quoted key with an escaped line break was echoed raw in the key path, so the
    error spanned two lines (found by tests/fuzz/fuzz_config.py)."""
    path = _write(tmp_path, f"semiaxes: [1, 1, 1]\n{key}: 1\n")
    assert_refused(invoke("analyze", str(path)), f"{path}:2:1", None, ("unknown key",))


def test_cg_offset_inconsistent_with_inertia_is_refused(tmp_path: Path) -> None:
    """Regression: (m l)^2 >= I1 m2 makes the kinetic energy indefinite (physically impossible,
    since J_CB >= m l^2); it used to be accepted and rest was called 'unstable' at 25 1/s."""
    # Uniform sphere of radius 0.1 m: J = 0.4 m a^2 = 0.004 m, so l must be below ~0.063 m
    # (parallel axes); here the CG is 9 cm below the CB, still inside the hull.
    path = _write(tmp_path, "semiaxes: [0.1, 0.1, 0.1]\ncg_offset: 0.09\nequilibria:\n  - name: rest\n"
                            "    axis: b1\n")
    assert_refused(invoke("analyze", str(path), "-f", "json"), f"{path}:2:12", "cg_offset", ("(got 0.09)",))


def test_cg_offset_consistent_with_inertia_is_stable_at_rest(tmp_path: Path) -> None:
    """The control for the case above: l = 0.05 m is physical and bottom-heavy rest is stable."""
    path = _write(tmp_path, "semiaxes: [0.1, 0.1, 0.1]\ncg_offset: 0.05\nequilibria:\n  - name: rest\n"
                            "    axis: b1\n")
    res = invoke("analyze", str(path), "-f", "json")
    assert res.exit_code == 0
    assert json.loads(res.stdout)["results"][0]["verdict"] == "lyapunov_stable"


ABSURD = [("b1", "speed", "1e160"), ("b1", "speed", "1e200"), ("b1", "speed", "1e300"), ("b3", "spin", "1e200"),
          ("b3", "spin", "1e300")]


@pytest.mark.parametrize("axis, key, value", ABSURD, ids=[f"{k}={v}" for _, k, v in ABSURD])
def test_absurd_magnitudes_never_get_an_unsupported_verdict(tmp_path: Path, axis: str, key: str, value: str) -> None:
    """Regression: once ||L|| overflowed, growth_tol was inf and the verdict 'spectrally_stable'
    with growth_rate ~1e160 1/s.  Accepted outcomes: refused (exit 2), a numerical failure
    (exit 3), or a result whose verdict rests on finite evidence (or an error row)."""
    path = _write(tmp_path, f"semiaxes: [0.8, 0.095, 0.095]\ncg_offset: 0.02\nequilibria:\n  - name: x\n"
                            f"    axis: {axis}\n    {key}: {value}\n")
    res = invoke("analyze", str(path), "-f", "json")
    assert res.exit_code in (0, 2, 3), res.output
    assert "Traceback" not in res.output
    if res.exit_code == 2:                        # refused as out of range: the preferred fix
        assert_refused(res, f"{path}:6:{7 + len(key)}", f"equilibria[0].{key}", ())
        return
    if res.exit_code == 0:
        (r,) = json.loads(res.stdout)["results"]
        if r["verdict"] is not None:              # a verdict must rest on finite evidence
            assert r["growth_tol"] is not None and r["growth_rate"] is not None, r
            assert (r["growth_rate"] > r["growth_tol"]) == (r["verdict"] == "unstable"), r


def test_tiny_explicit_inertia_is_refused_or_analysed(tmp_path: Path) -> None:
    """Regression: explicit inertia [1e-300]*3 on a sphere (no added inertia) was accepted and
    analyze died with exit 3 'internal error: LinAlgError: Eigenvalues did not converge'."""
    path = _write(tmp_path, "semiaxes: [1, 1, 1]\ninertia: [1e-300, 1e-300, 1e-300]\n")
    res = invoke("analyze", str(path), "-f", "json")
    assert res.exit_code in (0, 2), (res.exit_code, res.stderr)
    if res.exit_code == 2:
        body = assert_refused(res, None, None, ())
        assert body.startswith(f"{path}:2:") and ": inertia" in body


@pytest.mark.slow
@pytest.mark.parametrize("warnings", ["default", "error"])
def test_huge_cg_offset_gives_one_line(tmp_path: Path, warnings: str) -> None:
    """Regression: squaring m*l overflowed in the kinetic-energy check: numpy printed 3
    RuntimeWarnings (6 lines) before the error, and with -W error it was exit 3 'internal
    error' (found by tests/fuzz/fuzz_config.py with warnings as errors)."""
    path = _write(tmp_path, "semiaxes: [1, 1, 1]\ncg_offset: 1e300\n")
    env = {**os.environ, "NO_COLOR": "1", "PYTHONWARNINGS": warnings}
    proc = subprocess.run([sys.executable, "-m", "vehstab", "validate", str(path)], capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.splitlines() == [proc.stderr.strip()] and proc.stderr.startswith(f"{PREFIX}{path}:2:12: "
                                                                                        "cg_offset: ")


# ----------------------------------------------------------------------------- real processes


def _run(*args: str, stdin: str | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "NO_COLOR": "1"}
    return subprocess.run([sys.executable, "-m", "vehstab", *args], input=stdin, capture_output=True, text=True,
                          env=env, timeout=120, cwd=cwd)


def _assert_refused_process(proc: subprocess.CompletedProcess, where: str | None, needle: str) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert proc.stdout == ""
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(PREFIX), proc.stderr
    if where:
        assert lines[0][len(PREFIX):].startswith(where + ": "), lines[0]
    assert needle in lines[0]


@pytest.mark.slow
def test_subprocess_not_yaml(tmp_path: Path) -> None:
    path = _write(tmp_path, "semiaxes: [1, 1\n")
    _assert_refused_process(_run("analyze", str(path)), f"{path}:2:1", "invalid YAML")


@pytest.mark.slow
def test_subprocess_missing_file_and_relative_name(tmp_path: Path) -> None:
    _assert_refused_process(_run("validate", "missing.yaml", cwd=tmp_path), "missing.yaml", "file not found")


@pytest.mark.slow
def test_subprocess_empty_stdin() -> None:
    _assert_refused_process(_run("analyze", "-", stdin=""), "<stdin>", "empty configuration")


@pytest.mark.slow
def test_subprocess_bad_value_through_stdin() -> None:
    _assert_refused_process(_run("analyze", "-", "-f", "json", stdin="semiaxes: [1, .nan, 1]\n"),
                            "<stdin>:1:15", "semiaxes[1]: must be finite")


@pytest.mark.slow
def test_subprocess_ad_hoc_axis() -> None:
    _assert_refused_process(_run("analyze", REMUS, "--axis", "b7"), None, "--axis: unknown axis (got 'b7')")


@pytest.mark.slow
def test_subprocess_sweep_writes_no_output(tmp_path: Path) -> None:
    path = _write(tmp_path, "semiaxes: [1, 1, 1]\nmass: 1000\n")
    out = tmp_path / "rows.csv"
    proc = _run("sweep", str(path), "--grid", "speed=0:1:3", "-f", "csv", "-o", str(out))
    _assert_refused_process(proc, f"{path}:2:7", "mass: 1000 kg")
    assert not out.exists()


@pytest.mark.slow
def test_subprocess_exponent_accepted(tmp_path: Path) -> None:
    path = _write(tmp_path, "semiaxes: [1e-3, 2e-3, 1.5e-3]\ncg_offset: 1e-4\n")
    proc = _run("analyze", str(path), "--format", "json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["vehicle"]["semiaxes"] == [1e-3, 2e-3, 1.5e-3] and doc["vehicle"]["cg_offset"] == 1e-4


def test_a_motion_beyond_the_speed_bound_is_refused_at_its_key(tmp_path: Path) -> None:
    """A speed of 1e200 m/s overflowed ||A|| and analyze printed "computation failed" with
    exit 0; the config now refuses |U| > 1e8 m/s (as sweep's grid does), at the key, and so
    do the ad-hoc --speed and the Python motion."""
    from vehstab.errors import ModelError
    from vehstab.physics.equilibria import AxialMotion

    path = _write(tmp_path, "semiaxes: [0.8, 0.095, 0.095]\ncg_offset: 0.02\nequilibria:\n  - name: x\n"
                            "    axis: b1\n    speed: 1e200\n")
    res = invoke("analyze", str(path))
    assert res.exit_code == 2
    assert_refused(res, f"{path}:6:12", "equilibria[0].speed", ("between -1e+08 and 1e+08 m/s",))
    res = invoke("analyze", str(ROOT / "configs" / "remus100.yaml"), "--axis", "b1", "--speed", "1e9")
    assert res.exit_code == 2 and "speed" in res.stderr and "between -1e+08 and 1e+08 m/s" in res.stderr
    with pytest.raises(ModelError, match="between -1e\\+08 and 1e\\+08 rad/s"):
        AxialMotion("x", 0, 1.0, 1e9)


def test_a_motion_whose_own_computation_fails_exits_3(monkeypatch: pytest.MonkeyPatch) -> None:
    """A point whose spectrum or tolerance is not finite is a numerical failure, not an
    answer: analyze writes its document, then exits 3 naming the motion (sweep exits 3 for
    the same points).  Made to happen here by an overflowing tolerance at one motion."""
    import numpy as np

    import vehstab.stability.ideal.layer as ideal

    real = ideal.certify

    def overflowing(*args, **kwargs):
        spec, cert = real(*args, **kwargs)
        spec.growth_tol[1] = np.inf
        return spec, cert

    monkeypatch.setattr(ideal, "certify", overflowing)
    res = invoke("analyze", str(ROOT / "configs" / "remus100.yaml"), "-e", "rest", "-e", "cruise-1.0", "-f", "json")
    assert res.exit_code == 3, res.output
    results = json.loads(res.stdout)["results"]
    assert results[0]["verdict"] is not None and results[1]["verdict"] is None
    assert "the computation failed at 'cruise-1.0': non-finite linearisation or spectrum" in res.stderr
