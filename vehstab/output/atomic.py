"""Atomic outputs: every file vehstab writes appears whole, or not at all.

The rules (README, "Outputs and signals"):

* A file is written to a temporary ``.NAME.XXXXXXXX.tmp`` in its own directory, made
  durable (``fsync``) and renamed over NAME only when it is complete.  A failure or an
  interruption removes the temporary file and leaves the old NAME as it was.
* A symlink is written through: the file it points to is replaced and the link stays
  (``os.path.realpath``), as ``cp`` and shell redirection do.
* The new file keeps the old one's permission bits (a private 0600 file stays private);
  a new file gets 0666 minus the umask.  A read-only file (no write bit for its owner) is
  refused, not silently replaced, whoever runs vehstab.
* Special files (``/dev/null``, ``/dev/stdout``, FIFOs) are written in place.
* Every ``OSError`` of creating, writing or renaming becomes an ``OutputError`` that names
  the path the user gave (never the temporary file) and what the system said; the CLI maps
  it to exit 2.  ``check_writable`` finds what can be known before any work is done.

``LIVE_TEMPS`` holds the temporary files not yet renamed, so that a second signal, which
ends the process at once (``cli.interrupt``), can still remove them.
"""

from __future__ import annotations

import os
import stat
import sys
import tempfile
from contextlib import contextmanager
from typing import IO, Any, Iterator

from vehstab.errors import OutputError

LIVE_TEMPS: set[str] = set()


def resolve(path: str | os.PathLike[str]) -> str:
    """The file a path names once symlinks are followed (what gets written)."""
    return os.path.realpath(os.path.abspath(os.fspath(path)))


def reason(exc: OSError) -> str:
    """What the system said, without the file name it gave (which may be a temp file's)."""
    return str(exc.strerror or exc.__class__.__name__)


def _is_special(target: str) -> bool:
    return os.path.exists(target) and not os.path.isfile(target) and not os.path.isdir(target)


def _missing_folder(folder: str) -> str:
    """Why ``folder`` is not a usable directory: missing, or under a regular file."""
    ancestor = folder
    while not os.path.exists(ancestor) and os.path.dirname(ancestor) != ancestor:
        ancestor = os.path.dirname(ancestor)
    if os.path.exists(ancestor) and not os.path.isdir(ancestor):
        return f"{ancestor!r} is a file, not a directory"
    return f"directory {folder!r} does not exist"


def check_writable(path: str, option: str) -> None:
    """Refuse an output that cannot be written, before any work: a directory, a missing
    directory (or one under a regular file), a read-only file, or a directory where no
    file can be created (probed by creating and removing an empty temporary file)."""
    target = resolve(path)
    if os.path.isdir(target):
        raise OutputError(f"{option} {path!r}: is a directory; expected a file name")
    if _is_special(target):
        return
    os.unlink(_temporary(path, target, option))


def _temporary(shown: str, target: str, option: str) -> str:
    """A new empty ``.NAME.XXXXXXXX.tmp`` beside ``target``, or an ``OutputError`` saying why
    none can be made there (a missing folder, a read-only target, a folder that refuses)."""
    folder = os.path.dirname(target)
    if not os.path.isdir(folder):
        raise OutputError(f"{option} {shown!r}: {_missing_folder(folder)}")
    _refuse_read_only(shown, target, option)
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{os.path.basename(target)}.", suffix=".tmp")
    except OSError as exc:
        raise OutputError(f"{option} {shown!r}: cannot create a file in {folder!r} ({reason(exc)})") from None
    os.close(fd)
    return tmp


def _refuse_read_only(path: str, target: str, option: str) -> None:
    # The owner's write bit, not os.access: root may write anything, but a file someone
    # made read-only should not be replaced behind their back.
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        return
    if not mode & stat.S_IWUSR:
        raise OutputError(f"{option} {path!r}: the file is read-only (mode {stat.S_IMODE(mode):04o}); "
                          "make it writable (chmod u+w) or choose another name")


def commit(tmp: str, target: str, path: str, option: str) -> None:
    """Give ``tmp`` the old file's mode (and owner, where allowed), then rename it over
    ``target``; an OSError becomes an OutputError naming ``path``."""
    try:
        try:
            old = os.stat(target)
        except FileNotFoundError:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)        # mkstemp's 0600 is not what a user expects
        else:
            os.chmod(tmp, stat.S_IMODE(old.st_mode))
            if (old.st_uid, old.st_gid) != (os.getuid(), os.getgid()):
                try:
                    os.chown(tmp, old.st_uid, old.st_gid)
                except OSError:
                    pass                          # not allowed: the file becomes the writer's
        os.replace(tmp, target)
    except OSError as exc:
        raise OutputError(f"{option} {path!r}: cannot replace the file ({reason(exc)}); it is unchanged") from None


def remove_quietly(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


@contextmanager
def atomic_path(path: str | os.PathLike[str], option: str = "--output", *,
                body_writes: bool = True) -> Iterator[str]:
    """A temporary file name beside ``path``, renamed onto it only on success.

    ``body_writes``: the body only writes the file (netCDF, a plot), so any OSError it
    raises is a write error of ``path``.  Pass False when the body also computes, and
    guard the writes themselves (``open_output`` does).
    """
    shown = os.fspath(path)
    target = resolve(path)
    if _is_special(target):                        # /dev/null, a FIFO: nothing to replace
        try:
            yield target
        except OSError as exc:
            if body_writes and not isinstance(exc, (OutputError, BrokenPipeError)):
                raise OutputError(f"{option} {shown!r}: cannot write ({reason(exc)})") from None
            raise
        return
    tmp = _temporary(shown, target, option)
    LIVE_TEMPS.add(tmp)
    committed = False
    try:
        try:
            yield tmp
        except OSError as exc:
            if body_writes and not isinstance(exc, OutputError):
                raise OutputError(f"{option} {shown!r}: cannot write ({reason(exc)}); "
                                  f"{_old_state(target)}") from None
            raise
        commit(tmp, target, shown, option)
        committed = True
    finally:
        if not committed:
            remove_quietly(tmp)
        LIVE_TEMPS.discard(tmp)


def _old_state(target: str) -> str:
    """What became of the file, for a write error's message (after its "; ")."""
    if _is_special(target):
        return "it is a device or a pipe, written in place"
    return "the old file is unchanged" if os.path.exists(target) else "nothing was written"


class GuardedStream:
    """A text stream whose write errors are ``OutputError``s naming the user's path.

    Everything else is delegated to the wrapped stream.  A broken pipe stays a
    ``BrokenPipeError`` (the reader went away: not an error, see ``cli.streams``).
    """

    def __init__(self, stream: IO[str], path: str, option: str) -> None:
        self._stream, self._path, self._option = stream, path, option

    def _failed(self, exc: OSError) -> OutputError:
        return OutputError(f"{self._option} {self._path!r}: cannot write ({reason(exc)}); "
                           f"{_old_state(resolve(self._path))}")

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise self._failed(exc) from None

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise self._failed(exc) from None

    def sync(self) -> None:
        """Flush and, for a regular file, fsync: a full disk is often reported only here."""
        self.flush()
        try:
            fd = self._stream.fileno()
            if stat.S_ISREG(os.fstat(fd).st_mode):
                os.fsync(fd)
        except OSError as exc:
            raise self._failed(exc) from None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


@contextmanager
def open_text(tmp: str, path: str, option: str, mode: str = "w") -> Iterator[GuardedStream]:
    """``tmp`` opened as UTF-8 text (no newline translation), guarded, synced and closed."""
    try:
        raw = open(tmp, mode, encoding="utf-8", newline="")
    except OSError as exc:
        raise OutputError(f"{option} {path!r}: cannot write ({reason(exc)})") from None
    stream = GuardedStream(raw, path, option)
    try:
        yield stream
        stream.sync()
    finally:
        try:
            raw.close()
        except OSError:
            pass                                  # already reported by sync, or failing anyway


@contextmanager
def open_output(path: str | None, option: str = "--output") -> Iterator[IO[str]]:
    """A text stream: ``path`` written atomically, or stdout when ``path`` is None or ``-``."""
    if path is None or path == "-":
        yield sys.stdout
        sys.stdout.flush()
        return
    with atomic_path(path, option, body_writes=False) as tmp:
        with open_text(tmp, path, option) as stream:
            yield stream
