"""``vehstab robust``: verdict probabilities, the worst case and the sensitivities of one motion.

1. Samples: ``SobolPoints`` of the box through the sweep engine (in process or on Dask),
   streamed chunk by chunk; each sample's verdict and growth rate (and, with a controller,
   each loop's margins) of the chosen layer are kept (about 9 bytes a sample, plus 24 a
   loop), nothing else.
2. Probabilities: the share of each verdict with its 95 % Clopper-Pearson interval
   (``scipy.stats.binomtest``).  Scrambled Sobol points are not independent draws; the
   interval is the one independent draws would have (docs/robust.md says so).
3. Worst case: the compass search (``robust.search``) from the worst samples; the best point
   is re-analysed with the general (not the fast) path, so that the reported numbers are
   ``analyze``'s at that parameter vector.
4. Sensitivities and the tornado at the nominal point (``robust.sensitivity``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.pipeline import analysis
from vehstab.robust.sampling import DEFAULT_SEED, SobolPoints
from vehstab.robust.search import DEFAULT_STARTS, SearchResult, local_search
from vehstab.robust.sensitivity import Sensitivity, TornadoBar, growth_sensitivity, margin_sensitivity, tornado
from vehstab.robust.spec import UncertaintyBox
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.protocol import Layer
from vehstab.stability.verdicts import ERROR_CODE, Verdict
from vehstab.sweep.engine import DEFAULT_CHUNK_SIZE, EmbeddedEngine, chunk_bounds
from vehstab.sweep.grid import apply_parameters

Array = NDArray[np.float64]
CONFIDENCE = 0.95
STABLE = {Verdict.ASYMPTOTICALLY_STABLE, Verdict.LYAPUNOV_STABLE, Verdict.SPECTRALLY_STABLE}
MARGIN_KINDS = ("gain_margin_lower", "gain_margin_upper", "phase_margin", "disk_margin")


def proportion_interval(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The two-sided Clopper-Pearson interval of k successes in n independent trials."""
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence, method="exact")
    return float(ci.low), float(ci.high)


def lower_bound(k: int, n: int, confidence: float = CONFIDENCE) -> float:
    """The one-sided lower Clopper-Pearson bound (k = n: (1 - confidence)^(1/n))."""
    from scipy.stats import binomtest

    return float(binomtest(k, n, alternative="greater").proportion_ci(confidence, method="exact").low)


def loop_names(vehicle: Any, layer: Layer) -> list[str]:
    if layer.name != "closed_loop":
        return []
    control = vehicle.control
    return [control.actuators[a].name for a in control.controlled]


@dataclass
class Samples:
    """Per-sample verdict codes and growth rates (1/s) of the layer, and margin columns."""

    codes: NDArray[np.int8]
    growth: Array
    margins: dict[str, Array]
    first_error: str | None = None


def run_samples(points: SobolPoints, layer: Layer, tol: Tolerances, engine: Any = None,
                chunk_size: int = DEFAULT_CHUNK_SIZE, advance: Callable[[int], None] | None = None) -> Samples:
    """Every sample through ``engine`` (the embedded one by default), in chunks."""
    n = points.size
    columns = [f"{name}_{kind}" for name in loop_names(points.vehicle, layer) for kind in MARGIN_KINDS]
    out = Samples(np.full(n, ERROR_CODE, np.int8), np.full(n, np.nan), {c: np.full(n, np.nan) for c in columns})
    engine = engine or EmbeddedEngine()
    for chunk in engine.run(points, tol, chunk_bounds(n, chunk_size)):
        out.codes[chunk.start:chunk.stop] = chunk.columns[layer.verdict_column]
        out.growth[chunk.start:chunk.stop] = chunk.columns[layer.growth_column]
        for c in columns:
            out.margins[c][chunk.start:chunk.stop] = chunk.columns[c]
        if chunk.errors and out.first_error is None:
            k = min(chunk.errors)
            out.first_error = f"sample {chunk.start + k}: {chunk.errors[k]}"
        if advance is not None:
            advance(len(chunk))
    return out


def gain_margin_db(lower: Array, upper: Array) -> Array:
    """The smaller of the two gain margins in dB: min(20 log10 upper, -20 log10 lower)."""
    with np.errstate(all="ignore"):
        up = np.where(upper > 0, 20 * np.log10(upper), np.nan)
        down = np.where(lower > 0, -20 * np.log10(lower), np.nan)
    return np.fmin(up, down)


def margin_values(columns: dict[str, Array], name: str) -> dict[str, Array]:
    """Loop ``name``'s smaller gain margin (dB), its phase margin (deg) and its balanced disk
    margin alpha from margin columns."""
    return {"gain_margin_db": gain_margin_db(columns[f"{name}_gain_margin_lower"], columns[f"{name}_gain_margin_upper"]),
            "phase_margin_deg": np.asarray(columns[f"{name}_phase_margin"], dtype=float),
            "disk_margin": np.asarray(columns[f"{name}_disk_margin"], dtype=float)}


def search_margins(vehicle: Any, motion: Any, box: UncertaintyBox, layer: Layer, tol: Tolerances,
                   points: SobolPoints, samples: Samples) -> dict[tuple[str, str], PointAnalysis]:
    """For each loop and margin, the compass search for the smallest value from the samples
    where it is smallest (``robust.search``, maximising minus the margin), re-analysed."""
    targets, vectors = [], []
    for name in loop_names(vehicle, layer):
        for key, values in margin_values(samples.margins, name).items():
            score = np.where(np.isfinite(values), -values, -np.inf)
            if not np.isfinite(score).any():
                continue
            order = np.lexsort((np.arange(len(score)), -score))[:DEFAULT_STARTS]
            order = order[np.isfinite(score[order])]
            start = np.array([box.from_unit(points.unit_at(int(i), int(i) + 1))[0] for i in order])
            span = np.where(box.upper > box.lower, box.upper - box.lower, 1.0)

            def objective(chunk: Any, name: str = name, key: str = key) -> Array:
                v = margin_values(chunk.columns, name)[key]
                return np.where(np.isfinite(v), -v, -np.inf)
            found = local_search(vehicle, motion, box, layer, tol, np.clip((start - box.lower) / span, 0, 1),
                                 score[order], objective)
            targets.append((name, key))
            vectors.append(found.values)
    if not vectors:
        return {}
    return dict(zip(targets, reanalyse(vehicle, motion, box, np.array(vectors), layer)))


@dataclass
class PointAnalysis:
    """One parameter vector re-analysed with the general path: the layer's verdict, growth
    rate (1/s) and, per loop, gain margins (factors and dB), phase margin (deg) and the disk
    margin alpha."""

    values: dict[str, float]
    verdict: str | None
    growth: float
    error: str | None
    loops: dict[str, dict[str, float]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"parameters": self.values, "verdict": self.verdict, "growth_rate": self.growth,
                "error": self.error, "loops": self.loops}


def reanalyse(vehicle: Any, motion: Any, box: UncertaintyBox, values: Array, layer: Layer) -> list[PointAnalysis]:
    """``analyze``'s numbers at each parameter vector of ``values`` (k, d), in one batch of the
    general path (not the fast one)."""
    values = np.atleast_2d(values)
    v, m = apply_parameters(vehicle, motion, {n: values[:, j] for j, n in enumerate(box.names)})
    with np.errstate(all="ignore"):
        batch = analysis.classify(v, m)
    result = batch.layers[layer.name]
    out = []
    for i in range(len(values)):
        code = int(result.verdict[i])
        loops = {}
        for name in loop_names(vehicle, layer):
            lm = result.margins.get(name)
            if lm is None:
                continue
            lo, up = float(lm.gain_lower[i]), float(lm.gain_upper[i])
            loops[name] = {"gain_margin_lower": lo, "gain_margin_upper": up,
                           "gain_margin_db": float(gain_margin_db(np.array([lo]), np.array([up]))[0]),
                           "phase_margin_deg": float(lm.phase_margin[i]), "disk_margin": float(lm.disk_alpha[i])}
        verdict = None if code == ERROR_CODE else layer.table.verdict(code).value
        out.append(PointAnalysis({n: float(x) for n, x in zip(box.names, values[i])}, verdict,
                                 float(result.growth_rate[i]), batch.error(i), loops))
    return out


@dataclass
class RobustResult:
    """Everything ``vehstab robust`` reports (``to_dict`` is the one source of every writer)."""

    equilibrium: str
    layer: str
    box: UncertaintyBox
    samples: Samples
    seed: int
    requested: int
    nominal: PointAnalysis
    worst: PointAnalysis
    worst_sample: PointAnalysis
    search: SearchResult
    sensitivity: Sensitivity
    margin_sensitivity: dict[str, Array]
    bars: list[TornadoBar]
    words: dict[int, str]
    loops: list[str]
    margin_search: dict[tuple[str, str], PointAnalysis] = field(default_factory=dict)
    margin_exact: dict[str, Array] = field(default_factory=dict)

    @property
    def count(self) -> int:
        return len(self.samples.codes)

    def tally(self) -> dict[str, dict[str, Any]]:
        out = {}
        for code, word in [*sorted(self.words.items(), reverse=True), (ERROR_CODE, "error")]:
            k = int(np.count_nonzero(self.samples.codes == code))
            lo, hi = proportion_interval(k, self.count)
            out[word] = {"count": k, "probability": k / self.count, "interval": [lo, hi]}
        return out

    @property
    def stable_count(self) -> int:
        codes = [c for c, w in self.words.items() if Verdict(w) in STABLE]
        return int(np.count_nonzero(np.isin(self.samples.codes, codes)))

    @property
    def unstable_count(self) -> int:
        return int(np.count_nonzero(self.samples.codes == Verdict.UNSTABLE.code))

    @property
    def counterexample(self) -> bool:
        return self.worst.verdict == Verdict.UNSTABLE.value or self.unstable_count > 0

    def sentence(self) -> str:
        n, starts = self.count, DEFAULT_STARTS
        if self.counterexample:
            where = ", ".join(f"{k} = {v:.6g}" for k, v in self.worst.values.items())
            return (f"counterexample: {self.worst.verdict} at {where} (growth rate {self.worst.growth:.4g} 1/s, "
                    f"re-analysed); {self.unstable_count:,} of {n:,} samples unstable")
        failed = int(np.count_nonzero(self.samples.codes == ERROR_CODE))
        inconclusive = n - self.stable_count - failed
        why = f" (the first: {self.samples.first_error})" if failed and self.samples.first_error else ""
        if self.stable_count == 0:
            return (f"no verdict of stability: of {n:,} samples, {inconclusive:,} inconclusive and {failed:,} failed"
                    f"{why}; no unstable one found")
        p = lower_bound(self.stable_count, n)
        rest = "".join([f"; {inconclusive:,} samples inconclusive" if inconclusive else "",
                        f"; {failed:,} samples failed{why}" if failed else ""])
        return (f"no instability found in {n:,} samples and a local search from the {starts} worst; P(stable) >= "
                f"{p:.4f} at 95 % (one-sided Clopper-Pearson, as if the samples were independent){rest}. "
                "Evidence, not a proof.")

    def worst_margins(self) -> dict[str, dict[str, Any]]:
        """Per loop: the smallest gain margin (dB), phase margin (deg) and disk margin over the samples,
        and where the search from the smallest ones ended, re-analysed."""
        out: dict[str, dict[str, Any]] = {}
        for name in self.loops:
            entry: dict[str, Any] = {}
            for key, values in margin_values(self.samples.margins, name).items():
                ok = np.isfinite(values)
                i = int(np.flatnonzero(ok)[np.argmin(values[ok])]) if ok.any() else None
                found = self.margin_search.get((name, key))
                entry[key] = {"value": None if i is None else float(values[i]), "sample": i,
                              "search": None if found is None else {**found.to_dict(),
                                                                    "value": found.loops.get(name, {}).get(key)}}
            out[name] = entry
        return out

    def to_dict(self) -> dict[str, Any]:
        from vehstab.report.numbers import finite_or_none

        sens = self.sensitivity
        ranges = {e.name: e.high - e.low for e in self.box.entries}
        rows = [{"parameter": name, "derivative": float(sens.growth[k]), "step": float(sens.steps[k]),
                 "range_effect": float(sens.growth[k] * ranges[name]),
                 "margins": {c: float(v[k]) for c, v in self.margin_exact.items()},
                 "margins_fd": {c: float(v[k]) for c, v in self.margin_sensitivity.items()}}
                for k, name in enumerate(self.box.names)]
        return finite_or_none({
            "schema_version": 1, "equilibrium": self.equilibrium, "layer": self.layer,
            "uncertain": [e.to_dict() for e in self.box.entries],
            "samples": {"count": self.count, "requested": self.requested, "seed": self.seed, "method": "scrambled Sobol",
                        "interval": "Clopper-Pearson 95 %, as for independent samples"},
            "probabilities": self.tally(),
            "nominal": self.nominal.to_dict(),
            "worst_sample": self.worst_sample.to_dict(),
            "worst_case": {**self.worst.to_dict(), "search": {
                "evaluations": self.search.evaluations, "rounds": self.search.rounds, "starts": DEFAULT_STARTS,
                "start_growth_rate": self.search.start_growth}},
            "worst_margins": self.worst_margins(),
            "sensitivities": {"eigenvalue": [sens.eigenvalue.real, sens.eigenvalue.imag], "not_differentiated": sens.why,
                              "method": "left/right eigenvectors, dA/dp by central difference", "parameters": rows},
            "tornado": [{"parameter": b.name, "low": b.low, "high": b.high, "growth_rate_low": b.growth_low,
                         "growth_rate_high": b.growth_high, "verdict_low": self.words.get(b.verdict_low),
                         "verdict_high": self.words.get(b.verdict_high), "swing": b.swing} for b in self.bars],
            "counterexample": self.counterexample,
            "outcome": self.sentence(),
        })


def robust_analysis(vehicle: Any, motion: Any, box: UncertaintyBox, layer: Layer, count: int,
                    seed: int = DEFAULT_SEED, engine: Any = None, chunk_size: int = DEFAULT_CHUNK_SIZE,
                    requested: int | None = None, advance: Callable[[int], None] | None = None) -> RobustResult:
    """The whole robust analysis of ``motion`` over ``box`` (module docstring); ``count``
    samples (a power of two: ``sampling.sample_count``)."""
    tol = Tolerances()
    points = SobolPoints(vehicle, motion, box, count, seed)
    samples = run_samples(points, layer, tol, engine, chunk_size, advance)
    g = np.where(np.isfinite(samples.growth), samples.growth, -np.inf)
    k = min(DEFAULT_STARTS, count)
    order = np.lexsort((np.arange(count), -g))[:k]           # worst first; equal rates by index
    start_values = np.array([points.box.from_unit(points.unit_at(int(i), int(i) + 1))[0] for i in order])
    span = np.where(box.upper > box.lower, box.upper - box.lower, 1.0)
    starts = np.clip((start_values - box.lower) / span, 0.0, 1.0)
    search = local_search(vehicle, motion, box, layer, tol, starts, g[order])
    worst, worst_sample, nominal = reanalyse(vehicle, motion, box, np.array([search.values, start_values[0],
                                                                             box.nominal]), layer)
    if search.growth <= g[order[0]]:                           # the search found nothing worse
        worst = worst_sample
    sens = growth_sensitivity(vehicle, motion, box, layer)
    loops = loop_names(vehicle, layer)
    columns = [f"{name}_{kind}" for name in loops for kind in MARGIN_KINDS]
    margins = margin_sensitivity(vehicle, motion, box, columns, tol)
    bars = tornado(vehicle, motion, box, layer, tol)
    found = search_margins(vehicle, motion, box, layer, tol, points, samples)
    exact = {}
    if loops:
        from vehstab.errors import ModelError
        from vehstab.robust.margin_sensitivity import margin_derivatives

        try:
            exact = margin_derivatives(vehicle, motion, box, sens.steps)
        except ModelError:              # no linear model at the nominal point: the FD columns stand alone
            exact = {}
    return RobustResult(motion.name, layer.name, box, samples, seed, requested or count, nominal, worst,
                        worst_sample, search, sens, margins, bars, layer.table.words, loops, found, exact)
