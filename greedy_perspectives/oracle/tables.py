"""The oracle's memo tables and their disk chunks: :class:`MemoTables`, a part of
:class:`~.core.RewardOracle`.

One dense table per camera key (and altitude) is made on first use and filled from the chunks the
disk store (:class:`~.store.ChunkStore`) holds for that key (:meth:`~MemoTables._table`); chunks
written later by other processes are read when a query misses (:meth:`~MemoTables._refresh`), and
many small ones are compacted into one. New answers go to disk as one chunk per query and table
(:meth:`~MemoTables._persist`); a disk that refuses turns the disk cache off with one warning
instead of stopping a plan. A chunk whose states are out of range is moved aside as damaged.
:meth:`~MemoTables.lookup`, :meth:`~MemoTables.memo_size` and :meth:`~MemoTables.forget` read and
bound what memory holds. Answers never depend on what was loaded when: a table entry is the
rendered answer, from this process or from disk.
"""

from __future__ import annotations

import logging
from collections import OrderedDict
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..scenario import Camera, check_states
from .memo import _pose_keys, _PosedTable, _StateTable
from .protocol import INSIDE_MODES
from .store import COMPACT_AT, ChunkStore

if TYPE_CHECKING:
    from ..scenario import Scenario
    from .protocol import OracleStats

__all__ = ["MemoTables"]

log = logging.getLogger("greedy_perspectives.oracle")


class _Oracle(Protocol):
    """What :class:`MemoTables` uses of the oracle it is part of."""

    scenario: Scenario
    stats: OracleStats
    cache_dir: Path | None
    _store: ChunkStore | None
    _quiet: bool
    _tables: dict[str, _StateTable]
    _camera_of_key: dict[str, str]
    _posed: OrderedDict[tuple[str, bytes], _PosedTable]
    _shape: tuple[int, int, int, int]  # (T, nx, ny, K)

    @property
    def n_faces(self) -> int: ...
    def camera_of(self, robot: int | Camera) -> Camera: ...
    def camera_key(self, camera: Camera, inside: str = "blind", altitude: float | None = None) -> str: ...
    def _table(self, camera: Camera, inside: str = "blind", altitude: float | None = None) -> _StateTable: ...
    def _load(self, table: _StateTable) -> None: ...


class MemoTables:
    """The memo tables and the disk cache (part of :class:`~.core.RewardOracle`; module doc)."""

    cache_dir: Path | None  # the disk cache's folder; None: memory only (or turned off by a refusing disk)
    _store: ChunkStore | None

    def _table(self: _Oracle, camera: Camera, inside: str = "blind", altitude: float | None = None) -> _StateTable:
        key = self.camera_key(camera, inside, altitude)
        table = self._tables.get(key)
        if table is None:
            table = self._tables[key] = _StateTable(key, self._shape, self.n_faces)
            self._load(table)
        return table

    def _refresh(self: _Oracle, table: _StateTable) -> bool:
        """Load chunks that other processes wrote since this table was loaded; True if any."""
        before = len(table.seen)
        self._load(table)
        return len(table.seen) > before

    def _load(self: _Oracle, table: _StateTable) -> None:
        """Read the table's new chunks from disk; compact them once there are many."""
        if self._store is None:
            return
        loaded = []
        for chunk in self._store.read_new(table.key, table.seen):
            if chunk.kind == "states":
                s = chunk.rows.astype(np.int64)
                try:
                    check_states(self.scenario, s)
                except ValueError as exc:
                    self._store.mark_corrupt(chunk.path, ValueError(f"state out of range: {exc}"))
                    continue
                table.values[s[:, 3], s[:, 0], s[:, 1], s[:, 2]] = chunk.values
                table.known[s[:, 3], s[:, 0], s[:, 1], s[:, 2]] = True
            else:
                prow = np.asarray(chunk.rows, dtype=np.float64)  # (n, 5) t, x, y, z, yaw
                for tt in np.unique(prow[:, 0]):
                    sel = prow[:, 0] == tt
                    table.poses.update(zip(_pose_keys(int(tt), prow[sel, 1:]), chunk.values[sel]))
            self.stats.disk_loaded += len(chunk.rows)
            loaded.append(chunk.path)
        if len(loaded) >= COMPACT_AT:
            t, x, y, h = np.nonzero(table.known)
            states = np.stack([x, y, h, t], axis=1).astype(np.int32)
            merged = [("states", states, table.values[t, x, y, h])]
            if table.poses:
                rows = np.array([np.frombuffer(k, dtype=np.float64) for k in table.poses])
                merged.append(("poses", rows, np.stack(list(table.poses.values()))))
            table.seen.update(self._store.replace(table.key, merged, loaded))

    def _persist(self: _Oracle, table: _StateTable, kind: str, rows: np.ndarray, values: np.ndarray) -> None:
        """Write new answers as one chunk; a disk that refuses turns the disk cache off (logged)."""
        if self._store is None or not len(rows):
            return
        try:
            table.seen.add(self._store.write(table.key, kind, rows, values))
        except OSError as exc:  # a full or read-only disk must not stop planning
            if not self._quiet:
                log.warning("greedy-perspectives: cannot write the oracle cache in %s (%s)", self.cache_dir, exc)
            self.cache_dir, self._store = None, None

    def lookup(self: _Oracle, robot: int | Camera, states: np.ndarray, inside: str = "blind") -> np.ndarray | None:
        """:meth:`densities` from memory only: ``(n, n_faces) float32`` if every state ``(n, 4)``
        (already validated) is memoised, else ``None``. Touches neither GL nor the disk, so a
        caller that serialises access to the oracle may run it on any thread. It does not count
        hits (the caller may combine several lookups into one answer)."""
        table = self._tables.get(self.camera_key(self.camera_of(robot), inside))  # never creates one
        if table is None:
            return None
        x, y, h, t = states[:, 0], states[:, 1], states[:, 2], states[:, 3]
        if not table.known[t, x, y, h].all():
            return None
        return table.values[t, x, y, h]

    def memo_size(self: _Oracle, camera: int | Camera) -> tuple[int, int]:
        """``(discrete states, continuous poses)`` held in memory for ``camera`` (``inside="blind"``)."""
        table = self._tables.get(self.camera_key(self.camera_of(camera)))
        return (0, 0) if table is None else (int(table.known.sum()), len(table.poses))

    def forget(self: _Oracle, camera: int | Camera, poses_only: bool = False) -> None:
        """Drop ``camera``'s in-memory answers (all, or only the continuous poses; every inside
        mode) to bound memory, never wrong. All: the table goes, and its answers are reloaded
        from disk when the camera is next asked. Poses only: the pose chunks already read stay
        marked as read, so a forgotten pose asked again is rendered again (one pose), never the
        trigger for reloading every pose chunk on disk (which would undo the bound: each miss
        past the bound reloaded about a million entries)."""
        for inside in INSIDE_MODES:
            key = self.camera_key(self.camera_of(camera), inside)
            if poses_only:
                table = self._tables.get(key)
                if table is not None:
                    table.poses.clear()
            else:  # the flight altitude's table and every other altitude level's
                for level_key in [k for k in self._tables if self._camera_of_key.get(k) == key]:
                    del self._tables[level_key]
            for posed_key in [k for k in self._posed if self._camera_of_key.get(k[0]) == key]:
                del self._posed[posed_key]
