"""runs/variants.py: the motion variants of a scenario."""

from __future__ import annotations

import math

import numpy as np
import pytest

from greedy_perspectives.runs.variants import FAST_TRANSLATION_CELLS, MOTION_VARIANTS, fast_motion, motion_variant


def test_fast_motion_is_every_offset_of_two_cells_and_nothing_else_changes(split):
    fast = fast_motion(split)
    assert fast.motion.max_translation == pytest.approx(2 * math.sqrt(2)) and FAST_TRANSLATION_CELLS == 2 * math.sqrt(2)
    moves = fast.motion.translations(split.world.grid_size)
    assert sorted(map(tuple, moves.tolist())) == sorted((dx, dy) for dx in range(-2, 3) for dy in range(-2, 3))
    assert moves[0].tolist() == [0, 0]
    assert fast.motion.heading_changes().tolist() == split.motion.heading_changes().tolist()
    assert fast.world is split.world and fast.robots == split.robots and fast.actors == split.actors
    assert all(np.array_equal(a, b) for a, b in zip(fast.starts, split.starts))

    # the actors' steps the docstring quotes: a mean of 2.03 m in Split, at most 3.16 m (one step of (3, 1))
    steps = np.concatenate([np.hypot(*np.diff(a.trajectory[:, :2], axis=0).T) for a in split.actors])
    assert round(float(steps.mean()), 2) == 2.03 and steps.max() == pytest.approx(math.sqrt(10))
    assert split.motion.max_translation < steps.mean() < fast.motion.max_translation < steps.max()


def test_variants_by_name(split):
    assert list(MOTION_VARIANTS) == ["paper", "fast"]
    assert motion_variant(split, "paper") is split
    assert motion_variant(split, "fast").motion == fast_motion(split).motion
    with pytest.raises(ValueError, match="unknown motion variant 'warp'; expected one of paper, fast"):
        motion_variant(split, "warp")
