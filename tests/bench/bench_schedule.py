"""Benchmark: a gain-schedule sweep with margins, against python-control's
``stability_margins`` on the same broken loops (issue 24, item 7).

Not collected by pytest; run by hand (python-control is not a dependency; give its
interpreter, which must see vehstab and this directory only through PYTHONPATH):

    PYTHONPATH=$PWD python tests/bench/bench_schedule.py [--speeds 100] [--gains 100] [--repeat 3] \
        [--subset 300] [--control-python /work/venv-control/bin/python]

For each variant of ``configs/remus100_autopilot.yaml`` (the ideal fins, and a first-order
10 rad/s servo on both fins: every loop one state larger per actuator), on the grid speed
0.5..1.5 m/s x rudder heading gain 0.2..2 (``--speeds`` x ``--gains`` points, 10^4 by default)
of cruise-1.0 (``--axis`` replaces the heading gain: with ``--axis cg_offset=0.005:0.03`` no point
repeats another's bare vehicle or either loop, which the schedule's points do; ``vehstab.repeats``):

(a) T_proc: the whole ``vehstab sweep`` process, CSV to a file (median of ``--repeat``);
(b) T_sweep, T_kernel: the same sweep in this process, and the time spent inside
    ``margins.loop_margins`` (wrapped, so it also records every broken loop (A_cl, b, c)
    the sweep hands it, two per point);
(c) python-control: ``stability_margins(ss(A0, b, c, 0), returnall=True)`` on a random
    ``--subset`` of those loops, per call (median), times the loops per point;
(d) the ratios per point: T_proc / N and T_kernel / N against (c) (the issue's target is
    vehstab <= 1/20 of python-control's cost), and the values compared on the subset
    (``bench_margins.compare``: every disagreement with a verdict from the exact L).

Without python-control (``--control-python`` missing or failing to import control) the
python-control lines are skipped with a message.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(HERE))

import bench_margins  # noqa: E402
from bench_margins import compare, run_control  # noqa: E402

from vehstab.stability.closed_loop import margins as margin_kernel  # noqa: E402
from vehstab.stability.eigensystem import eigensystem  # noqa: E402

CONFIG = ROOT / "configs" / "remus100_autopilot.yaml"
SERVO_LINES = (("{name: rudder, fin: rudder, limit: 30}", "{name: rudder, fin: rudder, limit: 30, servo: {bandwidth: 10}}"),
               ("{name: stern, fin: elevator, limit: 30}", "{name: stern, fin: elevator, limit: 30, servo: {bandwidth: 10}}"))


def _no_modulus_reference(a0, b, c) -> float:
    """python-control's sm (min |1 + L|) is not a vehstab quantity, and the reference of
    ``bench_margins`` assumes L(0) finite (these loops have integrators): not compared."""
    return float("nan")


bench_margins.modulus_reference = _no_modulus_reference


def variant(tmp: Path, servo: bool) -> Path:
    text = CONFIG.read_text()
    if servo:
        for old, new in SERVO_LINES:
            assert old in text
            text = text.replace(old, new)
    path = tmp / ("servo.yaml" if servo else "ideal.yaml")
    path.write_text(text)
    return path


def sweep_args(config: Path, out: Path, speeds: int, gains: int, axis: str = "control.gains.rudder.psi=0.2:2") -> list[str]:
    return ["sweep", str(config), "-e", "cruise-1.0", "--grid", f"speed=0.5:1.5:{speeds}",
            "--grid", f"{axis}:{gains}", "-f", "csv", "-o", str(out), "--quiet"]


class Recorder:
    """Wraps ``loop_margins``: the time inside it and the loops it was given."""

    def __init__(self) -> None:
        self.inner = margin_kernel.loop_margins
        self.seconds = 0.0
        self.cpu = 0.0
        self.shared: list = []
        self.loops: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def __call__(self, a, b, c, **kw):
        if kw.get("eig") is not None and not any(kw["eig"] is seen for seen in self.shared):
            # The layer decomposes the closed loop once for its verdict, its modes and all its
            # loops, outside this call: its cost is the kernel's too, so it is timed here on
            # the same matrices.
            self.shared.append(kw["eig"])
            t, cpu = time.perf_counter(), time.process_time()
            eigensystem(a)
            self.seconds += time.perf_counter() - t
            self.cpu += time.process_time() - cpu
        t, cpu = time.perf_counter(), time.process_time()
        out = self.inner(a, b, c, **kw)
        self.seconds += time.perf_counter() - t
        self.cpu += time.process_time() - cpu
        self.loops.append((np.array(a), np.array(b), np.array(c)))
        self.shared = self.shared[-1:]                 # the layer's current eig only
        return out


def in_process(args: list[str]) -> tuple[float, Recorder]:
    from typer.testing import CliRunner

    from vehstab.cli.app import app

    recorder = Recorder()
    margin_kernel.loop_margins = recorder
    try:
        t = time.perf_counter()
        res = CliRunner().invoke(app, args)
        elapsed = time.perf_counter() - t
    finally:
        margin_kernel.loop_margins = recorder.inner
    assert res.exit_code == 0, res.output
    return elapsed, recorder


def whole_process(args: list[str]) -> tuple[float, float]:
    """Wall and CPU time (user + system, of the child) of one ``vehstab`` process."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "vehstab", *args], check=True, cwd=ROOT)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def control_available(python: str) -> bool:
    try:
        subprocess.run([python, "-c", "import control, numpy"], check=True, capture_output=True)
        return True
    except (OSError, subprocess.CalledProcessError):
        return False


def bench(config: Path, args: argparse.Namespace, rng: np.random.Generator, label: str) -> None:
    """Round by round: the whole process, the in-process sweep (kernel timed), then
    python-control on a fresh random subset of the loops; each ratio is taken within a
    round (the same load on a shared machine) and the medians over rounds are printed."""
    n = args.speeds * args.gains
    has_control = control_available(args.control_python)
    if not has_control:
        print(f"[{label}] python-control: skipped ({args.control_python} cannot import control)")
    rounds = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "rows.csv"
        argv = sweep_args(config, out, args.speeds, args.gains, args.axis)
        for k in range(args.repeat):
            proc, proc_cpu = whole_process(argv)
            sweep, recorder = in_process(argv)
            a = np.concatenate([x[0] for x in recorder.loops])
            b = np.concatenate([x[1] for x in recorder.loops])
            c = np.concatenate([x[2] for x in recorder.loops])
            per_point = len(a) / n
            row = {"proc": proc, "proc_cpu": proc_cpu, "sweep": sweep, "kernel": recorder.seconds,
                   "kernel_cpu": recorder.cpu}
            if has_control:
                which = rng.choice(len(a), size=min(args.subset, len(a)), replace=False).tolist()
                npz = Path(tmp) / "loops.npz"
                np.savez(npz, a0=a + b[:, :, None] * c[:, None, :], b=b, c=c)
                pc = run_control(args.control_python, npz, which)
                row["pc"] = statistics.median(pc["time"]) * per_point
                row["pc_cpu"] = statistics.median(pc["cpu"]) * per_point
            rounds.append(row)
            print(f"[{label}] round {k + 1}: process {proc:.2f} s ({proc_cpu:.2f} CPU), sweep {sweep:.2f} s, kernel "
                  f"{recorder.seconds:.2f} s ({recorder.cpu:.2f} CPU)" + (
                      f", python-control {row['pc'] * 1e3:.3f} ms/point ({row['pc_cpu'] * 1e3:.3f} CPU)"
                      if has_control else ""))
    if args.save_loops:
        np.savez(f"{args.save_loops}-{'servo' if 'servo' in label else 'ideal'}.npz", a=a, b=b, c=c)
    med = {key: statistics.median(r[key] for r in rounds) for key in rounds[0]}
    print(f"[{label}] N = {n} points, {len(a)} broken loops of {a.shape[1]} states ({per_point:g} per point); "
          f"medians of {args.repeat} rounds: whole process {med['proc']:.2f} s ({med['proc'] / n * 1e6:.0f} us/point), "
          f"in-process sweep {med['sweep']:.2f} s, margins kernel {med['kernel']:.2f} s "
          f"({med['kernel'] / n * 1e6:.0f} us/point, {med['kernel'] / med['sweep']:.0%} of the sweep)")
    if not has_control:
        return
    for what, key in (("whole process", "proc"), ("margins kernel", "kernel")):
        wall = statistics.median(r[key] / n / r["pc"] for r in rounds)
        cpus = sorted(r[key + "_cpu"] / n / r["pc_cpu"] for r in rounds)
        cpu = statistics.median(cpus)
        print(f"[{label}] per point, vehstab {what} / python-control stability_margins: {wall:.3f} wall "
              f"(1/{1 / wall:.1f}), {cpu:.3f} CPU (1/{1 / cpu:.1f}); median over rounds (CPU rounds from "
              f"1/{1 / cpus[-1]:.1f} to 1/{1 / cpus[0]:.1f}: a shared machine's spread); target <= 1/20")
    sub = np.array(which)
    result = margin_kernel.loop_margins(a[sub], b[sub], c[sub])
    report = compare(a[sub], b[sub], c[sub], result, pc, list(range(len(sub))), args.rtol)
    report["compared"].pop("sm", None)
    report["counts"].pop("sm", None)
    lines = [line for line in report["lines"] if not line.startswith("[sm]")]
    print(f"[{label}] values on the last subset (rtol {args.rtol:g}): compared {report['compared']}; "
          f"disagreements {report['counts'] or 'none'}")
    for line in lines[:20]:
        print(f"[{label}]   {line}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--speeds", type=int, default=100)
    parser.add_argument("--gains", type=int, default=100)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--subset", type=int, default=300, help="loops given to python-control")
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--seed", type=int, default=20241225)
    parser.add_argument("--control-python", default="/work/venv-control/bin/python")
    parser.add_argument("--save-loops", default=None, metavar="PREFIX",
                        help="save the recorded loops to PREFIX-ideal.npz / PREFIX-servo.npz (for profiling)")
    parser.add_argument("--variant", choices=("both", "ideal", "servo"), default="both")
    parser.add_argument("--axis", default="control.gains.rudder.psi=0.2:2", metavar="PARAM=LO:HI",
                        help="the second axis (--gains values). The default schedule repeats each speed's bare "
                             "vehicle and depth loop at every heading gain, which vehstab computes once "
                             "(vehstab.repeats); cg_offset=0.005:0.03 changes both planes at every point")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        for servo in ((False, True) if args.variant == "both" else (args.variant == "servo",)):
            bench(variant(Path(tmp), servo), args, rng, "servos W=10" if servo else "ideal fins")


if __name__ == "__main__":
    sys.exit(main())
