"""Helpers shared by the oracle tests: states near Split's actors, chunk files of a cache folder.
(The ``split`` scenario and ``split_renderer`` fixtures are in conftest.py.)"""

from __future__ import annotations

import numpy as np

TIMES = (2, 9, 14)


def states_near_actors(sc, times, per_step: int, seed: int) -> np.ndarray:
    """``(n, 4) int64`` states x, y, heading, t within 5 cells of an actor, with some duplicates."""
    rng = np.random.default_rng(seed)
    nx, ny = sc.world.shape
    rows = []
    for t in times:
        centres = np.array([a.trajectory[t, :2] for a in sc.actors])
        c = centres[rng.integers(0, len(centres), per_step)]
        xy = np.floor(c + rng.uniform(-5, 5, (per_step, 2))).astype(np.int64)
        xy[:, 0] = np.clip(xy[:, 0], 0, nx - 1)
        xy[:, 1] = np.clip(xy[:, 1], 0, ny - 1)
        rows.append(np.concatenate([xy, rng.integers(0, sc.motion.headings, (per_step, 1)),
                                    np.full((per_step, 1), t)], axis=1))
    st = np.concatenate(rows)
    return np.concatenate([st, st[:5]])  # duplicates within one call


def chunk_files(cache_dir):
    return sorted(cache_dir.rglob("*.gpc"))
