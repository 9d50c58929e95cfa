"""The vehicle description the core works on: plain floats (or arrays) in SI units."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from typing import TYPE_CHECKING

from vehstab.physics.forces import Hydrodynamics

if TYPE_CHECKING:
    from vehstab.physics.control import Control


@dataclass(frozen=True)
class Vehicle:
    """A neutrally buoyant ellipsoidal vehicle (Leonard 1997, section 2).

    Every numeric field may be a float or an array; arrays broadcast against each other
    over leading batch axes (``semiaxes`` and ``inertia`` have a trailing axis of 3).

    Parameters
    ----------
    semiaxes
        Ellipsoid semiaxes a1, a2, a3 along b1, b2, b3, in m, shape ``(..., 3)``.
    fluid_density
        Fluid density rho, in kg/m^3.
    gravity
        Gravitational acceleration g, in m/s^2.
    mass
        Vehicle mass in kg, or None for the displaced mass rho*(4/3)*pi*a1*a2*a3
        (exact neutral buoyancy).
    cg_offset
        l, in m: the centre of gravity sits at l*e3 from the centre of buoyancy;
        l > 0 is bottom-heavy.
    inertia
        Body inertia about the CB, diag(I1, I2, I3) in kg m^2, shape ``(..., 3)``, or
        None for a homogeneous solid ellipsoid of mass ``mass``.
    name
        A label, not used in any computation.
    hydrodynamics
        The forces beyond the ideal fluid (``physics.forces.Hydrodynamics``: SNAME
        derivatives and fins), or None for Leonard's ideal-fluid model alone.
    added_mass
        The added-mass matrix M_A in SNAME order (u, v, w, p, q, r), shape ``(..., 6, 6)``,
        symmetric, in kg, kg m and kg m^2: M_A = -[[X_udot, X_vdot, ...], ..., [..., N_rdot]]
        (docs/physics.md, "Hydrodynamic forces, fins and thrust").  None for Lamb's ellipsoid values,
        diag(A, B, C, P, Q, R).
    control
        The vehicle's controller (``physics.control.Control``: energy shaping, actuators,
        gains), or None for the uncontrolled vehicle.
    """

    semiaxes: ArrayLike
    fluid_density: ArrayLike = 1025.0
    gravity: ArrayLike = 9.81
    mass: ArrayLike | None = None
    cg_offset: ArrayLike = 0.0
    inertia: ArrayLike | None = None
    name: str | None = None
    hydrodynamics: Hydrodynamics | None = None
    added_mass: ArrayLike | None = None
    control: "Control | None" = None

    def batch_shape(self) -> tuple[int, ...]:
        """The broadcast batch shape of all fields (``()`` for a single vehicle)."""
        shapes = [np.shape(self.semiaxes)[:-1], np.shape(self.fluid_density),
                  np.shape(self.gravity), np.shape(self.cg_offset)]
        if self.mass is not None:
            shapes.append(np.shape(self.mass))
        if self.inertia is not None:
            shapes.append(np.shape(self.inertia)[:-1])
        if self.added_mass is not None:
            shapes.append(np.shape(self.added_mass)[:-2])
        if self.hydrodynamics is not None:
            shapes.append(self.hydrodynamics.batch_shape())
        if self.control is not None:
            shapes.append(self.control.batch_shape())
        return np.broadcast_shapes(*shapes)
