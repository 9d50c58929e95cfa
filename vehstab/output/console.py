"""The rich console every table is printed through.

On a stream whose encoding is not UTF-8 (``PYTHONIOENCODING=ascii``, a Windows console)
the streams' error handler (``cli.streams``) spells each character it cannot encode by one
ASCII character, so that a table laid out for the original keeps its columns; but one
character cannot say "±85°" ("~85o").  So on such a stream the tables' own text is spelled
in ASCII words *before* rich lays them out (``ASCII_WORDS``: "+/-85 deg", "inf", "->"),
and what is left falls to the one-character spellings.
"""

from __future__ import annotations

import os
from typing import IO, Any, Callable

from rich.console import Console, RenderHook
from rich.segment import Segment, Segments
from rich.cells import cell_len
from rich.table import Table
from rich.text import Text

ASCII_WORDS = {"±": "+/-", "°": " deg", "∞": "inf", "→": "->", "←": "<-", "≥": ">=", "≤": "<=", "≠": "!=",
               "²": "^2", "³": "^3", "√": "sqrt", "×": "x", "−": "-", "–": "-", "—": "-", "…": "...",
               "ζ": "zeta"}


def ascii_words(text: str) -> str:
    """``text`` with each character of ``ASCII_WORDS`` spelled in ASCII."""
    for char, word in ASCII_WORDS.items():
        text = text.replace(char, word)
    return text


def _spelled(cell: Any) -> Any:
    return ascii_words(cell) if isinstance(cell, str) else cell


class _AsciiTables(RenderHook):
    """Spells every table's title, headers and cells (nested tables too) in ASCII words."""

    def process_renderables(self, renderables: list) -> list:
        for renderable in renderables:
            self._spell(renderable)
        return renderables

    def _spell(self, table: Any) -> None:
        if not isinstance(table, Table):
            return
        table.title = _spelled(table.title)
        for column in table.columns:
            column.header = _spelled(column.header)
            column._cells = [_spelled(cell) for cell in column._cells]     # noqa: SLF001 (rich keeps them here)
            for cell in column._cells:                                    # noqa: SLF001
                self._spell(cell)


def spell(console: Console, table: Any) -> Any:
    """``table`` spelled as ``console`` will print it: to measure it before it is printed
    (a width decided on the original text would not hold for the spelled one)."""
    for hook in getattr(console, "_render_hooks", []):
        if isinstance(hook, _AsciiTables):
            hook._spell(table)                                             # noqa: SLF001
    return table


def words(console: Console) -> Callable[[str], str]:
    """How ``console`` spells a cell's text (``ascii_words``, or as it is)."""
    return ascii_words if any(isinstance(h, _AsciiTables) for h in getattr(console, "_render_hooks", [])) \
        else (lambda text: text)


def _is_utf(stream: IO[str]) -> bool:
    encoding = (getattr(stream, "encoding", None) or "utf-8").lower().replace("_", "-")
    return encoding.startswith("utf")


DEFAULT_WIDTH = 160         # when stdout is not a terminal and COLUMNS is not set


def console_width(stream: IO[str], default: int = DEFAULT_WIDTH) -> int | None:
    """The terminal's width (None: rich asks the terminal); else COLUMNS, else ``default``."""
    if stream.isatty():
        return None
    columns = os.environ.get("COLUMNS", "")
    return int(columns) if columns.isdigit() and int(columns) > 0 else default


class _TrimmedLines:
    """A text stream that drops the blanks ending each line written to it.  rich pads a
    table's title and a wrapped line to the table's or the console's width; in a file, a
    diff or a golden test those blanks are noise.  Blanks at the end of a write wait for
    what follows them: only those before a newline (or at the end) are dropped."""

    def __init__(self, stream: IO[str]) -> None:
        self.stream = stream
        self._blanks = ""

    def write(self, text: str) -> int:
        whole = self._blanks + text
        lines = whole.split("\n")
        last = lines[-1].rstrip(" ")
        self._blanks = lines[-1][len(last):]
        self.stream.write("\n".join([line.rstrip(" ") for line in lines[:-1]] + [last]))
        return len(text)

    def __getattr__(self, name: str) -> Any:          # isatty, encoding, flush, fileno, ...
        return getattr(self.stream, name)


def table_console(stream: IO[str], width: int | None, **options: Any) -> Console:
    """A console on ``stream`` of ``width`` columns (None: the terminal's) for tables,
    spelling them in ASCII words where the stream cannot encode them, and with no blanks
    at the ends of its lines where the stream is not a terminal."""
    if not stream.isatty():
        stream = _TrimmedLines(stream)
    console = Console(file=stream, highlight=False, width=width, **options)
    if not _is_utf(stream):
        console.push_render_hook(_AsciiTables())
    return console


def column_extents(columns: list[tuple[str, bool]] | tuple[tuple[str, bool], ...],
                   rows: list[list[str]]) -> list[tuple[int, int]]:
    """(narrowest, natural) width of each column of a table, from its (header, wraps) and its
    rows of cells (rich markup): a wrapping column can go down to its longest word, a no-wrap
    one not below its widest line.  A table fits ``width`` without cutting a word where the
    narrowest widths, plus 3 per column and 1 for rich's borders and padding, do."""
    out = []
    for k, (header, wrap) in enumerate(columns):
        lines = [line for text in (header, *(row[k] for row in rows)) for line in Text.from_markup(text).plain.split("\n")]
        natural = max(cell_len(x) for x in lines)
        out.append((max(cell_len(w) for line in lines for w in line.split() or [""]) if wrap else natural, natural))
    return out


def print_bullets(console: Console, heading: str, items: list[str]) -> None:
    """``heading`` in bold, then one bullet per item with a hanging indent.

    rich pads every cell of a grid to its column's width, so each line is rendered here
    and its trailing blanks dropped: a bullet list ends its lines where its words end
    (a diff, a golden file or an editor that shows trailing spaces sees none)."""
    console.print(f"[bold]{heading}[/bold]")
    grid = Table.grid(padding=(0, 1))
    grid.add_column(no_wrap=True)
    grid.add_column(ratio=1)
    for item in items:
        grid.add_row("  •", item)
    segments: list[Segment] = []
    for line in console.render_lines(spell(console, grid), pad=False):
        segments.extend(_without_trailing_blanks(line))
        segments.append(Segment.line())
    console.print(Segments(segments), end="")


def _without_trailing_blanks(line: list[Segment]) -> list[Segment]:
    """One rendered line without the blanks at its end (the styles of what is left kept)."""
    out = list(line)
    while out and not out[-1].control and not out[-1].text.rstrip(" "):
        out.pop()
    if out and not out[-1].control:
        text, style, control = out[-1]
        out[-1] = Segment(text.rstrip(" "), style, control)
    return out
