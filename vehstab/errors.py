"""Exception hierarchy shared by every layer of vehstab.

The CLI maps these to exit codes: `ConfigError` and `ModelError` (bad input) and
`OutputError` (the user's file system refused an output) to 2, `NumericalError` and
anything unexpected to 3.
"""

from __future__ import annotations

import unicodedata


class VehstabError(Exception):
    """Base class of every error vehstab raises on purpose."""


class ConfigError(VehstabError, ValueError):
    """A configuration file or command-line value is invalid.

    Parameters
    ----------
    message
        What is wrong and what would be accepted.
    source
        File name (``"<stdin>"`` for standard input), or None.
    line, column
        1-based position in the file, or None when unknown.
    key_path
        Dotted key path such as ``"equilibria[1].speed"``, or None.
    """

    def __init__(
        self,
        message: str,
        *,
        source: str | None = None,
        line: int | None = None,
        column: int | None = None,
        key_path: str | None = None,
    ) -> None:
        self.message = message
        self.source = source
        self.line = line
        self.column = column
        self.key_path = key_path
        super().__init__(self.format())

    def format(self) -> str:
        """One line, ``FILE:LINE:COL: key.path: message``, omitting unknown parts."""
        where = ""
        if self.source is not None:
            where = self.source
            if self.line is not None:
                where += f":{self.line}"
                if self.column is not None:
                    where += f":{self.column}"
            where += ": "
        key = f"{self.key_path}: " if self.key_path else ""
        return _one_line(f"{where}{key}{self.message}")


# Characters that would break an error over several lines (or hide text) in a terminal.
_LINE_BREAKS = {ord(c): c.encode("unicode_escape").decode("ascii") for c in "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"}


def _one_line(text: str) -> str:
    """Escape line breaks and other control characters, so that an echoed key or value
    can never split the one-line error."""
    text = text.translate(_LINE_BREAKS)
    return "".join(c if c.isprintable() or c == " " else c.encode("unicode_escape").decode("ascii") for c in text)


class ModelError(VehstabError, ValueError):
    """The request is well formed but is not a valid model input.

    Example: spin about a horizontal axis of a bottom-heavy vehicle, which is not a
    relative equilibrium; or a field of a directly built ``Vehicle`` that the config would
    refuse, e.g. ``Vehicle(..., inertia=(-1, 40, 40))``.

    Parameters
    ----------
    message
        What is wrong and what would be accepted.
    key_path
        The field it is about, as the config spells it (``"inertia[0]"``,
        ``"hydrodynamics.fins[1].area"``), or None; the message then begins with it.
    what, got, expected
        The parts of the message (``what (got X); expected Y``), where the check that raised
        it knows them, so that a caller can re-position the error (the config does).
    """

    def __init__(self, message: str, *, key_path: str | None = None, what: str | None = None,
                 got: str | None = None, expected: str | None = None) -> None:
        self.message = message
        self.key_path = key_path
        self.what, self.got, self.expected = what, got, expected
        super().__init__(message)


class NumericalError(VehstabError, ArithmeticError):
    """A computation failed numerically (non-finite result, failed convergence)."""


class MissingDependencyError(VehstabError, ImportError):
    """An optional library that a function needs (xarray, pandas, matplotlib) is not
    installed; the message names the extra that installs it."""


EXTRA_HINTS = {"xarray": "pip install 'vehstab[grid]'",
               "pandas": "pip install pandas (or 'vehstab[grid]', which brings it with xarray)",
               "matplotlib": "pip install 'vehstab[plot]'"}


def optional_import(module: str, what: str) -> object:
    """Import an optional dependency, or raise ``MissingDependencyError`` saying how to get it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingDependencyError(f"{what} needs {module}, which is not installed; "
                                     f"{EXTRA_HINTS.get(module, f'pip install {module}')}") from None


class OutputError(VehstabError, OSError):
    """An output could not be written for a reason of the user's environment.

    An unwritable or missing directory, a full disk, a read-only file, a closed standard
    output: not a bug of vehstab, so the CLI exits 2.  The message names the path the user
    gave (never a temporary file's) and what the system said.
    """

    def __init__(self, message: str) -> None:
        self.message = _one_line(message)
        super().__init__(self.message)

    def __str__(self) -> str:
        return self.message


def non_ascii_note(text: str, what: str = "the name") -> str:
    """Which characters of ``text`` are not ASCII, e.g. ``in the key, character 5 is U+0430
    CYRILLIC SMALL LETTER A (not ASCII); `` ('' if all are ASCII).  A look-alike letter
    makes "did you mean 'semiaxes'?" read the same as the text on screen."""
    odd = [(i + 1, c) for i, c in enumerate(text) if ord(c) > 127]
    if not odd:
        return ""
    named = ", ".join(f"character {i} is U+{ord(c):04X} {unicodedata.name(c, 'UNNAMED CHARACTER')}"
                      for i, c in odd[:3])
    more = f" and {len(odd) - 3} more" if len(odd) > 3 else ""
    return f"in {what}, {named}{more} (not ASCII); "
