"""The "Loop margins" table of ``vehstab analyze`` (docs/autopilot.md).

One unit style throughout: gain margins in dB (20 log10 of the factor k), phases in °,
times in s, frequencies in rad/s.  ±∞ dB says that the loop keeps its stability for every
factor down to 10^-6 (or up to 10^6), the whole range the margins kernel searches.  Where
the one table does not fit the terminal, the disk margins go to a second table under it;
where even that does not fit, one line per loop.
"""

from __future__ import annotations

import math
from typing import Any

from rich.console import Console
from rich.measure import Measurement
from rich.table import Table

from vehstab.output.console import print_bullets, spell

MARGINS_TITLE = "Loop margins (one loop broken at its actuator, the others closed)"
DISK_TITLE = "Disk margins (the gain and phase the loop tolerates together)"
LOOP_COLUMNS = ("motion", "loop", "gain margin dB\ndown / up", "phase margin", "delay margin")
DISK_COLUMNS = ("disk α", "disk gain", "disk phase")
REQUIREMENT_COLUMN = ("requirements",)       # only where the config states control.requirements


def _db(x: float | None, sign: str) -> str:
    """A gain factor in dB: '−23.5'; ``sign``∞ where the loop has no margin that way."""
    if x is None:
        return f"{sign}∞"
    return f"{20 * math.log10(x):+.1f}".replace("-", "−") if x > 0 else f"×{x:.3g}"


def _loop_cells(m: dict[str, Any]) -> list[str]:
    """gain margin, phase margin (at its frequency), delay margin of one loop; "—" all
    through where the loop has none (the closed loop is not asymptotically stable)."""
    if m["phase_margin"] is None and m["gain_margin"]["lower"] is None and m["gain_margin"]["upper"] is None:
        return ["—", "—", "—"]
    pm, at = m["phase_margin"], m.get("phase_margin_frequency")
    phase = "no crossover" if pm is None else f"{pm:.3g}°" + ("" if at is None else f" at {at:.4g} rad/s")
    return [f"{_db(m['gain_margin']['lower'], '−')} / {_db(m['gain_margin']['upper'], '+')}", phase,
            "—" if m["delay_margin"] is None else f"{m['delay_margin']:.3g} s"]


def _disk_cells(m: dict[str, Any]) -> list[str]:
    disk = m["disk_margin"]
    if disk["alpha"] is None:
        return ["—", "—", "—"]
    low, high = disk["gain"]
    gain = f"×{low:.3g} – {'∞' if high is None else f'×{high:.3g}'}"
    return [f"{disk['alpha']:.3g}", gain, "—" if disk["phase"] is None else f"±{disk['phase']:.3g}°"]


REQUIREMENT_SHORT = {"gain_margin_db": ("GM", " dB"), "phase_margin_deg": ("PM", "°"), "delay_margin_s": ("delay", " s"),
                     "disk_alpha": ("α", ""), "min_decay_rate": ("decay", " 1/s")}


def _requirement_cell(checks: list[dict[str, Any]]) -> str:
    """"pass", or "fail" and each failed requirement: "fail: PM 40.1° < 45°"."""
    failed = [c for c in checks if not c["passed"]]
    if not checks:
        return "—"
    if not failed:
        return "pass"
    parts = []
    for c in failed:
        name, unit = REQUIREMENT_SHORT[c["quantity"]]
        name = name if c["loop"] is not None else f"closed-loop {name}"
        actual = "undefined" if c["actual"] is None else f"{c['actual']:.3g}{unit}"
        parts.append(f"{name} " + f"{actual} < {c['required']:g}{unit}".replace("-", "−"))
    return "fail: " + ", ".join(parts)


def _rows(results: list[dict[str, Any]]) -> list[tuple[str, dict[str, Any]]]:
    """(motion name on its first row, the loop's margins with its requirements under
    ``_requirements``: its own, and the whole closed loop's on the motion's first row)."""
    rows = []
    for r in results:
        block = r.get("closed_loop") or {}
        loops = block.get("margins") or []
        checks = block.get("requirements")
        for k, m in enumerate(loops):
            if checks is not None:
                own = [c for c in checks if c["loop"] == m["actuator"] or (k == 0 and c["loop"] is None)]
                m = {**m, "_requirements": own}
            rows.append((r["name"] if k == 0 else "", m))
    return rows


def _table(title: str, columns: tuple[str, ...], body: list[list[str]]) -> Table:
    t = Table(title=title, title_justify="left")
    for c, col in enumerate(columns):
        t.add_column(col, justify="left" if c < 2 else "right", no_wrap=True)
    for cells in body:
        t.add_row(*cells)
    return t


def _fits(console: Console, table: Table) -> bool:
    spell(console, table)
    return Measurement.get(console, console.options.update(max_width=10_000), table).maximum <= console.width


def print_margins(console: Console, results: list[dict[str, Any]]) -> None:
    """The loop-at-a-time margins of an autopilot's loops, where the closed loop is
    asymptotically stable: one table where it fits, else the loop and the disk margins in
    two, else one line per loop."""
    rows = _rows(results)
    if not rows:
        return
    required = any("_requirements" in m for _, m in rows)
    columns = LOOP_COLUMNS + (REQUIREMENT_COLUMN if required else ())
    loops = [[name, m["actuator"], *_loop_cells(m)] + ([_requirement_cell(m.get("_requirements", []))] if required else [])
             for name, m in rows]
    disks = [[name, m["actuator"], *_disk_cells(m)] for name, m in rows]
    tail = len(REQUIREMENT_COLUMN) if required else 0                # the requirements last in one table
    whole = _table(MARGINS_TITLE, LOOP_COLUMNS + DISK_COLUMNS + columns[len(LOOP_COLUMNS):],
                   [a[:len(a) - tail] + b[2:] + a[len(a) - tail:] for a, b in zip(loops, disks)])
    if _fits(console, whole):
        console.print(whole)
        return
    split = [_table(MARGINS_TITLE, columns, loops), _table(DISK_TITLE, LOOP_COLUMNS[:2] + DISK_COLUMNS, disks)]
    if all(_fits(console, t) for t in split):
        for t in split:
            console.print(t)
        return
    console.print(MARGINS_TITLE)
    headers = [h.replace("\n", " ") for h in columns[2:] + DISK_COLUMNS]
    motion = ""
    for loop, disk in zip(loops, disks):
        motion = loop[0] or motion
        text = ", ".join(f"{k} {v}" for k, v in zip(headers, loop[2:] + disk[2:]) if v != "—")
        print_bullets(console, f"{motion} / {loop[1]}", [text or "no margins (not asymptotically stable)"])
