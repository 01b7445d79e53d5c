#!/usr/bin/env python3
"""A planner that is not ours, written against the HTTP client only: the oracle serving "other planners".

One robot, continuous poses, the whole horizon. The other robots hover at their start poses and
their coverage is the *prior*; the objective is this robot's marginal gain on top of it, summed
over the steps (paper eq. sequential, on continuous poses instead of the grid):

1. starting plan: hover at the start pose;
2. greedy: step by step, sample poses reachable from the previous one (within the scenario's
   per-step translation and heading bounds, on the map, outside blocked cells) and keep the one
   with the largest gain (one request per step scores all samples at once: ``view_gains``);
3. local search (hill climbing): perturb the pose of a random step by up to half a step, keep
   the perturbation if it stays within reach of both neighbours and its gain is larger.

It prints the objective of the starting plan, after the greedy pass and after the local search
(``--json``: one JSON object). Run a server first::

    greedy-perspectives serve split &
    python examples/sampling_planner.py --url http://127.0.0.1:8765 --scenario split
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from greedy_perspectives.client import OracleClient, PoseViews


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles into [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


class Problem:
    """What the planner knows, all from ``describe``: map, blocked cells, motion bounds, starts."""

    def __init__(self, client: OracleClient, robot: int, start: int):
        d = client.describe()
        self.client, self.robot = client, robot
        self.horizon = d["horizon"]
        self.extent = np.array(d["grid"]["extent"], dtype=float)
        self.cell = float(d["grid"]["cell_size"])
        self.blocked = np.zeros((d["grid"]["nx"], d["grid"]["ny"]), dtype=bool)
        for i, j in d["blocked_cells"]:
            self.blocked[i, j] = True
        self.step = float(d["motion"]["max_translation"])
        self.turn = float(d["motion"]["max_heading_change"])
        starts = np.array(d["starts"][start], dtype=float)  # (n_robots, 4) x, y, z, theta
        self.start = starts[robot]
        self.others = [r for r in range(len(starts)) if r != robot]
        self.prior = self._prior(starts)

    def _prior(self, starts: np.ndarray) -> np.ndarray:
        """Coverage ``(horizon, n_faces)`` of the other robots hovering at their start poses."""
        steps = np.arange(self.horizon)
        views = [PoseViews(r, np.column_stack([np.repeat(starts[r][None], self.horizon, 0), steps]))
                 for r in self.others]
        if not views:
            n_faces = len(self.client.describe()["faces"])
            return np.zeros((self.horizon, n_faces))
        return self.client.view_reward(views).coverage

    def feasible(self, prev: np.ndarray | None, cand: np.ndarray, nxt: np.ndarray | None = None) -> np.ndarray:
        """Which candidate poses ``(n, 4)`` are on the map, outside blocked cells and within one
        step (translation and heading change) of ``prev`` and ``nxt``."""
        ok = (cand[:, 0] >= 0) & (cand[:, 1] >= 0) & (cand[:, 0] < self.extent[0]) & (cand[:, 1] < self.extent[1])
        ij = np.clip(np.floor(cand[:, :2] / self.cell).astype(int), 0, np.array(self.blocked.shape) - 1)
        ok &= ~self.blocked[ij[:, 0], ij[:, 1]]
        for other in (prev, nxt):
            if other is not None:
                ok &= np.hypot(*(cand[:, :2] - other[:2]).T) <= self.step + 1e-9
                ok &= np.abs(wrap(cand[:, 3] - other[3])) <= self.turn + 1e-9
        return ok

    def sample(self, rng: np.random.Generator, around: np.ndarray, n: int, shrink: float = 1.0) -> np.ndarray:
        """``n`` poses within ``shrink`` of a step of ``around`` (uniform in the disc and the heading range)."""
        r = shrink * self.step * np.sqrt(rng.uniform(0, 1, n))
        a = rng.uniform(-math.pi, math.pi, n)
        out = np.repeat(around[None], n, axis=0)
        out[:, 0] += r * np.cos(a)
        out[:, 1] += r * np.sin(a)
        out[:, 3] = wrap(out[:, 3] + rng.uniform(-shrink * self.turn, shrink * self.turn, n))
        return out

    def gains(self, poses: np.ndarray, t: int) -> np.ndarray:
        """Gain of each pose ``(n, 4)`` alone at step ``t`` on top of the prior: one request."""
        rows = np.column_stack([poses, np.full(len(poses), t)])
        return self.client.marginal_gain([PoseViews(self.robot, rows)], self.prior)

    def objective(self, plan: np.ndarray) -> float:
        """Marginal gain of the whole trajectory ``(horizon, 4)`` on top of the prior."""
        rows = np.column_stack([plan, np.arange(self.horizon)])
        return self.client.view_reward([PoseViews(self.robot, rows)], self.prior).marginal_gain


def greedy(p: Problem, rng: np.random.Generator, samples: int) -> np.ndarray:
    plan = np.repeat(p.start[None], p.horizon, axis=0)
    for t in range(1, p.horizon):
        cand = np.vstack([plan[t - 1][None], p.sample(rng, plan[t - 1], samples)])  # staying is a candidate
        cand = cand[p.feasible(plan[t - 1], cand)]
        plan[t] = cand[int(np.argmax(p.gains(cand, t)))]
    return plan


def local_search(p: Problem, plan: np.ndarray, rng: np.random.Generator, samples: int, iterations: int) -> np.ndarray:
    plan = plan.copy()
    for _ in range(iterations):
        t = int(rng.integers(1, p.horizon))
        nxt = plan[t + 1] if t + 1 < p.horizon else None
        cand = np.vstack([plan[t][None], p.sample(rng, plan[t], samples, shrink=0.5)])  # current pose first
        cand = cand[p.feasible(plan[t - 1], cand, nxt)]
        g = p.gains(cand, t)
        if g.max() > g[0]:
            plan[t] = cand[int(np.argmax(g))]
    return plan


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--url", default="http://127.0.0.1:8765")
    ap.add_argument("--scenario", default=None, help="default: the only one the service loads")
    ap.add_argument("--robot", type=int, default=0)
    ap.add_argument("--start", type=int, default=0, help="start configuration")
    ap.add_argument("--samples", type=int, default=48, help="sampled poses per step")
    ap.add_argument("--iterations", type=int, default=30, help="local-search steps")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)

    client = OracleClient(args.url, args.scenario)
    rng = np.random.default_rng(args.seed)
    p = Problem(client, args.robot, args.start)
    hover = np.repeat(p.start[None], p.horizon, axis=0)
    before = p.objective(hover)
    plan = greedy(p, rng, args.samples)
    after_greedy = p.objective(plan)
    plan = local_search(p, plan, rng, args.samples, args.iterations)
    after = p.objective(plan)
    result = {"scenario": client.scenario(), "robot": args.robot, "start": args.start, "before": before,
              "after_greedy": after_greedy, "after": after,
              "improvement_percent": 100.0 * (after - before) / before if before else None,
              "plan": plan.tolist()}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{result['scenario']}, robot {args.robot}, start {args.start}: marginal gain over the other "
              f"robots hovering at their starts")
        rows = [("starting plan (hover at the start pose)", before), ("greedy over sampled poses", after_greedy),
                (f"after {args.iterations} local-search steps", after)]
        for label, value in rows:
            print(f"  {label + ':':<42} {value:10.1f}")
        if before:
            print(f"  improvement: {result['improvement_percent']:+.1f} %")
    return 0 if after >= before else 1


if __name__ == "__main__":
    sys.exit(main())
