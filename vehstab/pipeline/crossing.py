"""Where and how a forced verdict changes, beyond the bisection itself (``pipeline.boundary``).

* ``forced_mechanisms``: how a forced spectrum (dissipative, closed loop) crosses at a
  threshold: a real eigenvalue through zero, or a complex pair through the imaginary axis.
* ``without_end_bands``: a change into "inconclusive" at an end of the interval where the
  growth rate vanishes identically is the tolerance's band about that end, not a
  threshold (the autopilot at U -> 0, where the fins give no force: its growth rate,
  ~U^0.7, stays within its tolerance up to U = 1.2e-7 m/s).  It is dropped from the row
  and kept in the row's ``end_bands``, which the boundary document turns into a note.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.stability.protocol import Layer
from vehstab.stability.verdicts import Verdict

Array = NDArray[np.float64]

# The growth rate at an end is "zero" (the model degenerates there) within this fraction of
# its tolerance: round-off, not a growth the tolerance hides.
END_GROWTH_RTOL = 1e-6


class ThresholdList(list):
    """The thresholds of one row (a value of the second parameter), in order; ``end_bands``
    holds the changes ``without_end_bands`` took out: {"end", "to", "verdict"} each, the
    interval [end, to] (or [to, end]) inconclusive and ``verdict`` beyond it; ``failed``
    the bracketing samples at which the computation failed (``pipeline.boundary``'s
    ``failed_samples``: {"label", "count", "samples", "first"}), not the inputs."""

    def __init__(self, items: Any = ()) -> None:
        super().__init__(items)
        self.end_bands: list[dict[str, Any]] = []
        self.failed: list[dict[str, Any]] = []


def without_end_bands(results: list[list[Any]], lay: Layer, codes: NDArray[np.int64], growth: Array, tol: Array,
                      lo: float, hi: float) -> list[ThresholdList]:
    """``results`` without the first (last) change of a row when it leaves an inconclusive
    band that reaches ``lo`` (``hi``), where the layer's growth rate is zero to round-off
    (``END_GROWTH_RTOL`` of its tolerance), the other side has a verdict, and the change is
    where the growth rate passes its tolerance (method "verdict"), not where it changes
    sign (a change polished to a growth root, next to a mode that is neutral throughout,
    as undamped roll at l = 0, is a threshold and stays)."""
    out = []
    for row, found in enumerate(results):
        kept = ThresholdList(found)
        for end, index in ((lo, 0), (hi, -1)):
            if not kept:
                break
            t = kept[0] if index == 0 else kept[-1]
            inner, outer = (t.below, t.above) if index == 0 else (t.above, t.below)
            g, g_tol = growth[row, index], tol[row, index]
            if (t.method == "verdict" and inner is Verdict.INCONCLUSIVE and outer not in (None, Verdict.INCONCLUSIVE)
                    and codes[row, index] == lay.table.inconclusive and np.isfinite(g) and np.isfinite(g_tol)
                    and abs(g) <= END_GROWTH_RTOL * g_tol):
                kept.remove(t)
                kept.end_bands.append({"end": float(end), "to": t.value, "verdict": outer.value,
                                       "growth_tol": float(g_tol)})
        out.append(kept)
    return out


def growing_mode(result: object, k: int) -> str | None:
    """The name a forced layer gives the leading mode of point k: the closed loop's
    ``mode`` (heading, depth, an integrator int_X, a servo or a body mode), the dissipative layer's from
    its ``mode_shares``."""
    names = getattr(result, "mode", None)
    if names is not None and isinstance(names[k], str):
        return names[k]
    shares = getattr(result, "mode_shares", None)
    if shares is not None and np.all(np.isfinite(shares[k])):
        from vehstab.stability.dissipative.layer import mode_name

        return mode_name(shares[k])
    return None


def forced_mechanisms(sides: list[Any], lay: Layer, n: int) -> list[dict | None]:
    """How a forced spectrum (dissipative, closed loop) crosses at each of the n thresholds,
    from the side point that is unstable (``sides``: the classifications just below and just
    above each, ``boundary._side_points``): its leading eigenvalue real, a ``divergence`` (an
    eigenvalue through 0), or complex, a ``hopf`` pair through the imaginary axis at its
    frequency; with the name of the mode that grows and, for the closed loop, the actuator
    loop that carries it (``closed_loop.modes``: the largest share of d lambda / d gain
    scale; None where no loop moves it).  None where neither side is unstable
    (the change is between stable and inconclusive)."""
    results = [side.layers.get(lay.name) for side in sides]
    out: list[dict | None] = []
    for k in range(n):
        side = next((s for s in (0, 1) if results[s] is not None and int(results[s].verdict[k]) == lay.table.unstable),
                    None)
        if side is None:
            out.append(None)
            continue
        eig = results[side].spectrum.at(k)
        lead = complex(eig[int(np.argmax(eig.real))]) if len(eig) else 0j
        tol = float(results[side].spectrum.growth_tol[k])
        hopf = abs(lead.imag) > max(tol, abs(lead.real))
        frequency = _axis_frequency(lead, results[1 - side], k) if hopf else 0.0
        label = growing_mode(results[side], k)
        entry = {"label": label, "energy_sign": None, "frequency": frequency}
        loops = getattr(results[side], "mode_loop", None)
        if loops is not None:                # the closed loop says which actuator loop carries it
            entry["loop"] = loops[k]
        out.append({"mechanism": "hopf" if hopf else "divergence",
                    "modes": [] if label is None else [entry],
                    "frequency": frequency})
    return out


def _axis_frequency(lead: complex, other: Any, k: int) -> float:
    """Where the growing pair ``lead`` (of the unstable side) crosses the imaginary axis: its
    frequency interpolated linearly, to zero real part, with the same pair on the other side
    (the eigenvalue there nearest to it, on the decaying side of the axis); the side's own
    |Im lead| where the other side has no such eigenvalue.  The sides lie a tenth of a grid
    step from the threshold, where a delay moves a crossing pair's frequency: the REMUS
    rudder's at 1.5 m/s read 17.37 rad/s at the side, 17.404 at the threshold."""
    eig = np.asarray(other.spectrum.at(k)) if other is not None and int(other.verdict[k]) >= 0 else np.zeros(0)
    eig = eig[np.isfinite(eig)]
    if not eig.size:
        return abs(lead.imag)
    near = complex(eig[int(np.argmin(np.abs(eig - lead)))])
    if not (near.real < 0 < lead.real) or abs(near - lead) > 0.1 * abs(lead):
        return abs(lead.imag)
    t = lead.real / (lead.real - near.real)
    return abs(lead.imag + t * (near.imag - lead.imag))


