"""``bench altitude``: planning with altitude as a decision against one altitude, cold, in one run.

Each round plans start configuration ``start`` of a scenario with the sequential planner, each
time with a new oracle on a new empty cache folder (cold: every view rendered): the scenario as
shipped (one altitude, 5 m) and its variant with ``motion.altitudes: [3, 5, 7]``
(:func:`~greedy_perspectives.runs.study_altitude.variant_scenario`), each with the render
processes ``plan`` uses by default (``--render-processes auto``:
:func:`~greedy_perspectives.oracle.pool.auto_render_processes`, 2 on a 2-core machine) and with
one process. The four runs of a round are interleaved, the first one rotating round by round; a
ratio is the median of the per-round ratios of cold wall times. ``ratio`` (issue 16's target: at
most :data:`TARGET_RATIO`) is ``plan``'s default; ``one_process`` holds the same figures with
one render process. States explored and views rendered are reported beside them: the levels
multiply the MDP's states, and every state is a view to render, so the one-process ratio
follows the ratio of views rendered; a second process gains more on the larger plan.
"""

from __future__ import annotations

import statistics
import tempfile
import time

from .. import scenario as scenario_mod
from ..oracle import RewardOracle
from ..oracle.pool import auto_render_processes
from ..planners import plan
from ..runs.inputs import InputError, check_index
from ..runs.study_altitude import ALTITUDES, variant_scenario
from .common import Progress

__all__ = ["bench_altitude", "TARGET_RATIO"]

TARGET_RATIO = 3.0  # issue 16: three altitudes, cold, at most 3x the single-altitude time


def _cold(sc: scenario_mod.Scenario, start: int, backend: str | None, processes: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with RewardOracle(sc, cache_dir=tmp, backend=backend, quiet=True, render_processes=processes) as oracle:
            res = plan("sequential", sc, oracle, start)
        seconds = time.perf_counter() - t0
    return {"seconds": seconds, "states": sum(r.states_explored for r in res.robots),
            "rendered": int(res.cache["misses"]), "render_seconds": float(res.timings["render"]),
            "solve_seconds": float(res.timings["build"] + res.timings["solve"]),
            "per_robot_view_reward": res.mean_view_reward / sc.n_robots}


def _figures(runs: list[dict], processes: int) -> dict:
    """Median cold seconds of both plans at ``processes`` and the median per-round ratio."""
    def med(kind: str, key: str) -> float:
        return statistics.median(run[(kind, processes)][key] for run in runs)

    per_round = [run[("levels", processes)]["seconds"] / run[("single", processes)]["seconds"] for run in runs]
    ratio = statistics.median(per_round)
    return {"render_processes": processes,
            "single_cold_seconds": round(med("single", "seconds"), 3),
            "levels_cold_seconds": round(med("levels", "seconds"), 3),
            "ratio": round(ratio, 3), "meets_target": ratio <= TARGET_RATIO,
            "ratio_per_round": [round(r, 3) for r in per_round],
            "render_seconds_ratio": round(med("levels", "render_seconds") / med("single", "render_seconds"), 3),
            "solve_seconds_ratio": round(med("levels", "solve_seconds") / med("single", "solve_seconds"), 3)}


def bench_altitude(name: str = "split", start: int = 0, rounds: int = 3, backend: str | None = None,
                   progress: Progress = None) -> dict:
    """The cold single- and three-altitude plans at ``plan``'s default render processes and at one
    (module doc); the top-level figures are the default's."""
    if rounds < 1:
        raise InputError(f"rounds must be >= 1, got {rounds}", "rounds")
    single = scenario_mod.load(name)
    check_index(start, single.n_starts, "start")
    with tempfile.TemporaryDirectory() as folder:
        levels = scenario_mod.load(variant_scenario(name, folder))
    procs = auto_render_processes()
    kinds = [(k, p) for p in dict.fromkeys((procs, 1)) for k in ("single", "levels")]
    runs = []
    for r in range(rounds):
        if progress:
            progress(f"altitude {name}: round {r + 1}/{rounds}")
        order = kinds[r % len(kinds):] + kinds[:r % len(kinds)]
        runs.append({(k, p): _cold(single if k == "single" else levels, start, backend, p) for k, p in order})
    first = runs[0]
    return {
        "scenario": name, "start": start, "planner": "sequential", "altitudes": list(ALTITUDES), "rounds": rounds,
        **_figures(runs, procs), "target_ratio": TARGET_RATIO,
        "one_process": _figures(runs, 1),
        "states_ratio": round(first[("levels", 1)]["states"] / first[("single", 1)]["states"], 3),
        "rendered_ratio": round(first[("levels", 1)]["rendered"] / first[("single", 1)]["rendered"], 3),
        "single": {k: first[("single", 1)][k] for k in ("states", "rendered", "per_robot_view_reward")},
        "levels": {k: first[("levels", 1)][k] for k in ("states", "rendered", "per_robot_view_reward")},
    }
