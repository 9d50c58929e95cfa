"""The ``vehstab robust`` table and JSON, from ``RobustResult.to_dict()`` (docs/json.md)."""

from __future__ import annotations

from typing import IO, Any

from vehstab.output.json_out import dumps


def _num(x: Any, fmt: str = ".4g") -> str:
    return "-" if x is None else format(x + 0.0, fmt)           # + 0.0: no "-0"


def robust_table(doc: dict[str, Any]) -> str:
    """Plain text: the box, the verdict probabilities, the worst case, the sensitivities, the outcome."""
    lines = [f"{doc['equilibrium']}: {doc['layer']} verdict over {doc['samples']['count']:,} scrambled Sobol samples "
             f"(seed {doc['samples']['seed']})"]
    if doc["samples"]["count"] != doc["samples"]["requested"]:
        lines.append(f"note: {doc['samples']['requested']:,} samples rounded up to {doc['samples']['count']:,}, "
                     "a power of 2 (Sobol points are balanced only then)")
    lines.append("")
    lines.append("uncertain parameters")
    for u in doc["uncertain"]:
        dist = (f"uniform [{u['low']:.6g}, {u['high']:.6g}]" if u["distribution"] == "uniform" else
                f"normal({u['mean']:.6g}, {u['sd']:.6g}) cut to [{u['low']:.6g}, {u['high']:.6g}]")
        lines.append(f"  {u['name']:<40} {dist} {u['unit']} (nominal {u['nominal']:.6g})")
    lines += ["", f"  {'verdict':<24}{'samples':>10}{'P':>10}   95 % interval (as if independent)"]
    for word, p in doc["probabilities"].items():
        if p["count"] or word != "error":
            lo, hi = p["interval"]
            lines.append(f"  {word:<24}{p['count']:>10,}{p['probability']:>10.4f}   [{lo:.4f}, {hi:.4f}]")
    lines.append("")
    for title, key in (("nominal", "nominal"), ("worst sample", "worst_sample"), ("worst case", "worst_case")):
        point = doc[key]
        lines.append(f"{title}: {point['verdict'] or 'error'}, growth rate {_num(point['growth_rate'])} 1/s")
        for name, value in point["parameters"].items():
            lines.append(f"  {name} = {value:.10g}")
        for loop, m in point["loops"].items():
            # a stable loop without a gain margin tolerates any gain: its margin is unbounded
            gain = "inf" if m["gain_margin_db"] is None and m["phase_margin_deg"] is not None else \
                _num(m["gain_margin_db"], ".3g")
            lines.append(f"  {loop} loop: gain margin {gain} dB, phase margin "
                         f"{_num(m['phase_margin_deg'], '.4g')} deg, disk margin {_num(m['disk_margin'], '.3g')}")
    search = doc["worst_case"]["search"]
    lines.append(f"  (local search: {search['evaluations']:,} points in {search['rounds']} rounds from the "
                 f"{search['starts']} worst samples)")
    for loop, m in doc["worst_margins"].items():
        for key, what, unit in (("gain_margin_db", "gain margin", "dB"), ("phase_margin_deg", "phase margin", "deg"),
                                ("disk_margin", "disk margin", "(alpha)")):
            entry = m[key]
            if entry["value"] is None:
                lines.append(f"smallest {what} of the {loop} loop: none in any sample (the loop has no such margin)")
                continue
            line = (f"smallest {what} of the {loop} loop: {entry['value']:.4g} {unit} in the samples (sample "
                    f"{entry['sample']})")
            found = entry["search"]
            if found is not None and found["value"] is not None:
                where = ", ".join(f"{k} = {v:.6g}" for k, v in found["parameters"].items())
                line += f", {found['value']:.4g} {unit} after the search (re-analysed), at {where}"
            lines.append(line)
    sens = doc["sensitivities"]
    lines += ["", "sensitivity of the growth rate at the nominal point (exact, from the deciding mode's eigenvectors)"]
    if sens["not_differentiated"]:
        lines.append(f"  not differentiated: {sens['not_differentiated']}")
    lines.append(f"  {'parameter':<40}{'d growth/dp':>14}{'x range (1/s)':>15}{'tornado low':>13}{'high (1/s)':>12}")
    bars = {b["parameter"]: b for b in doc["tornado"]}
    rows = {r["parameter"]: r for r in sens["parameters"]}
    for name in bars:                                   # tornado order: largest swing first
        r, b = rows[name], bars[name]
        lines.append(f"  {name:<40}{_num(r['derivative'], '.4g'):>14}{_num(r['range_effect'], '.4g'):>15}"
                     f"{_num(b['growth_rate_low'], '.4g'):>13}{_num(b['growth_rate_high'], '.4g'):>12}")
    columns = sorted({c for r in sens["parameters"] for c in r["margins"]})
    if columns:
        lines += ["", "sensitivity of the margins at the nominal point (exact: implicit differentiation of L(jw))"]
        for c in columns:
            parts = [f"{r['parameter']} {_num(r['margins'][c], '.4g')}" for r in sens["parameters"]]
            unit = "deg" if c.endswith("phase_margin") else "factor"
            lines.append(f"  d {c} ({unit} per unit): " + ", ".join(parts))
    lines += ["", doc["outcome"]]
    return "\n".join(lines) + "\n"


def write_robust(doc: dict[str, Any], form: str, stream: IO[str]) -> None:
    stream.write(dumps(doc) + "\n" if form == "json" else robust_table(doc))
