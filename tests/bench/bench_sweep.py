"""Benchmark of ``vehstab sweep``'s engine against its two natural yardsticks.

Not collected by pytest (the name is not ``test_*.py``); run by hand:

    python tests/bench/bench_sweep.py [--repeat 5] [--n 200000]

(a) T_eig:   ``np.linalg.eigvals`` on N stacked random 9x9 matrices, the floor of any
             method that needs a spectrum per point;
(b) T_sweep: full classification of N grid points (bottom-heavy triaxial vehicle,
             cg_offset x speed, translation along b2) through the embedded engine that
             ``vehstab sweep`` uses, writing nowhere;
(c) T_loop:  the scalar path, ``analyze(vehicle, [motion])`` called in a Python loop on
             2,000 points, scaled to N.

Prints the median of ``--repeat`` runs of each, T_sweep/T_eig (target <= 2.0) and
T_loop/T_sweep (target >= 10).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from typing import Callable

import numpy as np

from vehstab.analysis import analyze
from vehstab.config import parse_config
from vehstab.physics.equilibria import AxialMotion
from vehstab.stability.verdict import Tolerances
from vehstab.sweep import DEFAULT_CHUNK_SIZE, EmbeddedEngine, build_grid, chunk_bounds

CONFIG = """\
name: bench triaxial bottom-heavy
semiaxes: [1.0, 0.5, 0.25]
cg_offset: 0.05
equilibria:
  - name: sway
    axis: b2
    speed: 0.5
"""
LOOP_POINTS = 2_000


def median_time(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def grid_specs(n: int) -> list[str]:
    """A cg_offset x speed grid of exactly n points (n = rows * cols)."""
    rows = 400 if n % 400 == 0 else 1
    return [f"cg_offset=0.001:0.1:{rows}", f"speed=0:2:{n // rows}"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200_000, help="points (default 200000)")
    parser.add_argument("--repeat", type=int, default=5, help="runs per measurement (default 5)")
    args = parser.parse_args()
    n, repeat = args.n, args.repeat

    rng = np.random.default_rng(0)
    mats = rng.standard_normal((n, 9, 9))
    t_eig = median_time(lambda: np.linalg.eigvals(mats), repeat)

    cfg = parse_config(CONFIG)
    grid = build_grid(cfg, grid_specs(n))
    assert grid.size == n
    chunks = chunk_bounds(grid.size, DEFAULT_CHUNK_SIZE)
    tol = Tolerances()
    t_sweep = median_time(lambda: sum(len(c) for c in EmbeddedEngine().run(grid, tol, chunks)), repeat)

    pick = np.linspace(0, n - 1, LOOP_POINTS).astype(int)
    values = grid.values_at(0, n)
    points = [(float(values["cg_offset"][i]), float(values["speed"][i])) for i in pick]

    def loop() -> None:
        for cg, speed in points:
            analyze(dataclasses.replace(cfg.vehicle, cg_offset=cg), [AxialMotion("p", 1, speed, 0.0)], tol)

    t_loop = median_time(loop, repeat) * n / LOOP_POINTS

    print(f"N = {n:,} points, median of {repeat} runs, chunk size {DEFAULT_CHUNK_SIZE:,}")
    print(f"(a) T_eig   eigvals of N stacked 9x9        {t_eig:9.3f} s")
    print(f"(b) T_sweep embedded sweep engine, N points  {t_sweep:9.3f} s  ({n / t_sweep:,.0f} points/s)")
    print(f"(c) T_loop  scalar analyze() loop, scaled     {t_loop:9.3f} s  "
          f"({LOOP_POINTS:,} points measured, {t_loop / n * 1e3:.3f} ms/point)")
    print(f"T_sweep / T_eig  = {t_sweep / t_eig:6.2f}   (target <= 2.0: {'met' if t_sweep / t_eig <= 2.0 else 'NOT met'})")
    print(f"T_loop / T_sweep = {t_loop / t_sweep:6.1f}   (target >= 10: {'met' if t_loop / t_sweep >= 10 else 'NOT met'})")


if __name__ == "__main__":
    main()
