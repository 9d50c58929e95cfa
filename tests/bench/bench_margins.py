"""Benchmark and cross-check of ``vehstab.stability.closed_loop.margins.loop_margins`` against
python-control's ``stability_margins``.

Not collected by pytest (the name is not ``test_*.py``); run by hand:

    python tests/bench/bench_margins.py [--n 10000] [--repeat 5] [--control-python /tmp/pcvenv/bin/python]

python-control is not a dependency: it runs in another interpreter (a throwaway venv:
``python -m venv /tmp/pcvenv && /tmp/pcvenv/bin/pip install control numpy scipy``), in a
subprocess that reads the loops from an .npz and writes its answers to another.

(i)   N random stable SISO loops shaped like the product's (the linearised closed loop of a
      finned REMUS 100 autopilot, one loop broken): m = 12 states (6 velocities, 2 attitude
      angles, heading, depth and two integrators), a fast lightly damped pair near 7 rad/s,
      slower pairs and real modes down to 0.01 1/s, in random coordinates, random b and c;
      ``--shape remus`` (default) decouples the two planes as a steady level cruise does
      (the rudder loop sees the 6 lateral states), ``--shape coupled`` couples all 12;
(ii)  ``loop_margins`` on all N, the median of ``--repeat`` runs;
(iii) ``control.stability_margins(ss(A0, b, c, 0), returnall=True)`` on each loop, timed
      per call (median); the ratio of per-point times, run by run (a vehstab run, then
      python-control on a ``--subset`` of the loops), is reported as the median of the runs;
(iv)  the values: gain crossovers and their phase margins, the gain margins nearest 1 and
      their frequencies, to ``--rtol`` relative where both report them, every
      disagreement printed with a verdict from the exact L(jw) of the float64 data (an
      mpmath solve at 30 digits: |L| - 1, Im L / |L|, the phase, -1/L at each side's
      frequency); and python-control's
      ``sm`` (min |1 + L(jw)|) against a dense grid refined by a scalar optimiser.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

from vehstab.stability.closed_loop.margins import loop_margins

PC_SCRIPT = r"""
import json, sys, time, warnings
import numpy as np
import control
warnings.simplefilter("ignore")
data = np.load(sys.argv[1])
a0, b, c = data["a0"], data["b"], data["c"]
which = json.loads(sys.argv[3])
out = {"gm": [], "pm": [], "sm": [], "wpc": [], "wgc": [], "wms": [], "time": [], "cpu": [], "error": []}
for i in which:
    sys_ = control.ss(a0[i], b[i][:, None], c[i][None, :], 0)
    t, cpu = time.perf_counter(), time.process_time()
    try:
        res = control.stability_margins(sys_, returnall=True)
        err = ""
    except Exception as e:   # recorded, not fatal
        res, err = [np.array([])] * 6, repr(e)
    out["time"].append(time.perf_counter() - t)
    out["cpu"].append(time.process_time() - cpu)
    out["error"].append(err)
    for key, val in zip(("gm", "pm", "sm", "wpc", "wgc", "wms"), res):
        out[key].append(np.atleast_1d(np.asarray(val, float)).tolist())
json.dump(out, open(sys.argv[2], "w"))
"""


def _modes(rng: np.random.Generator, size: int, pairs: list[tuple[float, float]], slow: float = 0.01) -> np.ndarray:
    """A real block-diagonal matrix of the given (wn, zeta) pairs, the rest real modes in
    [slow, 5] 1/s, seen in random coordinates S = I + 0.5 randn (coupled, moderately non-normal)."""
    blocks = []
    for wn, zeta in pairs:
        s, w = -zeta * wn, wn * np.sqrt(1 - zeta * zeta)
        blocks.append(np.array([[s, w], [-w, s]]))
    while sum(len(x) for x in blocks) < size:
        blocks.append(np.array([[-np.exp(rng.uniform(np.log(slow), np.log(5.0)))]]))
    lam = np.zeros((size, size))
    i = 0
    for blk in blocks:
        lam[i:i + len(blk), i:i + len(blk)] = blk
        i += len(blk)
    s = np.eye(size) + 0.5 * rng.standard_normal((size, size))
    return s @ lam @ np.linalg.inv(s)


def _roll(rng):
    return 7.0 * np.exp(rng.uniform(-0.1, 0.1)), rng.uniform(0.02, 0.3)


def _slow_pair(rng):
    return np.exp(rng.uniform(np.log(0.05), np.log(3.0))), rng.uniform(0.05, 0.9)


def remus_like_loops(n: int, rng: np.random.Generator, m: int = 12, shape: str = "remus"):
    """N closed loops (A_cl, b, c) of size m = 12 (u v w p q r phi theta, psi, z and two
    integrators).

    ``remus``: the shape of a finned REMUS autopilot's rudder loop at a steady level cruise,
    where the vertical and horizontal planes decouple: a lateral block (v, p, r, phi, psi,
    int psi: the roll pair near 7 rad/s, damping 0.02-0.3, a slower pair, slow real modes of
    the heading loop) and a longitudinal one (u, w, q, theta, z, int z: one or two slower
    pairs and real modes), in random coordinates within each block, the states interleaved
    in the model's order; b (the rudder) and c (its law row) on the lateral states only; the
    off-block entries carry round-off (1e-16 of ||A||) as a linearisation would.
    ``coupled``: every state coupled: the roll pair, one to three slower pairs and real modes
    down to 0.01 1/s in random 12-D coordinates, b and c random.
    c is then scaled so that the peak of |T(jw)| = |L / (1 + L)| on a log grid is e^U(-0.5, 0.5),
    as a tuned autopilot's complementary sensitivity is (random gains give loops that are
    all but unstable, disk margins ~0.01, which no autopilot has)."""
    a = np.empty((n, m, m))
    b = np.zeros((n, m))
    c = np.zeros((n, m))
    lateral = np.array([1, 3, 5, 6, 8, 10])[: m // 2]           # v p r phi psi int_psi
    longitudinal = np.setdiff1d(np.arange(m), lateral)
    gain = np.ones(n)
    for k in range(n):
        if shape == "coupled":
            a[k] = _modes(rng, m, [_roll(rng)] + [_slow_pair(rng) for _ in range(rng.integers(1, 4))])
            b[k], c[k] = rng.standard_normal(m), rng.standard_normal(m) * gain[k]
            continue
        lat = _modes(rng, len(lateral), [_roll(rng), _slow_pair(rng)])
        lon = _modes(rng, len(longitudinal), [_slow_pair(rng) for _ in range(rng.integers(1, 3))])
        full = 1e-16 * np.linalg.norm(lat) * rng.standard_normal((m, m))
        full[np.ix_(lateral, lateral)] = lat
        full[np.ix_(longitudinal, longitudinal)] = lon
        a[k] = full
        b[k, lateral] = rng.standard_normal(len(lateral))
        c[k, lateral] = rng.standard_normal(len(lateral)) * gain[k]
    q, vec = np.linalg.eig(a)
    res = np.einsum("pi,pij->pj", c.astype(complex), vec) * np.linalg.solve(vec, b.astype(complex)[..., None])[..., 0]
    w = np.logspace(-3, 2, 500)
    peak = np.abs((res[:, None, :] / (1j * w[None, :, None] - q[:, None, :])).sum(-1)).max(axis=1)
    c *= (np.exp(rng.uniform(-0.5, 0.5, n)) / peak)[:, None]
    return a, b, c


def open_loop(a0: np.ndarray, b: np.ndarray, c: np.ndarray, w) -> np.ndarray:
    w = np.atleast_1d(np.asarray(w, float))
    mats = 1j * w[:, None, None] * np.eye(len(b)) - a0
    return np.linalg.solve(mats, np.broadcast_to(b, (len(w), len(b)))[..., None].astype(complex))[..., 0] @ c


def modulus_reference(a0, b, c, n=20000) -> float:
    """min over w >= 0 of |1 + L(jw)| (python-control's sm): a log grid (L from the
    eigen-decomposition of A0), its minimum refined by a bounded optimiser on L from solves."""
    lam, vec = np.linalg.eig(a0)
    res = (c @ vec) * np.linalg.solve(vec, b)
    mags = np.abs(lam[np.abs(lam) > 0])
    w = np.concatenate([[0.0], np.logspace(np.log10(mags.min() * 1e-3), np.log10(mags.max() * 1e3), n)])
    d = np.abs(1 + (res / (1j * w[:, None] - lam)).sum(axis=1))
    i = int(np.argmin(d))
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, len(w) - 1)]
    opt = minimize_scalar(lambda x: abs(1 + open_loop(a0, b, c, x)[0]), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-12 * max(w[i], 1e-300)})
    return float(min(opt.fun, abs(1 + open_loop(a0, b, c, 0.0)[0]), 1.0))   # |1 + L| -> 1 as w -> inf


def time_vehstab(a, b, c, repeat: int) -> tuple[float, float, object]:
    """Median wall and CPU time of ``repeat`` runs on all N, and the result."""
    times, cpus, res = [], [], None
    for _ in range(repeat):
        t, cpu = time.perf_counter(), time.process_time()
        res = loop_margins(a, b, c)
        times.append(time.perf_counter() - t)
        cpus.append(time.process_time() - cpu)
    return statistics.median(times), statistics.median(cpus), res


def run_control(python: str, npz: Path, which: list[int]) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "pc.json"
        subprocess.run([python, "-c", PC_SCRIPT, str(npz), str(out), json.dumps(which)], check=True)
        return json.loads(out.read_text())


def exact_open_loop(a0, b, c, w, digits=30) -> complex:
    """L(jw) of the float64 data by an mpmath solve (the referee of every disagreement)."""
    import mpmath

    mpmath.mp.dps = digits
    m = len(b)
    mat = mpmath.matrix(m, m)
    for i in range(m):
        for j in range(m):
            mat[i, j] = (1j * mpmath.mpf(float(w)) if i == j else 0) - mpmath.mpf(a0[i, j])
    x = mpmath.lu_solve(mat, mpmath.matrix([mpmath.mpf(v) for v in b]))
    return complex(sum(mpmath.mpf(c[i]) * x[i] for i in range(m)))


def residual_gain(a0, b, c, w) -> float:
    """| |L(jw)| - 1 |, L exact."""
    return abs(abs(exact_open_loop(a0, b, c, w)) - 1)


def residual_phase(a0, b, c, w) -> float:
    """|Im L(jw)| / |L(jw)|, L exact."""
    el = exact_open_loop(a0, b, c, w)
    return abs(el.imag) / abs(el)


def factor_error(a0, b, c, w, k) -> float:
    """|k - (-1/Re L(jw))| / k, L exact: how far a reported gain factor is from the one at its
    own frequency."""
    return abs(k + 1 / exact_open_loop(a0, b, c, w).real) / abs(k)


def compare(a_cl, b, c, r, pc, which, rtol) -> dict:
    """Every disagreement, with a verdict."""
    a0 = a_cl + b[:, :, None] * c[:, None, :]
    lines, counts = [], {}

    def note(kind, text):
        counts[kind] = counts.get(kind, 0) + 1
        lines.append(f"[{kind}] {text}")

    compared = {"crossovers": 0, "phase_margins": 0, "gain_margins": 0, "sm": 0}
    for j, i in enumerate(which):
        if pc["error"][j]:
            note("pc-error", f"loop {i}: {pc['error'][j]}")
            continue
        ours = r.crossovers[i][np.isfinite(r.crossovers[i])]
        ours_pm = r.phase_margins[i][np.isfinite(r.crossovers[i])]
        theirs = np.array(pc["wgc"][j])
        theirs_pm = np.array(pc["pm"][j])
        keep = np.isfinite(theirs) & (theirs > 0)
        theirs, theirs_pm = theirs[keep], theirs_pm[keep]
        used = np.zeros(len(theirs), bool)
        for w, pm in zip(ours, ours_pm):
            k = np.argmin(np.abs(theirs - w)) if len(theirs) else -1
            if k >= 0 and abs(theirs[k] - w) <= rtol * w and not used[k]:
                used[k] = True
                compared["crossovers"] += 1
                compared["phase_margins"] += 1
                d = abs(((theirs_pm[k] - pm) + 180) % 360 - 180)
                if d > rtol * max(abs(pm), 1.0):
                    exact = 180 + np.degrees(np.angle(exact_open_loop(a0[i], b[i], c[i], w)))
                    exact = exact - 360 if exact > 180 else exact
                    d_ours = abs(((exact - pm) + 180) % 360 - 180)
                    d_theirs = abs(((exact - theirs_pm[k]) + 180) % 360 - 180)
                    note("pm", f"loop {i} w={w:.10g}: vehstab PM {pm:.10g}, control {theirs_pm[k]:.10g}, exact at "
                         f"this w {exact:.10g}; verdict: {'vehstab' if d_ours < d_theirs else 'control'} is right "
                         f"(errors {d_ours:.1e} and {d_theirs:.1e} deg)")
            else:
                res = residual_gain(a0[i], b[i], c[i], w)
                near = f", control nearest {theirs[k]:.10g} (|L|-1 there {residual_gain(a0[i], b[i], c[i], theirs[k]):.1e})" \
                    if k >= 0 else ""
                note("wc-missed-by-control", f"loop {i}: vehstab crossover {w:.12g} (|L|-1 = {res:.1e}){near}; "
                     f"verdict: {'genuine, control missed it' if res < 1e-9 else 'vehstab wrong'}")
        for w in theirs[~used]:
            res = residual_gain(a0[i], b[i], c[i], w)
            note("wc-extra-in-control", f"loop {i}: control crossover {w:.12g} (|L|-1 = {res:.1e}); verdict: "
                 f"{'genuine, vehstab missed it' if res < 1e-9 else 'spurious (control wrong)'}")
        # Gain margins: control's GM at every crossing of the negative real axis.
        gm, wpc = np.array(pc["gm"][j]), np.array(pc["wpc"][j])
        ok = np.isfinite(gm) & np.isfinite(wpc)
        gm, wpc = gm[ok], wpc[ok]
        for col, (mine, wmine) in enumerate(((r.gain_lower[i], r.gain_frequencies[i, 0]),
                                             (r.gain_upper[i], r.gain_frequencies[i, 1]))):
            sel = (gm >= 1e-6) & (gm < 1) if col == 0 else (gm > 1) & (gm <= 1e6)
            want = (gm[sel].max() if col == 0 else gm[sel].min()) if sel.any() else np.nan
            wwant = wpc[sel][np.argmax(gm[sel]) if col == 0 else np.argmin(gm[sel])] if sel.any() else np.nan
            name = "lower" if col == 0 else "upper"
            if np.isnan(mine) and np.isnan(want):
                continue
            if np.isfinite(mine) and np.isfinite(want) and abs(mine - want) <= rtol * mine \
                    and abs(wmine - wwant) <= rtol * max(wmine, 1e-12):
                compared["gain_margins"] += 1
                continue
            rm = residual_phase(a0[i], b[i], c[i], wmine) if np.isfinite(wmine) and wmine > 0 else 0.0
            rt = residual_phase(a0[i], b[i], c[i], wwant) if np.isfinite(wwant) and wwant > 0 else 0.0
            em = factor_error(a0[i], b[i], c[i], wmine, mine) if np.isfinite(mine) else np.nan
            et = factor_error(a0[i], b[i], c[i], wwant, want) if np.isfinite(want) else np.nan
            if np.isnan(want):
                verdict = f"control missed it (vehstab: Im L/|L| {rm:.1e}, k error {em:.1e})"
            elif np.isnan(mine):
                verdict = f"vehstab missed it (control: Im L/|L| {rt:.1e}, k error {et:.1e})"
            else:
                verdict = ("vehstab" if max(rm, em) <= max(rt, et) else "control") + " is right"
            note(f"gm-{name}", f"loop {i}: vehstab {mine:.12g} at w={wmine:.10g} (exact Im L/|L| {rm:.1e}, k error "
                 f"{em:.1e}); control {want:.12g} at w={wwant:.10g} (Im L/|L| {rt:.1e}, k error {et:.1e}); {verdict}")
        # sm: min |1 + L| against the reference.
        sm = np.array(pc["sm"][j])
        sm = sm[np.isfinite(sm)]
        got = sm.min() if len(sm) else np.inf
        want = modulus_reference(a0[i], b[i], c[i])
        compared["sm"] += 1
        if not abs(got - want) <= 1e-6 * want:
            note("sm", f"loop {i}: control sm {got:.10g}, reference min|1+L| {want:.10g} "
                 f"({'control too large: it missed the minimum' if got > want else 'control below the true minimum'})")
    return {"lines": lines, "counts": counts, "compared": compared}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=10_000)
    parser.add_argument("--m", type=int, default=12)
    parser.add_argument("--shape", choices=("remus", "coupled"), default="remus")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--subset", type=int, default=400, help="loops timed in each python-control run")
    parser.add_argument("--rounds", type=int, default=5, help="alternating runs for the time ratio")
    parser.add_argument("--compare", type=int, default=None, help="loops compared (default all N)")
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--seed", type=int, default=20240611)
    parser.add_argument("--control-python", default="/tmp/pcvenv/bin/python")
    parser.add_argument("--log", default=None, help="write every disagreement here too")
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    a, b, c = remus_like_loops(args.n, rng, args.m, args.shape)
    loop_margins(a[:10], b[:10], c[:10])                        # warm-up
    t_med, cpu_med, r = time_vehstab(a, b, c, args.repeat)
    print(f"loops: N={args.n}, m={args.m}, shape {args.shape}; stable {r.stable.mean():.3f}, modal path {r.modal.mean():.4f}, "
          f"crossovers per loop {np.isfinite(r.crossovers).sum(1).mean():.2f} (max {np.isfinite(r.crossovers).sum(1).max()})")
    print(f"vehstab loop_margins: median of {args.repeat} runs {t_med:.3f} s wall ({cpu_med:.3f} s CPU) for "
          f"N={args.n} = {t_med / args.n * 1e6:.1f} us per point ({cpu_med / args.n * 1e6:.1f} us CPU)")

    with tempfile.TemporaryDirectory() as tmp:
        npz = Path(tmp) / "loops.npz"
        np.savez(npz, a0=a + b[:, :, None] * c[:, None, :], b=b, c=c)
        ratios, cpu_ratios = [], []
        for k in range(args.rounds):
            which = rng.choice(args.n, size=min(args.subset, args.n), replace=False).tolist()
            t, cpu = time.perf_counter(), time.process_time()
            loop_margins(a, b, c)
            per_point, cpu_point = (time.perf_counter() - t) / args.n, (time.process_time() - cpu) / args.n
            pc = run_control(args.control_python, npz, which)
            per_call, cpu_call = statistics.median(pc["time"]), statistics.median(pc["cpu"])
            ratios.append(per_call / per_point)
            cpu_ratios.append(cpu_call / cpu_point)
            print(f"run {k + 1}: vehstab {per_point * 1e6:.1f} us/point ({cpu_point * 1e6:.1f} CPU), python-control "
                  f"{per_call * 1e3:.3f} ms/call ({cpu_call * 1e3:.3f} CPU; median of {len(which)}), "
                  f"ratio {ratios[-1]:.1f}x wall, {cpu_ratios[-1]:.1f}x CPU")
        print(f"per-point speed ratio python-control / vehstab, median of {len(ratios)} runs: "
              f"{statistics.median(ratios):.1f}x wall (runs {', '.join(f'{x:.1f}' for x in ratios)}), "
              f"{statistics.median(cpu_ratios):.1f}x CPU (runs {', '.join(f'{x:.1f}' for x in cpu_ratios)}); target >= 20")

        which = list(range(args.n if args.compare is None else min(args.compare, args.n)))
        t = time.perf_counter()
        pc = run_control(args.control_python, npz, which)
        print(f"python-control on {len(which)} loops: {time.perf_counter() - t:.1f} s, "
              f"median {statistics.median(pc['time']) * 1e3:.3f} ms/call")
    report = compare(a, b, c, r, pc, which, args.rtol)
    print(f"compared (both report, rtol {args.rtol:g}): {report['compared']}")
    print(f"disagreements by kind: {report['counts'] or 'none'}")
    for line in report["lines"]:
        print(line)
    if args.log:
        Path(args.log).write_text("\n".join(report["lines"]) + "\n")


if __name__ == "__main__":
    sys.exit(main())
