"""Rows grouped by equal values (rowsets.py): exact groups, also when the hash collides, and
answers put back in place."""

from __future__ import annotations

import numpy as np

from greedy_perspectives import rowsets

ROWS = np.array([[1.0, 2.0], [3.0, 4.0], [1.0, 2.0], [5.0, 6.0], [3.0, 4.0]])


def test_row_sets_groups_equal_rows_exactly_even_when_the_hash_collides(monkeypatch):
    sets, inverse = rowsets.row_sets(ROWS)
    assert len(sets) == 3 and np.array_equal(sets[inverse], ROWS)
    assert inverse[0] == inverse[2] and inverse[1] == inverse[4] and len({inverse[0], inverse[1], inverse[3]}) == 3
    monkeypatch.setattr(rowsets, "_ROW_HASH", np.zeros(64, dtype=np.uint64))  # every row hashes alike
    sets, inverse = rowsets.row_sets(ROWS)
    assert np.array_equal(sets, [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]) and np.array_equal(inverse, [0, 1, 0, 2, 1])


def test_by_row_set_answers_each_distinct_row_once_and_puts_the_answers_in_place():
    calls = []

    def answer(sel, row):
        calls.append((sel.tolist(), row.tolist()))
        return np.repeat(row[None, :1] * 10, len(sel), axis=0)

    out = rowsets.by_row_set(ROWS, answer)
    assert np.array_equal(out, [[10.0], [30.0], [10.0], [50.0], [30.0]])
    assert sorted(calls) == [([0, 2], [1.0, 2.0]), ([1, 4], [3.0, 4.0]), ([3], [5.0, 6.0])]
