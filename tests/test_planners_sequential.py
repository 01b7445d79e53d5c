"""Sequential greedy planning and round robin: each robot optimal given the robots before it,
collision freedom, the 1/2 bound of the unconstrained planner, the stationary rule and the
authors' state-keyed cache. Tiny real scenarios (tests/planning_world.py) make brute force possible.
"""

from __future__ import annotations

import numpy as np
import pytest

from greedy_perspectives.metrics import collisions
from greedy_perspectives.oracle import OracleStats, RewardOracle
from greedy_perspectives.planners import plan
from greedy_perspectives.planners.sequential import first_robots, plan_round_robin, plan_sequential, stationary_flags
from greedy_perspectives.rewards import marginal_gain, view_reward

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


@pytest.mark.parametrize("constraints,compat", [(True, "paper"), (True, "authors-start-cells"), (False, "paper")])
def test_each_sequential_robot_is_optimal_given_the_robots_before_it(tiny, constraints, compat):
    sc, oracle = tiny
    res = plan("sequential" if constraints else "nocol", sc, oracle, 0, compat=compat)
    starts = sc.start_states(0)
    T = sc.horizon
    coverage = np.zeros((T, oracle.n_faces))
    for i, rp in enumerate(res.robots):
        reserved = None
        if constraints:
            reserved = np.zeros((T,) + sc.world.shape, dtype=bool)
            for j, (x, y, _) in enumerate(starts):
                if j != i and compat == "authors-start-cells":  # the paper forbids no start cell
                    reserved[:, x, y] = True
            for prev in res.robots[:i]:
                reserved[np.arange(T), prev.states[:, 0], prev.states[:, 1]] = True
        trajs = enumerate_trajectories(sc, starts[i], reserved)
        dens = trajectory_densities(oracle, i, trajs)
        values = (np.array([marginal_gain(d, coverage).sum() for d in dens])
                  + stationary_value(trajs, sc.planner.stationary_reward))
        chosen = marginal_gain(rp.densities, coverage).sum() + sc.planner.stationary_reward * rp.stationary.sum()
        assert chosen == pytest.approx(values.max(), rel=1e-9, abs=1e-6)
        assert any(np.array_equal(tr, rp.states) for tr in trajs)  # feasible
        coverage += rp.densities


def corridor_plan(tmp_path, starts, tables, compat, planner="sequential"):
    sc = corridor_scenario(tmp_path, starts)
    res = plan(planner, sc, TableOracle(tables), 0, compat=compat)
    return [r.states[:, 0].tolist() for r in res.robots], res


def target(cell, T=3):
    """A density table ``(T, 6, 3)`` with 1e4 px/m^2 on corridor cell ``(cell, 1)`` at every step."""
    tb = np.zeros((T, 6, 3))
    tb[:, cell, 1] = 1e4
    return tb


@pytest.mark.parametrize("planner", ["sequential", "round-robin"])
def test_paper_rule_lets_a_later_robot_enter_a_start_cell_once_its_robot_left(tmp_path, planner):
    # robot 0 starts at x = 1 and is drawn to x = 3; robot 1 starts at x = 0 and is drawn to x = 1
    tables = [target(3), target(1)]
    xs, res = corridor_plan(tmp_path, (1, 0), tables, "paper", planner)
    assert xs == [[1, 2, 3], [0, 1, 1]] and res.info["protected_starts"] == []
    assert res.view_reward.tolist() == [0.0, 100.0, 200.0]
    # the authors' rule keeps robot 0's start cell from robot 1 at every step: it stays put
    xs, res = corridor_plan(tmp_path, (1, 0), tables, "authors-start-cells", planner)
    assert xs == [[1, 2, 3], [0, 0, 0]] and res.info["protected_starts"] == [0, 1]
    assert res.view_reward.tolist() == [0.0, 0.0, 100.0]
    _, same = corridor_plan(tmp_path, (1, 0), tables, "authors-code", planner)
    assert same.view_reward.tolist() == [0.0, 0.0, 100.0] and same.info["protected_starts"] == [0, 1]


def test_a_robot_boxed_in_by_earlier_robots_gets_its_start_cell_protected(tmp_path):
    # robot 2 starts at the corridor's dead end x = 0; robots 0 (x = 1) and 1 (x = 2), planned first,
    # are drawn to x = 0 and x = 1: at t = 1 robot 2 would have no free cell, so its start is protected
    tables = [target(0), target(1), np.zeros((3, 6, 3))]
    xs, res = corridor_plan(tmp_path, (1, 2, 0), tables, "paper")
    assert res.info["protected_starts"] == [2]
    assert xs == [[1, 1, 1], [2, 2, 2], [0, 0, 0]]  # robot 0 may not take x = 0, so robot 1 not x = 1
    assert collisions(res, res_scenario(tmp_path)) == (0, 0, 0)
    # without constraints nothing is protected and robot 0 and 2 share x = 0
    xs, res = corridor_plan(tmp_path, (1, 2, 0), tables, "paper", "nocol")
    assert xs == [[1, 0, 0], [2, 1, 1], [0, 0, 0]] and res.info["protected_starts"] == []


def res_scenario(tmp_path):
    return corridor_scenario(tmp_path, (1, 2, 0))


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


@pytest.mark.slow
def test_constrained_plans_never_collide_on_the_paper_scenarios(scenarios, renderers):
    for name in ("corridor", "merge"):
        sc = scenarios(name)
        with RewardOracle(sc, cache_dir=False, renderer=renderers(name)) as oracle:
            for k in (0, 1):
                res = plan("sequential", sc, oracle, k)
                env, pairs, rate = collisions(res, sc)
                assert (env, pairs, rate) == (0, 0, 0)
                for r in res.robots:  # steps of the motion model only
                    d = np.abs(np.diff(r.states[:, :2], axis=0))
                    assert d.max() <= 1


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


def test_authors_code_cache_shares_the_first_robots_camera(tmp_path, make_renderer):
    sc = tiny_scenario(tmp_path, starts=((2, 0, 0), (3, 0, 0)))
    with tiny_oracle(sc, make_renderer) as oracle:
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


# ------------------------------------------------------------------------------------------------
# round robin against the exact joint optimum, on constructed instances where sequential is not
# optimal (a table of densities per state: no rendering, so the joint optimum can be enumerated)
# ------------------------------------------------------------------------------------------------


class StateTableOracle:
    """A DensityOracle answering from a table ``dens[robot, x, y, heading, t] -> (F,)`` px/m^2."""

    def __init__(self, table: np.ndarray):
        self.table = table.astype(np.float32)
        self.stats = OracleStats()

    @property
    def n_faces(self) -> int:
        return self.table.shape[-1]

    @property
    def face_areas(self) -> np.ndarray:
        return np.ones(self.n_faces)

    @property
    def face_actor(self) -> np.ndarray:
        return np.zeros(self.n_faces, dtype=np.int64)

    def densities(self, robot, states, inside="blind"):
        s = np.asarray(states)
        self.stats.hits += len(s)
        return self.table[robot, s[:, 0], s[:, 1], s[:, 2], s[:, 3]]

    def densities_at(self, camera, poses, t, inside="blind"):
        raise NotImplementedError("the sequential planners ask for states only")


def _contested(seed: int, sc) -> np.ndarray:
    """Sparse random densities on 2 faces that both robots can reach: greedy order matters."""
    rng = np.random.default_rng(seed)
    nx, ny = sc.world.shape
    shape = (sc.n_robots, nx, ny, sc.motion.headings, sc.horizon, 2)
    return rng.exponential(1.0, shape) * (rng.random(shape) < 0.05) * 100.0


def _joint(sc, oracle):
    """Every trajectory of each robot (unconstrained) and the objective of every pair."""
    eps = sc.planner.stationary_reward
    trajs = [enumerate_trajectories(sc, s) for s in sc.start_states(0)]
    dens = [trajectory_densities(oracle, i, tr) for i, tr in enumerate(trajs)]
    stat = [stationary_value(tr, eps) for tr in trajs]
    joint = np.sqrt(dens[0][:, None] + dens[1][None, :]).sum(axis=(2, 3)) + stat[0][:, None] + stat[1][None, :]
    return trajs, joint


def _index(trajs, states):
    return next(k for k, tr in enumerate(trajs) if np.array_equal(tr, states[:, :3]))


@pytest.mark.parametrize("seed", [6, 8, 16])
def test_round_robin_improves_a_suboptimal_sequential_plan_to_the_exact_joint_optimum(tmp_path, seed):
    sc = tiny_scenario(tmp_path, eps=0.0)
    oracle = StateTableOracle(_contested(seed, sc))
    trajs, joint = _joint(sc, oracle)
    optimum = float(joint.max())
    seq = plan_sequential(sc, oracle, 0, constraints=False)
    rr = plan_round_robin(sc, oracle, 0, constraints=False, rounds=5)
    assert seq.objective < optimum - 1e-6  # the instance: sequential is not optimal
    assert rr.info["robots_changed_per_round"][0] >= 1  # round robin changed a plan ...
    assert any(not np.array_equal(a.states, b.states) for a, b in zip(seq.robots, rr.robots))
    assert rr.objective == pytest.approx(optimum, rel=1e-6)  # ... and reached the exact optimum here
    i0, i1 = (_index(trajs[k], rr.robots[k].states) for k in (0, 1))
    assert joint[i0, i1] == pytest.approx(rr.objective, rel=1e-6)


@pytest.mark.parametrize("seed", [0, 1, 6, 7])
def test_round_robin_ends_where_no_single_robot_can_improve(tmp_path, seed):
    """What round robin guarantees on any instance: a plan no robot can improve alone (by brute force).
    Seeds 0 and 7 are instances where that local optimum is below the joint optimum (and equals
    sequential's): round robin is coordinate ascent, not an exact joint search."""
    sc = tiny_scenario(tmp_path, eps=0.0)
    oracle = StateTableOracle(_contested(seed, sc))
    trajs, joint = _joint(sc, oracle)
    rr = plan_round_robin(sc, oracle, 0, constraints=False, rounds=10)
    assert rr.info["rounds"] < 10  # it converged
    i0, i1 = (_index(trajs[k], rr.robots[k].states) for k in (0, 1))
    assert joint[i0, i1] == pytest.approx(rr.objective, rel=1e-6)
    assert joint[:, i1].max() <= rr.objective * (1 + 1e-6) and joint[i0, :].max() <= rr.objective * (1 + 1e-6)
    if seed in (0, 7):
        assert rr.objective < joint.max() - 1e-3


@pytest.mark.parametrize("planner,compat",
                         [("sequential", "paper"), ("nocol", "paper"), ("sequential", "authors-camera")])
def test_the_first_robots_of_a_run_are_the_run_of_those_robots_alone(tiny, planner, compat):
    sc, oracle = tiny
    full = plan(planner, sc, oracle, 0, compat=compat)
    assert len(full.marks) == sc.n_robots
    # the marks grow robot by robot and the last one is the whole run's cache count
    assert [m["total"] for m in full.marks] == sorted(m["total"] for m in full.marks)
    assert (full.marks[-1]["hits"], full.marks[-1]["misses"]) == (full.cache["hits"], full.cache["misses"])
    for n in range(1, sc.n_robots + 1):
        sub = sc.with_robots(n)
        part, alone = first_robots(full, sub, n), plan(planner, sub, oracle, 0, compat=compat)
        assert [r.states.tolist() for r in part.robots] == [r.states.tolist() for r in alone.robots]
        assert part.view_reward.tolist() == alone.view_reward.tolist()  # bit for bit
        assert (part.objective, part.per_robot_view_reward, part.info) == (alone.objective, alone.per_robot_view_reward,
                                                                          alone.info)
        mark = full.marks[n - 1]
        assert part.timings["total"] == mark["total"] and part.cache["misses"] == mark["misses"]


def test_first_robots_refuses_a_run_whose_fewer_robots_would_plan_differently(tmp_path, tiny):
    tables = [target(0), target(1), np.zeros((3, 6, 3))]
    _, boxed = corridor_plan(tmp_path, (1, 2, 0), tables, "paper")  # robot 2's start was protected
    with pytest.raises(ValueError, match=r"robots \[2\] had their start cells protected"):
        first_robots(boxed, res_scenario(tmp_path).with_robots(2), 2)
    sc, oracle = tiny
    with pytest.raises(ValueError, match="start-cells rule"):
        first_robots(plan("sequential", sc, oracle, 0, compat="authors-start-cells"), sc.with_robots(1), 1)
    with pytest.raises(ValueError, match="sequential or nocol"):
        first_robots(plan("round-robin", sc, oracle, 0), sc.with_robots(1), 1)
    with pytest.raises(ValueError, match="index order"):
        first_robots(plan_sequential(sc, oracle, 0, order=list(range(sc.n_robots))[::-1]), sc.with_robots(1), 1)
