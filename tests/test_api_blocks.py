"""``classify`` and ``analyze`` on arrays run in blocks (issue 27, section 3 item 11).

Used to: the array API classified a whole batch at once, with ~32 kB of temporaries a
point (the closed loop's margins): 40,000 points took 1.3 GB, 200,000 raised a raw
MemoryError under a 4 GB cap, while ``sweep_grid`` stayed at 245 MB.  Now both go through
``pipeline.blocks`` (the blocking the sweep engine uses) and join the blocks' results
(``stability.stacking``).  The block size is patched small here so that the batches, and
the tests, stay small; the results must be the unblocked ones, field by field.
"""

from __future__ import annotations

import dataclasses
import tracemalloc
from typing import Any

import numpy as np
import pytest

import vehstab
from vehstab import StateMotion, analyze, classify, load_config
from vehstab.pipeline import analysis
from vehstab.stability.results import BatchAnalysis


def _config(name: str) -> Any:
    return load_config(vehstab.example(name))


def _speeds(name: str, n: int, lo: float = 0.05, hi: float = 2.0) -> tuple[Any, Any]:
    cfg = _config(name)
    motion = next(m for m in cfg.motions if getattr(m, "speed", 0) != 0 or m.family != "axial")
    return cfg.vehicle, dataclasses.replace(motion, speed=np.linspace(lo, hi, n))


def _same(a: Any, b: Any, where: str = "batch") -> None:
    """Equal trees of result dataclasses: arrays exactly (NaN equal to NaN)."""
    if isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.shape == b.shape and a.dtype == b.dtype, where
        if a.dtype.kind in "fc":
            assert np.array_equal(a, b, equal_nan=True), where
        else:
            assert all(x == y or (x is None and y is None) for x, y in zip(a.ravel().tolist(), b.ravel().tolist())), where
    elif dataclasses.is_dataclass(a):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            _same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, dict):
        assert list(a) == list(b), where
        for key in a:
            _same(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{k}]")
    else:
        assert a == b, where


def _cases() -> dict[str, tuple[Any, Any]]:
    tri = _config("triaxial_intermediate")
    vehicle, motion = _speeds("triaxial_intermediate", 9)
    semiaxes = np.stack([np.linspace(0.9, 1.2, 5), np.full(5, 0.5), np.full(5, 0.3)], axis=-1)[:, None, :]
    state = StateMotion("spin", omega=np.stack([np.zeros(11), np.zeros(11), np.linspace(-1, 1, 11)], -1),
                        velocity=(0.0, 0.0, 0.0), gravity_direction=(0.0, 0.0, 1.0))
    from vehstab.sweep.grid import apply_parameters

    ap_vehicle, ap_motion = _speeds("remus100_autopilot", 1)
    gains = apply_parameters(ap_vehicle, dataclasses.replace(ap_motion, speed=1.0), {
        "control.gains.rudder.psi": np.linspace(0.0, 3.0, 4)[:, None],
        "hydrodynamics.fins.0.area": np.linspace(0.005, 0.03, 3)[None, :]})
    return {
        "ideal": (vehicle, motion),
        "batched gains and fins": gains,
        "dissipative, kinks": _speeds("remus100_finned", 23, -0.5, 2.0),
        "closed loop, margins": _speeds("remus100_autopilot", 23, 0.0, 3.0),
        "closed loop, shaping": _speeds("remus100_shaped", 13),
        "batched vehicle": (dataclasses.replace(tri.vehicle, semiaxes=semiaxes), motion),
        "state motion": (_config("top_heavy").vehicle, state),
    }


@pytest.mark.parametrize("case", list(_cases()))
def test_blocked_results_are_the_unblocked_ones(monkeypatch: pytest.MonkeyPatch, case: str) -> None:
    vehicle, motion = _cases()[case]
    whole = classify(vehicle, motion)
    monkeypatch.setattr(analysis, "CLASSIFY_BLOCK", 4)
    blocked = classify(vehicle, motion)
    assert blocked.batch_shape == whole.batch_shape and len(blocked) > 4
    _same(blocked.points, whole.points, "points")
    assert list(blocked.layers) == list(whole.layers)
    for name in whole.layers:
        _same(blocked.layers[name], whole.layers[name], name)
    _same(blocked.inputs, whole.inputs, "inputs")
    for i in range(len(whole)):
        assert blocked.error(i) == whole.error(i)


def _block_sizes(monkeypatch: pytest.MonkeyPatch, block: int) -> list[int]:
    """Patch the block size and record the size of every batch classified at once."""
    sizes: list[int] = []
    original = analysis._classify_block

    def spy(vehicle, motion, *args):
        batch = original(vehicle, motion, *args)
        sizes.append(len(batch))
        return batch

    monkeypatch.setattr(analysis, "CLASSIFY_BLOCK", block)
    monkeypatch.setattr(analysis, "_classify_block", spy)
    return sizes


@pytest.mark.slow
def test_classify_and_analyze_use_the_block_size(monkeypatch: pytest.MonkeyPatch) -> None:
    vehicle, motion = _speeds("remus100_autopilot", 50, 0.0, 3.0)
    whole = [r.to_dict() for r in analyze(vehicle, [motion])]
    sizes = _block_sizes(monkeypatch, 16)
    assert isinstance(classify(vehicle, motion), BatchAnalysis)
    assert sizes == [16, 16, 16, 2]
    sizes.clear()
    results = analyze(vehicle, [motion])
    assert sizes == [16, 16, 16, 2]
    assert [r.name for r in results[15:17]] == [f"{motion.name}[15]", f"{motion.name}[16]"]
    assert [r.to_dict() for r in results] == whole


def _peak(vehicle: Any, motion: Any) -> tuple[int, int]:
    """(peak, kept) bytes of a classify call: its peak, and what its result keeps."""
    tracemalloc.start()
    try:
        result = classify(vehicle, motion)
        kept, peak = tracemalloc.get_traced_memory()
        del result
        return peak, kept
    finally:
        tracemalloc.stop()


@pytest.mark.slow
def test_the_memory_of_a_batch_is_bounded_by_its_block(monkeypatch: pytest.MonkeyPatch) -> None:
    """The temporaries (~30 kB a point with a closed loop's margins) are a block's: eight
    times the points cost far less than eight times the peak memory.  (Unblocked the
    ratio was 8.0: the whole batch's temporaries at once.)"""
    # raising=False: before the blocks there was no CLASSIFY_BLOCK here, and the ratio was 6.9
    monkeypatch.setattr(analysis, "CLASSIFY_BLOCK", 64, raising=False)
    small = _peak(*_speeds("remus100_autopilot", 128, 0.1, 3.0))
    large = _peak(*_speeds("remus100_autopilot", 1024, 0.1, 3.0))
    # Beyond what the result keeps (its named closed-loop modes, ~7 kB a point), the
    # temporaries are about one block's whatever the batch: measured 1.5 times for 8 times the
    # points, and 7.9 times with the batch in one block (blocks of 128, 256 and 2048 points:
    # 1.4 and 8.0).
    temporaries = (small[0] - small[1], large[0] - large[1])
    assert temporaries[1] / temporaries[0] < 3.0, (small, large)
