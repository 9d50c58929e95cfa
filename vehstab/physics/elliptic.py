"""Carlson's symmetric elliptic integral R_D, vectorised in numpy.

scipy.special.elliprd computes the same function, but importing scipy.special costs
~0.3 s, which is most of ``vehstab analyze``'s start-up; this duplication algorithm is a
few array operations and agrees with it to ~1e-15 (tests/test_added_mass.py).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

# Iterate the duplication until every |delta| < _DELTA_STOP; the truncation error of the
# fifth-order series below is then O(delta^6) ~ 1e-18 (Carlson 1995, Numer. Algorithms 10).
_DELTA_STOP = 1e-3
_MAX_STEPS = 100


def carlson_rd(x: ArrayLike, y: ArrayLike, z: ArrayLike) -> NDArray[np.float64]:
    """R_D(x, y, z) = (3/2) int_0^inf dt / ((t + z)^(3/2) sqrt((t + x)(t + y))).

    x, y >= 0 (at most one zero), z > 0; broadcasts.  Carlson's duplication theorem
    (DLMF 19.26.20) with the series of DLMF 19.36.2.
    """
    x, y, z = (np.array(a, dtype=float) for a in np.broadcast_arrays(x, y, z))
    total = np.zeros_like(z)
    factor = np.ones_like(z)
    # Each element stops duplicating once its own deltas are small, so its value does not
    # depend on the other elements of the batch.
    for _ in range(_MAX_STEPS):
        mean = (x + y + 3.0 * z) / 5.0
        dx, dy, dz = (mean - x) / mean, (mean - y) / mean, (mean - z) / mean
        going = np.maximum(np.maximum(np.abs(dx), np.abs(dy)), np.abs(dz)) >= _DELTA_STOP
        if not going.any():
            break
        sx, sy, sz = np.sqrt(x), np.sqrt(y), np.sqrt(z)
        lam = sx * sy + sx * sz + sy * sz
        total = np.where(going, total + factor / (sz * (z + lam)), total)
        factor = np.where(going, factor / 4.0, factor)
        x, y, z = (np.where(going, (c + lam) / 4.0, c) for c in (x, y, z))
    ea = dx * dy
    eb = dz * dz
    ec = ea - eb
    ed = ea - 6.0 * eb
    ee = ed + ec + ec
    series = (1.0 + ed * (-3.0 / 14.0 + 9.0 / 88.0 * ed - 9.0 / 52.0 * dz * ee)
              + dz * (ee / 6.0 + dz * (-9.0 / 22.0 * ec + dz * 3.0 / 26.0 * ea)))
    return 3.0 * total + factor * series / (mean * np.sqrt(mean))
