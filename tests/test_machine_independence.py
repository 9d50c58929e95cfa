"""The same answer on every machine, checked without switching BLAS kernels.

Another OpenBLAS kernel returns the same eigenvalues in another order, the same
eigenspaces through other bases (a degenerate eigenvalue's eigenvectors are any basis of
its eigenspace, each vector at any complex scale), and numbers that differ in the last
bits.  Each test here plays one of those differences against the product directly:

* eigenvalues permuted, with round-off on either side of zero: ``canonical_order``
  gives one list;
* eigenvectors rotated inside their eigenspaces and rescaled: the modes (order, labels,
  energy signs, shapes) are unchanged;
* inputs moved by a few ulps: the whole analysis document is unchanged at the accuracy
  of ``tests/comparison.py``, and the energy-Casimir multipliers (which the optimiser
  used to leave wherever it stopped, 1e-8 apart between kernels) to 1e-12.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from comparison import assert_document_close
from vehstab.config import load_config
from vehstab.output.json_out import analysis_document, dumps
from vehstab.physics.mass_properties import mass_properties
from vehstab.pipeline.analysis import analyze, classify
from vehstab.report.result import vehicle_dict
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.modes import modes as modes_module
from vehstab.stability.modes.mechanism import problem_at
from vehstab.stability.spectrum import canonical_order

ROOT = Path(__file__).resolve().parent.parent

# The example motions whose spectra have a repeated nonzero eigenvalue (a two-dimensional
# eigenspace, any basis of which LAPACK may return): the two tilts of an axisymmetric body.
DEGENERATE = [("oblate_coincident", "broadside"), ("prolate_coincident", "no-spin"),
              ("rising_spinning", "rise-slow"), ("rising_spinning", "rise-fast"),
              # circular modes (energy shared equally by two DOFs), whose phase was an argmax tie
              ("oblate_coincident", "broadside-spinning"), ("rising_spinning", "rise-fast-fast-spin")]


def test_canonical_order_ignores_lapack_order_and_round_off() -> None:
    rng = np.random.default_rng(1)
    exact = np.array([2.0, -2.0, 0.5 + 3j, 0.5 - 3j, -0.5 + 3j, -0.5 - 3j, 7j, -7j, 1j, -1j])
    reference = canonical_order(exact[None])[0]
    assert reference.tolist() == [2.0, 0.5 + 3j, 0.5 - 3j, 7j, 1j, -1j, -7j, -0.5 + 3j, -0.5 - 3j, -2.0]
    for _ in range(50):
        jitter = 1e-15 * (rng.standard_normal(exact.shape) + 1j * rng.standard_normal(exact.shape))
        noisy = (exact + jitter)[rng.permutation(exact.size)]
        np.testing.assert_allclose(canonical_order(noisy[None])[0], reference, rtol=0, atol=1e-14)


def test_canonical_order_keeps_nan_padding_last() -> None:
    got = canonical_order(np.array([[np.nan, 1j, 3.0, -1j]]))[0]
    assert got[:3].tolist() == [3.0, 1j, -1j] and np.isnan(got[3])


def _modes(config: str, motion: str, transform=None) -> list[dict]:
    """The mode dicts of one example motion; ``transform(w, y)`` replaces what LAPACK's
    eig returns to the mode finder."""
    cfg = load_config(ROOT / "configs" / f"{config}.yaml")
    batch = classify(cfg.vehicle, next(m for m in cfg.motions if m.name == motion))
    problem = problem_at(batch, 0)
    eig = np.linalg.eig
    if transform is not None:
        modes_module.np.linalg.eig = lambda m: transform(*eig(m))
    try:
        found, _ = modes_module.find_modes(problem, float(batch.ideal.growth_tol[0]))
    finally:
        modes_module.np.linalg.eig = eig
    return json.loads(json.dumps([modes_module.mode_dict(problem, m) for m in found]))


def _another_basis(seed: int):
    """What another kernel may return: every eigenspace through another basis (a random
    unitary mix of the vectors of each repeated eigenvalue), every vector at another
    complex scale, all in another order."""
    rng = np.random.default_rng(seed)

    def transform(w: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        y = y.astype(complex)
        scale = max(float(np.max(np.abs(w))), 1e-300)
        done = np.zeros(len(w), bool)
        for i in range(len(w)):
            members = np.flatnonzero(~done & (np.abs(w - w[i]) <= 1e-9 * scale))
            done[members] = True
            if len(members) > 1:
                z = rng.standard_normal((len(members),) * 2) + 1j * rng.standard_normal((len(members),) * 2)
                q, _ = np.linalg.qr(z)
                y[:, members] = y[:, members] @ q
        y = y * (rng.uniform(0.5, 2.0, len(w)) * np.exp(2j * np.pi * rng.uniform(size=len(w))))
        order = rng.permutation(len(w))
        return w[order], y[:, order]
    return transform


@pytest.mark.parametrize("config,motion", DEGENERATE, ids=lambda x: x)
def test_modes_do_not_depend_on_the_eigenvector_basis(config: str, motion: str) -> None:
    reference = _modes(config, motion)
    assert reference, "the motion has modes to compare"
    for seed in range(3):
        assert_document_close(_modes(config, motion, _another_basis(seed)), reference, f"{config}/{motion}")


def _document(path: Path, ulps: int = 0) -> dict:
    """The analysis document of an example config, with the vehicle's semiaxes and every
    motion's speed moved by ``ulps`` units in the last place."""
    cfg = load_config(path)
    vehicle, motions = cfg.vehicle, cfg.motions
    if ulps:
        step = lambda x: float(x + ulps * np.spacing(x))                 # noqa: E731
        vehicle = dataclasses.replace(vehicle, semiaxes=tuple(step(a) for a in vehicle.semiaxes))
        motions = [dataclasses.replace(m, speed=step(m.speed)) if getattr(m, "speed", 0.0) else m for m in motions]
    tol = Tolerances()
    results = analyze(vehicle, motions, tol)
    doc = analysis_document(vehicle_dict(vehicle, mass_properties(vehicle)), results, tol.to_dict(), cfg.notes,
                            cfg.source)
    return json.loads(dumps(doc))


@pytest.mark.parametrize("stem", ["oblate_coincident", "prolate_coincident", "rising_spinning", "remus100",
                                  "remus100_autopilot"])
def test_a_few_ulps_change_nothing(stem: str) -> None:
    path = ROOT / "configs" / f"{stem}.yaml"
    reference = _document(path)
    for ulps in (-3, 2):
        moved = _document(path, ulps)
        # The vehicle block echoes the moved inputs; the results are what must not move.
        assert_document_close(moved["results"], reference["results"], f"{stem} ({ulps:+d} ulps)")


def test_free_multipliers_are_canonical() -> None:
    """The prolate spin motions have a free multiplier (P.Gamma and |P|^2 are dependent
    on the axis): the reported one is the well-conditioned maximiser, not where a search
    stopped, so a few ulps of input move it by round-off only."""
    path = ROOT / "configs" / "prolate_coincident.yaml"
    reference = _document(path)["results"]
    moved = _document(path, 3)["results"]
    checked = 0
    for a, b in zip(moved, reference):
        ec_a, ec_b = a["energy_casimir"], b["energy_casimir"]
        if ec_b["free_multipliers"] and not ec_b["multiplier_limit"]:
            np.testing.assert_allclose(ec_a["multipliers"], ec_b["multipliers"], rtol=1e-12,
                                       atol=1e-12 * max(map(abs, ec_b["multipliers"])))
            checked += 1
    assert checked >= 2
