"""One boundary solve for the several outputs a test reads of it.

``share_solves`` memoises ``sweep.solve.solve`` on what decides its rows: the config and
motion (by their repr), the layer, the parameter, the interval, the second parameter's
values, the samples, rtol, margins and (with a second parameter) the block size.  Not on
``options`` and ``shown``, which only word its refusals: a test that shares a solve
asserts it ran.  The ``boundary`` command (or the API) still parses its arguments, loads
the config, picks the interval and writes its output each time, and a solve whose inputs
differ is computed afresh.  Each call gets a deep copy of the rows, so nothing a writer
might change is seen by the next output.
"""

from __future__ import annotations

import copy
import inspect

import pytest


def share_solves(monkeypatch: pytest.MonkeyPatch) -> list[bool]:
    """Install the memo for this test; the list records, per call, whether it was a repeat."""
    from vehstab.sweep import solve as solver

    real, memo, repeats = solver.solve, {}, []
    signature = inspect.signature(real)

    def solve(*args, **kwargs):
        call = signature.bind(*args, **kwargs)
        call.apply_defaults()
        given = dict(call.arguments)
        over_axis = given.pop("over_axis")
        given.pop("options"), given.pop("shown")
        if over_axis is None:
            given.pop("block_points")
        over = None if over_axis is None else (over_axis.name, tuple(over_axis.values.tolist()))
        key = (repr(given.pop("cfg")), repr(given.pop("motion")), given.pop("param").name, over,
               tuple(sorted(given.items())))
        repeats.append(key in memo)
        if key not in memo:
            memo[key] = real(*args, **kwargs)
        return copy.deepcopy(memo[key])

    monkeypatch.setattr(solver, "solve", solve)
    return repeats
