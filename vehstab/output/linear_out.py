"""Writers for ``vehstab linearize``: JSON (a document), NumPy ``.npz`` and MATLAB ``.mat``."""

from __future__ import annotations

import json
import os
from typing import IO, Any

import numpy as np

from vehstab.output.atomic import atomic_path
from vehstab.report.numbers import finite_or_none
from vehstab.version import __version__

SCHEMA_VERSION = 1


def linear_document(system: Any, source: str, vehicle_name: str | None) -> dict[str, Any]:
    """The JSON document of one linear model (docs/linearize.md)."""
    return finite_or_none({"schema_version": SCHEMA_VERSION, "vehstab_version": __version__, "source": source,
                           "vehicle": vehicle_name, **system.to_dict(),
                           "eigenvalues": [[z.real, z.imag] for z in np.sort_complex(system.eigenvalues)]})


def write_json(document: dict[str, Any], stream: IO[str]) -> None:
    stream.write(json.dumps(document, indent=2, allow_nan=False) + "\n")


def _arrays(system: Any) -> dict[str, Any]:
    return {"A": system.a, "B": system.b, "C": system.c, "D": system.d, "states": np.array(system.states),
            "inputs": np.array(system.inputs, dtype=str), "outputs": np.array(system.outputs, dtype=str)}


def write_npz(system: Any, path: str | os.PathLike[str]) -> None:
    """A, B, C, D and the state, input and output names, atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as stream:
            np.savez(stream, **_arrays(system))


def write_mat(system: Any, path: str | os.PathLike[str]) -> None:
    """The same as a MATLAB file (``scipy.io.savemat``; names as cell arrays of strings)."""
    from scipy.io import savemat

    arrays = _arrays(system)
    for key in ("states", "inputs", "outputs"):
        arrays[key] = np.array(list(arrays[key]), dtype=object)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as stream:
            savemat(stream, arrays)
