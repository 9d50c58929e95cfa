"""Frequency responses of a loop broken at its command: L, S, T over a log grid, and the disk
of the balanced disk margin (docs/autopilot.md, "Frequency responses").

The loop is the one ``margins.loop_margins`` breaks: with every loop closed the state matrix
is A_cl, the broken loop's actuator has input column b and law row c (command u = -c x),
the open loop is A0 = A_cl + b c and

    L(s) = c (sI - A0)^-1 b,   T(s) = c (sI - A_cl)^-1 b = L / (1 + L),   S = 1 - T = 1 / (1 + L).

Everything is evaluated from T, by solves with A_cl, which is stable wherever the margins are
defined (A0 may have a pole at the origin, an integrator): L = T / (1 - T).

The disk (Seiler, Packard and Gahinet, "An Introduction to Disk Margins", IEEE Control
Systems 40(5), 2020, balanced skew sigma = 0): the loop tolerates every factor f in the disk
{(1 + d/2) / (1 - d/2) : |d| < alpha}, i.e. L must avoid -1/f.  For alpha < 2 that set is
the disk whose diameter on the real axis runs from -(1 + alpha/2)/(1 - alpha/2) to
-(1 - alpha/2)/(1 + alpha/2): centre -(1 + h^2)/(1 - h^2), radius 2h/(1 - h^2), h = alpha/2;
for alpha > 2 it is the outside of the circle of the same formula (centre and the two
endpoints on the positive real axis; L = 0 is then excluded, so a strictly proper loop,
L -> 0 at high frequency, always has alpha <= 2), and for alpha = 2 the half-plane
Re L < -1/2.
Equivalently |S - 1/2| < 1/alpha at every frequency, the definition the margins kernel uses.

Units: frequencies in rad/s.  No I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

DECADES_BEYOND = 1.5          # the grid extends this many decades below and above its marks and modes
POINTS_PER_DECADE = 100       # the base log grid
DENSE_POINTS = 41             # extra points around each mark and mode frequency ...
DENSE_HALF_WIDTH = 0.05       # ... spread over +-this in log10 w (about +-12 %)
RESONANCE_ZETA = 0.2          # a pole this lightly damped gets RESONANCE_POINTS more ...
RESONANCE_POINTS = 121
RESONANCE_ANGLE = 1.5         # ... at |q| (1 + zeta tan theta), |theta| <= this (rad)
MIN_FREQUENCY = 1e-6          # rad/s: a floor for the grid where every mode is near the origin


@dataclass
class LoopResponse:
    """L, S and T of one broken loop at the frequencies ``frequency`` (K,) rad/s, complex (K,)."""

    frequency: Array
    loop: CArray
    sensitivity: CArray
    complementary: CArray

    @property
    def magnitude_db(self) -> Array:
        """20 log10 |L| (dB)."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(np.abs(self.loop))

    def phase_deg(self, anchor: float | None = None) -> Array:
        """arg L in degrees, unwrapped along the grid and shifted by a multiple of 360 so that
        at the grid point nearest ``anchor`` (rad/s; a gain crossover, where 180 + arg L is the
        phase margin in (-180, 180]) it lies in (-360, 0]; without one, the first point does."""
        phase = np.degrees(np.unwrap(np.angle(self.loop)))
        if not len(phase):
            return phase
        k = 0 if anchor is None or not np.isfinite(anchor) else int(np.argmin(np.abs(np.log(self.frequency / anchor))))
        if np.isfinite(phase[k]):
            phase = phase - 360.0 * np.ceil(phase[k] / 360.0)
        return phase


def frequency_grid(marks: Array, poles: CArray, points_per_decade: int = POINTS_PER_DECADE,
                   dense: int = DENSE_POINTS) -> Array:
    """A log grid (rad/s) covering every finite positive mark (crossovers, phase crossings)
    and mode frequency |q| (``poles`` q, 1/s), DECADES_BEYOND decades either side, with
    ``dense`` extra points within +-DENSE_HALF_WIDTH decades of each, RESONANCE_POINTS more
    at |q| (1 + zeta tan theta), theta uniform in +-RESONANCE_ANGLE, for a lightly damped
    pole (zeta = -Re q / |q| < RESONANCE_ZETA: its resonance, a circle in the Nyquist plane,
    is ~zeta |q| wide, and this spaces the points evenly round it), and the marks
    themselves.  Poles below 1e-9 of the largest (an integrator's zero, to round-off) set
    no range."""
    marks = np.asarray(marks, float).ravel()
    poles = np.asarray(poles, complex).ravel()
    marks = marks[np.isfinite(marks) & (marks > 0)]
    poles = poles[np.isfinite(poles)]
    poles = poles[np.abs(poles) > 1e-9 * np.abs(poles).max(initial=0.0)]
    modes = np.abs(poles)
    focus = np.concatenate([marks, modes])
    if not focus.size:
        focus = np.array([1.0])
    lo = max(np.log10(focus.min()) - DECADES_BEYOND, np.log10(MIN_FREQUENCY))
    hi = max(np.log10(focus.max()) + DECADES_BEYOND, lo + 1.0)
    parts = [np.logspace(lo, hi, int(np.ceil((hi - lo) * points_per_decade)) + 1), marks]
    for f in focus:
        parts.append(f * np.logspace(-DENSE_HALF_WIDTH, DENSE_HALF_WIDTH, dense))
    zeta = np.abs(poles.real) / np.abs(poles)
    light = (poles.imag > 0) & (zeta < RESONANCE_ZETA)
    angles = np.tan(np.linspace(-RESONANCE_ANGLE, RESONANCE_ANGLE, RESONANCE_POINTS))
    for f, z in zip(modes[light], zeta[light]):
        parts.append(f * (1.0 + max(z, 1e-6) * angles))
    grid = np.unique(np.concatenate(parts))
    return grid[(grid >= 10.0 ** lo * (1 - 1e-12)) & (grid <= 10.0 ** hi * (1 + 1e-12)) & (grid > 0)]


def complementary_sensitivity(a_closed: Array, b: Array, c: Array, frequency: Array) -> CArray:
    """T(jw) = c (jwI - A_cl)^-1 b at each w of ``frequency`` (K,): ``a_closed`` (..., m, m),
    ``b``, ``c`` (..., m); (..., K)."""
    a = np.asarray(a_closed, float)
    w = np.asarray(frequency, float)
    m = a.shape[-1]
    shifted = 1j * w[:, None, None] * np.eye(m) - a[..., None, :, :]
    rhs = np.broadcast_to(np.asarray(b, float)[..., None, :, None], shifted.shape[:-1] + (1,)).astype(complex)
    x = np.linalg.solve(shifted, rhs)[..., 0]
    return np.einsum("...m,...km->...k", np.asarray(c, float).astype(complex), x)


def loop_response(a_closed: Array, b: Array, c: Array, frequency: Array) -> LoopResponse:
    """L, S and T of the loop (A_cl, b, c) broken at its command (module docstring)."""
    t = complementary_sensitivity(a_closed, b, c, frequency)
    s = 1.0 - t
    with np.errstate(divide="ignore", invalid="ignore"):
        loop = t / s
    return LoopResponse(np.asarray(frequency, float), loop, s, t)


def disk_exclusion(alpha: Array) -> tuple[Array, Array, NDArray[np.bool_]]:
    """The region of the L-plane the balanced disk margin ``alpha`` keeps L out of (module
    docstring): the centre (on the real axis) and radius of its boundary circle, and whether
    the region is the inside (alpha < 2) or the outside (alpha > 2).  alpha = 2 (the half
    plane Re L < -1/2) gives an infinite radius; NaN alpha gives NaN."""
    h = np.asarray(alpha, float) / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        centre = -(1.0 + h * h) / (1.0 - h * h)
        radius = np.abs(2.0 * h / (1.0 - h * h))
    return centre, radius, h < 1.0


def disk_diameter(alpha: Array) -> tuple[Array, Array]:
    """The ends of the excluded disk's diameter on the real axis, -(1 + h)/(1 - h) and
    -(1 - h)/(1 + h), h = alpha/2 (for alpha < 2 the left and the right end)."""
    h = np.asarray(alpha, float) / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        return -(1.0 + h) / (1.0 - h), -(1.0 - h) / (1.0 + h)
