"""The vehicle description the core works on: plain floats (or arrays) in SI units.

A ``Vehicle`` checks its fields when it is built (``physics.checks``: the config's rules and
words), so that one built directly is refused where the config would refuse it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from vehstab.physics import checks
from vehstab.physics.control import Control, resolve_fins
from vehstab.physics.forces import Hydrodynamics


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

    Raises
    ------
    ModelError
        A field the config would refuse, with the config's words and the field's name
        (``inertia[0]: must be > 0 (got -1); expected a positive moment of inertia in kg
        m^2``): text or booleans for numbers; a non-finite value; a semiaxis, density or
        gravity that is not positive or is outside the config's range; a mass that is not
        positive or not within 2 % of the displaced mass (neutral buoyancy); moments of
        inertia that are not positive or violate the triangle inequality; an added-mass
        matrix that is not 6x6, finite and symmetric; a fin actuator without its fin; or
        batch shapes that do not broadcast.  A kinetic energy that is not positive definite
        (a CG offset the inertia cannot carry) is a property of the point, not of a field:
        the result reports it (``error``), as a sweep does at the points where it occurs.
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
    control: Control | None = None

    def __post_init__(self) -> None:
        check_vehicle(self)

    def to_yaml(self, motions: Sequence[object] | None = None) -> str:
        """The vehicle (and ``motions``, its ``equilibria``; None: none, the config's default
        set) as config YAML that ``load_config`` reads back to an equal vehicle, in the
        config's units and spellings (a fin's limit in degrees, fins and actuators by name;
        ``physics.config_document``).  A batched vehicle is refused: a config is one vehicle."""
        from vehstab.physics.config_document import vehicle_document, yaml_text

        if self.batch_shape() != ():
            raise checks.fail("", "a batched vehicle has no single config", "a Vehicle of scalar fields (take one "
                              "point of the batch first)", f"batch shape {self.batch_shape()}")
        return yaml_text(vehicle_document(self, motions))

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


def check_vehicle(v: Vehicle) -> None:
    """Refuse a field the config would refuse (``Vehicle``'s Raises), in the config's order."""
    checks.label(v.name, "name")
    rho = checks.number(v.fluid_density, "fluid_density", checks.FLUID_DENSITY, positive=True,
                        bounds=checks.DENSITY_RANGE, unit="kg/m^3")
    checks.number(v.gravity, "gravity", checks.GRAVITY, positive=True, bounds=checks.GRAVITY_RANGE, unit="m/s^2")
    semi = checks.vector(v.semiaxes, "semiaxes", checks.SEMIAXES, checks.SEMIAXIS, positive=True,
                         bounds=checks.SEMIAXIS_RANGE, unit="m")
    if v.mass is not None:
        mass = checks.number(v.mass, "mass", checks.MASS, positive=True)
        problem = checks.neutral_buoyancy_problem(mass, checks.displaced_mass(semi, rho))
        if problem is not None:
            raise problem.error()
    checks.number(v.cg_offset, "cg_offset", checks.CG_OFFSET)
    if v.inertia is not None:
        inertia = checks.vector(v.inertia, "inertia", checks.INERTIA, checks.MOMENT, positive=True)
        problem = checks.triangle_problem(inertia)
        if problem is not None:
            raise problem.error()
    if v.hydrodynamics is not None:
        checks.instance(v.hydrodynamics, "hydrodynamics", Hydrodynamics, "a Hydrodynamics (derivatives and fins)")
    if v.added_mass is not None:
        matrix = checks.numbers(v.added_mass, "added_mass", "the 6x6 added-mass matrix M_A in SNAME order, in SI",
                                (6, 6))
        checks.check_values(matrix, "added_mass", "finite added-mass coefficients in SI")
        problem = checks.symmetric_problem(matrix, "added_mass", expected="M_A = M_A^T (e.g. Y_rdot = N_vdot)")
        if problem is not None:
            raise problem.error()
    if v.control is not None:
        checks.instance(v.control, "control", Control, "a Control (shaping, actuators, gains)")
        fins = () if v.hydrodynamics is None else v.hydrodynamics.fins
        object.__setattr__(v, "control", resolve_fins(v.control, tuple(f.name for f in fins)))
        for k, actuator in enumerate(v.control.actuators):
            if actuator.fin is not None and actuator.fin >= len(fins):
                raise checks.fail(f"control.actuators[{k}].fin", f"fin actuators need the hydrodynamics' fins, and "
                                  f"there are {len(fins)}", "the index of a fin of hydrodynamics.fins, or a torque "
                                  "actuator", str(actuator.fin))
    try:
        v.batch_shape()
    except ValueError:
        shapes = {name: np.shape(getattr(v, name)) for name in ("semiaxes", "fluid_density", "gravity", "mass",
                                                                 "cg_offset", "inertia", "added_mass")
                  if getattr(v, name) is not None}
        raise checks.fail("", "the fields' batch shapes do not broadcast against each other",
                          "array fields whose leading (batch) axes broadcast (semiaxes and inertia have a trailing "
                          "axis of 3, added_mass two of 6)", ", ".join(f"{k} {s}" for k, s in shapes.items())) from None
