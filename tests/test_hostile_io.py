"""Signals, pipes, encodings and files under hostile use (issue 20, items 11, 13, 14, 15).

Signals, pipes, closed streams and encodings run through real subprocesses; the rest runs
in-process with typer's CliRunner.  Each test's docstring says what used to happen.

Machine notes: this suite may run as root, where chmod does not stop writing; the
unwritable-directory cases then use root-proof stand-ins (a path under a regular file,
``/sys``, which refuses new files even to root) and skip only the chmod case.
"""

from __future__ import annotations

import errno
import os
import pty
import re
import select
import signal
import stat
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
TRIAXIAL = str(ROOT / "configs" / "triaxial_intermediate.yaml")
runner = CliRunner()
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0
# ~20 s of work at ~28,000 points/s: long enough never to finish before the signal.
LONG_GRID = ("--grid", "speed=0:3:600000", "--chunk-size", "5000")


def invoke(*args: str, stdin: str | bytes | None = None):
    return runner.invoke(app, list(args), input=stdin)


def env(**extra: str) -> dict[str, str]:
    return {**os.environ, "NO_COLOR": "1", **extra}


def vehstab(*args: str) -> list[str]:
    return [sys.executable, "-m", "vehstab", *args]


def hidden_temps(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".") and p.name.endswith(".tmp"))


def wait_for(predicate, seconds: float = 60.0) -> None:
    deadline = time.monotonic() + seconds
    while not predicate():
        assert time.monotonic() < deadline, "timed out waiting for the subprocess"
        time.sleep(0.02)


def handles(pid: int, sig: int) -> bool:
    """Whether the process has installed its handler of ``sig`` (Linux: the SigCgt mask),
    so that a test signals it only once vehstab, not Python's default, will answer."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = next(int(line.split()[1], 16) for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(mask >> (sig - 1) & 1)


def rows_started(folder: Path, chunk: int = 5000) -> bool:
    """Whether the sweep's temporary output has gone past its first chunk (``chunk`` rows, the
    ``--chunk-size`` of LONG_GRID): the second chunk is written only after the first is
    counted done, so the interruption then reports at least one chunk.  (Rows alone would
    not do: a chunk's write reaches the file in buffer-sized pieces before it is counted.)
    The writability probe (an empty temporary file created and removed at once) may vanish
    between glob and read."""
    for p in folder.glob(".out.jsonl.*.tmp"):
        try:
            if p.read_bytes().count(b"\n") > chunk:
                return True
        except FileNotFoundError:
            pass
    return False


# ----------------------------------------------------------------------------- item 11: signals


@pytest.mark.slow
@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_signal_keeps_old_file_removes_temp_and_says_so(tmp_path: Path, name: str) -> None:
    """Used to: SIGTERM and SIGHUP killed the process outright (exit -15/-1), leaving a hidden
    .out.jsonl.XXXX.tmp of 130-510 MB; SIGINT exited 130 printing nothing."""
    out = tmp_path / "out.jsonl"
    out.write_text("old rows\n")
    proc = subprocess.Popen(vehstab("sweep", REMUS, "-e", "cruise-1.0", *LONG_GRID, "-o", str(out)),
                            stderr=subprocess.PIPE, text=True, env=env())
    try:
        sig = getattr(signal, name)
        wait_for(lambda: rows_started(tmp_path) and handles(proc.pid, sig), 240)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=240)
    finally:
        proc.kill()
    assert proc.returncode == 128 + sig, (proc.returncode, err)
    lines = err.splitlines()
    assert len(lines) == 1, err
    match = re.fullmatch(rf"vehstab: interrupted after ([\d,]+) of 600,000 points; {re.escape(str(out))} "
                         rf"unchanged \({name}, exit {128 + sig}\)", lines[0])
    assert match, lines[0]
    assert 0 < int(match.group(1).replace(",", "")) < 600_000
    assert out.read_text() == "old rows\n"
    assert hidden_temps(tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.jsonl"]


@pytest.mark.slow
def test_signal_restores_the_cursor_of_the_progress_bar(tmp_path: Path) -> None:
    """Used to: the progress bar hides the cursor (ESC[?25l); SIGTERM left it hidden."""
    master, slave = pty.openpty()
    out = tmp_path / "out.jsonl"
    proc = subprocess.Popen(vehstab("sweep", REMUS, "-e", "cruise-1.0", *LONG_GRID, "-o", str(out)),
                            stderr=slave, stdin=subprocess.DEVNULL, env=env(TERM="xterm"))
    os.close(slave)
    received = bytearray()

    def read() -> None:
        while True:
            try:
                ready, _, _ = select.select([master], [], [], 0.1)
                if ready:
                    chunk = os.read(master, 65536)
                    if not chunk:
                        return
                    received.extend(chunk)
                elif proc.poll() is not None:
                    return
            except OSError:
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        wait_for(lambda: b"\x1b[?25l" in received and rows_started(tmp_path))
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
        reader.join(timeout=10)
    finally:
        proc.kill()
        os.close(master)
    text = bytes(received)
    assert proc.returncode == 143
    assert text.rfind(b"\x1b[?25h") > text.rfind(b"\x1b[?25l"), text[-400:]
    assert b"interrupted after" in text and b"not written (SIGTERM, exit 143)" in text
    assert hidden_temps(tmp_path) == [] and not out.exists()


@pytest.mark.slow
def test_interrupted_simulate_names_its_runs_and_plot(tmp_path: Path) -> None:
    """The same line for another command: runs instead of points, the plot not written."""
    plot = tmp_path / "run.png"
    proc = subprocess.Popen(vehstab("simulate", REMUS, "-e", "rest", "--duration", "2800", "--plot", str(plot)),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env())
    try:
        wait_for(lambda: handles(proc.pid, signal.SIGTERM), 240)   # imports done
        time.sleep(1.0)               # the config read, into the first seconds of a ~10 s integration
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=240)
    finally:
        proc.kill()
    assert proc.returncode == 143, err
    assert err.splitlines() == [f"vehstab: interrupted after 0 of 1 runs; {plot} not written (SIGTERM, exit 143)"]
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- item 15: streams


@pytest.mark.slow
@pytest.mark.parametrize("fail_on", [[], ["--fail-on", "unstable"]], ids=["plain", "fail-on"])
def test_closed_pipe_exits_zero_quietly(fail_on: list[str]) -> None:
    """Used to: `vehstab analyze ... | head -1` exited 1 (rich turns a broken pipe into
    SystemExit(1), the --fail-on code)."""
    cmd = " ".join(vehstab("analyze", REMUS, *fail_on)) + " | head -1; exit ${PIPESTATUS[0]}"
    proc = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, env=env(), timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == "" and len(proc.stdout.splitlines()) == 1


@pytest.mark.slow
def test_closed_pipe_of_a_streaming_sweep_exits_zero() -> None:
    cmd = " ".join(vehstab("sweep", REMUS, "-e", "cruise-1.0", "--grid", "speed=0:3:20000", "-q")) \
        + " | head -1 > /dev/null; exit ${PIPESTATUS[0]}"
    proc = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, env=env(), timeout=120)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr


@pytest.mark.slow
def test_closed_stdout_is_one_line_exit_2_and_files_still_work(tmp_path: Path) -> None:
    """Used to: `vehstab analyze ... >&-` was exit 3, "internal error: AttributeError:
    'NoneType' object has no attribute 'isatty'"."""
    def closed(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(vehstab(*args), stderr=subprocess.PIPE, text=True, env=env(), timeout=120,
                              preexec_fn=lambda: os.close(1))

    proc = closed("analyze", REMUS)
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == ["vehstab: error: standard output is closed, so the results cannot be "
                                        "written; expected an open standard output (or --output PATH, where the "
                                        "command has it)"]
    out = tmp_path / "rows.csv"
    proc = closed("sweep", REMUS, "-e", "rest", "--grid", "speed=0:1:3", "-f", "csv", "-o", str(out), "-q")
    assert proc.returncode == 0, proc.stderr
    assert out.read_text().startswith("speed,verdict,")


def _assert_ascii_tables(text: str) -> None:
    assert "+--" in text or "|" in text                 # rich drew its boxes in ASCII
    # One character for one, so that every line of a box is as wide as its top.
    boxes = [line for line in text.splitlines() if line.startswith(("|", "+"))]
    widths = {len(line.rstrip()) for line in boxes if line.rstrip().endswith(("|", "+"))}
    assert boxes and len(widths) <= 3, widths            # one width per table


@pytest.mark.slow
def test_tables_fall_back_to_ascii_in_a_process() -> None:
    """Used to: PYTHONIOENCODING=ascii crashed the tables, exit 3 "UnicodeEncodeError: 'ascii'
    codec can't encode character '\xb3'"."""
    proc = subprocess.run(vehstab("analyze", REMUS), capture_output=True, env=env(PYTHONIOENCODING="ascii"),
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.isascii()
    _assert_ascii_tables(proc.stdout.decode("ascii"))


ENCODED = [("latin-1", ("analyze", REMUS)),
           ("ascii", ("simulate", REMUS, "-e", "rest", "--duration", "2")),
           ("ascii", ("boundary", REMUS, "-e", "rest", "--solve", "cg_offset", "--within", "-0.02:0.02")),
           ("ascii", ("sweep", TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:2:21", "--grid", "cg_offset=0:0.1:11",
                      "-f", "table", "-q"))]


@pytest.mark.slow
@pytest.mark.parametrize("encoding, args", ENCODED, ids=["analyze-latin-1", "simulate", "boundary", "sweep"])
def test_tables_fall_back_to_ascii(encoding: str, args: tuple[str, ...]) -> None:
    """The same for every table, on a stream of that encoding (in-process)."""
    res = CliRunner(charset=encoding).invoke(app, list(args))
    assert res.exit_code == 0, res.stderr
    if encoding == "ascii":
        assert res.stdout_bytes.isascii()
    _assert_ascii_tables(res.stdout)


def test_ascii_spelling_keeps_width() -> None:
    from vehstab.cli.streams import ascii_spelling

    for char in "—−→≈…≥λωΠΓ²³°é":
        assert len(ascii_spelling(char)) == 1 and ascii_spelling(char).isascii(), char
    assert ascii_spelling("→") == ">" and ascii_spelling("²") == "2" and ascii_spelling("é") == "e"
    assert ascii_spelling("中") == "??"


@pytest.mark.slow
def test_full_stdout_is_exit_2_naming_standard_output() -> None:
    """Used to: `vehstab sweep ... > /dev/full` was exit 3 (internal error) or 120."""
    with open("/dev/full", "w") as full:
        proc = subprocess.run(vehstab("sweep", REMUS, "-e", "rest", "--grid", "speed=0:1:2000", "-q"), stdout=full,
                              stderr=subprocess.PIPE, text=True, env=env(), timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == ["vehstab: error: cannot write standard output (No space left on device)"]


# ----------------------------------------------------------------------------- items 13, 14: files


SWEEP = ("sweep", REMUS, "-e", "cruise-1.0", "--grid", "speed=0:1:5", "-q")


def test_output_onto_the_config_is_refused(tmp_path: Path) -> None:
    """Used to: `-o` onto the input config overwrote it with rows."""
    cfg = tmp_path / "v.yaml"
    cfg.write_text(Path(REMUS).read_text())
    link = tmp_path / "rows.jsonl"
    link.symlink_to(cfg.name)
    for target in (cfg, link):
        res = invoke("sweep", str(cfg), "-e", "cruise-1.0", "--grid", "speed=0:1:3", "-o", str(target))
        assert res.exit_code == 2 and "is the input config" in res.stderr, res.stderr
    assert cfg.read_text() == Path(REMUS).read_text()


AUTOPILOT = str(ROOT / "configs" / "remus100_autopilot.yaml")
# The arguments that bring each command to its output check, and a file name each output accepts.
WRITING_COMMANDS = {
    ("sweep", "--output"): (("-e", "cruise-1.0", "--grid", "speed=0:1:3"), "rows.jsonl"),
    ("sweep", "--plot"): (("-e", "cruise-1.0", "--grid", "speed=0:1:3"), "map.png"),
    ("simulate", "--plot"): (("-e", "cruise-1.0"), "run.png"),
    ("simulate", "--output"): (("-e", "cruise-1.0"), "run.csv"),
    ("boundary", "--plot"): (("-e", "cruise-1.0", "--solve", "speed", "--over", "spin=0:1:3"), "curve.png"),
    ("linearize", "--output"): (("-e", "cruise-1.0"), "model.json"),
    ("linearize", "--output", "npz"): (("-e", "cruise-1.0", "-f", "npz"), "model.npz"),
    ("robust", "--plot"): (("-e", "cruise-1.0", "-u", "control.gains.rudder.psi=±10%", "-n", "4"), "tornado.png"),
    ("loops", "--plot"): (("-e", "cruise-1.0"), "loops.png"),
    ("design", "--output"): (("-e", "cruise-1.0", "-w", "psi=5deg", "-w", "r=5deg"), "designed.yaml"),
}


def _output_options() -> set[tuple[str, str]]:
    """Every (command, option) of the CLI that names a file to write."""
    import typer.main

    group = typer.main.get_command(app)
    return {(name, option) for name, command in group.commands.items() for param in command.params
            for option in param.opts if option in ("--output", "--plot")}


def test_every_output_option_is_checked_against_the_config() -> None:
    """A new command or output option must join the test below."""
    assert {key[:2] for key in WRITING_COMMANDS} == _output_options()


@pytest.mark.parametrize("how", ["same path", "symlink", "hard link", "config through a symlink"])
@pytest.mark.parametrize("key", list(WRITING_COMMANDS), ids=lambda k: " ".join(k))
def test_no_output_is_written_onto_the_config(tmp_path: Path, key: tuple[str, ...], how: str) -> None:
    """Used to: `linearize ap.yaml -o ap.yaml` (json or npz, also through a symlink) exited 0
    and replaced the config with the model (issue 27, section 3 item 1)."""
    extra, name = WRITING_COMMANDS[key]
    command, option = key[:2]
    original = Path(AUTOPILOT).read_text()
    # Named like the output so that no check of the file type answers first.
    cfg = tmp_path / (name if how in ("same path", "config through a symlink") else "ap.yaml")
    cfg.write_text(original)
    given, target = str(cfg), cfg
    if how == "symlink":
        target = tmp_path / name
        target.symlink_to(cfg.name)
    elif how == "hard link":
        target = tmp_path / name
        os.link(cfg, target)
    elif how == "config through a symlink":
        link = tmp_path / "link.yaml"
        link.symlink_to(cfg.name)
        given = str(link)
    res = invoke(command, given, *extra, option, str(target))
    assert res.exit_code == 2, (res.exit_code, res.stderr)
    assert res.stderr.strip() == (f"vehstab: error: {option} {str(target)!r}: is the input config {given!r}, which "
                                  "writing would destroy; expected another file name")
    assert cfg.read_text() == original and hidden_temps(tmp_path) == []


def test_output_and_plot_on_one_file_is_refused(tmp_path: Path) -> None:
    """Used to: `-o x.png --plot x.png` wrote the rows, then the plot over them."""
    out = tmp_path / "x.png"
    res = invoke(*SWEEP, "-o", str(out), "--plot", str(out))
    assert res.exit_code == 2
    assert res.stderr.strip() == (f"vehstab: error: --plot {str(out)!r}: is the same file as --output {str(out)!r}, "
                                  "so one would overwrite the other; expected two different file names")
    assert not out.exists()


def test_output_keeps_a_private_mode(tmp_path: Path) -> None:
    """Used to: a 0600 file came back 0644 (readable by everyone)."""
    out = tmp_path / "rows.jsonl"
    out.write_text("old\n")
    out.chmod(0o600)
    assert invoke(*SWEEP, "-o", str(out)).exit_code == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o600
    assert out.read_text().startswith('{"speed": 0.0')


def test_new_output_follows_the_umask(tmp_path: Path) -> None:
    out = tmp_path / "rows.jsonl"
    old = os.umask(0o027)
    try:
        assert invoke(*SWEEP, "-o", str(out)).exit_code == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o640


def test_read_only_output_is_refused_even_for_root(tmp_path: Path) -> None:
    """Used to: a 0444 file was silently replaced by a 0644 one."""
    out = tmp_path / "rows.jsonl"
    out.write_text("keep me\n")
    out.chmod(0o444)
    res = invoke(*SWEEP, "-o", str(out))
    assert res.exit_code == 2 and "is read-only (mode 0444)" in res.stderr, res.stderr
    assert out.read_text() == "keep me\n" and hidden_temps(tmp_path) == []


def test_symlink_output_is_written_through(tmp_path: Path) -> None:
    """Documented choice: a symlink is written through (the file it points to is replaced,
    atomically and with its mode; the link stays).  Used to: the link became a plain file."""
    real = tmp_path / "data" / "rows.jsonl"
    real.parent.mkdir()
    real.write_text("old\n")
    real.chmod(0o640)
    link = tmp_path / "rows.jsonl"
    link.symlink_to(real)
    assert invoke(*SWEEP, "-o", str(link)).exit_code == 0
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_text().startswith('{"speed": 0.0') and stat.S_IMODE(real.stat().st_mode) == 0o640
    assert hidden_temps(tmp_path) == [] and hidden_temps(real.parent) == []


def assert_refused_before_work(res, needle: str) -> None:
    assert res.exit_code == 2, (res.exit_code, res.stderr)
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("vehstab: error: ") and needle in lines[0], res.stderr
    assert ".tmp" not in lines[0]


# 10^7 points would take minutes: a refusal that comes in seconds came before the work.
HUGE = ("sweep", TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0:2:10000000", "-q")


@pytest.mark.slow
def test_output_under_a_regular_file_is_refused_before_work(tmp_path: Path) -> None:
    """Root-proof unwritable directory: a path whose directory is a regular file."""
    plain = tmp_path / "plain"
    plain.write_text("")
    t0 = time.perf_counter()
    for option, name in (("-o", "rows.jsonl"), ("--plot", "map.png")):
        res = invoke(*HUGE, *(["-f", "netcdf", "-o", str(tmp_path / "g.nc")] if option == "--plot" else []),
                     option, str(plain / name))
        assert_refused_before_work(res, f"{str(plain)!r} is a file, not a directory")
    assert time.perf_counter() - t0 < 20


@pytest.mark.slow
def test_unwritable_system_directory_is_refused_before_work(tmp_path: Path) -> None:
    """/sys refuses new files even to root (EACCES): netCDF and --plot used to fail only after
    the whole sweep, with an internal error naming the temporary file."""
    try:
        os.close(os.open("/sys/vehstab-probe", os.O_CREAT | os.O_WRONLY, 0o644))
        os.unlink("/sys/vehstab-probe")
        pytest.skip("/sys accepts new files on this machine")
    except OSError as exc:
        if exc.errno not in (errno.EACCES, errno.EPERM, errno.EROFS):
            pytest.skip(f"/sys refuses new files with {exc.strerror}, not a permission error")
    for args in (("-f", "netcdf", "-o", "/sys/grid.nc"), ("-o", str(tmp_path / "r.jsonl"), "--plot", "/sys/map.png")):
        t0 = time.perf_counter()
        res = invoke(*HUGE, *args)
        assert_refused_before_work(res, "cannot create a file in '/sys'")
        assert time.perf_counter() - t0 < 20
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(IS_ROOT, reason="running as root: chmod 555 does not stop root from creating files "
                                    "(the root-proof cases are the two tests above)")
def test_unwritable_directory_is_refused_before_work(tmp_path: Path) -> None:
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        assert_refused_before_work(invoke(*HUGE, "-o", str(folder / "r.jsonl")), "cannot create a file in")
    finally:
        folder.chmod(0o755)


def test_full_disk_names_the_users_path_and_exits_2(tmp_path: Path) -> None:
    """Used to: a full disk was exit 3, "internal error: OSError: [Errno 28] ...", naming the temp file."""
    res = invoke(*SWEEP, "-o", "/dev/full")
    assert res.exit_code == 2, res.stderr
    assert res.stderr.splitlines() == ["vehstab: error: --output '/dev/full': cannot write (No space left on device); "
                                       "it is a device or a pipe, written in place"]


def _failing_savefig(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make every matplotlib save write half a file and then hit a full disk."""
    from matplotlib.figure import Figure

    def savefig(self, fname, *args, **kwargs):
        with open(fname, "wb") as fh:
            fh.write(b"\x89PNG half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Figure, "savefig", savefig)


@pytest.mark.slow
@pytest.mark.parametrize("command", ["simulate", "boundary", "sweep"])
def test_plot_is_atomic_on_a_full_disk(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, command: str) -> None:
    """Used to: simulate --plot and boundary --plot wrote the PNG in place, so a full disk
    destroyed the old one (exit 3)."""
    old = tmp_path / "plot.png"
    old.write_bytes(b"old png")
    _failing_savefig(monkeypatch)
    args = {"simulate": ("simulate", REMUS, "-e", "rest", "--duration", "5"),
            "boundary": ("boundary", TRIAXIAL, "-e", "sway-slow", "--solve", "cg_offset", "--within", "0.001:0.3",
                         "--over", "speed=0.5:1:2", "--samples", "21"),
            "sweep": ("sweep", REMUS, "-e", "cruise-1.0", "--grid", "speed=0:1:5", "-q")}[command]
    res = invoke(*args, "--plot", str(old))
    assert res.exit_code == 2, res.stderr
    assert res.stderr.splitlines()[-1] == (f"vehstab: error: --plot {str(old)!r}: cannot write (No space left on "
                                           "device); the old file is unchanged")
    assert old.read_bytes() == b"old png" and hidden_temps(tmp_path) == []
    if command != "sweep":
        assert res.stdout == ""                       # the plot is written before the data


@pytest.mark.slow
def test_netcdf_on_a_full_disk_keeps_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Used to: a netCDF write that failed after the sweep was exit 3 naming the temp file."""
    pytest.importorskip("xarray")
    import xarray

    def to_netcdf(self, path, *args, **kwargs):
        Path(path).write_bytes(b"CDF half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), path)

    monkeypatch.setattr(xarray.Dataset, "to_netcdf", to_netcdf)
    old = tmp_path / "grid.nc"
    old.write_bytes(b"old grid")
    res = invoke(*SWEEP, "-f", "netcdf", "-o", str(old))
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [f"vehstab: error: --output {str(old)!r}: cannot write (No space left on "
                                       "device); the old file is unchanged"]
    assert old.read_bytes() == b"old grid" and hidden_temps(tmp_path) == []
