"""Resumable sweeps: ``vehstab sweep --resume -o PATH`` (docs/sweep.md, "Interrupting and resuming").

Two files beside PATH, in its directory, for as long as the run is unfinished:

* ``.NAME.partial``: the rows written so far, exactly as the finished file will hold them
  (the CSV header included);
* ``.NAME.resume.json``: the state, a small JSON document: the run's ``fingerprint``, the
  number of ``points`` done, the ``bytes`` of the partial file that hold exactly their
  rows and those bytes' ``sha256``, and what the run's answer depends on so far: the
  verdict ``counts``, the ``failures`` (the failed points, by way of failing, with the
  first of each) and ``requirements_failed``.  Nothing in it is trusted before it is
  checked (``output.resume_state``).

After a chunk is written, the rows are flushed and fsynced, then the state is replaced
atomically (at most once a second, and whenever the run stops).  On ``--resume`` the
partial file is cut back to the recorded bytes (rows written after the last checkpoint are
dropped, so a run killed mid-chunk resumes cleanly) and the sweep continues at the
recorded point.  Rows depend only on their point, not on the chunking, so the finished
file is byte for byte the one an uninterrupted run writes.

The fingerprint is a SHA-256 of everything the rows depend on: the vehicle and motion (as
the config mapping ``output.netcdf.config_document`` writes, floats exact), each axis's
spec and values, the format, the tolerances, the row schema and vehstab's version.  A
state whose fingerprint differs is refused (exit 2): a changed run never resumes.  When
the run completes, the partial file is renamed over PATH (keeping the old file's mode,
``output.atomic.commit``) and the state removed.  A run without ``--resume`` that
completes removes a stale partial file and state of PATH, but never those of a run that
still holds the partial file's lock (a ``--resume`` run in progress).

Only JSONL and CSV resume: netCDF and ``--plot`` are built at the end from results held
in memory, which an interrupted run does not keep.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from typing import Any, Collection, Mapping, Optional

import numpy as np

from vehstab.version import __version__
from vehstab.errors import ConfigError, OutputError
from vehstab.output.atomic import GuardedStream, commit, reason, remove_quietly, resolve
from vehstab.output.resume_state import (HEADER_LINES, NO_FAILURES, START_OVER, STATE_VERSION, StateCheck,
                                         check_fields, parse_state, verify_partial)

CHECKPOINT_SECONDS = 1.0
RESUMABLE_FORMATS = tuple(HEADER_LINES)


def side_files(path: str) -> tuple[str, str]:
    """The partial rows and the state file of output ``path`` (beside the file it resolves to)."""
    target = resolve(path)
    folder, name = os.path.split(target)
    return os.path.join(folder, f".{name}.partial"), os.path.join(folder, f".{name}.resume.json")


def run_fingerprint(grid: Any, form: str, tolerances: dict[str, float]) -> str:
    """SHA-256 of everything a sweep's rows depend on (see the module docstring)."""
    from vehstab.output.netcdf import config_document
    from vehstab.output.rows import ROW_SCHEMA_VERSION

    axes = [{"name": a.name, "spec": a.spec,
             "values": hashlib.sha256(np.ascontiguousarray(a.values, dtype="<f8").tobytes()).hexdigest()}
            for a in grid.axes]
    document = {"vehstab": __version__, "row_schema": ROW_SCHEMA_VERSION, "format": form,
                "config": config_document(grid), "axes": axes, "tolerances": tolerances}
    return hashlib.sha256(json.dumps(document, sort_keys=True, default=repr).encode()).hexdigest()


def _try_lock(fd: int) -> bool:
    """Take the partial file's exclusive lock without waiting; False if another run holds it."""
    try:
        import fcntl
    except ImportError:                    # pragma: no cover - not on this platform
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    return True


def _lock(fd: int, path: str) -> None:
    if not _try_lock(fd):
        raise OutputError(f"--output {path!r}: another vehstab sweep is writing it (its partial rows are "
                          "locked); expected one run per output file")


def _names_the_file(fd: int, name: str) -> bool:
    """Whether ``name`` still names the file open as ``fd`` (not removed or replaced since)."""
    try:
        here, there = os.fstat(fd), os.stat(name)
    except OSError:
        return False
    return (here.st_dev, here.st_ino) == (there.st_dev, there.st_ino)


def _copy(counts: dict[str, dict[str, int]]) -> dict[str, dict[str, int]]:
    """Each layer's verdict counts (layer -> verdict -> points), copied."""
    return {layer: dict(tally) for layer, tally in counts.items()}


def _copy_failures(failures: Mapping[str, Any]) -> dict[str, Any]:
    """A failure tally's state (``FailureTally.state``), copied."""
    return {"points": int(failures["points"]), "kinds": [dict(kind) for kind in failures["kinds"]]}


class ResumableOutput:
    """The partial rows of ``path`` and their state; ``open`` starts or continues a run."""

    def __init__(self, path: str, fingerprint: str, total: int, form: str = "jsonl",
                 words: Optional[Mapping[str, Collection[str]]] = None,
                 labels: Optional[Mapping[str, bool]] = None) -> None:
        """``form``: jsonl or csv; ``words``: each layer's verdict words, which the counts
        of a state must use, and ``labels`` the failure labels (label -> numerical) its
        failures may have (None: not checked)."""
        self.path, self.fingerprint, self.total = path, fingerprint, int(total)
        self.form, self.words, self.labels = form, words, labels
        self.partial, self.state_path = side_files(path)
        self._check_state = StateCheck(self.state_path, self.partial)
        self._digest = hashlib.sha256()     # of the partial file's first self._hashed bytes
        self._hashed = 0
        self.done = 0
        self.counts: dict[str, dict[str, int]] = {}
        self.failures: dict[str, Any] = _copy_failures(NO_FAILURES)
        self.requirements_failed = 0
        self.resumed = False
        self.first = 0                      # the point this run started at
        self._recorded: Optional[tuple[int, int, str, dict, dict, int]] = None
        self._saved_at = 0.0
        self.stream: Optional[GuardedStream] = None

    # ---------------------------------------------------------------- opening

    def open(self) -> "ResumableOutput":
        """Open the partial file: cut back to the state's bytes when the state matches this
        run, new (empty) when there is no state; a state of another run is refused."""
        existed = os.path.exists(self.partial)
        fd = self._open_locked()
        try:
            # Read under the lock: a run without --resume removes the state only while it
            # holds the lock itself (``discard_stale``).
            state = self._read_state()
            if state is not None:
                self._check(state)
                self._continue(fd, state)
            else:
                os.ftruncate(fd, 0)
        except BaseException:
            if not existed:
                remove_quietly(self.partial)      # a refused run leaves the folder as it found it
            os.close(fd)
            raise
        raw = os.fdopen(fd, "a", encoding="utf-8", newline="")
        self.stream = GuardedStream(raw, self.path, "--output")
        return self

    def _open_locked(self) -> int:
        """The partial file, created if missing, open and locked; reopened when a cleanup
        removed it between the open and the lock (the lock would then guard nothing)."""
        for _ in range(3):
            try:
                fd = os.open(self.partial, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise OutputError(f"--output {self.path!r}: cannot create its partial rows {self.partial!r} "
                                  f"({reason(exc)})") from None
            try:
                _lock(fd, self.path)
            except BaseException:
                os.close(fd)
                raise
            if _names_the_file(fd, self.partial):
                return fd
            os.close(fd)
        raise OutputError(f"--output {self.path!r}: its partial rows {self.partial!r} keep being removed by "
                          "another vehstab sweep; expected one run per output file")

    def _read_state(self) -> Optional[dict]:
        try:
            with open(self.state_path, encoding="utf-8") as fh:
                state = json.load(fh)
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            raise ConfigError(f"--resume: cannot read the state of the interrupted run {self.state_path!r} "
                              f"({exc}); expected a state vehstab wrote, or run without --resume to start "
                              "over") from None
        version = state.get("state_version") if isinstance(state, dict) else None
        if isinstance(version, int) and not isinstance(version, bool) and 1 <= version < STATE_VERSION:
            raise ConfigError(f"--resume: {self.state_path!r} is the state of a run by an older vehstab (state "
                              f"version {version}, which does not keep the failed points; this vehstab reads "
                              f"version {STATE_VERSION}), so the run cannot be continued; {START_OVER}")
        if version != STATE_VERSION:
            raise ConfigError(f"--resume: {self.state_path!r} is not a vehstab resume state of version "
                              f"{STATE_VERSION}; expected the state of an interrupted run, or run without "
                              "--resume to start over")
        return state

    def _check(self, state: dict) -> None:
        check_fields(state, self._check_state)
        if state["fingerprint"] != self.fingerprint:
            raise ConfigError(f"--resume: the interrupted run of {self.path!r} ({state.get('points', 0):,} of "
                              f"{state.get('total', 0):,} points done) had another config, grid, format or "
                              "vehstab version, so it cannot be continued; expected the same command as the "
                              "interrupted run, or run without --resume to start over")

    def _continue(self, fd: int, state: dict) -> None:
        """Trust the state only once it and the rows it points at check out
        (``output.resume_state``), then cut the rows back to it."""
        checked = parse_state(state, self._check_state, self.total, self.words, self.labels)
        self._digest = verify_partial(checked, self.form, self._check_state)
        self._hashed = checked.bytes
        os.ftruncate(fd, checked.bytes)
        self.done = checked.points
        self.counts = checked.counts
        self.failures, self.requirements_failed = checked.failures, checked.requirements_failed
        self.resumed = True
        self.first = self.done
        self._recorded = (self.done, checked.bytes, checked.sha256, _copy(self.counts),
                          _copy_failures(self.failures), self.requirements_failed)

    # ---------------------------------------------------------------- progress

    def advance(self, done: int, counts: dict[str, dict[str, int]], failures: Mapping[str, Any],
                requirements_failed: int) -> None:
        """Record that the rows of the first ``done`` points are written (call right after a
        chunk's write returned), with the tallies of those points: verdict ``counts``,
        ``failures`` (``FailureTally.state``) and ``requirements_failed``; saves the state
        at most once a CHECKPOINT_SECONDS."""
        assert self.stream is not None
        self.stream.flush()
        size = os.fstat(self.stream.fileno()).st_size
        self._recorded = (int(done), size, self._hash_to(size), _copy(counts), _copy_failures(failures),
                          int(requirements_failed))
        if time.monotonic() - self._saved_at >= CHECKPOINT_SECONDS:
            self.checkpoint()

    def checkpoint(self) -> None:
        """Make the recorded rows durable, then replace the state that points at them."""
        if self._recorded is None or self.stream is None:
            return
        done, size, sha256, counts, failures, requirements_failed = self._recorded
        self.stream.sync()
        state = {"state_version": STATE_VERSION, "fingerprint": self.fingerprint, "output": self.path,
                 "points": done, "total": self.total, "bytes": size, "sha256": sha256, "counts": counts,
                 "failures": failures, "requirements_failed": requirements_failed, "vehstab": __version__}
        tmp = self.state_path + ".tmp"
        try:
            with open(tmp, "w", encoding="utf-8") as fh:
                json.dump(state, fh)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, self.state_path)
        except OSError as exc:
            remove_quietly(tmp)
            raise OutputError(f"--output {self.path!r}: cannot save the resume state {self.state_path!r} "
                              f"({reason(exc)})") from None
        self._saved_at = time.monotonic()

    def _hash_to(self, size: int) -> str:
        """The SHA-256 of the partial file's first ``size`` bytes, hashing only the bytes
        written since the last call (read back from the file: what the state vouches for
        is what is on disk)."""
        if self._hashed < size:
            try:
                with open(self.partial, "rb") as source:    # not the writer's fd: its offset is the writes'
                    source.seek(self._hashed)
                    while self._hashed < size:
                        block = source.read(min(size - self._hashed, 1 << 20))
                        if not block:
                            raise OSError(0, "the file shrank while being written")
                        self._digest.update(block)
                        self._hashed += len(block)
            except OSError as exc:
                raise OutputError(f"--output {self.path!r}: cannot read back its partial rows {self.partial!r} "
                                  f"({reason(exc)})") from None
        return self._digest.hexdigest()

    @property
    def recorded_points(self) -> int:
        return 0 if self._recorded is None else self._recorded[0]

    # ---------------------------------------------------------------- ending

    def finish(self) -> None:
        """The run is complete: rename the partial rows over PATH and remove the state."""
        assert self.stream is not None
        self.stream.sync()
        self.stream.close()
        commit(self.partial, resolve(self.path), self.path, "--output")
        remove_quietly(self.state_path)

    def keep(self) -> None:
        """The run stopped early: save the state of the last complete chunk, keep both files."""
        try:
            self.checkpoint()
        finally:
            if self.stream is not None:
                try:
                    self.stream.close()
                except OSError:
                    pass


def discard_stale(path: str) -> bool:
    """Remove the partial rows and state of an earlier, stopped run of ``path`` (a run
    without ``--resume`` just replaced the file); False, and both left alone, while a
    ``--resume`` run holds the partial file's lock (it is still running).

    The files are removed under the lock, so that a run starting meanwhile either sees
    them whole or not at all (``ResumableOutput.open``).
    """
    partial, state = side_files(path)
    try:
        fd = os.open(partial, os.O_RDONLY)        # enough to take the lock
    except FileNotFoundError:
        fd = None
    except OSError:
        return False                       # not ours to judge: leave it
    try:
        if fd is not None:
            if not _try_lock(fd):
                return False
            if _names_the_file(fd, partial):
                remove_quietly(partial)
        if os.path.isfile(state):
            remove_quietly(state)
    finally:
        if fd is not None:
            os.close(fd)
    return True
