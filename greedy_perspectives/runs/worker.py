"""Planning one run, and the per-process worker that runs a sweep's runs.

:func:`run_plan` plans and evaluates one run with a given oracle. :class:`Worker` is the state of
one worker process (local pool process or Ray actor): its loaded scenarios and their reward
oracles (each owning a headless GL context) live between the runs it is given, so later runs on
a scenario hit the oracle's in-memory table instead of rendering. The oracle options (GL
``backend``, ``cache_dir``) are the worker's constructor arguments: nothing is read from or
written to the environment here beyond what :class:`~greedy_perspectives.oracle.RewardOracle`
itself defaults to when they are ``None``.
"""

from __future__ import annotations

import atexit
import os
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..metrics import RunMetrics, evaluate
from ..planners import PlanResult, plan
from ..planners.compat import averaging_of
from ..scenario import Scenario, load
from .record import run_record, write_run
from .tasks import Task
from .variants import motion_variant

if TYPE_CHECKING:
    from ..oracle import RewardOracle
    from ..oracle.protocol import DensityOracle

__all__ = ["run_plan", "Worker", "init_worker", "run_in_worker", "close_worker"]

def run_plan(scenario: Scenario, oracle: DensityOracle, planner: str, start: int | None, compat: str = "paper",
             **kwargs: Any) -> tuple[PlanResult, RunMetrics]:
    """Plan and evaluate one run (metrics averaged as ``compat`` says) with ``oracle`` (in process
    or remote: any :class:`~greedy_perspectives.oracle.protocol.DensityOracle`)."""
    result = plan(planner, scenario, oracle, 0 if start is None else start, compat=compat, **kwargs)
    # the authors' scripts average the sequential runs' per-step CSVs over H + 1 rows
    return result, evaluate(result, scenario, averaging=averaging_of(compat, planner))


class Worker:
    """Per-process state: loaded scenarios, their oracles and GL renderers, kept between tasks.

    ``backend``: the GL backend (``None``: ``$GREEDY_PERSPECTIVES_GL`` or auto); ``cache_dir``:
    the oracle cache folder (``None``: ``$GREEDY_PERSPECTIVES_CACHE`` or ``~/.cache/greedy-perspectives``).
    """

    def __init__(self, backend: str | None = None, cache_dir: str | os.PathLike[str] | None = None):
        self.backend = backend
        self.cache_dir = cache_dir
        self.scenarios: dict[str, Scenario] = {}
        self.oracles: dict[str, RewardOracle] = {}

    def scenario(self, spec: str) -> Scenario:
        """The scenario ``spec`` names, loaded once."""
        if spec not in self.scenarios:
            self.scenarios[spec] = load(spec)
        return self.scenarios[spec]

    def oracle(self, spec: str) -> RewardOracle:
        """The shared oracle of scenario ``spec``, created once."""
        from ..oracle import RewardOracle

        if spec not in self.oracles:
            self.oracles[spec] = RewardOracle(self.scenario(spec), cache_dir=self.cache_dir, backend=self.backend,
                                              quiet=False)
        return self.oracles[spec]

    def run(self, task: Task, out: Path) -> tuple[str, str | None, float]:
        """Run ``task`` and write it into ``out``; returns ``(stem, error or None, seconds)``.
        A failing run is reported, not raised, so the sweep goes on."""
        from ..oracle import RewardOracle

        t0 = time.perf_counter()
        sc = self.scenario(task.scenario)
        stem = task.stem(sc.name)
        try:
            shared = self.oracle(task.scenario)
            if task.robots is not None:
                sc = sc.with_robots(task.robots)
            sc = motion_variant(sc, task.motion)  # the same world and cameras: the same oracle serves it
            if task.fresh_cache:
                oracle = RewardOracle(sc, cache_dir=False, renderer=shared.renderer)
            else:
                oracle = shared  # with_robots keeps robot indices and cameras: the same oracle serves it
            result, metrics = run_plan(sc, oracle, task.planner, task.start, compat=task.compat)
            if task.prefixes:
                self._write_prefixes(task, sc, result, out, stem)
            self._write(task, sc, result, metrics, out, stem, task.robots)
            return stem, None, time.perf_counter() - t0
        except Exception as exc:  # a failed run is reported and the sweep goes on
            return stem, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0

    @staticmethod
    def _write(task: Task, sc: Scenario, result: PlanResult, metrics: RunMetrics, out: Path, stem: str,
               robots: int | None, derived_from: str | None = None) -> None:
        record = run_record(result, metrics, sc)
        record["group"] = task.group
        record["robots_requested"] = robots
        record["fresh_cache"] = task.fresh_cache
        record["motion"] = task.motion
        if derived_from is not None:
            record["derived_from"] = derived_from
        write_run(out, record, result, stem=stem)

    def _write_prefixes(self, task: Task, sc: Scenario, result: PlanResult, out: Path, stem: str) -> None:
        """The runs of ``sc``'s first 1 .. N - 1 robots (``task.prefixes``), taken from ``result``
        (:func:`~..planners.sequential.first_robots`), or planned alone, each with a fresh cache,
        where that cannot be (a start had to be protected)."""
        from ..oracle import RewardOracle
        from ..planners.sequential import first_robots

        for n in range(1, sc.n_robots):
            sub = sc.with_robots(n)
            part = replace(task, robots=n, prefixes=False)
            try:
                res, source = first_robots(result, sub, n), stem
            except ValueError:
                shared = self.oracle(task.scenario)
                oracle = RewardOracle(sub, cache_dir=False, renderer=shared.renderer) if task.fresh_cache else shared
                res, source = plan(task.planner, sub, oracle, task.start or 0, compat=task.compat), None
            metrics = evaluate(res, sub, averaging=averaging_of(task.compat, task.planner))
            self._write(part, sub, res, metrics, out, part.stem(sc.name), n, source)

    def close(self) -> None:
        """Close every oracle (and so its GL context); idempotent."""
        for o in self.oracles.values():
            o.close()
        self.oracles.clear()


# -- the worker of a local pool process ---------------------------------------------------------

_WORKER: Worker | None = None


def init_worker(backend: str | None, cache_dir: str | os.PathLike[str] | None = None) -> None:
    """Pool initializer: this process's :class:`Worker`, closed at exit."""
    global _WORKER
    _WORKER = Worker(backend, cache_dir)
    atexit.register(_WORKER.close)


def run_in_worker(task: Task, out: str) -> tuple[str, str | None, float]:
    """Run ``task`` in this process's :class:`Worker` (after :func:`init_worker`)."""
    if _WORKER is None:
        raise RuntimeError("run_in_worker before init_worker")
    return _WORKER.run(task, Path(out))


def close_worker() -> None:
    """Close this process's :class:`Worker`, if any."""
    if _WORKER is not None:
        _WORKER.close()
