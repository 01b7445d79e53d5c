"""The formation baseline: geometry of the formation, the joint orientation choice, and the
authors' first-group criterion. Tiny real scenario: tests/planning_world.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from greedy_perspectives.oracle import OracleStats, RewardOracle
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


class PoseOracle:
    """A DensityOracle whose densities are a fixed pseudo-random function of (pose, t): a constructed
    instance for the formation's joint search (no rendering, so every choice can be enumerated)."""

    def __init__(self, n_faces: int = 3):
        self._n = n_faces
        self.stats = OracleStats()

    n_faces = property(lambda self: self._n)
    face_areas = property(lambda self: np.ones(self._n))
    face_actor = property(lambda self: np.zeros(self._n, dtype=np.int64))

    def densities(self, robot, states, inside="blind"):
        raise NotImplementedError("the formation asks for poses only")

    def densities_at(self, camera, poses, t, inside="blind"):
        out = np.empty((len(poses), self._n), dtype=np.float32)
        for k, p in enumerate(np.asarray(poses)):
            key = [int(round(1000 * v)) % (1 << 31) for v in p] + [t]
            out[k] = np.random.default_rng(key).exponential(1.0, self._n) ** 3
        return out


def _orientation_values(sc, oracle, t):
    """``(A, O, m, F)`` float64 densities of every candidate robot at step t."""
    cand = formation_poses(sc, t)
    d = oracle.densities_at(sc.formation.camera, cand.reshape(-1, 4), t)
    return d.reshape(*cand.shape[:3], -1).astype(np.float64)


def test_formation_joint_choice_and_the_authors_plain_sum_against_enumeration_with_two_actors(split):
    sc, oracle = split, PoseOracle()
    assert sc.n_actors == 2
    paper_mode, authors = plan("formation", sc, oracle), plan("formation", sc, oracle, compat="authors-code")
    differ = 0
    for t in range(sc.horizon):
        d = _orientation_values(sc, oracle, t)
        n_orient = d.shape[1]
        # paper mode: R_v of all robots, every (o_0, o_1), first maximum in lexicographic order
        vals = {(a, b): view_reward(np.concatenate([d[0, a], d[1, b]])) for a in range(n_orient)
                for b in range(n_orient)}
        best = max(vals.values())
        first = next(c for c in sorted(vals) if vals[c] == best)
        assert tuple(paper_mode.info["orientations"][t]) == first
        assert paper_mode.view_reward[t] == pytest.approx(best, rel=1e-6)
        # authors' code: the plain sum (no square root) of group 0's densities, group 1 at orientation 0
        plain = [d[0, o].sum() for o in range(n_orient)]
        assert authors.info["orientations"][t] == [int(np.argmax(plain)), 0]
        sqrt_first = int(np.argmax([view_reward(d[0, o]) for o in range(n_orient)]))
        differ += sqrt_first != int(np.argmax(plain))
    assert differ > 0  # the instance tells the plain sum from the square-root criterion
