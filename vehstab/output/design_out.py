"""Writers for ``vehstab design``: the config with its gains replaced (YAML), and the JSON
document of the design (docs/json.md, "design").

The YAML is the input text with one block replaced: ``control.gains`` (or
``control.schedule``) by the design's, everything else (comments, layout, key order)
byte for byte as it was.  The block is found by PyYAML's node positions, so no
comment-keeping YAML library is needed; a ``control`` written in flow style
(``control: {...}``) has no block to replace, and the whole config is then written anew
by PyYAML, without its comments (``splice_control`` says so).
"""

from __future__ import annotations

import json
from typing import IO, Any

import yaml

from vehstab.report.numbers import finite_or_none
from vehstab.version import __version__

SCHEMA_VERSION = 1
REPLACED_KEYS = ("gains", "schedule")


def _number(x: float) -> str:
    """A float as YAML 1.1 reads it back as a float (PyYAML needs 1.0e-05, not 1e-05)."""
    text = repr(float(x))
    mantissa, e, exponent = text.partition("e")
    return f"{mantissa}.0e{exponent}" if e and "." not in mantissa else text


def gains_block(gains: dict[str, dict[str, float]], indent: str) -> str:
    """``gains:`` with one flow mapping per actuator, as the shipped configs write them."""
    lines = [f"{indent}gains:"]
    for actuator, row in gains.items():
        inner = ", ".join(f"{signal}: {_number(value)}" for signal, value in row.items())
        lines.append(f"{indent}  {actuator}: {{{inner}}}")
    return "\n".join(lines)


def schedule_block(speeds: list[float], gains: dict[str, dict[str, list[float]]], indent: str) -> str:
    """``schedule:`` with its speeds and, per actuator and signal, one gain per speed."""
    lines = [f"{indent}schedule:", f"{indent}  speed: [{', '.join(_number(u) for u in speeds)}]", f"{indent}  gains:"]
    for actuator, row in gains.items():
        lines.append(f"{indent}    {actuator}:")
        for signal, values in row.items():
            lines.append(f"{indent}      {signal}: [{', '.join(_number(v) for v in values)}]")
    return "\n".join(lines)


def _key_node(mapping: yaml.MappingNode, key: str) -> tuple[yaml.Node, yaml.Node] | None:
    for k, v in mapping.value:
        if isinstance(k, yaml.ScalarNode) and k.value == key:
            return k, v
    return None


def _content_end(text: str, start: int, end: int) -> int:
    """The end of the last line in text[start:end] that holds more than a comment."""
    lines = text[start:end].split("\n")
    offset, last = start, start
    for line in lines:
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            last = offset + len(line)
        offset += len(line) + 1
    return last


def splice_control(text: str, block: str) -> tuple[str, bool]:
    """``text`` with its ``control.gains`` and ``control.schedule`` replaced by ``block``
    (built by ``gains_block`` or ``schedule_block`` at the control mapping's indentation,
    given as "{indent}"); and whether the layout was kept (False: written anew)."""
    root = yaml.compose(text, Loader=yaml.SafeLoader)
    found = _key_node(root, "control") if isinstance(root, yaml.MappingNode) else None
    if found is None or not isinstance(found[1], yaml.MappingNode) or found[1].flow_style:
        return _rewritten(text, block), False
    control = found[1]
    indent = " " * control.start_mark.column
    block = block.replace("{indent}", indent)
    spans = []
    for key in REPLACED_KEYS:
        pair = _key_node(control, key)
        if pair is not None:
            k, v = pair
            spans.append((k.start_mark.index - k.start_mark.column, _content_end(text, v.start_mark.index,
                                                                                  v.end_mark.index)))
    if not spans:
        end = _content_end(text, control.start_mark.index, control.end_mark.index)
        return text[:end] + "\n" + block + text[end:], True
    spans.sort()
    out = text
    for start, end in reversed(spans[1:]):                            # a second block goes
        out = out[:start] + out[end + 1:]
    start, end = spans[0]
    return out[:start] + block + out[end:], True


def _rewritten(text: str, block: str) -> str:
    """The config dumped anew with the block's control key (comments are lost)."""
    tree = yaml.safe_load(text)
    new = yaml.safe_load("control:\n" + block.replace("{indent}", "  "))["control"]
    control = dict(tree.get("control") or {})
    for key in REPLACED_KEYS:
        control.pop(key, None)
    control.update(new)
    tree["control"] = control
    return yaml.safe_dump(tree, sort_keys=False, allow_unicode=True, default_flow_style=None)


def design_document(body: dict[str, Any], source: str, vehicle_name: str | None) -> dict[str, Any]:
    """The JSON document of a design (docs/json.md); non-finite numbers as null."""
    return finite_or_none({"schema_version": SCHEMA_VERSION, "vehstab_version": __version__, "source": source,
                           "vehicle": vehicle_name, **body})


def write_json(document: dict[str, Any], stream: IO[str]) -> None:
    stream.write(json.dumps(document, indent=2, allow_nan=False) + "\n")
