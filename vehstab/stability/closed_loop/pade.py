"""The Pade approximant of a delay e^{-sT} as a state-space block (``linearize --pade N``).

The diagonal [N/N] approximant of e^{-x}, x = sT, is P(-x) / P(x) with
P(x) = sum_k c_k x^k, c_k = (2N - k)! N! / ((2N)! k! (N - k)!) (Baker & Graves-Morris, Pade
Approximants, 1996): all-pass, unit DC gain, its poles in the left half-plane.  Realised
here in controllable canonical form in x, then scaled to s: A = F / T, b = g / T, so that
its states carry the unit of the command it delays; c and d = (-1)^N are dimensionless.
The companion form's conditioning grows fast with N (the coefficients span ~ (2N)!): orders
up to MAX_ORDER are offered, which is where its poles are still accurate to ~1e-8.
"""

from __future__ import annotations

from math import factorial

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
MAX_ORDER = 12


def pade_coefficients(order: int) -> Array:
    """c_0..c_N of P(x) (module docstring), c_0 = 1."""
    n = order
    return np.array([factorial(2 * n - k) * factorial(n) / (factorial(2 * n) * factorial(k) * factorial(n - k))
                     for k in range(n + 1)])


def pade_block(delay: float, order: int) -> tuple[Array, Array, Array, float]:
    """(A, b, c, d) of the [N/N] Pade approximant of e^{-s delay}: x' = A x + b u,
    y = c x + d u; A (N, N), b (N,), c (N,), d a float.  ``delay`` > 0, 1 <= order <= MAX_ORDER."""
    if not 1 <= order <= MAX_ORDER or not delay > 0:
        raise ValueError(f"pade_block needs delay > 0 and 1 <= order <= {MAX_ORDER}")
    p = pade_coefficients(order)                   # P(x), ascending
    q = p / p[-1]                                  # monic denominator P(x)
    num = p * (-1.0) ** np.arange(order + 1) / p[-1]   # P(-x) / lead of P
    d = float(num[-1])                             # (-1)^N
    r = num[:-1] - d * q[:-1]                      # strictly proper remainder, ascending
    f = np.zeros((order, order))
    f[:-1, 1:] = np.eye(order - 1)
    f[-1, :] = -q[:-1]
    g = np.zeros(order)
    g[-1] = 1.0
    return f / delay, g / delay, r.copy(), d
