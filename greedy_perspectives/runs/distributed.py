"""Running a sweep's runs on a distributed engine: ``--executor ray``.

:func:`~greedy_perspectives.runs.sweep.sweep` decides what is left to do (resume) and calls
:func:`run_distributed` with those tasks only. Each Ray *actor* is one long-lived worker process
holding a :class:`~greedy_perspectives.runs.worker.Worker`: its loaded scenarios, reward oracles
and headless GL context stay alive between the runs it is given, exactly like a local worker
process, and it writes each run's JSON and CSV itself, atomically, into the sweep's ``runs/``
folder. Runs are handed out by the same :class:`~greedy_perspectives.runs.queue.WorkQueue` as the
local pool. The folder (and relative scenario paths) must be reachable under the same absolute
path on every node: on a remote cluster, put ``--out`` (and ``--cache-dir``) on a shared
filesystem (``docs/scaling.md``). A run reported done whose JSON the driver cannot see is reported
as failed with that explanation.

The GL backend and the oracle cache folder reach each actor as constructor arguments; the
driver's GL/Mesa environment settings (:func:`forwarded_environment`) are passed along too, since a
remote node does not inherit the driver's environment.

Ray is an optional dependency: ``pip install 'greedy-perspectives[ray]'``.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..errors import GreedyPerspectivesError
from .queue import WorkQueue
from .tasks import Task, load_name

__all__ = ["run_distributed", "EXECUTORS", "RAY_HINT", "forwarded_environment"]

EXECUTORS = ("ray",)
RAY_HINT = "install the Ray extra: pip install 'greedy-perspectives[ray]'"
#: Environment variables the driver passes on to every Ray worker (a remote node does not inherit
#: the driver's environment): the package's own settings and the GL/Mesa settings.
_FORWARD_PREFIXES = ("GREEDY_PERSPECTIVES_", "GLCONTEXT_")
_FORWARD_NAMES = ("EGL_PLATFORM", "LP_NUM_THREADS", "MESA_GL_VERSION_OVERRIDE", "GALLIUM_DRIVER")
#: Object store of a local Ray instance: runs pass only small tuples (Ray's default is 30% of the
#: memory). Ray's minimum, 75 MB, exceeds Docker's default 64 MB /dev/shm: give the container
#: ``--shm-size=256m``, or Ray puts it in /tmp and warns (harmless here).
_OBJECT_STORE = 200 * 1024 * 1024
#: Seconds the driver waits for a finished run's JSON to appear (a shared filesystem may lag).
_VISIBLE_WAIT = 10.0
#: Seconds the driver waits for its actors to close their oracles at the end.
_CLOSE_WAIT = 30.0


def forwarded_environment() -> dict[str, str]:
    """The driver's environment variables that Ray workers get (see ``_FORWARD_*``)."""
    return {k: v for k, v in os.environ.items() if k.startswith(_FORWARD_PREFIXES) or k in _FORWARD_NAMES}


def run_distributed(executor: str, tasks: list[Task], folder: str, workers: int, backend: str | None = None,
                    cache_dir: str | os.PathLike[str] | None = None,
                    address: str | None = None) -> Iterator[tuple[str, str | None]]:
    """Run ``tasks`` with ``executor``, writing each run into ``folder``; yield ``(stem, error)``
    per run as it finishes (``error`` is None on success), in completion order. ``address``: the
    Ray cluster (``None``: ``$RAY_ADDRESS``, else a private local Ray with ``workers`` CPUs)."""
    if executor == "ray":
        yield from _run_ray(tasks, folder, workers, backend, cache_dir, address)
    else:
        raise GreedyPerspectivesError(f"unknown executor {executor!r}; expected local or {', '.join(EXECUTORS)}")


def _absolute(task: Task) -> Task:
    """``task`` with its scenario spec made absolute when it names a local file or folder (as
    :func:`~greedy_perspectives.scenario.resolve` would take it), since a worker's working
    directory is not the driver's; shipped scenario names stay names."""
    path = Path(task.scenario)
    if path.exists():
        return dataclasses.replace(task, scenario=str(path.resolve()))
    return task


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise GreedyPerspectivesError(f"--executor ray needs Ray ({exc}); {RAY_HINT}") from None
    return ray


def _ray_init(ray: Any, workers: int, address: str | None = None) -> bool:
    """Connect to ``address`` (else ``$RAY_ADDRESS``) or start a private local Ray with ``workers``
    CPUs. Returns True if this call started (and so must shut down) Ray."""
    if ray.is_initialized():
        return False
    common = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING,
                  configure_logging=True)
    address = (address or os.environ.get("RAY_ADDRESS", "")).strip()
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # a sweep sends nothing anywhere
    if address:
        _probe(address)
    try:
        if address:
            ray.init(address=address, **common)
        else:
            # "local": always a new instance, never one some other job started on this machine
            ray.init(address="local", num_cpus=workers, num_gpus=0, object_store_memory=_OBJECT_STORE, **common)
    except Exception as exc:  # Ray raises ConnectionError, RuntimeError, ValueError, ...
        where = f"the Ray cluster at {address}" if address else "a local Ray instance"
        raise GreedyPerspectivesError(f"cannot start or reach {where}: {type(exc).__name__}: {exc}") from None
    return True


def _probe(address: str, timeout: float = 10.0) -> None:
    """Fail at once, in one line, if ``host:port`` (or ``ray://host:port``) does not accept a TCP
    connection within ``timeout`` seconds: Ray itself would retry a wrong address for minutes."""
    import socket

    m = re.fullmatch(r"(?:[a-z]+://)?\[?([^\[\]]+?)\]?:(\d+)", address)
    if m is None:
        return  # "auto" and the like: Ray resolves them
    host, port = m.group(1), int(m.group(2))
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        raise GreedyPerspectivesError(
            f"cannot reach the Ray cluster at {address} ({exc.strerror or exc}): start it there with "
            f"`ray start --head` and pass its address (the GCS port, 6379 by default)") from None


def _actor_class(ray: Any) -> Any:
    @ray.remote(num_cpus=1, num_gpus=0, max_restarts=0)
    class SweepWorker:
        """One Ray worker process: a :class:`Worker` (scenarios, oracles, GL context) kept
        between the runs it is given."""

        def __init__(self, backend: str | None, cache_dir: str | None, env: dict[str, str]):
            os.environ.update(env)  # before any GL context or oracle exists in this process
            from greedy_perspectives.runs.worker import Worker

            self.worker = Worker(backend, cache_dir)

        def run(self, task: Task, folder: str) -> tuple[str, str | None, float, str]:
            import socket

            stem, error, seconds = self.worker.run(task, Path(folder))
            return stem, error, seconds, socket.gethostname()

        def close(self) -> None:
            self.worker.close()

    return SweepWorker


class _Stems:
    """File stems of tasks, each scenario's name loaded once (for reporting failures)."""

    def __init__(self) -> None:
        self.names: dict[str, str] = {}

    def __call__(self, task: Task) -> str:
        if task.scenario not in self.names:
            self.names[task.scenario] = load_name(task.scenario)
        return task.stem(self.names[task.scenario])


def _visible(path: Path, wait: float = _VISIBLE_WAIT) -> bool:
    """Whether ``path`` exists, or appears within ``wait`` seconds."""
    deadline = time.monotonic() + wait
    while True:
        if path.is_file():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.2)


class _RayRun:
    """The actors of one distributed sweep, the runs in flight on them and the runs left."""

    def __init__(self, ray: Any, tasks: list[Task], folder: str, workers: int, backend: str | None,
                 cache_dir: str | os.PathLike[str] | None):
        if cache_dir is not None and not isinstance(cache_dir, bool):
            cache_dir = str(Path(cache_dir).resolve())  # a worker's working directory is not the driver's
        self.ray = ray
        self.folder = folder
        self.actor_class = _actor_class(ray)
        self.init_args = (backend, cache_dir, forwarded_environment())
        self.queue = WorkQueue(tasks)
        self.actors: list[Any] = []
        self.in_flight: dict[Any, tuple[Any, Task]] = {}  # object ref -> (actor, task)
        self.replacements = workers  # actors that may die (a crashed GL driver, OOM) before we give up
        self.stem_of = _Stems()
        self.workers = workers

    def results(self) -> Iterator[tuple[str, str | None]]:
        """Start the actors, hand out every run, yield ``(stem, error)`` per run as it finishes."""
        self.actors = [self.actor_class.remote(*self.init_args) for _ in range(self.workers)]
        for actor in self.actors:
            if self.queue:
                self._give(actor)
        while self.in_flight:
            ready, _ = self.ray.wait(list(self.in_flight), num_returns=1)
            actor, task = self.in_flight.pop(ready[0])
            stem, error, actor = self._collect(ready[0], actor, task)
            yield stem, error
            if actor is not None and self.queue:
                self._give(actor)
            if not self.in_flight and self.queue and not self.actors:
                while self.queue:  # every worker died and none may be replaced: fail the rest, loudly
                    yield self.stem_of(self.queue.pop_any()), "Ray worker died: no worker left to run it"

    def _give(self, actor: Any) -> None:
        task = self.queue.take(actor)
        self.in_flight[actor.run.remote(task, self.folder)] = (actor, task)

    def _collect(self, ref: Any, actor: Any, task: Task) -> tuple[str, str | None, Any]:
        """The outcome of ``task`` (run on ``actor``) and the actor to give the next run (``None``:
        it died and may not be replaced)."""
        ray = self.ray
        try:
            stem, error, _seconds, host = ray.get(ref)
        except ray.exceptions.RayActorError as exc:
            why = str(exc).splitlines()[0] if str(exc) else repr(exc)
            return self.stem_of(task), f"Ray worker died: {why}", self._replace(actor)
        except ray.exceptions.RayError as exc:
            return self.stem_of(task), f"Ray task failed: {type(exc).__name__}: {exc}", actor
        if error is None and not _visible(Path(self.folder) / f"{stem}.json"):
            error = (f"the run finished on host {host} but {self.folder}/{stem}.json is not visible here: "
                     f"with a remote Ray cluster, --out must be on a filesystem shared by all nodes "
                     f"(same absolute path)")
        return stem, error, actor

    def _replace(self, dead: Any) -> Any:
        self.queue.forget(dead)
        self.actors.remove(dead)
        if self.replacements > 0 and self.queue:
            self.replacements -= 1
            actor = self.actor_class.remote(*self.init_args)
            self.actors.append(actor)
            return actor
        return None

    def close(self) -> None:
        """Close the actors' oracles (best effort, up to :data:`_CLOSE_WAIT`) and kill the actors."""
        try:
            if self.actors:
                self.ray.get([a.close.remote() for a in self.actors], timeout=_CLOSE_WAIT)
        except Exception:
            pass
        for a in self.actors:
            try:
                self.ray.kill(a)
            except Exception:
                pass


def _run_ray(tasks: list[Task], folder: str, workers: int, backend: str | None,
             cache_dir: str | os.PathLike[str] | None, address: str | None) -> Iterator[tuple[str, str | None]]:
    ray = _import_ray()
    folder = str(Path(folder).resolve())
    todo = [_absolute(t) for t in tasks]
    workers = max(1, min(int(workers or 1), len(todo)))
    started = _ray_init(ray, workers, address)
    run: _RayRun | None = None
    try:
        run = _RayRun(ray, todo, folder, workers, backend, cache_dir)
        yield from run.results()
    finally:
        if run is not None:
            run.close()
        if started:
            ray.shutdown()
