"""The oracle's in-memory answers: one dense table per camera for the discrete states (the
planners' queries), a dict per camera for continuous poses keyed by their exact float64 bytes
(:func:`_pose_keys`: equal bytes, the same answer; ``-0.0`` and ``0.0`` are two keys), and
tables for actors at explicit poses (at most :data:`POSED_TABLES`, least recently used dropped).
Each camera has one dense table per altitude a query asks for (:func:`altitude_groups` splits a
query by altitude; the flight altitude is ``None``, the paper's table). Nothing here renders or
touches the disk: :class:`~.core.RewardOracle` fills and reads them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["POSED_TABLES", "check_altitude", "altitude_groups", "by_group", "memo_values"]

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


Group = tuple[float | None, slice | np.ndarray]  # (altitude m, None for the flight altitude; rows)


def check_altitude(altitude: object) -> float:
    """``altitude`` as a float (m); ``ValueError`` unless it is a finite number."""
    if isinstance(altitude, np.ndarray) and altitude.ndim == 0:
        altitude = altitude.item()
    if isinstance(altitude, bool) or not isinstance(altitude, (int, float, np.integer, np.floating)) \
            or not np.isfinite(altitude):
        raise ValueError(f"altitude must be a finite number of metres or None, got {altitude!r}")
    return float(altitude)


def altitude_groups(altitude: float | ArrayLike | None, n: int, flight: float) -> list[Group]:
    """``[(altitude or None for the ``flight`` altitude, rows), ...]`` of a query of ``n`` rows:
    one group of every row for a single altitude; for an ``(n,)`` array, one group per distinct
    altitude in increasing order. ``ValueError`` for a wrong length or a non-finite value."""
    def norm(z: object) -> float | None:
        return None if z is None or z == flight else check_altitude(z)

    if altitude is None or np.ndim(altitude) == 0:
        return [(norm(altitude), slice(None))]
    zs = np.asarray(altitude)
    if zs.shape != (n,) or zs.dtype.kind not in "iuf" or not np.isfinite(zs).all():
        raise ValueError(f"altitude must be a finite number of metres, None, or one finite number per "
                         f"state (shape ({n},)), got shape {zs.shape} dtype {zs.dtype}")
    return [(norm(float(z)), np.flatnonzero(zs == z)) for z in np.unique(zs)]


def by_group(groups: list[Group], n: int, answer: Callable[[float | None, slice | np.ndarray], np.ndarray]
             ) -> np.ndarray:
    """``(n, F) float32``: ``answer(altitude, rows)`` of each group put in place (the answer
    itself for a single group)."""
    if len(groups) == 1:
        return answer(*groups[0])
    parts = [(rows, answer(z, rows)) for z, rows in groups]
    out = np.empty((n,) + parts[0][1].shape[1:], dtype=np.float32)
    for rows, values in parts:
        out[rows] = values
    return out


def memo_values(table: _StateTable, states: np.ndarray) -> np.ndarray:
    """``(n, F) float32`` of ``table`` at states ``(n, 4)`` ``x, y, heading, t`` (all known)."""
    return table.values[states[:, 3], states[:, 0], states[:, 1], states[:, 2]]
