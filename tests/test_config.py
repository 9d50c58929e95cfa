"""Tests of vehstab.config: every rule, with exact key path, line and column."""

from __future__ import annotations

import io
import math
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vehstab.config import VehicleConfig, default_motions, load_config, parse_config
from vehstab.errors import ConfigError
from vehstab.physics.equilibria import AxialMotion
from vehstab.physics.vehicle import Vehicle

VALID = """\
name: REMUS 100 (prolate spheroid)
fluid_density: 1026
gravity: 9.81
semiaxes: [0.8, 0.095, 0.095]
mass: neutral
cg_offset: 0.02
inertia: [0.2, 1.0, 1.0]
equilibria:
  - name: cruise
    family: axial
    axis: b1
    speed: 1.5
    spin: 0.0
  - name: roll
    axis: b3
    speed: -2.5e+3
    spin: 1e-3
"""

MINIMAL = "semiaxes: [1, 1, 1]\n"
DISPLACED_UNIT_SPHERE = 1025.0 * 4.0 / 3.0 * math.pi


def error(text: str, source: str = "vehicle.yaml") -> ConfigError:
    """The ConfigError that parsing `text` raises."""
    with pytest.raises(ConfigError) as info:
        parse_config(text, source)
    return info.value


def at(err: ConfigError, line: int | None, column: int | None, key_path: str | None) -> None:
    assert (err.line, err.column, err.key_path) == (line, column, key_path), err.format()


# --------------------------------------------------------------------------- valid input

def test_valid_full_config() -> None:
    cfg = parse_config(VALID, "vehicle.yaml")
    assert isinstance(cfg, VehicleConfig)
    v = cfg.vehicle
    assert isinstance(v, Vehicle)
    assert v.name == "REMUS 100 (prolate spheroid)"
    assert v.semiaxes == (0.8, 0.095, 0.095) and type(v.semiaxes) is tuple
    assert all(type(x) is float for x in v.semiaxes)
    assert type(v.fluid_density) is float and v.fluid_density == 1026.0
    assert v.gravity == 9.81 and v.cg_offset == 0.02
    assert v.mass is None
    assert v.inertia == (0.2, 1.0, 1.0)
    assert cfg.motions == (AxialMotion("cruise", 0, 1.5, 0.0),
                           AxialMotion("roll", 2, -2500.0, 0.001))
    assert cfg.source == "vehicle.yaml" and cfg.notes == ()
    assert cfg.displaced_mass == pytest.approx(1026 * 4 / 3 * math.pi * 0.8 * 0.095**2)


def test_config_is_frozen() -> None:
    cfg = parse_config(VALID)
    with pytest.raises(AttributeError):
        cfg.source = "x"  # type: ignore[misc]
    assert cfg.source == "<string>"


def test_defaults() -> None:
    cfg = parse_config(MINIMAL)
    v = cfg.vehicle
    assert (v.fluid_density, v.gravity, v.cg_offset) == (1025.0, 9.81, 0.0)
    assert v.mass is None and v.inertia is None and v.name is None
    assert cfg.motions == default_motions(0.0)
    assert any("no equilibria given" in n and "default" in n for n in cfg.notes)
    assert cfg.displaced_mass == pytest.approx(DISPLACED_UNIT_SPHERE)


def test_default_motions() -> None:
    motions = default_motions(0.05)
    assert [(m.name, m.axis, m.speed, m.spin) for m in motions] == [
        ("rest", 0, 0.0, 0.0), ("surge", 0, 1.0, 0.0),
        ("sway", 1, 1.0, 0.0), ("heave", 2, 1.0, 0.0)]


@pytest.mark.parametrize("text, value", [("1e-3", 1e-3), ("1E5", 1e5),
                                         ("-2.5e+3", -2500.0), ("2", 2.0), (".5", 0.5)])
def test_exponent_floats_accepted(text: str, value: float) -> None:
    cfg = parse_config(f"semiaxes: [1, 1, 1]\nequilibria:\n  - {{name: a, axis: b1, speed: {text}}}\n")
    assert cfg.motions[0].speed == value and type(cfg.motions[0].speed) is float


def test_semiaxis_with_exponent() -> None:
    assert parse_config("semiaxes: [1e-3, 2E-2, 3e0]\n").vehicle.semiaxes == (1e-3, 2e-2, 3.0)


def test_explicit_defaults_and_family() -> None:
    cfg = parse_config(MINIMAL + "mass: neutral\ninertia: uniform\nequilibria:\n"
                       "  - {name: a, family: axial, axis: b2}\n")
    assert cfg.vehicle.mass is None and cfg.vehicle.inertia is None
    assert cfg.motions == (AxialMotion("a", 1, 0.0, 0.0),)
    assert cfg.notes == ()


def test_spin_about_b3_with_cg_offset_ok() -> None:
    cfg = parse_config(MINIMAL + "cg_offset: 0.1\nequilibria:\n"
                       "  - {name: a, axis: b3, speed: 1, spin: 0.3}\n"
                       "  - {name: b, axis: b1, speed: 1, spin: 0}\n")
    assert cfg.motions[0].spin == 0.3


def test_horizontal_spin_without_cg_offset_ok() -> None:
    cfg = parse_config(MINIMAL + "equilibria:\n  - {name: a, axis: b1, spin: 0.3}\n")
    assert cfg.motions[0] == AxialMotion("a", 0, 0.0, 0.3)


# ------------------------------------------------------------------------ scalar values

def test_yes_rejected_as_number() -> None:
    err = error(MINIMAL + "gravity: yes\n")
    at(err, 2, 10, "gravity")
    assert "not a boolean (got yes)" in err.message


@pytest.mark.parametrize("word", ["no", "on", "off", "true", "False"])
def test_yaml11_bools_rejected(word: str) -> None:
    err = error(f"semiaxes: [1, {word}, 1]\n")
    at(err, 1, 15, "semiaxes[1]")
    assert "boolean" in err.message


def test_octal_looking_integer_rejected() -> None:
    err = error("semiaxes: [1, 1, 010]\n")
    at(err, 1, 18, "semiaxes[2]")
    assert "ambiguous octal-looking integer (got 010" in err.message
    assert "e.g. 10" in err.message


@pytest.mark.parametrize("value, what", [("0", "must be > 0"), ("-0.1", "must be > 0"),
                                         (".nan", "must be finite"),
                                         (".inf", "must be finite"),
                                         ("-.inf", "must be finite"),
                                         ("1e400", "must be finite"),
                                         ("abc", "must be a number"),
                                         ('"1.0"', "must be a number"),
                                         ("null", "missing value")])
def test_bad_semiaxis(value: str, what: str) -> None:
    err = error("name: x\nsemiaxes: [1, 2,   " + value + "]\n")
    at(err, 2, 20, "semiaxes[2]")
    assert err.message.startswith(what)
    assert "expected a positive length in m" in err.message


def test_error_format_matches_spec() -> None:
    text = "name: x\n\n\n\n\nsemiaxes: [1, 1, -0.1]\n"
    err = error(text)
    assert err.format() == ("vehicle.yaml:6:18: semiaxes[2]: must be > 0 (got -0.1); "
                            "expected a positive length in m")
    assert str(err) == err.format()


def test_string_where_number_expected() -> None:
    err = error(MINIMAL + "fluid_density: dense\n")
    at(err, 2, 16, "fluid_density")
    assert "must be a number (got 'dense')" in err.message


def test_non_finite_cg_offset() -> None:
    at(error(MINIMAL + "cg_offset: .nan\n"), 2, 12, "cg_offset")


def test_sexagesimal_and_hex_not_numbers() -> None:
    at(error("semiaxes: [1, 1:30, 1]\n"), 1, 15, "semiaxes[1]")
    at(error("semiaxes: [0x10, 1, 1]\n"), 1, 12, "semiaxes[0]")


def test_bad_explicit_tag() -> None:
    err = error("semiaxes: [!!int x, 1, 1]\n")
    at(err, 1, 12, "semiaxes[0]")
    err = error("semiaxes: !!python/object:os.system [1, 1, 1]\n")
    at(err, 1, 11, "semiaxes")
    assert "unsupported YAML tag" in err.message


# ----------------------------------------------------------------------- keys, structure

def test_duplicate_top_level_key() -> None:
    err = error("semiaxes: [1, 1, 1]\ngravity: 9.8\nsemiaxes: [2, 2, 2]\n")
    at(err, 3, 1, "semiaxes")
    assert "duplicate key" in err.message and "first at line 1" in err.message


def test_duplicate_key_in_equilibrium() -> None:
    err = error(MINIMAL + "equilibria:\n  - name: a\n    axis: b1\n    speed: 1\n"
                "    speed: 2\n")
    at(err, 6, 5, "equilibria[0].speed")
    assert "duplicate key (got 'speed' again, first at line 5)" in err.message


def test_unknown_key_with_suggestion() -> None:
    err = error("semiaxis: [1, 1, 1]\n")
    at(err, 1, 1, "semiaxis")
    assert "unknown key (got 'semiaxis')" in err.message
    assert "did you mean 'semiaxes'?" in err.message


def test_unknown_key_in_equilibrium() -> None:
    err = error(MINIMAL + "equilibria:\n  - name: a\n    axis: b1\n    sped: 1\n")
    at(err, 5, 5, "equilibria[0].sped")
    assert "did you mean 'speed'?" in err.message


def test_unknown_key_without_suggestion() -> None:
    err = error(MINIMAL + "zzzz: 1\n")
    at(err, 2, 1, "zzzz")
    assert "did you mean" not in err.message and "expected one of" in err.message


def test_missing_semiaxes() -> None:
    err = error("gravity: 9.81\n")
    at(err, 1, 1, "semiaxes")
    assert "required key 'semiaxes' is missing" in err.message


@pytest.mark.parametrize("value, got", [("[1, 1]", "a list of 2 items"),
                                        ("[1, 1, 1, 1]", "a list of 4 items"),
                                        ("1.0", "1.0"), ("{a: 1}", "a mapping")])
def test_semiaxes_wrong_shape(value: str, got: str) -> None:
    err = error(f"semiaxes: {value}\n")
    at(err, 1, 11, "semiaxes")
    assert f"must be a list of exactly 3 numbers (got {got})" in err.message


def test_top_level_list() -> None:
    err = error("- semiaxes: [1, 1, 1]\n")
    at(err, 1, 1, None)
    assert "top level must be a mapping (got a list of 1 item)" in err.message


def test_top_level_scalar() -> None:
    err = error("just words\n")
    at(err, 1, 1, None)
    assert "top level must be a mapping" in err.message


def test_invalid_yaml_has_position() -> None:
    err = error("semiaxes: [1, 1, 1\ngravity: 9.8\n")
    assert err.line is not None and err.column is not None
    assert err.message.startswith("invalid YAML")
    err = error("semiaxes: [1, 1, 1]\ngravity: 9.8: 3\n")
    at(err, 2, 13, None)


def test_multiple_documents_rejected() -> None:
    err = error(MINIMAL + "---\ngravity: 9.8\n")
    assert err.line == 2 and "single document" in err.message


@pytest.mark.parametrize("text", ["", "   \n\n", "# only a comment\n"])
def test_empty_text(text: str) -> None:
    err = error(text)
    assert err.source == "vehicle.yaml" and "empty configuration" in err.message


@pytest.mark.slow
def test_alias_bomb_and_recursion_rejected() -> None:
    bomb = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
        for p, c in zip("abcdefg", "bcdefgh"))
    assert "too many aliases" in error(bomb).message
    assert "nests too deeply" in error("x: &a [*a]\n").message
    assert isinstance(error("[" * 5000), ConfigError)


def test_control_character_rejected() -> None:
    err = error("semiaxes: [1, 1, 1]\nname: a\x00b\n")
    at(err, 2, 8, None)
    assert "invalid character" in err.message


# ----------------------------------------------------------------------------- ranges

@pytest.mark.parametrize("text, path, line, column", [
    ("semiaxes: [1, 1, 1e7]\n", "semiaxes[2]", 1, 18),
    ("semiaxes: [1e-9, 1, 1]\n", "semiaxes[0]", 1, 12),
    (MINIMAL + "fluid_density: 1e6\n", "fluid_density", 2, 16),
    (MINIMAL + "fluid_density: 1e-4\n", "fluid_density", 2, 16),
    (MINIMAL + "gravity: 5000\n", "gravity", 2, 10),
    (MINIMAL + "gravity: 1e-7\n", "gravity", 2, 10),
])
def test_absurd_magnitudes(text: str, path: str, line: int, column: int) -> None:
    err = error(text)
    at(err, line, column, path)
    assert "outside the range where the model is meaningful" in err.message
    assert "floating-point" in err.message


def test_negative_density_and_gravity() -> None:
    at(error(MINIMAL + "fluid_density: -1025\n"), 2, 16, "fluid_density")
    err = error(MINIMAL + "gravity: 0\n")
    at(err, 2, 10, "gravity")
    assert err.message.startswith("must be > 0")


# ------------------------------------------------------------------------------- mass

def test_mass_far_from_displaced() -> None:
    err = error(MINIMAL + "mass: 4000\n")
    at(err, 2, 7, "mass")
    pct = (DISPLACED_UNIT_SPHERE - 4000) / DISPLACED_UNIT_SPHERE * 100
    assert err.message.startswith(f"4000 kg is {pct:.1f} % from the displaced mass 4294 kg")
    assert "neutral buoyancy (within 2 %)" in err.message


def test_mass_within_two_percent_gives_note() -> None:
    cfg = parse_config(MINIMAL + "mass: 4300\n")
    assert cfg.vehicle.mass == 4300.0 and type(cfg.vehicle.mass) is float
    note = [n for n in cfg.notes if n.startswith("mass")]
    assert len(note) == 1 and "%" in note[0] and "kg" in note[0] and "+6.49 kg" in note[0]


def test_mass_exactly_displaced_has_no_note() -> None:
    cfg = parse_config(f"semiaxes: [1, 1, 1]\nmass: {DISPLACED_UNIT_SPHERE!r}\n"
                       "equilibria:\n  - {name: a, axis: b1}\n")
    assert cfg.notes == ()


@pytest.mark.parametrize("value, what", [("heavy", "must be 'neutral' or a number"),
                                         ("0", "must be > 0"), ("-5", "must be > 0"),
                                         ("yes", "not a boolean"), (".inf", "finite")])
def test_bad_mass(value: str, what: str) -> None:
    err = error(MINIMAL + f"mass: {value}\n")
    at(err, 2, 7, "mass")
    assert what in err.message


# ---------------------------------------------------------------------------- inertia

def test_inertia_triangle_violation() -> None:
    err = error(MINIMAL + "inertia: [1, 1, 3]\n")
    at(err, 2, 10, "inertia")
    assert "triangle inequality I1 + I2 >= I3" in err.message


def test_inertia_triangle_other_order() -> None:
    err = error(MINIMAL + "inertia: [5, 1, 1]\n")
    assert err.key_path == "inertia" and "I2 + I3 >= I1" in err.message


def test_inertia_flat_disk_allowed() -> None:
    assert parse_config(MINIMAL + "inertia: [0.1, 0.2, 0.3]\n").vehicle.inertia == (
        0.1, 0.2, 0.3)


@pytest.mark.parametrize("value, column", [("[0, 1, 1]", 11), ("[1, -2, 1]", 14)])
def test_inertia_non_positive(value: str, column: int) -> None:
    err = error(MINIMAL + f"inertia: {value}\n")
    assert err.line == 2 and err.column == column
    assert err.key_path == f"inertia[{0 if column == 11 else 1}]"
    assert "must be > 0" in err.message


def test_inertia_wrong_kind() -> None:
    at(error(MINIMAL + "inertia: solid\n"), 2, 10, "inertia")
    at(error(MINIMAL + "inertia: [1, 1]\n"), 2, 10, "inertia")


# ------------------------------------------------------------------------- equilibria

def test_invalid_axis() -> None:
    err = error(MINIMAL + "equilibria:\n  - name: a\n    axis: b4\n")
    at(err, 4, 11, "equilibria[0].axis")
    assert "unknown axis (got 'b4'); expected one of b1, b2, b3" in err.message


def test_missing_axis_and_name() -> None:
    at(error(MINIMAL + "equilibria:\n  - name: a\n"), 3, 5, "equilibria[0].axis")
    at(error(MINIMAL + "equilibria:\n  - axis: b1\n"), 3, 5, "equilibria[0].name")


def test_unknown_family() -> None:
    err = error(MINIMAL + "equilibria:\n  - name: a\n    family: spiral\n    axis: b1\n")
    at(err, 4, 13, "equilibria[0].family")
    assert "unknown equilibrium family (got 'spiral'); expected one of axial" in err.message


def test_horizontal_spin_with_cg_offset() -> None:
    err = error(MINIMAL + "cg_offset: 0.02\nequilibria:\n  - name: a\n    axis: b1\n"
                "    spin: 0.3\n")
    at(err, 6, 11, "equilibria[0].spin")
    assert err.message == ("spin about horizontal axis b1 with cg_offset != 0 is not a "
                           "relative equilibrium (got 0.3 rad/s); expected spin: 0, or "
                           "axis: b3 (or cg_offset: 0)")


def test_horizontal_spin_b2_negative_offset() -> None:
    err = error(MINIMAL + "cg_offset: -0.1\nequilibria:\n  - {name: a, axis: b2, spin: -1}\n")
    at(err, 4, 31, "equilibria[0].spin")
    assert "horizontal axis b2" in err.message


def test_duplicate_equilibrium_names() -> None:
    err = error(MINIMAL + "equilibria:\n  - name: cruise\n    axis: b1\n"
                "  - name: cruise\n    axis: b3\n")
    at(err, 5, 11, "equilibria[1].name")
    assert "duplicate equilibrium name (got 'cruise')" in err.message


def test_empty_equilibria() -> None:
    err = error(MINIMAL + "equilibria: []\n")
    at(err, 2, 13, "equilibria")
    assert "non-empty" in err.message


def test_equilibria_not_a_list_and_bad_items() -> None:
    at(error(MINIMAL + "equilibria: cruise\n"), 2, 13, "equilibria")
    at(error(MINIMAL + "equilibria:\n  - cruise\n"), 3, 5, "equilibria[0]")
    at(error(MINIMAL + "equilibria:\n  - {name: 1, axis: b1}\n"), 3, 12,
       "equilibria[0].name")


@pytest.mark.parametrize("key", ["speed", "spin"])
def test_bad_speed_and_spin(key: str) -> None:
    err = error(MINIMAL + f"equilibria:\n  - name: a\n    axis: b3\n    {key}: fast\n")
    at(err, 5, 5 + len(key) + 2, f"equilibria[0].{key}")
    assert "must be a number (got 'fast')" in err.message


def test_error_after_second_equilibrium_speed() -> None:
    err = error(MINIMAL + "equilibria:\n  - {name: a, axis: b1}\n  - name: b\n    axis: b1\n"
                "    speed: .nan\n")
    at(err, 6, 12, "equilibria[1].speed")


# ----------------------------------------------------------------------- files, stdin

def test_load_file(tmp_path) -> None:
    path = tmp_path / "vehicle.yaml"
    path.write_text(VALID, encoding="utf-8")
    cfg = load_config(path)
    assert cfg.source == str(path) and cfg.motions[0].name == "cruise"
    assert load_config(str(path)).vehicle == cfg.vehicle


def test_load_file_with_bom(tmp_path) -> None:
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbf" + MINIMAL.encode())
    assert load_config(path).vehicle.semiaxes == (1.0, 1.0, 1.0)


def test_binary_garbage(tmp_path) -> None:
    path = tmp_path / "garbage.yaml"
    path.write_bytes(b"semiaxes: [1, 1, 1]\n\xff\xfe\x00\x81garbage\x9c")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    err = info.value
    assert (err.source, err.line, err.column) == (str(path), 2, 1)
    assert "not UTF-8 text (got byte 0xff" in err.message


def test_nul_bytes_in_utf8_file(tmp_path) -> None:
    path = tmp_path / "nul.yaml"
    path.write_bytes(b"\x00\x01\x02\x03")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.line == 1 and "invalid character" in info.value.message


def test_directory(tmp_path) -> None:
    with pytest.raises(ConfigError) as info:
        load_config(tmp_path)
    assert "is a directory" in info.value.message and info.value.source == str(tmp_path)


def test_missing_file(tmp_path) -> None:
    path = tmp_path / "nope.yaml"
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert "file not found" in info.value.message and info.value.source == str(path)


def test_missing_example_path_says_where_the_shipped_example_is(tmp_path, monkeypatch) -> None:
    """``vehstab --help`` and the README start from configs/remus100.yaml, there only in a
    clone: outside one, the error names the shipped copy (which then loads)."""
    import vehstab

    monkeypatch.chdir(tmp_path)
    for name in ("configs/remus100.yaml", "remus100"):
        with pytest.raises(ConfigError) as info:
            load_config(name)
        shipped = str(vehstab.example("remus100"))
        assert info.value.message.endswith(f"(the example 'remus100' ships with vehstab: {shipped})"), info.value.message
        assert load_config(shipped).vehicle.name.startswith("REMUS 100")
    with pytest.raises(ConfigError) as info:
        load_config("configs/no_such_vehicle.yaml")
    assert info.value.message.endswith("expected a readable YAML file")


def test_empty_file(tmp_path) -> None:
    path = tmp_path / "empty.yaml"
    path.write_bytes(b"")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert "empty configuration" in info.value.message and info.value.source == str(path)


def test_bad_path_type() -> None:
    with pytest.raises(ConfigError):
        load_config(42)  # type: ignore[arg-type]


def test_error_in_file_names_the_file(tmp_path) -> None:
    path = tmp_path / "v.yaml"
    path.write_text("semiaxes: [1, 1, yes]\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.format().startswith(f"{path}:1:18: semiaxes[2]: ")


def test_stdin(monkeypatch) -> None:
    monkeypatch.setattr(sys, "stdin", io.StringIO(VALID))
    cfg = load_config("-")
    assert cfg.source == "<stdin>" and len(cfg.motions) == 2


def test_stdin_empty(monkeypatch) -> None:
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))
    with pytest.raises(ConfigError) as info:
        load_config("-")
    assert info.value.source == "<stdin>" and "empty configuration" in info.value.message


def test_stdin_error_position(monkeypatch) -> None:
    monkeypatch.setattr(sys, "stdin", io.StringIO(MINIMAL + "gravity: off\n"))
    with pytest.raises(ConfigError) as info:
        load_config("-")
    assert info.value.format().startswith("<stdin>:2:10: gravity: ")


def test_stdin_binary_garbage(monkeypatch) -> None:
    class Binary(io.StringIO):
        buffer = io.BytesIO(b"\xff\xfe garbage")

    monkeypatch.setattr(sys, "stdin", Binary())
    with pytest.raises(ConfigError) as info:
        load_config("-")
    assert info.value.source == "<stdin>" and "not UTF-8" in info.value.message


# ------------------------------------------------------------------------- robustness

_LINES = VALID.splitlines(keepends=True)


@st.composite
def _mutated(draw: st.DrawFn) -> str | bytes:
    lines = list(_LINES)
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(lines) - 1))
        kind = draw(st.sampled_from(["delete", "replace", "duplicate", "bytes", "text"]))
        if kind == "delete" and len(lines) > 1:
            del lines[i]
        elif kind == "duplicate":
            lines.insert(i, lines[i])
        elif kind == "replace" and ":" in lines[i]:
            head = lines[i].split(":", 1)[0]
            token = draw(st.one_of(
                st.text(max_size=12),
                st.sampled_from(["yes", "no", "010", ".nan", "-.inf", "1e999", "[]", "{}",
                                 "~", "&a [*a]", "!!binary AAAA", "2001-13-45", "[1, 2",
                                 "'", '"', "|", ">", "- x", "@", "%YAML 1.1", "!!set {a}",
                                 "0x1F", "1:30", "*x", "[1, 2, 3]", "!!float x"])))
            lines[i] = f"{head}: {token}\n"
        elif kind == "text":
            lines.insert(i, draw(st.text(max_size=20)))
        else:
            blob = draw(st.binary(min_size=1, max_size=8))
            joined = "".join(lines).encode()
            cut = draw(st.integers(0, len(joined)))
            return joined[:cut] + blob + joined[cut:]
    return "".join(lines)


@pytest.mark.slow
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_mutated())
def test_mutations_only_raise_config_error(tmp_path_factory, text: str | bytes) -> None:
    try:
        if isinstance(text, bytes):
            path = tmp_path_factory.getbasetemp() / "mutated.yaml"
            path.write_bytes(text)
            cfg = load_config(path)
        else:
            cfg = parse_config(text, "m.yaml")
    except ConfigError as err:
        assert err.message and isinstance(err.format(), str)
    else:
        assert isinstance(cfg, VehicleConfig)
        assert all(math.isfinite(x) for x in cfg.vehicle.semiaxes)


@settings(max_examples=200, deadline=None)
@given(st.one_of(st.text(max_size=60), st.binary(max_size=60)))
def test_arbitrary_input_only_raises_config_error(data: str | bytes) -> None:
    try:
        parse_config(data)  # type: ignore[arg-type]
    except ConfigError:
        pass


def test_cg_offset_beyond_what_the_inertia_carries_is_refused() -> None:
    with pytest.raises(ConfigError) as err:
        parse_config("semiaxes: [1, 1, 1]\ncg_offset: 2\n")
    assert err.value.key_path == "cg_offset" and err.value.line == 2
    assert "positive" in err.value.message or "indefinite" in err.value.message


def test_cg_outside_the_hull_is_noted() -> None:
    cfg = parse_config("semiaxes: [1, 1, 0.1]\ncg_offset: 0.2\ninertia: [500, 500, 400]\n")
    assert any("outside the hull" in n for n in cfg.notes)
