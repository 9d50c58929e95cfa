"""Relative equilibria (steady motions): the families a user can request.

A family turns a motion request into the state mu_e = (Pi, P, Gamma) of a relative
equilibrium.  ``FAMILIES`` maps the family name used in configs to its builder, so a new
family is one more entry, not another branch in the pipeline.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, ClassVar

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ModelError
from vehstab.physics.mass_properties import MassProperties, hat

Array = NDArray[np.float64]
AXIS_NAMES = ("b1", "b2", "b3")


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
        0, 1 or 2 for b1, b2, b3 (an int, or an int array for a batch).
    speed
        Signed speed U along the axis, m/s.
    spin
        Signed spin rate omega about the axis, rad/s.
    """

    name: str
    axis: object
    speed: object = 0.0
    spin: object = 0.0
    family: ClassVar[str] = "axial"

    def parameters(self) -> dict[str, object]:
        """The numeric inputs of this motion, by the names a sweep uses."""
        return {"axis": self.axis, "speed": self.speed, "spin": self.spin}


def axial_state(mp: MassProperties, motion: AxialMotion) -> Array:
    """State of an axial relative equilibrium, shape (..., 9), with Gamma = e3.

    Omega = omega e_k and v = U e_k give Pi = J Omega + D v and P = M v + D^T Omega
    (physics.md, "Momenta").  For l = 0 the first six entries are the Kirchhoff state.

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
    bad = (axis != 2) & (cg != 0.0) & (spin != 0.0)
    if np.any(bad):
        raise ModelError(
            f"spin about horizontal axis {AXIS_NAMES[int(axis[bad].flat[0])]} with cg_offset != 0 "
            "is not a relative equilibrium: gravity's moment would turn the body; "
            "use spin 0, axis b3, or cg_offset 0")
    unit = np.eye(3)[axis]                                   # (..., 3)
    omega = spin[..., None] * unit
    v = speed[..., None] * unit
    ml = np.broadcast_to(mp.mass * mp.cg_offset, shape)[..., None, None]
    d = ml * hat(np.array([0.0, 0.0, 1.0]))
    j = np.broadcast_to(mp.inertia_diag, shape + (3,))
    m = np.broadcast_to(mp.mass_diag, shape + (3,))
    pi = j * omega + np.einsum("...ij,...j->...i", d, v)
    p = m * v + np.einsum("...ji,...j->...i", d, omega)
    gamma = np.broadcast_to(np.array([0.0, 0.0, 1.0]), shape + (3,))
    return np.concatenate([pi, p, gamma], axis=-1)


StateBuilder = Callable[[MassProperties, object], Array]

FAMILIES: dict[str, tuple[type, StateBuilder]] = {
    "axial": (AxialMotion, axial_state),
}
