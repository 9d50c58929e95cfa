"""Benchmark: ``vehstab robust`` of N samples against ``vehstab sweep`` of N points, side by side.

Not collected by pytest; run by hand:

    python tests/bench/bench_robust.py [--n 32768] [--repeat 3]

Both run in this process on the embedded engine, on configs/remus100_finned.yaml (cruise-1.0,
dissipative layer): (a) T_sweep, the sweep engine over a Cartesian grid of N points of the
rudder's area and lift slope (two axes of sqrt N); (b) T_robust, the whole robust analysis of N
Sobol samples of the same two parameters (samples, local search, re-analyses, sensitivities,
tornado).  Alternated, median of ``--repeat``; prints T_robust / T_sweep (target <= 1.3) and the
peak RSS of a robust run of ``--rss-n`` samples in a child process (bounded like a sweep's).
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from vehstab.config import load_config                                    # noqa: E402
from vehstab.robust import build_box, robust_analysis                     # noqa: E402
from vehstab.stability.ideal.tolerances import Tolerances                 # noqa: E402
from vehstab.stability.layers import LAYERS                               # noqa: E402
from vehstab.sweep.engine import EmbeddedEngine, chunk_bounds             # noqa: E402
from vehstab.sweep.grid import build_grid, select_motion                  # noqa: E402

CONFIG = ROOT / "configs" / "remus100_finned.yaml"
SPECS = ["hydrodynamics.fins.0.area=0.01:0.02", "hydrodynamics.fins.0.lift_slope=2.5:3.5"]


def sweep_seconds(cfg, n: int) -> float:
    side = int(math.isqrt(n))
    grid = build_grid(cfg, [f"{s.split('=')[0]}={s.split('=')[1]}:{side}" for s in SPECS], "cruise-1.0")
    t0 = time.perf_counter()
    for _ in EmbeddedEngine().run(grid, Tolerances(), chunk_bounds(grid.size)):
        pass
    return (time.perf_counter() - t0) * n / grid.size


def robust_seconds(cfg, n: int) -> float:
    motion = select_motion(cfg, "cruise-1.0")
    box = build_box(cfg, motion, SPECS)
    t0 = time.perf_counter()
    robust_analysis(cfg.vehicle, motion, box, LAYERS["dissipative"], n)
    return time.perf_counter() - t0


def peak_rss_mb(n: int) -> float:
    code = ("import resource, sys; sys.argv = ['vehstab', 'robust', %r, '-e', 'cruise-1.0', '-u', %r, '-u', %r, "
            "'-n', '%d', '-q', '-f', 'json']; from vehstab.cli.app import app\n"
            "try:\n    app()\nexcept SystemExit:\n    pass\n"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, file=sys.stderr)") % (
        str(CONFIG), SPECS[0], SPECS[1], n)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    return float(out.stderr.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=32_768)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--rss-n", type=int, default=0, help="also measure the peak RSS at this many samples")
    args = parser.parse_args()
    cfg = load_config(CONFIG)
    sweep_t, robust_t = [], []
    for _ in range(args.repeat):
        sweep_t.append(sweep_seconds(cfg, args.n))
        robust_t.append(robust_seconds(cfg, args.n))
    s, r = statistics.median(sweep_t), statistics.median(robust_t)
    print(f"N = {args.n:,}: T_sweep {s:.2f} s, T_robust {r:.2f} s, T_robust/T_sweep = {r / s:.3f} (target <= 1.3)")
    if args.rss_n:
        print(f"peak RSS of robust at {args.rss_n:,} samples: {peak_rss_mb(args.rss_n):.0f} MB")


if __name__ == "__main__":
    main()
