"""Planners: sequential optimality per robot, collision freedom, the 1/2 bound, formation geometry.

Tiny real scenarios (a 6 x 6 map, horizon 3, real EGL rendering) make brute force possible: every
trajectory of every robot is enumerated independently of the MDP code.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from greedy_perspectives import scenario as S
from greedy_perspectives.camera import state_poses
from greedy_perspectives.metrics import collisions, evaluate
from greedy_perspectives.oracle import RewardOracle, marginal_gain, view_reward
from greedy_perspectives.planners import plan
from greedy_perspectives.planners.formation import formation_poses, separation_angle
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


@pytest.fixture
def tiny(tmp_path):
    sc = tiny_scenario(tmp_path)
    with RewardOracle(sc, cache_dir=False) as oracle:
        yield sc, oracle


@pytest.mark.parametrize("constraints", [True, False])
def test_each_sequential_robot_is_optimal_given_the_robots_before_it(tiny, constraints):
    sc, oracle = tiny
    res = plan("sequential" if constraints else "nocol", sc, oracle, 0)
    starts = sc.start_states(0)
    T = sc.horizon
    coverage = np.zeros((T, oracle.n_faces))
    for i, rp in enumerate(res.robots):
        reserved = None
        if constraints:
            reserved = np.zeros((T,) + sc.world.shape, dtype=bool)
            for j, (x, y, _) in enumerate(starts):
                if j != i:
                    reserved[:, x, y] = True
            for prev in res.robots[:i]:
                reserved[np.arange(T), prev.states[:, 0], prev.states[:, 1]] = True
        trajs = enumerate_trajectories(sc, starts[i], reserved)
        dens = trajectory_densities(oracle, i, trajs)
        values = np.array([marginal_gain(d, coverage).sum() for d in dens]) + stationary_value(trajs, sc.planner.stationary_reward)
        chosen = marginal_gain(rp.densities, coverage).sum() + sc.planner.stationary_reward * rp.stationary.sum()
        assert chosen == pytest.approx(values.max(), rel=1e-9, abs=1e-6)
        assert any(np.array_equal(tr, rp.states) for tr in trajs)  # feasible
        coverage += rp.densities


def test_sequential_objective_is_the_sum_of_robot_values(tiny):
    sc, oracle = tiny
    res = plan("sequential", sc, oracle, 0)
    assert sum(res.info["robot_values"]) == pytest.approx(res.objective, rel=1e-9)
    dens = np.stack([r.densities for r in res.robots], axis=1)
    assert np.allclose(res.view_reward, view_reward(dens))


def test_nocol_objective_is_within_half_of_the_brute_force_joint_optimum(tiny):
    sc, oracle = tiny
    starts = sc.start_states(0)
    eps = sc.planner.stationary_reward
    trajs = [enumerate_trajectories(sc, s) for s in starts]
    dens = [trajectory_densities(oracle, i, tr) for i, tr in enumerate(trajs)]
    stat = [stationary_value(tr, eps) for tr in trajs]
    # joint objective of every pair: sum_t sum_f sqrt(d0 + d1) + stationary rewards
    joint = (np.sqrt(dens[0][:, None] + dens[1][None, :]).sum(axis=(2, 3)) + stat[0][:, None] + stat[1][None, :])
    optimum = joint.max()
    res = plan("nocol", sc, oracle, 0)
    assert res.objective >= 0.5 * optimum
    assert res.objective <= optimum + 1e-6
    # the greedy pair is one of the enumerated pairs with that objective
    i0 = next(k for k, tr in enumerate(trajs[0]) if np.array_equal(tr, res.robots[0].states))
    i1 = next(k for k, tr in enumerate(trajs[1]) if np.array_equal(tr, res.robots[1].states))
    assert joint[i0, i1] == pytest.approx(res.objective, rel=1e-9)


def test_constrained_plans_never_collide_on_the_paper_scenarios():
    for name in ("corridor", "merge"):
        sc = S.load(name)
        with RewardOracle(sc, cache_dir=False) as oracle:
            for k in (0, 1):
                res = plan("sequential", sc, oracle, k)
                env, pairs, rate = collisions(res, sc)
                assert (env, pairs, rate) == (0, 0, 0)
                for r in res.robots:  # steps of the motion model only
                    d = np.abs(np.diff(r.states[:, :2], axis=0))
                    assert d.max() <= 1


def test_collision_metrics_count_shared_cells_and_blocked_cells(tiny):
    sc, oracle = tiny
    res = plan("nocol", sc, oracle, 0)
    # force robot 1 onto robot 0's cells and into the blocked cell at the last step
    from dataclasses import replace

    r0, r1 = res.robots
    poses1 = r0.poses.copy()
    poses1[-1, :2] = (2.5, 4.5)  # blocked cell (2, 4)
    moved = replace(res, robots=(r0, replace(r1, poses=poses1)))
    env, pairs, rate = collisions(moved, sc)
    assert env == 1 and pairs == len(poses1) - 1 and rate == 2


def test_round_robin_never_lowers_the_objective_and_stays_collision_free(tiny):
    sc, oracle = tiny
    seq = plan("sequential", sc, oracle, 0)
    rr = plan("round-robin", sc, oracle, 0)
    assert rr.objective >= seq.objective - 1e-9
    assert collisions(rr, sc) == (0, 0, 0)
    assert 1 <= rr.info["rounds"] <= 3
    sums = rr.info["view_reward_sum_per_round"]
    assert len(sums) == rr.info["rounds"]


def test_stationary_rule_paper_versus_authors():
    a = np.array([[0, 0, 1], [1, -1, 0], [-1, 1, 0], [1, 1, 0], [0, 1, 0]])
    assert stationary_flags(a).tolist() == [True, False, False, False, False]
    assert stationary_flags(a, authors=True).tolist() == [True, True, True, False, False]


def test_same_inputs_give_identical_plans(tiny):
    sc, oracle = tiny
    for name in ("sequential", "nocol", "round-robin", "formation"):
        a, b = plan(name, sc, oracle, 0), plan(name, sc, oracle, 0)
        assert np.array_equal(a.view_reward, b.view_reward)
        for ra, rb in zip(a.robots, b.robots):
            assert np.array_equal(ra.poses, rb.poses)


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


def test_formation_authors_code_optimises_only_the_first_group():
    sc = S.load("split")
    with RewardOracle(sc, cache_dir=False) as oracle:
        res = plan("formation", sc, oracle, compat="authors-code")
        assert all(o[1] == 0 for o in res.info["orientations"])
        good = plan("formation", sc, oracle)
        assert good.view_reward.mean() > res.view_reward.mean()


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


def test_authors_code_cache_shares_the_first_robots_camera(tmp_path):
    sc = tiny_scenario(tmp_path, starts=((2, 0, 0), (3, 0, 0)))
    with RewardOracle(sc, cache_dir=False) as oracle:
        res = plan("nocol", sc, oracle, 0, compat="authors-code")
        r1 = res.robots[1]
        states = np.concatenate([r1.states, np.arange(sc.horizon)[:, None]], axis=1)
        own = oracle.densities(1, states)
        first = oracle.densities(0, states)
        # robot 0 (planned first) explored every later state within reach of both starts, so robot 1
        # saw those with camera 0; its own start at t = 0 robot 0 never explored
        reach0 = {tuple(s) for s in plan_space_states(sc, 0)}
        for t in range(sc.horizon):
            expect = first[t] if tuple(states[t]) in reach0 else own[t]
            assert np.array_equal(r1.densities[t], expect)
        assert tuple(states[0]) not in reach0 and tuple(states[1]) in reach0
        assert not np.array_equal(own[1:], first[1:])
        # in paper mode every robot uses its own camera
        paper = plan("nocol", sc, oracle, 0)
        st = np.concatenate([paper.robots[1].states, np.arange(sc.horizon)[:, None]], axis=1)
        assert np.array_equal(paper.robots[1].densities, oracle.densities(1, st))


def plan_space_states(sc, robot):
    from greedy_perspectives import mdp

    space = mdp.build(sc.world, sc.motion, tuple(int(v) for v in sc.start_states(0)[robot]))
    return space.all_states()
