"""The output files of a command, checked before any work is done.

Every command that writes a file (``sweep``, ``simulate``, ``boundary``, ``linearize``)
passes all its output paths here; ``tests/test_hostile_io.py`` finds every ``--output``
and ``--plot`` option of the CLI and checks that each is refused onto the config.

``check_outputs`` refuses, with exit 2 and the user's own path in the message:

* an output that is the input config (``-o`` onto the config would overwrite it), or the
  same file as another output (``-o x.png --plot x.png``), symlinks and hard links
  included;
* an output that cannot be written (``output.atomic.check_writable``): a directory, a
  missing directory or one under a regular file, a read-only file, a directory where no
  file can be created.

What cannot be known before (a disk that fills up during the run) is reported when it
happens, as the same kind of error (``output.atomic``).
"""

from __future__ import annotations

import os
from typing import Mapping, Optional

from vehstab.errors import ConfigError
from vehstab.output.atomic import check_writable, resolve


def _same_file(a: str, b: str) -> bool:
    if resolve(a) == resolve(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _regular_or_new(path: str) -> bool:
    """A file that an output would replace or create (not /dev/null or a FIFO)."""
    target = resolve(path)
    return not os.path.exists(target) or os.path.isfile(target)


def check_outputs(config: str, outputs: Mapping[str, Optional[str]]) -> None:
    """Check the outputs ``{option: path}`` (None or ``-``: none, or stdout) of a command
    whose input config is ``config`` (``-``: stdin)."""
    given = [(option, path) for option, path in outputs.items() if path not in (None, "-")]
    for k, (option, path) in enumerate(given):
        if not _regular_or_new(path):
            continue
        if config != "-" and os.path.exists(config) and _same_file(path, config):
            raise ConfigError(f"{option} {path!r}: is the input config {config!r}, which writing would destroy; "
                              "expected another file name")
        for other_option, other in given[:k]:
            if _regular_or_new(other) and _same_file(path, other):
                raise ConfigError(f"{option} {path!r}: is the same file as {other_option} {other!r}, so one "
                                  "would overwrite the other; expected two different file names")
        check_writable(path, option)
