"""Writers: result dicts and arrays -> tables, JSON, rows, netCDF and plots.  Nothing here
computes physics: maps draw what ``sweep.overlays`` computed.

* ``table``, ``json_out``: ``vehstab analyze``;
* ``rows``, ``netcdf``, ``maps``, ``mechanism_map``: ``vehstab sweep`` (and atomic output);
* ``boundary_out``, ``boundary_plot``: ``vehstab boundary``;
* ``simulation_out``, ``simulation_plot``: ``vehstab simulate``.
"""
