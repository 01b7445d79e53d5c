"""The cached reward oracle: pixel densities per actor face for any camera pose and time step.

``RewardOracle(scenario)`` implements :class:`~.protocol.DensityOracle`:

- :meth:`~RewardOracle.densities` for discrete states ``(x, y, heading, t)`` of a robot, and
- :meth:`~RewardOracle.densities_at` for continuous poses ``(x, y, z, yaw)`` of any camera,

as ``(n, n_faces) float32`` arrays in px/m^2: ``count(f) * count_scale / area(f)`` (paper eq.
pixels; REFERENCE.md "Rendering"). :meth:`~RewardOracle.image` is the first-person colour view.
The reward maths on top of densities lives in :mod:`greedy_perspectives.rewards`.

Answers are memoised per camera model and persisted on disk (default
``~/.cache/greedy-perspectives``, or ``$GREEDY_PERSPECTIVES_CACHE``; see :mod:`.store`), under a
key that hashes everything that changes them: the drawn geometry (height map, actor meshes and
trajectories), the camera model (intrinsics, tilt, render scale, near, far), the shader sources,
the Python sources that decide the answer (:data:`CODE_FILES`, digested by :func:`code_digest`, so
a culling or renderer edit cannot serve stale answers) and :data:`RENDERER_VERSION`. Robots with
the same camera share entries; robots with different cameras (the shipped tilts 1.2 and 1.4) never
do (the authors' cache, keyed by state only, shares them). Each distinct state or pose is rendered
once per camera; within a query, misses are rendered in one batch per time step and altitude.
Answers never depend on the order of queries.

Actors at explicit poses (``actors=``, ``(n_actors, 3)`` ``x, y, theta`` for the step, checked by
:func:`~greedy_perspectives.scenario.check_actor_poses`; a predicted step of a receding-horizon
planner): the answer depends on the poses drawn, not on the step, so the actor part of the key is
the poses themselves. Poses equal (bit for bit) to a stored step ``s`` of the trajectories are
answered from step ``s``'s entries (memory and disk, as ``t = s``); any other pose set gets its own
in-memory table keyed by camera key + the poses' float64 bytes (a repeated prediction hits; a
different one can never return another's answer). Those tables are not written to disk and at
most :data:`POSED_TABLES` are kept (least recently used dropped; dropped answers are recomputed).

Warnings (a damaged cache file, a cache folder that cannot be written) go to the
``greedy_perspectives.oracle`` logger; ``quiet=True`` silences them.

Two parts of the class live in modules of their own: the memo tables and their disk chunks
(:class:`~.tables.MemoTables`) and the queries with actors at explicit poses
(:class:`~.posed.PosedActors`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from collections import OrderedDict
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..camera import state_poses
from ..geometry import SceneGeometry
from ..render.programs import shader_digest
from ..render.renderer import Renderer
from ..rewards import marginal_gain, view_reward
from ..scenario import Camera, Scenario, check_actor_poses, check_actor_rows, check_poses, check_states
from .key import CACHE_ENV, CODE_FILES, RENDERER_VERSION, code_digest, default_cache_dir
from .memo import (
    _pose_keys,
    _PosedTable,
    _StateTable,
    altitude_groups,
    by_group,
    check_altitude,
    memo_values,
)
from .pool import Job, RenderPool, render_job
from .posed import PosedActors
from .protocol import INSIDE_MODES, OracleStats
from .store import ChunkStore
from .tables import MemoTables

__all__ = ["RewardOracle", "default_cache_dir", "CACHE_ENV", "RENDERER_VERSION", "CODE_FILES", "code_digest"]

log = logging.getLogger("greedy_perspectives.oracle")

class RewardOracle(PosedActors, MemoTables):
    """Per-face pixel densities for a scenario's cameras, cached in memory and on disk.

    ``cache_dir``: a folder, ``None`` (or ``True``) for :func:`default_cache_dir`, or ``False``
    for memory only. ``backend`` / ``reduction``: passed to the
    :class:`~greedy_perspectives.render.Renderer`, which is created on the first cache miss and
    owned by the oracle (close it with :meth:`close` or use the oracle as a context manager).
    ``renderer``: use this renderer instead (it must draw the same geometry); the oracle does not
    close it. ``quiet``: log no warnings. ``render_processes=2``: a query's misses of several time
    steps are rendered in this process and a helper process (:mod:`.pool`; the same answers bit
    for bit), which starts with the oracle.
    """

    def __init__(self, scenario: Scenario, cache_dir: str | os.PathLike | None | bool = None,
                 backend: str | None = None, reduction: str = "readback", quiet: bool = False,
                 renderer: Renderer | None = None, render_processes: int = 1):
        if render_processes not in (1, 2):
            raise ValueError(f"render_processes must be 1 or 2, got {render_processes!r}")
        self.scenario = scenario
        self._render_processes = render_processes
        self._pool: RenderPool | None = None
        self.geometry = SceneGeometry.from_scenario(scenario)
        self.stats = OracleStats()
        self._backend = backend
        self._reduction = reduction
        self._renderer = renderer
        self._owns_renderer = renderer is None
        self._geometry_digest = self.geometry.digest()
        if renderer is not None and renderer.geometry.digest() != self._geometry_digest:
            raise ValueError("the given renderer draws a different scene")
        self._quiet = quiet
        if cache_dir is False:
            self.cache_dir: Path | None = None
        elif cache_dir is None or cache_dir is True:
            self.cache_dir = default_cache_dir()
        else:
            self.cache_dir = Path(cache_dir)
        self._store = None if self.cache_dir is None else ChunkStore(
            self.cache_dir, self.n_faces, quiet=quiet, on_corrupt=lambda path: self.stats.corrupt_chunks.append(path))
        self._tables: dict[str, _StateTable] = {}
        self._camera_of_key: dict[str, str] = {}  # key of any altitude -> the camera's flight key
        self._posed: OrderedDict[tuple[str, bytes], _PosedTable] = OrderedDict()
        self._stored_actors = np.stack([a.trajectory for a in scenario.actors], axis=1)  # (T, A, 3)
        self._shader_digest = shader_digest()
        self._code_digest = code_digest()
        nx, ny = scenario.world.shape
        self._shape = (scenario.horizon, nx, ny, scenario.motion.headings)  # (T, nx, ny, K)
        if render_processes == 2:  # started now, so that it is ready by the first large query
            self._pool = RenderPool(self.geometry, backend=backend, reduction=reduction)

    # -- properties -----------------------------------------------------------------------------

    @property
    def n_faces(self) -> int:
        """Number of actor faces."""
        return self.geometry.n_faces

    @property
    def face_areas(self) -> np.ndarray:
        """``(n_faces,) float64`` m^2."""
        return self.geometry.face_areas

    @property
    def face_actor(self) -> np.ndarray:
        """``(n_faces,) int64`` actor index of each face."""
        return self.geometry.face_actor

    @property
    def renderer(self) -> Renderer:
        """The oracle's renderer (created on first use). Prefer :meth:`image` and the queries."""
        if self._renderer is None:
            self._renderer = Renderer(self.geometry, backend=self._backend, reduction=self._reduction)
            self._owns_renderer = True
        return self._renderer

    def camera_of(self, robot: int | Camera) -> Camera:
        """``robot``'s camera (a robot index in ``0..n_robots-1``), or ``robot`` if it is a Camera."""
        if isinstance(robot, Camera):
            return robot
        if isinstance(robot, (int, np.integer)) and not isinstance(robot, bool) and 0 <= robot < self.scenario.n_robots:
            return self.scenario.robots[int(robot)].camera
        raise ValueError(f"robot must be an index in 0..{self.scenario.n_robots - 1} or a Camera, got {robot!r}")

    def camera_key(self, camera: Camera, inside: str = "blind", altitude: float | None = None) -> str:
        """The cache key of ``camera`` in this scenario: a SHA-256 of everything that changes answers.
        ``altitude``: the discrete states' altitude level (m) when it is not the flight altitude
        (the flight altitude's key is the same with or without levels)."""
        if inside not in INSIDE_MODES:
            raise ValueError(f"inside must be one of {INSIDE_MODES}, got {inside!r}")
        desc: dict[str, object] = {
            "version": RENDERER_VERSION,
            "geometry": self._geometry_digest,
            "shaders": self._shader_digest,
            "code": self._code_digest,
            "camera": [camera.focal, camera.width, camera.height, camera.tilt, camera.render_scale,
                       camera.near, camera.far],
            "grid": [self.scenario.world.grid_size, self.scenario.world.flight_altitude,
                     self.scenario.motion.headings],
        }
        if inside != "blind":
            desc["inside"] = inside
        key = hashlib.sha256(json.dumps(desc, sort_keys=True).encode()).hexdigest()
        # an altitude level's key is remembered with its camera's, so forget() drops every level
        if altitude is not None and altitude != self.scenario.world.flight_altitude:
            desc["altitude"] = check_altitude(altitude)
            level_key = hashlib.sha256(json.dumps(desc, sort_keys=True).encode()).hexdigest()
            self._camera_of_key[level_key] = key
            return level_key
        self._camera_of_key[key] = key
        return key

    # -- queries --------------------------------------------------------------------------------

    def densities(self, robot: int | Camera, states: ArrayLike, inside: str = "blind",
                  actors: ArrayLike | None = None, altitude: float | ArrayLike | None = None) -> np.ndarray:
        """``(n, n_faces) float32`` px/m^2 seen by ``robot``'s camera from discrete states ``(n, 4)``
        = ``x, y, heading, t``. The pose is the cell centre at ``altitude`` (m; ``None``: the flight
        altitude; an ``(n,)`` array: one altitude per row). Each altitude has its own dense memo
        and its answers equal :meth:`densities_at` at those poses bit for bit; the misses of every
        altitude of a query are rendered in one batch list (one job per altitude and step).
        ``inside``: what a camera inside an obstacle sees (see :data:`INSIDE_MODES`). ``actors``:
        draw the actors at these poses ``(n_actors, 3)`` ``x, y, theta`` (m, m, rad) for every row
        instead of at step ``t`` of their trajectories (``t`` is then only range-checked), or
        ``(n, n_actors, 3)``, one pose set per row: each distinct set as if asked alone, and the
        misses of every set rendered as one job list (both render processes share them).
        ``ValueError`` (from :func:`~greedy_perspectives.scenario.check_states` /
        ``check_actor_poses``) for a bad shape, dtype or range, or an altitude that is not a finite
        number."""
        camera = self.camera_of(robot)
        st: np.ndarray = check_states(self.scenario, states)
        groups = altitude_groups(altitude, len(st), self.scenario.world.flight_altitude)
        if actors is not None:
            placed = check_actor_rows(self.scenario, actors, len(st))
            if placed.ndim == 3:  # one pose set per row
                return by_group(groups, len(st), lambda z, rows: self._actor_rows(camera, st[rows], placed[rows],
                                                                                  inside, z))
            ts = np.unique(st[:, 3])
            step = self._stored_step(placed, int(ts[0]) if len(ts) == 1 else None)
            if step is None:
                return by_group(groups, len(st), lambda z, rows: self._posed_densities(
                    camera, [(st[rows], placed)], inside, z)[0])
            st = np.concatenate([st[:, :3], np.full((len(st), 1), step, dtype=st.dtype)], axis=1)
        tables = [self._table(camera, inside, z) for z, _ in groups]
        jobs: list[Job] = []
        places: list[tuple[_StateTable, np.ndarray, int]] = []
        for (z, rows), table in zip(groups, tables):
            for sel, tt in self._missing(table, st[rows]):
                jobs.append((state_poses(self.scenario.world, self._shape[3], sel, z), tt, None))
                places.append((table, sel, tt))
        for (table, sel, tt), values in zip(places, self._render_jobs(camera, jobs, inside), strict=True):
            table.values[tt, sel[:, 0], sel[:, 1], sel[:, 2]] = values
            table.known[tt, sel[:, 0], sel[:, 1], sel[:, 2]] = True
            full = np.concatenate([sel, np.full((len(sel), 1), tt)], axis=1)
            self._persist(table, "states", full.astype(np.int32), values)
        by_table = dict(zip((z for z, _ in groups), tables))
        return by_group(groups, len(st), lambda z, rows: memo_values(by_table[z], st[rows]))

    def _missing(self, table: _StateTable, states: np.ndarray) -> list[tuple[np.ndarray, int]]:
        """The states ``(n, 4)`` that ``table`` does not hold, as ``[(x, y, heading rows (m, 3), t),
        ...]``: one per time step, each state once, in (t, x, y, heading) order (a sort of their
        flat indices into the memo); counts hits and misses."""
        x, y, h, t = states[:, 0], states[:, 1], states[:, 2], states[:, 3]
        known = table.known[t, x, y, h]
        if not known.all() and self._refresh(table):  # another process may have them
            known = table.known[t, x, y, h]
        n_missing = int((~known).sum())
        self.stats.hits += len(states) - n_missing
        self.stats.misses += n_missing
        if not n_missing:
            return []
        flat = np.unique(np.ravel_multi_index((t[~known], x[~known], y[~known], h[~known]), self._shape))
        tt_all, *xyh = np.unravel_index(flat, self._shape)
        steps, first = np.unique(tt_all, return_index=True)
        return list(zip(np.split(np.stack(xyh, axis=1), first[1:]), steps.tolist()))

    def densities_at(self, camera: int | Camera, poses: ArrayLike, t: int, inside: str = "blind",
                     actors: ArrayLike | None = None) -> np.ndarray:
        """``(n, n_faces) float32`` px/m^2 seen by ``camera`` (a robot index or a Camera) from
        continuous poses ``(n, 4)`` = ``x, y, z, yaw`` (m, m, m, rad) at time step ``t``.
        ``inside``: what a camera inside an obstacle sees (see :data:`INSIDE_MODES`). ``actors``:
        as for :meth:`densities` (``t`` is then only range-checked). Any finite pose is answered
        (``check_poses(..., box=False)``); ``ValueError`` for bad input."""
        cam = self.camera_of(camera)
        poses = check_poses(self.scenario, poses, t, box=False)
        if actors is not None:
            placed = check_actor_poses(self.scenario, actors)
            step = self._stored_step(placed, int(t))
            if step is None:
                return self._posed_densities_at(cam, poses, placed, inside)
            t = step
        table = self._table(cam, inside)
        keys = _pose_keys(int(t), poses)
        missing = [i for i, k in enumerate(keys) if k not in table.poses]
        if missing and self._refresh(table):
            missing = [i for i, k in enumerate(keys) if k not in table.poses]
        self.stats.hits += len(poses) - len(missing)
        self.stats.misses += len(missing)
        if missing:
            uniq = list(dict.fromkeys(keys[i] for i in missing))
            first = {k: i for i, k in reversed(list(enumerate(keys)))}
            sel = poses[[first[k] for k in uniq]]
            values = self._render(cam, sel, int(t), inside)
            for k, v in zip(uniq, values):
                table.poses[k] = v
            rows = np.concatenate([np.full((len(sel), 1), float(t)), sel], axis=1)
            self._persist(table, "poses", rows, values)
        if not keys:
            return np.empty((0, self.n_faces), dtype=np.float32)
        return np.stack([table.poses[k] for k in keys]).astype(np.float32, copy=False)

    def image(self, camera: int | Camera, pose: ArrayLike, t: int, size: tuple[int, int] | None = None,
              inside: str = "blind") -> np.ndarray:
        """``(height, width, 3) uint8`` first-person colour view of ``camera`` (a robot index or a
        Camera) from ``pose (4,)`` ``x, y, z, yaw`` (m, m, m, rad) at step ``t``, top row first:
        actors coloured per actor with face shading, the map shaded by height, sky blue.
        ``size``: ``(width, height)`` px, default the camera's render size. ``inside``: what a
        camera inside a map box shows: ``blind`` (the default, as for :meth:`densities_at`) an
        all-black frame, ``near-clip`` the plain render (the window the near plane cuts into the
        box's faces). For a camera outside every box both modes give the plain render."""
        cam = self.camera_of(camera)
        if inside not in INSIDE_MODES:
            raise ValueError(f"inside must be one of {INSIDE_MODES}, got {inside!r}")
        p = check_poses(self.scenario, np.asarray(pose, dtype=np.float64).reshape(1, -1), t, box=False)
        rgb = self.renderer.image(cam, p[0], int(t), size=size)
        if inside == "blind" and self.renderer.inside_obstacle(p)[0]:
            rgb[:] = 0
        return rgb

    def _render(self, camera: Camera, poses: np.ndarray, t: int, inside: str) -> np.ndarray:
        return self._render_jobs(camera, [(poses, t, None)], inside)[0]

    def _render_jobs(self, camera: Camera, jobs: list[Job], inside: str) -> list[np.ndarray]:
        """Densities of each ``(poses, t, placed)`` job (:data:`.pool.Job`; both processes with
        ``render_processes=2``)."""
        t0 = time.perf_counter()

        def here(cam: Camera, job: Job, ins: str) -> np.ndarray:
            return render_job(self.renderer, cam, job, ins)

        counts = self._pool.counts(camera, jobs, inside, here) if self._pool is not None else [
            here(camera, job, inside) for job in jobs]
        self.stats.render_seconds += time.perf_counter() - t0
        self.stats.render_calls += len(jobs)
        return [(c * camera.count_scale / self.face_areas).astype(np.float32) for c in counts]

    # -- lifetime -------------------------------------------------------------------------------

    def wait_for_render_helper(self, timeout: float = 60.0) -> bool:
        """Block until the helper render process of ``render_processes=2`` is ready (at most
        ``timeout`` s); whether it is. For benchmarks that time queries without its start-up:
        queries never wait for it (this process renders until the helper is ready)."""
        return self._pool is not None and self._pool.wait_ready(timeout)

    def close(self) -> None:
        """Release the renderer if the oracle owns it (the cache is already on disk); idempotent."""
        if self._renderer is not None and self._owns_renderer:
            self._renderer.close()
        self._renderer = None
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def __enter__(self) -> RewardOracle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- rewards (old spellings; the maths is in greedy_perspectives.rewards) -------------------

    view_reward = staticmethod(view_reward)
    marginal_gain = staticmethod(marginal_gain)
