"""Helpers shared by the planner and metrics tests: a tiny real scenario (6 x 6 map, horizon 3,
real EGL rendering) and brute-force enumeration of trajectories, independent of mdp.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from greedy_perspectives import scenario as S
from greedy_perspectives.geometry import SceneGeometry
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.planners.sequential import stationary_flags

CAM = {"focal": 2500, "width": 4000, "height": 3000, "render_scale": 0.05}


def tiny_scenario(tmp_path, n_robots=2, horizon=3, starts=((0, 0, 0), (5, 0, 2)), eps=30.0):
    hm = np.zeros((6, 6))
    hm[2, 4] = 6.0  # blocks the flight altitude
    hm[4, 2] = 3.0  # occludes only
    np.save(tmp_path / "map.npy", hm)
    traj = [[2.5 + 0.4 * t, 2.5 + 0.3 * t, 0.2 * t] for t in range(horizon)]
    data = {
        "name": "tiny",
        "world": {"height_map": "map.npy", "grid_size": 1, "flight_altitude": 5, "time_step": 0.3, "horizon": horizon},
        "motion": {"headings": 8, "max_translation": 1.5, "max_heading_change": 0.7854},
        "robots": [{"name": f"r{i}", "camera": dict(CAM, tilt=1.2 if i == 0 else 1.4),
                    "start": [starts[i][0] + 0.5, starts[i][1] + 0.5, 5, starts[i][2] * math.pi / 4]}
                   for i in range(n_robots)],
        "actors": [{"name": "a", "shape": {"type": "box", "width": 1, "length": 1, "height": 2.5}, "trajectory": traj}],
        "planner": {"stationary_reward": eps, "inter_robot_constraints": True, "round_robin_iterations": 3},
        "formation": {"robots_per_actor": 2, "radius": 2.5, "height": 5, "orientations": 8,
                      "camera": dict(CAM, tilt=1.4)},
    }
    return S.from_dict(data, tmp_path / "scenario.yaml")


def enumerate_trajectories(sc, start, reserved=None):
    """Every feasible trajectory (T, 3) from ``start`` by plain recursion (independent of mdp.py)."""
    moves = sc.motion.translations(sc.world.grid_size)
    turns = sc.motion.heading_changes()
    nx, ny = sc.world.shape
    K, T = sc.motion.headings, sc.horizon
    out = []

    def rec(path):
        if len(path) == T:
            out.append(np.array(path))
            return
        t = len(path)
        x, y, h = path[-1]
        for dx, dy in moves:
            for dh in turns:
                nx_, ny_ = x + dx, y + dy
                if not (0 <= nx_ < nx and 0 <= ny_ < ny) or sc.world.blocked[nx_, ny_]:
                    continue
                if reserved is not None and reserved[t, nx_, ny_]:
                    continue
                rec(path + [(nx_, ny_, (h + dh) % K)])

    rec([tuple(int(v) for v in start)])
    return out


def trajectory_densities(oracle, robot, trajs):
    T = len(trajs[0])
    states = np.concatenate([np.concatenate([tr, np.arange(T)[:, None]], axis=1) for tr in trajs])
    return oracle.densities(robot, states).reshape(len(trajs), T, -1).astype(np.float64)


def stationary_value(trajs, eps):
    return np.array([eps * stationary_flags(np.diff(tr, axis=0)).sum() for tr in trajs])


def tiny_oracle(sc, make_renderer) -> RewardOracle:
    """A memory-only oracle on ``sc`` drawing with a GL-checked renderer of conftest's ``make_renderer``."""
    return RewardOracle(sc, cache_dir=False, renderer=make_renderer(SceneGeometry.from_scenario(sc)))


@pytest.fixture
def tiny(tmp_path, make_renderer):
    """``(scenario, oracle)``: the tiny scenario and a memory-only oracle on it (marked ``gl``)."""
    sc = tiny_scenario(tmp_path)
    with tiny_oracle(sc, make_renderer) as oracle:
        yield sc, oracle
