"""Metrics of a plan (paper section "Sequential Planner Performance", Table "results").

- per-step view reward ``R_v(t)`` over all actors' faces and all robots (paper eq. view_reward);
- per-robot view reward: the mean of ``R_v(t)`` over the ``H`` steps divided by the scenario's
  number of robots (Forest: 2 for both planners, though the formation flies 3);
- the objective including stationary rewards (paper eq. reward);
- environment collisions (robot-steps in a blocked cell) and inter-robot collisions; the collision
  rate ``r_c`` is the number of distinct robots that share a cell with another robot at some step;
- timings, states explored per robot, oracle cache hits.

``averaging="authors-code"`` reproduces the authors' scripts, which take the mean of a per-step CSV
column with ``H + 1`` rows, the last one empty (REFERENCE.md, "Published results").
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .planners.result import PlanResult
from .rewards import AVERAGING_MODES, mean_view_reward
from .scenario import Scenario

__all__ = ["RunMetrics", "evaluate", "collisions", "cells_of"]


@dataclass(frozen=True)
class RunMetrics:
    """Everything the reproduction tabulates about one run."""

    per_robot_view_reward: float
    mean_view_reward: float  # mean over steps of R_v(t), all robots
    objective: float
    stationary_reward: float
    env_collisions: int  # robot-steps inside a blocked cell
    inter_robot_collisions: int  # (step, pair of robots) sharing a cell
    collision_rate: int  # r_c: distinct robots that share a cell with another robot at some step
    robots: int  # robots flown
    robots_counted: int  # divisor of the per-robot view reward
    states_explored: tuple[int, ...]
    render_seconds: float
    build_seconds: float
    solve_seconds: float
    total_seconds: float
    cache_hits: int
    cache_misses: int
    averaging: str

    def as_dict(self) -> dict[str, object]:
        d = asdict(self)
        d["states_explored"] = list(self.states_explored)
        return d


def cells_of(result: PlanResult, scenario: Scenario) -> np.ndarray:
    """``(T, n_robots, 2) int64`` grid cells of every robot at every step (from the poses)."""
    poses = np.stack([r.poses for r in result.robots], axis=1)  # (T, N, 4)
    return np.floor(poses[..., :2] / scenario.world.grid_size).astype(np.int64)


def collisions(result: PlanResult, scenario: Scenario) -> tuple[int, int, int]:
    """``(environment collisions, inter-robot collisions, collision rate r_c)`` of a plan.

    A robot-step collides with the environment when its cell is on the map and blocked; two robots
    collide when they occupy the same cell at the same step (paper "Non-Collision Constraints").
    With altitude levels (``motion.altitudes``) a cell blocks a planner's robot when its height is
    ``>=`` the robot's z, and under ``planner.inter_robot: cell-and-level`` two robots collide only
    at the same z too.
    """
    cells = cells_of(result, scenario)
    T, N, _ = cells.shape
    nx, ny = scenario.world.shape
    x, y = cells[..., 0], cells[..., 1]
    on_map = (x >= 0) & (x < nx) & (y >= 0) & (y < ny)
    blocked = np.zeros_like(on_map)
    if scenario.motion.altitudes:
        z = np.stack([r.poses[:, 2] if r.states is not None else np.full(T, scenario.world.flight_altitude)
                      for r in result.robots], axis=1)  # (T, N) m
        blocked[on_map] = scenario.world.height_map[x[on_map], y[on_map]] >= z[on_map]
    else:
        blocked[on_map] = scenario.world.blocked[x[on_map], y[on_map]]
    env = int(blocked.sum())
    same = (x[:, :, None] == x[:, None, :]) & (y[:, :, None] == y[:, None, :])  # (T, N, N)
    if scenario.motion.altitudes and scenario.planner.inter_robot == "cell-and-level":
        zs = np.stack([r.poses[:, 2] for r in result.robots], axis=1)  # (T, N) m
        same &= zs[:, :, None] == zs[:, None, :]
    same &= ~np.eye(N, dtype=bool)[None]
    pairs = int(np.triu(same, k=1).sum())
    rate = int(same.any(axis=(0, 2)).sum())
    return env, pairs, rate


def evaluate(result: PlanResult, scenario: Scenario, averaging: str = "paper") -> RunMetrics:
    """The metrics of ``result``; ``averaging`` is ``paper`` (mean over H steps) or ``authors-code``
    (sum over H steps divided by H + 1, as the authors' scripts effectively do)."""
    if averaging not in AVERAGING_MODES:
        raise ValueError(f"averaging must be 'paper' or 'authors-code', got {averaging!r}")
    mean = mean_view_reward(result.view_reward, averaging)
    counted = scenario.n_robots
    env, pairs, rate = collisions(result, scenario)
    tm = result.timings
    return RunMetrics(
        per_robot_view_reward=mean / counted,
        mean_view_reward=mean,
        objective=result.objective,
        stationary_reward=float(result.stationary_reward),
        env_collisions=env,
        inter_robot_collisions=pairs,
        collision_rate=rate,
        robots=result.n_robots,
        robots_counted=counted,
        states_explored=tuple(int(r.states_explored) for r in result.robots),
        render_seconds=float(tm.get("render", 0.0)),
        build_seconds=float(tm.get("build", 0.0)),
        solve_seconds=float(tm.get("solve", 0.0)),
        total_seconds=float(tm.get("total", 0.0)),
        cache_hits=int(result.cache.get("hits", 0)),
        cache_misses=int(result.cache.get("misses", 0)),
        averaging=averaging,
    )
