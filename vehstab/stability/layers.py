"""The registry of verdict layers, in the order they run and are reported.

Each entry is a ``protocol.Layer``: ``ideal`` (Leonard's model, always present),
``dissipative`` (the forced system, for a vehicle with hydrodynamics) and ``closed_loop``
(the vehicle with its controller, for a vehicle with a control key).  The pipeline,
``vehstab boundary``, the sweep's rows, netCDF files, maps and the CLI's ``--layer`` take
their layers from here; a new layer is one module and one entry.
"""

from __future__ import annotations

from typing import Any

from vehstab.stability.closed_loop.layer import LAYER as CLOSED_LOOP
from vehstab.stability.dissipative.layer import LAYER as DISSIPATIVE
from vehstab.stability.ideal.layer import LAYER as IDEAL
from vehstab.stability.protocol import Layer

LAYERS: dict[str, Layer] = {layer.name: layer for layer in (IDEAL, DISSIPATIVE, CLOSED_LOOP)}


def present_layers(vehicle: Any) -> list[Layer]:
    """The layers this vehicle has, in registry order."""
    return [layer for layer in LAYERS.values() if layer.present(vehicle)]


def default_layer(vehicle: Any) -> Layer:
    """The layer a command reports by default: the last present one (the most complete
    model of the vehicle: the closed loop when it has a controller, else the forced system
    when it has hydrodynamics)."""
    return present_layers(vehicle)[-1]
