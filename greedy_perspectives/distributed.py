"""Running a sweep's runs on a distributed engine: ``--executor ray``.

:func:`~greedy_perspectives.experiments.sweep` decides what is left to do (resume) and calls
:func:`run_distributed` with those tasks only. Each Ray *actor* is one long-lived worker process
holding an :class:`~greedy_perspectives.experiments._Worker`: its loaded scenarios, reward oracles
and headless GL context stay alive between the runs it is given, exactly like a local worker
process, and it writes each run's JSON and CSV itself, atomically, into the sweep's ``runs/``
folder. So that folder (and relative scenario paths) must be reachable under the same absolute
path on every node: on a remote cluster, put ``--out`` (and ``--cache-dir``) on a shared
filesystem (``docs/scaling.md``). A run reported done whose JSON the driver cannot see is reported
as failed with that explanation.

Ray is an optional dependency: ``pip install 'greedy-perspectives[ray]'``.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import re
import time
from pathlib import Path
from typing import Iterator

from .errors import GreedyPerspectivesError
from .experiments import Task

__all__ = ["run_distributed", "EXECUTORS", "RAY_HINT", "forwarded_environment"]

EXECUTORS = ("ray",)
RAY_HINT = "install the Ray extra: pip install 'greedy-perspectives[ray]'"
#: Environment variables the driver passes on to every Ray worker (a remote node does not inherit
#: the driver's environment): the CLI's --gl and --cache-dir, and the GL/Mesa settings.
_FORWARD_PREFIXES = ("GREEDY_PERSPECTIVES_", "GLCONTEXT_")
_FORWARD_NAMES = ("EGL_PLATFORM", "LP_NUM_THREADS", "MESA_GL_VERSION_OVERRIDE", "GALLIUM_DRIVER")
#: Object store of a local Ray instance: runs pass only small tuples (Ray's default is 30% of the
#: memory). Ray's minimum, 75 MB, exceeds Docker's default 64 MB /dev/shm: give the container
#: ``--shm-size=256m``, or Ray puts it in /tmp and warns (harmless here).
_OBJECT_STORE = 200 * 1024 * 1024
#: How long the driver waits for a finished run's JSON to appear (a shared filesystem may lag).
_VISIBLE_WAIT = 10.0


def forwarded_environment() -> dict[str, str]:
    """The driver's environment variables that Ray workers get (see ``_FORWARD_*``)."""
    return {k: v for k, v in os.environ.items() if k.startswith(_FORWARD_PREFIXES) or k in _FORWARD_NAMES}


def run_distributed(executor: str, tasks: list[Task], folder: str, workers: int,
                    backend: str | None = None) -> Iterator[tuple[str, str | None]]:
    """Run ``tasks`` with ``executor``, writing each run into ``folder``; yield ``(stem, error)``
    per run as it finishes (``error`` is None on success), in completion order."""
    if executor == "ray":
        yield from _run_ray(tasks, folder, workers, backend)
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


def _import_ray():
    try:
        import ray
    except ImportError as exc:
        raise GreedyPerspectivesError(f"--executor ray needs Ray ({exc}); {RAY_HINT}") from None
    return ray


def _ray_init(ray, workers: int) -> bool:
    """Connect to ``$RAY_ADDRESS`` (what ``--address`` sets) or start a private local Ray with
    ``workers`` CPUs. Returns True if this call started (and so must shut down) Ray."""
    if ray.is_initialized():
        return False
    common = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING,
                  configure_logging=True)
    address = os.environ.get("RAY_ADDRESS", "").strip()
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
    connection: Ray itself would retry a wrong address for minutes."""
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


def _actor_class(ray):
    @ray.remote(num_cpus=1, num_gpus=0, max_restarts=0)
    class SweepWorker:
        """One Ray worker process: a :class:`_Worker` (scenarios, oracles, GL context) kept
        between the runs it is given."""

        def __init__(self, backend: str | None, env: dict[str, str]):
            os.environ.update(env)  # before any GL context or oracle exists in this process
            from greedy_perspectives.experiments import _Worker

            self.worker = _Worker(backend)

        def run(self, task: Task, folder: str) -> tuple[str, str | None, float, str]:
            import socket

            stem, error, seconds = self.worker.run(task, Path(folder))
            return stem, error, seconds, socket.gethostname()

        def close(self) -> None:
            self.worker.close()

    return SweepWorker


def _run_ray(tasks: list[Task], folder: str, workers: int, backend: str | None) -> Iterator[tuple[str, str | None]]:
    from .experiments import load_name

    ray = _import_ray()
    folder = str(Path(folder).resolve())
    todo = [_absolute(t) for t in tasks]
    workers = max(1, min(int(workers or 1), len(todo)))
    started = _ray_init(ray, workers)
    Actor = _actor_class(ray)
    env = forwarded_environment()
    names: dict[str, str] = {}

    def stem_of(task: Task) -> str:
        if task.scenario not in names:
            names[task.scenario] = load_name(task.scenario)
        return task.stem(names[task.scenario])

    actors: list = []
    in_flight: dict = {}  # object ref -> (actor, task)
    queue = _Queue(todo)
    try:
        actors = [Actor.remote(backend, env) for _ in range(workers)]
        replacements = workers  # actors that may die (a crashed GL driver, OOM) before we give up

        def give(actor) -> None:
            task = queue.take(actor)
            in_flight[actor.run.remote(task, folder)] = (actor, task)

        for actor in actors:
            if queue:
                give(actor)
        while in_flight:
            ready, _ = ray.wait(list(in_flight), num_returns=1)
            ref = ready[0]
            actor, task = in_flight.pop(ref)
            try:
                stem, error, _seconds, host = ray.get(ref)
            except ray.exceptions.RayActorError as exc:
                stem, error = stem_of(task), f"Ray worker died: {str(exc).splitlines()[0] if str(exc) else exc!r}"
                queue.forget(actor)
                actors.remove(actor)
                if replacements > 0 and queue:
                    replacements -= 1
                    actor = Actor.remote(backend, env)
                    actors.append(actor)
                else:
                    actor = None
            except ray.exceptions.RayError as exc:
                stem, error, host = stem_of(task), f"Ray task failed: {type(exc).__name__}: {exc}", "?"
            else:
                if error is None and not _visible(Path(folder) / f"{stem}.json"):
                    error = (f"the run finished on host {host} but {folder}/{stem}.json is not visible here: "
                             f"with a remote Ray cluster, --out must be on a filesystem shared by all nodes "
                             f"(same absolute path)")
            yield stem, error
            if actor is not None and queue:
                give(actor)
            if not in_flight and queue and not actors:
                while queue:  # every worker died and none may be replaced: fail the rest, loudly
                    yield stem_of(queue.pop_any()), "Ray worker died: no worker left to run it"
    finally:
        try:
            if actors:
                ray.get([a.close.remote() for a in actors], timeout=30)
        except Exception:
            pass
        for a in actors:
            try:
                ray.kill(a)
            except Exception:
                pass
        if started:
            ray.shutdown()


class _Queue:
    """The runs still to hand out, grouped by scenario (and fresh-cache runs apart), in
    :func:`sweep`'s order within each group. A free worker keeps to the group it has been working
    on, so its oracle stays warm; when that group is used up it joins the group with the fewest
    workers. Two workers starting on two scenarios thus render each scenario's views once, where
    two workers on one scenario, both with cold caches, would render many views twice."""

    def __init__(self, tasks: list[Task]):
        self.groups: dict[tuple, list[Task]] = {}
        for t in tasks:
            self.groups.setdefault((t.fresh_cache, t.scenario), []).append(t)
        for g in self.groups.values():
            g.reverse()  # pop() from the end keeps the order
        self.group_of: dict = {}  # worker -> the group it works on
        self.busy: dict[tuple, int] = {k: 0 for k in self.groups}

    def __len__(self) -> int:
        return sum(len(g) for g in self.groups.values())

    def take(self, worker) -> Task:
        key = self.group_of.get(worker)
        if key is None or not self.groups[key]:
            order = list(self.groups)
            key = min((k for k in order if self.groups[k]), key=lambda k: (self.busy[k], order.index(k)))
            self.forget(worker)
            self.group_of[worker] = key
            self.busy[key] += 1
        return self.groups[key].pop()

    def pop_any(self) -> Task:
        return next(g for g in self.groups.values() if g).pop()

    def forget(self, worker) -> None:
        key = self.group_of.pop(worker, None)
        if key is not None:
            self.busy[key] -= 1


def _visible(path: Path, wait: float = _VISIBLE_WAIT) -> bool:
    deadline = time.monotonic() + wait
    while True:
        if path.is_file():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.2)
