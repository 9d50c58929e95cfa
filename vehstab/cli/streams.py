"""The standard streams under hostile conditions.

* **A reader that goes away** (``vehstab analyze ... | head -1``): the data was wanted by
  nobody any more, which is not an error; the command exits 0, whatever ``--fail-on``
  says, and prints nothing (``discard_stdout``).  rich reports a broken pipe as
  ``SystemExit(1)``; ``is_broken_pipe`` recognises that too.
* **A closed stdout** (``vehstab analyze ... >&-``): ``sys.stdout`` is None.  It is replaced
  by ``ClosedStdout``, whose first write is an ``OutputError`` (exit 2, one line), so that
  a command that writes only files (``sweep -o``) still runs.  A closed stderr is replaced
  by ``os.devnull``.
* **An encoding that is not UTF-8** (``PYTHONIOENCODING=ascii``, a Windows console): the
  streams fall back to ASCII through the ``vehstab-ascii`` error handler, which spells each
  character the tables use by one ASCII character (``≈`` ``~``, ``→`` ``>``, ``λ`` ``l``,
  ``ω`` ``w``, ``²`` ``2``, ...) so that their columns stay aligned, and anything else by
  ``?``; rich draws its boxes in ASCII by itself on such a stream.
"""

from __future__ import annotations

import codecs
import os
import sys
import unicodedata
from typing import Any

from vehstab.errors import OutputError

ERROR_HANDLER = "vehstab-ascii"
# One character for one, so that a table rich laid out for the original keeps its columns.
ASCII_SPELLING = {
    "—": "-", "–": "-", "−": "-", "→": ">", "←": "<", "↔": "=", "≈": "~", "…": "~", "≥": ">", "≤": "<",
    "≠": "#", "×": "x", "·": ".", "±": "~", "°": "o", "√": "V", "∞": "8", "‖": "|", "│": "|", "⊥": "T",
    "λ": "l", "Λ": "L", "ω": "w", "Ω": "W", "σ": "s", "Σ": "S", "Π": "P", "π": "p", "Γ": "G", "γ": "g",
    "μ": "u", "τ": "t", "ρ": "r", "α": "a", "β": "b", "θ": "q", "ε": "e", "δ": "d", "Δ": "D", "ν": "v",
    "η": "h", "κ": "k", "φ": "f", "ψ": "y", "\u2018": "'", "\u2019": "'", "\u201c": '"', "\u201d": '"',
    "\u2022": "*",
}


def ascii_spelling(char: str) -> str:
    """An ASCII stand-in for one character, as wide on screen: its spelling above, the first
    letter of its NFKD decomposition (``é`` -> ``e``, ``²`` -> ``2``), else ``?`` (``??`` for
    a double-width character)."""
    if char in ASCII_SPELLING:
        return ASCII_SPELLING[char]
    if unicodedata.combining(char):
        return ""
    plain = unicodedata.normalize("NFKD", char).encode("ascii", "ignore").decode("ascii")
    if plain:
        return plain[0]
    return "??" if unicodedata.east_asian_width(char) in ("W", "F") else "?"


def _ascii_fallback(exc: UnicodeError) -> tuple[str, int]:
    if not isinstance(exc, UnicodeEncodeError):
        raise exc
    return "".join(ascii_spelling(c) for c in exc.object[exc.start:exc.end]), exc.end


codecs.register_error(ERROR_HANDLER, _ascii_fallback)


def _is_utf(encoding: str | None) -> bool:
    try:
        return codecs.lookup(encoding or "ascii").name.startswith("utf")
    except LookupError:
        return False


class ClosedStdout:
    """Stands in for a closed standard output: writing to it is an OutputError."""

    encoding = "utf-8"
    errors = "strict"

    def write(self, text: Any) -> int:
        if not isinstance(text, str):          # click probes with b"" for a binary stream
            raise TypeError("write() argument must be str")
        if not text:
            return 0
        raise OutputError("standard output is closed, so the results cannot be written; expected an open "
                          "standard output (or --output PATH, where the command has it)")

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False

    def writable(self) -> bool:
        return True


def prepare_streams() -> None:
    """Make the standard streams safe to write (see the module docstring)."""
    if sys.stdout is None:
        sys.stdout = ClosedStdout()  # type: ignore[assignment]
    if sys.stderr is None:
        sys.stderr = open(os.devnull, "w", encoding="utf-8")  # noqa: SIM115 - lives as long as the process
    for stream in (sys.stdout, sys.stderr):
        if not _is_utf(getattr(stream, "encoding", None)) and hasattr(stream, "reconfigure"):
            try:
                stream.reconfigure(errors=ERROR_HANDLER)
            except (ValueError, OSError):      # pragma: no cover - a stream that refuses
                pass


def is_broken_pipe(exc: BaseException) -> bool:
    """A broken pipe, raised as such or reported by rich as SystemExit(1) while handling one."""
    return isinstance(exc, BrokenPipeError) or (isinstance(exc, SystemExit)
                                                and isinstance(exc.__context__, BrokenPipeError))


def discard_stdout() -> None:
    """Point stdout's descriptor at os.devnull, so that the flush at exit, which would hit
    the closed pipe again, succeeds silently."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
    finally:
        os.close(devnull)
