"""Helpers shared by the planner and metrics tests: a tiny real scenario (6 x 6 map, horizon 3,
real EGL rendering) and brute-force enumeration of trajectories, independent of mdp.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from greedy_perspectives import scenario as S
from greedy_perspectives.geometry import SceneGeometry
from greedy_perspectives.oracle import OracleStats, RewardOracle
from greedy_perspectives.planners.sequential import stationary_flags

CAM = {"focal": 2500, "width": 4000, "height": 3000, "render_scale": 0.05}


def tiny_scenario(tmp_path, n_robots=2, horizon=3, starts=((0, 0, 0), (5, 0, 2)), eps=30.0, write=False):
    """The tiny real scenario (module doc) in ``tmp_path``; ``write``: its ``scenario.yaml`` too, for
    code that loads a scenario by path."""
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
    if write:
        (tmp_path / "scenario.yaml").write_text(yaml.safe_dump(data))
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


def corridor_scenario(tmp_path, starts, horizon=3, eps=0.0, distinct_cameras=False):
    """A 6 x 3 map whose middle row ``y = 1`` is the only free one (a corridor, cells ``x = 0..5``);
    robots start at ``(x, 1)`` for ``x`` in ``starts``, heading 0; one actor (never rendered: pair
    it with :class:`TableOracle`). ``distinct_cameras``: robot ``i``'s camera tilt is
    ``1.2 + 0.01 i``, so that planners that ask once per camera ask :class:`TableOracle` per robot."""
    hm = np.full((6, 3), 6.0)
    hm[:, 1] = 0.0
    np.save(tmp_path / "map.npy", hm)
    data = {
        "name": "corridor-test",
        "world": {"height_map": "map.npy", "grid_size": 1, "flight_altitude": 5, "time_step": 0.3, "horizon": horizon},
        "motion": {"headings": 8, "max_translation": 1.5, "max_heading_change": 0.7854},
        "robots": [{"name": f"r{i}", "camera": dict(CAM, tilt=1.2 + 0.01 * i * distinct_cameras),
                    "start": [x + 0.5, 1.5, 5, 0.0]} for i, x in enumerate(starts)],
        "actors": [{"name": "a", "shape": {"type": "box", "width": 1, "length": 1, "height": 2.5},
                    "trajectory": [[3.5, 1.5, 0.0]] * horizon}],
        "planner": {"stationary_reward": eps, "inter_robot_constraints": True, "round_robin_iterations": 3},
        "formation": {"robots_per_actor": 2, "radius": 2.5, "height": 5, "orientations": 8,
                      "camera": dict(CAM, tilt=1.4)},
    }
    return S.from_dict(data, tmp_path / "scenario.yaml")


class TableOracle:
    """A synthetic :class:`~greedy_perspectives.oracle.DensityOracle` for planner tests whose
    answers are set by hand: robot ``i`` sees density ``table[i][t, x, y]`` px/m^2 on face ``i``
    (one face per robot, so robots never share coverage) and nothing else, whatever the heading."""

    def __init__(self, tables):
        self.tables = [np.asarray(tb, dtype=np.float32) for tb in tables]  # each (T, nx, ny)
        self._stats = OracleStats()

    @property
    def n_faces(self) -> int:
        return len(self.tables)

    @property
    def face_areas(self) -> np.ndarray:
        return np.ones(len(self.tables))

    @property
    def face_actor(self) -> np.ndarray:
        return np.zeros(len(self.tables), dtype=np.int64)

    @property
    def stats(self) -> OracleStats:
        return self._stats

    def densities(self, robot, states, inside="blind"):
        s = np.asarray(states, dtype=np.int64)
        out = np.zeros((len(s), self.n_faces), dtype=np.float32)
        out[:, robot] = self.tables[robot][s[:, 3], s[:, 0], s[:, 1]]
        return out

    def densities_at(self, camera, poses, t, inside="blind"):
        raise NotImplementedError("TableOracle answers discrete states only")
