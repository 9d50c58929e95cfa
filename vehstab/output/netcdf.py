"""netCDF output of ``vehstab sweep``: one dimension per swept parameter (layout in
docs/sweep.md).  xarray and netCDF4 are imported only when this writer is used.
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from vehstab.version import __version__
from vehstab.errors import ConfigError
from vehstab.output.atomic import atomic_path
from vehstab.output.rows import ROW_SCHEMA_VERSION
from vehstab.stability.ideal.tolerances import Tolerances
from vehstab.stability.protocol import Column
from vehstab.stability.results import dimension_name  # noqa: F401 - the one rule, shared with to_xarray

GRID_HINT = "pip install 'vehstab[grid]'"


def require_xarray() -> Any:
    """Import xarray (and check netCDF4), or explain how to install them."""
    try:
        import netCDF4  # noqa: F401 - the engine xarray writes with
        import xarray
    except ImportError:
        raise ConfigError(f"--format netcdf needs xarray and netCDF4, which are not installed; {GRID_HINT}") from None
    return xarray


def config_document(grid: Any) -> dict[str, Any]:
    """The swept vehicle and motion as a vehstab config mapping (loadable by ``load_config``;
    ``physics.config_document``)."""
    from vehstab.physics.config_document import vehicle_document

    return vehicle_document(grid.vehicle, [grid.motion])


def config_yaml(grid: Any) -> str:
    import yaml

    return yaml.safe_dump(config_document(grid), sort_keys=False, allow_unicode=True)


def column_attrs(column: Column) -> dict[str, Any]:
    """The netCDF attributes of a result column (``Column.netcdf_attrs``: flags for verdicts and
    closed forms, -1 being ``column.missing``, then the column's own attributes)."""
    return column.netcdf_attrs()


def dimension_names(grid: Any) -> tuple[str, ...]:
    """``dimension_name`` of each axis of ``grid``, in ``--grid`` order (a name two different
    paths would share gets a suffix, _2, _3, ..., so that no two axes merge)."""
    names: list[str] = []
    for axis in grid.axes:
        base = name = dimension_name(axis.name)
        k = 1
        while name in names:
            k += 1
            name = f"{base}_{k}"
        names.append(name)
    return tuple(names)


def sweep_dataset(result: Any, tolerances: Tolerances, source: str | None = None, xr: Any = None) -> Any:
    """An ``xarray.Dataset`` of a ``GriddedResult``: dims = swept parameters in ``--grid``
    order (``dimension_names``), one variable per result column of every layer the vehicle
    has (``xr``: the xarray module, when the caller imported it; else netCDF's
    ``require_xarray``)."""
    xr = xr or require_xarray()
    grid = result.grid
    dims = dimension_names(grid)
    coords = {dim: (dim, a.values, {"units": a.parameter.unit, "long_name": a.parameter.label,
                                    "parameter": a.name, "grid_spec": a.spec}) for dim, a in zip(dims, grid.axes)}
    data = {column.name: (dims, result.gridded(column.name), column_attrs(column)) for column in result.columns}
    attrs = {
        "title": f"vehstab sweep of {grid.vehicle.name or 'unnamed vehicle'}, {grid.describe_motion()}",
        "vehstab_version": __version__, "schema_version": ROW_SCHEMA_VERSION,
        "source": source or "", "equilibrium": grid.motion.name,
        "config": config_yaml(grid), "tolerances": json.dumps(tolerances.to_dict()),
        "grid": json.dumps([a.spec for a in grid.axes]),
        "coordinate_units": json.dumps({dim: a.parameter.unit for dim, a in zip(dims, grid.axes)}),
        "parameters": json.dumps(dict(zip(dims, grid.names))),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def write_netcdf(dataset: Any, path: str | os.PathLike[str]) -> None:
    """Write ``dataset`` to ``path`` atomically (temp file in the same directory, then rename)."""
    encoding = {name: {"zlib": True, "complevel": 4} for name in dataset.data_vars}
    with atomic_path(path) as tmp:
        dataset.to_netcdf(tmp, engine="netcdf4", encoding=encoding)


def flags_as_words(frame: Any, dataset: Any) -> Any:
    """``frame`` (``dataset.to_dataframe()``) with every CF-flagged column (``flag_values``
    and ``flag_meanings``) as a ``pandas.Categorical`` of its words, the missing code -1
    as a missing value: the words ``BatchAnalysis.to_dataframe`` and the CSV rows show."""
    import pandas as pd

    for name in frame.columns:
        attrs = dataset[name].attrs if name in dataset.variables else {}
        if "flag_values" not in attrs or "flag_meanings" not in attrs:
            continue
        words = {int(code): word for code, word in zip(np.asarray(attrs["flag_values"]).tolist(),
                                                        str(attrs["flag_meanings"]).split()) if int(code) >= 0}
        frame[name] = pd.Categorical([words.get(int(c)) for c in frame[name].tolist()],
                                     categories=list(dict.fromkeys(words.values())))
    return frame


_WORDS_DATASET: dict[int, type] = {}


def words_dataset(dataset: Any, xr: Any) -> Any:
    """``dataset`` as an ``xarray.Dataset`` whose ``to_dataframe`` shows flagged variables as
    words (``flags_as_words``); the variables keep their int8 codes and CF flag attributes,
    and selections (``sel``, ``isel``, ``ds[[...]]``) keep the behaviour."""
    cls = _WORDS_DATASET.get(id(xr))
    if cls is None:
        class SweepDataset(xr.Dataset):
            """A sweep's Dataset: CF flags in the variables, words in ``to_dataframe``."""

            __slots__ = ()

            def to_dataframe(self, dim_order: Any = None) -> Any:
                return flags_as_words(super().to_dataframe(dim_order), self)

        cls = _WORDS_DATASET[id(xr)] = SweepDataset
    return cls(dataset.data_vars, coords=dataset.coords, attrs=dataset.attrs)
