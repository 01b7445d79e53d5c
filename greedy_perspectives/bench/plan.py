"""``bench plan``: wall time to plan a scenario with a cold and with warm oracle caches.

Each round plans in a fresh temporary cache folder: cold (new oracle, new GL context, empty
folder), warm in memory (the same oracle plans again) and warm on disk (a new oracle on the
folder the cold run filled). The warm-disk plan must equal the cold one bit for bit
(``same_plan_from_disk_cache``, true only if it did in every round) and render nothing
(``warm_disk_misses``: the most of any round, so 0 means none in every round). Each round also
plans cold with a second render process (``render_processes=2``, :mod:`greedy_perspectives.oracle.pool`,
helper start-up included): ``cold_two_process_seconds``, ``two_process_speedup`` (cold one process
/ cold two, medians of the same rounds) and ``same_plan_two_processes`` (equal in every round).

The authors' C++ time on Split is not measured here: ``authors_cpp_seconds`` is a recorded
reference, reported with its source (``authors_cpp_seconds_source``), and no ratio is formed
from it (the benchmarks' ratios are measured in one run).
"""

from __future__ import annotations

import statistics
import tempfile
import time

import numpy as np

from .. import scenario as scenario_mod
from ..oracle import RewardOracle
from ..planners import plan
from ..runs.inputs import InputError, check_index
from .common import Progress

__all__ = ["AUTHORS_SPLIT_SECONDS", "AUTHORS_SPLIT_SOURCE", "bench_plan"]

#: The authors' C++ planner on Split, start configuration 0, s: a recorded reference, not measured.
AUTHORS_SPLIT_SECONDS = 300.0
AUTHORS_SPLIT_SOURCE = ("recorded reference (project issue 4: the authors' C++ planner on Split, start 0, "
                        "about 300 s); not measured by this benchmark")


def _one_round(sc: scenario_mod.Scenario, planner: str, start: int, backend: str | None) -> dict:
    """Seconds of the cold, warm-memory and warm-disk plans of one round, and what they found."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with RewardOracle(sc, cache_dir=tmp, backend=backend) as oracle:
            res = plan(planner, sc, oracle, start)
            cold = time.perf_counter() - t0
            t1 = time.perf_counter()
            plan(planner, sc, oracle, start)
            memory = time.perf_counter() - t1
        t2 = time.perf_counter()
        with RewardOracle(sc, cache_dir=tmp, backend=backend) as oracle:
            again = plan(planner, sc, oracle, start)
            disk_misses = oracle.stats.misses
        disk = time.perf_counter() - t2
    t3 = time.perf_counter()  # cold again, in a fresh folder, with a second render process
    with tempfile.TemporaryDirectory() as tmp2, RewardOracle(sc, cache_dir=tmp2, backend=backend,
                                                             render_processes=2) as oracle:
        two = plan(planner, sc, oracle, start)
        cold_two = time.perf_counter() - t3
    return {"cold": cold, "memory": memory, "disk": disk, "disk_misses": disk_misses, "cold_two": cold_two,
            "same_two": bool(np.array_equal(res.view_reward, two.view_reward)),
            "states": sum(rp.states_explored for rp in res.robots),
            "same": bool(np.array_equal(res.view_reward, again.view_reward))}


def bench_plan(name: str = "split", start: int = 0, planner: str = "sequential", rounds: int = 3,
               backend: str | None = None, progress: Progress = None) -> dict:
    """Median wall times over ``rounds`` to plan ``name`` from start configuration ``start`` with a
    cold oracle cache, a warm on-disk cache and a warm in-memory cache; the counts and the
    exactness flags hold over all rounds (``same_plan_from_disk_cache``: every round's warm-disk
    plan equal to its cold one; ``warm_disk_misses``: the largest of any round). ``ValueError``
    if the rounds explored different numbers of states (planning is deterministic)."""
    sc = scenario_mod.load(name)
    if rounds < 1:
        raise InputError(f"rounds must be >= 1, got {rounds}", "rounds")
    check_index(start, sc.n_starts, "start")
    runs = []
    for r in range(rounds):
        if progress:
            progress(f"plan {name}: round {r + 1}/{rounds}")
        runs.append(_one_round(sc, planner, start, backend))
    cold_s = statistics.median(run["cold"] for run in runs)
    states = {run["states"] for run in runs}
    if len(states) != 1:
        raise ValueError(f"plan {name}: rounds explored different numbers of states {sorted(states)}")
    split = name == "split"
    return {
        "scenario": name, "planner": planner, "start": start, "robots": sc.n_robots,
        "cold_seconds": round(cold_s, 3),
        "cold_two_process_seconds": round(statistics.median(run["cold_two"] for run in runs), 3),
        "two_process_speedup": round(cold_s / statistics.median(run["cold_two"] for run in runs), 3),
        "same_plan_two_processes": all(run["same_two"] for run in runs),
        "warm_disk_seconds": round(statistics.median(run["disk"] for run in runs), 3),
        "warm_memory_seconds": round(statistics.median(run["memory"] for run in runs), 3),
        "states_explored": int(states.pop()),
        "authors_cpp_seconds": AUTHORS_SPLIT_SECONDS if split else None,
        "authors_cpp_seconds_source": AUTHORS_SPLIT_SOURCE if split else None,
        "same_plan_from_disk_cache": all(run["same"] for run in runs),
        "warm_disk_misses": max(int(run["disk_misses"]) for run in runs), "rounds": rounds,
    }
