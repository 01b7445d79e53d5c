"""Receding-horizon replanning against the offline known-trajectory plan, on one scenario.

    python examples/receding_study.py [SCENARIO] [START]

Prints, for the issue 15 study grid (W in {2, 4, 8, H} with the ``scripted`` and
``constant-velocity`` predictors, ``noisy`` with sigma in {0.25, 0.5, 1.0} m at W = 8; K = 1),
the per-robot view reward of ``receding`` as a fraction of the offline sequential plan's (both
scored on the true actor trajectories), the replan latency p50/p95 and the collisions, as JSON
lines. One memory-only oracle serves every run (warm after the first), so latencies after the
first run are not cold-cache figures (``bench replan`` measures those).
"""

from __future__ import annotations

import json
import sys

from greedy_perspectives import load
from greedy_perspectives.metrics import collisions
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.planners import plan


def main(name: str = "split", start: int = 0) -> None:
    sc = load(name)
    H = sc.horizon
    grid = [(p, w, 0.0) for p in ("scripted", "constant-velocity") for w in (2, 4, 8, H)]
    grid += [("noisy", 8, s) for s in (0.25, 0.5, 1.0)]
    with RewardOracle(sc, cache_dir=False) as oracle:
        offline = plan("sequential", sc, oracle, start)
        base = offline.per_robot_view_reward
        print(json.dumps({"scenario": name, "start": start, "offline_per_robot_view_reward": round(base, 3)}))
        for predictor, w, sigma in grid:
            res = plan("receding", sc, oracle, start, window=w, predictor=predictor, noise=sigma, seed=0)
            q = res.measured["replan_seconds"]
            print(json.dumps({"predictor": predictor, "window": w, "noise": sigma,
                              "fraction_of_offline": round(res.per_robot_view_reward / base, 4),
                              "per_robot_view_reward": round(res.per_robot_view_reward, 3),
                              "replan_p50_s": round(q["p50"], 3), "replan_p95_s": round(q["p95"], 3),
                              "collisions": collisions(res, sc), "fallbacks": res.info["fallbacks"]}), flush=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "split", int(sys.argv[2]) if len(sys.argv) > 2 else 0)
