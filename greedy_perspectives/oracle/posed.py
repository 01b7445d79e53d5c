"""The oracle's answers for actors at explicit poses that are no stored step of their trajectories
(a receding-horizon planner's predictions): :class:`PosedActors`, a part of
:class:`~.core.RewardOracle` (module doc there: keys, bounds, the stored-step shortcut).

Each pose set gets an in-memory table per camera key (and altitude), at most
:data:`~.memo.POSED_TABLES` of them, least recently used dropped; nothing is written to disk.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..camera import state_poses
from ..geometry import place_actors
from ..rowsets import row_sets
from .memo import POSED_TABLES, _PosedTable

if TYPE_CHECKING:
    from ..render.renderer import Renderer
    from ..scenario import Camera, Scenario
    from .pool import Job
    from .protocol import OracleStats

__all__ = ["PosedActors"]


def _own_or_first(same: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """``(n,) int64``: the step each row of ``steps (n,)`` asks a stored pose set at, ``same (k,)``
    (k >= 1) the steps that store it: the row's own step where it is one, else the first."""
    return np.where(np.isin(steps, same), steps, same[0])


class _Oracle(Protocol):
    """What :class:`PosedActors` uses of the oracle it is part of."""

    scenario: Scenario
    stats: OracleStats
    _posed: OrderedDict[tuple[str, bytes], _PosedTable]
    _stored_actors: np.ndarray  # (T, A, 3)
    _shape: tuple[int, int, int, int]  # (T, nx, ny, K)

    @property
    def n_faces(self) -> int: ...
    @property
    def face_areas(self) -> np.ndarray: ...
    @property
    def renderer(self) -> Renderer: ...
    def camera_key(self, camera: Camera, inside: str = "blind", altitude: float | None = None) -> str: ...
    def _posed_table(self, camera: Camera, actors: np.ndarray, inside: str,
                     altitude: float | None = None) -> _PosedTable: ...
    def _render_posed(self, camera: Camera, poses: np.ndarray, actors: np.ndarray, inside: str) -> np.ndarray: ...
    def _render_jobs(self, camera: Camera, jobs: list[Job], inside: str) -> list[np.ndarray]: ...
    def _stored_steps(self, actors: np.ndarray) -> np.ndarray: ...
    def _stored_step(self, actors: np.ndarray, prefer: int | None = None) -> int | None: ...
    def _posed_densities(self, camera: Camera, parts: list[tuple[np.ndarray, np.ndarray]], inside: str,
                         altitude: float | None) -> list[np.ndarray]: ...
    def _stored_rows(self, camera: Camera, states: np.ndarray, at: np.ndarray, part: np.ndarray, inside: str,
                     altitude: float | None) -> np.ndarray: ...
    def densities(self, robot: int | Camera, states: np.ndarray, inside: str = "blind",
                  actors: np.ndarray | None = None, altitude: float | None = None) -> np.ndarray: ...


class PosedActors:
    """Queries with the actors at explicit poses (part of :class:`~.core.RewardOracle`)."""

    def _stored_steps(self: _Oracle, actors: np.ndarray) -> np.ndarray:
        """``(k,) int64``: the steps whose stored actor poses equal ``actors (A, 3)`` exactly."""
        return np.flatnonzero((self._stored_actors == actors[None]).all(axis=(1, 2)))

    def _stored_step(self: _Oracle, actors: np.ndarray, prefer: int | None = None) -> int | None:
        """A step whose stored actor poses equal ``actors (A, 3)`` exactly: ``prefer`` (the queried
        step) if it is one, else the first (:func:`_own_or_first`); None if there is none."""
        same = self._stored_steps(actors)
        if not len(same):
            return None
        return int(_own_or_first(same, np.array([-1 if prefer is None else prefer]))[0])

    def _posed_table(self: _Oracle, camera: Camera, actors: np.ndarray, inside: str,
                     altitude: float | None = None) -> _PosedTable:
        key = (self.camera_key(camera, inside, altitude), actors.tobytes())
        table = self._posed.get(key)
        if table is None:
            table = self._posed[key] = _PosedTable(self._shape[1:], self.n_faces)
            while len(self._posed) > POSED_TABLES:
                self._posed.popitem(last=False)
        else:
            self._posed.move_to_end(key)
        return table

    def _render_posed(self: _Oracle, camera: Camera, poses: np.ndarray, actors: np.ndarray, inside: str) -> np.ndarray:
        t0 = time.perf_counter()
        tris, corners = place_actors(self.scenario.actors, actors)
        counts = self.renderer.counts_posed(camera, poses, tris, corners, inside=inside)
        self.stats.render_seconds += time.perf_counter() - t0
        self.stats.render_calls += 1
        return (counts * camera.count_scale / self.face_areas).astype(np.float32)

    def _posed_densities(self: _Oracle, camera: Camera, parts: list[tuple[np.ndarray, np.ndarray]], inside: str,
                         altitude: float | None) -> list[np.ndarray]:
        """:meth:`densities` for ``parts``, each ``(states (n_i, 4) checked, actors (A, 3))`` with the
        actors at poses that are no stored step, each pose set once. The misses of every part are
        one job list, so both render processes share them."""
        tables = [self._posed_table(camera, actors, inside, altitude) for _, actors in parts]
        jobs: list[Job] = []
        places: list[tuple[_PosedTable, np.ndarray]] = []
        for (states, actors), table in zip(parts, tables):
            known = table.index[states[:, 0], states[:, 1], states[:, 2]] >= 0
            n_missing = int((~known).sum())
            self.stats.hits += len(states) - n_missing
            self.stats.misses += n_missing
            if n_missing:
                miss = states[~known]
                flat = np.unique(np.ravel_multi_index((miss[:, 0], miss[:, 1], miss[:, 2]), self._shape[1:]))
                sel = np.stack(np.unravel_index(flat, self._shape[1:]), axis=1)  # (m, 3) rows in C order, each once
                poses = state_poses(self.scenario.world, self._shape[3], sel, altitude)
                jobs.append((poses, 0, place_actors(self.scenario.actors, actors)))
                places.append((table, sel))
        for (table, sel), values in zip(places, self._render_jobs(camera, jobs, inside), strict=True):
            table.index[sel[:, 0], sel[:, 1], sel[:, 2]] = len(table.values) + np.arange(len(sel))
            table.values = np.concatenate([table.values, values])
        return [table.values[table.index[st[:, 0], st[:, 1], st[:, 2]]] for (st, _), table in zip(parts, tables)]

    def _actor_rows(self: _Oracle, camera: Camera, states: np.ndarray, actors: np.ndarray, inside: str,
                    altitude: float | None) -> np.ndarray:
        """:meth:`densities` of ``states (n, 4)`` (checked) with one actor pose set per row,
        ``actors (n, A, 3)`` (checked): a set that is a stored step is asked as that step's states
        (each row's own step where the set is stored there, as :meth:`densities` prefers), the
        other sets are :meth:`_posed_densities` in one batch. The rows of every stored set are
        one query (:meth:`_stored_rows`), so their misses are one job list too."""
        sets, inverse = row_sets(actors.reshape(len(actors), -1))
        out = np.empty((len(states), self.n_faces), dtype=np.float32)
        posed: list[tuple[np.ndarray, np.ndarray]] = []
        at = np.empty(len(states), dtype=states.dtype)  # a stored set's rows: the step asked
        stored: list[np.ndarray] = []  # rows of the stored sets, in set order
        for g, flat in enumerate(sets):
            rows = np.flatnonzero(inverse == g)
            poses = flat.reshape(actors.shape[1:])
            same = self._stored_steps(poses)
            if not len(same):
                posed.append((rows, poses))
                continue
            stored.append(rows)
            at[rows] = _own_or_first(same, states[rows, 3])
        if stored:
            rows = np.concatenate(stored)
            part = np.repeat(np.arange(len(stored)), [len(r) for r in stored])
            out[rows] = self._stored_rows(camera, states[rows], at[rows], part, inside, altitude)
        values = self._posed_densities(camera, [(states[rows], poses) for rows, poses in posed], inside, altitude)
        for (rows, _), v in zip(posed, values, strict=True):
            out[rows] = v
        return out

    def _stored_rows(self: _Oracle, camera: Camera, states: np.ndarray, at: np.ndarray, part: np.ndarray,
                     inside: str, altitude: float | None) -> np.ndarray:
        """:meth:`densities` of ``states (n, 4)`` asked at stored steps ``at (n,)`` in one query;
        ``part (n,)``: each row's pose set, in set order. Counted as one query per (set, own step)
        in that order would count them: a state that an earlier (set, step) asks is a hit and not
        asked again; the rest, duplicates within one (set, step) included, go to :meth:`densities`
        together, so that their misses are one job list. Where every row is asked at its own step
        (scripted predictions), no two (set, step) share a state: one set is stored at a step."""
        q = np.concatenate([states[:, :3], at[:, None]], axis=1)
        if np.array_equal(at, states[:, 3]):
            return self.densities(camera, q, inside, altitude=altitude)
        group = part * self._shape[0] + states[:, 3]  # ordered as (set, step)
        flat = np.ravel_multi_index((at, q[:, 0], q[:, 1], q[:, 2]), self._shape)
        order = np.lexsort((group, flat))  # by state, then by (set, step)
        run = np.r_[True, flat[order][1:] != flat[order][:-1]]
        src = np.empty(len(q), dtype=np.int64)
        src[order] = order[np.maximum.accumulate(np.where(run, np.arange(len(q)), 0))]  # each state's first row
        asked = group == group[src]  # the rows of the (set, step) that first asks their state
        out = np.empty((len(q), self.n_faces), dtype=np.float32)
        out[asked] = self.densities(camera, q[asked], inside, altitude=altitude)
        self.stats.hits += int((~asked).sum())
        out[~asked] = out[src[~asked]]
        return out

    def _posed_densities_at(self: _Oracle, camera: Camera, poses: np.ndarray, actors: np.ndarray,
                            inside: str) -> np.ndarray:
        """:meth:`densities_at` for actors at poses that are no stored step (poses already checked)."""
        table = self._posed_table(camera, actors, inside)
        keys = [p.tobytes() for p in poses]
        missing = list(dict.fromkeys(k for k in keys if k not in table.poses))
        n_hits = sum(k in table.poses for k in keys)
        self.stats.hits += n_hits
        self.stats.misses += len(keys) - n_hits
        if missing:
            first = {k: i for i, k in reversed(list(enumerate(keys)))}
            values = self._render_posed(camera, poses[[first[k] for k in missing]], actors, inside)
            table.poses.update(zip(missing, values))
        return np.stack([table.poses[k] for k in keys]) if keys else np.zeros((0, self.n_faces), np.float32)
