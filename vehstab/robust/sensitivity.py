"""First-order sensitivities at the nominal point, and the tornado of the box's ranges.

Growth rate (docs/physics.md, "Uncertainty and sensitivities").  For the forced layers
the verdict is decided by the spectrum of the restricted linear model A (the layers' own,
``pipeline.linearize.linear_system``: the tangent space of |Gamma| = 1, so no structural
zero can be the deciding mode).  For the deciding eigenvalue lambda (largest real part; of
a complex pair, the member with Im >= 0), simple, with right and left eigenvectors v, w:

    d lambda / dp = w^H (dA/dp) v / (w^H v),      d growth / dp = Re(d lambda / dp),

with dA/dp a central difference of A (smooth in p; step ``h = eps^(1/3) max(|p|, range)``,
the step that balances truncation, O(h^2), against rounding, O(eps/h)).  An eigenvalue
within ``REPEATED_RTOL`` of another (not its conjugate) is repeated: the growth rate is not
differentiable there, and it is said, not differentiated.  The ideal fluid's spectrum is
Hamiltonian (lambda and -lambda; zero at every stable point), so its growth rate has no
derivative to report.

Margins: a loop's gain and phase margins come from root finding in frequency, not from
one eigenvalue.  Their exact derivatives are ``robust.margin_sensitivity``'s (implicit
differentiation of L(jw)); ``margin_sensitivity`` here gives central differences of the
layer's margins (step ``MARGIN_STEP`` times the scale) beside them, labelled so.

Tornado: each parameter at its low and high end with the others nominal, classified (not
extrapolated); ranked by the swing of the growth rate.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ModelError
from vehstab.pipeline.linearize import linear_system
from vehstab.robust.search import evaluate, growth_of
from vehstab.robust.spec import UncertaintyBox
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.protocol import Layer
from vehstab.sweep.grid import apply_parameters

Array = NDArray[np.float64]
REPEATED_RTOL = 1e-6          # of the spectrum's scale, max(1, |lambda|_max)
FD_STEP = np.finfo(float).eps ** (1 / 3)
MARGIN_STEP = 1e-4
ROUNDOFF_FACTOR = 10.0     # a growth derivative within this many round-offs of the difference is 0


@dataclass
class Sensitivity:
    """The derivatives at the nominal point: ``growth`` (d, 1/s per SI unit; NaN where not
    differentiated), ``eigenvalue`` (the deciding lambda, 1/s), ``why`` (None, or why there is
    no derivative), ``margins`` (margin column -> (d,) central differences) and ``steps`` (d,)."""

    growth: Array
    eigenvalue: complex
    why: str | None
    steps: Array
    margins: dict[str, Array] = field(default_factory=dict)


def _step(box: UncertaintyBox, k: int) -> float:
    e = box.entries[k]
    return FD_STEP * max(abs(e.nominal), e.high - e.low)


def restricted_matrix(vehicle: Any, motion: Any, names: tuple[str, ...], values: Array, layer: Layer) -> Array:
    """The layer's restricted linear model at one parameter vector (SI; A of linear_system)."""
    v, m = apply_parameters(vehicle, motion, {n: np.asarray(x) for n, x in zip(names, values)})
    if layer.name == "dissipative":
        v = replace(v, control=None)                 # the forced system without its controller
    return linear_system(v, m, closed_loop=True).a


def deciding_mode(a: Array) -> tuple[complex, Array, Array, str | None]:
    """(lambda, v, w, why): the eigenvalue of largest real part (Im >= 0 of a pair), its right
    and left eigenvectors, and why it cannot be differentiated (None when it is simple)."""
    from scipy.linalg import eig

    lam, left, right = eig(a, left=True, right=True)
    order = np.lexsort((-lam.imag, -np.round(lam.real, 12)))
    k = int(order[0])
    scale = max(1.0, float(np.max(np.abs(lam))))
    close = np.abs(lam - lam[k]) <= REPEATED_RTOL * scale
    close[k] = False
    why = None
    if np.any(close):
        why = (f"the deciding eigenvalue {lam[k].real:.6g}{lam[k].imag:+.6g}j is repeated (another within "
               f"{REPEATED_RTOL:g} of the spectrum's scale): the growth rate is not differentiable there")
    return complex(lam[k]), right[:, k], left[:, k], why


def growth_sensitivity(vehicle: Any, motion: Any, box: UncertaintyBox, layer: Layer) -> Sensitivity:
    """d growth / dp at the nominal point for every uncertain parameter (module docstring)."""
    d = box.dimension
    steps = np.array([_step(box, k) for k in range(d)])
    conservative = (layer.name == "closed_loop" and vehicle.hydrodynamics is None
                    and not vehicle.control.gains)          # the shaped loop is Lie-Poisson too
    if layer.hamiltonian or conservative:
        why = ("the spectrum is Hamiltonian (lambda with -lambda), so the growth rate is not differentiable "
               "where the motion is stable; see the tornado")
        return Sensitivity(np.full(d, np.nan), complex(np.nan), why, steps)
    p0 = box.nominal
    out = np.full(d, np.nan)
    try:
        a0 = restricted_matrix(vehicle, motion, box.names, p0, layer)
        lam, v, w, why = deciding_mode(a0)
        if why is None:
            denominator = np.vdot(w, v)
            # A central difference of A carries round-off ~eps |A| / h, which the eigenvalue's
            # condition number kappa amplifies: a derivative below that is no derivative (the
            # deciding mode does not depend on the parameter) and is reported as 0.
            kappa = float(np.linalg.norm(w) * np.linalg.norm(v) / abs(denominator))
            noise = ROUNDOFF_FACTOR * np.finfo(float).eps * float(np.linalg.norm(a0)) * kappa / steps
            for k in range(d):
                up, down = p0.copy(), p0.copy()
                up[k] += steps[k]
                down[k] -= steps[k]
                da = (restricted_matrix(vehicle, motion, box.names, up, layer)
                      - restricted_matrix(vehicle, motion, box.names, down, layer)) / (2 * steps[k])
                out[k] = float((np.vdot(w, da @ v) / denominator).real)
            out[np.abs(out) <= noise] = 0.0
    except ModelError as exc:          # no linearisation there (a fin's kink at u = 0, a point that fails)
        return Sensitivity(out, complex(np.nan), f"no linear model at the nominal point or beside it: {exc}", steps)
    return Sensitivity(out, lam, why, steps)


def margin_sensitivity(vehicle: Any, motion: Any, box: UncertaintyBox, columns: list[str], tol: Tolerances) -> dict[str, Array]:
    """Central differences of each margin column at the nominal point (NaN where undefined)."""
    if not columns:
        return {}
    d, p0 = box.dimension, box.nominal
    rows = []
    steps = np.array([MARGIN_STEP * max(abs(e.nominal), e.high - e.low) for e in box.entries])
    for k in range(d):
        for sign in (1.0, -1.0):
            p = p0.copy()
            p[k] += sign * steps[k]
            rows.append(p)
    chunk = evaluate(vehicle, motion, box, np.array(rows), tol)
    return {c: (chunk.columns[c][0::2] - chunk.columns[c][1::2]) / (2 * steps) for c in columns}


@dataclass
class TornadoBar:
    """One parameter at its ends, the others nominal: growth rates (1/s) and verdict codes."""

    name: str
    low: float
    high: float
    growth_low: float
    growth_high: float
    verdict_low: int
    verdict_high: int

    @property
    def swing(self) -> float:
        g = np.array([self.growth_low, self.growth_high])
        return float(np.nanmax(g) - np.nanmin(g)) if np.isfinite(g).any() else 0.0


def tornado(vehicle: Any, motion: Any, box: UncertaintyBox, layer: Layer, tol: Tolerances) -> list[TornadoBar]:
    """The tornado: every parameter's bar, largest swing first (ties in the order given)."""
    d, p0 = box.dimension, box.nominal
    rows = []
    for k, e in enumerate(box.entries):
        for end in (e.low, e.high):
            p = p0.copy()
            p[k] = end
            rows.append(p)
    chunk = evaluate(vehicle, motion, box, np.array(rows), tol)
    g = np.asarray(chunk.columns[layer.growth_column], dtype=float)
    codes = np.asarray(chunk.columns[layer.verdict_column], dtype=int)
    bars = [TornadoBar(e.name, e.low, e.high, float(g[2 * k]), float(g[2 * k + 1]), int(codes[2 * k]),
                       int(codes[2 * k + 1])) for k, e in enumerate(box.entries)]
    order = sorted(range(d), key=lambda k: -bars[k].swing)
    return [bars[k] for k in order]


__all__ = ["Sensitivity", "TornadoBar", "deciding_mode", "growth_of", "growth_sensitivity", "margin_sensitivity",
           "restricted_matrix", "tornado"]
