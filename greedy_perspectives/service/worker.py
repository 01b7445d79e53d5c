"""The oracle worker: the one thread that owns the service's oracles and GL contexts.

Why one thread: an OpenGL context may only be used from the thread that made it. The
:class:`OracleWorker` thread makes one :class:`~greedy_perspectives.oracle.RewardOracle` per
scenario (so one renderer and GL context each) and is the only thread that calls them.

Contract:

- :meth:`OracleWorker.submit` (via :meth:`~OracleWorker.densities` / :meth:`~OracleWorker.image`)
  queues a job and returns a future; past ``max_pending`` queued views, or while stopping, it
  raises :class:`~.schema.ServiceBusy` (503) instead of growing the queue.
- The thread takes every waiting job, in queue order, up to ``coalesce`` views (at least one job),
  merges the parts that share a scenario, kind, camera and time step across those jobs into one
  oracle call (rows in job order), and scatters the rows back. An answer never depends on what it
  was batched with (the oracle's answers do not depend on grouping). If a merged call fails, each
  job's part is retried alone, so only the faulty job fails.
- :meth:`OracleWorker.cached_densities` answers a discrete-states job from the oracles' memory on
  the calling thread when the worker is not holding the oracle lock (never waits for it).
- Memory is bounded against any client (:meth:`OracleWorker._housekeep`): at most
  ``MAX_INLINE_CAMERAS`` inline cameras' memo tables per scenario (LRU), and a camera's
  continuous-pose memo is cleared past ``MAX_MEMO_POSES`` entries.
- :meth:`OracleWorker.stop` refuses new jobs, lets the queue drain, then closes the oracles.
"""

from __future__ import annotations

import collections
import concurrent.futures
import logging
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from ..errors import GreedyPerspectivesError
from ..geometry import SceneGeometry
from ..oracle import RewardOracle
from ..scenario import Camera, Scenario
from .answers import Faces
from .limits import COALESCE_QUERIES, MAX_INLINE_CAMERAS, MAX_MEMO_POSES, MAX_PENDING_QUERIES, START_SECONDS
from .parts import Part, covers
from .schema import ServiceBusy

__all__ = ["OracleWorker", "WorkerStats", "Job"]

log = logging.getLogger("greedy_perspectives.service")

#: ``(camera, pose (4,) float64 x, y, z, yaw, t, (width, height) px, inside)`` of an image job.
ImageArgs = tuple[Camera, np.ndarray, int, tuple[int, int], str]


@dataclass(eq=False)
class Job:
    """One request's work: density ``parts`` filling ``n`` answer rows, or one image."""

    scenario: str
    kind: Literal["densities", "image"]
    n: int  # views, for the queue bound and coalescing
    future: concurrent.futures.Future
    parts: list[Part] = field(default_factory=list)
    image: ImageArgs | None = None


@dataclass
class WorkerStats:
    """What the worker did: jobs and views answered, batches run, the largest batch."""

    jobs: int = 0
    views: int = 0
    cached_jobs: int = 0  # of ``jobs``: warm discrete-state jobs answered on the event loop (no queue)
    batches: int = 0
    oracle_calls: int = 0
    max_batch_jobs: int = 0
    failed_jobs: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


class OracleWorker:
    """One thread that owns a :class:`RewardOracle` per scenario and runs every oracle call.

    :meth:`start` creates the oracles and their GL contexts on the worker thread and raises what
    that raised (e.g. :class:`~greedy_perspectives.errors.GLUnavailableError`); :meth:`submit`
    queues a job and returns a future; :meth:`stop` lets the queue drain, then closes the oracles.
    ``cache_dir``, ``backend``, ``quiet``: passed to each :class:`RewardOracle`.
    """

    def __init__(self, scenarios: Mapping[str, Scenario], cache_dir: Any = None, backend: str | None = None,
                 quiet: bool = True, max_pending: int = MAX_PENDING_QUERIES, coalesce: int = COALESCE_QUERIES):
        self.scenarios = dict(scenarios)
        self._cache_dir, self._backend, self._quiet = cache_dir, backend, quiet
        self.max_pending, self.coalesce = max_pending, coalesce
        self._queue: collections.deque[Job] = collections.deque()
        self._cond = threading.Condition()
        # Held by the worker thread around every oracle call (and its stats), and tried without
        # blocking by :meth:`cached_densities` on the event loop: the oracles are not thread-safe.
        self._oracle_lock = threading.Lock()
        self._pending = 0
        self._busy = 0
        self._stopping = False
        self._ready = threading.Event()
        self._startup_error: BaseException | None = None
        self._thread: threading.Thread | None = None
        self._oracles: dict[str, RewardOracle] = {}
        self._robot_cameras = {name: {r.camera for r in sc.robots} for name, sc in self.scenarios.items()}
        self._inline: dict[str, collections.OrderedDict[Camera, None]] = {
            name: collections.OrderedDict() for name in self.scenarios}
        self.stats = WorkerStats()

    # -- lifetime -------------------------------------------------------------------------------

    def start(self, timeout: float = START_SECONDS) -> OracleWorker:
        """Start the thread (idempotent) and wait until its oracles and GL contexts exist."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="oracle-worker", daemon=True)
            self._thread.start()
        if not self._ready.wait(timeout):
            raise GreedyPerspectivesError(f"the oracle worker did not start within {timeout:g} s")
        if self._startup_error is not None:
            raise self._startup_error
        return self

    def stop(self, timeout: float | None = None) -> None:
        """Refuse new jobs, finish the queued ones, close the oracles and join the thread."""
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive() and self._startup_error is None

    @property
    def stopping(self) -> bool:
        return self._stopping

    @property
    def oracles(self) -> Mapping[str, RewardOracle]:
        """The oracles by scenario name (read-only; empty until :meth:`start`). Only the worker
        thread may call them; other threads may read their properties (``geometry``, ``stats``)."""
        return MappingProxyType(self._oracles)

    def faces(self, name: str) -> Faces:
        """``(areas (n_faces,) m^2, actor of each face, face names)`` of scenario ``name``: from its
        oracle's geometry once the worker runs, else from the scenario (the same faces)."""
        oracle = self._oracles.get(name)
        g = oracle.geometry if oracle is not None else SceneGeometry.from_scenario(self.scenarios[name])
        return g.face_areas, g.face_actor, g.face_names

    def status(self) -> dict[str, Any]:
        """Queue, stats and per-scenario oracle counters (a snapshot, read without locking)."""
        return {"alive": self.alive, "stopping": self._stopping, "queued_jobs": len(self._queue),
                "pending_views": self._pending, "busy_jobs": self._busy, **self.stats.as_dict(),
                "oracles": {name: o.stats.as_dict() for name, o in list(self._oracles.items())}}

    # -- submitting -----------------------------------------------------------------------------

    def submit(self, job: Job) -> concurrent.futures.Future:
        """Queue ``job``; 503 (:class:`ServiceBusy`) while stopping or past ``max_pending`` views
        (a job is always taken into an empty queue, whatever its size)."""
        with self._cond:
            if self._stopping:
                raise ServiceBusy("the service is shutting down")
            if self._pending and self._pending + job.n > self.max_pending:
                raise ServiceBusy(f"{self._pending} views are queued (limit {self.max_pending}); retry later")
            self._pending += job.n
            self._queue.append(job)
            self._cond.notify()
        return job.future

    def densities(self, scenario: str, parts: list[Part], n: int) -> concurrent.futures.Future:
        """Queue density parts; the future gives ``(n, n_faces) float32``."""
        return self.submit(Job(scenario, "densities", n, concurrent.futures.Future(), parts=parts))

    def cached_densities(self, scenario: str, parts: list[Part], n: int) -> np.ndarray | None:
        """The answer of a discrete-states job straight from the oracle's memo, on the calling
        thread, or ``None`` (then queue it): when any state is not in memory, any part is a pose
        part, or the worker holds the oracle (never waits for it). A memo lookup is a numpy
        gather that touches neither GL nor the disk, so it need not run on the worker thread; the
        lock keeps it from racing the worker's writes, evictions and stats. Same bits as
        ``RewardOracle.densities`` (which answers a fully known batch with this same gather)."""
        if (self._stopping or not self.alive or not parts
                or any(p.kind != "states" or p.actors is not None or p.inside != "blind" for p in parts)):
            return None
        if not self._oracle_lock.acquire(blocking=False):
            return None
        try:
            oracle = self._oracles.get(scenario)
            if oracle is None:
                return None
            found = []
            for p in parts:
                v = oracle.lookup(p.camera, p.rows)  # memory only: no GL, no disk
                if v is None:
                    return None
                found.append(v)
            if len(parts) == 1 and covers(parts[0], n):
                out = found[0]
            else:
                out = np.zeros((n, oracle.n_faces), dtype=np.float32)
                for p, v in zip(parts, found):
                    out[p.index] = v
            oracle.stats.hits += n
            self.stats.jobs += 1
            self.stats.views += n
            self.stats.cached_jobs += 1
            return out
        finally:
            self._oracle_lock.release()

    def image(self, scenario: str, camera: Camera, pose: np.ndarray, t: int,
              size: tuple[int, int], inside: str = "near-clip") -> concurrent.futures.Future:
        """Queue an image; the future gives ``(height, width, 3) uint8``. ``inside``: near-clip (the
        plain render, also from inside a box: what the image route always drew) or the viewer's
        run's mode."""
        return self.submit(Job(scenario, "image", 1, concurrent.futures.Future(),
                               image=(camera, pose, t, size, inside)))

    # -- the thread -----------------------------------------------------------------------------

    def _run(self) -> None:
        """The thread: make the oracles, then run batches until stopped with an empty queue."""
        if not self._open_oracles():
            return
        while True:
            batch, n = self._take_batch()
            if not batch:
                break  # stopping, and everything queued is done
            live = [j for j in batch if j.future.set_running_or_notify_cancel()]
            try:
                with self._oracle_lock:
                    self._execute(live)
            except BaseException as exc:  # never let one batch kill the worker
                log.exception("oracle worker batch failed")
                for j in live:
                    if not j.future.done():
                        j.future.set_exception(exc)
            finally:
                with self._cond:
                    self._pending -= n
                    self._busy = 0
        with self._oracle_lock:
            self._close_oracles()

    def _open_oracles(self) -> bool:
        """Make every oracle and its GL context on this thread; on failure keep the error for
        :meth:`start`, close what was made and return False."""
        try:
            for name, sc in self.scenarios.items():
                oracle = RewardOracle(sc, cache_dir=self._cache_dir, backend=self._backend, quiet=self._quiet)
                self._oracles[name] = oracle
                oracle.renderer  # noqa: B018 - create the GL context here, on the thread that will use it
        except BaseException as exc:  # reported by start()
            self._startup_error = exc
            self._close_oracles()
            self._ready.set()
            return False
        self._ready.set()
        return True

    def _take_batch(self) -> tuple[list[Job], int]:
        """Wait for work; take every waiting job up to ``coalesce`` views (at least one).
        Returns ``([], 0)`` when stopping with an empty queue."""
        with self._cond:
            while not self._queue and not self._stopping:
                self._cond.wait()
            if not self._queue:
                return [], 0
            batch = [self._queue.popleft()]
            n = batch[0].n
            while self._queue and n + self._queue[0].n <= self.coalesce:
                job = self._queue.popleft()
                n += job.n
                batch.append(job)
            self._busy = len(batch)
        return batch, n

    def _close_oracles(self) -> None:
        for oracle in self._oracles.values():
            try:
                oracle.close()
            except Exception:  # pragma: no cover - closing must not raise past shutdown
                log.exception("closing an oracle failed")

    def _call(self, scenario: str, key: tuple[str, Camera, int, bytes | None, str], rows: np.ndarray) -> np.ndarray:
        kind, camera, t, actor_bytes, inside = key
        oracle = self._oracles[scenario]
        self.stats.oracle_calls += 1
        actors = None if actor_bytes is None else np.frombuffer(actor_bytes, dtype=np.float64).reshape(-1, 3)
        if kind == "states":
            return oracle.densities(camera, rows, inside=inside, actors=actors)
        return oracle.densities_at(camera, rows, t, inside=inside, actors=actors)

    def _execute(self, batch: list[Job]) -> None:
        """Answer a batch: images one by one, densities with one oracle call per (scenario, kind,
        camera, t) over all the batch's jobs."""
        self.stats.batches += 1
        self.stats.max_batch_jobs = max(self.stats.max_batch_jobs, len(batch))
        groups: dict[tuple, list[tuple[Job, Part]]] = {}
        for job in batch:
            if job.kind == "image":
                self._run_image(job)
                continue
            for part in job.parts:
                groups.setdefault((job.scenario,) + part.key, []).append((job, part))
        outputs: dict[int, np.ndarray] = {}
        failed: dict[int, BaseException] = {}
        for gkey, members in groups.items():
            self._run_group(gkey[0], gkey[1:], members, outputs, failed)
        for job in batch:
            if job.kind == "densities":
                self._finish(job, outputs, failed)

    def _run_image(self, job: Job) -> None:
        assert job.image is not None
        try:
            camera, pose, t, size, inside = job.image
            job.future.set_result(self._oracles[job.scenario].image(camera, pose, t, size=size, inside=inside))
            self.stats.jobs += 1
        except Exception as exc:
            self.stats.failed_jobs += 1
            job.future.set_exception(exc)

    def _put(self, job: Job, part: Part, values: np.ndarray, outputs: dict[int, np.ndarray]) -> None:
        """Write one part's answer rows into its job's answer."""
        if len(job.parts) == 1 and covers(part, job.n):
            outputs[id(job)] = values  # the oracle's answer as it is: no scatter, no copy
            return
        if id(job) not in outputs:
            outputs[id(job)] = np.zeros((job.n, self._oracles[job.scenario].n_faces), dtype=np.float32)
        outputs[id(job)][part.index] = values

    def _run_group(self, scenario: str, key: tuple, members: list[tuple[Job, Part]],
                   outputs: dict[int, np.ndarray], failed: dict[int, BaseException]) -> None:
        """One oracle call for the parts of ``members`` (jobs not failed yet), rows in job order;
        if it fails, each part alone, so that only the job at fault fails."""
        live = [(j, p) for j, p in members if id(j) not in failed]
        if not live:
            return
        try:
            rows = live[0][1].rows if len(live) == 1 else np.concatenate([p.rows for _, p in live])
            values = self._call(scenario, key, rows)
            off = 0
            for j, p in live:
                self._put(j, p, values[off:off + len(p.rows)], outputs)
                off += len(p.rows)
        except Exception:
            for j, p in live:  # find the job at fault; the others still get their answers
                try:
                    self._put(j, p, self._call(scenario, key, p.rows), outputs)
                except Exception as exc:
                    failed[id(j)] = exc
        self._housekeep(scenario, key[1])

    def _finish(self, job: Job, outputs: dict[int, np.ndarray], failed: dict[int, BaseException]) -> None:
        """Resolve a densities job's future with its answer or its failure."""
        if id(job) in failed:
            self.stats.failed_jobs += 1
            job.future.set_exception(failed[id(job)])
            return
        self.stats.jobs += 1
        self.stats.views += job.n
        out = outputs.get(id(job))
        if out is None:  # a job without rows
            out = np.zeros((job.n, self._oracles[job.scenario].n_faces), dtype=np.float32)
        job.future.set_result(out)

    def _housekeep(self, scenario: str, camera: Camera) -> None:
        """Bound memory against any client: keep the memo tables of at most MAX_INLINE_CAMERAS
        inline cameras (LRU; their answers stay on disk), and clear a camera's continuous-pose memo
        past MAX_MEMO_POSES entries (recomputed or reloaded on demand, never wrong)."""
        oracle = self._oracles[scenario]
        if oracle.memo_size(camera)[1] > MAX_MEMO_POSES:
            oracle.forget(camera, poses_only=True)
        if camera in self._robot_cameras[scenario]:
            return
        lru = self._inline[scenario]
        lru[camera] = None
        lru.move_to_end(camera)
        while len(lru) > MAX_INLINE_CAMERAS:
            old, _ = lru.popitem(last=False)
            oracle.forget(old)
