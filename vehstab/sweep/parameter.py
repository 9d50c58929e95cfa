"""One sweepable quantity (``Parameter``): where its value lives in a ``Vehicle`` or a motion,
its unit, its physical range, and what the config must have for it to be swept.  The
families of them are in ``sweep.parameters`` (the vehicle's and the motion's) and
``sweep.control_parameters`` (the controller's), which ``sweep.parameters`` looks names up in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.config import VehicleConfig
from vehstab.physics.vehicle import Vehicle

Array = NDArray[np.float64]
Needs = Callable[[VehicleConfig, object], "str | None"]


@dataclass(frozen=True)
class Parameter:
    """One sweepable quantity.

    ``field`` names the ``Vehicle`` or motion attribute (``target``); ``component``
    picks an entry of a 3-vector field.  ``needs`` returns why the config and the chosen
    motion do not allow sweeping it (None when they do).  ``positive``: values must be
    > 0; ``nonnegative``: >= 0.
    """

    name: str
    label: str
    unit: str
    target: str
    field: str
    component: int | None = None
    positive: bool = False
    bounds: tuple[float, float] | None = None
    needs: Needs = lambda cfg, motion: None
    nonnegative: bool = False

    def label_for(self, vehicle: Vehicle) -> str:
        """The label, with names the vehicle gives (a fin's) where the parameter has one."""
        return self.label

    def bind(self, vehicle: Vehicle) -> "Parameter":
        """This parameter with what the vehicle decides filled in (a gain's unit); most
        parameters do not depend on it and return themselves."""
        return self

    def bounds_for(self, vehicle: Vehicle) -> tuple[float, float] | None:
        """The range the values must lie in, for this vehicle (``bounds`` by default; a
        coefficient's is set in the vehicle's own units, ``config.magnitudes``)."""
        return self.bounds

    def bounds_phrase(self, bounds: tuple[float, float] | None = None) -> str:
        """The values it may take, as the predicate of a refusal: ``bounds`` (the vehicle's,
        ``bounds_for``; by default its own) with its sign condition, so that a fin's
        deflection slope "must lie between 0 and 1e+06 1/rad", not between -1e+06 and 1e+06."""
        lo, hi = bounds or self.bounds
        fmt = "g" if bounds is None or bounds == self.bounds else ".3g"
        if self.positive and lo <= 0:
            return f"must be > 0 and at most {hi:{fmt}} {self.unit}"
        if self.nonnegative and lo < 0:
            lo = 0.0
        return f"must lie between {lo:{fmt}} and {hi:{fmt}} {self.unit}"

    def value_in(self, vehicle: Vehicle, motion: object) -> float:
        """The parameter's value in the config's vehicle or motion (SI)."""
        base = np.asarray(getattr(vehicle if self.target == "vehicle" else motion, self.field), dtype=float)
        return float(base[self.component] if self.component is not None else base)

    def apply(self, fields: dict[str, object], values: Array) -> None:
        """Override ``fields[self.field]`` (the dict of a vehicle or motion) by ``values``."""
        if self.component is None:
            fields[self.field] = values
            return
        base = np.asarray(fields[self.field], dtype=float)
        shape = np.broadcast_shapes(base.shape[:-1], values.shape)
        vec = np.array(np.broadcast_to(base, shape + (3,)))
        vec[..., self.component] = values
        fields[self.field] = vec
