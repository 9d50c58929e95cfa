"""Parameter sweeps: Cartesian grids of one steady motion, classified chunk by chunk.

* ``parameters``: the registry of sweepable quantities;
* ``grid``: ``--grid`` specs -> a ``SweepGrid``;
* ``engine``: its chunks through ``pipeline.analysis.classify`` (in process, or on Dask),
  yielding ``ChunkResult`` columns in grid order, and the ``GriddedResult`` of a whole grid;
* ``overlays``: what a stability map shows besides the verdicts (closed forms, mechanisms).

Writers in ``vehstab.output`` turn those into rows, netCDF and maps.
"""

from vehstab.sweep.engine import (DEFAULT_CHUNK_SIZE, ChunkResult, DaskEngine, EmbeddedEngine,
                                  GriddedResult, chunk_bounds, open_engine, run_chunk)
from vehstab.sweep.grid import PARAMETERS, GridAxis, SweepGrid, apply_parameters, build_grid

__all__ = ["DEFAULT_CHUNK_SIZE", "ChunkResult", "DaskEngine", "EmbeddedEngine", "GriddedResult",
           "chunk_bounds", "open_engine", "run_chunk", "PARAMETERS", "GridAxis", "SweepGrid",
           "apply_parameters", "build_grid"]
