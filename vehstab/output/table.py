"""Human-readable tables (rich) for ``vehstab analyze``."""

from __future__ import annotations

from typing import IO, Any

from rich.console import Console
from rich.table import Table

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


def _theorem(th: dict[str, Any] | None) -> str:
    if th is None:
        return "—"
    short = th["id"].replace("leonard1997-theorem", "Thm ")
    mark = "agrees" if th["agrees"] else "DIFFERS"
    return f"{short}: {th['verdict']} ({mark})"


def results_table(results: list[dict[str, Any]]) -> Table:
    t = Table(title="Steady motions", title_justify="left", show_lines=True)
    for col, kw in [("motion", {}), ("verdict", {}), ("growth\n1/s", {"justify": "right"}),
                    ("E–C margin", {"justify": "right"}), ("closed form", {}), ("why", {"ratio": 1})]:
        t.add_column(col, **kw)
    for r in results:
        verdict = r["verdict"] or "error"
        # For an unstable motion the spectrum is the evidence; the failed certificate is noise.
        notes = ([] if verdict == "unstable" else [r["energy_casimir"]["note"]]) + r["notes"]
        growth = r["growth_rate"]
        if growth is not None and growth <= r.get("growth_tol", 0.0):
            growth_text = "≈0"
        else:
            growth_text = _num(growth, ".3g")
        margin = r["energy_casimir"]["margin"]
        margin_text = "∞" if margin is None and r["energy_casimir"]["certified"] else _num(margin, ".3g")
        t.add_row(f"[bold]{r['name']}[/bold]\n{_motion(r)}\n{r['model']}",
                  f"[{VERDICT_STYLE.get(r['verdict'], 'red')}]{verdict}[/]",
                  growth_text, margin_text,
                  _theorem(r["theorem"]), "\n".join(f"• {n}" for n in notes))
    return t


def write_table(document: dict[str, Any], stream: IO[str]) -> None:
    """Render the analysis document as rich tables on ``stream``."""
    console = Console(file=stream, highlight=False, soft_wrap=False,
                      width=None if stream.isatty() else 160)
    console.print(vehicle_table(document["vehicle"]))
    for note in document.get("notes", []):
        console.print(f"[dim]note: {note}[/dim]")
    console.print(results_table(document["results"]))
    tol = ", ".join(f"{k}={v:g}" for k, v in document["tolerances"].items())
    console.print(f"[dim]tolerances: {tol}[/dim]")
