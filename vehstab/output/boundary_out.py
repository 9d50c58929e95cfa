"""Writers for ``vehstab boundary``: the JSON document, CSV rows and a rich table."""

from __future__ import annotations

import csv
import json
from typing import Any


def boundary_document(cfg: Any, motion: Any, param: Any, lo: float, hi: float, over: Any, rows: list, rtol: float,
              samples: int, layer: str | None = None) -> dict[str, Any]:
    """The boundary document; ``layer`` ("ideal" or "dissipative") is recorded only for a
    vehicle with hydrodynamics, so that ideal-fluid documents stay as they were."""
    from vehstab.version import __version__
    from vehstab.report.result import SCHEMA_VERSION, finite_or_none

    from vehstab.stability.results import ERROR_FIXES, ERROR_LABELS

    lists = [[t.to_dict() for t in row] for row in rows]
    notes = []
    for code, fix in ERROR_FIXES.items():
        label = ERROR_LABELS[code]
        sides = [(t.value, side) for row in rows for t in row for side, err in (("below", t.below_error),
                                                                               ("above", t.above_error)) if err == label]
        if len(sides) == 1:
            notes.append(f"{label} with {param.name} {sides[0][1]} {sides[0][0]:.4g} {param.unit}, so no verdict "
                         f"there; fix: {fix}")
        elif sides:
            notes.append(f"{label} on one side of {len(sides)} thresholds, so no verdict there; fix: {fix}")
    if not any(lists):
        what = "verdict" if layer is None else f"{layer} verdict"
        notes.append(f"no {what} change of {param.name} in [{lo:g}, {hi:g}] {param.unit}"
                     + (f" at any {over.name} on the grid" if over else ""))
    doc = {
        "schema_version": SCHEMA_VERSION, "vehstab_version": __version__, "source": cfg.source,
        "vehicle": cfg.vehicle.name, "equilibrium": motion.name, "family": motion.family,
        "parameter": {"name": param.name, "unit": param.unit, "within": [lo, hi]},
        "over": None if over is None else {"name": over.name, "unit": over.parameter.unit,
                                           "values": over.values.tolist()},
        "settings": {"rtol": rtol, "samples": samples},
        "thresholds": lists if over is not None else lists[0],
        "notes": notes,
    }
    if layer is not None:
        doc = {**{k: v for k, v in doc.items() if k != "thresholds" and k != "notes"}, "layer": layer,
               "thresholds": doc["thresholds"], "notes": notes}
    return finite_or_none(doc)


def side_label(threshold: dict[str, Any], side: str) -> str:
    """The verdict on ``side`` ("below" or "above") of a threshold, or why there is none."""
    return threshold[side] or threshold.get(f"{side}_error") or "no equilibrium"


def write_csv(doc: dict[str, Any], stream: Any) -> None:
    fields = ["value", "below", "above", "closed_form", "difference", "theorem", "condition", "method",
              "below_error", "above_error", "mechanism"]
    over = doc["over"]
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(([over["name"]] if over else []) + fields)
    rows = zip(over["values"], doc["thresholds"]) if over else [(None, doc["thresholds"])]
    for q, thresholds in rows:
        for t in thresholds:
            writer.writerow(([q] if over else []) + ["" if t[f] is None else t[f] for f in fields])


def write_table(doc: dict[str, Any], stream: Any) -> None:
    from rich.table import Table

    from vehstab.output.console import console_width, table_console
    from vehstab.output.table import VERDICT_STYLE

    p = doc["parameter"]
    console = table_console(stream, console_width(stream))
    title = (f"{doc['vehicle'] or 'vehicle'} / {doc['equilibrium']}: thresholds of {p['name']} ({p['unit']}) "
             f"in [{p['within'][0]:g}, {p['within'][1]:g}]")
    if "layer" in doc:
        title += f", {doc['layer']} verdict"
    t = Table(title=title, title_justify="left")
    over = doc["over"]
    if over:
        t.add_column(f"{over['name']} ({over['unit']})", justify="right")
    for col in ("threshold", "below → above", "closed form", "difference", "condition", "mechanism"):
        t.add_column(col, justify="right" if col in ("threshold", "closed form", "difference") else "left")
    rows = list(zip(over["values"], doc["thresholds"]) if over else [(None, doc["thresholds"])])
    # The mechanism is the ideal fluid's (how a Hamiltonian spectrum leaves the axis): the
    # dissipative layer has none, and its table keeps its columns.
    show_mechanism = any(th.get("mechanism") for _, ths in rows for th in ths)
    if not show_mechanism:
        t.columns.pop()
    for q, thresholds in rows:
        for th in thresholds:
            below = f"[{VERDICT_STYLE.get(th['below'], 'red')}]{side_label(th, 'below')}[/]"
            above = f"[{VERDICT_STYLE.get(th['above'], 'red')}]{side_label(th, 'above')}[/]"
            cells = [f"{th['value']:.10g}", f"{below} → {above}",
                     "—" if th["closed_form"] is None else f"{th['closed_form']:.10g}",
                     "—" if th["difference"] is None else f"{th['difference']:.2e}",
                     th["condition"] or "—"] + ([mechanism_text(th)] if show_mechanism else [])
            t.add_row(*([f"{q:g}"] if over else []), *cells)
    console.print(t)
    for note in doc["notes"]:
        console.print(f"note: {note}")


def mechanism_text(th: dict[str, Any]) -> str:
    """e.g. 'hamiltonian_hopf: surge-sway(−) × roll-pitch(+) at 28.9 rad/s'."""
    name = th.get("mechanism")
    if not name:
        return "—"
    sign = {1: "+", -1: "−"}
    modes = " × ".join(f"{m['label']}({sign.get(m['energy_sign'], '·')})" for m in th.get("colliding_modes") or [])
    if name == "hamiltonian_hopf":
        return f"{name}: {modes} at {th['collision_frequency']:.4g} rad/s"
    return f"{name}: {modes}" if modes else name


def write_json(doc: dict[str, Any], stream: Any) -> None:
    stream.write(json.dumps(doc, indent=2, allow_nan=False) + "\n")


WRITERS = {"table": write_table, "csv": write_csv, "json": write_json}


# --- every equilibrium of a config (boundary without --equilibrium) ---------------------

def boundaries_document(docs: list[dict[str, Any]]) -> dict[str, Any]:
    """One document for several equilibria: the shared header, then each equilibrium's
    boundary document (as for one) under "boundaries"."""
    head = {k: docs[0][k] for k in ("schema_version", "vehstab_version", "source", "vehicle")}
    return {**head, "boundaries": docs}


def write_json_multi(docs: list[dict[str, Any]], stream: Any) -> None:
    write_json(boundaries_document(docs), stream)


def write_csv_multi(docs: list[dict[str, Any]], stream: Any) -> None:
    """The CSV of each equilibrium, with an "equilibrium" column first and one header."""
    import io

    for i, doc in enumerate(docs):
        buffer = io.StringIO()
        write_csv(doc, buffer)
        lines = buffer.getvalue().splitlines()
        if i == 0:
            stream.write("equilibrium," + lines[0] + "\n")
        for line in lines[1:]:
            stream.write(f"{doc['equilibrium']},{line}\n")


def write_table_multi(docs: list[dict[str, Any]], stream: Any) -> None:
    for doc in docs:
        write_table(doc, stream)


MULTI_WRITERS = {"table": write_table_multi, "csv": write_csv_multi, "json": write_json_multi}
