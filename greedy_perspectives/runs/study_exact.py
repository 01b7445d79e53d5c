"""The optimality-gap study: greedy planners against the exact joint optimum on small instances.

:func:`random_instance` makes instance ``index`` of a study with seed ``seed`` (a pure function
of both: the same pair gives the same scenario, bit for bit): an 8 x 8 map of 1 m cells with
random obstacles (each cell with probability 0.15: 6 m, which blocks the 5 m flight altitude, or
3 m, which only occludes), 1 or 2 box actors (1 x 1 x 2.5 m) walking straight at 0.3-0.6 m per step
from random open cells (they may walk through obstacles: the study is about planning, not
actors), 2 robots on distinct open cells with random headings (cameras as the
paper's: tilts 1.2 and 1.4 rad, render scale 0.1), horizon 4, 5 or 6, stationary reward 100 (the
paper's), inter-robot constraints on.

:func:`exact_study` plans every instance with ``sequential``, ``round-robin``, ``nocol`` and
``exact`` (with and without constraints) through a real in-memory :class:`RewardOracle` and
records each planner's objective (view reward plus stationary reward, what every planner
maximises) and its ratio to the optimum of the same problem: sequential and round robin against
the constrained optimum, ``nocol`` against the unconstrained one (the 1/2 guarantee's setting).
A ratio counts as optimal when it is >= 1 - 1e-9.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import scenario as S
from ..oracle import RewardOracle
from ..planners import PlanResult, plan
from ..procs import Outcome, ProcessMap

__all__ = ["random_instance", "exact_study", "StudyResult", "COMPARISONS", "OPTIMAL_TOL", "write_exact_study",
           "table_markdown", "REPORT_INSTANCES"]

#: (planner, its options, the exact run it is compared with) in table order.
COMPARISONS = (("sequential", "exact"), ("round-robin", "exact"), ("nocol", "exact-nocol"))
OPTIMAL_TOL = 1e-9  # a ratio >= 1 - OPTIMAL_TOL counts as optimal
_CAM = {"focal": 2500, "width": 4000, "height": 3000, "render_scale": 0.1}
_N = 8  # map side, cells
#: instances of the study ``reproduce`` runs for its REPORT.md section (the issue's ">= 100")
REPORT_INSTANCES = 100
#: instances per worker process (each starts by importing the package, about 1 s; 100 instances
#: in two processes: 47.3 s with 10 a process, 42.8 s with 25, 66.2 s in one process before)
_CHUNK = 25


def random_instance(seed: int, index: int, folder: str | Path) -> S.Scenario:
    """Instance ``index`` of the study with ``seed`` (module doc); its map file goes to ``folder``."""
    rng = np.random.default_rng([seed, index])
    T = int(rng.integers(4, 7))
    hm = np.where(rng.random((_N, _N)) < 0.15, rng.choice([3.0, 6.0], size=(_N, _N)), 0.0)
    open_cells = np.argwhere(hm == 0.0)  # robots and actors start on open ground
    path = Path(folder) / f"instance{index}"
    path.mkdir(parents=True, exist_ok=True)
    np.save(path / "map.npy", hm)
    cells = open_cells[rng.choice(len(open_cells), size=4, replace=False)]  # 2 robots, up to 2 actors
    actors = []
    for a in range(int(rng.integers(1, 3))):
        x0, y0 = cells[2 + a] + 0.5
        yaw = float(rng.uniform(-np.pi, np.pi))
        speed = float(rng.uniform(0.3, 0.6))
        d = speed * np.array([-np.sin(yaw), np.cos(yaw)])  # yaw 0 looks along +y
        traj = [[float(np.clip(x0 + d[0] * t, 0.5, _N - 0.5)), float(np.clip(y0 + d[1] * t, 0.5, _N - 0.5)), yaw]
                for t in range(T)]
        actors.append({"name": f"actor{a}", "shape": {"type": "box", "width": 1, "length": 1, "height": 2.5},
                       "trajectory": traj})
    robots = [{"name": f"robot{i}", "camera": dict(_CAM, tilt=1.2 if i == 0 else 1.4),
               "start": [float(cells[i][0]) + 0.5, float(cells[i][1]) + 0.5, 5.0,
                         float(rng.integers(0, 8)) * np.pi / 4]} for i in range(2)]
    data = {"name": f"exact-study-{seed}-{index}",
            "world": {"height_map": "map.npy", "grid_size": 1, "flight_altitude": 5, "time_step": 0.3, "horizon": T},
            "motion": {"headings": 8, "max_translation": 1.5, "max_heading_change": 0.7854},
            "robots": robots, "actors": actors,
            "planner": {"stationary_reward": 100, "inter_robot_constraints": True, "round_robin_iterations": 5}}
    return S.from_dict(data, path / "scenario.yaml")


@dataclass
class StudyResult:
    """Per instance: its description and each run's objective; ``worst``: the instance where
    sequential is furthest below the constrained optimum, with both plans (for the figure)."""

    instances: list[dict[str, Any]] = field(default_factory=list)
    worst: tuple[S.Scenario, PlanResult, PlanResult] | None = None

    def ratios(self, planner: str, reference: str) -> np.ndarray:
        """``(n,) float64``: ``planner``'s objective over ``reference``'s, per instance."""
        return np.array([r["objective"][planner] / r["objective"][reference] for r in self.instances])

    def summary(self) -> list[dict[str, Any]]:
        """One row per :data:`COMPARISONS`: mean, min, fraction optimal, instances."""
        rows = []
        for planner, ref in COMPARISONS:
            q = self.ratios(planner, ref)
            rows.append({"planner": planner, "reference": ref, "instances": len(q), "mean": float(q.mean()),
                         "min": float(q.min()), "optimal": float((q >= 1 - OPTIMAL_TOL).mean())})
        return rows


def _plan_instance(sc: S.Scenario) -> dict[str, PlanResult]:
    with RewardOracle(sc, cache_dir=False, quiet=True) as oracle:
        return {"sequential": plan("sequential", sc, oracle), "round-robin": plan("round-robin", sc, oracle),
                "nocol": plan("nocol", sc, oracle), "exact": plan("exact", sc, oracle, constraints=True),
                "exact-nocol": plan("exact", sc, oracle, constraints=False)}


def _study_row(job: tuple[int, int, str]) -> tuple[dict[str, Any], tuple[S.Scenario, PlanResult, PlanResult]]:
    """Instance ``index`` of ``job = (seed, index, folder)`` planned by every planner: its row of
    the study and ``(scenario, sequential, exact)`` (in a worker process when there are two)."""
    seed, i, folder = job
    sc = random_instance(seed, i, folder)
    res = _plan_instance(sc)
    row = {"index": i, "horizon": sc.horizon, "actors": len(sc.actors),
           "obstacles": int((sc.world.height_map > 0).sum()),
           "objective": {k: r.objective for k, r in res.items()},
           "joint_states": res["exact"].info["joint_states"],
           "exact_seconds": res["exact"].timings["total"]}
    return row, (sc, res["sequential"], res["exact"])


def exact_study(instances: int = 100, seed: int = 0,
                progress: Callable[[int, int, dict[str, Any]], None] | None = None,
                workers: int = 1) -> StudyResult:
    """Plan ``instances`` random instances (module doc) with every planner; ``progress(i, n, row)``
    after each, in instance order. ``workers`` > 1 plans them in that many processes at a time
    (:class:`~greedy_perspectives.procs.ProcessMap`: chunks of :data:`_CHUNK` instances, no GL
    state inherited, the caller's ``__main__`` never run again). Every instance is a pure function
    of ``(seed, index)`` and gets its own in-memory oracle, so the rows, their order and the worst
    instance are the same for any number of workers (the per-instance ``exact_seconds`` apart); a
    worker's failure is raised here as a ``RuntimeError`` naming the instance."""
    if instances < 1:
        raise ValueError(f"instances must be >= 1, got {instances}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    out = StudyResult()
    worst = np.inf
    with tempfile.TemporaryDirectory(prefix="exact-study-") as folder:
        jobs = [(seed, i, folder) for i in range(instances)]
        n_proc = min(workers, instances)
        if n_proc > 1:
            chunk = max(1, min(_CHUNK, -(-instances // n_proc)))  # every process busy on a small study
            done = ProcessMap("greedy_perspectives.runs.study_exact:_study_row", jobs, n_proc, chunk=chunk)
            rows: Iterable[tuple[dict[str, Any], tuple[S.Scenario, PlanResult, PlanResult]]] = (
                _value(o, i) for i, o in enumerate(done))
        else:
            done, rows = None, map(_study_row, jobs)
        try:
            for i, (row, (sc, seq, ex)) in enumerate(rows):
                out.instances.append(row)
                q = seq.objective / ex.objective
                if q < worst:  # the first of equal worst ratios, in instance order
                    worst, out.worst = q, (sc, seq, ex)
                if progress is not None:
                    progress(i, instances, row)
        finally:
            if done is not None:
                done.close()
    return out


def _value(outcome: Outcome, index: int) -> Any:
    """A worker's result for instance ``index``, or its failure raised here."""
    if outcome.error is not None:
        raise RuntimeError(f"exact study, instance {index}: {outcome.error}")
    return outcome.value


def table_markdown(rows: list[dict[str, Any]]) -> str:
    """The ratio table: one row per comparison (:meth:`StudyResult.summary` rows)."""
    lines = ["| planner | vs | instances | mean | min | optimal |", "| --- | --- | ---: | ---: | ---: | ---: |"]
    lines += [f"| {r['planner']} | {r['reference']} | {r['instances']} | {r['mean']:.4f} | {r['min']:.4f} | "
              f"{100 * r['optimal']:.0f}% |" for r in rows]
    return "\n".join(lines) + "\n"


def write_exact_study(folder: str | Path, instances: int = REPORT_INSTANCES, seed: int = 0,
                      progress: Callable[[int, int, dict[str, Any]], None] | None = None,
                      force: bool = False, workers: int | None = None) -> dict[str, Any]:
    """Run :func:`exact_study` and write ``study.json`` (seed, summary, every instance, seconds),
    ``table.md``, ``histogram.png`` and ``worst.png`` into ``folder``; returns the JSON object.
    ``workers``: processes planning the instances (:func:`exact_study`; default: the CPU count).
    Resumable: a ``study.json`` there of the same ``instances`` and ``seed`` is returned as it is
    (unless ``force``)."""
    import json
    import time

    from ..figures.study import ratio_histogram, worst_instance
    from ..files import write_bytes_atomic

    folder = Path(folder)
    done = folder / "study.json"
    if done.is_file() and not force:
        try:
            old = json.loads(done.read_text())
            if old.get("seed") == seed and len(old.get("instances", ())) == instances:
                return dict(old)
        except (OSError, ValueError):
            pass  # unreadable: run it again
    t0 = time.perf_counter()
    res = exact_study(instances, seed, progress, workers=workers or os.cpu_count() or 1)
    folder.mkdir(parents=True, exist_ok=True)
    rows = res.summary()
    write_bytes_atomic(folder / "table.md", table_markdown(rows).encode())
    ratio_histogram(res, folder / "histogram.png")
    worst = None
    if res.worst is not None:
        worst_instance(*res.worst, folder / "worst.png")
        sc, seq, ex = res.worst
        worst = {"scenario": sc.name, "sequential": seq.objective, "exact": ex.objective}
    obj = {"seed": seed, "summary": rows, "worst": worst, "seconds": time.perf_counter() - t0,
           "instances": res.instances}
    write_bytes_atomic(done, json.dumps(obj, indent=1).encode())  # last: its presence means done
    return obj
