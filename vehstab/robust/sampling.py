"""Samples of an uncertainty box: scrambled Sobol points, computed chunk by chunk.

``SobolPoints`` is a ``sweep.scattered.PointSet``: the engine asks it for the parameter
values of samples ``start..stop-1``, and it makes them then, from the scrambled Sobol
sequence of ``seed`` fast-forwarded to ``start`` (``scipy.stats.qmc.Sobol``), mapped by
each parameter's inverse CDF (``robust.spec``).  Sample k is the same whatever the chunks,
the engine or the machine (the scrambling and the sequence are integer arithmetic; the
inverse CDFs use no BLAS), and 10^6 samples cost the memory of a chunk.

Sobol points keep their balance only in powers of two, so the count is rounded up to one
(``sample_count``), and said.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import ConfigError
from vehstab.physics.vehicle import Vehicle
from vehstab.robust.spec import UncertaintyBox
from vehstab.sweep.scattered import PointSet

Array = NDArray[np.float64]
DEFAULT_SAMPLES = 4_096
MAX_SAMPLES = 2 ** 26           # ~67 million: the per-sample results held are ~17 bytes each (~1.1 GB)
DEFAULT_SEED = 0


def sample_count(requested: int) -> int:
    """The power of two at or above ``requested`` (refused below 2 and above ``MAX_SAMPLES``)."""
    if requested < 2:
        raise ConfigError(f"--samples must be >= 2 (got {requested}); expected a few thousand, e.g. 4096")
    if requested > MAX_SAMPLES:
        raise ConfigError(f"--samples must be at most {MAX_SAMPLES:,} (got {requested:,}): the per-sample growth "
                          "rates and verdicts are kept for the worst cases and the plot")
    return 1 << (int(requested) - 1).bit_length()


def sobol_unit(dimension: int, seed: int, start: int, stop: int) -> Array:
    """Points ``start..stop-1`` of the scrambled Sobol sequence of ``seed`` in [0, 1)^d."""
    from scipy.stats import qmc

    engine = qmc.Sobol(dimension, scramble=True, rng=seed)
    if start:
        engine.fast_forward(start)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)           # "balance properties": a chunk is a slice
        return engine.random(stop - start)


@dataclass(frozen=True)
class SobolPoints(PointSet):
    """``size`` samples of ``box`` at the config's vehicle and motion (module docstring)."""

    vehicle: Vehicle
    motion: object
    box: UncertaintyBox
    count: int
    seed: int = DEFAULT_SEED

    @property
    def names(self) -> tuple[str, ...]:
        return self.box.names

    @property
    def size(self) -> int:
        return self.count

    def unit_at(self, start: int, stop: int) -> Array:
        return sobol_unit(self.box.dimension, self.seed, start, stop)

    def values_at(self, start: int, stop: int) -> dict[str, Array]:
        values = self.box.from_unit(self.unit_at(start, stop))
        return {name: values[:, k] for k, name in enumerate(self.names)}
