"""What a simulated run returns: the sampled ``Trajectory`` and the ``SimulationResult``
(with a closed loop's ``ClosedLoopRun``).

The result types are shared by the ideal run (``simulation.run``) and the forced one
(``simulation.forced``), and by the writers in ``vehstab.output``.  ``to_dict`` is the
JSON document of ``vehstab simulate --format json`` (its version is ``SCHEMA_VERSION``);
``_json_safe`` keeps it strict JSON, turning a non-finite number into null with a note.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
SCHEMA_VERSION = 1


@dataclass(frozen=True)
class Trajectory:
    """Samples of one run: times (s), states (SI, (K, n)) and scaled deviations (K,);
    ``integrator``, the note that says why a stiff loop was not integrated by DOP853 ("" when
    it was); and ``velocity`` (K, 6), the body velocities (u, v, w) in m/s and (p, q, r) in
    rad/s of each sample (SNAME order), which the momenta in ``state`` determine; ``steady``
    the steady motion's (u, v, w, p, q, r) followed by its state (SI), extra states included."""

    time: Array
    state: Array
    deviation: Array
    stopped_early: bool
    integrator: str = ""
    velocity: Array | None = None
    steady: Array | None = None

    def peak_deviation(self, extra_names: tuple[str, ...] | list[str] = ()) -> dict[str, float]:
        """The largest |x(t) - x_e| over the run of each body velocity (u, v, w in m/s, p, q, r
        in rad/s) and of each extra state named in ``extra_names`` (the trajectory's last
        columns, SI), x_e the steady motion the run was measured from."""
        if self.velocity is None or self.steady is None:
            return {}
        out = {name: float(np.max(np.abs(self.velocity[:, k] - self.steady[k]))) for k, name in
               enumerate(("u", "v", "w", "p", "q", "r"))}
        n = self.state.shape[1] - len(extra_names)
        for k, name in enumerate(extra_names):
            out[name] = float(np.max(np.abs(self.state[:, n + k] - self.steady[6 + n + k])))
        return out


@dataclass(frozen=True)
class ClosedLoopRun:
    """What a run of the closed loop adds (``simulation.closed_loop``): ``summary``, the
    JSON ``closed_loop`` block (docs/simulate.md), and the series the plot draws, sampled
    at ``Trajectory.time``: per actuator (``actuators``: name, kind "fin" or "torque",
    limit or None, SI) the applied ``commands`` and the law's ``demand`` before clipping,
    (K, n_actuators) in rad or N m, and per stepped signal its response (K,) and target, SI."""

    summary: dict[str, Any]
    actuators: tuple[tuple[str, str, float | None], ...] = ()
    commands: Array | None = None
    demand: Array | None = None
    responses: dict[str, Array] = field(default_factory=dict)
    targets: dict[str, float] = field(default_factory=dict)

    def __repr__(self) -> str:
        samples = 0 if self.commands is None else len(self.commands)
        return (f"ClosedLoopRun(case={self.summary.get('case')!r}, actuators={[a[0] for a in self.actuators]}, "
                f"steps={list(self.targets)}, samples={samples})")


@dataclass(frozen=True)
class SimulationResult:
    """The outcome of one simulated run, with the verdict it was compared with (SI units).

    ``max_amplification`` is max_t |mu(t) - mu_e|_d / |mu(0) - mu_e|_d; ``energy_drift``
    max_t |H(t) - H(0)| / max(|H(0)|, E_ref); ``casimir_drifts`` the same for each Casimir
    in scaled coordinates, normalised by max(|C(0)|, 1) (e.g. |P|^2 by max(|P|^2, P_ref^2)).
    ``layer`` is "dissipative" for a run of the forced system (``simulation_forced``) and
    "closed_loop" for a vehicle with its controller (``simulation.closed_loop``), whose
    ``thrust`` is the holding (X, Y, Z, K, M, N) in N and N m; ``closed_loop`` is the
    latter's ``ClosedLoopRun`` (its extra states are in the trajectory's last columns).
    """

    name: str
    model: str
    verdict: str | None
    spectral_growth_rate: float
    duration: float
    final_time: float
    perturbation: float
    on_level_set: bool
    seed: int
    initial_deviation: float
    deviation_scale: float
    max_amplification: float
    energy_drift: float
    casimir_drifts: dict[str, float]
    fitted_growth_rate: float | None
    fit_interval: tuple[float, float] | None
    consistent: bool
    consistency_note: str
    stopped_early: bool
    notes: list[str] = field(default_factory=list)
    trajectory: Trajectory | None = field(default=None, repr=False, compare=False)
    layer: str = "ideal"
    thrust: tuple[float, ...] | None = None
    closed_loop: ClosedLoopRun | None = field(default=None, repr=False, compare=False)

    @property
    def max_casimir_drift(self) -> float:
        return float(np.max(list(self.casimir_drifts.values()))) if self.casimir_drifts else 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (no time series); non-finite numbers become None with a note."""
        notes = list(self.notes)
        out = _json_safe({
            "schema_version": SCHEMA_VERSION, "name": self.name, "model": self.model,
            "verdict": self.verdict, "spectral_growth_rate": self.spectral_growth_rate,
            "fitted_growth_rate": self.fitted_growth_rate, "fit_interval": self.fit_interval,
            "max_amplification": self.max_amplification, "energy_drift": self.energy_drift,
            "max_casimir_drift": self.max_casimir_drift, "casimir_drifts": dict(self.casimir_drifts),
            "consistent": self.consistent, "consistency_note": self.consistency_note,
            "duration": self.duration, "final_time": self.final_time, "stopped_early": self.stopped_early,
            "perturbation": self.perturbation, "on_level_set": self.on_level_set, "seed": self.seed,
            "initial_deviation": self.initial_deviation, "deviation_scale": self.deviation_scale,
            "peak_deviation": self.trajectory.peak_deviation(
                (self.closed_loop.summary.get("extra_states") or []) if self.closed_loop is not None else [])
            if self.trajectory is not None else {},
        }, "", notes)
        if self.layer != "ideal":
            out["layer"] = self.layer
            out["thrust"], out["torque"] = list(self.thrust[:3]), list(self.thrust[3:])
        if self.closed_loop is not None:
            out["closed_loop"] = _json_safe(self.closed_loop.summary, "closed_loop", notes)
        out["notes"] = notes
        return out


def _json_safe(x: Any, key: str, notes: list[str]) -> Any:
    """Plain Python types; a non-finite float becomes None and adds a note naming its key."""
    if isinstance(x, dict):
        return {k: _json_safe(v, f"{key}.{k}" if key else k, notes) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v, key, notes) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (np.integer, int)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        if math.isfinite(x):
            return float(x)
        notes.append(f"{key} was not finite ({float(x)}); reported as null")
        return None
    return x
