"""How large a coefficient may be: bounds in the vehicle's own units.

``semiaxes``, ``fluid_density`` and ``gravity`` have absolute ranges; a hydrodynamic
derivative, a fin's size or an added-mass coefficient has units that depend on the term,
so its bound is set in the vehicle's own units: the displaced mass m_f = rho (4/3) pi a1 a2 a3,
the largest semiaxis a and the Froude time tau = sqrt(a / g).  A coefficient in kg m^alpha
s^beta may be at most COEFFICIENT_RANGE m_f a^alpha tau^beta in magnitude: a damping rate of
1e6 / tau, a fin of 1e6 a^2, an added mass of 1e6 m_f.  Beyond that the model means nothing
and the arithmetic is not safe: N_r = 1e155 kg m^2/s made a growth tolerance of inf 1/s,
and a lift slope of 1e308 an overflow.  Real coefficients are within 1e2 of these units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

COEFFICIENT_RANGE = 1e6


@dataclass(frozen=True)
class VehicleUnits:
    """m_f (kg), a (m) and tau (s) of a vehicle (module docstring)."""

    mass: float
    length: float
    time: float

    @classmethod
    def of(cls, semiaxes: tuple[float, float, float], fluid_density: float, gravity: float) -> "VehicleUnits":
        a = max(semiaxes)
        mass = fluid_density * (4.0 / 3.0) * math.pi * semiaxes[0] * semiaxes[1] * semiaxes[2]
        return cls(mass, a, math.sqrt(a / gravity))

    def limit(self, mass_power: int, alpha: int, beta: int) -> float:
        """The largest magnitude of a coefficient in kg^mass_power m^alpha s^beta."""
        return COEFFICIENT_RANGE * self.mass**mass_power * self.length**alpha * self.time**beta


def limit_text(limit: float, unit: str) -> str:
    """How a bound is stated in a message: ``|value| <= 6.9e+07 kg m^2/s (1e6 in the
    vehicle's units)``."""
    return (f"|value| <= {limit:.3g} {unit} (1e{math.log10(COEFFICIENT_RANGE):.0f} in the vehicle's own units: "
            "displaced mass, largest semiaxis and sqrt(a/g))")


def vehicle_units(vehicle: object) -> VehicleUnits:
    """``VehicleUnits`` of a (single) ``Vehicle``."""
    semi = tuple(float(x) for x in vehicle.semiaxes)
    return VehicleUnits.of(semi, float(vehicle.fluid_density), float(vehicle.gravity))


# The SI exponents (kg, m, s) of a controller's numbers (docs/configuration.md, "control"):
# a signal's, an actuator command's (a fin's deflection in rad, a torque actuator's N m), and
# a shaping entry's (K in 1/kg, w and W_q in N m).  A gain's is its command's minus its
# signal's; an integral's signal has one more power of s.
SIGNAL_EXPONENTS = {"u": (0, 1, -1), "v": (0, 1, -1), "w": (0, 1, -1), "p": (0, 0, -1), "q": (0, 0, -1),
                    "r": (0, 0, -1), "phi": (0, 0, 0), "theta": (0, 0, 0), "psi": (0, 0, 0), "z": (0, 1, 0)}
COMMAND_EXPONENTS = {"fin": (0, 0, 0), "torque": (1, 2, -2)}
SHAPING_EXPONENTS = {"kinetic": (-1, 0, 0), "linear": (1, 2, -2), "quadratic": (1, 2, -2)}
INTEGRAL_PREFIX = "int_"


def gain_exponents(kind: str, signal: str) -> tuple[int, int, int]:
    """(kg, m, s) exponents of a gain of an actuator of ``kind`` ("fin" or "torque") on
    ``signal`` (``int_X``: X's, times s): the command's unit over the signal's."""
    integral = signal.startswith(INTEGRAL_PREFIX)
    base = SIGNAL_EXPONENTS[signal[len(INTEGRAL_PREFIX):] if integral else signal]
    below = (base[0], base[1], base[2] + (1 if integral else 0))
    return tuple(c - s for c, s in zip(COMMAND_EXPONENTS[kind], below))


def gain_limit(units: VehicleUnits, kind: str, signal: str, axis_size: float = 1.0) -> float:
    """The largest |gain| of an actuator of ``kind`` on ``signal``: COEFFICIENT_RANGE in the
    vehicle's units; a torque actuator's over the size of its axis (N m per unit command),
    so that the torque per unit signal is what is bounded.  A gain of 1e300 overflowed the
    closed loop's matrix (issue 27); real autopilot gains are within 1e2 of these units."""
    return units.limit(*gain_exponents(kind, signal)) / (axis_size if kind == "torque" else 1.0)


def shaping_limit(units: VehicleUnits, part: str) -> float:
    """The largest magnitude of an entry of the shaping's ``part`` (kinetic K, linear w or
    quadratic W_q): COEFFICIENT_RANGE in the vehicle's units (1/m_f; m_f a g)."""
    return units.limit(*SHAPING_EXPONENTS[part])
