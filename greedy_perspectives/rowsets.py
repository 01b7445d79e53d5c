"""Rows grouped by equal values: the distinct actor pose sets of a query with one set per row.

Numpy only, so that both the oracle (:mod:`greedy_perspectives.oracle.posed`) and the service's
client (:mod:`greedy_perspectives.client`, which must import neither the renderer nor the oracle)
use it. The groups are exact; their order is that of a fixed 64-bit hash (deterministic).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["row_sets", "by_row_set"]


#: Odd 64-bit multipliers of :func:`row_sets`' row hash (fixed: the grouping is deterministic).
_ROW_HASH = np.random.default_rng(20261216).integers(1, 2**63, 64, dtype=np.uint64) | np.uint64(1)


def row_sets(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of ``rows (n, m) float64`` (no NaN, no -0.0: checked poses) and each row's
    set: ``(sets (G, m), inverse (n,) int64)``, sets in the order of a 64-bit hash of their bytes.
    Exact: the hash only proposes the groups, a collision falls back to ``np.unique(axis=0)``. A
    row-wise ``np.unique`` sorts rows as raw bytes, about 20 times slower on a replan's query."""
    words = np.ascontiguousarray(rows).view(np.uint64)  # (n, m)
    mult = _ROW_HASH[np.arange(words.shape[1]) % len(_ROW_HASH)]
    with np.errstate(over="ignore"):
        key = (words * mult).sum(axis=1, dtype=np.uint64)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    sets = rows[first]
    if not (rows == sets[inverse]).all():
        sets, inverse = np.unique(rows, axis=0, return_inverse=True)
    return sets, inverse.reshape(-1)


def by_row_set(rows: np.ndarray, answer: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> np.ndarray:
    """``(n, F)``: ``answer(indices (k,) int64, row (m,))`` for the indices of each distinct row of
    ``rows (n, m) float64`` (:func:`row_sets`), put in place. ``n`` must be at least 1."""
    sets, inverse = row_sets(rows)
    parts = [(np.flatnonzero(inverse == g), row) for g, row in enumerate(sets)]
    answers = [answer(sel, row) for sel, row in parts]
    out = np.empty((len(rows),) + answers[0].shape[1:], dtype=answers[0].dtype)
    for (sel, _), values in zip(parts, answers, strict=True):
        out[sel] = values
    return out
