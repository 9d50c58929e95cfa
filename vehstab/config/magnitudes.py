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
