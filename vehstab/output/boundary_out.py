"""Writers for ``vehstab boundary``: the JSON document, CSV rows and a rich table."""

from __future__ import annotations

import csv
import json
from typing import Any


def failed_note(failed: dict[str, Any], param: Any, over: Any = None, q: float | None = None,
                short: bool = False) -> str:
    """The sentence of a row's failed samples (``ThresholdList.failed``); ``short``: only
    where and how many (for the exit-3 line)."""
    at = "" if q is None else f" at {over.name} = {q:g}"
    first = f"{failed['first']:.6g} {param.unit}".rstrip()
    head = (f"{failed['label']} at {failed['count']:,} of {failed['samples']:,} samples of {param.name}{at}, the "
            f"first at {first}")
    return head if short else (f"{head}: no verdict there, so a change near them may be missed or misplaced; the "
                               "thresholds found elsewhere stand")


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
    for row, q in zip(rows, over.values if over is not None else [None]):
        for band in getattr(row, "end_bands", []):
            at = "" if q is None else f" at {over.name} = {q:g}"
            notes.append(f"{param.name} from {band['end']:g} to {band['to']:.4g} {param.unit}{at} is inconclusive and "
                         f"then {band['verdict']}, which is not a threshold: the growth rate is 0 at {param.name} = "
                         f"{band['end']:g}, where the model degenerates (fins, for one, give no force without flow), "
                         f"and passes its tolerance ({band['growth_tol']:.3g} 1/s) at {band['to']:.4g} {param.unit}; "
                         f"read it as {band['verdict']} from {param.name} = {band['end']:g} on")
    for row, q in zip(rows, over.values if over is not None else [None]):
        for failed in getattr(row, "failed", []):
            notes.append(failed_note(failed, param, over, q))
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

    from vehstab.output.console import column_extents, console_width, print_bullets, table_console, words
    from vehstab.output.table import VERDICT_STYLE

    p = doc["parameter"]
    console = table_console(stream, console_width(stream))
    title = (f"{doc['vehicle'] or 'vehicle'} / {doc['equilibrium']}: thresholds of {p['name']} ({p['unit']}) "
             f"in [{p['within'][0]:g}, {p['within'][1]:g}]")
    if "layer" in doc:
        title += f", {doc['layer']} verdict"
    t = Table(title=title, title_justify="left")
    over = doc["over"]
    rows = list(zip(over["values"], doc["thresholds"]) if over else [(None, doc["thresholds"])])
    body = []
    for q, thresholds in rows:
        for th in thresholds:
            below = f"[{VERDICT_STYLE.get(th['below'], 'red')}]{side_label(th, 'below')}[/]"
            above = f"[{VERDICT_STYLE.get(th['above'], 'red')}]{side_label(th, 'above')}[/]"
            body.append({"q": "" if q is None else f"{q:g}", "threshold": f"{th['value']:.10g}", "below → above": f"{below} → {above}",
                         "closed form": "—" if th["closed_form"] is None else f"{th['closed_form']:.10g}",
                         "difference": "—" if th["difference"] is None else f"{th['difference']:.2e}",
                         "condition": th["condition"] or "—", "mechanism": mechanism_text(th)})
    # A column that is "—" in every row says nothing (no closed form, no mechanism): left out,
    # so that the threshold and its verdicts keep their width on a narrow terminal.
    columns = ["threshold", "below → above"] + [c for c in ("closed form", "difference", "condition", "mechanism")
                                                  if any(row[c] != "—" for row in body)]
    names = (["q"] if over else []) + columns
    headers = {"q": f"{over['name']} ({over['unit']})" if over else "", **{c: c for c in columns}}
    spelled = words(console)
    extents = column_extents([(spelled(headers[n]), n not in NUMBER_COLUMNS) for n in names],
                             [[spelled(row[n]) for n in names] for row in body])
    if sum(lo for lo, _ in extents) + 3 * len(extents) + 1 > console.width:
        # Too narrow for the table without cutting a number or a verdict: a block per threshold.
        console.print(title)
        for row in body:
            head = (f"{over['name']} = {row['q']}: " if over else "") + f"threshold {row['threshold']}"
            print_bullets(console, head, [f"{c}: {row[c]}" for c in columns[1:]])
    else:
        if over:
            t.add_column(headers["q"], justify="right", no_wrap=True)
        verdict_words = max(lo for (lo, _), n in zip(extents, names) if n == "below → above")
        for col in columns:
            numeric = col in NUMBER_COLUMNS
            t.add_column(col, justify="right" if numeric else "left", no_wrap=numeric,
                         min_width=verdict_words if col == "below → above" else None)
        for row in body:
            t.add_row(*([row["q"]] if over else []), *(row[c] for c in columns))
        console.print(t)
    for note in doc["notes"]:
        console.print(f"note: {note}")


# The boundary table's columns that hold one number each, never wrapped.
NUMBER_COLUMNS = ("q", "threshold", "closed form", "difference")


def mechanism_text(th: dict[str, Any]) -> str:
    """e.g. 'hamiltonian_hopf: surge-sway(−) × roll-pitch(+) at 28.9 rad/s', or a forced
    spectrum's 'hopf: int_psi (rudder loop) at 0.1005 rad/s' (the closed loop names the loop
    that carries the mode)."""
    name = th.get("mechanism")
    if not name:
        return "—"
    sign = {1: "+", -1: "−"}
    if name in ("hopf", "divergence"):
        modes = " × ".join(m["label"] + (f" ({m['loop']} loop)" if m.get("loop") else "")
                           for m in th.get("colliding_modes") or [])
        at = f" at {th['collision_frequency']:.4g} rad/s" if name == "hopf" else ""
        return f"{name}: {modes}{at}" if modes else f"{name}{at}"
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
