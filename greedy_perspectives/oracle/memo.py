"""The oracle's in-memory answers: one dense table per camera for the discrete states (the
planners' queries), a dict per camera for continuous poses keyed by their exact float64 bytes
(:func:`_pose_keys`: equal bytes, the same answer; ``-0.0`` and ``0.0`` are two keys), and
tables for actors at explicit poses (at most :data:`POSED_TABLES`, least recently used dropped).
Nothing here renders or touches the disk: :class:`~.core.RewardOracle` fills and reads them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["POSED_TABLES"]

#: In-memory tables of explicit actor poses kept per oracle (each is one predicted step; a
#: 15-step run with an 8-step window needs about 120; least recently used beyond are dropped).
POSED_TABLES = 4096


class _StateTable:
    """Dense memo of one camera's answers for discrete states, plus a dict for continuous poses."""

    def __init__(self, key: str, shape: tuple[int, int, int, int], n_faces: int):
        self.key = key
        self.values = np.zeros(shape + (n_faces,), dtype=np.float32)  # (T, nx, ny, K, F)
        self.known = np.zeros(shape, dtype=bool)  # (T, nx, ny, K)
        self.poses: dict[bytes, np.ndarray] = {}  # (t, x, y, z, yaw) float64 bytes -> (F,) float32
        self.seen: set[str] = set()  # chunk files already loaded (or written) by this process


class _PosedTable:
    """Memo of one camera's answers with the actors at one explicit pose set (memory only)."""

    def __init__(self, shape: tuple[int, int, int], n_faces: int):
        self.index = np.full(shape, -1, dtype=np.int64)  # (nx, ny, K) row in values, -1 unknown
        self.values = np.zeros((0, n_faces), dtype=np.float32)  # (n, F)
        self.poses: dict[bytes, np.ndarray] = {}  # (x, y, z, yaw) float64 bytes -> (F,) float32


def _pose_key(t: int, pose: np.ndarray) -> bytes:
    """Memo key of a continuous pose: ``(t, x, y, z, yaw)`` as float64 bytes."""
    return np.concatenate([[float(t)], np.asarray(pose, dtype=np.float64)]).tobytes()


def _pose_keys(t: int, poses: np.ndarray) -> list[bytes]:
    """:func:`_pose_key` of every row of ``poses (n, 4)`` at step ``t``, the same bytes, in one numpy
    pass (one ``(n, 5) float64`` array viewed as n 40-byte records) instead of one call per pose."""
    rows = np.empty((len(poses), 5), dtype=np.float64)
    rows[:, 0] = float(t)
    rows[:, 1:] = poses
    return rows.view(np.dtype((np.void, rows.itemsize * 5))).ravel().tolist()
