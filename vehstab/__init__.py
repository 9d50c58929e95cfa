"""vehstab: stability of steady motions of underwater vehicles (Leonard 1997).

The public API is loaded lazily, so importing the core (``vehstab.physics``) never pulls
in the config or CLI layers::

    from vehstab import Vehicle, AxialMotion, analyze, classify, load_config, Verdict
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from vehstab.version import __version__

_EXPORTS = {
    "Vehicle": "vehstab.physics.vehicle",
    "AxialMotion": "vehstab.physics.equilibria",
    "analyze": "vehstab.pipeline.analysis",
    "classify": "vehstab.pipeline.analysis",
    "load_config": "vehstab.config",
    "parse_config": "vehstab.config",
    "Verdict": "vehstab.stability.verdicts",
    "Tolerances": "vehstab.stability.verdicts",
    "StabilityResult": "vehstab.report.result",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'vehstab' has no attribute {name!r}")
