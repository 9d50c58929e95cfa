"""Human-readable tables (rich) for ``vehstab analyze``."""

from __future__ import annotations

from typing import IO, Any, Callable

from rich.console import Console
from rich.table import Table

from vehstab.output.console import column_extents, console_width, print_bullets, table_console, words
from vehstab.output.closed_loop_modes_table import print_closed_loop_modes
from vehstab.output.margins_table import print_margins

VERDICT_STYLE = {
    "lyapunov_stable": "bold green",
    "spectrally_stable": "yellow",
    "unstable": "bold red",
    "inconclusive": "magenta",
    None: "red",
}


def _num(x: Any, fmt: str = ".4g") -> str:
    return "—" if x is None else format(x, fmt)


def _vec(xs: Any, fmt: str = ".4g") -> str:
    return "—" if xs is None else "[" + ", ".join(_num(x, fmt) for x in xs) + "]"


def vehicle_table(v: dict[str, Any]) -> Table:
    t = Table(title=f"Vehicle: {v.get('name') or '(unnamed)'}", show_header=False, title_justify="left")
    t.add_column("quantity", style="bold")
    t.add_column("value")
    t.add_row("semiaxes a1, a2, a3", f"{_vec(v['semiaxes'])} m")
    t.add_row("fluid density, gravity", f"{_num(v['fluid_density'])} kg/m³, {_num(v['gravity'])} m/s²")
    t.add_row("mass (displaced)", f"{_num(v['mass'])} kg ({_num(v['displaced_mass'])} kg)")
    t.add_row("CG offset l, m g l", f"{_num(v['cg_offset'])} m, {_num(v['mgl'])} N m")
    t.add_row("added mass A, B, C", f"{_vec(v['added_mass'])} kg")
    t.add_row("added inertia P, Q, R", f"{_vec(v['added_inertia'])} kg m²")
    t.add_row("body inertia", f"{_vec(v['body_inertia'])} kg m²")
    t.add_row("m1, m2, m3", f"{_vec(v['mass_diag'])} kg")
    t.add_row("I1, I2, I3", f"{_vec(v['inertia_diag'])} kg m²")
    if v.get("added_mass_source") == "config":
        # Only the couplings: the diagonal is in the rows above (M_A = -SNAME coefficients).
        from vehstab.config.added_mass import coefficient_index, coefficients

        off = {k: x for k, x in coefficients(v["added_mass_matrix"]).items()
               if len(set(coefficient_index(k))) == 2}
        t.add_row("added mass from", "the config's SNAME coefficients (diagonal above)")
        t.add_row("couplings", ", ".join(f"{k} = {_num(x)}" for k, x in off.items()) or "none")
    return t


def _motion(r: dict[str, Any]) -> str:
    if r["family"] == "axial":
        return f"{r['axis']}  U={_num(r['speed'])} m/s  ω={_num(r['spin'])} rad/s"
    if r["family"] == "oblique":
        return f"oblique {r['plane']}  U={_num(r['speed'])} m/s  θ={_num(r['angle_deg'])}°  {r['branch']}"
    if "velocity" in r:
        return f"state Ω={_vec(r['omega'])} v={_vec(r['velocity'])}"
    return f"state Π={_vec(r.get('pi'))} P={_vec(r.get('p'))}"


def _theorem(th: dict[str, Any] | None, short_form: bool = False) -> str:
    """"Thm 2: unstable (agrees)"; ``short_form`` drops a verdict that agrees, which the
    verdict column already shows ("Thm 2 (agrees)")."""
    if th is None:
        return "—"
    short = th["id"].replace("leonard1997-theorem", "Thm ")
    if short_form and th["agrees"]:
        return f"{short} (agrees)"
    mark = "agrees" if th["agrees"] else "DIFFERS"
    return f"{short}: {th['verdict']} ({mark})"


NOTES_MIN_WIDTH = 48        # below this the "why" column wraps to a few words a line


DISSIPATIVE_STYLE = {"asymptotically_stable": "bold green", "unstable": "bold red", "inconclusive": "magenta",
                     None: "red"}
# (header, wraps) of every column but "why"; each further layer's verdict and growth rate
# come beside the ideal ones, only for a vehicle that has the layer.
_BASE_COLUMNS = (("motion", True), ("verdict", False), ("growth\n1/s", False), ("E–C margin", False),
                 ("closed form", True))
# result key -> (its two columns, the prefix of its notes, the label of its columns in blocks)
_LAYER_COLUMNS = {
    "dissipative": ((("with damping", False), ("damped\ngrowth 1/s", False)), "damped", ("with damping", "damped growth")),
    "closed_loop": ((("closed loop", False), ("loop\ngrowth 1/s", False)), "closed loop",
                    ("closed loop", "loop growth")),
}


def _layers(results: list[dict[str, Any]]) -> tuple[str, ...]:
    """The further layers the results have, in table order."""
    return tuple(name for name in _LAYER_COLUMNS if any(name in r for r in results))


def _columns(results: list[dict[str, Any]]) -> tuple[tuple[str, bool], ...]:
    extra = tuple(col for name in _layers(results) for col in _LAYER_COLUMNS[name][0])
    return (*_BASE_COLUMNS[:3], *extra, *_BASE_COLUMNS[3:])


def _layer_cells(d: dict[str, Any] | None) -> list[str]:
    """A further layer's verdict and growth rate, shown beside the ideal ones."""
    if d is None:
        return ["—", "—"]
    style = DISSIPATIVE_STYLE.get(d["verdict"], VERDICT_STYLE.get(d["verdict"], "red"))
    growth, tol = d["growth_rate"], d.get("growth_tol")
    near_zero = growth is not None and tol is not None and abs(growth) <= tol
    return [f"[{style}]{d['verdict'] or 'error'}[/]", "≈0" if near_zero else _num(growth, ".3g")]


def _row_cells(r: dict[str, Any], short_form: bool = False,
               layers: tuple[str, ...] = ()) -> tuple[list[str], list[str]]:
    """The cells of one motion (motion, verdict, growth, [each further layer's verdict and
    growth], margin, closed form) and its notes (a further layer's prefixed, e.g. "damped:")."""
    verdict = r["verdict"] or "error"
    # For an unstable motion the spectrum is the evidence; the failed certificate is noise.
    notes = ([] if verdict == "unstable" else [r["energy_casimir"]["note"]]) + r["notes"]
    growth = r["growth_rate"]
    if growth is not None and growth <= r.get("growth_tol", 0.0) and not r.get("conditioning"):
        growth_text = "≈0"
    else:
        growth_text = _num(growth, ".3g")
    margin = r["energy_casimir"]["margin"]
    margin_text = "∞" if margin is None and r["energy_casimir"]["certified"] else _num(margin, ".3g")
    closed = _theorem(r["theorem"], short_form)
    d = r.get("dissipative")
    if d and d["closed_form"]:
        closed += f"\nRouth–Hurwitz: {d['closed_form']['verdict']}"
    loop = r.get("closed_loop")
    if loop and loop["closed_form"]:
        form = loop["closed_form"]["verdict"]
        agrees = form == loop["verdict"]
        closed += "\nshaped Thm 2 " + ("(agrees)" if short_form and agrees
                                      else f"{form} ({'agrees' if agrees else 'DIFFERS'})")
    for name in _LAYER_COLUMNS:
        notes += [f"{_LAYER_COLUMNS[name][1]}: {n}" for n in (r[name]["notes"] if r.get(name) else [])]
    cells = [f"[bold]{r['name']}[/bold]\n{_motion(r)}\n{r['model']}",
             f"[{VERDICT_STYLE.get(r['verdict'], 'red')}]{verdict}[/]", growth_text,
             *(cell for name in layers for cell in _layer_cells(r.get(name))), margin_text, closed]
    return cells, notes


# How the steady motions are laid out, widest first (``print_results`` takes the first
# that fits): "wide", a verdict and a growth column per layer; "stacked", one column per
# layer with the growth under the verdict; "stacked-bare", the same without the closed-form
# column, whose text then leads the motion's notes.
LAYOUTS = ("wide", "stacked", "stacked-bare")


def _layout(results: list[dict[str, Any]], layout: str,
            short_form: bool = True) -> tuple[tuple[tuple[str, bool], ...], list[list[str]]]:
    """The (header, wraps) columns and the rows of cells of ``layout`` (without notes)."""
    layers = _layers(results)
    rows = [_row_cells(r, short_form, layers)[0] for r in results]
    if layout == "wide":
        return _columns(results), rows
    headers = [("motion", True), ("ideal fluid", False),
               *((_LAYER_COLUMNS[name][2][0], False) for name in layers), ("E–C\nmargin", False)]
    stacked = []
    for cells in rows:
        pairs = [cells[k:k + 2] for k in range(1, 2 + 2 * len(layers), 2)]
        stacked.append([cells[0], *(f"{v}\n{g} 1/s" if g != "—" else v for v, g in pairs), cells[-2],
                        *([cells[-1]] if layout == "stacked" else [])])
    if layout == "stacked":
        headers.append(("closed form", True))
    return tuple(headers), stacked


def results_table(results: list[dict[str, Any]], with_notes: bool = True,
                  widths: list[int] | None = None, layout: str = "wide") -> Table:
    """The steady motions as a table; ``with_notes`` adds the "why" column (without it,
    the closed-form column is in its short form, to fit an 80-column terminal).  ``layout``
    is one of ``LAYOUTS``.

    The verdict, growth and margin columns never wrap (a verdict is one word, and the
    one the user came for); the motion and closed-form columns wrap instead.
    """
    t = Table(title="Steady motions", title_justify="left", show_lines=True)
    columns, rows = _layout(results, layout, short_form=not with_notes)
    for k, (col, wraps) in enumerate(columns):
        numeric = "margin" in col or (layout == "wide" and "growth" in col)
        kw = {"no_wrap": True, **({"justify": "right"} if numeric else {})} if not wraps else {}
        t.add_column(col, **kw, **({"width": widths[k]} if widths else {}))
    if with_notes:
        t.add_column("why", ratio=1)
    layers = _layers(results)
    for r, cells in zip(results, rows):
        notes = _row_cells(r, short_form=not with_notes, layers=layers)[1]
        t.add_row(*cells, *(["\n".join(f"• {n}" for n in notes)] if with_notes else []))
    return t


def print_notes(console: Console, results: list[dict[str, Any]], closed_form: bool = False) -> None:
    """The notes of each motion under its name, as bullets with a hanging indent
    (``closed_form``: led by the closed-form check, which the table did not show)."""
    layers = _layers(results)
    for r in results:
        cells, notes = _row_cells(r, layers=layers)
        lead = [f"closed form: {' / '.join(cells[-1].splitlines())}"] if closed_form and cells[-1] != "—" else []
        print_bullets(console, r["name"], lead + notes)


def _extents(results: list[dict[str, Any]], short_form: bool = True, layout: str = "wide",
             spelled: Callable[[str], str] = str) -> list[tuple[int, int]]:
    """``console.column_extents`` of ``results_table(with_notes=False, layout=layout)``, its
    text ``spelled`` as the console will print it."""
    columns, rows = _layout(results, layout, short_form)
    return column_extents([(spelled(h), wrap) for h, wrap in columns],
                          [[spelled(cell) for cell in cells] for cells in rows])


def _column_widths(results: list[dict[str, Any]], width: int, layout: str = "wide",
                   spelled: Callable[[str], str] = str) -> list[int] | None:
    """Widths (without padding) that fit the table in ``width`` columns and cut no word:
    each column at its narrowest, then the spare room to the wrapping columns up to their
    natural widths, smallest need first; None if no such widths exist.  (rich's own
    shrinking can cut a long word with an ellipsis.)"""
    extents = _extents(results, layout=layout, spelled=spelled)
    room = width - (3 * len(extents) + 1) - sum(lo for lo, _ in extents)
    if room < 0:
        return None
    widths = [lo for lo, _ in extents]
    for k in sorted(range(len(extents)), key=lambda k: extents[k][1] - extents[k][0]):
        grow = min(extents[k][1] - extents[k][0], room)     # the smallest need is met whole first
        widths[k] += grow
        room -= grow
    return widths


def print_results(console: Console, results: list[dict[str, Any]]) -> None:
    """The results table, with its notes in a column when that column gets at least
    NOTES_MIN_WIDTH characters, and otherwise as a list after the table, in the first of
    ``LAYOUTS`` that fits.  A terminal too narrow even for those gets one block per motion
    instead, so that no verdict or growth rate is ever cut."""
    width, spelled = console.width, words(console)
    natural = sum(hi for _, hi in _extents(results, short_form=False, spelled=spelled)) + 3 * len(_columns(results)) + 1
    if width - natural >= NOTES_MIN_WIDTH + 3:
        console.print(results_table(results))
        return
    for layout in LAYOUTS if _layers(results) else LAYOUTS[:1]:
        widths = _column_widths(results, width, layout, spelled)
        if widths is not None:
            console.print(results_table(results, with_notes=False, widths=widths, layout=layout))
            console.print("[bold]Why[/bold]")
            print_notes(console, results, closed_form=layout == "stacked-bare")
            return
    console.print("Steady motions")
    layers = _layers(results)
    keys = ("  motion", "  verdict", "  growth",
            *(f"  {label}" for name in layers for label in _LAYER_COLUMNS[name][2]), "  E–C margin",
            "  closed form")
    for r in results:
        cells, _ = _row_cells(r, short_form=True, layers=layers)
        block = Table.grid(padding=(0, 1))
        block.add_column(no_wrap=True)
        block.add_column(ratio=1)
        for key, value in zip(keys, (" ".join(cells[0].splitlines()[1:]), *cells[1:])):
            block.add_row(key, value + (" 1/s" if key.endswith("growth") else ""))
        console.print(cells[0].splitlines()[0])
        console.print(block)
    console.print("[bold]Why[/bold]")
    print_notes(console, results)


def write_table(document: dict[str, Any], stream: IO[str]) -> None:
    """Render the analysis document as rich tables on ``stream``."""
    console = table_console(stream, console_width(stream), soft_wrap=False)
    console.print(vehicle_table(document["vehicle"]))
    for note in document.get("notes", []):
        console.print(f"[dim]note: {note}[/dim]")
    print_results(console, document["results"])
    print_modes(console, document["results"])
    print_closed_loop_modes(console, document["results"])
    print_margins(console, document["results"])
    tol = ", ".join(f"{k}={v:g}" for k, v in document["tolerances"].items())
    console.print(f"[dim]tolerances: {tol}[/dim]")


def _sign(s: Any) -> str:
    return {1: "+", -1: "[bold red]−[/]", None: "·"}.get(s, "·")


def _mode_cells(r: dict[str, Any], m: dict[str, Any], k: int) -> list[str]:
    damped = (r.get("dissipation") or {"modes": [{}] * (k + 1)})["modes"][k].get("growth_per_unit_damping")
    bad = damped is not None and damped > 0 and m["label"] in r["dissipation"]["destabilised"]
    frame = (r.get("krein") or {}).get("certificate_frame")
    energy = _sign(m["energy_sign"]) + (f" ({_sign(frame['energy_signs'][k])} in frame)" if frame else "")
    damped_text = "—" if damped is None else format(damped, ".3g") + (" [bold red]destabilised[/]" if bad else "")
    return [m["label"], _num(m["frequency"]), _num(m["growth_rate"], ".3g"), m["kind"], energy, damped_text]


MODES_TITLE = "Modes (energy sign in the body frame; − marks a negative-energy mode)"


def _modes_title(results: list[dict[str, Any]]) -> str:
    """The modes table's title; it says whose modes they are when other layers are shown."""
    if any(r.get(name) for r in results for name in _LAYER_COLUMNS):
        return MODES_TITLE.replace("Modes (", "Modes of the ideal fluid (")
    return MODES_TITLE
MODE_COLUMNS = ("motion", "mode", "ω rad/s", "Re λ 1/s", "kind", "energy", "damped dRe λ/dε")


def _mode_rows(results: list[dict[str, Any]]) -> list[list[str]]:
    return [[r["name"] if k == 0 else "", *_mode_cells(r, m, k)]
            for r in results for k, m in enumerate(r.get("modes") or [])]


def modes_table(results: list[dict[str, Any]]) -> Table | None:
    """One row per mode: label, frequency, growth, kind, body-frame energy sign, and the
    first-order growth under the dissipation probe (docs/modes.md)."""
    rows = _mode_rows(results)
    if not rows:
        return None
    t = Table(title=_modes_title(results), title_justify="left")
    for c, col in enumerate(MODE_COLUMNS):
        t.add_column(col, justify="right" if c in (2, 3, 6) else "left", no_wrap=True)
    for row in rows:
        t.add_row(*row)
    return t


def print_modes(console: Console, results: list[dict[str, Any]]) -> None:
    """The modes table where it fits the console; otherwise one line per mode, so that no
    number is ever cut."""
    from rich.measure import Measurement

    table = modes_table(results)
    if table is None:
        return
    if Measurement.get(console, console.options.update(max_width=10_000), table).maximum <= console.width:
        console.print(table)
        return
    console.print(f"{_modes_title(results)}; dRe λ/dε: first-order growth under the probe damping")
    for r in results:
        lines = []
        for k, m in enumerate(r.get("modes") or []):
            label, freq, growth, kind, energy, damped = _mode_cells(r, m, k)
            # On the axis Re λ is 0 and the sign is known; off it there is a rate and no sign.
            parts = [label, f"ω {freq} rad/s"] + (
                [f"energy {energy}"] if kind == "oscillation" else [f"Re λ {growth} 1/s", kind])
            lines.append(", ".join(parts + ([] if damped == "—" else [f"dRe λ/dε {damped}"])))
        if lines:
            print_bullets(console, r["name"], lines)


