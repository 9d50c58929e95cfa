"""SIGINT, SIGTERM and SIGHUP: one way to stop a command, whichever arrives.

Inside ``handle_signals`` each of the three raises ``Interrupted`` (a ``KeyboardInterrupt``)
in the main thread, so the code that cleans up after Ctrl-C runs for all three: the
temporary file of an output is removed and the old file kept (``output.atomic``), the
progress bar stops and shows the cursor again, a Dask cluster is closed.  The command then
prints one line, ``vehstab: interrupted after N of M points; PATH unchanged (SIGTERM, exit
143)``, from what it registered with ``track``, and exits 128 + the signal's number: 130 for
SIGINT, 143 for SIGTERM, 129 for SIGHUP (README, "Exit codes").

A signal that was ignored when vehstab started (``nohup``, a background job of a
non-interactive shell) stays ignored.  A second signal while the first is being handled
ends the process at once, after removing the temporary files and showing the cursor.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager
from typing import Iterable, Iterator, Optional

SIGNAL_NAMES = ("SIGINT", "SIGTERM", "SIGHUP")
SHOW_CURSOR = "\x1b[?25h"


class Interrupted(KeyboardInterrupt):
    """Raised in the main thread when one of ``SIGNAL_NAMES`` arrives."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(signal_name(signum))


def signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def exit_code(signum: int) -> int:
    """128 + the signal number, the shell's convention for a process a signal ended."""
    return 128 + int(signum)


class Work:
    """What a command has done so far, for the line an interruption prints.

    ``total`` items of ``unit`` (points, runs, equilibria); ``done`` is advanced by the
    command.  ``outputs`` are the files it would write: each is reported ``unchanged``
    (or ``not written`` when it did not exist) until ``wrote`` marks it written.
    """

    def __init__(self, total: int, unit: str, outputs: Iterable[Optional[str]] = ()) -> None:
        self.total, self.unit, self.done = int(total), unit, 0
        self.outputs = {p: os.path.lexists(p) for p in outputs if p not in (None, "-")}
        self.written: set[str] = set()
        self.note = ""

    def wrote(self, path: str) -> None:
        self.written.add(path)

    def describe(self) -> str:
        text = f" after {self.done:,} of {self.total:,} {self.unit}"
        states = [f"{p} {'written' if p in self.written else 'unchanged' if existed else 'not written'}"
                  for p, existed in self.outputs.items()]
        return text + "".join(f"; {s}" for s in states) + (f"; {self.note}" if self.note else "")


_current: Optional[Work] = None


def track(work: Work) -> Work:
    """Register the work of the running command (one at a time) and return it."""
    global _current
    _current = work
    return work


def current() -> Optional[Work]:
    return _current


def reset() -> None:
    global _current
    _current = None


def message(exc: KeyboardInterrupt) -> tuple[str, int]:
    """The stderr line (without the ``vehstab: `` prefix) and the exit code for ``exc``."""
    signum = getattr(exc, "signum", signal.SIGINT)
    work = _current
    detail = work.describe() if work is not None else ""
    code = exit_code(signum)
    return f"interrupted{detail} ({signal_name(signum)}, exit {code})", code


def _abort_now(signum: int) -> None:
    """A second signal: remove the temporary files, show the cursor, exit at once."""
    from vehstab.output.atomic import LIVE_TEMPS, remove_quietly

    for tmp in list(LIVE_TEMPS):
        remove_quietly(tmp)
    try:
        if sys.stderr is not None and sys.stderr.isatty():
            sys.stderr.write(SHOW_CURSOR)
        sys.stderr.write(f"vehstab: interrupted again ({signal_name(signum)}); stopping at once\n")
        sys.stderr.flush()
    except (OSError, ValueError, AttributeError):
        pass
    os._exit(exit_code(signum))


@contextmanager
def handle_signals() -> Iterator[None]:
    """Within the block, SIGINT, SIGTERM and SIGHUP raise ``Interrupted`` (main thread only:
    elsewhere, e.g. under a test runner's thread, nothing is installed)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []

    def handler(signum: int, _frame: object) -> None:
        if received:
            _abort_now(signum)
        received.append(signum)
        raise Interrupted(signum)

    previous = {}
    for name in SIGNAL_NAMES:
        sig = getattr(signal, name, None)
        if sig is None or signal.getsignal(sig) is signal.SIG_IGN:
            continue                            # not on this platform, or ignored on purpose
        previous[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
