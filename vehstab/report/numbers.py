"""Numbers as results print them: JSON-safe values and rates in words."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def finite_or_none(x: Any) -> Any:
    """A JSON-safe copy: floats that are NaN or infinite become None, recursively."""
    if isinstance(x, dict):
        return {k: finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite_or_none(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def rate_text(growth: float) -> str:
    return f"{growth:.4g} 1/s (time constant {1.0 / abs(growth):.3g} s)" if growth else f"{growth:.4g} 1/s"
