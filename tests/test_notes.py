"""The notes attached to verdicts say what is needed and what the vehicle has, in that order.

"needs m g l = 6.088 N m > 15.07 N m" read as a false statement; the notes now read
"needs m g l > 15.07 N m; it has 6.088 N m".  These tests check every note of every example
motion for the backwards form, and that each "needs ... > A; it has B" is a true account of
the closed-form condition (Leonard 1997, Theorems 1-3 as corrected in physics.md).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from vehstab.pipeline.analysis import analyze
from vehstab.config import load_config
from vehstab.physics.equilibria import AxialMotion
from vehstab.physics.mass_properties import mass_properties
from vehstab.physics.vehicle import Vehicle

CONFIGS = sorted((Path(__file__).resolve().parent.parent / "configs").glob("*.yaml"))
NUMBER = r"(-?[0-9.]+(?:e[-+]?[0-9]+)?)"
# "= 6.088 N m > 15.07 N m": an equation run into an inequality between two numbers.
BACKWARDS = re.compile(rf"= {NUMBER} [A-Za-z^0-9 ]*?[<>] {NUMBER}")
NEEDS = re.compile(rf"needs [^;]*?> (?:[^;]*= )?{NUMBER} ([^;]+?); it has {NUMBER} \2")


def _notes(config: Path) -> list[tuple[str, str]]:
    cfg = load_config(str(config))
    return [(r.name, note) for r in analyze(cfg.vehicle, cfg.motions) for note in r.notes]


@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.stem)
def test_no_note_reads_backwards(config: Path) -> None:
    for name, note in _notes(config):
        assert not BACKWARDS.search(note), f"{config.stem}/{name}: {note}"
        if "needs" in note and "it has" in note:
            match = NEEDS.search(note)
            assert match, f"{config.stem}/{name}: {note}"
            # The note explains a failed condition: what the vehicle has does not exceed the need.
            assert float(match.group(3)) <= float(match.group(1)), note


def test_theorem2_pitch_note_quotes_the_closed_form() -> None:
    """REMUS at 1 m/s along b1: needs m g l > (1/m1 - 1/m3) P1^2 with P1 = m1 U; has m g l."""
    vehicle = Vehicle(semiaxes=[0.8, 0.095, 0.095], fluid_density=1026, cg_offset=0.02)
    mp = mass_properties(vehicle)
    m1, _, m3 = (float(x) for x in mp.mass_diag)
    need = (1.0 / m1 - 1.0 / m3) * (m1 * 1.0) ** 2
    (result,) = analyze(vehicle, [AxialMotion("cruise", 0, 1.0)])
    note = next(n for n in result.notes if "pitch" in n)
    assert f"needs m g l > {need:.4g} N m; it has {float(mp.mgl):.4g} N m" in note
    assert float(mp.mgl) < need
