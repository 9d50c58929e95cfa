"""JSON documents for ``vehstab analyze --format json`` (schema in docs/json.md)."""

from __future__ import annotations

import json
from typing import IO, Any, Sequence

from vehstab.version import __version__
from vehstab.report.result import SCHEMA_VERSION, StabilityResult, finite_or_none


def analysis_document(vehicle: dict[str, Any], results: Sequence[StabilityResult], tolerances: dict[str, float],
                      notes: Sequence[str] = (), source: str | None = None) -> dict[str, Any]:
    """The whole analysis as one JSON-ready dict."""
    return finite_or_none({
        "schema_version": SCHEMA_VERSION,
        "vehstab_version": __version__,
        "source": source,
        "vehicle": vehicle,
        "tolerances": tolerances,
        "notes": list(notes),
        "results": [r.to_dict() for r in results],
    })


def dumps(document: dict[str, Any]) -> str:
    """Serialise strictly: a NaN or infinity here is a bug, so it raises."""
    return json.dumps(document, indent=2, allow_nan=False)


def write_json(document: dict[str, Any], stream: IO[str]) -> None:
    stream.write(dumps(document) + "\n")
