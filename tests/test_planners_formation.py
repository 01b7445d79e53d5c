"""The formation baseline: geometry of the formation, the joint orientation choice, and the
authors' first-group criterion. Tiny real scenario: tests/planning_world.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.planners import plan
from greedy_perspectives.planners.formation import formation_poses, separation_angle
from greedy_perspectives.rewards import view_reward

from .planning_world import tiny

__all__ = ["tiny"]  # the fixture, imported for pytest


def test_formation_robots_sit_at_the_radius_and_face_the_actor(tiny):
    sc, oracle = tiny
    res = plan("formation", sc, oracle)
    f = sc.formation
    assert res.n_robots == f.robots_per_actor * sc.n_actors
    actor = sc.actors[0].trajectory
    for r in res.robots:
        d = r.poses[:, :2] - actor[:, :2]
        assert np.allclose(np.hypot(d[:, 0], d[:, 1]), f.radius)
        assert np.allclose(r.poses[:, 2], f.height)
        view = np.stack([-np.sin(r.poses[:, 3]), np.cos(r.poses[:, 3])], axis=1)  # yaw 0 looks along +y
        assert np.allclose(view, -d / f.radius)
    # two robots per actor are separated by pi/2
    a0 = np.arctan2(*(res.robots[0].poses[:, 1::-1] - actor[:, 1::-1]).T)
    a1 = np.arctan2(*(res.robots[1].poses[:, 1::-1] - actor[:, 1::-1]).T)
    assert np.allclose(np.mod(a1 - a0, 2 * np.pi), separation_angle(2)) and separation_angle(2) == math.pi / 2
    assert separation_angle(3) == pytest.approx(2 * math.pi / 3)


def test_formation_picks_the_best_orientation_of_all_actors_each_step(tiny):
    sc, oracle = tiny
    res = plan("formation", sc, oracle)
    for t in range(sc.horizon):
        cand = formation_poses(sc, t)  # (A, O, m, 4), A = 1
        d = oracle.densities_at(sc.formation.camera, cand.reshape(-1, 4), t).reshape(cand.shape[1], cand.shape[2], -1)
        per_orientation = [view_reward(d[o]) for o in range(cand.shape[1])]
        assert res.view_reward[t] == pytest.approx(max(per_orientation), rel=1e-9)
        assert res.info["orientations"][t][0] == int(np.argmax(per_orientation))


def test_formation_authors_code_optimises_only_the_first_group(split, split_renderer):
    sc = split
    with RewardOracle(sc, cache_dir=False, renderer=split_renderer) as oracle:
        res = plan("formation", sc, oracle, compat="authors-code")
        assert all(o[1] == 0 for o in res.info["orientations"])
        good = plan("formation", sc, oracle)
        assert good.view_reward.mean() > res.view_reward.mean()
