"""The closed loop with delayed commands: its verdict and its margins (docs/physics.md,
"Delays"; docs/autopilot.md, "Delays").

An actuator with delay T_k acts on its command T_k late: with the restricted open loop A
(every loop open), each loop's input column b_k and law row c_k (u_k = -c_k x),

    x_dot = (A - sum_{T_k = 0} b_k c_k) x + sum_{T > 0} (-sum_{T_k = T} b_k c_k) x(t - T),

a delay-differential equation ``delayed.rightmost_roots`` decides by its rightmost
characteristic roots (Chebyshev collocation of the generator, Newton on det Delta).  Its
margins, each loop broken at its command, come from the frequency grid
(``delay_margins``).  Points with no delay keep the delay-free verdict and the exact kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehstab.stability.closed_loop.delay_margins import delayed_loop_margins
from vehstab.stability.closed_loop.delayed import rightmost_roots_many

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
DECIDED_BY = "rightmost characteristic roots of the delay equation (Chebyshev collocation, Newton-refined)"


@dataclass
class DelayedLoops:
    """The restricted loops of N points: ``a_open`` (N, m, m) every loop open, ``b`` (N, m, K)
    and ``c`` (N, K, m) the K loops' input columns and law rows, ``delays`` (N, K) in s."""

    a_open: Array
    b: Array
    c: Array
    delays: Array

    @property
    def a_closed(self) -> Array:
        """Every loop closed, without delay."""
        return self.a_open - self.b @ self.c

    def delayed_at(self) -> NDArray[np.bool_]:
        return np.any(self.delays > 0, axis=1)

    def equation(self, p: int) -> tuple[Array, Array, Array]:
        """(A0, A_k stacked, T_k) of point p, the loops of equal delay together."""
        t = self.delays[p]
        a0 = self.a_open[p] - sum((np.outer(self.b[p][:, k], self.c[p][k]) for k in np.flatnonzero(t == 0)),
                                  np.zeros_like(self.a_open[p]))
        values = np.unique(t[t > 0])
        delayed = np.stack([-sum(np.outer(self.b[p][:, k], self.c[p][k]) for k in np.flatnonzero(t == v))
                            for v in values])
        return a0, delayed, values


def delayed_verdicts(loops: DelayedLoops, rows: NDArray[np.intp], count: int, growth_rtol: float,
                     frobenius: Array) -> tuple[CArray, Array, Array, NDArray[np.bool_], list[str], CArray, CArray]:
    """At the points ``rows`` (each with a delay): the ``count`` rightmost roots, the growth
    (their largest real part), its tolerance growth_rtol ||A_cl||_F, whether the roots
    converged, how each was decided (text), and the rightmost root's mode: its right and left
    null vectors of Delta (len(rows), d) each (NaN where there is no root)."""
    roots = np.full((len(rows), count), np.nan + 0j)
    growth = np.full(len(rows), np.nan)
    converged = np.zeros(len(rows), bool)
    how = []
    modes = np.full((len(rows), loops.a_open.shape[-1]), np.nan + 0j)
    lefts = modes.copy()
    equations = [loops.equation(int(p)) for p in rows]
    for i, (found, (a0, delayed, values)) in enumerate(zip(rightmost_roots_many(equations, count), equations)):
        roots[i] = found.roots
        growth[i] = found.roots[0].real
        converged[i] = found.converged
        if np.isfinite(found.roots[0]):
            modes[i], lefts[i] = found.mode(a0, delayed, values)
        how.append(f"{DECIDED_BY}: N = {found.nodes}, residual {np.nanmax(found.residual):.1e}" if found.converged
                   else f"inconclusive: {found.reason}")
    return roots, growth, growth_rtol * frobenius[rows], converged, how, modes, lefts


def delayed_margins(loops: DelayedLoops, j: int, stable: NDArray[np.bool_]):
    """``LoopMargins`` of loop j (its index among the K loops) at every point of ``loops``."""
    return delayed_loop_margins(loops.a_open, loops.a_closed, loops.b, loops.c, loops.delays, j, stable)
