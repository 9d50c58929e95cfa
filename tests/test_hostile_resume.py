"""``sweep --resume`` (issue 20, item 12): an interrupted -o run continues from its last
complete chunk, and the finished file is byte for byte an uninterrupted run's.

The interruptions here are real signals in one subprocess test, and in-process ones (the
engine raises the ``Interrupted`` a signal would, after a few chunks) everywhere else.
Used to: an interrupted sweep lost everything; there was no --resume.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vehstab.cli.app import app
from vehstab.cli.interrupt import Interrupted
from vehstab.sweep.engine import EmbeddedEngine

ROOT = Path(__file__).resolve().parent.parent
TRIAXIAL = str(ROOT / "configs" / "triaxial_intermediate.yaml")
FINNED = str(ROOT / "configs" / "remus100_finned.yaml")
runner = CliRunner()
GRID = ("--grid", "speed=0:2:9", "--grid", "cg_offset=0.001:0.1:7", "--chunk-size", "5")     # 63 points
CASES = {"jsonl": (TRIAXIAL, "sway-slow", GRID),
         "csv": (FINNED, "cruise-1.0", ("--grid", "speed=0.1:3:12", "--grid", "hydrodynamics.fins.0.area=0:0.03:4",
                                        "--chunk-size", "5"))}


def sweep(cfg: str, eq: str, grid: tuple[str, ...], fmt: str, out: Path, *extra: str):
    return runner.invoke(app, ["sweep", cfg, "-e", eq, *grid, "-f", fmt, "-o", str(out), *extra])


def side_files(out: Path) -> tuple[Path, Path]:
    return out.parent / f".{out.name}.partial", out.parent / f".{out.name}.resume.json"


def interrupt_after(monkeypatch: pytest.MonkeyPatch, chunks: int) -> None:
    """The embedded engine delivers ``chunks`` chunks, then a SIGTERM arrives."""
    original = EmbeddedEngine.run

    def run(self, grid, tol, bounds):
        for k, chunk in enumerate(original(self, grid, tol, bounds)):
            if k == chunks:
                raise Interrupted(signal.SIGTERM)
            yield chunk

    monkeypatch.setattr(EmbeddedEngine, "run", run)


@pytest.mark.slow
@pytest.mark.parametrize("fmt", ["jsonl", "csv"])
def test_resumed_file_is_byte_identical(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmt: str) -> None:
    cfg, eq, grid = CASES[fmt]
    reference = tmp_path / f"reference.{fmt}"
    assert sweep(cfg, eq, grid, fmt, reference).exit_code == 0
    out = tmp_path / f"rows.{fmt}"
    out.write_text("old\n")
    with monkeypatch.context() as m:
        interrupt_after(m, 3)
        res = sweep(cfg, eq, grid, fmt, out, "--resume")
    assert res.exit_code == 143
    total = 63 if fmt == "jsonl" else 48
    assert res.stderr.splitlines()[-1] == (
        f"vehstab: interrupted after 15 of {total} points; {out} unchanged; the rows of 15 points are kept beside "
        f"{out}; run the same command again with --resume to continue (SIGTERM, exit 143)")
    partial, state = side_files(out)
    assert out.read_text() == "old\n" and partial.exists()
    assert json.loads(state.read_text())["points"] == 15
    res = sweep(cfg, eq, grid, fmt, out, "--resume")
    assert res.exit_code == 0, res.stderr
    assert f"resuming {out} at point 15 of {total}" in res.stderr
    assert out.read_bytes() == reference.read_bytes()
    assert not partial.exists() and not state.exists()
    # The summary counts every point, the earlier run's too.
    plain = sweep(cfg, eq, grid, fmt, tmp_path / f"again.{fmt}")
    assert plain.stderr.split("engine): ")[1].split("; wrote")[0] == res.stderr.split("engine): ")[1].split("; wrote")[0]


def test_rows_after_the_last_checkpoint_are_dropped(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A run killed mid-chunk (SIGKILL, a power cut) leaves rows past the state's byte count."""
    cfg, eq, grid = CASES["jsonl"]
    reference = tmp_path / "reference.jsonl"
    sweep(cfg, eq, grid, "jsonl", reference)
    out = tmp_path / "rows.jsonl"
    with monkeypatch.context() as m:
        interrupt_after(m, 2)
        sweep(cfg, eq, grid, "jsonl", out, "--resume")
    partial, _ = side_files(out)
    with open(partial, "a") as fh:
        fh.write('{"speed": 1.0, "cg_offs')
    assert sweep(cfg, eq, grid, "jsonl", out, "--resume").exit_code == 0
    assert out.read_bytes() == reference.read_bytes()


@pytest.mark.parametrize("change", ["grid", "config", "format"])
def test_a_changed_run_never_resumes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, change: str) -> None:
    cfg_path = tmp_path / "v.yaml"
    cfg_path.write_text(Path(TRIAXIAL).read_text())
    out = tmp_path / "rows.out"              # no extension that names a format: --format alone decides it
    with monkeypatch.context() as m:
        interrupt_after(m, 2)
        sweep(str(cfg_path), "sway-slow", GRID, "jsonl", out, "--resume")
    grid, fmt = GRID, "jsonl"
    if change == "grid":
        grid = ("--grid", "speed=0:2:10", *GRID[2:])
    elif change == "config":
        cfg_path.write_text(cfg_path.read_text().replace("cg_offset:", "cg_offset: 0.0011 #", 1))
    else:
        fmt = "csv"
    res = sweep(str(cfg_path), "sway-slow", grid, fmt, out, "--resume")
    assert res.exit_code == 2, res.stderr
    assert res.stderr.splitlines() == [
        f"vehstab: error: --resume: the interrupted run of {str(out)!r} (10 of 63 points done) had another config, "
        "grid, format or vehstab version, so it cannot be continued; expected the same command as the interrupted "
        "run, or run without --resume to start over"]
    partial, state = side_files(out)
    assert partial.exists() and state.exists()
    # Starting over (no --resume) replaces the file and clears the stale state.
    assert sweep(str(cfg_path), "sway-slow", grid, fmt, out).exit_code == 0
    assert not partial.exists() and not state.exists()


@pytest.mark.parametrize("args, needle", [
    (("-q",), "expected --output PATH"),
    (("-f", "netcdf", "-o", "{d}/g.nc"), "--resume works with --format jsonl or csv (got netcdf)"),
    (("-o", "{d}/r.jsonl", "--plot", "{d}/m.png"), "--resume cannot be combined with --plot"),
    (("-o", "/dev/null"), "--resume needs --output to be a regular file"),
], ids=["no-output", "netcdf", "plot", "device"])
def test_resume_refusals(tmp_path: Path, args: tuple[str, ...], needle: str) -> None:
    res = runner.invoke(app, ["sweep", TRIAXIAL, "-e", "sway-slow", *GRID, "--resume",
                              *(a.format(d=tmp_path) for a in args)])
    assert res.exit_code == 2 and needle in res.stderr, res.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_resume_after_a_real_signal(tmp_path: Path) -> None:
    """The whole protocol through a process: SIGINT mid-run, then --resume to the end."""
    grid = ("--grid", "speed=0:2:200", "--grid", "cg_offset=0.001:0.1:200", "--chunk-size", "1000")
    out, reference = tmp_path / "rows.csv", tmp_path / "reference.csv"
    command = [sys.executable, "-m", "vehstab", "sweep", TRIAXIAL, "-e", "sway-slow", *grid, "-f", "csv",
               "-o", str(out), "--resume"]
    environ = {**os.environ, "NO_COLOR": "1"}
    proc = subprocess.Popen(command, stderr=subprocess.PIPE, text=True, env=environ)
    partial, _ = side_files(out)
    header = len("speed,cg_offset,verdict,growth_rate,margin,theorem,theorem_verdict,error\n")
    try:
        deadline = time.monotonic() + 60
        while not (partial.exists() and partial.stat().st_size > header):       # a chunk's rows are written
            assert proc.poll() is None and time.monotonic() < deadline, "the sweep ended before the signal"
            time.sleep(0.005)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert re.search(r"interrupted after [\d,]+ of 40,000 points; .* not written; the rows of [\d,]+ points are "
                     r"kept beside", err), err
    assert not out.exists()
    done = subprocess.run(command, capture_output=True, text=True, env=environ, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "resuming" in done.stderr
    assert sweep(TRIAXIAL, "sway-slow", grid, "csv", reference).exit_code == 0
    assert out.read_bytes() == reference.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["reference.csv", "rows.csv"]


@pytest.mark.slow
def test_a_plain_run_leaves_a_running_resume_alone(tmp_path: Path) -> None:
    """Used to: a plain `sweep -o rows.jsonl` that finished while a `--resume` run of the same
    file was going removed that run's partial rows and state, ignoring its lock; the resumed
    run then failed at its end (exit 2) and its work was lost (issue 27, section 3 item 2)."""
    grid = ("--grid", "speed=0:2:200", "--grid", "cg_offset=0.001:0.1:200", "--chunk-size", "1000")
    out, reference = tmp_path / "rows.jsonl", tmp_path / "reference.jsonl"
    command = [sys.executable, "-m", "vehstab", "sweep", TRIAXIAL, "-e", "sway-slow", *grid, "-o", str(out),
               "--resume", "-q"]
    proc = subprocess.Popen(command, stderr=subprocess.PIPE, text=True, env={**os.environ, "NO_COLOR": "1"})
    partial, state = side_files(out)
    try:
        deadline = time.monotonic() + 60
        while not state.exists():                 # written once the partial rows are locked
            assert proc.poll() is None and time.monotonic() < deadline, "the sweep ended before the plain run"
            time.sleep(0.005)
        proc.send_signal(signal.SIGSTOP)          # still running, holding its lock, for as long as we need
        plain = sweep(TRIAXIAL, "sway-slow", ("--grid", "speed=0:1:3"), "jsonl", out, "-q")
        assert plain.exit_code == 0, plain.stderr
        assert out.read_text().count("\n") == 3
        assert partial.exists() and state.exists()
        proc.send_signal(signal.SIGCONT)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.send_signal(signal.SIGCONT)
        proc.kill()
    assert proc.returncode == 0, err
    assert sweep(TRIAXIAL, "sway-slow", grid, "jsonl", reference).exit_code == 0
    assert out.read_bytes() == reference.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["reference.jsonl", "rows.jsonl"]


def test_a_plain_run_removes_the_files_of_a_stopped_resume(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The lock is the process's: once the `--resume` run has stopped, its files are stale."""
    cfg, eq, grid = CASES["jsonl"]
    out = tmp_path / "rows.jsonl"
    with monkeypatch.context() as m:
        interrupt_after(m, 2)
        assert sweep(cfg, eq, grid, "jsonl", out, "--resume").exit_code == 143
    partial, state = side_files(out)
    assert partial.exists() and state.exists()
    assert sweep(cfg, eq, grid, "jsonl", out).exit_code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rows.jsonl"]


def _interrupted_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmt: str = "jsonl") -> tuple[Path, Path, Path]:
    """The output, partial rows and state of a run stopped after 15 points (3 chunks)."""
    cfg, eq, grid = CASES[fmt]
    out = tmp_path / f"rows.{fmt}"
    with monkeypatch.context() as m:
        interrupt_after(m, 3)
        assert sweep(cfg, eq, grid, fmt, out, "--resume").exit_code == 143
    return (out, *side_files(out))


DAMAGED = "--resume: the state of the interrupted run {state!r} is damaged: "
CHANGED = "--resume: the partial rows {partial!r} do not match the state {state!r}: "
STATE_EDITS = {                          # edit -> what the refusal says is wrong
    "bytes -1": ({"bytes": -1}, DAMAGED + "'bytes' must be a whole number from 0 (got -1)"),
    "bytes abc": ({"bytes": "abc"}, DAMAGED + "'bytes' must be a whole number from 0 (got 'abc')"),
    "bytes null": ({"bytes": None}, DAMAGED + "'bytes' must be a whole number from 0 (got None)"),
    "points -5": ({"points": -5}, DAMAGED + "'points' must be a whole number from 0 (got -5)"),
    "points 1.5": ({"points": 1.5}, DAMAGED + "'points' must be a whole number from 0 (got 1.5)"),
    "points true": ({"points": True}, DAMAGED + "'points' must be a whole number from 0 (got True)"),
    "points above total": ({"points": 100}, DAMAGED + "'points' must be a whole number from 0 to 63 (got 100)"),
    "total": ({"total": 7}, DAMAGED + "'total' is 7, but the grid has 63 points"),
    "points alone": ({"points": 10}, DAMAGED + "the counts of ideal add up to 15, not to the 10 points done"),
    "negative count": ({"counts": {"ideal": {"unstable": -3}}},
                       DAMAGED + "'counts' of ideal unstable must be a whole number from 0 (got -3)"),
    "unknown verdict": ({"counts": {"ideal": {"wobbly": 15}}},
                        DAMAGED + "'counts' of ideal has a verdict 'wobbly' that layer does not have"),
    "no checksum": ({"sha256": None}, DAMAGED + "it has no 'sha256'"),
    "bad checksum": ({"sha256": "x" * 64}, DAMAGED + "'sha256' must be 64 hexadecimal digits (got '" + "x" * 64 + "')"),
    "points and counts": ({"points": 10, "counts": {"ideal": {"lyapunov_stable": 10}}},
                          CHANGED + "their first {bytes:,} bytes hold 15 complete rows, not the 10 points the state "
                                    "records"),
    "bytes shorter": ({"bytes": -100}, CHANGED + "their first {bytes:,} bytes are not the ones the run kept (their "
                                                 "SHA-256 differs from the state's)"),
}


@pytest.mark.parametrize("edit", list(STATE_EDITS))
def test_a_damaged_state_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, edit: str) -> None:
    """Used to: `bytes` -1, "abc" or null and `points` -5 exited 3; `points` above the total
    exited 0 with the rows of 15 points written as complete; `points` 1.5 duplicated rows
    (issue 27, section 3 item 3).  Each field is checked, and nothing is touched."""
    out, partial, state = _interrupted_run(tmp_path, monkeypatch)
    changes, expected = STATE_EDITS[edit]
    document = json.loads(state.read_text())
    for key, value in changes.items():
        if key == "sha256" and value is None:
            del document[key]
        elif key == "bytes" and value == -100:
            document[key] += value
        else:
            document[key] = value
    state.write_text(json.dumps(document))
    rows, saved = partial.read_bytes(), state.read_text()
    cfg, eq, grid = CASES["jsonl"]
    res = sweep(cfg, eq, grid, "jsonl", out, "--resume")
    assert res.exit_code == 2, res.stderr
    what = expected.format(state=str(state), partial=str(partial), bytes=document["bytes"])
    tail = ("cannot be continued; expected the state vehstab wrote, or run without --resume to start over"
            if expected.startswith(DAMAGED) else
            "cannot be continued; expected them untouched, or run without --resume to start over")
    assert res.stderr.splitlines()[-1].startswith(f"vehstab: error: {what}, so "), res.stderr
    assert res.stderr.strip().endswith(tail), res.stderr
    assert partial.read_bytes() == rows and state.read_text() == saved and not out.exists()
    # Starting over works and clears the damaged files.
    assert sweep(cfg, eq, grid, "jsonl", out).exit_code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]


@pytest.mark.parametrize("fmt", ["jsonl", "csv"])
def test_rows_changed_in_place_are_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmt: str) -> None:
    """Used to: a partial file corrupted in place at the same size (a digit changed) was
    merged into the finished file silently; the state now holds the SHA-256 of the kept rows."""
    out, partial, state = _interrupted_run(tmp_path, monkeypatch, fmt)
    rows = bytearray(partial.read_bytes())
    at = rows.index(b"0.", len(rows) // 2) + 2
    rows[at] = ord("7") if rows[at] != ord("7") else ord("3")
    partial.write_bytes(bytes(rows))
    cfg, eq, grid = CASES[fmt]
    res = sweep(cfg, eq, grid, fmt, out, "--resume")
    assert res.exit_code == 2, res.stderr
    assert "are not the ones the run kept (their SHA-256 differs from the state's)" in res.stderr, res.stderr
    assert partial.read_bytes() == bytes(rows) and not out.exists()


def test_the_checksum_follows_a_resumed_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A run resumed, interrupted and resumed again: the second state's checksum covers the
    rows of both runs (the hash continues from the verified prefix)."""
    out, partial, state = _interrupted_run(tmp_path, monkeypatch)
    cfg, eq, grid = CASES["jsonl"]
    with monkeypatch.context() as m:
        interrupt_after(m, 2)
        assert sweep(cfg, eq, grid, "jsonl", out, "--resume").exit_code == 143
    document = json.loads(state.read_text())
    assert document["points"] == 25
    import hashlib

    assert document["sha256"] == hashlib.sha256(partial.read_bytes()[:document["bytes"]]).hexdigest()
    assert sweep(cfg, eq, grid, "jsonl", out, "--resume").exit_code == 0
    assert out.read_text().count("\n") == 63
