"""The typed results every verdict layer returns, and the batch that holds them.

* ``Points``: the steady motions of a batch (mass properties, states, model, residual,
  orbit dimension) and why a point has no verdict (``error_code``, an index into
  ``ERRORS``, ``ERROR_LABELS`` and, where a fix is known, ``ERROR_FIXES``);
* ``Spectrum``: one layer's eigenvalues, growth rate and its tolerance, structural zeros;
* ``LayerResult``: one layer's verdict codes (in its ``DecisionTable``), its spectrum and
  its closed-form check (``closed_form.ClosedFormResult``); each layer extends it with what
  only it computes (the ideal layer's certificate, the forced system's thrust, ...);
* ``BatchAnalysis``: the points and one result per layer, keyed by the layer's name.

Everything is a flat array over N points (SI units), so that a chunk of a sweep stays
array operations; ``batch_shape`` is the shape the caller's inputs broadcast to.  For a
caller, ``BatchAnalysis`` gives the results shaped to that batch (``verdicts``, ``values``,
``errors``), as an ``xarray.Dataset`` (``to_xarray``) or a ``pandas.DataFrame``
(``to_dataframe``); xarray and pandas are optional and imported only there.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from vehstab.errors import optional_import
from vehstab.physics import dynamics
from vehstab.physics.mass_properties import MassProperties
from vehstab.physics.scaling import froude_time, state_scales
from vehstab.stability.closed_form import ClosedFormResult
from vehstab.stability.spectrum import canonical_order
from vehstab.stability.verdicts import VERDICT_BY_CODE, DecisionTable, Verdict, flag_attrs

Array = NDArray[np.float64]

ERRORS = ("non-finite mass properties (check the magnitudes of the inputs)",
          "non-finite linearisation or spectrum",
          "the state is not a relative equilibrium",
          "no relative equilibrium of this family at these parameters",
          "non-physical: kinetic energy not positive definite: (m l)^2 >= I1 m2 or I2 m1, i.e. the body "
          "inertia about the CB is too small for this CG offset; fix: an explicit inertia that includes m l^2 "
          "about b1 and b2",
          "non-physical: kinetic energy not positive definite: the generalized inertia [[J, D], [D^T, M]] with "
          "these added-mass coefficients has an eigenvalue <= 0 (a coupling too large for the inertias it "
          "couples, a coefficient of the wrong sign, or a CG offset the body inertia cannot carry)")
NONFINITE_INPUT_ERROR, NONFINITE_RESULT_ERROR, RESIDUAL_ERROR, INFEASIBLE_ERROR, NONPHYSICAL_ERROR = 0, 1, 2, 3, 4
NONPHYSICAL_ADDED_MASS_ERROR = 5
# What a failed point is, in a few words, where a verdict would stand (boundary's
# "below -> above", map legends); and what fixes it, where that is known.
ERROR_LABELS = ("non-finite mass properties", "computation failed", "no equilibrium", "no equilibrium",
                "non-physical: kinetic energy not positive definite",
                "non-physical: kinetic energy not positive definite with these added-mass coefficients")
ERROR_FIXES = {NONPHYSICAL_ERROR: "an explicit inertia that includes m l^2 about b1 and b2 (inertia: uniform is "
                                  "the ellipsoid's own inertia about the CB, which does not grow with the CG offset)",
               NONPHYSICAL_ADDED_MASS_ERROR: "added-mass couplings smaller than the inertias they couple, and "
                                             "diagonal coefficients of the physical (negative) sign"}
# Which failure a point reports when several apply: the most basic one (a non-physical
# inertia before a non-finite input, before no equilibrium, ...).
_PRIORITY = {RESIDUAL_ERROR: 0, NONFINITE_RESULT_ERROR: 1, INFEASIBLE_ERROR: 2, NONFINITE_INPUT_ERROR: 3,
             NONPHYSICAL_ERROR: 4, NONPHYSICAL_ADDED_MASS_ERROR: 4}
INPUT_ERRORS = (NONFINITE_INPUT_ERROR, RESIDUAL_ERROR, INFEASIBLE_ERROR, NONPHYSICAL_ERROR,
                NONPHYSICAL_ADDED_MASS_ERROR)
_NOT_IDENTIFIER = re.compile(r"[^A-Za-z0-9_]+")
_EQUATIONS = ("Pi_dot = Pi x Omega + P x v - m g l Gamma x e3", "P_dot = P x Omega", "Gamma_dot = Gamma x Omega")


def dimension_name(parameter: str) -> str:
    """The xarray/netCDF dimension (and coordinate) name of a parameter: its path with each
    run of characters other than letters, digits and ``_`` as one ``_``, none at the end
    (``semiaxes.0`` -> ``semiaxes_0``, ``control.gains.rudder.psi`` ->
    ``control_gains_rudder_psi``, ``hydrodynamics.derivatives.X_u|u|`` ->
    ``hydrodynamics_derivatives_X_u_u``).  A Python identifier, so ``ds.sel(semiaxes_0=1.0)``
    and ``ds.semiaxes_0`` work; the path itself is the coordinate's ``parameter`` attribute.
    ``vehstab sweep``'s netCDF file and ``BatchAnalysis.to_xarray`` both name by it."""
    name = _NOT_IDENTIFIER.sub("_", parameter).rstrip("_")
    return name if name.isidentifier() else f"p_{name}"


@dataclass
class Points:
    """The steady motions of a batch of N points.

    ``state`` is (N, 9) (Gamma unused in 6-D), ``model_dim`` 6 (kirchhoff-6, l = 0) or 9
    (leonard-9); ``residual`` the scaled |mu_dot| at the built state; ``orbit_dim`` the
    coadjoint orbit's dimension; ``error_code`` indexes ``ERRORS`` (-1: no error), and
    ``infeasible`` is the family's message for points it could not build.

    ``velocities`` (N, 6) are (Omega, v) in rad/s and m/s: the motion's own where the family
    knows them (``exact_velocities``), else rebuilt from the state through the inverse
    inertia (with its round-off).
    """

    mp: MassProperties
    state: Array
    model_dim: NDArray[np.int64]
    residual: Array
    orbit_dim: NDArray[np.int64]
    error_code: NDArray[np.int64]
    infeasible: str
    residual_rtol: float
    batch_shape: tuple[int, ...] = ()
    velocities: Array | None = None
    exact_velocities: NDArray[np.bool_] | None = None

    def __len__(self) -> int:
        return self.state.shape[0]

    def take(self, index: NDArray[np.intp]) -> "Points":
        """The points ``index`` (integer indices) as a flat batch of their own (copies)."""
        return Points(self.mp.take(index), self.state[index], self.model_dim[index], self.residual[index],
                      self.orbit_dim[index], self.error_code[index], self.infeasible, self.residual_rtol,
                      (len(index),), None if self.velocities is None else self.velocities[index],
                      None if self.exact_velocities is None else self.exact_velocities[index])

    @property
    def ok(self) -> NDArray[np.bool_]:
        """The points that have no error (so far)."""
        return self.error_code < 0

    def fail(self, mask: NDArray[np.bool_], code: int) -> None:
        """Mark the points of ``mask`` failed with ``code``, unless a more basic failure
        (``_PRIORITY``) is already recorded there."""
        current = np.array([_PRIORITY.get(int(c), -1) for c in range(-1, len(ERRORS))])[self.error_code + 1]
        self.error_code[mask & (current < _PRIORITY[code])] = code

    def error(self, i: int) -> str | None:
        """Why point i has no verdict, or None."""
        code = int(self.error_code[i])
        if code < 0:
            return None
        if code == RESIDUAL_ERROR:
            return residual_message(self.mp.take(np.array([i])), self.state[i:i + 1, :int(self.model_dim[i])],
                                    self.residual_rtol)
        if code == INFEASIBLE_ERROR:
            return self.infeasible
        return ERRORS[code]

    def error_label(self, i: int) -> str | None:
        """``ERROR_LABELS`` of point i, or None if it was classified."""
        code = int(self.error_code[i])
        return ERROR_LABELS[code] if code >= 0 else None

    def input_error(self, i: int) -> bool:
        """Whether point i failed because of its inputs (not a numerical failure)."""
        return int(self.error_code[i]) in INPUT_ERRORS


def residual_message(mp: MassProperties, mu: Array, rtol: float) -> str:
    """Which equation of motion fails at mu (one point), and by how much (scaled)."""
    d, _ = state_scales(mp, mu.shape[-1])
    f = (dynamics.vector_field(mp, mu) / d * froude_time(mp)[:, None])[0]
    scale = 1.0 + float(np.sum((mu / d) ** 2))
    blocks = [float(np.linalg.norm(f[3 * b:3 * b + 3])) / scale for b in range(mu.shape[-1] // 3)]
    worst = int(np.argmax(blocks))
    raw = dynamics.vector_field(mp, mu)[0, 3 * worst:3 * worst + 3]
    return (f"the state is not a relative equilibrium: {_EQUATIONS[worst]} is not zero "
            f"(got {np.array2string(raw, precision=4)} in SI units, {blocks[worst]:.3g} scaled; "
            f"tolerance {rtol:g}); set refine: true to solve for the nearest equilibrium")


@dataclass
class Spectrum:
    """One layer's spectrum at N points, structural zeros removed (SI: 1/s).

    ``eigenvalues`` is (N, 9) (more for a closed loop with extra states), NaN-padded beyond ``count``; ``structural_zeros`` counts the
    zeros the conserved quantities force, which are not in it; ``growth_rate`` is the
    largest real part and ``growth_tol`` the tolerance it was compared with.

    ``rate_scale`` is the motion's own rate rho (``scaling.motion_rate``; the forced
    system's adds ``scaling.force_rate``) and ``hidden_growth`` the largest growth the
    tolerances cannot see (``spectrum.hidden_growth``; NaN where growth_tol alone is
    already at most ``spectrum.RATE_RTOL`` rho); ``ill_conditioned`` marks the points where
    hidden_growth exceeds RATE_RTOL rho, which the layer makes inconclusive.
    """

    eigenvalues: NDArray[np.complex128]
    count: NDArray[np.int64]
    structural_zeros: NDArray[np.int64]
    growth_rate: Array
    growth_tol: Array
    rate_scale: Array = field(default_factory=lambda: np.zeros(0))
    hidden_growth: Array = field(default_factory=lambda: np.zeros(0))
    ill_conditioned: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))

    @classmethod
    def empty(cls, n: int, width: int = 9) -> "Spectrum":
        return cls(np.full((n, width), np.nan + 0j), np.zeros(n, np.int64), np.zeros(n, np.int64),
                   np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan),
                   np.zeros(n, bool))

    def at(self, i: int) -> NDArray[np.complex128]:
        """The eigenvalues of point i."""
        return self.eigenvalues[i, :int(self.count[i])]

    def with_rows(self, other: "Spectrum", rows: NDArray[np.bool_]) -> "Spectrum":
        """This spectrum with the ``rows`` of ``other`` (as wide or narrower) copied in."""
        self.eigenvalues[rows, :other.eigenvalues.shape[1]] = other.eigenvalues[rows]
        for name in ("count", "structural_zeros", "growth_rate", "growth_tol", "rate_scale", "hidden_growth",
                     "ill_conditioned"):
            getattr(self, name)[rows] = getattr(other, name)[rows]
        return self

    def store(self, where: NDArray[np.intp], eigenvalues: NDArray[np.complex128], structural_zeros: Any,
              growth_rate: Array, growth_tol: Array) -> None:
        """Record the spectra of the points ``where`` (m eigenvalues each), in the
        canonical order of ``spectrum.canonical_order`` (not LAPACK's).  Where the tolerance
        is not finite the point has failed (an overflowed ||A||: a gain of 1e300), and its
        largest real part, even when LAPACK returned one (0 of 0 + 1.4e150j), is no rate."""
        m = eigenvalues.shape[-1]
        self.eigenvalues[where, :m] = canonical_order(np.asarray(eigenvalues))
        self.count[where] = m
        self.structural_zeros[where] = structural_zeros
        self.growth_rate[where] = np.where(np.isfinite(growth_tol), growth_rate, np.nan)
        self.growth_tol[where] = growth_tol


@dataclass
class LayerResult:
    """One verdict layer over N points: verdict codes (its ``table``), spectrum and
    closed form (None where the layer has none, or a sweep skipped it)."""

    table: DecisionTable
    verdict: NDArray[np.int8]
    spectrum: Spectrum
    closed_form: ClosedFormResult | None
    tolerances: Any

    @property
    def layer(self) -> str:
        return self.table.layer

    @property
    def growth_rate(self) -> Array:
        """Largest real part of the layer's spectrum (1/s)."""
        return self.spectrum.growth_rate

    @property
    def growth_tol(self) -> Array:
        return self.spectrum.growth_tol

    def verdict_at(self, i: int) -> Verdict | None:
        """The verdict of point i (None where it failed)."""
        return self.table.verdict(self.verdict[i])

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.layer!r}, {_tally(self.verdict)})"


@dataclass
class BatchAnalysis:
    """What ``classify`` computed: the points, and one result per verdict layer that the
    vehicle has (``layers``, in the registry's order; "ideal" always).

    ``verdict``, ``growth_rate`` and ``margin`` are the ideal layer's, the headline of
    Leonard's model; every layer is ``layers[name]`` (or ``batch.ideal``,
    ``batch.dissipative``).
    """

    points: Points
    layers: dict[str, LayerResult] = field(default_factory=dict)
    # Set by ``pipeline.analysis.classify``: the inputs by the names a sweep uses (what
    # ``to_xarray`` labels its axes with) and each layer's sweep columns (``Layer.columns``).
    inputs: dict[str, Any] = field(default_factory=dict, repr=False)
    columns: dict[str, Sequence[Any]] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return len(self.points)

    def __repr__(self) -> str:
        layers = "; ".join(f"{name}: {_tally(result.verdict)}" for name, result in self.layers.items())
        failed = int(np.count_nonzero(self.points.error_code >= 0))
        return (f"BatchAnalysis({len(self):,} point{'s' if len(self) != 1 else ''}, shape {self.shape}; {layers}"
                f"{f'; {failed:,} failed' if failed else ''})")

    # --- results shaped to the batch ---------------------------------------------------------
    @property
    def shape(self) -> tuple[int, ...]:
        """The broadcast shape of the inputs; every shaped result has it."""
        return self.points.batch_shape

    def _layer(self, layer: str) -> LayerResult:
        if layer not in self.layers:
            from vehstab.errors import ModelError

            raise ModelError(f"layer: this batch has no {layer!r} layer; expected one of {', '.join(self.layers)}")
        return self.layers[layer]

    def codes(self, layer: str = "ideal") -> NDArray[np.int8]:
        """The verdict codes of ``layer``, shaped to the batch (``Verdict.from_code``
        decodes them; -1 where a point failed)."""
        return self._layer(layer).verdict.reshape(self.shape)

    def verdicts(self, layer: str = "ideal") -> NDArray[np.object_]:
        """The ``Verdict`` of every point of ``layer`` (None where it failed), shaped to the batch."""
        result = self._layer(layer)
        table = np.array([None] + [result.table.by_code.get(c) for c in range(max(VERDICT_BY_CODE) + 1)], dtype=object)
        return table[result.verdict.astype(np.int64) + 1].reshape(self.shape)

    def values(self, quantity: str, layer: str = "ideal") -> NDArray[Any]:
        """One quantity of ``layer``, shaped to the batch: ``growth_rate`` and ``growth_tol``
        (1/s), ``margin`` (the energy-Casimir margin, dimensionless; NaN where the layer has
        no certificate), or ``eigenvalues`` (complex, 1/s, shape + (k,), NaN-padded)."""
        result = self._layer(layer)
        if quantity == "eigenvalues":
            eig = result.spectrum.eigenvalues
            return eig.reshape(self.shape + eig.shape[-1:])
        if quantity == "margin":
            certificate = getattr(result, "certificate", None)
            flat = np.full(len(self), np.nan) if certificate is None else certificate.margin
            return flat.reshape(self.shape)
        if quantity in ("growth_rate", "growth_tol"):
            return getattr(result, quantity).reshape(self.shape)
        from vehstab.errors import ModelError

        raise ModelError(f"quantity: unknown quantity {quantity!r}; expected growth_rate, growth_tol, margin or "
                         "eigenvalues")

    def errors(self) -> NDArray[np.object_]:
        """Why each point has no verdict (None where it has one), shaped to the batch."""
        out = np.full(len(self), None, dtype=object)
        for i in np.flatnonzero(self.points.error_code >= 0):
            out[i] = self.points.error(int(i))
        return out.reshape(self.shape)

    def _named_inputs(self) -> tuple[tuple[str, ...], dict[str, NDArray[Any]]]:
        """Dimension names and the varying inputs broadcast to the batch: an axis is named
        after the input that varies along it alone with distinct values (``speed``), else
        ``dim_k``."""
        shape = self.shape
        varying: dict[str, NDArray[Any]] = {}
        for name, value in self.inputs.items():
            arr = np.asarray(value)
            if arr.dtype.kind not in "iuf" or arr.ndim == 0 or name in ("pi", "p", "omega", "velocity",
                                                                        "gravity_direction"):
                continue
            try:
                wide = np.broadcast_to(arr, shape)
            except ValueError:
                continue
            if wide.size and np.ptp(wide) > 0:
                varying[name] = wide
        dims = [f"dim_{k}" for k in range(len(shape))]
        for name, wide in varying.items():
            along = [k for k in range(len(shape)) if shape[k] > 1 and np.ptp(wide, axis=k).max() > 0]
            if len(along) == 1 and dims[along[0]].startswith("dim_"):
                line = np.moveaxis(wide, along[0], 0).reshape(shape[along[0]], -1)[:, 0]
                if len(np.unique(line)) == len(line):
                    dims[along[0]] = name
        return tuple(dims), varying

    def to_xarray(self) -> Any:
        """The batch as an ``xarray.Dataset``: one dimension per batch axis (named after the
        input that varies along it, as ``vehstab sweep``'s netCDF file names it:
        ``dimension_name``, e.g. ``speed``, ``semiaxes_0``; else ``dim_k``), the sweep's
        variables (``verdict``, ``growth_rate``, ``margin``, ..., ``dissipative_verdict``,
        ...; verdicts as the one
        code table's integers with CF ``flag_values``/``flag_meanings``), each layer's
        ``eigenvalues`` (complex, over a ``mode`` dimension) and ``error_code``; the varying
        inputs are coordinates, each with its path as the ``parameter`` attribute (as in
        the netCDF file).

        Raises
        ------
        ImportError
            xarray is not installed (``pip install 'vehstab[grid]'``).
        """
        xr = optional_import("xarray", "BatchAnalysis.to_xarray")
        inputs_dims, varying = self._named_inputs()
        dims = tuple(dimension_name(name) if name in varying else name for name in inputs_dims)
        shape = self.shape
        data: dict[str, Any] = {}
        for name, result in self.layers.items():
            columns = self.columns.get(name, ())
            for column in columns:
                values = np.asarray(column.get(result))          # the dtypes a sweep's rows have
                values = values.astype(np.float64 if column.kind == "float" else np.int8, copy=False)
                data[column.name] = (dims, values.reshape(shape), column.netcdf_attrs())
            prefix = columns[0].name[:-len("verdict")] if columns else f"{name}_"
            eig = result.spectrum.eigenvalues
            data[f"{prefix}eigenvalues"] = (dims + ("mode",), eig.reshape(shape + eig.shape[-1:]),
                                            {"long_name": f"{name} eigenvalues (NaN-padded)", "units": "1/s"})
        labels = ["none"] + [label.replace(" ", "_").replace(":", "") for label in ERROR_LABELS]
        data["error_code"] = (dims, self.points.error_code.astype(np.int8).reshape(shape),
                              flag_attrs("error_code", list(range(-1, len(ERROR_LABELS))), labels))
        coords = {}
        for name, wide in varying.items():
            if name in inputs_dims:
                k = inputs_dims.index(name)
                coords[dimension_name(name)] = ((dims[k],), np.moveaxis(wide, k, 0).reshape(shape[k], -1)[:, 0],
                                                {"parameter": name})
            else:
                coords[dimension_name(name)] = (dims, wide, {"parameter": name})
        return xr.Dataset(data, coords=coords, attrs={"layers": ", ".join(self.layers)})

    def to_dataframe(self) -> Any:
        """The batch as a ``pandas.DataFrame``, one row a point in C order: the varying
        inputs, then the sweep's columns with verdicts and closed forms as words (as
        ``vehstab sweep`` writes its CSV rows), then ``error`` (why a point has no verdict).

        Raises
        ------
        ImportError
            pandas is not installed (``pip install pandas``).
        """
        pd = optional_import("pandas", "BatchAnalysis.to_dataframe")
        dims, varying = self._named_inputs()
        order = [name for name in dims if name in varying] + [name for name in varying if name not in dims]
        table: dict[str, Any] = {name: varying[name].reshape(-1) for name in order}
        for name, result in self.layers.items():
            for column in self.columns.get(name, ()):
                values = np.asarray(column.get(result))
                if column.kind == "float":
                    table[column.name] = values
                else:
                    words = column.words
                    table[column.name] = pd.Categorical([words.get(int(c)) for c in values.tolist()],
                                                        categories=list(dict.fromkeys(words.values())))
        table["error"] = self.errors().reshape(-1)
        return pd.DataFrame(table)

    def layer(self, name: str) -> LayerResult | None:
        return self.layers.get(name)

    @property
    def ideal(self) -> Any:
        return self.layers["ideal"]

    @property
    def dissipative(self) -> Any:
        """The forced system's layer, or None for a vehicle without hydrodynamics."""
        return self.layers.get("dissipative")

    # The headline (ideal-fluid) results, and the points, as documented for ``classify``.
    @property
    def verdict(self) -> NDArray[np.int8]:
        return self.ideal.verdict

    @property
    def growth_rate(self) -> Array:
        return self.ideal.growth_rate

    @property
    def margin(self) -> Array:
        return self.ideal.certificate.margin

    @property
    def mp(self) -> MassProperties:
        return self.points.mp

    @property
    def state(self) -> Array:
        return self.points.state

    @property
    def model_dim(self) -> NDArray[np.int64]:
        return self.points.model_dim

    @property
    def error_code(self) -> NDArray[np.int64]:
        return self.points.error_code

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return self.points.batch_shape

    def error(self, i: int) -> str | None:
        return self.points.error(i)

    def error_label(self, i: int) -> str | None:
        return self.points.error_label(i)

    def input_error(self, i: int) -> bool:
        return self.points.input_error(i)


def _tally(codes: NDArray[np.integer]) -> str:
    """``3 lyapunov_stable, 1 unstable, 2 failed``: a verdict count, for reprs."""
    values, counts = np.unique(np.asarray(codes), return_counts=True)
    words = {int(v): (VERDICT_BY_CODE[int(v)].value if int(v) in VERDICT_BY_CODE else "failed") for v in values}
    return ", ".join(f"{int(n):,} {words[int(v)]}" for v, n in zip(values[::-1], counts[::-1])) or "no points"
