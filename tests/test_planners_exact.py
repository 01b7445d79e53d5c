"""The exact joint planner: equal to plain enumeration of all trajectory pairs (with and without
inter-robot constraints), never below the greedy planners, three robots on a corridor where the
greedy pass gets nothing, and the size guard. Tiny real scenarios: tests/planning_world.py."""

from __future__ import annotations

import numpy as np
import pytest

from greedy_perspectives.metrics import collisions
from greedy_perspectives.planners import plan
from greedy_perspectives.planners.exact import plan_exact

from .planning_world import (
    TableOracle,
    corridor_scenario,
    enumerate_trajectories,
    stationary_value,
    tiny,
    tiny_oracle,
    tiny_scenario,
    trajectory_densities,
)

__all__ = ["tiny"]  # the fixture, imported for pytest


def brute_force(sc, oracle, constraints):
    """Best joint objective over every pair of trajectories, and the pairs' (value) matrix."""
    starts = sc.start_states(0)
    eps = sc.planner.stationary_reward
    trajs = [enumerate_trajectories(sc, s) for s in starts]
    dens = [trajectory_densities(oracle, i, tr) for i, tr in enumerate(trajs)]
    stat = [stationary_value(tr, eps) for tr in trajs]
    joint = np.sqrt(dens[0][:, None] + dens[1][None, :]).sum(axis=(2, 3)) + stat[0][:, None] + stat[1][None, :]
    if constraints:
        c0 = np.array([tr[:, :2] for tr in trajs[0]])  # (n0, T, 2)
        c1 = np.array([tr[:, :2] for tr in trajs[1]])
        clash = (c0[:, None] == c1[None, :]).all(axis=3).any(axis=2)  # same cell at some step
        joint = np.where(clash, -np.inf, joint)
    return joint, trajs


@pytest.mark.parametrize("constraints", [True, False])
@pytest.mark.parametrize("starts", [((0, 0, 0), (5, 0, 2)), ((1, 1, 0), (2, 1, 4))])
def test_exact_equals_plain_enumeration_of_all_trajectory_pairs(tmp_path, make_renderer, constraints, starts):
    sc = tiny_scenario(tmp_path, starts=starts)
    with tiny_oracle(sc, make_renderer) as oracle:
        joint, trajs = brute_force(sc, oracle, constraints)
        res = plan_exact(sc, oracle, 0, constraints=constraints)
        assert res.objective == pytest.approx(joint.max(), rel=1e-9)
        assert res.info["value"] == pytest.approx(joint.max(), rel=1e-9)
        i0 = next(k for k, tr in enumerate(trajs[0]) if np.array_equal(tr, res.robots[0].states))
        i1 = next(k for k, tr in enumerate(trajs[1]) if np.array_equal(tr, res.robots[1].states))
        assert joint[i0, i1] == pytest.approx(res.objective, rel=1e-9)  # a feasible pair, collision-free
        if constraints:
            assert collisions(res, sc) == (0, 0, 0)
            # the greedy planners are feasible pairs too: never above the optimum
            for name in ("sequential", "round-robin"):
                assert plan(name, sc, oracle, 0).objective <= res.objective * (1 + 1e-12)
        else:
            assert plan("nocol", sc, oracle, 0).objective <= res.objective * (1 + 1e-12)
        assert plan("exact", sc, oracle, 0, constraints=constraints).objective == res.objective  # deterministic


def test_three_robots_on_a_corridor_where_the_greedy_pass_gets_nothing(tmp_path):
    # robots 0 (x = 1) and 1 (x = 2) want x = 0 and x = 1, robot 2 starts at the dead end x = 0: at
    # t = 1 only one of them can reach its target (robot 2 must step aside), at t = 2 both can
    tables = [np.zeros((3, 6, 3)) for _ in range(3)]
    tables[0][:, 0, 1] = 1e4
    tables[1][:, 1, 1] = 1e4
    sc = corridor_scenario(tmp_path, (1, 2, 0))
    oracle = TableOracle(tables)
    res = plan("exact", sc, oracle, 0)
    assert res.view_reward.tolist() == [0.0, 100.0, 200.0]
    assert collisions(res, sc) == (0, 0, 0)
    # the only plan worth 300: robot 0 swaps with robot 2 at t = 1, robot 1 swaps with it at t = 2
    assert [r.states[:, 0].tolist() for r in res.robots] == [[1, 0, 0], [2, 2, 1], [0, 1, 2]]
    assert plan("sequential", sc, oracle, 0).view_reward.tolist() == [0.0, 0.0, 0.0]
    # without constraints every robot sits on its target from t = 1
    assert plan("exact", sc, oracle, 0, constraints=False).view_reward.tolist() == [0.0, 200.0, 200.0]


def test_the_size_guard_names_the_joint_state_count_and_the_limit_before_rendering(tiny):
    sc, oracle = tiny
    misses = oracle.stats.misses
    with pytest.raises(ValueError, match=r"exact planner: [\d,]+ joint states .* exceed the limit of 100;"):
        plan_exact(sc, oracle, 0, limit=100)
    assert oracle.stats.misses == misses
    res = plan_exact(sc, oracle, 0)
    assert res.info["joint_states"] > 100 and res.planner == "exact"
