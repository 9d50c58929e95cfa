"""A ``Vehicle`` (and motions) as the config mapping that ``load_config`` reads back, and as
YAML text (``Vehicle.to_yaml``).

The mapping follows the config's rules (docs/configuration.md): names where the config names
(fins, actuators, axes, planes), ``neutral`` and ``uniform`` where the vehicle leaves mass and
inertia to them, SNAME coefficients for an added-mass matrix, and angles in degrees where the
YAML takes degrees (a fin's ``limit``: degrees when they read back to the same radians, else
the radians with their unit, ``0.5235987755982989rad``).  Floats are written exactly (repr).

Pure Python and numpy: the YAML is emitted here (block mappings, flow lists and JSON strings,
all valid YAML 1.1), so that the core needs no YAML library.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from typing import Any, Sequence

import numpy as np

from vehstab.physics.motion_names import AXIS_NAMES, PLANE_NAMES
from vehstab.physics.forces import FORCE_NAMES, VELOCITY_NAMES

_COEFFICIENTS = tuple(f"{f}_{v}dot" for f in "".join(FORCE_NAMES) for v in "".join(VELOCITY_NAMES))


RADIAN_LOOKING_DEG = math.pi / 2   # the config refuses a bare fin limit this small (it reads as radians)


def fin_limit_value(limit: float) -> float | str:
    """A fin's limit (rad) as the YAML writes it: degrees (12 digits, or repr) when they read
    back to the same radians, with their unit (``1.5deg``) where a bare number would read as
    radians; else the radians with their unit."""
    for degrees in (float(f"{math.degrees(limit):.12g}"), math.degrees(limit)):
        if degrees > RADIAN_LOOKING_DEG and math.radians(degrees) == limit:
            return degrees
        if degrees <= RADIAN_LOOKING_DEG and degrees * (math.pi / 180.0) == limit:
            return f"{degrees!r}deg"
    return f"{limit!r}rad"


def control_document(control: Any, hydro: Any) -> dict[str, Any]:
    """A ``Control`` as the config's ``control`` mapping (``parse_control`` reads it back)."""
    doc: dict[str, Any] = {}
    if control.shaping is not None:
        s = control.shaping
        doc["shaping"] = {"kinetic": np.asarray(s.kinetic, dtype=float).tolist(),
                          "potential": {"linear": np.asarray(s.linear, dtype=float).tolist(),
                                        "quadratic": np.asarray(s.quadratic, dtype=float).tolist()}}
    if control.actuators:
        doc["actuators"] = []
        for a in control.actuators:
            entry: dict[str, Any] = {"name": a.name}
            if a.fin is not None:
                entry["fin"] = hydro.fins[a.fin].name
            else:
                entry["torque"] = np.asarray(a.torque, dtype=float).tolist()
            if a.limit is not None:
                entry["limit"] = fin_limit_value(float(a.limit)) if a.fin is not None else float(a.limit)
            if a.servo is not None:
                entry["servo"] = {"bandwidth": float(a.servo.bandwidth)}
                if a.servo.damping is not None:
                    entry["servo"]["damping"] = float(a.servo.damping)
            if a.delayed:
                entry["delay"] = float(a.delay)
            if a.rate_limit is not None:
                # deg/s, a bare number (a rate is not an angle: no unit rule applies)
                entry["rate_limit"] = (float(f"{math.degrees(float(a.rate_limit)):.12g}") if a.fin is not None
                                       else float(a.rate_limit))
            doc["actuators"].append(entry)
    if control.gains:
        doc["gains"] = {}
        for g in control.gains:
            doc["gains"].setdefault(control.actuators[g.actuator].name, {})[g.signal] = float(g.value)
    if control.schedule is not None:
        gains: dict[str, dict[str, list[float]]] = {}
        for g in control.schedule.gains:
            gains.setdefault(control.actuators[g.actuator].name, {})[g.signal] = [float(x) for x in g.values]
        doc["schedule"] = {"speed": list(control.schedule.speed), "gains": gains}
    if control.requirements:
        doc["requirements"] = {}
        for r in control.requirements:
            doc["requirements"].setdefault(r.loop, {})[r.quantity] = float(r.value)
    return doc


def hydrodynamics_document(hydro: Any) -> dict[str, Any]:
    """A ``Hydrodynamics`` as the config's ``hydrodynamics`` mapping."""
    return {"derivatives": {d.name: float(d.value) for d in hydro.derivatives},
            "fins": [{"name": f.name, "plane": f.plane, "area": float(f.area), "x": float(f.x),
                      "lift_slope": float(f.lift_slope),
                      **({} if f.deflection_slope is None else {"deflection_slope": float(f.deflection_slope)})}
                     for f in hydro.fins]}


def added_mass_document(matrix: Any) -> dict[str, float]:
    """The non-zero SNAME coefficients of an added-mass matrix M_A (M_A = -[[X_udot, ...]])."""
    m = np.asarray(matrix, dtype=float)
    return {_COEFFICIENTS[6 * i + j]: float(-m[i, j]) for i in range(6) for j in range(6) if m[i, j] != 0}


def motion_document(motion: Any) -> dict[str, Any]:
    """A motion as a config ``equilibria`` entry (names for axis/plane/branch codes)."""
    names = {"axis": lambda x: AXIS_NAMES[int(x)], "plane": lambda x: PLANE_NAMES[int(x)],
             "branch": lambda x: "upright" if x > 0 else "inverted"}
    keys = {"pi": "Pi", "p": "P"}
    out: dict[str, Any] = {"name": motion.name, "family": motion.family}
    for f in dataclasses.fields(motion):
        value = getattr(motion, f.name)
        if f.name == "name" or value is None:
            continue
        value = names[f.name](value) if f.name in names else value
        out[keys.get(f.name, f.name)] = np.asarray(value).tolist() if not isinstance(value, (str, bool)) else value
    return out


def vehicle_document(vehicle: Any, motions: Sequence[Any] | None = None) -> dict[str, Any]:
    """A single (unbatched) ``Vehicle`` and its motions as a config mapping; ``motions`` None
    leaves ``equilibria`` out (the config's default set)."""
    v = vehicle
    doc: dict[str, Any] = {"name": v.name} if v.name is not None else {}
    doc.update({
        "fluid_density": float(v.fluid_density), "gravity": float(v.gravity),
        "semiaxes": [float(a) for a in v.semiaxes],
        "mass": "neutral" if v.mass is None else float(v.mass),
        "cg_offset": float(v.cg_offset),
        "inertia": "uniform" if v.inertia is None else [float(i) for i in v.inertia],
    })
    if v.hydrodynamics is not None:
        doc["hydrodynamics"] = hydrodynamics_document(v.hydrodynamics)
    if v.added_mass is not None:
        doc["added_mass"] = added_mass_document(v.added_mass)
    if v.control is not None:
        doc["control"] = control_document(v.control, v.hydrodynamics)
    if motions is not None:
        doc["equilibria"] = [motion_document(m) for m in motions]
    return doc


# --------------------------------------------------------------------------- YAML text

_PLAIN_KEY = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_YAML_WORDS = {"y", "n", "yes", "no", "on", "off", "true", "false", "null", "~"}


def _scalar(x: Any) -> str:
    if x is None:
        return "null"
    if isinstance(x, (bool, np.bool_)):
        return "true" if x else "false"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        text = repr(float(x))
        if not math.isfinite(float(x)):
            raise ValueError(f"a config holds finite numbers only (got {text})")
        mantissa, e, exponent = text.partition("e")
        if "." not in mantissa:                   # YAML 1.1 reads 1e-05 as text, 1.0e-05 as a float
            mantissa += ".0"
        return mantissa + (f"e{exponent if exponent[0] in '+-' else '+' + exponent}" if e else "")
    return json.dumps(str(x), ensure_ascii=False)


def _key(key: str) -> str:
    return key if _PLAIN_KEY.match(key) and key.lower() not in _YAML_WORDS else json.dumps(key, ensure_ascii=False)


def _flow(x: Any) -> str:
    if isinstance(x, dict):
        return "{" + ", ".join(f"{_key(str(k))}: {_flow(v)}" for k, v in x.items()) + "}"
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_flow(v) for v in x) + "]"
    return _scalar(x)


def _block(doc: dict[str, Any], indent: str = "") -> list[str]:
    """A mapping in block style: nested mappings indented, a list of mappings one flow
    mapping a line, any other list in flow style."""
    lines = []
    for key, value in doc.items():
        head = f"{indent}{_key(str(key))}:"
        if isinstance(value, dict) and value:
            lines += [head, *_block(value, indent + "  ")]
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            lines += [head, *(f"{indent}  - {_flow(v)}" for v in value)]
        else:
            lines.append(f"{head} {_flow(value)}")
    return lines


def yaml_text(doc: dict[str, Any]) -> str:
    """``doc`` (a config mapping) as YAML text that ``load_config`` reads back to it."""
    return "\n".join(_block(doc)) + "\n"
