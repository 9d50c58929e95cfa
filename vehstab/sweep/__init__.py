"""Parameter sweeps: Cartesian grids of one steady motion, classified chunk by chunk.

``grid`` parses ``--grid`` specs into a ``SweepGrid``; ``engine`` runs its chunks through
``vehstab.analysis.classify`` (in process, or on Dask) and yields ``ChunkResult`` arrays
in grid order.  Writers in ``vehstab.output`` turn those into rows, netCDF and maps.
"""

from vehstab.sweep.engine import (DEFAULT_CHUNK_SIZE, ChunkResult, DaskEngine, EmbeddedEngine,
                                  GriddedResult, chunk_bounds, open_engine, run_chunk)
from vehstab.sweep.grid import PARAMETERS, GridAxis, SweepGrid, apply_parameters, build_grid

__all__ = ["DEFAULT_CHUNK_SIZE", "ChunkResult", "DaskEngine", "EmbeddedEngine", "GriddedResult",
           "chunk_bounds", "open_engine", "run_chunk", "PARAMETERS", "GridAxis", "SweepGrid",
           "apply_parameters", "build_grid"]
