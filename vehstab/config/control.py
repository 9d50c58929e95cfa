"""The optional ``control`` key: energy shaping, actuators and gains -> ``physics.control.Control``.

Schema (docs/configuration.md, section "control"; the model it builds is ``physics.control``)::

    control:
      shaping:
        kinetic: [k1, k2, k3]          # 1/kg: the diagonal of K, or a symmetric 3x3 list
        potential:
          linear: [w1, w2, w3]         # N m
          quadratic: [q1, q2, q3]      # N m: the diagonal of W_q, or a symmetric 3x3 list
      actuators:
        - {name: rudder, fin: rudder, limit: 30}       # a hydrodynamics fin; limit in deg (or 30deg, 0.52rad)
        - {name: rotor, torque: [0, 0, 1], limit: 2}   # a body torque axis; limit in N m
        - {name: stern, fin: elevator, servo: {bandwidth: 10}}   # first-order servo, W in rad/s
        - {name: aux, fin: aux, servo: {bandwidth: 20, damping: 0.7}}   # second order
        - {name: bow, fin: bow, delay: 0.05, servo: {bandwidth: 10}, rate_limit: 60}
                                       # command delay in s; servo rate limit in deg/s (simulate only)
      gains:
        rudder: {psi: 0.8, r: 4, int_psi: 0.04}        # command = -sum gain (signal - steady)
      requirements:                                    # checked against the margins (docs/autopilot.md)
        all: {gain_margin_db: 6, phase_margin_deg: 45, min_decay_rate: 0.005}
        rudder: {delay_margin_s: 0.15}                 # a loop's own entry replaces all's

Every part is optional; ``control: {}`` is a controller with nothing in it (the closed loop
is the open loop), so that a sweep can add shaping entries to it from 0.  A motion of the
config at which the controller cannot hold (the shaping torque does not vanish, a heading
gain where the heading is undefined or turns, a depth gain where the depth changes) is
refused at the key that causes it (``config.control_checks``).
"""

from __future__ import annotations

import difflib
import math
from typing import Any

from vehstab.config.checker import Checker, join_path
from vehstab.config.magnitudes import VehicleUnits, gain_limit, shaping_limit
from vehstab.physics.control import INTEGRAL_PREFIX, SIGNALS, Actuator, Control, Gain, Shaping, is_signal, signal_unit
from vehstab.physics.angles import angle_text
from vehstab.physics.forces import Hydrodynamics
from vehstab.physics.control import ALL_LOOPS, REQUIREMENT_QUANTITIES, Requirement, Servo, servo_state_names
from vehstab.physics.schedule import GainSchedule, ScheduledGain

CONTROL_KEYS = ("shaping", "actuators", "gains", "schedule", "requirements")
SCHEDULE_KEYS = ("speed", "gains")
SHAPING_KEYS = ("kinetic", "potential")
POTENTIAL_KEYS = ("linear", "quadratic")
ACTUATOR_KEYS = ("name", "fin", "torque", "limit", "servo", "delay", "rate_limit")
SERVO_KEYS = ("bandwidth", "damping")
SYMMETRY_RTOL = 1e-9          # |K_ij - K_ji| <= this * max(|K_ij|, |K_ji|) counts as symmetric
EQUILIBRIUM_RTOL = 1e-9       # a torque or rate below this times its scale is round-off
MAX_FIN_LIMIT_DEG = 90.0
RADIAN_LOOKING_LIMIT = math.pi / 2   # a bare fin limit (deg) at most this reads as radians
SIGNAL_LIST = (f"one of {', '.join(SIGNALS)}, or int_ and one of them for its integral (e.g. int_psi)")
EULER_ANGLES = ("phi", "theta", "psi")
MATRIX_FORMS = {"kinetic": ("K", "1/kg"), "quadratic": ("W_q", "N m")}


def actuator_unit(actuator: Actuator) -> str:
    """The unit of an actuator's command: a fin's deflection in rad, a torque actuator's N m
    (its axis is in N m per unit command)."""
    return "rad" if actuator.fin is not None else "N m"


def gain_unit(actuator: Actuator, signal: str) -> str:
    """The unit of a gain: the command's unit per the signal's, e.g. ``rad/(rad/s)``."""
    below = signal_unit(signal)
    return f"{actuator_unit(actuator)}/{f'({below})' if ' ' in below or '/' in below else below}"


# --------------------------------------------------------------------------- shaping

def _entry(chk: Checker, x: Any, path: str, part: str, symbol: str, unit: str, units: VehicleUnits | None) -> float:
    """One finite shaping entry, within ``config.magnitudes``' bound where ``units`` is given."""
    value = chk.number(x, path, f"an entry of {symbol} in {unit}")
    if units is not None:
        chk.bounded(value, path, f"an entry of {symbol} in {unit}", shaping_limit(units, part), unit)
    return value


def _matrix(chk: Checker, value: Any, path: str, part: str,
            units: VehicleUnits | None = None) -> tuple[tuple[float, ...], ...]:
    """A symmetric 3x3 matrix from its diagonal [a, b, c] or from a 3x3 list of rows."""
    symbol, unit = MATRIX_FORMS[part]
    expected = (f"[d1, d2, d3] (the diagonal of {symbol}) or a symmetric 3x3 list [[..], [..], [..]], "
                f"in {unit}")
    if not isinstance(value, list) or len(value) != 3:
        raise chk.fail(path, "must be 3 numbers or a 3x3 list", expected)
    if not any(isinstance(row, list) for row in value):
        diag = [_entry(chk, x, f"{path}[{i}]", part, symbol, unit, units) for i, x in enumerate(value)]
        return tuple(tuple(diag[i] if i == j else 0.0 for j in range(3)) for i in range(3))
    rows = []
    for i, row in enumerate(value):
        if not isinstance(row, list) or len(row) != 3:
            raise chk.fail(f"{path}[{i}]", "must be a row of 3 numbers", f"{expected} (every row a list of 3)")
        rows.append([_entry(chk, x, f"{path}[{i}][{j}]", part, symbol, unit, units) for j, x in enumerate(row)])
    for i in range(3):
        for j in range(i + 1, 3):
            a, b = rows[i][j], rows[j][i]
            if abs(a - b) > SYMMETRY_RTOL * max(abs(a), abs(b)):
                name = path.rsplit(".", 1)[-1]
                raise chk.fail(f"{path}[{j}][{i}]", f"{symbol} must be symmetric, but {name}[{i}][{j}] = {a:g} and "
                               f"{name}[{j}][{i}] = {b:g}", f"{name}[{j}][{i}]: {a:g} as well ({symbol} = "
                               f"{symbol}^T; only its symmetric part enters the energy)", show_got=False)
    return tuple(tuple(0.5 * (rows[i][j] + rows[j][i]) for j in range(3)) for i in range(3))


def _shaping(chk: Checker, tree: Any, path: str, units: VehicleUnits | None = None) -> Shaping:
    if not isinstance(tree, dict):
        raise chk.fail(path, "must be a mapping", "kinetic: [k1, k2, k3] and/or potential: {linear: [..], "
                       "quadratic: [..]}")
    chk.check_keys(tree, path, SHAPING_KEYS)
    parts: dict[str, Any] = {}
    if "kinetic" in tree:
        parts["kinetic"] = _matrix(chk, tree["kinetic"], f"{path}.kinetic", "kinetic", units)
    if "potential" in tree:
        where = f"{path}.potential"
        potential = tree["potential"]
        if not isinstance(potential, dict):
            raise chk.fail(where, "must be a mapping", "linear: [w1, w2, w3] and/or quadratic: [q1, q2, q3], in N m")
        chk.check_keys(potential, where, POTENTIAL_KEYS)
        if "linear" in potential:
            expected = "[w1, w2, w3], the linear potential w in N m (w = [0, 0, -c]: a synthetic bottom-heaviness c)"
            parts["linear"] = chk.vector(potential["linear"], f"{where}.linear", expected)
            for i, x in enumerate(parts["linear"] if units is not None else ()):
                chk.bounded(x, f"{where}.linear[{i}]", "an entry of w in N m", shaping_limit(units, "linear"), "N m")
        if "quadratic" in potential:
            parts["quadratic"] = _matrix(chk, potential["quadratic"], f"{where}.quadratic", "quadratic", units)
    return Shaping(**parts)


# --------------------------------------------------------------------------- actuators

def _fin_index(chk: Checker, name: Any, path: str, hydro: Hydrodynamics | None) -> int:
    if not isinstance(name, str):
        raise chk.fail(path, "must be the name of a hydrodynamics fin", 'a fin name such as rudder (quote it: "...")')
    if hydro is None or not hydro.fins:
        where = "the config has no 'hydrodynamics' key" if hydro is None else "the hydrodynamics key has no fins"
        raise chk.fail(path, f"fin actuators need the hydrodynamics key's fins, and {where}",
                       f"hydrodynamics: fins: [{{name: {name}, plane: ..., area: ..., x: ..., lift_slope: ...}}], or "
                       "a torque actuator torque: [a1, a2, a3]")
    names = [f.name for f in hydro.fins]
    if name not in names:
        close = difflib.get_close_matches(name, names, n=1, cutoff=0.6)
        raise chk.fail(path, "no hydrodynamics fin has this name", f"one of {', '.join(names)}",
                       hint=f"did you mean {close[0]!r}? " if close else "")
    return names.index(name)


def _actuator(chk: Checker, item: Any, path: str, hydro: Hydrodynamics | None, seen: dict[str, str],
              fins_used: dict[int, str]) -> Actuator:
    """One actuator: ``{name, fin: FIN}`` or ``{name, torque: [a1, a2, a3]}``, optional ``limit``."""
    if not isinstance(item, dict):
        raise chk.fail(path, "an actuator must be a mapping", "{name: rudder, fin: rudder} or {name: rotor, "
                       "torque: [0, 0, 1]}, with an optional limit")
    chk.check_keys(item, path, ACTUATOR_KEYS)
    name = chk.require(item, path, "name", "a unique label, used by control.gains")
    if not isinstance(name, str) or not name.strip():
        raise chk.fail(f"{path}.name", "must be a non-empty string", 'a label (quote it: "...")')
    if name in seen:
        raise chk.fail(f"{path}.name", "duplicate actuator name", f"a name not already used by {seen[name]}")
    seen[name] = path
    if ("fin" in item) == ("torque" in item):
        both = "fin" in item
        raise chk.fail(f"{path}.torque" if both else path,
                       f"an actuator {'has both fin and torque' if both else 'has neither fin nor torque'}",
                       "exactly one of fin: FIN (a hydrodynamics fin, deflected in rad) or torque: [a1, a2, a3] "
                       "(a body torque axis, N m per unit command)", key=both, show_got=False)
    fin = torque = None
    if "fin" in item:
        fin = _fin_index(chk, item["fin"], f"{path}.fin", hydro)
        if fin in fins_used:
            raise chk.fail(f"{path}.fin", f"fin {item['fin']!r} is already the actuator at {fins_used[fin]}",
                           "each fin in one actuator (give all its gains under that actuator's name)")
        fins_used[fin] = path
    else:
        where = f"{path}.torque"
        torque = chk.vector(item["torque"], where, "[a1, a2, a3], a body torque axis in N m per unit command")
        if not any(torque):
            raise chk.fail(where, "a zero torque axis applies no torque", "a non-zero axis, e.g. [0, 0, 1] for a "
                           "yaw torque of 1 N m per unit command", got=f"[{', '.join(f'{x:g}' for x in torque)}]")
    limit = None
    if "limit" in item:
        where = f"{path}.limit"
        if fin is not None:
            expected = f"a deflection limit in degrees, > 0 and <= {MAX_FIN_LIMIT_DEG:g} (or with its unit: 30deg, 0.5rad)"
            degrees = chk.angle(item["limit"], where, expected, positive=True)
            if degrees > MAX_FIN_LIMIT_DEG:
                raise chk.fail(where, f"a fin cannot deflect beyond {MAX_FIN_LIMIT_DEG:g} degrees", expected)
            _refuse_radian_looking_limit(chk, item["limit"], where)
            # a written unit is converted once (0.5rad is 0.5 exactly, not via degrees)
            limit = angle_text(item["limit"]) if isinstance(item["limit"], str) else math.radians(degrees)
        else:
            limit = chk.number(item["limit"], where, "a torque limit in N m, > 0", positive=True)
    servo = _servo(chk, item["servo"], f"{path}.servo") if "servo" in item else None
    delay = 0.0
    if "delay" in item:
        expected = "the command's delay T in s, >= 0 (0: none)"
        delay = chk.number(item["delay"], f"{path}.delay", expected)
        if delay < 0:
            raise chk.fail(f"{path}.delay", "a delay cannot be negative", expected)
    rate_limit = None
    if "rate_limit" in item:
        where = f"{path}.rate_limit"
        expected = ("a servo rate limit in degrees/s, > 0" if fin is not None else "a servo rate limit in N m/s, > 0")
        if servo is None:
            raise chk.fail(where, "a rate limit bounds the servo's rate, and this actuator has no servo",
                           f"servo: {{bandwidth: W}} beside it, or no rate_limit ({expected})", key=True,
                           show_got=False)
        rate = chk.number(item["rate_limit"], where, expected, positive=True)
        rate_limit = math.radians(rate) if fin is not None else rate
    return Actuator(name=name, fin=fin, torque=torque, limit=limit, servo=servo, delay=delay, rate_limit=rate_limit)


def _refuse_radian_looking_limit(chk: Checker, value: Any, where: str) -> None:
    """A bare fin limit of at most pi/2 reads as radians (0.5 is 29 deg in rad, a fin limit no
    one sets in degrees); refused rather than guessed: the user writes the unit."""
    if not isinstance(value, str) and float(value) <= RADIAN_LOOKING_LIMIT:
        x = float(value)
        raise chk.fail(where, f"a bare fin limit is in degrees, and {x:g} deg looks like a limit in radians "
                       f"({x:g} rad = {math.degrees(x):.4g} deg)", f"the unit written with it: {x:g}rad, or "
                       f"{x:g}deg if {x:g} degrees is meant")


def _check_servo_states(chk: Checker, actuators: tuple[Actuator, ...], where: str) -> None:
    """Every servo state named once (``a`` with a second-order servo has ``servo_a_rate``,
    which is also the deflection of a servo on an actuator named ``a_rate``)."""
    owner: dict[str, int] = {}
    for i, act in enumerate(actuators):
        for name in servo_state_names(act.name, act.servo.order) if act.servo is not None else ():
            if name in owner:
                raise chk.fail(f"{where}[{i}].name", f"its servo's state {name} is already a state of the servo of "
                               f"{where}[{owner[name]}]", "a name whose servo states (servo_NAME, servo_NAME_rate) "
                               "no other servo has")
            owner[name] = i


def _servo(chk: Checker, tree: Any, path: str) -> Servo:
    """``{bandwidth: W}`` (first order) or ``{bandwidth: W, damping: Z}`` (second order)."""
    if not isinstance(tree, dict):
        raise chk.fail(path, "must be a mapping", "{bandwidth: W} (rad/s, a first-order servo) or {bandwidth: W, "
                       "damping: Z} (a second-order one)")
    chk.check_keys(tree, path, SERVO_KEYS)
    bandwidth = chk.number(chk.require(tree, path, "bandwidth", "the servo's bandwidth W in rad/s, > 0"),
                           f"{path}.bandwidth", "the servo's bandwidth W in rad/s, > 0", positive=True)
    damping = None
    if "damping" in tree:
        damping = chk.number(tree["damping"], f"{path}.damping", "the servo's damping ratio Z, > 0 (leave it out "
                             "for a first-order servo)", positive=True)
    return Servo(bandwidth, damping)


# --------------------------------------------------------------------------- gains

def _gains(chk: Checker, tree: Any, path: str, actuators: tuple[Actuator, ...],
           units: VehicleUnits | None = None) -> tuple[Gain, ...]:
    """``ACTUATOR: {SIGNAL: gain}`` -> Gain(actuator index, signal, value), in file order."""
    if not isinstance(tree, dict):
        raise chk.fail(path, "must be a mapping of actuator names to gains", "e.g. {rudder: {psi: 0.8, r: 4}}")
    names = [a.name for a in actuators]
    out: list[Gain] = []
    for key, law in tree.items():
        key = str(key)
        where = join_path(path, key)
        if key not in names:
            if not names:
                raise chk.fail(where, "gains for an actuator that does not exist: the control key has no "
                               "actuators", "control: actuators: [{name: " + key + ", fin: FIN}] (or torque: "
                               "[a1, a2, a3]) first", key=True, got=repr(key))
            close = difflib.get_close_matches(key, names, n=1, cutoff=0.6)
            raise chk.fail(where, "no actuator has this name", f"one of the actuators: {', '.join(names)}",
                           key=True, got=repr(key), hint=f"did you mean {close[0]!r}? " if close else "")
        actuator = actuators[names.index(key)]
        if not isinstance(law, dict):
            raise chk.fail(where, "must be a mapping of signals to gains", "e.g. {psi: 0.8, r: 4, int_psi: 0.04}")
        for signal, value in law.items():
            signal = str(signal)
            at = join_path(where, signal)
            if not is_signal(signal):
                options = SIGNALS + tuple(INTEGRAL_PREFIX + s for s in SIGNALS)
                close = difflib.get_close_matches(signal.lower(), options, n=1, cutoff=0.6)
                raise chk.fail(at, "unknown signal", SIGNAL_LIST, key=True, got=repr(signal),
                               hint=f"did you mean {close[0]!r}? " if close else "")
            expected = f"a gain in {gain_unit(actuator, signal)} (command = -gain (signal - its steady value))"
            x = chk.number(value, at, expected)
            if units is not None:
                chk.bounded(x, at, expected, actuator_gain_limit(units, actuator, signal), gain_unit(actuator, signal))
            out.append(Gain(names.index(key), signal, x))
    return tuple(out)


REQUIREMENT_EXAMPLE = "e.g. {all: {gain_margin_db: 6, phase_margin_deg: 45}, rudder: {delay_margin_s: 0.15}}"


def _requirements(chk: Checker, tree: Any, path: str, loops: list[str]) -> tuple[Requirement, ...]:
    """``LOOP: {QUANTITY: value}`` (LOOP ``all`` or a loop's actuator) -> Requirement, in
    file order; ``min_decay_rate`` only under ``all`` (it is the whole closed loop's)."""
    if not isinstance(tree, dict):
        raise chk.fail(path, "must be a mapping of loops to requirements", REQUIREMENT_EXAMPLE)
    out: list[Requirement] = []
    for key, entries in tree.items():
        key = str(key)
        where = join_path(path, key)
        if key in REQUIREMENT_QUANTITIES and key not in loops:
            raise chk.fail(where, f"{key} is a quantity; requirements are given per loop, or for all loops under "
                           f"{ALL_LOOPS!r}", f"{path}.{ALL_LOOPS}.{key} (every loop) or {path}.LOOP.{key} "
                           f"(LOOP one of: {', '.join(loops) or '(none: no gains)'}), {REQUIREMENT_EXAMPLE}",
                           key=True, show_got=False)
        if key != ALL_LOOPS and key not in loops:
            close = difflib.get_close_matches(key, loops + [ALL_LOOPS], n=1, cutoff=0.6)
            quantity = difflib.get_close_matches(key, list(REQUIREMENT_QUANTITIES), n=1, cutoff=0.6)
            hint = (f"did you mean {close[0]!r}? " if close else
                    f"did you mean {ALL_LOOPS}: {{{quantity[0]}: ...}}? " if quantity else "")
            raise chk.fail(where, "unknown loop (a loop is an actuator with gains)",
                           f"{ALL_LOOPS!r} or one of the loops: {', '.join(loops) or '(none: no gains)'}", key=True,
                           got=repr(key), hint=hint)
        if not isinstance(entries, dict):
            raise chk.fail(where, "must be a mapping of quantities to required values", REQUIREMENT_EXAMPLE)
        chk.check_keys(entries, where, tuple(REQUIREMENT_QUANTITIES))
        for quantity, value in entries.items():
            at = join_path(where, str(quantity))
            unit, scope = REQUIREMENT_QUANTITIES[quantity]
            if scope == "closed_loop" and key != ALL_LOOPS:
                raise chk.fail(at, f"{quantity} is a requirement on the whole closed loop, not on one loop",
                               f"{path}.{ALL_LOOPS}.{quantity}", key=True, show_got=False)
            expected = f"the least acceptable {quantity} in {unit}, > 0"
            x = chk.number(value, at, expected, positive=True)
            if quantity == "phase_margin_deg" and x > 180:
                raise chk.fail(at, "a phase margin is at most 180 degrees", f"{expected} and <= 180")
            out.append(Requirement(key, quantity, x))
    return tuple(out)


def actuator_gain_limit(units: VehicleUnits, actuator: Actuator, signal: str) -> float:
    """The largest |gain| of ``actuator`` on ``signal`` (``magnitudes.gain_limit``)."""
    size = 1.0 if actuator.torque is None else float(max(abs(float(x)) for x in actuator.torque))
    return gain_limit(units, actuator.kind, signal, size)


def parse_control(chk: Checker, tree: Any, hydro: Hydrodynamics | None, prefix: str = "control",
                  units: VehicleUnits | None = None) -> Control:
    """Validate the ``control`` mapping (module docstring) into ``Control``; with ``units``,
    every gain and shaping entry within ``config.magnitudes``' bound."""
    if not isinstance(tree, dict):
        raise chk.fail(prefix, "must be a mapping", "shaping: {...}, actuators: [...] and/or gains: {...} "
                       "(or {} for no controller)")
    chk.check_keys(tree, prefix, CONTROL_KEYS)
    shaping = _shaping(chk, tree["shaping"], f"{prefix}.shaping", units) if "shaping" in tree else None
    actuators: tuple[Actuator, ...] = ()
    if "actuators" in tree:
        where = f"{prefix}.actuators"
        items = tree["actuators"]
        if not isinstance(items, list):
            raise chk.fail(where, "must be a list of actuators", "- {name, fin: FIN} or - {name, torque: [..]} "
                           "per actuator")
        seen: dict[str, str] = {}
        fins_used: dict[int, str] = {}
        actuators = tuple(_actuator(chk, item, f"{where}[{i}]", hydro, seen, fins_used)
                          for i, item in enumerate(items))
        _check_servo_states(chk, actuators, where)
    gains = _gains(chk, tree["gains"], f"{prefix}.gains", actuators, units) if "gains" in tree else ()
    schedule = None
    if "schedule" in tree:
        if "gains" in tree:
            raise chk.fail(f"{prefix}.schedule", "a gain schedule beside fixed gains", "either control.gains or "
                           "control.schedule (put every gain into the schedule)", key=True, show_got=False)
        schedule = _schedule(chk, tree["schedule"], f"{prefix}.schedule", actuators, units)
    loops = sorted({actuators[g.actuator].name for g in gains} | {str(g.actuator) for g in
                                                                  (schedule.gains if schedule else ())})
    requirements = (_requirements(chk, tree["requirements"], f"{prefix}.requirements", loops)
                    if "requirements" in tree else ())
    return Control(shaping=shaping, actuators=actuators, gains=gains, schedule=schedule, requirements=requirements)


def _schedule(chk: Checker, tree: Any, path: str, actuators: tuple[Actuator, ...],
              units: VehicleUnits | None) -> GainSchedule:
    """``{speed: [U1, ..., Un], gains: {ACTUATOR: {SIGNAL: [g1, ..., gn]}}}`` (physics.schedule)."""
    expected = "{speed: [U1, ..., Un], gains: {ACTUATOR: {SIGNAL: [g1, ..., gn]}}} (speeds in m/s, increasing)"
    if not isinstance(tree, dict):
        raise chk.fail(path, "must be a mapping", expected)
    chk.check_keys(tree, path, SCHEDULE_KEYS)
    raw = chk.require(tree, path, "speed", "the design speeds [U1, ..., Un] in m/s, increasing")
    where = f"{path}.speed"
    if not isinstance(raw, list) or len(raw) < 2:
        raise chk.fail(where, "must be a list of at least 2 speeds", "[U1, ..., Un] in m/s, increasing, >= 0")
    speeds = [chk.number(x, f"{where}[{i}]", "a design speed in m/s, >= 0") for i, x in enumerate(raw)]
    for i in range(len(speeds)):
        if speeds[i] < 0 or (i and speeds[i] <= speeds[i - 1]):
            raise chk.fail(f"{where}[{i}]", "the design speeds must be >= 0 and increasing",
                           f"a speed above {speeds[i - 1]:g} m/s" if i else "a speed >= 0 m/s")
    table = chk.require(tree, path, "gains", "{ACTUATOR: {SIGNAL: [g1, ..., gn]}}, one gain per speed")
    if not isinstance(table, dict):
        raise chk.fail(f"{path}.gains", "must be a mapping of actuator names to gains",
                       "e.g. {rudder: {psi: [0.8, 0.6], r: [4, 3]}}")
    flat = {act: {signal: 0.0 for signal in (law if isinstance(law, dict) else {})} for act, law in table.items()}
    _gains(chk, flat, f"{path}.gains", actuators)                     # names and signals, positioned
    entries = []
    for act, law in table.items():
        actuator = next(a for a in actuators if a.name == str(act))
        for signal, values in law.items():
            at = join_path(join_path(f"{path}.gains", str(act)), str(signal))
            unit = gain_unit(actuator, str(signal))
            if not isinstance(values, list) or len(values) != len(speeds):
                raise chk.fail(at, f"must be a list of {len(speeds)} gains, one per design speed",
                               f"[g1, ..., g{len(speeds)}] in {unit}")
            row = []
            for i, x in enumerate(values):
                value = chk.number(x, f"{at}[{i}]", f"a gain in {unit}")
                if units is not None:
                    chk.bounded(value, f"{at}[{i}]", f"a gain in {unit}",
                                actuator_gain_limit(units, actuator, str(signal)), unit)
                row.append(value)
            entries.append(ScheduledGain(str(act), str(signal), tuple(row)))
    return GainSchedule(tuple(speeds), tuple(entries))
