"""The named modes of a forced closed loop in the ``closed_loop`` block (docs/json.md,
``closed_loop.modes``), from the layer's ``modes`` (``stability.closed_loop.modes``)."""

from __future__ import annotations

import math
from typing import Any

from vehstab.stability.closed_loop.layer import ClosedLoopResult


def mode_entry(modes: Any, k: int, growth_tol: float) -> dict[str, Any]:
    """One mode: lambda = sigma + i omega_d (a pair once, omega_d > 0), natural frequency
    omega_n = |lambda| (rad/s), damping ratio zeta = -sigma / |lambda|, time constant 1/|sigma| (s;
    None where |sigma| <= the verdict's growth tolerance: no decay to time), period
    2 pi / omega_d (s; None for a real eigenvalue), the state and group shares, and each
    loop's share and sensitivity d lambda / d kappa (1/s per unit relative gain)."""
    lam = complex(modes.eigenvalues[0, k])
    size = abs(lam)
    pair = bool(modes.pair[0, k])
    return {"name": modes.names[0, k], "eigenvalue": [lam.real, lam.imag if pair else 0.0],
            "kind": "pair" if pair else "real",
            "natural_frequency": size, "damping_ratio": -lam.real / size if size > 0 else None,
            "time_constant": 1.0 / abs(lam.real) if abs(lam.real) > growth_tol else None,
            "period": 2.0 * math.pi / lam.imag if pair else None,
            "participation": {s: float(x) for s, x in zip(modes.states, modes.participation[0, k])},
            "groups": {g: float(x) for g, x in zip(modes.groups, modes.group_shares[0, k])},
            "loop": modes.loop[0, k],
            "loops": {name: {"share": float(modes.loop_shares[0, k, j]),
                             "sensitivity": [float(modes.loop_sensitivity[0, k, j].real),
                                             float(modes.loop_sensitivity[0, k, j].imag)]}
                      for j, name in enumerate(modes.loops)}}


def named_modes(layer: ClosedLoopResult, i: int) -> list[dict[str, Any]] | None:
    """Every mode of the forced closed loop at point i, slowest first; None where the loop is
    conservative (its Krein-signed modes are listed instead) or there are none."""
    modes = None if layer.modes is None else layer.modes[i]
    if modes is None:
        return None
    tol = float(layer.growth_tol[i])
    return [mode_entry(modes, k, tol) for k in range(int(modes.count[0]))]


def mode_phrase(mode: dict[str, Any]) -> str:
    """The deciding mode in words: 'the int_z pair (-0.0024 +- 0.00628i 1/s, zeta 0.357, period
    1e+03 s) of the stern loop'."""
    re, im = mode["eigenvalue"]
    value = f"{re:.4g} ± {im:.4g}i 1/s" if mode["kind"] == "pair" else f"{re:.4g} 1/s"
    parts = [value]
    if mode["kind"] == "pair":
        parts.append(f"ζ {mode['damping_ratio']:.3g}, period {mode['period']:.4g} s")
    elif mode["time_constant"] is not None:
        parts.append(f"time constant {mode['time_constant']:.3g} s")
    if mode["name"] is None:                    # defective: no participation, no name
        return f"a defective {'pair' if mode['kind'] == 'pair' else 'mode'} ({', '.join(parts)})"
    loop = f" of the {mode['loop']} loop" if mode["loop"] else ", moved by no loop"
    return f"the {mode['name']} {'pair' if mode['kind'] == 'pair' else 'mode'} ({', '.join(parts)}){loop}"
