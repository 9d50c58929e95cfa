"""What a vehicle's controller is: energy shaping, actuators and the gains of the autopilot's
law (docs/physics.md, "Feedback that keeps the structure" and "Actuators and autopilots").
What it does (the torques, forces, signals and the nonlinear closed loop) is
``physics.feedback``; this module is the description alone, so that ``Vehicle`` can hold
one.

* **Energy shaping.**  The body torque T = P x grad V(P) + Gamma x grad W(Gamma), with
  V = 1/2 P.K P (K symmetric, 1/kg) and W = w.Gamma + 1/2 Gamma.W_q Gamma (N m), keeps the
  closed loop Lie-Poisson with the same bracket and Casimirs and the shaped Hamiltonian
  H_c = H + V + W: grad H_c = (Omega, v + K P, -m g l e3 + w + W_q Gamma).
* **Actuators.**  An all-moving fin (a fin of the ``hydrodynamics`` model) deflected by
  delta (rad) lifts k u|u| delta, k = 1/2 rho S c_Ld (the fin's ``deflection_slope``, or its
  lift slope): a vertical fin Y = -k u|u| delta, N = x Y; a horizontal one Z = +k u|u| delta,
  M = -x Z, so an aft rudder's positive deflection yaws the nose to starboard (N > 0) and an
  aft stern plane's pitches it up (M > 0).  A torque actuator applies a (K, M, N) per unit
  command.
* **The law.**  Each actuator's command is -sum gain (signal - its steady value).  Signals:
  u v w p q r (body velocities), phi and theta (roll and pitch, from Gamma), psi (heading)
  and z (depth), which the reduced state does not hold and the closed loop carries as
  extra states (psi_dot = (q Gamma2 + r Gamma3) / (Gamma2^2 + Gamma3^2), z_dot = Gamma.v),
  and int_X, the integral of signal X (one extra state each).
* **Servos.**  An actuator's ``servo`` lags its deflection delta behind the command:
  first order delta_dot = W (delta_cmd - delta), or second order
  delta_ddot = W^2 (delta_cmd - delta) - 2 Z W delta_dot (docs/physics.md, "Servos").
  Its states (``servo_NAME``, and ``servo_NAME_rate`` for the second order) are extra
  states of the closed loop, after the integrators, for every actuator that a gain drives.
* **Delays.**  An actuator's ``delay`` T (s) delivers its command T later, to its servo if it
  has one: u_applied(t) = u_cmd(t - T).  The linear closed loop is then a delay-differential
  equation x_dot = A0 x + sum_k A_k x(t - T_k) (``stability.closed_loop.delayed``), and each
  loop broken at its command is L(s) e^{-sT}.  ``rate_limit`` (rad/s for a fin) bounds the
  servo's rate |delta_dot| in a simulation only (as ``limit`` bounds the deflection).

Everything is batched over leading axes; SI units (angles in rad).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vehstab.physics import checks
from vehstab.physics.angles import angle_text
from vehstab.physics.schedule import GainSchedule
from vehstab.repeats import same_rows

Array = NDArray[np.float64]
STATE_SIGNALS = ("u", "v", "w", "p", "q", "r", "phi", "theta")   # functions of the reduced state
CARRIED = ("psi", "z")                                            # extra states of the closed loop
SIGNALS = STATE_SIGNALS + CARRIED
INTEGRAL_PREFIX = "int_"
SIGNAL_UNITS = {"u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s", "phi": "rad",
                "theta": "rad", "psi": "rad", "z": "m"}
SERVO_PREFIX = "servo_"
SERVO_RATE_SUFFIX = "_rate"
# The Euler angles' distance from gimbal lock is h = sqrt(Gamma2^2 + Gamma3^2) (|Gamma| = 1),
# the sine of b1's angle from the vertical: d(phi, theta)/dGamma ~ 1/h and
# psi_dot = (q Gamma2 + r Gamma3) / h^2.
# * Undefined (refused) where h^2 <= HEADING_RTOL = eps: psi_dot's relative round-off,
#   eps / h^2, is then 1, no digit of it is right.
# * Ill-conditioned (the verdict is inconclusive) where h < GIMBAL_MARGIN: the angles'
#   second-order term is ~ delta / h of the first for an attitude deviation delta, so a
#   linear verdict that is to hold within 10 % for the 1e-3 deviations simulate checks it
#   at (simulation.settings.DEFAULT_PERTURBATION) needs h >= 1e-3 / 0.1.
HEADING_RTOL = float(np.finfo(float).eps)
GIMBAL_MARGIN = 1e-2
EULER_ANGLES = ("phi", "theta", "psi")
ATTITUDE_SIGNALS = ("phi", "theta", "psi", "z")                   # functions of Gamma (z: z_dot = Gamma.v)


def signal_unit(signal: str) -> str:
    """The SI unit of a signal (an integral's is its signal's times s)."""
    if signal.startswith(INTEGRAL_PREFIX):
        return f"{SIGNAL_UNITS[signal[len(INTEGRAL_PREFIX):]]} s"
    return SIGNAL_UNITS[signal]


def is_signal(name: str) -> bool:
    base = name[len(INTEGRAL_PREFIX):] if name.startswith(INTEGRAL_PREFIX) else name
    return base in SIGNALS


@dataclass(frozen=True)
class Shaping:
    """V(P) = 1/2 P.K P and W(Gamma) = w.Gamma + 1/2 Gamma.W_q Gamma: ``kinetic`` K (..., 3, 3)
    in 1/kg, ``linear`` w (..., 3) and ``quadratic`` W_q (..., 3, 3) in N m (symmetric).  As
    in the config, ``kinetic`` and ``quadratic`` may be three numbers, the diagonal
    (``Shaping(kinetic=[0, 0.02, 0.02])``); the matrix is stored."""

    kinetic: ArrayLike = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    linear: ArrayLike = (0.0, 0.0, 0.0)
    quadratic: ArrayLike = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def __post_init__(self) -> None:
        for key, symbol, unit in (("kinetic", "K", "1/kg"), ("quadratic", "W_q", "N m")):
            value = getattr(self, key)
            if np.ndim(value) == 1 and np.shape(value) == (3,):
                # [k1, k2, k3], the diagonal, as the config takes it
                diagonal = checks.numbers(value, key, f"[{symbol}11, {symbol}22, {symbol}33] in {unit}, the diagonal")
                value = diagonal[:, None] * np.eye(3)
                object.__setattr__(self, key, value)
            matrix = checks.numbers(value, key, f"a symmetric 3x3 {symbol} in {unit}, or its diagonal [d1, d2, d3]",
                                    (3, 3))
            checks.check_values(matrix, key, f"finite entries of {symbol} in {unit}")
            problem = checks.symmetric_problem(matrix, key, expected=f"{symbol} = {symbol}^T (only its symmetric "
                                               "part enters the energy)")
            if problem is not None:
                raise problem.error()
        checks.vector(self.linear, "linear", "[w1, w2, w3], the linear potential w in N m")

    def batch_shape(self) -> tuple[int, ...]:
        return np.broadcast_shapes(np.shape(self.kinetic)[:-2], np.shape(self.linear)[:-1],
                                   np.shape(self.quadratic)[:-2])

    @property
    def potential(self) -> bool:
        """Whether W depends on Gamma at all (it then couples Gamma at l = 0 too)."""
        return bool(np.any(np.asarray(self.linear) != 0) or np.any(np.asarray(self.quadratic) != 0))


@dataclass(frozen=True)
class Servo:
    """An actuator's servo: ``bandwidth`` W (rad/s, > 0) and, for a second-order servo,
    ``damping`` Z (> 0; None: first order).  First order delta_dot = W (delta_cmd - delta);
    second order delta_ddot = W^2 (delta_cmd - delta) - 2 Z W delta_dot (unit DC gain both)."""

    bandwidth: ArrayLike
    damping: ArrayLike | None = None

    def __post_init__(self) -> None:
        checks.number(self.bandwidth, "bandwidth", "a servo bandwidth W in rad/s, > 0 and finite", positive=True)
        if self.damping is not None:
            checks.number(self.damping, "damping", "a servo damping ratio Z, > 0 and finite (or none for a "
                          "first-order servo)", positive=True)

    @property
    def order(self) -> int:
        return 1 if self.damping is None else 2

    def batch_shape(self) -> tuple[int, ...]:
        return np.broadcast_shapes(np.shape(self.bandwidth), np.shape(self.damping if self.damping is not None else 0))


def servo_state_names(actuator: str, order: int) -> tuple[str, ...]:
    """The closed loop's states of an actuator's servo: its deflection, then its rate (second order)."""
    first = f"{SERVO_PREFIX}{actuator}"
    return (first,) if order == 1 else (first, first + SERVO_RATE_SUFFIX)


@dataclass(frozen=True)
class Actuator:
    """One actuator: the hydrodynamics fin ``fin`` deflected (rad), or a body torque
    ``torque`` (K, M, N) in N m per unit command.  ``limit`` (rad, or N m) bounds the command
    in a simulation (and the servo's output, where there is one); the linear analysis does
    not use it.  ``servo``: the actuator's dynamics (None: it follows its command at once).
    ``fin`` is the fin's name, as the config takes it (``fin="rudder"``), or its index in
    ``hydrodynamics.fins``; the ``Vehicle`` resolves a name to the index (``resolve_fins``)."""

    name: str
    fin: int | str | None = None
    torque: ArrayLike | None = None
    limit: float | None = None
    servo: Servo | None = None
    delay: ArrayLike = 0.0
    rate_limit: float | None = None

    def __post_init__(self) -> None:
        checks.label(self.name, "name", optional=False, nonempty=True)
        if (self.fin is None) == (self.torque is None):
            raise checks.fail("", f"an actuator {'has both fin and torque' if self.fin is not None else 'has neither fin nor torque'}",
                              "exactly one of fin=N (the index of a hydrodynamics fin, deflected in rad) or torque=[a1, "
                              "a2, a3] (a body torque axis, N m per unit command)")
        if isinstance(self.fin, str):
            checks.label(self.fin, "fin", "the name of a hydrodynamics fin, or its index", nonempty=True)
        elif self.fin is not None and (isinstance(self.fin, bool) or not isinstance(self.fin, (int, np.integer))
                                       or self.fin < 0):
            raise checks.fail("fin", "must be the name or index of a hydrodynamics fin", "a fin name such as "
                              "'rudder', or an int >= 0", checks.show(self.fin))
        if self.torque is not None:
            axis = checks.vector(self.torque, "torque", "[a1, a2, a3], a body torque axis in N m per unit command")
            if isinstance(self.torque, (list, tuple)) and axis.shape == (3,):    # as the config stores it
                object.__setattr__(self, "torque", tuple(float(x) for x in axis))
            if not np.all(np.any(axis != 0, axis=-1)):
                raise checks.fail("torque", "a zero torque axis applies no torque", "a non-zero axis, e.g. [0, 0, 1] "
                                  "for a yaw torque of 1 N m per unit command", checks.show(self.torque))
        if self.limit is not None:
            expected = ("a deflection limit in rad, > 0 and <= pi/2, or a text with its unit ('30deg', '0.5rad')"
                        if self.fin is not None else "a torque limit in N m, > 0")
            if isinstance(self.limit, str) and self.fin is not None:
                radians = angle_text(self.limit)
                if radians is None:
                    raise checks.fail("limit", "not an angle (a number in rad, or a number and its unit)", expected,
                                      checks.show(self.limit))
                object.__setattr__(self, "limit", radians)
            x = checks.number(self.limit, "limit", expected, positive=True)
            if self.fin is not None and np.any(x > np.pi / 2):
                biggest = float(np.max(x))
                hint = (f"if {biggest:g} was meant in degrees, give limit='{biggest:g}deg' (or "
                        f"np.radians({biggest:g})); " if biggest <= 90 else "")
                raise checks.fail("limit", "a fin cannot deflect beyond 90 degrees (pi/2 rad)", expected,
                                  checks.show(self.limit), hint)
        if self.servo is not None:
            checks.instance(self.servo, "servo", Servo, "a Servo(bandwidth=W) or Servo(bandwidth=W, damping=Z)")
        checks.number(self.delay, "delay", "a command delay T in s, >= 0 and finite (0: none)", nonnegative=True)
        if self.rate_limit is not None:
            unit = "rad/s" if self.fin is not None else "N m/s"
            if self.servo is None:
                raise checks.fail("rate_limit", "a rate limit bounds a servo's rate, and this actuator has no servo",
                                  "a servo=Servo(bandwidth=W) with the rate limit, or no rate_limit",
                                  checks.show(self.rate_limit))
            checks.number(self.rate_limit, "rate_limit", f"a servo rate limit in {unit}, > 0", positive=True)

    @property
    def delayed(self) -> bool:
        """Whether the delay is non-zero anywhere in the batch."""
        return bool(np.any(np.asarray(self.delay, float) > 0))

    @property
    def kind(self) -> str:
        return "fin" if self.fin is not None else "torque"


@dataclass(frozen=True)
class Gain:
    """command of actuator ``actuator`` += -value (signal - its steady value).  ``actuator``
    is the actuator's name, as the config's gains are keyed (``Gain("rudder", "psi", 0.8)``),
    or its index in ``Control.actuators``; the ``Control`` resolves a name to the index."""

    actuator: int | str
    signal: str
    value: ArrayLike

    def __post_init__(self) -> None:
        if isinstance(self.actuator, str):
            checks.label(self.actuator, "actuator", "an actuator's name, or its index", nonempty=True)
        elif isinstance(self.actuator, bool) or not isinstance(self.actuator, (int, np.integer)) or self.actuator < 0:
            raise checks.fail("actuator", "must be the name or index of an actuator", "an actuator's name such as "
                              "'rudder', or an int >= 0 (its place in Control.actuators)", checks.show(self.actuator))
        if not isinstance(self.signal, str) or not is_signal(self.signal):
            raise checks.fail("signal", "unknown signal", f"one of {', '.join(SIGNALS)}, or int_ and one of them for "
                              "its integral (e.g. int_psi)", checks.show(self.signal))
        checks.number(self.value, "value", f"a gain on {self.signal} (command = -gain (signal - its steady value))")


# Design requirements on the loops (``Control.requirements``; docs/autopilot.md,
# "Requirements"): quantity -> (unit, whether it is one loop's or the whole closed loop's).
REQUIREMENT_QUANTITIES = {"gain_margin_db": ("dB", "loop"), "phase_margin_deg": ("deg", "loop"),
                          "delay_margin_s": ("s", "loop"), "disk_alpha": ("1", "loop"),
                          "min_decay_rate": ("1/s", "closed_loop")}
ALL_LOOPS = "all"


@dataclass(frozen=True)
class Requirement:
    """A requirement on the loop of actuator ``loop`` (its name; ``"all"``: every loop, and
    for ``min_decay_rate`` the whole closed loop): ``quantity`` (``REQUIREMENT_QUANTITIES``)
    at least ``value`` (> 0, in the quantity's unit).  A gain margin of g dB asks for both
    sides: the loop stays stable for every gain factor in [10^(-g/20), 10^(g/20)]."""

    loop: str
    quantity: str
    value: float

    def __post_init__(self) -> None:
        checks.label(self.loop, "loop", "an actuator's name, or 'all'", optional=False, nonempty=True)
        if self.quantity not in REQUIREMENT_QUANTITIES:
            raise checks.fail("quantity", "unknown requirement", f"one of {', '.join(REQUIREMENT_QUANTITIES)}",
                              repr(self.quantity))
        if REQUIREMENT_QUANTITIES[self.quantity][1] == "closed_loop" and self.loop != ALL_LOOPS:
            raise checks.fail("loop", f"{self.quantity} is a requirement on the whole closed loop",
                              f"loop={ALL_LOOPS!r}", repr(self.loop))
        unit = REQUIREMENT_QUANTITIES[self.quantity][0]
        x = float(checks.number(self.value, "value", f"a {self.quantity} in {unit}, > 0", positive=True))
        if self.quantity == "phase_margin_deg" and x > 180:
            raise checks.fail("value", "a phase margin is at most 180 degrees", "a phase margin in deg, "
                              "0 < value <= 180", checks.show(self.value))
        object.__setattr__(self, "value", x)


@dataclass(frozen=True)
class Control:
    """A vehicle's controller: energy shaping, actuators and the gains of the law."""

    shaping: Shaping | None = None
    actuators: tuple[Actuator, ...] = ()
    gains: tuple[Gain, ...] = ()
    requirements: tuple[Requirement, ...] = ()
    schedule: GainSchedule | None = None      # gains by speed, resolved by ``scheduled``

    def __post_init__(self) -> None:
        if self.shaping is not None:
            checks.instance(self.shaping, "shaping", Shaping, "a Shaping")
        for key, kind in (("actuators", Actuator), ("gains", Gain), ("requirements", Requirement)):
            items = getattr(self, key)
            if not isinstance(items, (tuple, list)) or not all(isinstance(x, kind) for x in items):
                raise checks.fail(key, f"must be a list of {kind.__name__} objects", f"e.g. {key}=[{kind.__name__}(...)]",
                                  checks.show(items))
            object.__setattr__(self, key, tuple(items))
        names: dict[str, int] = {}
        fins: dict[int, int] = {}
        states: dict[str, int] = {}
        for k, a in enumerate(self.actuators):
            if a.name in names:
                raise checks.fail(f"actuators[{k}].name", "duplicate actuator name",
                                  f"a name not already used by actuators[{names[a.name]}]", repr(a.name))
            names[a.name] = k
            self._check_servo_states(k, a, states)
            if a.fin is not None:
                if a.fin in fins:
                    raise checks.fail(f"actuators[{k}].fin", f"fin {a.fin} is already the actuator at actuators"
                                      f"[{fins[a.fin]}]", "each fin in one actuator", str(a.fin))
                fins[a.fin] = k
        gains = []
        for k, g in enumerate(self.gains):
            if isinstance(g.actuator, str):
                if g.actuator not in names:
                    raise checks.fail(f"gains[{k}].actuator", "no actuator has this name",
                                      f"one of {', '.join(names) or '(no actuators)'}", repr(g.actuator))
                g = Gain(names[g.actuator], g.signal, g.value)
            gains.append(g)
        object.__setattr__(self, "gains", tuple(gains))
        if self.schedule is not None:
            self._resolve_schedule(names)
        for k, g in enumerate(self.gains):
            if g.actuator >= len(self.actuators):
                raise checks.fail(f"gains[{k}].actuator", "no actuator has this index",
                                  f"an index below {len(self.actuators)} (the actuators: {', '.join(names) or 'none'})",
                                  str(g.actuator))
        # An actuator's name, not only a loop's: a requirement on a loop whose gains are zero at
        # some points of a batch (``gain_groups`` drops them there) simply fails there.
        for k, r in enumerate(self.requirements):
            if r.loop != ALL_LOOPS and r.loop not in names:
                raise checks.fail(f"requirements[{k}].loop", "no actuator has this name",
                                  f"'{ALL_LOOPS}' or one of {', '.join(names) or '(no actuators)'}", repr(r.loop))

    def _resolve_schedule(self, names: dict[str, int]) -> None:
        """The schedule's actuators by index; a schedule beside fixed gains is refused."""
        checks.instance(self.schedule, "schedule", GainSchedule, "a GainSchedule")
        if self.gains:
            raise checks.fail("schedule", "a gain schedule and fixed gains together", "either gains or schedule "
                              "(put every gain into the schedule)", "both")
        entries = []
        for k, g in enumerate(self.schedule.gains):
            a = g.actuator
            if isinstance(a, str):
                if a not in names:
                    raise checks.fail(f"schedule.gains[{k}].actuator", "no actuator has this name",
                                      f"one of {', '.join(names) or '(no actuators)'}", repr(a))
                a = names[a]
            if not is_signal(g.signal):
                raise checks.fail(f"schedule.gains[{k}].signal", "unknown signal", f"one of {', '.join(SIGNALS)}, "
                                  "or int_ and one of them", checks.show(g.signal))
            entries.append(replace(g, actuator=a))
        object.__setattr__(self, "schedule", replace(self.schedule, gains=tuple(entries)))

    @staticmethod
    def _check_servo_states(k: int, actuator: Actuator, states: dict[str, int]) -> None:
        """Refuse an actuator whose servo's state names another servo's (``a`` with a
        second-order servo has ``servo_a_rate``, the deflection of an actuator ``a_rate``)."""
        if actuator.servo is None:
            return
        for name in servo_state_names(actuator.name, actuator.servo.order):
            if name in states:
                raise checks.fail(f"actuators[{k}].name", f"its servo's state {name} is already a state of the servo "
                                  f"of actuators[{states[name]}]", "a name whose servo states (servo_NAME, "
                                  "servo_NAME_rate) no other servo has", repr(actuator.name))
            states[name] = k

    def batch_shape(self) -> tuple[int, ...]:
        shapes = [np.shape(g.value) for g in self.gains]
        shapes += [a.servo.batch_shape() for a in self.actuators if a.servo is not None]
        shapes += [np.shape(a.delay) for a in self.actuators]
        if self.shaping is not None:
            shapes.append(self.shaping.batch_shape())
        if self.schedule is not None:
            shapes.append(self.schedule.batch_shape())
        return np.broadcast_shapes(*shapes) if shapes else ()

    @property
    def signals(self) -> tuple[str, ...]:
        """The signals the law uses (a schedule's too: it gives the same law at every speed), in
        ``SIGNALS`` order, each integral after its signal."""
        used = {g.signal for g in self.gains} | {g.signal for g in (self.schedule.gains if self.schedule else ())}
        order = [s for base in SIGNALS for s in (base, INTEGRAL_PREFIX + base) if s in used]
        return tuple(order)

    @property
    def extra_states(self) -> tuple[str, ...]:
        """The states the closed loop adds to the reduced one: psi and z where a signal needs
        them (directly or integrated), then one integrator per integrated signal, then the
        servo states (``servo_states``)."""
        bases = {s[len(INTEGRAL_PREFIX):] if s.startswith(INTEGRAL_PREFIX) else s for s in self.signals}
        carried = tuple(c for c in CARRIED if c in bases)
        return carried + tuple(s for s in self.signals if s.startswith(INTEGRAL_PREFIX)) + self.servo_states

    @property
    def servos(self) -> tuple[int, ...]:
        """The actuators whose servo is a state of the closed loop: those with a servo that a
        gain drives (one that no gain drives has no command, and its servo stays at rest)."""
        return tuple(a for a in self.controlled if self.actuators[a].servo is not None)

    def extra_state_units(self) -> dict[str, str]:
        """The SI unit of each of ``extra_states``: a signal's for psi, z and the integrators
        (``signal_unit``); a servo's deflection in rad (a torque actuator's in its unit of
        command, 1), its rate per s."""
        units = {name: signal_unit(name) for name in self.extra_states if is_signal(name)}
        for a in self.servos:
            act = self.actuators[a]
            base = "rad" if act.fin is not None else "1"
            units.update(zip(servo_state_names(act.name, act.servo.order), (base, f"{base}/s")))
        return units

    def servo_columns(self) -> dict[int, int]:
        """Actuator index -> the place of its servo's deflection in ``extra_states`` (its rate,
        for a second-order servo, is next)."""
        out, k = {}, len(self.extra_states) - len(self.servo_states)
        for a in self.servos:
            out[a] = k
            k += self.actuators[a].servo.order
        return out

    @property
    def servo_states(self) -> tuple[str, ...]:
        """The servos' states (``servo_state_names``), in actuator order."""
        return tuple(name for a in self.servos
                     for name in servo_state_names(self.actuators[a].name, self.actuators[a].servo.order))

    @property
    def delayed(self) -> tuple[int, ...]:
        """The loops (``controlled``) whose command is delayed somewhere in the batch."""
        return tuple(a for a in self.controlled if self.actuators[a].delayed)

    def delays(self, shape: tuple[int, ...] = ()) -> Array:
        """Each actuator's delay T (s) as (shape, n_actuators)."""
        if not self.actuators:
            return np.zeros(shape + (0,))
        return np.stack([np.broadcast_to(np.asarray(a.delay, float), shape) for a in self.actuators], axis=-1)

    @property
    def controlled(self) -> tuple[int, ...]:
        """The actuators that have gains (the loops; a schedule's too), in actuator order."""
        scheduled = {g.actuator for g in self.schedule.gains} if self.schedule is not None else set()
        return tuple(sorted({g.actuator for g in self.gains} | scheduled))

    def gain_matrix(self, shape: tuple[int, ...] = ()) -> Array:
        """The gains as (shape, n_actuators, n_signals), columns in ``signals`` order."""
        signals = self.signals
        out = np.zeros(shape + (len(self.actuators), len(signals)))
        for g in self.gains:
            out[..., g.actuator, signals.index(g.signal)] += np.broadcast_to(np.asarray(g.value, float), shape)
        return out

    @property
    def attitude_readers(self) -> tuple[str, ...]:
        """What in the law reads Gamma, as config keys: ``gains.<actuator>.<signal>`` for each
        gain on phi, theta, psi or z (or an integral of one) that is non-zero somewhere in the
        batch, and ``shaping.potential`` where W depends on Gamma.  Where it is empty, the
        closed loop's equilibria need no steady Gamma (Gamma_dot = Gamma x Omega may be
        non-zero at l = 0)."""
        out = [f"gains.{self.actuators[g.actuator].name}.{g.signal}" for g in self.gains
               if (g.signal[len(INTEGRAL_PREFIX):] if g.signal.startswith(INTEGRAL_PREFIX) else g.signal)
               in ATTITUDE_SIGNALS and np.any(np.asarray(g.value) != 0)]
        out += [f"schedule.gains.{self.actuators[g.actuator].name}.{g.signal}" for g in
                (self.schedule.gains if self.schedule is not None else ())
                if (g.signal[len(INTEGRAL_PREFIX):] if g.signal.startswith(INTEGRAL_PREFIX) else g.signal)
                in ATTITUDE_SIGNALS and any(np.any(np.asarray(v) != 0) for v in g.values)]
        if self.shaping is not None and self.shaping.potential:
            out.append("shaping.potential")
        return tuple(out)

    @property
    def uses_attitude(self) -> bool:
        """Whether the law or the shaping depends on Gamma (then Gamma cannot be dropped at l = 0)."""
        bases = {s[len(INTEGRAL_PREFIX):] if s.startswith(INTEGRAL_PREFIX) else s for s in self.signals}
        return bool(bases & {"phi", "theta", "psi", "z"}) or (self.shaping is not None and self.shaping.potential)


def nonzero_gains(control: Control) -> Control:
    """``control`` without the gains that are zero at every point of its batch: a zero
    gain is no gain (no signal, no carried state, no integrator)."""
    return replace(control, gains=tuple(g for g in control.gains if np.any(np.asarray(g.value) != 0)))


def gain_groups(control: Control, n: int) -> list[tuple[NDArray[np.intp], Control]]:
    """The n points grouped by which gains are non-zero there, each group with the control
    (still over all n points) without the gains that are zero on it: a zero gain is no
    gain.  It adds no signal, no carried heading or depth, no integrator and so no zero
    eigenvalue, and it reads no attitude: psi = 0 beside r = 4 is the loop of r = 4 alone
    (issue 27)."""
    if not control.gains:
        return [(np.arange(n), control)]
    nonzero = np.stack([np.broadcast_to(np.asarray(g.value, float) != 0, (n,)) for g in control.gains], axis=-1)
    return [(members, replace(control, gains=tuple(g for g, keep in zip(control.gains, nonzero[members[0]]) if keep)))
            for members in same_rows(nonzero)]


# --------------------------------------------------------------------------- batches

def resolve_fins(control: Control, fin_names: tuple[str, ...]) -> Control:
    """``control`` with each actuator's fin given by name replaced by its index in
    ``fin_names`` (the hydrodynamics' fins, in order); ModelError for a name no fin has."""
    if not any(isinstance(a.fin, str) for a in control.actuators):
        return control
    actuators = []
    for k, a in enumerate(control.actuators):
        if isinstance(a.fin, str):
            if a.fin not in fin_names:
                where = f"the fins are {', '.join(fin_names)}" if fin_names else "the vehicle has no hydrodynamics fins"
                raise checks.fail(f"control.actuators[{k}].fin", "no hydrodynamics fin has this name",
                                  f"the name of a fin of hydrodynamics.fins ({where}), or a torque actuator",
                                  repr(a.fin))
            a = replace(a, fin=fin_names.index(a.fin))
        actuators.append(a)
    return replace(control, actuators=tuple(actuators))


def _map_control(control: Control, fn_scalar, fn_vector, fn_matrix) -> Control:
    """The control with every numeric field mapped (gains, a schedule's values, shaping's w,
    K and W_q, the actuators' delays and servos)."""
    shaping = control.shaping
    if shaping is not None:
        shaping = Shaping(fn_matrix(shaping.kinetic), fn_vector(shaping.linear), fn_matrix(shaping.quadratic))
    gains = tuple(Gain(g.actuator, g.signal, fn_scalar(g.value)) for g in control.gains)
    actuators = tuple(replace(a, delay=fn_scalar(a.delay)) if a.servo is None else replace(a, delay=fn_scalar(a.delay),
                      servo=Servo(fn_scalar(a.servo.bandwidth), None if a.servo.damping is None
                                  else fn_scalar(a.servo.damping)))
                      for a in control.actuators)
    schedule = control.schedule
    if schedule is not None:
        schedule = replace(schedule, gains=tuple(replace(g, values=tuple(fn_scalar(v) for v in g.values))
                                                 for g in schedule.gains))
    return replace(control, shaping=shaping, actuators=actuators, gains=gains, schedule=schedule)


def scheduled(control: Control, speed: ArrayLike) -> Control:
    """``control`` with its schedule's gains at ``speed`` (m/s, any shape: the motions'
    speeds) as ordinary gains (``physics.schedule``), batched over the speeds and over any
    batch of the schedule's own values; a control without one is itself."""
    if control.schedule is None:
        return control
    values = control.schedule.values_at(speed)
    gains = tuple(Gain(g.actuator, g.signal, values[..., k] if values.ndim > 1 else float(values[k]))
                  for k, g in enumerate(control.schedule.gains))
    return replace(control, gains=gains, schedule=None)


def broadcast_control(control: Control, shape: tuple[int, ...]) -> Control:
    """Every coefficient broadcast to batch ``shape`` and flattened to one batch axis, so
    that it lines up with a flattened batch of states (a scalar control stays scalar)."""
    if control.batch_shape() == ():
        return control
    n = int(np.prod(shape))

    def flat(trailing: int):
        return lambda x: np.broadcast_to(np.asarray(x, float), shape + np.shape(x)[np.ndim(x) - trailing:]) \
            .reshape((n,) + np.shape(x)[np.ndim(x) - trailing:])
    return _map_control(control, flat(0), flat(1), flat(2))


def take_control(control: Control, index: NDArray[np.intp]) -> Control:
    """The sub-batch ``index`` of a flattened control (``broadcast_control``); scalar: itself."""
    if control.batch_shape() == ():
        return control

    def pick(trailing: int):
        return lambda x: np.asarray(x)[index] if np.ndim(x) > trailing else x
    return _map_control(control, pick(0), pick(1), pick(2))


