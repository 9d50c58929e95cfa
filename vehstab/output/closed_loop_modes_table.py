"""The "Closed-loop modes" block of ``vehstab analyze`` (docs/autopilot.md, "Closed-loop
modes"): the slowest modes of each forced closed loop, named, with their damping, period,
time constant and the loop that carries them.  One table where it fits the terminal, else
one line per mode; ``closed_loop.modes`` in JSON lists every mode."""

from __future__ import annotations

from typing import Any

from rich.console import Console
from rich.measure import Measurement
from rich.table import Table

from vehstab.output.console import print_bullets, spell

MODES_SHOWN = 3
TITLE = (f"Closed-loop modes (the {MODES_SHOWN} slowest of each motion; λ in 1/s, period and time constant τ "
         "in s; JSON lists all)")
COLUMNS = ("motion", "mode", "loop", "λ", "ζ", "period", "τ")


def seconds(x: float | None) -> str:
    """A time in s: whole seconds from 100 s up (no exponent), else 3 digits."""
    return "—" if x is None else f"{x:.0f}" if x >= 100 else f"{x:.3g}"


def eigenvalue_text(mode: dict[str, Any]) -> str:
    re, im = mode["eigenvalue"]
    sign = "−" if re < 0 else ""
    return f"{sign}{abs(re):.3g}±{im:.3g}i" if mode["kind"] == "pair" else f"{sign}{abs(re):.3g}"


def mode_cells(mode: dict[str, Any]) -> list[str]:
    """name, loop, eigenvalue, damping ratio, period (s), time constant (s)."""
    zeta = mode["damping_ratio"]
    return [mode["name"] or "(defective)", mode["loop"] or "—", eigenvalue_text(mode), "—" if zeta is None else f"{zeta:.2g}",
            seconds(mode["period"]), seconds(mode["time_constant"])]


def _rows(results: list[dict[str, Any]]) -> list[list[str]]:
    rows = []
    for r in results:
        modes = (r.get("closed_loop") or {}).get("modes") or []
        if not modes or "damping_ratio" not in modes[0]:        # a conservative loop lists Krein modes
            continue
        rows += [[r["name"] if k == 0 else "", *mode_cells(m)] for k, m in enumerate(modes[:MODES_SHOWN])]
    return rows


def print_closed_loop_modes(console: Console, results: list[dict[str, Any]]) -> None:
    """The block, as a table where it fits ``console``'s width, else one line per mode."""
    rows = _rows(results)
    if not rows:
        return
    t = Table(title=TITLE, title_justify="left")
    for c, col in enumerate(COLUMNS):
        t.add_column(col, justify="right" if c >= 3 else "left", no_wrap=True)
    for row in rows:
        t.add_row(*row)
    spell(console, t)
    if Measurement.get(console, console.options.update(max_width=10_000), t).maximum <= console.width:
        console.print(t)
        return
    console.print(TITLE)
    motion, lines = "", {}
    for row in rows:
        motion = row[0] or motion
        name, loop, lam, zeta, period, tau = row[1:]
        parts = [f"λ {lam} 1/s", f"ζ {zeta}"] + ([f"period {period} s"] if period != "—" else []) + \
            ([f"τ {tau} s"] if tau != "—" else []) + ([f"{loop} loop"] if loop != "—" else ["no loop"])
        lines.setdefault(motion, []).append(f"{name}: " + ", ".join(parts))
    for motion, items in lines.items():
        print_bullets(console, motion, items)
