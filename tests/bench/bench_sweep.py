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

(d) T_proc:  the whole ``vehstab sweep`` process on the N-point grid, JSONL to a file,
             against T_bare, a bare process that computes eigvals of N stacked 9x9
             matrices (target <= 1.0), run alternately so the two see the same load;
(e) analyze: ``vehstab analyze configs/remus100.yaml`` against a bare
             ``import numpy, scipy.linalg, yaml`` process (target <= 2.0);
(f) peak RSS of the whole sweep process at 10^6 points (``--rss-points``, target
             <= 600 MB), output to /dev/null;
(g) python-control: ``nlsys`` + ``linearize`` + ``poles()`` on the same 9-D vector field,
             per point (run alternately with (d)), against vehstab's whole-process time per point (target >= 100x);
             needs python-control, in this interpreter or in ``--control-python`` (e.g. a
             throwaway venv: python -m venv /tmp/pcvenv && /tmp/pcvenv/bin/pip install
             control numpy scipy); the line is skipped without it;
(h) T_hydro: the whole ``vehstab sweep`` of configs/remus100_finned.yaml (cruise-1.0 only)
             on N points, a cg_offset x speed grid and a speed-only one, against the same
             sweep of the same config without its ``hydrodynamics:`` key (target <= 1.5),
             run alternately;
and the share of the grid's points that the fast path (``vehstab.stability.ideal.fast``) sends
back to the general path.

Prints the median of ``--repeat`` runs of each, T_sweep/T_eig (target <= 2.0),
T_loop/T_sweep (target >= 10) and the ratios above.  On a shared machine the absolute
times are noisy; the ratios, measured side by side, are what to compare.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

import vehstab.stability.ideal.layer as ideal_layer
from vehstab.pipeline.analysis import analyze
from vehstab.config import parse_config
from vehstab.physics.equilibria import AxialMotion
from vehstab.stability.ideal.tolerances import Tolerances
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
CONTROL_POINTS = 100
ROOT = Path(__file__).resolve().parents[2]
BARE_EIG = ("import numpy as np; a = np.random.default_rng(0).standard_normal(({n}, 9, 9)); "
            "np.linalg.eigvals(a)")
BARE_IMPORT = "import numpy, scipy.linalg, yaml"
PEAK_RSS = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True); "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
CONTROL = """
import sys, time, numpy as np, control
from vehstab.physics import dynamics
from vehstab.physics.equilibria import AxialMotion, axial_state
from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.vehicle import Vehicle
cg, speed = np.linspace(0.001, 0.1, {k}), np.linspace(0.01, 2.0, {k})
states = axial_state(mass_properties(Vehicle(semiaxes=(1.0, 0.5, 0.25), cg_offset=cg)), AxialMotion("sway", 1, speed, 0.0))
# The peer gets the fastest field there is: one vehicle's mass properties (batch shape ())
# and a 1-D state, vector_field's single-state path (~14 us a call here).
vehicles = [mass_properties(Vehicle(semiaxes=(1.0, 0.5, 0.25), cg_offset=float(c))) for c in cg]
calls = [0]
def field(t, x, u, params, one):
    calls[0] += 1
    return dynamics.vector_field(one, x)
times = []
for _ in range({repeat}):
    calls[0] = 0
    t0 = time.perf_counter()
    for i in range({k}):
        sys_i = control.nlsys(lambda t, x, u, params, one=vehicles[i]: field(t, x, u, params, one),
                              None, inputs=0, outputs=9, states=9)
        control.linearize(sys_i, states[i], []).poles()
    times.append((time.perf_counter() - t0) / {k})
t0 = time.perf_counter()
for _ in range(1000):
    dynamics.vector_field(vehicles[0], states[0])
print(calls[0] / {k}, (time.perf_counter() - t0) / 1000, sorted(times)[len(times) // 2])
"""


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


def process_time(argv: list[str], env: dict | None = None) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def side_by_side(a: list[str], b: list[str], repeat: int, env: dict,
                 reported: list[str] | None = None) -> tuple[float, ...]:
    """Medians of ``repeat`` alternating runs of two processes (the same load for both),
    the median of their ratios run by run (steadier when the machine's speed drifts), and
    of a third, ``reported``, which prints its own figures on stdout (medians of each of
    its last three numbers)."""
    ta, tb, tc = [], [], []
    for _ in range(repeat):
        ta.append(process_time(a, env))
        tb.append(process_time(b, env))
        if reported:
            out = subprocess.run(reported, check=True, env=env, capture_output=True, text=True).stdout
            tc.append([float(x) for x in out.split()[-3:]])
    medians = (statistics.median(ta), statistics.median(tb), statistics.median(x / y for x, y in zip(ta, tb)))
    return medians + ((tuple(statistics.median(col) for col in zip(*tc)),) if reported else ())


def sweep_argv(config: Path, n: int, output: str) -> list[str]:
    grid = [arg for spec in grid_specs(n) for arg in ("--grid", spec)]
    return [sys.executable, "-m", "vehstab", "sweep", str(config), *grid, "-f", "jsonl", "-o", output, "-q"]


def peak_rss_mb(argv: list[str], env: dict) -> float:
    out = subprocess.run([sys.executable, "-c", PEAK_RSS, *argv], check=True, env=env, capture_output=True,
                         text=True).stdout
    return int(out.split()[-1]) / 1024.0              # ru_maxrss is in kB on Linux


def control_python(option: str | None) -> str | None:
    """The interpreter that has python-control: --control-python, else this one if it can."""
    if option:
        return option
    probe = subprocess.run([sys.executable, "-c", "import control"], capture_output=True)
    return sys.executable if probe.returncode == 0 else None


def fallback_share(grid, tol: Tolerances, chunks) -> float:
    """Share of the grid's points that the fast path leaves to the general path."""
    general, seen = ideal_layer._analyse_general, []

    def counting(mp, mu, group, tol_, spec, cert, idx, *rest):
        seen.append(idx.size)
        general(mp, mu, group, tol_, spec, cert, idx, *rest)

    ideal_layer._analyse_general = counting
    try:
        for _ in EmbeddedEngine().run(grid, tol, chunks):
            pass
    finally:
        ideal_layer._analyse_general = general
    return sum(seen) / grid.size


def hydro_configs(folder: Path) -> tuple[Path, Path]:
    """The finned REMUS with only its cruise-1.0, with and without ``hydrodynamics:``."""
    config = yaml.safe_load((ROOT / "configs/remus100_finned.yaml").read_text())
    config["equilibria"] = [e for e in config["equilibria"] if e["name"] == "cruise-1.0"]
    hydro, ideal = folder / "finned_cruise.yaml", folder / "finned_cruise_ideal.yaml"
    hydro.write_text(yaml.safe_dump(config, sort_keys=False))
    del config["hydrodynamics"]
    ideal.write_text(yaml.safe_dump(config, sort_keys=False))
    return hydro, ideal


def hydro_grids(n: int) -> dict[str, list[str]]:
    """The two grids of (h): cg_offset x speed, and speed alone (where the ideal sweep is
    cheapest: one vehicle, so the dissipative layer's share is largest)."""
    rows = 400 if n % 400 == 0 else 1
    return {"cg_offset x speed": [f"cg_offset=0.001:0.04:{rows}", f"speed=0.1:2:{n // rows}"],
            "speed": [f"speed=0.1:2:{n}"]}


def hydro_sweep_argv(config: Path, grid: list[str], output: str) -> list[str]:
    args = [arg for spec in grid for arg in ("--grid", spec)]
    return [sys.executable, "-m", "vehstab", "sweep", str(config), *args, "-f", "jsonl", "-o", output, "-q"]


def verdict_line(name: str, value: float, target: str, met: bool) -> str:
    return f"{name:<44s} {value:8.2f}   (target {target}: {'met' if met else 'NOT met'})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200_000, help="points (default 200000)")
    parser.add_argument("--repeat", type=int, default=5, help="runs per measurement (default 5)")
    parser.add_argument("--rss-points", type=int, nargs="*", default=[1_000_000],
                        help="grid sizes for the peak-RSS runs (default 1000000; e.g. 1000000 10000000)")
    parser.add_argument("--control-python", default=None, metavar="PYTHON",
                        help="an interpreter with python-control installed (default: this one, if it has it)")
    parser.add_argument("--skip-processes", action="store_true", help="only the in-process measurements (a)-(c)")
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

    share = fallback_share(grid, tol, chunks)

    print(f"N = {n:,} points, median of {repeat} runs, chunk size {DEFAULT_CHUNK_SIZE:,}")
    print(f"(a) T_eig   eigvals of N stacked 9x9        {t_eig:9.3f} s")
    print(f"(b) T_sweep embedded sweep engine, N points  {t_sweep:9.3f} s  ({n / t_sweep:,.0f} points/s)")
    print(f"(c) T_loop  scalar analyze() loop, scaled     {t_loop:9.3f} s  "
          f"({LOOP_POINTS:,} points measured, {t_loop / n * 1e3:.3f} ms/point)")
    print(f"fast path: {share:.3%} of the grid's points fall back to the general path")
    print(verdict_line("T_sweep / T_eig", t_sweep / t_eig, "<= 2.0", t_sweep / t_eig <= 2.0))
    print(verdict_line("T_loop / T_sweep", t_loop / t_sweep, ">= 10", t_loop / t_sweep >= 10))
    if args.skip_processes:
        return
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    # Byte-compile the package first, as an install does: with PYTHONDONTWRITEBYTECODE set
    # (or a read-only tree) every process would otherwise recompile the modules changed
    # since their .pyc, ~0.1 s here, which numpy's installed modules never pay.
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "vehstab")], check=True,
                   stdout=subprocess.DEVNULL)
    folder = Path(tempfile.mkdtemp(prefix="vehstab-bench-"))
    try:
        config = folder / "bench.yaml"
        config.write_text(CONFIG)
        python = control_python(args.control_python)
        control = [python, "-c", CONTROL.format(k=CONTROL_POINTS, repeat=1)] if python else None
        t_proc, t_bare, pairwise, *t_control = side_by_side(sweep_argv(config, n, str(folder / "rows.jsonl")),
                                                  [sys.executable, "-c", BARE_EIG.format(n=n)], repeat, env, control)
        print(f"(d) T_proc  whole `vehstab sweep`, JSONL file {t_proc:9.3f} s  ({t_proc / n * 1e6:.2f} us/point)")
        print(f"    T_bare  bare process, eigvals of N 9x9   {t_bare:9.3f} s")
        print(verdict_line("T_proc / T_bare", t_proc / t_bare, "<= 1.0", t_proc / t_bare <= 1.0)
              + f"; run by run {pairwise:.2f}")
        t_an, t_imp, _ = side_by_side([sys.executable, "-m", "vehstab", "analyze", str(ROOT / "configs/remus100.yaml")],
                                   [sys.executable, "-c", BARE_IMPORT], repeat, env)
        print(f"(e) analyze remus100.yaml {t_an:.3f} s, bare `{BARE_IMPORT}` {t_imp:.3f} s")
        print(verdict_line("T_analyze / T_import", t_an / t_imp, "<= 2.0", t_an / t_imp <= 2.0))
        for points in args.rss_points:
            rss = peak_rss_mb(sweep_argv(config, points, os.devnull), env)
            print(verdict_line(f"(f) peak RSS, {points:,} points (MB)", rss, "<= 600", rss <= 600))
        if not t_control:
            print("(g) python-control not importable: skipped (see --control-python)")
        else:
            calls, per_call, per_point = t_control[0]
            ratio = per_point / (t_proc / n)
            print(f"(g) python-control nlsys+linearize+poles  {per_point * 1e6:9.1f} us/point "
                  f"({CONTROL_POINTS} points, run alternately with (d)); vehstab whole process "
                  f"{t_proc / n * 1e6:.2f} us/point")
            print(f"    of which {calls:.0f} calls of vehstab's vector_field a point at {per_call * 1e6:.1f} us each "
                  f"({calls * per_call / per_point:.0%} of its time)")
            print(verdict_line("python-control / vehstab per point", ratio, ">= 100", ratio >= 100))
        hydro, ideal = hydro_configs(folder)
        for label, grid_spec in hydro_grids(n).items():
            t_hydro, t_ideal, pairwise = side_by_side(hydro_sweep_argv(hydro, grid_spec, str(folder / "hydro.jsonl")),
                                            hydro_sweep_argv(ideal, grid_spec, str(folder / "ideal.jsonl")), repeat, env)
            print(f"(h) T_hydro finned REMUS cruise, {label} grid: {t_hydro:.3f} s, without hydrodynamics "
                  f"{t_ideal:.3f} s ({(t_hydro - t_ideal) / n * 1e6:.2f} us/point extra)")
            print(verdict_line(f"T_hydro / T_ideal ({label})", t_hydro / t_ideal, "<= 1.5", t_hydro / t_ideal <= 1.5)
                  + f"; run by run {pairwise:.2f}")
    finally:
        shutil.rmtree(folder, ignore_errors=True)

if __name__ == "__main__":
    main()
