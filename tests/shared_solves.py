"""One boundary solve for the several outputs a test reads of it.

``share_solves`` memoises ``sweep.solve.solve`` on everything it is given (the config and
motion by their repr): the ``boundary`` command still parses its arguments, loads the
config, picks the interval and writes its format each time, and a solve whose inputs
differ is computed afresh.  Each call gets a deep copy of the rows, so nothing a writer
might change is seen by the next output.
"""

from __future__ import annotations

import copy

import pytest


def share_solves(monkeypatch: pytest.MonkeyPatch) -> list[bool]:
    """Install the memo for this test; the list records, per call, whether it was a repeat."""
    from vehstab.sweep import solve as solver

    real, memo, repeats = solver.solve, {}, []

    def solve(cfg, motion, layer, param, lo, hi, over_axis, *args, **kwargs):
        over = None if over_axis is None else (over_axis.name, tuple(over_axis.values.tolist()))
        key = (repr(cfg), repr(motion), layer, param.name, lo, hi, over, args, tuple(sorted(kwargs.items())))
        repeats.append(key in memo)
        if key not in memo:
            memo[key] = real(cfg, motion, layer, param, lo, hi, over_axis, *args, **kwargs)
        return copy.deepcopy(memo[key])

    monkeypatch.setattr(solver, "solve", solve)
    return repeats
