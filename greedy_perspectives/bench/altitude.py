"""``bench altitude``: planning with altitude as a decision against one altitude, cold, in one run.

Each round plans start configuration ``start`` of a scenario twice with the sequential planner,
each time with a new oracle on a new empty cache folder (cold: every view rendered): the scenario
as shipped (one altitude, 5 m) and its variant with ``motion.altitudes: [3, 5, 7]``
(:func:`~greedy_perspectives.runs.study_altitude.variant_scenario`). The two are interleaved, the
first one alternating round by round, and the ratio is the median of the per-round ratios of
cold wall times (issue 16's target: at most :data:`TARGET_RATIO`). States explored and views
rendered are reported beside them: the levels multiply the MDP's states, and every state is a
view to render, so the cold ratio follows the ratio of views rendered.
"""

from __future__ import annotations

import statistics
import tempfile
import time

from .. import scenario as scenario_mod
from ..oracle import RewardOracle
from ..planners import plan
from ..runs.inputs import InputError, check_index
from ..runs.study_altitude import ALTITUDES, variant_scenario
from .common import Progress

__all__ = ["bench_altitude", "TARGET_RATIO"]

TARGET_RATIO = 3.0  # issue 16: three altitudes, cold, at most 3x the single-altitude time


def _cold(sc: scenario_mod.Scenario, start: int, backend: str | None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with RewardOracle(sc, cache_dir=tmp, backend=backend, quiet=True) as oracle:
            res = plan("sequential", sc, oracle, start)
        seconds = time.perf_counter() - t0
    return {"seconds": seconds, "states": sum(r.states_explored for r in res.robots),
            "rendered": int(res.cache["misses"]), "render_seconds": float(res.timings["render"]),
            "solve_seconds": float(res.timings["build"] + res.timings["solve"]),
            "per_robot_view_reward": res.mean_view_reward / sc.n_robots}


def bench_altitude(name: str = "split", start: int = 0, rounds: int = 3, backend: str | None = None,
                   progress: Progress = None) -> dict:
    """Median cold seconds of the single- and three-altitude plans and the median per-round ratio."""
    if rounds < 1:
        raise InputError(f"rounds must be >= 1, got {rounds}", "rounds")
    single = scenario_mod.load(name)
    check_index(start, single.n_starts, "start")
    with tempfile.TemporaryDirectory() as folder:
        levels = scenario_mod.load(variant_scenario(name, folder))
    runs = []
    for r in range(rounds):
        if progress:
            progress(f"altitude {name}: round {r + 1}/{rounds}")
        order = ("single", "levels") if r % 2 == 0 else ("levels", "single")
        runs.append({k: _cold(single if k == "single" else levels, start, backend) for k in order})

    def med(kind: str, key: str) -> float:
        return statistics.median(run[kind][key] for run in runs)

    ratio = statistics.median(run["levels"]["seconds"] / run["single"]["seconds"] for run in runs)
    return {
        "scenario": name, "start": start, "planner": "sequential", "altitudes": list(ALTITUDES), "rounds": rounds,
        "single_cold_seconds": round(med("single", "seconds"), 3),
        "levels_cold_seconds": round(med("levels", "seconds"), 3),
        "ratio": round(ratio, 3), "target_ratio": TARGET_RATIO, "meets_target": ratio <= TARGET_RATIO,
        "ratio_per_round": [round(run["levels"]["seconds"] / run["single"]["seconds"], 3) for run in runs],
        "states_ratio": round(runs[0]["levels"]["states"] / runs[0]["single"]["states"], 3),
        "rendered_ratio": round(runs[0]["levels"]["rendered"] / runs[0]["single"]["rendered"], 3),
        "render_seconds_ratio": round(med("levels", "render_seconds") / med("single", "render_seconds"), 3),
        "solve_seconds_ratio": round(med("levels", "solve_seconds") / med("single", "solve_seconds"), 3),
        "single": {k: runs[0]["single"][k] for k in ("states", "rendered", "per_robot_view_reward")},
        "levels": {k: runs[0]["levels"][k] for k in ("states", "rendered", "per_robot_view_reward")},
    }
