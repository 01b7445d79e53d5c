"""``bench replan``: latency of receding-horizon replanning (:mod:`..planners.receding`), cold cache.

Per case (scenario, window W): a memory-only oracle with an empty memo (its GL context made
before the clock starts), with ``plan``'s render processes
(:func:`~greedy_perspectives.oracle.pool.auto_render_processes`: 2 on a 2-core machine, the
helper ready before the clock starts), replanning every step (K = 1) with the ``constant-velocity`` predictor
from start configuration 0. Reported: replan latency p50/p95/max (s), states explored and
rendered per replan (mean, max), and the split of the replan time between rendering, MDP build,
solve and the rest (densities bookkeeping, rewards, prediction) summed over the replans. The
issue's real-time targets (Split, 4 robots: W = 8 p95 <= 0.1 s, W = 15 p95 <= 0.3 s) are
reported beside the measurement (``target_p95_seconds``, ``meets_target``).
"""

from __future__ import annotations

import numpy as np

from .. import scenario as scenario_mod
from ..oracle import RewardOracle
from ..oracle.pool import auto_render_processes
from ..planners.receding import plan_receding
from .common import Progress

__all__ = ["bench_replan", "REPLAN_CASES", "REPLAN_TARGETS"]

#: ``(scenario, window)`` cases of ``bench replan``: the targets on Split, Large and Forest for the record.
REPLAN_CASES = (("split", 8), ("split", 15), ("large", 6), ("forest", 8))
#: p95 replan latency targets, s, per ``(scenario, window)`` (issue 15).
REPLAN_TARGETS = {("split", 8): 0.1, ("split", 15): 0.3}


def _case(name: str, window: int, backend: str | None, processes: int | None = None) -> dict:
    sc = scenario_mod.load(name)
    procs = auto_render_processes() if processes is None else processes
    with RewardOracle(sc, cache_dir=False, backend=backend, render_processes=procs) as oracle:
        oracle.renderer  # noqa: B018  # make the GL context outside the timed replans
        oracle.wait_for_render_helper()  # and the helper's (with two render processes)
        res = plan_receding(sc, oracle, 0, window=window, replan_every=1, predictor="constant-velocity")
    reps = res.measured["replans"]
    sec = {k: float(sum(r[k] for r in reps)) for k in ("seconds", "render", "build", "solve")}
    rendered = np.array([r["rendered"] for r in reps])
    states = np.array([r["states"] for r in reps])
    target = REPLAN_TARGETS.get((name, window))
    p95 = res.measured["replan_seconds"]["p95"]
    return {
        "scenario": name, "robots": sc.n_robots, "window": window, "render_processes": procs, "replans": len(reps),
        "replan_seconds": {k: round(v, 4) for k, v in res.measured["replan_seconds"].items()},
        "states_per_replan": {"mean": float(states.mean()), "max": int(states.max())},
        "rendered_per_replan": {"mean": float(rendered.mean()), "max": int(rendered.max())},
        "split_seconds": {"render": round(sec["render"], 3), "build": round(sec["build"], 3),
                          "solve": round(sec["solve"], 3),
                          "other": round(sec["seconds"] - sec["render"] - sec["build"] - sec["solve"], 3),
                          "total": round(sec["seconds"], 3)},
        "per_robot_view_reward": round(res.per_robot_view_reward, 3),
        "fallbacks": int(res.info["fallbacks"]),
        "target_p95_seconds": target, "meets_target": None if target is None else bool(p95 <= target),
    }


def bench_replan(cases: tuple[tuple[str, int], ...] = REPLAN_CASES, backend: str | None = None,
                 progress: Progress = None) -> dict:
    """One cold-cache receding run per ``(scenario, window)`` case (module docstring)."""
    out = []
    for name, window in cases:
        if progress:
            progress(f"replan {name} W={window}")
        out.append(_case(name, window, backend))
    return {"predictor": "constant-velocity", "replan_every": 1, "start": 0, "cache": "cold (memory only)",
            "cases": out}
