"""Metrics of a plan: exact values on small constructed PlanResults (no rendering), and on real
plans of the tiny scenario (tests/planning_world.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from greedy_perspectives.metrics import cells_of, collisions, evaluate
from greedy_perspectives.planners import plan
from greedy_perspectives.planners.result import PlanResult, RobotPlan

from .planning_world import tiny, tiny_scenario

__all__ = ["tiny"]  # the fixture, imported for pytest


def made_up(sc, cells, view_reward, planner="sequential", compat="paper", counted=None, stationary_reward=0.0,
            **kw) -> PlanResult:
    """A PlanResult whose robot ``i`` is at cell ``cells[t][i]`` (centre, flight altitude) at step t."""
    cells = np.asarray(cells, dtype=np.float64)  # (T, N, 2)
    T, N, _ = cells.shape
    robots = []
    for i in range(N):
        poses = np.zeros((T, 4))
        poses[:, :2] = cells[:, i] + 0.5
        poses[:, 2] = 5.0
        robots.append(RobotPlan(name=f"r{i}", camera=sc.robots[0].camera, poses=poses,
                                densities=np.zeros((T, 1), np.float32), states_explored=10 * (i + 1)))
    return PlanResult(scenario="tiny", planner=planner, start=0, compat=compat, robots=tuple(robots),
                      view_reward=np.asarray(view_reward, dtype=np.float64), stationary_reward=stationary_reward,
                      robots_counted=counted, **kw)


@pytest.fixture
def sc(tmp_path):
    return tiny_scenario(tmp_path)  # 6 x 6 cells; (2, 4) blocked; 2 robots


def test_exact_metrics_of_a_constructed_plan(sc):
    # three robots; at t = 1 robots 0 and 1 share (1, 1); at t = 2 robot 2 is in blocked (2, 4)
    cells = [[(0, 0), (5, 0), (3, 3)], [(1, 1), (1, 1), (3, 4)], [(1, 2), (0, 1), (2, 4)]]
    res = made_up(sc, cells, [3.0, 6.0, 9.0], stationary_reward=4.0,
                  timings={"render": 0.5, "build": 0.25, "solve": 0.125, "total": 1.0},
                  cache={"hits": 7, "misses": 2})
    m = evaluate(res, sc)
    assert m.mean_view_reward == 6.0 and m.per_robot_view_reward == 3.0  # 6 / the scenario's 2 robots
    assert m.objective == 22.0 and m.stationary_reward == 4.0
    assert (m.env_collisions, m.inter_robot_collisions, m.collision_rate) == (1, 1, 2)
    assert m.robots == 3 and m.robots_counted == 2 and m.states_explored == (10, 20, 30)
    assert (m.render_seconds, m.build_seconds, m.solve_seconds, m.total_seconds) == (0.5, 0.25, 0.125, 1.0)
    assert (m.cache_hits, m.cache_misses, m.averaging) == (7, 2, "paper")
    a = evaluate(res, sc, averaging="authors-code")
    assert a.mean_view_reward == 18.0 / 4 and a.per_robot_view_reward == 18.0 / 4 / 2
    d = m.as_dict()
    assert d["states_explored"] == [10, 20, 30] and d["per_robot_view_reward"] == 3.0
    assert cells_of(res, sc).tolist() == [[list(c) for c in row] for row in cells]


def test_collision_rate_counts_distinct_robots_and_pairs_count_per_step(sc):
    # all three on (0, 0) at t = 0: 3 pairs; robots 0 and 2 again at t = 1: 1 pair; r_c = 3
    cells = [[(0, 0), (0, 0), (0, 0)], [(4, 4), (5, 5), (4, 4)]]
    assert collisions(made_up(sc, cells, [1.0, 1.0]), sc) == (0, 4, 3)
    off_map = [[(-1, 0), (6, 2)], [(0, 0), (1, 0)]]  # off the map is not an environment collision
    assert collisions(made_up(sc, off_map, [0.0, 0.0]), sc) == (0, 0, 0)


def test_missing_timings_and_cache_read_as_zero_and_bad_averaging_is_rejected(sc):
    m = evaluate(made_up(sc, [[(0, 0)]], [2.0]), sc)
    assert (m.render_seconds, m.build_seconds, m.solve_seconds, m.total_seconds) == (0.0, 0.0, 0.0, 0.0)
    assert (m.cache_hits, m.cache_misses) == (0, 0)
    with pytest.raises(ValueError, match="averaging must be 'paper' or 'authors-code'"):
        evaluate(made_up(sc, [[(0, 0)]], [2.0]), sc, averaging="mean")


def test_plan_result_per_robot_view_reward_uses_its_count_and_compat_averaging(sc):
    res = made_up(sc, [[(0, 0), (1, 1), (2, 2)]] * 4, [1.0, 2.0, 3.0, 6.0], counted=2)
    assert res.averaging == "paper" and res.mean_view_reward == 3.0 and res.per_robot_view_reward == 1.5
    assert made_up(sc, [[(0, 0), (1, 1), (2, 2)]] * 4, [1.0, 2.0, 3.0, 6.0]).per_robot_view_reward == 1.0
    authors = made_up(sc, [[(0, 0), (1, 1)]] * 4, [1.0, 2.0, 3.0, 6.0], compat="authors-averaging", counted=2)
    assert authors.averaging == "authors-code" and authors.per_robot_view_reward == 12.0 / 5 / 2
    formation = made_up(sc, [[(0, 0), (1, 1)]] * 4, [1.0, 2.0, 3.0, 6.0], planner="formation",
                        compat="authors-code", counted=2)
    assert formation.averaging == "paper" and formation.per_robot_view_reward == 1.5
    assert res.objective == 12.0 and res.horizon == 4 and res.n_robots == 3


def test_plan_result_figure_equals_the_metrics_of_every_planner(tiny):
    sc, oracle = tiny
    for name in ("sequential", "nocol", "round-robin", "formation"):
        for compat in ("paper", "authors-code", "authors-averaging"):
            res = plan(name, sc, oracle, 0, compat=compat)
            m = evaluate(res, sc, averaging=res.averaging)
            assert res.robots_counted == sc.n_robots
            assert res.per_robot_view_reward == m.per_robot_view_reward
            assert res.mean_view_reward == m.mean_view_reward


def test_collision_metrics_count_shared_cells_and_blocked_cells(tiny):
    sc, oracle = tiny
    res = plan("nocol", sc, oracle, 0)
    # force robot 1 onto robot 0's cells and into the blocked cell at the last step

    r0, r1 = res.robots
    poses1 = r0.poses.copy()
    poses1[-1, :2] = (2.5, 4.5)  # blocked cell (2, 4)
    moved = replace(res, robots=(r0, replace(r1, poses=poses1)))
    env, pairs, rate = collisions(moved, sc)
    assert env == 1 and pairs == len(poses1) - 1 and rate == 2


def test_metrics_per_robot_divides_by_the_scenario_robots_and_authors_averaging_uses_h_plus_1(tiny):
    sc, oracle = tiny
    res = plan("formation", sc, oracle)
    m = evaluate(res, sc)
    assert m.robots == 2 and m.robots_counted == sc.n_robots
    assert m.per_robot_view_reward == pytest.approx(res.view_reward.mean() / sc.n_robots)
    seq = plan("sequential", sc, oracle, 0)
    a = evaluate(seq, sc, averaging="authors-code")
    assert a.per_robot_view_reward == pytest.approx(seq.view_reward.sum() / (sc.horizon + 1) / sc.n_robots)
    assert m.collision_rate >= 0 and evaluate(seq, sc).env_collisions == 0


def test_cells_divide_positions_by_the_grid_size_and_blocked_cells_on_the_maps_edges_count(sc):
    # found by mutation testing (make mutation): a 2 m grid, and blocked cells in the first and last
    # rows and columns of the 6 x 6 map
    hm = np.zeros((6, 6))
    hm[0, 3] = hm[3, 0] = hm[5, 2] = hm[1, 5] = 6.0  # x = 0, y = 0, x = nx - 1, y = ny - 1
    edges = replace(sc, world=replace(sc.world, height_map=hm, grid_size=2.0))
    res = made_up(sc, [[(0, 3), (3, 0)], [(5, 2), (1, 5)], [(0, 6), (6, 0)]], [1.0, 1.0, 1.0])
    metres = replace(res, robots=tuple(replace(r, poses=r.poses * [2.0, 2.0, 1.0, 1.0]) for r in res.robots))
    assert cells_of(metres, edges).tolist() == [[[0, 3], [3, 0]], [[5, 2], [1, 5]], [[0, 6], [6, 0]]]
    assert collisions(metres, edges) == (4, 0, 0)  # (0, 6) and (6, 0) are off the map, not collisions
