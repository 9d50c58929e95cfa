"""Settings every test shares."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _no_inherited_columns(monkeypatch: pytest.MonkeyPatch) -> None:
    """pytest-xdist's workers run with COLUMNS=80 in their environment, a serial run with
    whatever the shell has: the tables honour COLUMNS, so each test starts without it and a
    test that needs a width sets it (the snapshot cases set theirs)."""
    monkeypatch.delenv("COLUMNS", raising=False)
