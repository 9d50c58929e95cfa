"""Resources and smaller hostile inputs (issue 20, items 7, 8, 9, 10, 16 and the non-physics
parts of 17).  Each test's docstring says what used to happen."""

from __future__ import annotations

import json
import os
import re
import pty
import select
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vehstab.cli.app import app

ROOT = Path(__file__).resolve().parent.parent
REMUS = str(ROOT / "configs" / "remus100.yaml")
FINNED = str(ROOT / "configs" / "remus100_finned.yaml")
TRIAXIAL = str(ROOT / "configs" / "triaxial_intermediate.yaml")
runner = CliRunner()


def invoke(*args: str, stdin: str | bytes | None = None):
    return runner.invoke(app, list(args), input=stdin)


def one_error(res, code: int = 2) -> str:
    assert res.exit_code == code, (res.exit_code, res.stderr)
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("vehstab: error: "), res.stderr
    return lines[0][len("vehstab: error: "):]


# ----------------------------------------------------------------------------- item 7: boundary --over


@pytest.mark.slow
def test_boundary_over_is_solved_in_bounded_blocks(monkeypatch: pytest.MonkeyPatch) -> None:
    """Used to: `boundary --over speed=0:2:100000` classified 100,000 x 201 points at once and
    was killed by the OOM killer at 24 GB.  Now a block of BLOCK_POINTS at a time, with the
    same thresholds as one block."""
    import vehstab.pipeline.boundary
    from vehstab.cli import boundary as cli_boundary

    args = ("boundary", TRIAXIAL, "-e", "sway-slow", "--solve", "cg_offset", "--within", "0.001:0.3",
            "--over", "speed=0.2:2:5", "--samples", "31", "-f", "json")
    whole = invoke(*args)
    assert whole.exit_code == 0, whole.stderr
    sizes = []
    original = vehstab.pipeline.boundary.thresholds

    def recording(build, lo, hi, q_values, **kw):
        sizes.append(len(q_values) * kw["samples"])
        return original(build, lo, hi, q_values, **kw)

    monkeypatch.setattr(vehstab.pipeline.boundary, "thresholds", recording)
    monkeypatch.setattr(cli_boundary, "BLOCK_POINTS", 2 * 31)
    blocked = invoke(*args)
    assert blocked.exit_code == 0, blocked.stderr
    assert sizes == [62, 62, 31]                   # two whole blocks and the rest
    assert json.loads(blocked.stdout) == json.loads(whole.stdout)


def test_boundary_over_has_a_bounded_count() -> None:
    body = one_error(invoke("boundary", TRIAXIAL, "-e", "sway-slow", "--solve", "cg_offset", "--over",
                            "speed=0:2:100000"))
    assert body.startswith("--over 'speed=0:2:100000': at most 10,000 values (got 100,000)"), body


# ----------------------------------------------------------------------------- item 8: huge sweeps


def test_chunks_are_lazy() -> None:
    """Used to: chunk_bounds built a list of every chunk up front (10^12 points grew at 300 MB/s)."""
    import tracemalloc

    import vehstab.sweep.chunks  # noqa: F401 - imported before tracing: the test measures the chunks, not an import
    from vehstab.sweep.engine import chunk_bounds

    tracemalloc.start()
    chunks = chunk_bounds(10 ** 12, 50_000)
    assert len(chunks) == 20_000_000 and chunks[0] == (0, 50_000) and chunks[-1] == (10 ** 12 - 50_000, 10 ** 12)
    first = next(iter(chunks))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert first == (0, 50_000) and peak < 100_000
    assert chunk_bounds(15, 4) == [(0, 4), (4, 8), (8, 12), (12, 15)]
    assert list(chunk_bounds(15, 4, first=8)) == [(8, 12), (12, 15)]


def test_absurd_sweep_is_refused_with_its_time() -> None:
    t0 = time.perf_counter()
    body = one_error(invoke("sweep", REMUS, "-e", "cruise-1.0", "--grid", "speed=0:3:1000000",
                            "--grid", "cg_offset=0:0.01:1000000", "-o", os.devnull))
    assert time.perf_counter() - t0 < 10
    assert body.startswith("the grid has 1,000,000,000,000 points: at the "), body
    # The estimate is what this machine measured, so the test checks it is the grid's size
    # over the rate it states, in the unit it names, not what one machine's speed gives.
    found = re.search(r"at the ([\d,.]+) points/s measured on its first 2,048, the sweep would take about "
                      r"([\d,.]+) (s|min|hours|days|years); expected at most 1,000,000,000 points "
                      r"\(a coarser grid\), or --allow-large to run it anyway$", body)
    assert found, body
    rate, amount, unit = float(found[1].replace(",", "")), float(found[2].replace(",", "")), found[3]
    seconds = {"s": 1, "min": 60, "hours": 3600, "days": 86400, "years": 365.25 * 86400}[unit]
    assert amount * seconds == pytest.approx(1e12 / rate, rel=0.05)


def test_allow_large_lets_a_large_sweep_run(monkeypatch: pytest.MonkeyPatch) -> None:
    from vehstab.cli import sweep as cli_sweep
    from vehstab.sweep import chunks

    assert cli_sweep.MAX_SWEEP_POINTS == chunks.MAX_SWEEP_POINTS          # the --help text's copy

    monkeypatch.setattr(chunks, "MAX_SWEEP_POINTS", 10)
    args = ("sweep", REMUS, "-e", "cruise-1.0", "--grid", "speed=0:3:20", "-q")
    assert "--allow-large to run it anyway" in one_error(invoke(*args))
    res = invoke(*args, "--allow-large")
    assert res.exit_code == 0 and len(res.stdout.splitlines()) == 20


def test_chunk_size_is_bounded() -> None:
    body = one_error(invoke("sweep", REMUS, "-e", "rest", "--grid", "speed=0:1:3", "--chunk-size", "1000000000000"))
    assert body.startswith("--chunk-size must be at most 10,000,000"), body


def test_grid_size_is_a_python_int() -> None:
    """A grid of more than 2^63 points used to wrap int64 (np.prod) into a negative size."""
    from vehstab.config import load_config
    from vehstab.sweep.grid import build_grid

    g = build_grid(load_config(REMUS), ["speed=0:1:100000", "cg_offset=0:0.01:100000",
                                       "fluid_density=1000:1030:100000", "gravity=9:10:100000"], "cruise-1.0")
    assert g.size == 10 ** 20
    body = one_error(invoke("sweep", REMUS, "-e", "cruise-1.0", "--grid", "speed=0:1:100000", "--grid",
                            "cg_offset=0:0.01:100000", "--grid", "fluid_density=1000:1030:100000", "--grid",
                            "gravity=9:10:100000", "--allow-large"))
    assert body.startswith("the grid has 1e+20 points, more than a 64-bit index can number"), body


# ----------------------------------------------------------------------------- item 9: stdin and huge YAML


@pytest.mark.slow
def test_stdin_is_limited_like_a_file() -> None:
    """Used to: `yes | vehstab analyze -` read stdin whole (5.4 GB before it was stopped)."""
    t0 = time.perf_counter()
    proc = subprocess.run(["bash", "-c", f"yes | {sys.executable} -m vehstab analyze -"], capture_output=True,
                          text=True, timeout=120, env={**os.environ, "NO_COLOR": "1"})
    assert time.perf_counter() - t0 < 30
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == ["vehstab: error: <stdin>: standard input holds more than 10,000,000 bytes; "
                                        "expected a YAML vehicle config (a few kB; at most 10,000,000 bytes)"]


@pytest.mark.slow
def test_too_many_equilibria_gives_the_real_reason_quickly(tmp_path: Path) -> None:
    """Used to: a 9.9 MB file of 238k equilibria failed after 43 s with "nests too deeply or
    expands too many aliases", which it does not."""
    path = tmp_path / "many.yaml"
    path.write_text("semiaxes: [1, 0.3, 0.2]\nequilibria:\n"
                    + "".join(f"  - {{name: e{i}, axis: b1, speed: {i % 7}}}\n" for i in range(40_000)))
    t0 = time.perf_counter()
    body = one_error(invoke("validate", str(path)))
    assert time.perf_counter() - t0 < 10
    assert body.startswith(f"{path}:2859:5: the document has more than 20,000 YAML values, keys and list items "
                           "(this is the next); "), body
    assert "expected fewer equilibria" in body and "aliases" not in body


# ----------------------------------------------------------------------------- item 10: simulate, workers


def test_simulate_duration_is_capped_like_the_default() -> None:
    """Used to: `simulate --duration 1e9` was accepted and ran silently for hours."""
    body = one_error(invoke("simulate", REMUS, "-e", "rest", "--duration", "1e9"))
    assert body == ("--duration: must be at most 10000 Froude times, 2856 s for this vehicle (tau = sqrt(a/g) = "
                    "0.2856 s), the cap of the default duration (got 1e+09 s)")
    # Just over the cap, the two numbers are printed to as many digits as tell them apart
    # (it used to read "at most ... 2856 s ... (got 2856 s)").
    body = one_error(invoke("simulate", REMUS, "-e", "rest", "--duration", "2856"))
    assert "2855.7 s for this vehicle" in body and body.endswith("(got 2856 s)"), body


def test_simulate_core_refuses_a_duration_beyond_the_cap() -> None:
    from vehstab.config import load_config
    from vehstab.errors import ConfigError
    from vehstab.simulation import simulate

    cfg = load_config(REMUS)
    with pytest.raises(ConfigError, match="must be at most 10000 Froude times"):
        simulate(cfg.vehicle, cfg.motions[0], duration=1e9)


# The bar waits PROGRESS_DELAY (1 s) before it shows, so whether a real run shows one
# depends on the machine's speed: the child runs the command with no delay, so the test
# decides what it is about (a terminal, --quiet), not how fast the machine is.
_NO_DELAY = ("import vehstab.cli.simulate as s; s.PROGRESS_DELAY = 0.0; "
             "from vehstab.cli.app import app; app(prog_name='vehstab')")


def _stderr_on_a_terminal(args: list[str]) -> tuple[int, bytes]:
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-c", _NO_DELAY, *args], stdout=subprocess.DEVNULL, stderr=slave,
                            env={**os.environ, "NO_COLOR": "1", "TERM": "xterm"})
    os.close(slave)
    received = bytearray()
    while True:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            received.extend(chunk)
        elif proc.poll() is not None:
            break
    proc.wait(timeout=60)
    os.close(master)
    return proc.returncode, bytes(received)


@pytest.mark.slow
@pytest.mark.parametrize("quiet", [False, True])
def test_long_simulation_shows_progress_on_a_terminal(quiet: bool) -> None:
    """Used to: a long run showed nothing for minutes.  Now a progress bar on stderr, once a
    run has lasted a second, only on a terminal, and not with --quiet."""
    code, err = _stderr_on_a_terminal(["simulate", REMUS, "-e", "rest", "--duration", "5",
                                       *(["--quiet"] if quiet else [])])
    assert code == 0, err
    assert (b"simulate rest" in err) is not quiet, err[-300:]


@pytest.mark.slow
def test_too_many_workers_are_capped_and_shut_down_quietly(tmp_path: Path) -> None:
    """Used to: `--workers 1000` on 2 cores never started; Dask's shutdown printed warnings."""
    out = tmp_path / "rows.jsonl"
    proc = subprocess.run([sys.executable, "-m", "vehstab", "sweep", REMUS, "-e", "cruise-1.0", "--grid",
                           "speed=0:3:200", "--workers", "1000", "-o", str(out)], capture_output=True, text=True,
                          env={**os.environ, "NO_COLOR": "1"}, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    cpus = len(os.sched_getaffinity(0))
    assert lines[0].startswith(f"vehstab: --workers 1000: this machine lets vehstab use {cpus} CPU")
    assert len(lines) == 2 and lines[1].startswith("vehstab: swept 200 points"), proc.stderr
    assert len(out.read_text().splitlines()) == 200


# ----------------------------------------------------------------------------- item 16: not a scheduler


class FakeServer:
    """A TCP server on localhost: 'silent' keeps every connection and never answers;
    'http400' answers whatever it receives with an HTTP 400; 'dask' sends a Dask handshake."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.connections: list[socket.socket] = []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.connections.append(conn)
            if self.kind == "dask":
                message = b"\x83\xabcompression\xc0\xa6python\x93\x03\x0b\x07\xafpickle-protocol\x05"
                conn.sendall(struct.pack("Q", len(message)) + message)
            elif self.kind == "http400":
                threading.Thread(target=self._answer, args=(conn,), daemon=True).start()

    @staticmethod
    def _answer(conn: socket.socket) -> None:
        try:
            conn.recv(65536)
            conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
        except OSError:
            pass

    def close(self) -> None:
        self.sock.close()
        for conn in self.connections:
            conn.close()


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["silent", "http400"])
def test_not_a_dask_scheduler_is_exit_2_within_10_s(kind: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Used to: a server that keeps the connection hung sweep forever; one that answers 400
    died with "MemoryError: Unable to allocate 3.07 EiB".  (Both wait 1 s, not the default
    5 s, to keep the suite fast: the silent server never answers, so any wait takes the
    same path, and the message says the wait that was set.)"""
    from vehstab.sweep import scheduler

    wait = 1
    monkeypatch.setattr(scheduler, "PROBE_SECONDS", float(wait))
    server = FakeServer(kind)
    try:
        t0 = time.perf_counter()
        body = one_error(invoke("sweep", REMUS, "-e", "rest", "--grid", "speed=0:1:3", "--scheduler",
                                server.address))
        assert time.perf_counter() - t0 < 10
    finally:
        server.close()
    assert body == (f"--scheduler {server.address!r}: not a Dask scheduler (no Dask handshake within {wait} s); "
                    "expected the address of a running Dask scheduler, e.g. tcp://host:8786")


@pytest.mark.slow                 # 0.6 s: the probe imports distributed (0.3 s) to parse the address
def test_probe_accepts_a_dask_handshake_and_refuses_garbage() -> None:
    from vehstab.errors import ConfigError
    from vehstab.sweep.scheduler import probe_scheduler

    server = FakeServer("dask")
    try:
        probe_scheduler(server.address, seconds=5)
    finally:
        server.close()
    liar = socket.socket()
    liar.bind(("127.0.0.1", 0))
    liar.listen(1)

    def answer() -> None:
        conn, _ = liar.accept()
        conn.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n")
        time.sleep(1)
        conn.close()

    threading.Thread(target=answer, daemon=True).start()
    with pytest.raises(ConfigError, match="announce .* bytes, not a Dask handshake"):
        probe_scheduler(f"127.0.0.1:{liar.getsockname()[1]}", seconds=5)
    liar.close()


# ----------------------------------------------------------------------------- item 17 (non-physics parts)


@pytest.mark.parametrize("seed", ["-1", str(2 ** 128)])
def test_simulate_seed_out_of_range_is_refused(seed: str) -> None:
    """Used to: `simulate --seed -1` was exit 3, an internal ValueError of numpy."""
    body = one_error(invoke("simulate", REMUS, "-e", "rest", "--seed", seed))
    assert body == f"--seed: must be a whole number between 0 and 2**128 - 1 (got {seed}); expected e.g. --seed 0"


@pytest.mark.parametrize("grid, got", [("speed=-1e308:1e308:3", "START = -1e+308"),
                                       ("speed=0:1e9:3", "STOP = 1e+09"),
                                       ("speed=1,2,1e20", "value 3 of the list = 1e+20"),
                                       ("spin=0:1e300:2", "STOP = 1e+300")])
def test_meaningless_grid_magnitudes_are_refused(grid: str, got: str) -> None:
    """Used to: `--grid speed=-1e308:1e308:3` overflowed into rows of nulls, exit 0."""
    body = one_error(invoke("sweep", FINNED if grid.startswith("spin") else REMUS, "-e",
                            "rest" if grid.startswith("spin") else "cruise-1.0", "--grid", grid))
    name, unit = ("spin", "rad/s") if grid.startswith("spin") else ("speed", "m/s")
    assert body == (f"--grid {grid!r}: {name} must lie between -1e+08 and 1e+08 {unit}, where the model is "
                    f"meaningful (got {got}); expected values within those bounds")


def test_overflowing_range_of_an_unbounded_parameter_is_refused() -> None:
    prestero = str(ROOT / "configs" / "remus100_prestero.yaml")          # explicit inertia: no bound of its own
    body = one_error(invoke("sweep", prestero, "-e", "cruise-1.0", "--grid", "inertia.0=-1e308:1e308:3"))
    assert "STOP - START overflows (got -1e+308 to 1e+308)" in body
    # a derivative is bounded in the vehicle's units: its range's ends are refused by name first
    body = one_error(invoke("sweep", FINNED, "-e", "cruise-1.0", "--grid",
                            "hydrodynamics.derivatives.N_r=-1e308:1e308:3"))
    assert ("hydrodynamics.derivatives.N_r must lie between -6.95e+07 and 6.95e+07 kg m^2/s, where the model is "
            "meaningful (got START = -1e+308)") in body


def test_look_alike_letter_is_named(tmp_path: Path) -> None:
    """Used to: a Cyrillic а in `semiaxes` got "did you mean 'semiaxes'?", which reads the same."""
    path = tmp_path / "v.yaml"
    path.write_text("semi\u0430xes: [1, 1, 1]\n", encoding="utf-8")
    body = one_error(invoke("validate", str(path)))
    assert ("unknown key (got 'semi\u0430xes'); in the key, character 5 is U+0430 CYRILLIC SMALL LETTER A "
            "(not ASCII); did you mean 'semiaxes'? expected one of") in body, body
    body = one_error(invoke("sweep", REMUS, "-e", "rest", "--grid", "sp\u0435ed=0:1:3"))
    assert "in the name, character 3 is U+0435 CYRILLIC SMALL LETTER IE (not ASCII); did you mean 'speed'?" in body


@pytest.mark.slow
def test_boundary_within_beyond_the_model_is_refused_and_a_coarse_step_warned() -> None:
    """Used to: `boundary --within 0:1e300` reported a threshold at 0, false where the step
    (5e297 m/s) hid everything between."""
    body = one_error(invoke("boundary", REMUS, "-e", "cruise-1.0", "--solve", "speed", "--within", "0:1e300"))
    assert body == ("--within '0:1e300': speed must lie between -1e+08 and 1e+08 m/s, where the model is meaningful "
                    "(got HI = 1e+300); expected an interval within those bounds")
    res = invoke("boundary", REMUS, "-e", "cruise-1.0", "--solve", "speed", "--within", "0:1e7", "-f", "json")
    assert res.exit_code == 0
    note = ("warning: the sample step, 5e+04 m/s, is 1e+04 times the whole default interval of speed (0 to 5 m/s): "
            "verdict changes within a step are merged or missed, and a threshold placed in one may be false; "
            "expected a narrower --within or more --samples")
    assert note in json.loads(res.stdout)["notes"]
    assert res.stderr.splitlines() == [f"vehstab: {note}"]
    fine = invoke("boundary", REMUS, "-e", "cruise-1.0", "--solve", "speed", "--within", "0:10", "-f", "json")
    assert not any(n.startswith("warning: the sample step") for n in json.loads(fine.stdout)["notes"])


def test_acceleration_derivative_points_to_added_mass(tmp_path: Path) -> None:
    """Used to: "vehstab takes added mass from the ellipsoid", no longer the whole truth."""
    path = tmp_path / "v.yaml"
    path.write_text("semiaxes: [1, 0.2, 0.2]\nhydrodynamics:\n  derivatives: {Y_vdot: -3.0}\n")
    body = one_error(invoke("validate", str(path)))
    assert body.startswith(f"{path}:3:17: hydrodynamics.derivatives.Y_vdot: an acceleration derivative is added "
                           "mass, not a hydrodynamic force: give it under the top-level added_mass key"), body
    assert body.endswith("expected a velocity derivative such as Y_v, N_r or X_u|u| here, and "
                         "added_mass: {Y_vdot: ...}")
