"""The optional ``hydrodynamics`` key: SNAME derivatives and fins -> ``Hydrodynamics``.

Schema (docs/physics.md, "Hydrodynamic forces, fins and thrust")::

    hydrodynamics:
      derivatives:            # SNAME name -> coefficient in SI, physical sign
        X_u|u|: -1.62
      fins:
        - name: rudder        # optional label
          plane: vertical     # vertical (sway, yaw) or horizontal (heave, pitch)
          area: 0.0133        # m^2, >= 0
          x: -0.6827          # m along b1 from the CB
          lift_slope: 3.12    # 1/rad, >= 0
          deflection_slope: 3.12  # optional, 1/rad, >= 0: lift per radian of deflection when
                                  # the fin is an actuator (control.actuators); default lift_slope

Names are checked by ``physics.forces.parse_term``, whose message says what is accepted;
a near miss (``y_v``, ``Yv``, ``Y_V``) gets a suggestion, as unknown keys do.
"""

from __future__ import annotations

from typing import Any

from vehstab.config.checker import Checker, join_path
from vehstab.config.magnitudes import VehicleUnits
from vehstab.errors import non_ascii_note
from vehstab.physics.checks import DEFLECTION_EXPECTED, FIN_FIELDS
from vehstab.physics.forces import (FIN_PLANES, Derivative, Fin, Hydrodynamics, parse_term, suggest_term,
                                    term_exponents, term_unit)

HYDRO_KEYS = ("derivatives", "fins")
FIN_KEYS = ("name", "plane", "area", "x", "lift_slope", "deflection_slope")
FIN_POWERS = {"area": 2, "x": 1, "lift_slope": 0, "deflection_slope": 0}    # of the length in the field's unit
__all__ = ["DEFLECTION_EXPECTED", "FIN_FIELDS", "FIN_KEYS", "FIN_POWERS", "HYDRO_KEYS", "describe_hydrodynamics",
           "parse_hydrodynamics", "suggest_term"]


def _derivative(chk: Checker, name: str, value: Any, path: str, units: VehicleUnits | None) -> Derivative:
    """One ``NAME: value`` entry; the name is checked first, at its key."""
    if name.endswith("dot"):
        raise chk.fail(path, "an acceleration derivative is added mass, not a hydrodynamic force: give it "
                       "under the top-level added_mass key (without that key vehstab takes the added mass "
                       "from the ellipsoid, Lamb's coefficients)",
                       f"a velocity derivative such as Y_v, N_r or X_u|u| here, and added_mass: {{{name}: ...}}",
                       key=True, got=repr(name))
    try:
        parse_term(name)
    except ValueError as exc:
        what, _, expected = str(exc).partition("; expected ")
        close = suggest_term(name)
        hint = non_ascii_note(name) + (f"did you mean {close!r}? " if close else "")
        raise chk.fail(path, what, expected or "a derivative name such as Y_v", key=True,
                       got=repr(name), hint=hint) from None
    expected = f"a coefficient in {term_unit(name)} (signs as published: damping < 0)"
    x = chk.number(value, path, expected)
    if units is not None:
        chk.bounded(x, path, expected, units.limit(1, *term_exponents(name)), term_unit(name))
    return Derivative(name, x)


def _fin(chk: Checker, item: Any, path: str, index: int, seen: dict[str, str], units: VehicleUnits | None) -> Fin:
    """One fin entry: a mapping with plane, area, x, lift_slope (and an optional name)."""
    if not isinstance(item, dict):
        raise chk.fail(path, "a fin must be a mapping",
                       "{name, plane, area, x, lift_slope}, e.g. {name: rudder, plane: vertical, "
                       "area: 0.0133, x: -0.68, lift_slope: 3.12}")
    chk.check_keys(item, path, FIN_KEYS)
    name = item.get("name", f"fin {index}")
    if not isinstance(name, str):
        raise chk.fail(f"{path}.name", "must be a string", 'a label (quote it: "...")')
    if name in seen:
        raise chk.fail(f"{path}.name", "duplicate fin name", f"a name not already used by {seen[name]}")
    seen[name] = path
    plane = chk.choice(chk.require(item, path, "plane", " or ".join(FIN_PLANES)), f"{path}.plane", FIN_PLANES)
    values = {}
    for key, unit, expected in FIN_FIELDS:
        where = f"{path}.{key}"
        x = chk.number(chk.require(item, path, key, expected), where, expected)
        if key != "x" and x < 0:
            raise chk.fail(where, "must be >= 0", expected)
        if units is not None:
            chk.bounded(x, where, expected, units.limit(0, FIN_POWERS[key], 0), unit)
        values[key] = x
    if "deflection_slope" in item:
        where = f"{path}.deflection_slope"
        values["deflection_slope"] = chk.number(item["deflection_slope"], where, DEFLECTION_EXPECTED)
        if values["deflection_slope"] < 0:
            raise chk.fail(where, "must be >= 0", DEFLECTION_EXPECTED)
        if units is not None:
            chk.bounded(values["deflection_slope"], where, DEFLECTION_EXPECTED, units.limit(0, 0, 0), "1/rad")
    return Fin(name=name, plane=plane, **values)


def parse_hydrodynamics(chk: Checker, tree: Any, prefix: str = "hydrodynamics",
                        units: VehicleUnits | None = None) -> Hydrodynamics:
    """Validate the ``hydrodynamics`` mapping (module docstring) into ``Hydrodynamics``;
    with ``units``, every coefficient within ``config.magnitudes``' bound."""
    if not isinstance(tree, dict):
        raise chk.fail(prefix, "must be a mapping", "derivatives: {NAME: value, ...} and/or "
                       "fins: [{name, plane, area, x, lift_slope}, ...]")
    chk.check_keys(tree, prefix, HYDRO_KEYS)
    derivatives: tuple[Derivative, ...] = ()
    if tree.get("derivatives") is not None:
        where = join_path(prefix, "derivatives")
        table = tree["derivatives"]
        if not isinstance(table, dict):
            raise chk.fail(where, "must be a mapping of SNAME names to numbers",
                           "e.g. {X_u|u|: -1.62, N_r: -2.0}")
        derivatives = tuple(_derivative(chk, str(k), v, join_path(where, str(k)), units) for k, v in table.items())
    fins: tuple[Fin, ...] = ()
    if tree.get("fins") is not None:
        where = join_path(prefix, "fins")
        items = tree["fins"]
        if not isinstance(items, list):
            raise chk.fail(where, "must be a list of fins", "- {name, plane, area, x, lift_slope} per fin")
        seen: dict[str, str] = {}
        fins = tuple(_fin(chk, item, f"{where}[{i}]", i, seen, units) for i, item in enumerate(items))
    return Hydrodynamics(derivatives=derivatives, fins=fins)


def describe_hydrodynamics(hydro: Hydrodynamics) -> str:
    """One line for ``vehstab validate``: every derivative with its unit, every fin."""
    terms = ", ".join(f"{d.name} = {float(d.value):g} {term_unit(d.name)}" for d in hydro.derivatives)
    fins = ", ".join(f"{f.name} ({f.plane}, {float(f.area):g} m^2 at x = {float(f.x):g} m, "
                     f"lift slope {float(f.lift_slope):g}/rad"
                     + ("" if f.deflection_slope is None else f", deflection slope {float(f.deflection_slope):g}/rad")
                     + ")" for f in hydro.fins)
    def count(n: int, word: str) -> str:
        return f"{n} {word}{'' if n == 1 else 's'}"
    return (f"hydrodynamics: {count(len(hydro.derivatives), 'derivative')}{': ' + terms if terms else ''}; "
            f"{count(len(hydro.fins), 'fin')}{': ' + fins if fins else ''}")
