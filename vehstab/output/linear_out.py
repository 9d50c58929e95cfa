"""Writers for ``vehstab linearize``: JSON (a document), NumPy ``.npz`` and MATLAB ``.mat``.

Every format holds the same content, built from one document (``linear_document``, from
``LinearSystem.to_dict``): the names and units of the states, inputs and outputs, A, B, C,
D, the gain K of the law u = -K (x - x_e) where the config has actuators, the steady values
x_e and u_e, and the eigenvalues of A (docs/linearize.md, "What each format holds").

The binary formats load with their readers' defaults: the ``.npz`` holds numbers and plain
unicode arrays only (``np.load(path)`` with ``allow_pickle=False``), the ``.mat`` names as
cell arrays of char and its vectors as columns, as MATLAB's ``ss`` and ``eig`` have them.
"""

from __future__ import annotations

import json
import os
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from vehstab.output.atomic import atomic_path
from vehstab.report.numbers import finite_or_none
from vehstab.version import __version__

SCHEMA_VERSION = 1
_NAMES = {"states": "state_units", "inputs": "input_units", "outputs": "output_units"}
_MATRICES = {"A": ("states", "states"), "B": ("states", "inputs"), "C": ("outputs", "states"),
             "D": ("outputs", "inputs"), "K": ("inputs", "states")}


def linear_document(system: Any, source: str, vehicle_name: str | None) -> dict[str, Any]:
    """The JSON document of one linear model (docs/linearize.md); non-finite numbers as null."""
    return finite_or_none({"schema_version": SCHEMA_VERSION, "vehstab_version": __version__, "source": source,
                           "vehicle": vehicle_name, **system.to_dict()})


def write_json(document: dict[str, Any], stream: IO[str]) -> None:
    stream.write(json.dumps(document, indent=2, allow_nan=False) + "\n")


def linear_arrays(document: dict[str, Any]) -> dict[str, NDArray[Any]]:
    """The document as named arrays, with nothing that needs pickle to load.

    Matrices are float64 of the shapes their names give (an empty one keeps its shape; a
    null is NaN), ``x_e`` and ``u_e`` float64, ``eigenvalues`` complex128, the names and
    their units (``state_units`` ... aligned with ``states`` ...) and the texts unicode.
    """
    size = {key: len(document[key]) for key in _NAMES}
    arrays: dict[str, NDArray[Any]] = {}
    for key, (rows, cols) in _MATRICES.items():
        if key in document:
            arrays[key] = np.array(document[key], dtype=float).reshape(size[rows], size[cols])
    for key in ("x_e", "u_e"):
        arrays[key] = np.array(document[key], dtype=float).reshape(-1)
    pairs = np.array(document["eigenvalues"], dtype=float).reshape(-1, 2)
    arrays["eigenvalues"] = pairs[:, 0] + 1j * pairs[:, 1]
    for key, unit_key in _NAMES.items():
        arrays[key] = np.array(document[key], dtype=np.str_).reshape(-1)
        arrays[unit_key] = np.array([document["units"][name] for name in document[key]], dtype=np.str_).reshape(-1)
    for key in ("equilibrium", "loop", "source", "vehicle", "vehstab_version"):
        if document.get(key) is not None:
            arrays[key] = np.array(str(document[key]), dtype=np.str_)
    arrays["schema_version"] = np.array(document["schema_version"], dtype=np.int64)
    return arrays


def write_npz(document: dict[str, Any], path: str | os.PathLike[str]) -> None:
    """``linear_arrays`` as a NumPy ``.npz``, atomically; ``np.load(path)`` reads it."""
    arrays = linear_arrays(document)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as stream:
            np.savez(stream, **arrays)


def _cell(names: NDArray[np.str_]) -> NDArray[np.object_]:
    """A column cell array of char: ``scipy.io.savemat`` writes an object array as cells."""
    cell = np.empty((len(names), 1), dtype=object)
    cell[:, 0] = [str(name) for name in names]
    return cell


def write_mat(document: dict[str, Any], path: str | os.PathLike[str]) -> None:
    """``linear_arrays`` as a MATLAB file (``scipy.io.savemat``), atomically: names and units
    as column cell arrays of char, vectors as columns, texts as char."""
    from scipy.io import savemat

    arrays: dict[str, Any] = linear_arrays(document)
    for key in (*_NAMES, *_NAMES.values()):
        arrays[key] = _cell(arrays[key])
    for key in ("equilibrium", "loop", "source", "vehicle", "vehstab_version"):
        if key in arrays:
            arrays[key] = str(arrays[key])
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as stream:
            savemat(stream, arrays, oned_as="column")
