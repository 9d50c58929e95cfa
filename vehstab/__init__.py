"""vehstab: stability of steady motions of underwater vehicles (Leonard 1997).

The public API is loaded lazily, so importing the core (``vehstab.physics``) never pulls
in the config or CLI layers::

    import numpy as np
    import vehstab
    from vehstab import AxialMotion, Vehicle, analyze, classify, load_config

    cfg = load_config(vehstab.example("remus100"))
    results = analyze(cfg.vehicle, cfg.motions)          # one StabilityResult per motion
    ds = vehstab.sweep_grid(cfg, "cruise-1.0", speed=np.linspace(0, 2, 41))   # xarray

docs/api.md is the reference.  ``dir(vehstab)`` lists every public name.
"""

from __future__ import annotations

import importlib as _importlib

from vehstab.version import __version__

_EXPORTS = {
    # the model
    "Vehicle": "vehstab.physics.vehicle",
    "AxialMotion": "vehstab.physics.equilibria",
    "ObliqueMotion": "vehstab.physics.equilibria",
    "StateMotion": "vehstab.physics.equilibria",
    "Hydrodynamics": "vehstab.physics.forces",
    "Fin": "vehstab.physics.forces",
    "Derivative": "vehstab.physics.forces",
    "Control": "vehstab.physics.control",
    "Shaping": "vehstab.physics.control",
    "Actuator": "vehstab.physics.control",
    "Gain": "vehstab.physics.control",
    "Servo": "vehstab.physics.control",
    # configs
    "load_config": "vehstab.config",
    "parse_config": "vehstab.config",
    "VehicleConfig": "vehstab.config",
    "example": "vehstab.api",
    "example_names": "vehstab.api",
    # analysis
    "analyze": "vehstab.pipeline.analysis",
    "classify": "vehstab.pipeline.analysis",
    "sweep_grid": "vehstab.api",
    "find_thresholds": "vehstab.api",
    "simulate": "vehstab.api",
    "linearize": "vehstab.api",
    "robustness": "vehstab.api",
    # results and verdicts
    "Verdict": "vehstab.stability.verdicts",
    "VERDICT_CODES": "vehstab.stability.verdicts",
    "Tolerances": "vehstab.stability.ideal.tolerances",
    "DissipativeTolerances": "vehstab.stability.dissipative.layer",
    "StabilityResult": "vehstab.report.result",
    "LayerVerdict": "vehstab.report.result",
    "BatchAnalysis": "vehstab.stability.results",
    "Threshold": "vehstab.pipeline.boundary",
    "Thresholds": "vehstab.api",
    "SimulationResult": "vehstab.simulation.result",
    "LinearSystem": "vehstab.pipeline.linearize",
    "RobustResult": "vehstab.robust.run",
    # errors
    "VehstabError": "vehstab.errors",
    "ConfigError": "vehstab.errors",
    "ModelError": "vehstab.errors",
    "NumericalError": "vehstab.errors",
    "OutputError": "vehstab.errors",
    "MissingDependencyError": "vehstab.errors",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> object:
    if name in _EXPORTS:
        value = getattr(_importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value           # looked up once
        return value
    raise AttributeError(f"module 'vehstab' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The public names (``__all__``) and the submodules loaded so far, not this module's
    own helpers."""
    loaded = {name for name, value in globals().items() if type(value).__name__ == "module" and not name.startswith("_")}
    return sorted(set(__all__) | loaded)
