"""Sweeps: many runs in parallel worker processes, resumable, failures reported.

:func:`sweep` decides what is left to do (runs whose JSON exists under ``<out>/runs`` are skipped
unless ``force``), removes temporary files of a killed run, orders the rest (grouped by
``(fresh_cache, scenario)`` so each worker's oracle stays warm) and hands them to an executor:

- ``local`` with one worker: this process, in order;
- ``local``: a pool of ``spawn`` processes (no GL state is ever inherited), exactly one run in
  flight per process, the next run chosen by :class:`~.queue.WorkQueue` for the freed slot;
- ``ray``: Ray actors (:mod:`.distributed`), with the same queue.

Every run writes its own files atomically, so a killed sweep resumes where it stopped; results do
not depend on the executor, the number of workers or the hand-out order (only the timing columns
do). GL ``backend``, oracle ``cache_dir`` and the Ray ``address`` are arguments, passed on to every
worker process; nothing is written to the environment.

Progress: besides the ``progress`` callback (the CLI's bar on a terminal), a sweep logs a line
``progress: D/N runs done, F failed, E elapsed, ETA T`` to the ``greedy_perspectives.runs`` logger
at INFO every ``log_every`` seconds (and after the last run), so redirected output (CI, nohup, a
log file) shows where a long sweep stands. The ETA is the mean time per finished run times the
runs left; ``log_every=None`` turns the lines off.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from ..procs import no_main_in_children
from .distributed import EXECUTORS as _DISTRIBUTED
from .distributed import run_distributed
from .queue import WorkQueue
from .record import run_dir
from .tasks import Task, load_name, pending
from .worker import close_worker, init_worker, run_in_worker

__all__ = ["SweepReport", "sweep", "EXECUTORS", "PROGRESS_EVERY_S"]

#: ``--executor`` values: worker processes on this machine, or Ray actors.
EXECUTORS: tuple[str, ...] = ("local", *_DISTRIBUTED)

#: Seconds between two progress lines of a sweep (``log_every``'s default): often enough to show a
#: stalled sweep in a CI log, rarely enough that a 40-minute reproduction logs about 80 lines.
PROGRESS_EVERY_S = 30.0

log = logging.getLogger("greedy_perspectives.runs")


def _duration(seconds: float) -> str:
    """``42 s``, ``3 min 05 s``, ``2 h 07 min``."""
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class _ProgressLog:
    """Logs ``progress: D/N runs done, F failed, ...`` at most every ``every`` seconds and once
    after the last run (``every=None``: never)."""

    def __init__(self, total: int, every: float | None) -> None:
        self.total, self.every = total, every
        self.t0 = self.last = time.perf_counter()

    def __call__(self, finished: int, failed: int) -> None:
        now = time.perf_counter()
        if self.every is None or (finished < self.total and now - self.last < self.every):
            return
        self.last = now
        elapsed = now - self.t0
        eta = elapsed / finished * (self.total - finished) if finished else float("nan")
        left = "done" if finished == self.total else f"ETA {_duration(eta)}"
        log.info("progress: %d/%d runs done, %d failed, %s elapsed, %s", finished, self.total, failed,
                 _duration(elapsed), left)


@dataclass
class SweepReport:
    """What a sweep did: run stems done now, skipped (already done) and failed (with the error)."""

    done: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        """True when no run failed."""
        return not self.failed


def sweep(tasks: list[Task], out: str | os.PathLike[str], workers: int | None = None, force: bool = False,
          executor: str = "local", backend: str | None = None,
          progress: Callable[[int, int, str], None] | None = None,
          cache_dir: str | os.PathLike[str] | None = None, address: str | None = None,
          log_every: float | None = PROGRESS_EVERY_S) -> SweepReport:
    """Run ``tasks`` in parallel worker processes, each owning its GL context; resumable.

    Runs whose JSON already exists under ``<out>/runs`` are skipped unless ``force``. Files are
    written atomically, so a killed sweep resumes where it stopped. A failed run is reported with
    its error and the others go on. ``progress(done, total, stem)`` is called once with ``done``
    0 and then after every run. ``backend``/``cache_dir``: the workers' oracle options (``None``:
    the oracle's defaults); ``address``: the Ray cluster (``None``: ``$RAY_ADDRESS`` or a private
    local Ray). ``log_every``: seconds between progress lines on the logger (module docstring).
    """
    t_start = time.perf_counter()
    folder = run_dir(out)
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob(".*.part"):  # temporary files of a killed run
        stale.unlink(missing_ok=True)
    todo, skipped = pending(tasks, out, force)
    report = SweepReport(skipped=skipped)
    if progress:
        progress(0, len(todo), "")
    if todo:
        workers = max(1, min(workers or os.cpu_count() or 1, len(todo)))
        # group the runs of one scenario together so each worker's oracle cache stays warm
        order = sorted(range(len(todo)), key=lambda i: (todo[i].fresh_cache, todo[i].scenario, i))
        todo = [todo[i] for i in order]
        if executor == "local" and workers == 1:
            results = _run_here(todo, str(folder), backend, cache_dir)
        elif executor == "local":
            results = _run_pool(todo, str(folder), workers, backend, cache_dir)
        else:
            results = run_distributed(executor, todo, str(folder), workers, backend, cache_dir=cache_dir,
                                      address=address)
        lines = _ProgressLog(len(todo), log_every)
        for finished, (stem, error) in enumerate(results, 1):
            if error is None:
                report.done.append(stem)
            else:
                report.failed.append((stem, error))
            if progress:
                progress(finished, len(todo), stem)
            lines(finished, len(report.failed))
    report.seconds = time.perf_counter() - t_start
    return report


def _run_here(todo: list[Task], folder: str, backend: str | None,
              cache_dir: str | os.PathLike[str] | None) -> Iterator[tuple[str, str | None]]:
    """One worker: this process runs ``todo`` in order; yields ``(stem, error)`` per run."""
    init_worker(backend, cache_dir)
    try:
        for task in todo:
            stem, error, _ = run_in_worker(task, folder)
            yield stem, error
    finally:
        close_worker()


def _died(task: Task, exc: BaseException) -> tuple[str, str]:
    return task.stem(load_name(task.scenario)), f"worker process died: {exc}"


def _run_pool(todo: list[Task], folder: str, workers: int, backend: str | None,
              cache_dir: str | os.PathLike[str] | None) -> Iterator[tuple[str, str | None]]:
    """``workers`` spawned processes, one run in flight per process slot; yields ``(stem, error)``
    per run in completion order. A dead pool fails the runs in flight and the rest, loudly."""
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    ctx = mp.get_context("spawn")  # no GL state is ever inherited from the parent, no script re-run
    queue = WorkQueue(todo)
    futures: dict[Future, tuple[int, Task]] = {}
    broken: BaseException | None = None
    with no_main_in_children(), ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=init_worker,
                                                    initargs=(backend, cache_dir)) as pool:

        def give(slot: int) -> tuple[str, str] | None:
            nonlocal broken
            task = queue.take(slot)
            try:
                futures[pool.submit(run_in_worker, task, folder)] = (slot, task)
            except BrokenProcessPool as exc:
                broken = exc
                return _died(task, exc)
            return None

        for slot in range(workers):
            if queue and (failed := give(slot)) is not None:
                yield failed
        while futures:
            done, _ = wait(futures, return_when=FIRST_COMPLETED)
            for fut in done:
                slot, task = futures.pop(fut)
                try:
                    stem, error, _ = fut.result()
                except BrokenProcessPool as exc:
                    broken = exc
                    stem, error = _died(task, exc)
                yield stem, error
                if queue and (failed := give(slot)) is not None:
                    yield failed
        while broken is not None and queue:
            yield _died(queue.pop_any(), broken)
