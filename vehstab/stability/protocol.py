"""What a verdict layer is: the protocol every layer implements, and the columns it reports.

A layer (``stability.layers.LAYERS``) is one module that decides one question with its own
``DecisionTable`` and returns a ``results.LayerResult``.  Everything outside the core that
handles layers (the pipeline, ``vehstab boundary``, the sweep's rows, netCDF variables and
maps, the CLI's ``--layer``) goes through this protocol, never through a layer's name:

* ``present``: whether the vehicle has this layer (the forced system needs ``needs``, its
  hydrodynamics);
* ``analyse``: the layer at a batch of points; with ``margins=False`` (``vehstab
  boundary``, which reads verdicts, growth rates and modes only) a layer leaves out the
  loop-at-a-time stability margins (the closed loop's; no verdict depends on them);
* ``columns(vehicle)``: what a sweep row carries of it (names, kinds, netCDF attributes;
  the closed loop's depend on the vehicle's actuators), the first being its verdict
  (``verdict_column``) and the second its growth rate (``growth_column``);
  ``columns(vehicle, margins=False)``: those of a result analysed without margins;
* ``bisection_value`` and ``bisects_on_sign``: the quantity whose sign ``boundary``
  bisects between two verdicts where it is exact to round-off, and when it may;
  ``polish``, ``polish_from`` and ``polish_power``: how a verdict bisection next to a
  verdict the growth rate decides is moved to where the growth rate reaches zero;
* ``threshold_forms``: the closed forms ``boundary`` solves for a threshold's value.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from vehstab.stability.closed_form import ClosedFormResult
from vehstab.stability.results import BatchAnalysis, LayerResult, Points
from vehstab.stability.verdicts import ERROR_CODE, DecisionTable, flag_attrs

Array = NDArray[np.float64]
COLUMN_KINDS = ("verdict", "float", "form")


@dataclass(frozen=True)
class Column:
    """One per-point quantity of a layer in sweep rows and netCDF files.

    ``kind``: ``verdict`` (codes of the layer's table, written as words), ``float`` or
    ``form`` (a closed form's index, written as its id); ``words`` maps the codes of those
    two kinds to what is written (-1 is written as null).  ``attrs`` are the netCDF
    variable's attributes; ``missing`` names the code -1 in its flag meanings.
    """

    name: str
    kind: str
    get: Callable[[LayerResult], NDArray[Any]]
    attrs: dict[str, str] = field(default_factory=dict)
    words: dict[int, str] = field(default_factory=dict)
    missing: str = "error"

    def netcdf_attrs(self) -> dict[str, Any]:
        """The variable's attributes in a netCDF file or an ``xarray.Dataset``: CF flags for
        verdicts and closed forms (``flag_values``, ``flag_meanings``, a ``legend``; -1 is
        ``missing``), then the column's own attributes."""
        if self.kind == "float":
            return dict(self.attrs)
        codes = sorted(self.words)
        return {**flag_attrs(self.name, [ERROR_CODE, *codes], [self.missing, *(self.words[c] for c in codes)]),
                **self.attrs}


def layer_verdicts(result: LayerResult) -> NDArray[np.int8]:
    """A layer's verdict codes: the ``get`` of every layer's verdict column."""
    return result.verdict


def layer_growth(result: LayerResult) -> Array:
    """A layer's growth rates: the ``get`` of every layer's growth-rate column."""
    return result.growth_rate


class Layer:
    """The protocol of a verdict layer (module docstring); one instance per layer."""

    name: str
    table: DecisionTable
    title: str                       # e.g. "dissipative verdict (damping, fins, holding thrust)"
    needs: str                       # the config key the layer needs ("" for none), for messages
    verdict_column: str              # the name of its verdict column in sweep rows
    growth_column: str               # and of its growth rate
    sign_method: str                 # how boundary reports a sign bisection ("margin", "growth-root";
                                     # ``sign_methods`` where it depends on the pair of verdicts)
    sign_edge: Any                   # the verdict whose region a "margin" bisection's root bounds exactly
                                     # (the certified side), or None (a growth root inside a band)
    polish: bool                     # whether boundary polishes a verdict bisection by the growth rate
    polish_from: tuple               # the verdicts decided by the growth rate, from whose side it polishes
    polish_power: int                # growth^power is linear in p at a threshold (2: a Hamiltonian
                                     # spectrum's sqrt); 0: estimated at each threshold
    hamiltonian: bool                # a Hamiltonian spectrum: boundary reports how it loses stability, maps
                                     # draw Leonard's theorems and the mechanisms
    reads_control: bool = False      # its analysis reads the vehicle's controller; the others see the bare
                                     # vehicle, and repeated points are analysed once (``pipeline.analysis``)

    def present(self, vehicle: Any) -> bool:
        raise NotImplementedError

    def columns(self, vehicle: Any, margins: bool = True) -> tuple[Column, ...]:
        raise NotImplementedError

    def default_tolerances(self) -> Any:
        raise NotImplementedError

    def analyse(self, vehicle: Any, points: Points, tolerances: Any, fast: bool,
                margins: bool = True) -> LayerResult:
        raise NotImplementedError

    def bisection_value(self, result: LayerResult) -> Array:
        raise NotImplementedError

    def bisects_on_sign(self, code_a: NDArray[np.int64], code_b: NDArray[np.int64], value_a: Array,
                        value_b: Array) -> NDArray[np.bool_]:
        raise NotImplementedError

    def sign_methods(self, code_a: NDArray[np.int64], code_b: NDArray[np.int64]) -> NDArray[np.str_]:
        """How boundary names each sign bisection between verdicts ``code_a`` and ``code_b``
        (``sign_method`` for every pair, by default)."""
        return np.full(np.shape(code_a), self.sign_method)

    def threshold_forms(self, batch: BatchAnalysis, vehicle: Any) -> ClosedFormResult:
        """The closed form at each point whose condition's root is a threshold (by default
        the verdict's own closed form)."""
        return batch.layers[self.name].closed_form

    def forms_without_spectrum(self, points: Points, tolerances: Any) -> ClosedFormResult | None:
        """``threshold_forms`` evaluated without the layer's spectrum, where the forms allow it
        (cheaper, for solving a closed form alone); None where they need the whole layer."""
        return None
