"""Relative equilibria (steady motions): the families a user can request.

A family turns a motion request into the state mu_e = (Pi, P, Gamma) of a relative
equilibrium.  ``FAMILIES`` maps the family name used in configs to its request type and
builder, so a new family is one more entry, not another branch in the pipeline.

Builders are batched.  Where a request admits no equilibrium at some batch points (an
oblique motion whose Munk moment no tilt can balance), those rows of the state are NaN and
the pipeline reports them with the family's ``infeasible`` message; a sweep then carries
on with the other points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, ClassVar

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ModelError
from vehstab.physics import checks
from vehstab.physics.angles import angle_text
from vehstab.physics.dynamics import attitude_turns, cross, momentum_rates
from vehstab.physics.mass_properties import MassProperties
from vehstab.physics.motion_names import AXIS_NAMES, BRANCH_NAMES, PLANE_NAMES

Array = NDArray[np.float64]


@dataclass(frozen=True)
class AxialMotion:
    """Translation along body axis b_(axis+1) at ``speed`` with ``spin`` about the same axis.

    Covers Leonard's three theorems: with l = 0 any axis may spin (Theorem 1); with
    l != 0 and Gamma = e3, b1 and b2 allow translation without spin (Theorem 2, eq. (34))
    and b3 allows rise or fall with spin (Theorem 3, eq. (37)).

    Parameters
    ----------
    name
        Unique label of the motion.
    axis
        ``"b1"``, ``"b2"`` or ``"b3"`` as configs spell it, or 0, 1, 2 (an int, or an int
        array for a batch); stored as the number.
    speed
        Signed speed U along the axis, m/s.
    spin
        Signed spin rate omega about the axis, rad/s.

    Raises
    ------
    ModelError
        A name that is not a non-empty string, an axis that is not one of those, or a speed
        or spin that is not a finite number (the config's words, naming the field).
    """

    name: str
    axis: object
    speed: object = 0.0
    spin: object = 0.0
    family: ClassVar[str] = "axial"

    def __post_init__(self) -> None:
        checks.label(self.name, "name", checks.MOTION_LABEL, optional=False, nonempty=True)
        object.__setattr__(self, "axis", _axis(self.axis))
        checks.number(self.speed, "speed", checks.SPEED, bounds=checks.SPEED_BOUNDS, unit="m/s")
        checks.number(self.spin, "spin", checks.SPIN, bounds=checks.SPIN_BOUNDS, unit="rad/s")

    def parameters(self) -> dict[str, object]:
        """The numeric inputs of this motion, by the names a sweep uses."""
        return {"axis": self.axis, "speed": self.speed, "spin": self.spin}

    def __repr__(self) -> str:
        return (f"AxialMotion(name={self.name!r}, axis={_names(self.axis, AXIS_NAMES)!r}, speed={self.speed!r}, "
                f"spin={self.spin!r})")


@dataclass(frozen=True)
class SteadyState:
    """What a family builds: the state mu_e = (Pi, P, Gamma), (..., 9), and, where the
    family knows them exactly, the velocities (Omega, v) of the motion, (..., 6) (None
    otherwise).  (Omega, v) rebuilt from mu_e through the inverse inertia carry round-off
    (u ~ 1e-18 m/s where the motion has u = 0), and a force that is not differentiable at
    u = 0, such as a fin's lift -k |u| (w - x q), must know whether u is zero."""

    state: Array
    velocities: Array | None


def axial_state(mp: MassProperties, motion: AxialMotion) -> Array:
    """State of an axial relative equilibrium, shape (..., 9), with Gamma = e3."""
    return axial_steady(mp, motion).state


def axial_steady(mp: MassProperties, motion: AxialMotion) -> SteadyState:
    """State of an axial relative equilibrium, shape (..., 9), with Gamma = e3, and its
    velocities Omega = omega e_k, v = U e_k.

    Omega = omega e_k and v = U e_k give Pi = J Omega + D v and P = M v + D^T Omega
    (docs/physics.md, "Energy, momenta and equations").  For l = 0 the first six entries are the Kirchhoff state.

    Raises
    ------
    ModelError
        If l != 0 and a horizontal axis (b1, b2) is asked to spin: gravity's moment then
        turns the body, so this is not a relative equilibrium.
    """
    shape = np.broadcast_shapes(mp.batch_shape, np.shape(motion.axis), np.shape(motion.speed),
                                np.shape(motion.spin))
    axis = np.broadcast_to(np.asarray(motion.axis, dtype=int), shape)
    speed = np.broadcast_to(np.asarray(motion.speed, dtype=float), shape)
    spin = np.broadcast_to(np.asarray(motion.spin, dtype=float), shape)
    if np.any((axis < 0) | (axis > 2)):
        raise ModelError(f"axis must be 0, 1 or 2 (b1, b2, b3); got {np.unique(axis).tolist()}")
    cg = np.broadcast_to(mp.cg_offset, shape)
    unit = np.eye(3)[axis]                                   # (..., 3)
    omega = spin[..., None] * unit
    gamma = np.broadcast_to(np.array([0.0, 0.0, 1.0]), shape + (3,))
    # Gravity reads Gamma where l != 0; a controller that reads it is refused by the
    # closed loop's own check (``pipeline.analysis``), the same rule.
    bad = (cg != 0.0) & attitude_turns(omega, gamma)
    if np.any(bad):
        raise ModelError(
            f"spin about horizontal axis {AXIS_NAMES[int(axis[bad].flat[0])]} with cg_offset != 0 "
            "is not a relative equilibrium: gravity's moment would turn the body; "
            "use spin 0, axis b3, or cg_offset 0")
    v = speed[..., None] * unit
    momenta = np.einsum("...ij,...j->...i", np.broadcast_to(mp.inertia_matrix, shape + (6, 6)),
                        np.concatenate([omega, v], axis=-1))
    pi, p = momenta[..., 0:3], momenta[..., 3:6]
    _check_axial_balance(pi, p, omega, v, axis)
    return SteadyState(np.concatenate([pi, p, gamma], axis=-1), np.concatenate([omega, v], axis=-1))


# Relative size below which a residual moment or force of a requested motion counts as
# round-off.  In Leonard's diagonal case the residuals are exactly zero.
COUPLING_RTOL = 1e-9


def _check_axial_balance(pi: Array, p: Array, omega: Array, v: Array, axis: Array) -> None:
    """Refuse an axial motion that added-mass couplings break (Gamma = e3 given).

    Omega = omega e_k, v = U e_k is steady iff P x Omega = 0 and Pi x Omega + P x v = 0
    (``dynamics.momentum_rates``): with couplings, P = D^T Omega + M v or Pi = J Omega + D v
    can leave b_k (M e_k not parallel to e_k, say), and then a moment or force turns the body.
    """
    rates = momentum_rates(np.concatenate([pi, p], axis=-1), omega, v)
    moment, force = rates[..., 0:3], rates[..., 3:6]
    norm = lambda x: np.linalg.norm(x, axis=-1)                 # noqa: E731
    bad_force = norm(force) > COUPLING_RTOL * norm(p) * norm(omega)
    bad_moment = norm(moment) > COUPLING_RTOL * (norm(pi) * norm(omega) + norm(p) * norm(v))
    for bad, what, value, unit in ((bad_force, "P x Omega", force, "N"),
                                   (bad_moment, "Pi x Omega + P x v", moment, "N m")):
        if np.any(bad):
            i = np.argwhere(bad)[0] if bad.ndim else ()
            raise ModelError(
                f"the added-mass couplings break the axial motion along {AXIS_NAMES[int(axis[tuple(i)])]}: "
                f"{what} = {np.array2string(value[tuple(i)], precision=4)} {unit} is not zero (P = D^T Omega + M v "
                "and Pi = J Omega + D v must lie along the motion's axis, e.g. M e_k parallel to e_k); expected "
                "a motion the couplings allow (e.g. spin 0), or family: state with refine: true for the nearby "
                "steady motion")




def _names(code: object, names: tuple[str, ...]) -> object:
    """A stored code (or an array of them) as the config spells it, for a repr: 0 -> 'b1'."""
    if np.ndim(code) == 0:
        return names[int(code)]
    return np.asarray(names, dtype=object)[np.asarray(code, dtype=int)].tolist()


def _axis(value: object) -> object:
    """An axis as configs spell it (b1, b2, b3) or as its number; whole numbers only."""
    return checks.choice(value, "axis", AXIS_NAMES, (0, 1, 2), " (or 0, 1, 2)", what="unknown axis")


@dataclass(frozen=True)
class ObliqueMotion:
    """Steady translation without spin, with the velocity in the b_k-b3 plane.

    v = U (cos(theta) e_k + sin(theta) e3), k = 1 (plane b1b3) or 2 (plane b2b3), theta
    from the horizontal body axis, positive toward +b3.  The body tilts so that gravity's
    moment balances the Munk moment: P x v = m g l Gamma x e3 with |Gamma| = 1
    (docs/physics.md, "Steady motions": (m3 - m1) v1 v3 = -m g l Gamma1, (m2 - m3) v2 v3 = m g l Gamma2).

    Parameters
    ----------
    name
        Unique label.
    plane
        0 for b1b3, 1 for b2b3 (int or int array).
    speed
        U in m/s (signed).
    angle_deg
        theta in degrees.
    branch
        +1 (or ``"upright"``) for the upright branch (Gamma3 > 0), -1 (``"inverted"``) for
        the inverted one.

    ``plane`` may also be spelled as configs do, ``"b1b3"`` or ``"b2b3"``; the numbers are
    stored.

    Raises
    ------
    ModelError
        A field the config would refuse (the config's words, naming the field).
    """

    name: str
    plane: object
    speed: object = 0.0
    angle_deg: object = 0.0
    branch: object = 1
    family: ClassVar[str] = "oblique"

    def __post_init__(self) -> None:
        checks.label(self.name, "name", checks.MOTION_LABEL, optional=False, nonempty=True)
        object.__setattr__(self, "plane", checks.choice(self.plane, "plane", PLANE_NAMES, (0, 1), " (or 0, 1)"))
        checks.number(self.speed, "speed", checks.SPEED, bounds=checks.SPEED_BOUNDS, unit="m/s")
        if isinstance(self.angle_deg, str):          # the unit written with it: '20deg', '0.35rad'
            radians = angle_text(self.angle_deg)
            if radians is None:
                raise checks.fail("angle_deg", "not an angle (a number in degrees, or a number and its unit)",
                                  f"{checks.ANGLE}, e.g. 20 or '0.35rad'", checks.show(self.angle_deg))
            object.__setattr__(self, "angle_deg", math.degrees(radians))
        checks.number(self.angle_deg, "angle_deg", checks.ANGLE, bounds=checks.ANGLE_BOUNDS, unit="degrees")
        object.__setattr__(self, "branch", checks.choice(self.branch, "branch", BRANCH_NAMES, (1, -1),
                                                         " (or 1, -1)"))

    def parameters(self) -> dict[str, object]:
        return {"plane": self.plane, "speed": self.speed, "angle_deg": self.angle_deg, "branch": self.branch}

    def __repr__(self) -> str:
        branch = _names(np.where(np.asarray(self.branch) == 1, 0, 1) if np.ndim(self.branch) else
                        (0 if self.branch == 1 else 1), BRANCH_NAMES)
        return (f"ObliqueMotion(name={self.name!r}, plane={_names(self.plane, PLANE_NAMES)!r}, speed={self.speed!r}, "
                f"angle_deg={self.angle_deg!r}, branch={branch!r})")


def _cos_sin_degrees(angle: Array) -> tuple[Array, Array]:
    """cos and sin of an angle in degrees, exact at multiples of 90 degrees (so that a
    vertical or horizontal oblique motion is exactly the axial one)."""
    rad = np.deg2rad(angle)
    cos, sin = np.cos(rad), np.sin(rad)
    quarter = np.mod(angle, 90.0) == 0
    turns = np.mod(np.round(angle / 90.0), 4).astype(int)
    cos = np.where(quarter, np.array([1.0, 0.0, -1.0, 0.0])[turns], cos)
    sin = np.where(quarter, np.array([0.0, 1.0, 0.0, -1.0])[turns], sin)
    return cos, sin


def oblique_state(mp: MassProperties, motion: ObliqueMotion) -> Array:
    """State of an oblique translation, shape (..., 9) (``oblique_steady``)."""
    return oblique_steady(mp, motion).state


def oblique_steady(mp: MassProperties, motion: ObliqueMotion) -> SteadyState:
    """State of an oblique translation, shape (..., 9), and its velocities (0, v); NaN
    rows where no tilt balances the Munk moment (|(m_k - m3) v_k v3| > |m g l|).  With l = 0
    it exists only where (m_k - m3) v_k v3 = 0, i.e. along an axis or for equal masses,
    and Gamma = e3."""
    shape = np.broadcast_shapes(mp.batch_shape, *(np.shape(x) for x in motion.parameters().values()))
    k = np.broadcast_to(np.asarray(motion.plane, dtype=int), shape)
    if np.any((k < 0) | (k > 1)):
        raise ModelError(f"plane must be b1b3 or b2b3; got {np.unique(k).tolist()}")
    speed = np.broadcast_to(np.asarray(motion.speed, dtype=float), shape)
    cos, sin = _cos_sin_degrees(np.broadcast_to(np.asarray(motion.angle_deg, dtype=float), shape))
    branch = np.sign(np.broadcast_to(np.asarray(motion.branch, dtype=float), shape))
    unit = np.eye(3)[k]
    v = speed[..., None] * (cos[..., None] * unit + sin[..., None] * np.array([0, 0, 1.0]))
    g = np.broadcast_to(mp.inertia_matrix, shape + (6, 6))
    p = np.einsum("...ij,...j->...i", g[..., 3:6, 3:6], v)           # P = M v (Omega = 0)
    pi = np.einsum("...ij,...j->...i", g[..., 0:3, 3:6], v)          # Pi = D v
    mgl = np.broadcast_to(mp.mgl, shape)
    munk = cross(p, v)                  # the moment gravity must balance: m g l Gamma x e3, N m
    _check_oblique_yaw(munk, p, v, k)
    # m g l Gamma x e3 = m g l (Gamma2, -Gamma1, 0) = P x v; Leonard's diagonal case reads
    # Gamma1 = (m1 - m3) v1 v3 / m g l (plane b1b3), Gamma2 = (m2 - m3) v2 v3 / m g l (b2b3).
    balance = np.stack([-munk[..., 1], munk[..., 0]], axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        safe = np.where(mgl != 0, mgl, 1.0)[..., None]
        tilt = np.where(mgl[..., None] != 0, balance / safe, np.where(balance == 0, 0.0, np.inf))
        gamma3 = branch * np.sqrt(1.0 - np.sum(tilt**2, axis=-1))
    gamma = np.concatenate([tilt, gamma3[..., None]], axis=-1)
    state = np.concatenate([pi, p, gamma], axis=-1)
    state[~np.isfinite(gamma3) | (np.sum(tilt**2, axis=-1) > 1.0)] = np.nan
    return SteadyState(state, np.concatenate([np.zeros_like(v), v], axis=-1))


def _check_oblique_yaw(munk: Array, p: Array, v: Array, plane: Array) -> None:
    """Refuse an oblique motion whose Munk moment P x v has a b3 (yaw) component:
    gravity's moment m g l Gamma x e3 has none, so no tilt balances it.  Zero in
    Leonard's diagonal case; added-mass couplings (M e_k not in the b_k-b3 plane) break it."""
    bad = np.abs(munk[..., 2]) > COUPLING_RTOL * np.linalg.norm(p, axis=-1) * np.linalg.norm(v, axis=-1)
    if np.any(bad):
        i = tuple(np.argwhere(bad)[0]) if bad.ndim else ()
        raise ModelError(
            f"the added-mass couplings break the oblique motion in plane {PLANE_NAMES[int(plane[i])]}: the Munk "
            f"moment P x v has a yaw component {munk[i][2]:.4g} N m about b3, which no tilt of gravity can "
            "balance (M v must stay in the plane of v and e3); expected an angle or plane the couplings "
            "allow, or family: state with refine: true for the nearby steady motion")


@dataclass(frozen=True)
class StateMotion:
    """A state given explicitly: (Omega, v, Gamma) or (Pi, P, Gamma), body frame, SI.

    Parameters
    ----------
    name
        Unique label.
    omega, velocity
        Angular velocity (rad/s) and velocity (m/s), shape (..., 3); or None when
        ``pi`` and ``p`` are given.
    pi, p
        Angular impulse (kg m^2/s) and linear impulse (kg m/s), or None.
    gravity_direction
        Gamma, a unit vector (..., 3); may be None when cg_offset = 0.
    refine
        Newton-solve for a relative equilibrium near the given state before classifying (refused when none is found near it).
    fixed
        Components held fixed while refining, e.g. ("velocity", "gravity_direction[2]").

    Raises
    ------
    ModelError
        Neither or both of (omega, velocity) and (pi, p); a vector that is not 3 finite
        numbers; a gravity direction that is not a unit vector (to 1e-6; it is then
        normalised, as the config does; with ``refine`` it is a starting guess, and only
        zero is refused); a refine flag that is not a bool; or an unknown
        fixed component.
    """

    name: str
    omega: object = None
    velocity: object = None
    pi: object = None
    p: object = None
    gravity_direction: object = None
    refine: bool = False
    fixed: tuple[str, ...] = ()
    family: ClassVar[str] = "state"

    def __post_init__(self) -> None:
        checks.label(self.name, "name", checks.MOTION_LABEL, optional=False, nonempty=True)
        by_velocity = self.omega is not None or self.velocity is not None
        by_momentum = self.pi is not None or self.p is not None
        if by_velocity == by_momentum:
            raise checks.fail("", "a state needs either omega and velocity, or Pi and P (not both)",
                              "StateMotion(name, omega=[..], velocity=[..], gravity_direction=[..]) or "
                              "StateMotion(name, pi=[..], p=[..], ...)")
        if not isinstance(self.refine, (bool, np.bool_)):
            raise checks.fail("refine", "must be true or false", "refine=True or False", checks.show(self.refine))
        keys = ("omega", "velocity") if by_velocity else ("pi", "p")
        units = ("rad/s", "m/s") if by_velocity else ("kg m^2/s", "kg m/s")
        for key, unit in zip(keys, units):
            checks.vector(getattr(self, key), key, f"[x, y, z] in {unit}")
        if self.gravity_direction is not None:
            gamma = checks.vector(self.gravity_direction, "gravity_direction", "a unit vector in body axes")
            norm = np.linalg.norm(gamma, axis=-1)
            # A refinement's starting guess may be off the unit sphere; a state as given may not.
            bad = (norm == 0) if self.refine else np.abs(norm - 1.0) > checks.UNIT_RTOL
            if np.any(bad):
                first = float(norm[tuple(np.argwhere(bad)[0])] if bad.ndim else norm)
                raise checks.fail("gravity_direction", "must be a unit vector", "|gravity_direction| = 1, e.g. "
                                  "[0, 0, 1]", f"length {first:.6g}")
            if not self.refine and np.any(np.abs(norm - 1.0) > 1e-15):    # (a config's is normalised already)
                object.__setattr__(self, "gravity_direction", gamma / norm[..., None])
        fixed = (self.fixed,) if isinstance(self.fixed, str) else self.fixed
        if not isinstance(fixed, (tuple, list)) or not all(isinstance(f, str) for f in fixed):
            raise checks.fail("fixed", "must be a list of component names", f"e.g. ({keys[1]!r}, "
                              "'gravity_direction[2]')", checks.show(self.fixed))
        allowed = ("omega", "velocity", "gravity_direction") if by_velocity else ("Pi", "P", "gravity_direction")
        for j, f in enumerate(fixed):
            base = f.split("[", 1)[0]
            if base not in allowed or (f != base and f not in {f"{base}[{i}]" for i in range(3)}):
                raise checks.fail(f"fixed[{j}]", "unknown component",
                                  f"one of {', '.join(allowed)}, optionally indexed [0], [1] or [2]", repr(f))
        object.__setattr__(self, "fixed", tuple(fixed))

    def parameters(self) -> dict[str, object]:
        return {key: getattr(self, key) for key in ("omega", "velocity", "pi", "p", "gravity_direction")
                if getattr(self, key) is not None}


def state_state(mp: MassProperties, motion: StateMotion) -> Array:
    """The given state as (Pi, P, Gamma), refined to an equilibrium if asked."""
    return state_steady(mp, motion).state


def state_steady(mp: MassProperties, motion: StateMotion) -> SteadyState:
    """The given state as (Pi, P, Gamma), refined to an equilibrium if asked; its
    velocities are known exactly only when given and not refined."""
    from vehstab.physics.refine import refine_state, state_from_velocities

    params = motion.parameters()
    shape = np.broadcast_shapes(mp.batch_shape, *(np.shape(x)[:-1] for x in params.values()))
    gamma = motion.gravity_direction
    gamma = np.array([0.0, 0.0, 1.0]) if gamma is None else np.asarray(gamma, dtype=float)
    gamma = np.broadcast_to(gamma, shape + (3,))
    velocity_form = motion.pi is None
    first, second = (motion.omega, motion.velocity) if velocity_form else (motion.pi, motion.p)
    given = np.concatenate([np.broadcast_to(np.asarray(x, dtype=float), shape + (3,)) for x in (first, second)]
                           + [gamma], axis=-1)
    if motion.refine:
        return SteadyState(refine_state(mp, given, motion.fixed, velocity_form), None)
    if velocity_form:
        return SteadyState(state_from_velocities(mp, given[..., 0:3], given[..., 3:6], gamma), given[..., 0:6])
    return SteadyState(given, None)


StateBuilder = Callable[[MassProperties, object], SteadyState]


@dataclass(frozen=True)
class Family:
    """A registered family: its request type, batched builder (``solve``: the state and,
    where known, the exact velocities), and the reason shown for points where the builder
    found no equilibrium (NaN rows)."""

    request: type
    solve: StateBuilder
    infeasible: str

    def build(self, mp: MassProperties, motion: object) -> Array:
        """The states (..., 9) alone."""
        return self.solve(mp, motion).state


FAMILIES: dict[str, Family] = {
    "axial": Family(AxialMotion, axial_steady, "no axial equilibrium at these parameters"),
    "oblique": Family(ObliqueMotion, oblique_steady,
                      "no tilt can balance the Munk moment: |m g l| is too small for this speed and angle "
                      "(an oblique translation needs |(m_k - m3) v_k v3| <= |m g l|; with cg_offset 0, only "
                      "angle 0 or 90 degrees)"),
    "state": Family(StateMotion, state_steady,
                    "refinement found no relative equilibrium near the given state (it does not converge to a "
                    "relative residual of 1e-12 from there); expected a state closer to a steady motion, or fewer "
                    "fixed components"),
}
