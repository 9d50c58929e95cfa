"""``vehstab loops``: the JSON document of the loops' frequency responses and the table of
their marks (docs/json.md, "vehstab loops"; docs/autopilot.md, "Frequency responses").

Every mark is a number ``analyze`` reports (``pipeline.loops.LoopMarks``); what this module
adds is where it sits on the curves: arg L at a gain crossover (= phase margin - 180 deg),
|L| at a phase crossing (= -20 log10 of the gain factor), and the disk of the disk margin
(``frequency.disk_exclusion``).
"""

from __future__ import annotations

import math
from typing import IO, Any, Sequence

import numpy as np

from vehstab.output.json_out import write_json
from vehstab.report.numbers import finite_or_none
from vehstab.stability.closed_loop.frequency import disk_diameter, disk_exclusion
from vehstab.version import __version__

LOOPS_SCHEMA_VERSION = 1


def _num(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def _db(factor: float) -> float | None:
    return 20.0 * math.log10(factor) if factor is not None and math.isfinite(factor) and factor > 0 else None


def marks_dict(r: Any) -> dict[str, Any]:
    """The marks of one loop (``LoopFrequencyResponse``) as the JSON holds them."""
    m = r.marks
    crossovers = [{"frequency": float(w), "phase_margin": float(pm), "phase_deg": float(pm) - 180.0,
                   "magnitude_db": 0.0} for w, pm in zip(m.crossovers, m.phase_margins)]
    crossings = []
    for side, factor, w in (("lower", m.gain_lower, m.gain_frequencies[0]), ("upper", m.gain_upper, m.gain_frequencies[1])):
        if math.isfinite(factor):
            crossings.append({"side": side, "frequency": float(w), "gain_factor": float(factor),
                              "gain_margin_db": _db(factor), "magnitude_db": -_db(factor), "phase_deg": -180.0})
    centre, radius, inside = disk_exclusion(np.array(m.disk_alpha))
    left, right = disk_diameter(np.array(m.disk_alpha))
    disk = {"alpha": _num(m.disk_alpha), "gain": [_num(g) for g in m.disk_gain], "phase": _num(m.disk_phase),
            "centre": _num(float(centre)), "radius": _num(float(radius)),
            "diameter": [_num(float(left)), _num(float(right))],
            "excluded": None if not math.isfinite(m.disk_alpha) else ("inside" if bool(inside) else "outside")}
    at = [c["frequency"] for c in crossovers if c["phase_margin"] == m.phase_margin]
    return {"gain_crossovers": crossovers, "phase_crossings": crossings, "phase_margin": _num(m.phase_margin),
            "phase_margin_frequency": at[0] if at else None, "delay_margin": _num(m.delay_margin),
            "disk_margin": disk}


def loop_dict(r: Any) -> dict[str, Any]:
    """One loop: the grid (rad/s), L as real and imaginary parts and as dB and unwrapped
    degrees, |S| and |T| in dB, and the marks."""
    resp = r.response
    anchor = r.marks.crossovers[0] if len(r.marks.crossovers) else None
    with np.errstate(divide="ignore"):
        s_db = 20.0 * np.log10(np.abs(resp.sensitivity))
        t_db = 20.0 * np.log10(np.abs(resp.complementary))
    return {"loop": r.loop, "equilibrium": r.equilibrium, "frequency": resp.frequency.tolist(),
            "L": {"real": resp.loop.real.tolist(), "imag": resp.loop.imag.tolist(),
                  "magnitude_db": resp.magnitude_db.tolist(), "phase_deg": resp.phase_deg(anchor).tolist()},
            "S": {"magnitude_db": s_db.tolist()}, "T": {"magnitude_db": t_db.tolist()},
            "marks": marks_dict(r)}


def loops_document(responses: Sequence[Any], source: str | None, equilibrium: str) -> dict[str, Any]:
    return finite_or_none({"schema_version": LOOPS_SCHEMA_VERSION, "vehstab_version": __version__, "source": source,
                           "equilibrium": equilibrium, "loops": [loop_dict(r) for r in responses]})


def write_loops_json(document: dict[str, Any], stream: IO[str]) -> None:
    write_json(document, stream)


def _f(x: float | None, spec: str = ".4g") -> str:
    return "—" if x is None else format(x, spec).replace("-", "−")


def mark_rows(document: dict[str, Any]) -> list[list[str]]:
    """Rows of the marks table: loop, mark, frequency, where the curve is, the margin."""
    rows = []
    for loop in document["loops"]:
        m = loop["marks"]
        name = loop["loop"]
        first = len(rows)
        for c in m["gain_crossovers"]:
            rows.append([name, "gain crossover |L| = 1", _f(c["frequency"]), f"arg L {_f(c['phase_deg'], '.4g')}°",
                         f"phase margin {_f(c['phase_margin'], '.4g')}°"])
        for c in m["phase_crossings"]:
            rows.append([name, f"phase crossing ({c['side']} gain margin)", _f(c["frequency"]),
                         f"|L| {_f(c['magnitude_db'], '+.3g')} dB",
                         f"gain ×{c['gain_factor']:.3g} ({_f(c['gain_margin_db'], '+.3g')} dB)"])
        if not m["phase_crossings"]:
            rows.append([name, "phase crossing", "—", "none", "gain margins −∞ / +∞ dB"])
        d = m["disk_margin"]
        if d["alpha"] is not None:
            low, high = d["gain"]
            rows.append([name, "disk margin", "—", f"α {d['alpha']:.3g}",
                         f"×{low:.3g} – {'∞' if high is None else f'×{high:.3g}'}, ±{d['phase']:.3g}°"])
        if m["delay_margin"] is not None:
            rows.append([name, "delay margin", "—", "", f"{m['delay_margin']:.3g} s"])
        for row in rows[first + 1:]:
            row[0] = ""                                  # the loop's name on its first row only
    return rows


MARKS_TITLE = "Loop marks (one loop broken at its command, the others closed; frequencies in rad/s)"
MARKS_COLUMNS = ("loop", "mark", "ω", "on the curve", "margin")


def write_marks_table(document: dict[str, Any], stream: IO[str]) -> None:
    """The marks of every loop, one row each (a rich table)."""
    from rich.table import Table

    from vehstab.output.console import console_width, table_console

    console = table_console(stream, console_width(stream), soft_wrap=False)
    table = Table(title=f"{MARKS_TITLE}: {document['equilibrium']}", title_justify="left")
    for k, col in enumerate(MARKS_COLUMNS):
        table.add_column(col, justify="right" if k == 2 else "left", no_wrap=True)
    for row in mark_rows(document):
        table.add_row(*row)
    console.print(table)
