"""One ``BatchAnalysis`` from the analyses of consecutive blocks of a batch, and a layer's
result at the distinct points of a batch spread to all of them.

``pipeline.analysis.classify`` runs a large batch in blocks (``pipeline.blocks``) so that
its temporaries stay small; ``join`` joins the blocks' results into the one result the
whole batch would have had.  ``spread`` gives every point of a batch the result of the
point it repeats (``pipeline.analysis``: the open-loop layers of a gain schedule).  The
rules are generic over the result dataclasses, so a layer's new field needs no code here:

* every numpy array is per point (its first axis): concatenated, trailing axes NaN-padded
  where blocks differ (the margins' crossovers: as many columns as the block needed);
* a dataclass or a dict is joined field by field (key by key); a ``None`` beside results
  (a layer's margins in a block with no stable loop) is a blank of the block's length
  (NaN, False, 0, None), what a point without them holds;
* ``INDEX_TABLES``: an int array indexing a per-block list (a certificate's conserved
  sets) is re-indexed into the joined list;
* ``POINT_INDEX_LISTS``: a list of tuples holding point indices (the dissipative layer's
  kink terms) is joined with each block's indices offset by its start;
* anything else is a setting of the whole batch (tables, tolerances, forms, messages),
  the same in every block: the first block's is kept.  Any other list is refused, so that
  nothing per point is dropped silently.

``spread`` follows the same rules: an array is indexed by point, an index table is kept
with its list, and a point-index list names every point that repeats one it named.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Sequence

import numpy as np

from vehstab.stability.results import BatchAnalysis

# int array field -> the list field it indexes (-1: none)
INDEX_TABLES = {"conserved_set": "conserved_names"}
# list field -> the position, in each of its tuples, of an array of point indices
POINT_INDEX_LISTS = {"kink_terms": 2}


def _fill(dtype: np.dtype) -> Any:
    if dtype.kind in "fc":
        return np.nan
    if dtype.kind == "b":
        return False
    if dtype.kind == "O":
        return None
    return 0


def _blank(template: Any, n: int) -> Any:
    """What ``template`` holds at ``n`` points that have none of it."""
    if isinstance(template, np.ndarray):
        return np.full((n,) + template.shape[1:], _fill(template.dtype), dtype=template.dtype)
    if dataclasses.is_dataclass(template):
        return dataclasses.replace(template, **{f.name: _blank(getattr(template, f.name), n)
                                                for f in dataclasses.fields(template) if f.init})
    if isinstance(template, dict):
        return {key: _blank(value, n) for key, value in template.items()}
    return template


def _arrays(parts: Sequence[np.ndarray]) -> np.ndarray:
    width = np.max([p.shape for p in parts], axis=0)[1:]
    padded = []
    for p in parts:
        if tuple(p.shape[1:]) != tuple(width):
            wide = np.full((p.shape[0], *width), _fill(p.dtype), dtype=p.dtype)
            wide[tuple(slice(0, k) for k in p.shape)] = p
            p = wide
        padded.append(p)
    return np.concatenate(padded)


def _reindexed(indices: Sequence[np.ndarray], tables: Sequence[list]) -> tuple[np.ndarray, list]:
    joined: list = []
    out = []
    for index, table in zip(indices, tables):
        where = []
        for item in table:
            if item not in joined:
                joined.append(item)
            where.append(joined.index(item))
        lookup = np.asarray(where + [-1], dtype=index.dtype)       # -1 stays -1
        out.append(lookup[index])
    return np.concatenate(out), joined


def _offset_terms(parts: Sequence[list], starts: Sequence[int], at: int) -> list:
    return [tuple(np.asarray(v) + start if k == at else v for k, v in enumerate(term))
            for part, start in zip(parts, starts) for term in part]


def _dataclass(parts: Sequence[Any], sizes: Sequence[int], starts: Sequence[int]) -> Any:
    first = parts[0]
    values: dict[str, Any] = {}
    names = [f.name for f in dataclasses.fields(first) if f.init]
    for name in names:
        column = [getattr(p, name) for p in parts]
        if name in INDEX_TABLES:
            values[name], values[INDEX_TABLES[name]] = _reindexed(column, [getattr(p, INDEX_TABLES[name])
                                                                           for p in parts])
        elif name in POINT_INDEX_LISTS:
            values[name] = _offset_terms(column, starts, POINT_INDEX_LISTS[name])
        elif name not in INDEX_TABLES.values():
            values[name] = join(column, sizes, starts)
    return dataclasses.replace(first, **values)


def join(parts: Sequence[Any], sizes: Sequence[int], starts: Sequence[int]) -> Any:
    """The value of the whole batch from the values of its blocks (``sizes`` points each,
    starting at flat indices ``starts``), by the rules of the module docstring."""
    present = [p for p in parts if p is not None]
    if not present:
        return None
    if len(present) < len(parts):
        parts = [_blank(present[0], n) if p is None else p for p, n in zip(parts, sizes)]
    first = parts[0]
    if isinstance(first, np.ndarray):
        return _arrays(parts)
    if dataclasses.is_dataclass(first):
        return _dataclass(parts, sizes, starts)
    if isinstance(first, dict):
        return {key: join([p[key] for p in parts], sizes, starts) for key in first}
    if isinstance(first, list):
        raise TypeError("stacking: a list of unknown meaning in a block's result; add it to INDEX_TABLES or "
                        "POINT_INDEX_LISTS")
    return first


def stack_batches(parts: Sequence[BatchAnalysis], shape: tuple[int, ...]) -> BatchAnalysis:
    """One ``BatchAnalysis`` of batch ``shape`` from those of its consecutive blocks."""
    sizes = [len(p) for p in parts]
    starts = list(np.cumsum([0] + sizes[:-1]))
    points = dataclasses.replace(join([p.points for p in parts], sizes, starts), batch_shape=tuple(shape))
    layers = {name: join([p.layers[name] for p in parts], sizes, starts) for name in parts[0].layers}
    return BatchAnalysis(points, layers, dict(parts[0].inputs), dict(parts[0].columns))


def spread(value: Any, inverse: np.ndarray) -> Any:
    """``value``, a result at K distinct points, at the N points of a batch, point i being
    distinct point ``inverse[i]`` (by the rules of the module docstring)."""
    if value is None:
        return None
    if isinstance(value, np.ndarray):
        return value[inverse]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        values: dict[str, Any] = {}
        for f in dataclasses.fields(value):
            if not f.init or f.name in INDEX_TABLES.values():
                continue
            item = getattr(value, f.name)
            if f.name in POINT_INDEX_LISTS:
                at = POINT_INDEX_LISTS[f.name]
                values[f.name] = [tuple(np.flatnonzero(np.isin(inverse, v)) if k == at else v
                                        for k, v in enumerate(term)) for term in item]
            else:
                values[f.name] = spread(item, inverse)
        return dataclasses.replace(value, **values)
    if isinstance(value, dict):
        return {key: spread(item, inverse) for key, item in value.items()}
    if isinstance(value, list):
        raise TypeError("stacking: a list of unknown meaning in a layer's result; add it to INDEX_TABLES or "
                        "POINT_INDEX_LISTS")
    return value
