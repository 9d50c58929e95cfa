"""Points that repeat are analysed once (``stability.eigensystem.distinct_rows``).

In a gain schedule (speed x heading gain) the bare vehicle of each speed repeats at every
gain, and so do the depth plane of the closed loop, its eigenvalues and its loop's margins.
``pipeline.analysis`` runs the open-loop layers (ideal, dissipative) at the distinct points
only; ``eigensystem`` decomposes a repeated block once and ``margins`` computes a repeated
loop's margins once.  Each point is on its own in every one of these, so every field of
every layer must be what the same batch gives with nothing shared, bit for bit, including
the points' failures and the dissipative layer's fin kinks (point-index lists).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import vehstab
from vehstab import classify, load_config
from vehstab.pipeline import analysis
from vehstab.stability import stacking
from vehstab.sweep.grid import apply_parameters

from test_api_blocks import _same


def _schedule(speeds: np.ndarray, gains: np.ndarray):
    """The shipped autopilot at speeds x rudder heading gains, flat: each speed's bare
    vehicle repeats len(gains) times."""
    cfg = load_config(vehstab.example("remus100_autopilot"))
    motion = next(m for m in cfg.motions if getattr(m, "speed", 0))
    speed, gain = (x.ravel() for x in np.meshgrid(speeds, gains, indexing="ij"))
    return apply_parameters(cfg.vehicle, dataclasses.replace(motion, speed=speed),
                            {"control.gains.rudder.psi": gain})


def _kinked_rise():
    """The rise of tests/test_fin_kinks.py (an elevator's lift -k |u| (w - x q) kinks at
    u = 0) under 64 kinetic shapings: one bare vehicle, with a kink term, at 64 points."""
    from test_fin_kinks import CONFIG, ELEVATOR

    cfg = vehstab.parse_config(CONFIG.replace("FINS", ELEVATOR) + "control:\n  shaping: {kinetic: [0.0, 0.001, 0.001]}\n")
    rise = next(m for m in cfg.motions if m.name == "rise")
    return apply_parameters(cfg.vehicle, rise, {"control.shaping.kinetic.1": np.linspace(0.0, 0.002, 64)})


CASES = {"schedule": (lambda: _schedule(np.array([-0.5, 0.0, 0.3, 1.0, 1.7]), np.linspace(0.2, 2.0, 16)), 80, 5),
         "kinked rise": (_kinked_rise, 64, 1)}


@pytest.mark.parametrize("fast", [False, True])
@pytest.mark.parametrize("case", list(CASES))
def test_repeated_points_are_analysed_once_and_the_same_bit_for_bit(monkeypatch: pytest.MonkeyPatch, case: str,
                                                                   fast: bool) -> None:
    build, n, distinct = CASES[case]
    vehicle, motion = build()
    from vehstab.stability.ideal import layer as ideal_layer
    from vehstab.stability.results import NONFINITE_RESULT_ERROR

    real = ideal_layer.analyse

    def failing(points, *args):
        """The ideal layer, failing the points of 1.7 m/s as the layer fails an overflowed
        one: the failure must reach every repeat (none in the rise, 2.2 m/s)."""
        result = real(points, *args)
        speed = np.linalg.norm(points.velocities[:, 3:], axis=1)
        points.fail((speed > 1.5) & (speed < 2.0), NONFINITE_RESULT_ERROR)
        return result

    monkeypatch.setattr(ideal_layer, "analyse", failing)
    shared_calls = []
    original = analysis._analyse_once

    def spy(layer, repeats, points, *args):
        shared_calls.append((layer.name, len(points), len(repeats[1][0])))
        return original(layer, repeats, points, *args)

    monkeypatch.setattr(analysis, "_analyse_once", spy)
    shared = classify(vehicle, motion, fast=fast)
    assert shared_calls == [("ideal", n, distinct), ("dissipative", n, distinct)]
    monkeypatch.setattr(analysis, "REPEATS_MIN", 10 ** 9)
    alone = classify(vehicle, motion, fast=fast)
    assert len(shared_calls) == 2                       # nothing shared the second time
    _same(shared.points, alone.points, "points")
    assert list(shared.layers) == list(alone.layers) == ["ideal", "dissipative", "closed_loop"]
    for name in alone.layers:
        _same(shared.layers[name], alone.layers[name], name)
    if case == "kinked rise" and not fast:
        ((_, _, where),) = shared.layers["dissipative"].kink_terms
        assert where.tolist() == list(range(n))                       # the one kink, at every repeat
    for i in range(len(alone)):
        assert shared.error(i) == alone.error(i)
    assert (np.count_nonzero(alone.points.error_code == NONFINITE_RESULT_ERROR) == (16 if case == "schedule" else 0))


def test_spread_gives_each_point_its_distinct_points_result() -> None:
    """Arrays by point, an index table kept with its list, a point-index list naming every
    repeat of the points it named, settings kept, unknown lists refused."""

    @dataclasses.dataclass
    class Result:
        value: np.ndarray
        conserved_set: np.ndarray
        conserved_names: list
        kink_terms: list
        table: str

    inverse = np.array([1, 0, 1, 2, 0])
    got = stacking.spread(Result(np.array([10.0, 20.0, 30.0]), np.array([0, -1, 1]), [("a",), ("b",)],
                                 [("fin", 0, np.array([0, 2]))], "t"), inverse)
    assert got.value.tolist() == [20.0, 10.0, 20.0, 30.0, 10.0]
    assert got.conserved_set.tolist() == [-1, 0, -1, 1, 0] and got.conserved_names == [("a",), ("b",)]
    ((what, k, where),) = got.kink_terms
    assert (what, k, where.tolist()) == ("fin", 0, [1, 3, 4]) and got.table == "t"
    assert stacking.spread(None, inverse) is None
    with pytest.raises(TypeError, match="list of unknown meaning"):
        stacking.spread({"rows": [1, 2]}, inverse)


def test_each_point_of_a_schedule_is_what_it_is_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    """Within a schedule's batch the depth plane is decomposed, its loop's margins computed and
    its rough crossings polished once per speed; a point classified alone shares nothing
    with anyone.  Its closed-loop verdict, growth rate, deciding mode and every margin of
    both loops are the batch's row, bit for bit."""
    from vehstab.pipeline.blocks import FlatBatch
    from vehstab.stability.closed_loop import margins

    polished = []
    real = margins.polish_crossings

    def counted(a, *args):
        polished.append(len(a))
        return real(a, *args)

    monkeypatch.setattr(margins, "polish_crossings", counted)
    vehicle, motion = _schedule(np.array([0.3, 1.0]), np.linspace(0.2, 2.0, 40))
    batch = classify(vehicle, motion, fast=True)
    assert polished and max(polished) <= 2                 # the rough depth loops: one per speed
    flat = FlatBatch.of(vehicle, motion)
    whole, stable = batch.layers["closed_loop"], 0
    for i in (0, 39, 40, 45, 58, 66, 79):
        alone = classify(flat.vehicle_at(slice(i, i + 1)), flat.motion_at(slice(i, i + 1)), fast=True)
        one = alone.layers["closed_loop"]
        assert one.verdict[0] == whole.verdict[i] and one.mode[0] == whole.mode[i]
        assert np.array_equal(one.growth_rate[:1], whole.growth_rate[i:i + 1])
        for loop, got in one.margins.items():
            row = whole.margins[loop]
            for name in ("gain_lower", "gain_upper", "phase_margin", "delay_margin", "disk_alpha"):
                mine = getattr(row, name)[i:i + 1]
                if got is None:                            # no stable loop alone: none in the batch's row
                    assert np.isnan(mine).all(), (i, loop, name)
                else:
                    stable += 1
                    assert np.array_equal(getattr(got, name), mine, equal_nan=True), (i, loop, name)
    assert stable >= 40                                    # both loops' margins at most of the points
