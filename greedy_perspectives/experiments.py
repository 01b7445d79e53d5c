"""Running planners and recording runs: the layer under ``plan``, ``sweep`` and ``reproduce``.

A run is one planner on one scenario and start configuration. :func:`run_record` turns its
:class:`~greedy_perspectives.planners.PlanResult` and metrics into the JSON object documented in
``docs/cli.md`` (a stable interface); :func:`write_run` writes that JSON and a per-step CSV,
atomically.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from . import __version__
from .files import write_json_atomic, write_text_atomic
from .geometry import SceneGeometry
from .metrics import RunMetrics, evaluate
from .planners import PlanResult, compat_flags, plan
from .scenario import Scenario

__all__ = ["run_plan", "run_record", "write_run", "run_stem", "Task", "SweepReport", "make_tasks", "sweep",
           "pending", "load_runs", "write_summary", "reproduce_tasks", "SUMMARY_COLUMNS", "TIMING_COLUMNS",
           "PAPER_SCENARIOS"]


def run_plan(scenario: Scenario, oracle, planner: str, start: int | None, compat: str = "paper",
             **kwargs) -> tuple[PlanResult, RunMetrics]:
    """Plan and evaluate one run (metrics averaged as ``compat`` says)."""
    result = plan(planner, scenario, oracle, 0 if start is None else start, compat=compat, **kwargs)
    # the authors' scripts average the sequential runs' per-step CSVs over H + 1 rows
    averaging = "authors-code" if compat_flags(compat).averaging and planner != "formation" else "paper"
    return result, evaluate(result, scenario, averaging=averaging)


def run_stem(scenario: str, planner: str, start: int | None, compat: str, robots: int | None = None) -> str:
    """File name stem of a run: ``split-sequential-3``, ``large-sequential-k05-2``,
    ``split-formation-authors-code``."""
    s = f"{scenario}-{planner}" + ("" if robots is None else f"-k{robots:02d}") + ("" if start is None else f"-{start}")
    return s + ("" if compat == "paper" else f"-{compat}")


def _clean(x):
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, (np.floating,)):
        return _clean(float(x))
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def run_record(result: PlanResult, metrics: RunMetrics, scenario: Scenario) -> dict:
    """The JSON object of one run (``docs/cli.md``)."""
    robots = []
    for r in result.robots:
        entry = {"name": r.name, "tilt": r.camera.tilt, "poses": np.round(r.poses, 9).tolist(),
                 "states_explored": int(r.states_explored)}
        if r.states is not None:
            entry["states"] = r.states.tolist()
        if r.stationary is not None:
            entry["stationary"] = r.stationary.astype(int).tolist()
        robots.append(entry)
    rec = {
        "scenario": result.scenario,
        "planner": result.planner,
        "start": result.start,
        "compat": result.compat,
        "per_robot_view_reward": metrics.per_robot_view_reward,
        "view_reward": [float(v) for v in result.view_reward],
        "mean_view_reward": metrics.mean_view_reward,
        "objective": result.objective,
        "stationary_reward": result.stationary_reward,
        "collision_rate": metrics.collision_rate,
        "env_collisions": metrics.env_collisions,
        "inter_robot_collisions": metrics.inter_robot_collisions,
        "robots": metrics.robots,
        "robots_counted": metrics.robots_counted,
        "averaging": metrics.averaging,
        "seconds": dict(result.timings),
        "states_explored": list(metrics.states_explored),
        "cache": dict(result.cache),
        "info": result.info,
        "trajectories": robots,
        "version": __version__,
        # which scenario, exactly: `view` finds it by path (or name) and checks the geometry hash
        "scenario_path": str(scenario.path),
        "geometry": SceneGeometry.from_scenario(scenario).digest(),
    }
    return _clean(rec)


def _csv_text(result: PlanResult) -> str:
    """Per-step CSV: t, R_v(t), and each robot's pose (and state) at t."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["t", "view_reward"]
    for r in result.robots:
        head += [f"{r.name}.{k}" for k in ("x", "y", "z", "yaw")]
        if r.states is not None:
            head += [f"{r.name}.{k}" for k in ("cx", "cy", "heading")]
    w.writerow(head)
    for t in range(result.horizon):
        row = [t, repr(float(result.view_reward[t]))]
        for r in result.robots:
            row += [repr(float(v)) for v in r.poses[t]]
            if r.states is not None:
                row += [int(v) for v in r.states[t]]
        w.writerow(row)
    return buf.getvalue()


def write_run(folder: str | Path, record: dict, result: PlanResult, stem: str | None = None) -> tuple[Path, Path]:
    """Write ``<stem>.json`` and ``<stem>.csv`` into ``folder`` atomically; returns their paths."""
    folder = Path(folder)
    stem = stem or run_stem(record["scenario"], record["planner"], record["start"], record["compat"])
    js, cs = folder / f"{stem}.json", folder / f"{stem}.csv"
    write_text_atomic(cs, _csv_text(result))
    write_json_atomic(js, record)  # last: a run counts as done once its JSON exists
    return js, cs


# ----------------------------------------------------------------------------------------------
# Sweeps: many runs in parallel worker processes, resumable
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Task:
    """One run of a sweep. ``robots``: plan with the scenario's first k robots only (the scaling
    experiment); ``fresh_cache``: plan with an empty in-memory oracle cache and no disk cache,
    so the run's time includes all its rendering (as each of the paper's runs did)."""

    scenario: str  # a shipped name or a path, as given
    planner: str
    start: int | None
    compat: str = "paper"
    robots: int | None = None
    fresh_cache: bool = False
    group: str = "main"  # which part of an experiment the run belongs to (for reports)

    def stem(self, scenario_name: str) -> str:
        return run_stem(scenario_name, self.planner, self.start, self.compat, self.robots)


@dataclass
class SweepReport:
    """What a sweep did: run stems done now, skipped (already done) and failed (with the error)."""

    done: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.failed


def make_tasks(scenarios: list[str], planners: list[str], starts: list[int] | None = None,
               compats: tuple[str, ...] = ("paper",), group: str = "main") -> list[Task]:
    """The cross product scenarios x planners x starts x compats (formation: one run per compat)."""
    from .scenario import load

    tasks = []
    for name in scenarios:
        sc = load(name)
        ks = list(range(sc.n_starts)) if starts is None else [k for k in starts if 0 <= k < sc.n_starts]
        for planner in planners:
            for compat in compats:
                if planner == "formation":
                    tasks.append(Task(name, planner, None, compat, group=group))
                else:
                    tasks.extend(Task(name, planner, k, compat, group=group) for k in ks)
    return tasks


class _Worker:
    """Per-process state: loaded scenarios, their oracles and GL renderers, kept between tasks."""

    def __init__(self, backend: str | None = None):
        self.backend = backend
        self.scenarios: dict[str, Scenario] = {}
        self.oracles: dict[str, object] = {}

    def scenario(self, spec: str) -> Scenario:
        from .scenario import load

        if spec not in self.scenarios:
            self.scenarios[spec] = load(spec)
        return self.scenarios[spec]

    def oracle(self, spec: str):
        from .oracle import RewardOracle

        if spec not in self.oracles:
            self.oracles[spec] = RewardOracle(self.scenario(spec), backend=self.backend, quiet=False)
        return self.oracles[spec]

    def run(self, task: Task, out: Path) -> tuple[str, str | None, float]:
        """Run ``task`` and write it; returns ``(stem, error or None, seconds)``."""
        from .oracle import RewardOracle

        t0 = time.perf_counter()
        sc = self.scenario(task.scenario)
        stem = task.stem(sc.name)
        try:
            shared = self.oracle(task.scenario)
            if task.robots is not None:
                sc = sc.with_robots(task.robots)
            if task.fresh_cache:
                oracle = RewardOracle(sc, cache_dir=False, renderer=shared.renderer)
            else:
                oracle = shared  # with_robots keeps robot indices and cameras: the same oracle serves it
            result, metrics = run_plan(sc, oracle, task.planner, task.start, compat=task.compat)
            record = run_record(result, metrics, sc)
            record["group"] = task.group
            record["robots_requested"] = task.robots
            record["fresh_cache"] = task.fresh_cache
            write_run(out, record, result, stem=stem)
            return stem, None, time.perf_counter() - t0
        except Exception as exc:  # a failed run is reported and the sweep goes on
            return stem, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0

    def close(self) -> None:
        for o in self.oracles.values():
            o.close()
        self.oracles.clear()


_WORKER: _Worker | None = None


def _init_worker(backend: str | None) -> None:
    global _WORKER
    import atexit

    _WORKER = _Worker(backend)
    atexit.register(_WORKER.close)


def _run_in_worker(task: Task, out: str) -> tuple[str, str | None, float]:
    assert _WORKER is not None
    return _WORKER.run(task, Path(out))


def run_dir(out: str | Path) -> Path:
    """Where a sweep writes its runs: ``<out>/runs``."""
    return Path(out) / "runs"


def pending(tasks: list[Task], out: str | Path, force: bool = False) -> tuple[list[Task], list[str]]:
    """Tasks still to run (a run is done when its JSON exists) and the stems already done."""
    from .scenario import load

    names: dict[str, str] = {}
    todo, done = [], []
    folder = run_dir(out)
    for t in tasks:
        if t.scenario not in names:
            names[t.scenario] = load(t.scenario).name
        stem = t.stem(names[t.scenario])
        if not force and (folder / f"{stem}.json").is_file():
            done.append(stem)
        else:
            todo.append(t)
    return todo, done


def sweep(tasks: list[Task], out: str | Path, workers: int | None = None, force: bool = False,
          executor: str = "local", backend: str | None = None,
          progress: Callable[[int, int, str], None] | None = None) -> SweepReport:
    """Run ``tasks`` in parallel worker processes, each owning its GL context; resumable.

    Runs whose JSON already exists under ``<out>/runs`` are skipped unless ``force``. Files are
    written atomically, so a killed sweep resumes where it stopped. A failed run is reported with
    its error and the others go on. ``progress(done, total, stem)`` is called after every run.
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
    if not todo:
        report.seconds = time.perf_counter() - t_start
        return report
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    # group the runs of one scenario together so each worker's oracle cache stays warm
    order = sorted(range(len(todo)), key=lambda i: (todo[i].fresh_cache, todo[i].scenario, i))
    todo = [todo[i] for i in order]
    finished = 0

    def record(stem: str, error: str | None) -> None:
        nonlocal finished
        finished += 1
        if error is None:
            report.done.append(stem)
        else:
            report.failed.append((stem, error))
        if progress:
            progress(finished, len(todo), stem)

    if executor == "local" and workers == 1:
        _init_worker(backend)
        try:
            for task in todo:
                stem, error, _ = _run_in_worker(task, str(folder))
                record(stem, error)
        finally:
            _WORKER.close()
    elif executor == "local":
        import multiprocessing as mp
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
        from concurrent.futures.process import BrokenProcessPool

        ctx = mp.get_context("spawn")  # no GL state is ever inherited from the parent
        queue = _ScenarioQueue(todo)
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                                 initargs=(backend,)) as pool:
            # Keep exactly one run in flight per worker, and when a run ends hand the freed worker
            # the next run of the same scenario: each worker then stays on one scenario while it
            # has runs left and two workers rarely render the same views.
            futures = {}
            for _ in range(workers):
                t = queue.take(None)
                if t is not None:
                    futures[pool.submit(_run_in_worker, t, str(folder))] = t
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for fut in done:
                    t = futures.pop(fut)
                    try:
                        stem, error, _ = fut.result()
                    except BrokenProcessPool as exc:
                        stem, error = t.stem(load_name(t.scenario)), f"worker process died: {exc}"
                    record(stem, error)
                    nxt = queue.take(t.scenario)
                    if nxt is not None:
                        try:
                            futures[pool.submit(_run_in_worker, nxt, str(folder))] = nxt
                        except BrokenProcessPool as exc:
                            record(nxt.stem(load_name(nxt.scenario)), f"worker process died: {exc}")
    else:
        from .distributed import run_distributed

        for stem, error in run_distributed(executor, todo, str(folder), workers, backend):
            record(stem, error)
    report.seconds = time.perf_counter() - t_start
    return report


PAPER_SCENARIOS = ("split", "large", "merge", "corridor", "forest")  # Table II's row order


def reproduce_tasks(only: list[str] | None = None, starts: list[int] | None = None,
                    scaling: bool = True) -> list[Task]:
    """The paper's experiments (section "Experiments") as one list of runs:

    - ``main``: sequential and sequential without inter-robot constraints on all 10 starts, and the
      formation, each in ``paper`` mode (our headline) and ``authors-code`` mode (their numbers);
    - ``quirks``: the sequential planner with one of the authors' deviations switched on alone
      (stationary rule, state-keyed camera cache), and the formation with one of its two (the
      first-group plain-sum criterion, the renderer's view from inside an obstacle), to measure
      each one's effect;
    - ``round-robin``: 5 rounds on Split and Corridor (an extra row);
    - ``scaling``: Large with its first 1..18 robots, sequential, every run with a fresh in-memory
      cache so its time includes its rendering (paper Fig. "scale").
    """
    names = [n for n in PAPER_SCENARIOS if only is None or n in only]
    tasks = make_tasks(names, ["sequential", "nocol", "formation"], starts, ("paper", "authors-code"), "main")
    tasks += make_tasks(names, ["sequential"], starts, ("authors-stationary", "authors-camera"), "quirks")
    tasks += make_tasks(names, ["formation"], starts, ("authors-formation", "authors-inside"), "quirks")
    tasks += make_tasks([n for n in ("split", "corridor") if n in names], ["round-robin"], starts, ("paper",),
                        "round-robin")
    if scaling and "large" in names:
        from .scenario import load

        large = load("large")
        ks = range(large.n_starts) if starts is None else [k for k in starts if 0 <= k < large.n_starts]
        tasks += [Task("large", "sequential", k, "paper", robots=n, fresh_cache=True, group="scaling")
                  for n in range(1, large.n_robots + 1) for k in ks]
    return tasks


class _ScenarioQueue:
    """Runs waiting, per scenario; :meth:`take` prefers the scenario a worker just worked on, else
    the scenario with the most runs left that no worker has started (else the most runs left)."""

    def __init__(self, tasks: list[Task]):
        from collections import OrderedDict, deque

        self.by: OrderedDict[str, deque] = OrderedDict()
        for t in tasks:
            self.by.setdefault(t.scenario, deque()).append(t)
        self.started: set[str] = set()

    def take(self, prefer: str | None) -> Task | None:
        if prefer is not None and self.by.get(prefer):
            return self.by[prefer].popleft()
        left = [(len(q), name) for name, q in self.by.items() if q]
        if not left:
            return None
        fresh = [x for x in left if x[1] not in self.started]
        _, name = max(fresh or left, key=lambda x: x[0])  # ties: the first scenario in order
        self.started.add(name)
        return self.by[name].popleft()


def load_name(spec: str) -> str:
    from .scenario import load

    return load(spec).name


# ----------------------------------------------------------------------------------------------
# Summary
# ----------------------------------------------------------------------------------------------

SUMMARY_COLUMNS = [
    "group", "scenario", "planner", "compat", "start", "robots", "per_robot_view_reward", "mean_view_reward",
    "objective", "collision_rate", "env_collisions", "inter_robot_collisions", "states_explored",
    "cache_hits", "cache_misses", "render_seconds", "build_seconds", "solve_seconds", "total_seconds",
]
#: Columns that measure time (and cache state): the only ones that differ between two reproductions.
TIMING_COLUMNS = ("cache_hits", "cache_misses", "render_seconds", "build_seconds", "solve_seconds", "total_seconds")


def load_runs(out: str | Path) -> list[dict]:
    """Every run JSON under ``<out>/runs``, sorted deterministically."""
    runs = []
    for path in sorted(run_dir(out).glob("*.json")):
        with open(path) as fh:
            runs.append(json.load(fh))
    runs.sort(key=lambda r: (r.get("group", ""), r["scenario"], r["planner"], r["compat"],
                             r.get("robots", 0), -1 if r["start"] is None else r["start"]))
    return runs


def summary_rows(runs: list[dict]) -> list[dict]:
    rows = []
    for r in runs:
        sec = r["seconds"]
        rows.append({
            "group": r.get("group", "main"), "scenario": r["scenario"], "planner": r["planner"],
            "compat": r["compat"], "start": "" if r["start"] is None else r["start"], "robots": r["robots"],
            "per_robot_view_reward": repr(float(r["per_robot_view_reward"])),
            "mean_view_reward": repr(float(r["mean_view_reward"])), "objective": repr(float(r["objective"])),
            "collision_rate": r["collision_rate"], "env_collisions": r["env_collisions"],
            "inter_robot_collisions": r["inter_robot_collisions"], "states_explored": sum(r["states_explored"]),
            "cache_hits": r["cache"].get("hits", 0), "cache_misses": r["cache"].get("misses", 0),
            "render_seconds": f"{sec.get('render', 0.0):.4f}", "build_seconds": f"{sec.get('build', 0.0):.4f}",
            "solve_seconds": f"{sec.get('solve', 0.0):.4f}", "total_seconds": f"{sec.get('total', 0.0):.4f}",
        })
    return rows


def write_summary(out: str | Path) -> Path:
    """``<out>/summary.csv``: one tidy row per run (columns :data:`SUMMARY_COLUMNS`)."""
    rows = summary_rows(load_runs(out))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=SUMMARY_COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    path = Path(out) / "summary.csv"
    write_text_atomic(path, buf.getvalue())
    return path
