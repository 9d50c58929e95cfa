"""The analyze table on narrow and wide terminals: the verdict and growth columns are never
cut, and on a narrow terminal the notes go under the table instead of a squeezed column."""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pytest
from rich.cells import cell_len
from rich.console import Console

from vehstab.pipeline.analysis import analyze
from vehstab.config import load_config
from vehstab.output.json_out import analysis_document
from vehstab.output.table import print_results, write_table
from vehstab.physics.mass_properties import mass_properties
from vehstab.report.result import vehicle_dict
from vehstab.stability.ideal.tolerances import Tolerances

CONFIGS = sorted((Path(__file__).resolve().parent.parent / "configs").glob("*.yaml"))


def _document(config: Path) -> dict:
    cfg = load_config(str(config))
    tol = Tolerances()
    return analysis_document(vehicle_dict(cfg.vehicle, mass_properties(cfg.vehicle)),
                             analyze(cfg.vehicle, cfg.motions, tol), tol.to_dict(), cfg.notes, cfg.source)


def _render(results: list, width: int) -> str:
    out = io.StringIO()
    print_results(Console(file=out, width=width, highlight=False, soft_wrap=False, color_system=None), results)
    return out.getvalue()


def _squash(text: str) -> str:
    return re.sub(r"\s+", " ", text)


def _growth_text(r: dict) -> str:
    g = r["growth_rate"]
    return "≈0" if g is not None and g <= r["growth_tol"] else format(g, ".3g")


@pytest.mark.parametrize("width", [40, 80, 200])
@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.stem)
def test_verdict_and_growth_are_never_cut(config: Path, width: int) -> None:
    results = _document(config)["results"]
    text = _render(results, width)
    assert "…" not in text
    assert max(cell_len(line) for line in text.splitlines()) <= width
    lines = text.split("\nWhy\n")[0].splitlines()
    for r in results:
        # The verdict and growth of each motion stand whole: on the table row that names
        # the motion, or (too narrow for a table) on their own lines under its name.
        k = next(i for i, ln in enumerate(lines) if re.search(rf"(^|[│ ]){re.escape(r['name'])}[│ ]|^{r['name']}$", ln))
        if lines[k] == r["name"]:
            verdict = next(ln for ln in lines[k:] if ln.startswith("  verdict "))
            growth = next(ln for ln in lines[k:] if ln.startswith("  growth "))
            assert re.fullmatch(rf"\s+verdict\s+{r['verdict']}\s*", verdict), verdict
            assert re.fullmatch(rf"\s+growth\s+{re.escape(_growth_text(r))} 1/s\s*", growth), growth
        elif " ideal fluid " in text.split("\nWhy\n")[0]:
            # the stacked layout: each layer's verdict, its growth rate on the line below
            assert re.search(rf"│ {r['verdict']}\s+│", lines[k]), lines[k]
            assert re.match(rf"│[^│]*│ {re.escape(_growth_text(r))} 1/s\s+│", lines[k + 1]), lines[k + 1]
        else:
            assert re.search(rf"│ {r['verdict']}\s+│", lines[k]), lines[k]
            assert re.search(rf"\s{re.escape(_growth_text(r))} │", lines[k]), lines[k]


@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.stem)
def test_notes_go_under_the_table_on_a_narrow_terminal(config: Path) -> None:
    results = _document(config)["results"]
    narrow, wide = _render(results, 80), _render(results, 260)
    assert "why" not in narrow.split("\nWhy\n")[0] and "\nWhy\n" in narrow
    assert " why " in wide.splitlines()[3] and "\nWhy\n" not in wide
    # Every note is printed whole, in order, after its motion's name.
    after = _squash(narrow.split("\nWhy\n", 1)[1])
    pos = 0
    for r in results:
        pos = after.index(r["name"], pos)
        notes = ([] if r["verdict"] == "unstable" else [r["energy_casimir"]["note"]]) + r["notes"]
        for note in notes:
            pos = after.index(f"• {_squash(note)}", pos)


def test_write_table_honours_columns_when_not_a_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    doc = _document(CONFIGS[0])
    for width in (80, 200):
        monkeypatch.setenv("COLUMNS", str(width))
        out = io.StringIO()
        write_table(doc, out)
        assert max(cell_len(line) for line in out.getvalue().splitlines()) <= width


@pytest.mark.parametrize("width", [80, 120])
def test_a_multi_layer_config_is_a_table_at_80_and_120_columns(width: int) -> None:
    """Used to: at 120 columns the autopilot's steady motions became a vertical list and
    its margins prose ("disk α ⏎ 1.57").  Now both are tables, and every layer's verdict
    stands in its own column with its growth rate under it."""
    from vehstab.output.margins_table import print_margins

    doc = _document(Path(CONFIGS[0]).parent / "remus100_autopilot.yaml")
    out = io.StringIO()
    console = Console(file=out, width=width, highlight=False, soft_wrap=False, color_system=None)
    print_results(console, doc["results"])
    print_margins(console, doc["results"])
    text = out.getvalue()
    assert max(cell_len(line) for line in text.splitlines()) <= width
    assert "┃ motion " in text and " ideal fluid " in text and " closed loop " in text
    assert "\n  motion " not in text                                        # no vertical list
    assert "Loop margins" in text and " • " not in text.split("Loop margins", 1)[1]   # no prose
    margins = text.split("Loop margins", 1)[1]
    for r in doc["results"]:
        for m in r["closed_loop"]["margins"]:
            lower = m["gain_margin"]["lower"]
            cell = "−∞" if lower is None else f"{20 * np.log10(lower):+.1f}".replace("-", "−")
            assert f"{cell} / +∞" in margins
            assert f"{m['phase_margin']:.3g}° at {m['phase_margin_frequency']:.4g} rad/s" in margins
            assert f"±{m['disk_margin']['phase']:.3g}°" in margins
    assert " any " not in margins and "deg" not in margins                   # one unit style


@pytest.mark.parametrize("width", ["80", "120"])
def test_ascii_tables_spell_units_in_words(width: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Used to: on an ASCII stream each character was spelled by one ('±85°' read '~85o',
    '∞' read '8').  Now the tables' text is spelled in words before it is laid out, so the
    columns still fit and line up."""
    from typer.testing import CliRunner

    from vehstab.cli.app import app

    monkeypatch.setenv("COLUMNS", width)
    res = CliRunner(charset="ascii").invoke(app, ["analyze", str(Path(CONFIGS[0]).parent / "remus100_autopilot.yaml")])
    assert res.exit_code == 0, res.stderr
    out = res.stdout_bytes.decode("ascii")
    assert max(len(line) for line in out.splitlines()) <= int(width)
    assert "+/-85 deg" in out and "/ +inf" in out and "kg/m^3" in out
    assert not re.search(r"~\d|\do\b|[-+]8\b", out), out


@pytest.mark.slow
@pytest.mark.parametrize("command", [
    ["boundary", "remus100_autopilot.yaml", "-e", "cruise-1.0", "--solve", "control.gains.rudder.psi", "--within", "0:10"],
    ["boundary", "rising_spinning.yaml", "-e", "rise-fast", "--solve", "spin", "--within", "0:100"],
    ["simulate", "remus100.yaml", "-e", "rest", "--duration", "2"],
])
def test_every_table_honours_columns(command: list[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """Used to: boundary (and simulate) ignored COLUMNS, 155 wide at COLUMNS=80 with the
    verdict cut to 'lyapunov_stab…'.  Now every table takes its width from one place
    (output.console.console_width)."""
    from typer.testing import CliRunner

    from vehstab.cli.app import app

    monkeypatch.setenv("COLUMNS", "80")
    command = [str(Path(CONFIGS[0]).parent / a) if a.endswith(".yaml") else a for a in command]
    res = CliRunner().invoke(app, command)
    assert res.exit_code == 0, res.output
    assert max(cell_len(line) for line in res.stdout.splitlines()) <= 80
    assert "…" not in res.stdout


def test_bullet_lines_end_where_their_words_end() -> None:
    """print_bullets: rich pads a grid's cells to the column width; no bullet line (first,
    wrapped or short) may end in blanks, and the words and the hanging indent survive."""
    from vehstab.output.console import print_bullets, table_console

    out = io.StringIO()
    long = "the depth loop's integrator pair is lightly damped " * 3
    print_bullets(table_console(out, 50), "cruise-1.0", ["short", long.strip(), "±5° of pitch"])
    lines = out.getvalue().split("\n")
    assert lines[-1] == "" and lines[0] == "cruise-1.0"
    body = lines[1:-1]
    assert len(body) >= 5                                   # the long item wrapped
    assert [line for line in body if line != line.rstrip()] == []
    assert body[0] == "  • short" and body[-1] == "  • ±5° of pitch"
    assert all(line.startswith(("  • ", "    ")) for line in body)
    assert _squash(" ".join(line[4:] for line in body[1:-1])) == _squash(long.strip())


@pytest.mark.slow
def test_analyze_tables_have_no_trailing_blanks() -> None:
    """No line of the analyze table of any shipped config ends in a blank: not the notes'
    bullets, nor a table's title (rich pads it to the table's width), nor the wrapped
    tolerances line (the path users see, and the text a diff or a golden file holds)."""
    seen = 0
    for config in CONFIGS:
        out = io.StringIO()
        write_table(_document(config), out)
        lines = out.getvalue().split("\n")
        seen += len([line for line in lines if line.startswith(("  • ", "    "))])
        assert [line for line in lines if line.endswith(" ")] == [], config.name
    assert seen > 20                 # the configs' notes, margins and closed-loop modes are bullets


def test_trimmed_lines_drop_only_the_blanks_that_end_a_line() -> None:
    from vehstab.output.console import _TrimmedLines

    out = io.StringIO()
    stream = _TrimmedLines(out)
    for piece in ("title   ", "\nab  ", "cd   ", "\n", "  x  y  \n\n", "end  "):
        stream.write(piece)
    assert out.getvalue() == "title\nab  cd\n  x  y\n\nend"
