"""The MDP with altitude levels (mdp_levels.py): reachable sets, optimal values and trajectories
match plain brute force over (x, y, level, heading); obstacles block only the levels they reach;
max_climb bounds the level change; one level is exactly mdp.py; tie-breaks are as documented."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from greedy_perspectives import mdp, mdp_levels
from greedy_perspectives import scenario as S


def make_world(nx=5, ny=5, horizon=4, heights=None) -> S.World:
    hm = np.zeros((nx, ny))
    for (i, j), h in (heights or {}).items():
        hm[i, j] = h
    return S.World(height_map=hm, grid_size=1.0, flight_altitude=5.0, time_step=0.3, horizon=horizon)


def make_motion(headings=4, max_translation=1.5, max_climb=1) -> S.MotionModel:
    return S.MotionModel(headings=headings, max_translation=max_translation,
                         max_heading_change=2 * math.pi / headings + 1e-9, max_climb=max_climb)


ALTS = (3.0, 5.0, 7.0)
HEIGHTS = {(2, 2): 4.0, (2, 3): 6.0, (1, 3): 8.0, (3, 1): 3.0}  # block levels: <=0, <=1, all, 0


# ----------------------------------------------------------------------------------------------
# Plain-Python references
# ----------------------------------------------------------------------------------------------


def level_actions(world, motion, n_levels):
    moves = [tuple(int(v) for v in m) for m in motion.translations(world.grid_size)]
    climbs = [int(v) for v in motion.level_changes(n_levels)]
    turns = [int(v) for v in motion.heading_changes()]
    return [(dx, dy, dl, dh) for (dx, dy) in moves for dl in climbs for dh in turns]


def ok(world, alts, reserved, x, y, lv, t):
    nx, ny = world.shape
    if not (0 <= x < nx and 0 <= y < ny and 0 <= lv < len(alts)):
        return False
    if world.height_map[x, y] >= alts[lv]:
        return False
    if reserved is not None:
        r = reserved[t, x, y] if reserved.ndim == 3 else reserved[t, x, y, lv]
        if r:
            return False
    return True


def bfs(world, motion, alts, start, T, reserved=None):
    acts = level_actions(world, motion, len(alts))
    layers = [{tuple(start)}]
    for t in range(T - 1):
        nxt = set()
        for (x, y, lv, h) in layers[-1]:
            for dx, dy, dl, dh in acts:
                if ok(world, alts, reserved, x + dx, y + dy, lv + dl, t + 1):
                    nxt.add((x + dx, y + dy, lv + dl, (h + dh) % motion.headings))
        layers.append(nxt)
    return layers


def brute_best(world, motion, alts, start, T, reward, eps, rule, reserved=None):
    """Max objective over every action sequence; the stationary reward needs dx, dy (and dl) at rest."""
    acts = level_actions(world, motion, len(alts))
    best = -math.inf
    for seq in itertools.product(acts, repeat=T - 1):
        x, y, lv, h = start
        total = float(reward[0, x, y, lv, h])
        feasible = True
        for t, (dx, dy, dl, dh) in enumerate(seq):
            x, y, lv, h = x + dx, y + dy, lv + dl, (h + dh) % motion.headings
            if not ok(world, alts, reserved, x, y, lv, t + 1):
                feasible = False
                break
            total += float(reward[t + 1, x, y, lv, h])
            flat = (dx == 0 and dy == 0) if rule == "paper" else (dx + dy == 0)
            total += eps if flat and dl == 0 else 0.0
        if feasible:
            best = max(best, total)
    return best


# ----------------------------------------------------------------------------------------------
# Reachable sets
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("max_climb", [1, 2])
@pytest.mark.parametrize("reserved_kind", [None, "cell", "level"])
def test_reachable_set_equals_brute_force_bfs(max_climb, reserved_kind):
    T = 4
    world = make_world(horizon=T, heights=HEIGHTS)
    motion = make_motion(max_climb=max_climb)
    rng = np.random.default_rng(max_climb)
    reserved = None
    if reserved_kind == "cell":
        reserved = rng.random((T, 5, 5)) < 0.2
    elif reserved_kind == "level":
        reserved = rng.random((T, 5, 5, 3)) < 0.3
    start = (1, 1, 1, 0)
    space = mdp_levels.build(world, motion, ALTS, start, reserved=reserved)
    layers = bfs(world, motion, ALTS, start, T, reserved)
    assert space.reachable.shape == (T, 5, 5, 3, 4)
    for t in range(T):
        assert {tuple(s) for s in space.states(t).tolist()} == layers[t]
    assert space.n_states == sum(len(x) for x in layers)
    allst = space.all_states()
    assert allst.shape == (space.n_states, 5)
    assert sorted(allst[:, [4, 0, 1, 2, 3]].tolist()) == allst[:, [4, 0, 1, 2, 3]].tolist()


def test_a_tall_obstacle_blocks_the_low_levels_only():
    # cell (2, 2) is 4 m high: closed at 3 m, open at 5 m and 7 m; (1, 3) at 8 m closes every level
    T = 3
    world = make_world(horizon=T, heights=HEIGHTS)
    space = mdp_levels.build(world, make_motion(), ALTS, (2, 1, 1, 0))
    r = space.reachable
    assert not r[:, 2, 2, 0].any() and r[1, 2, 2, 1].any() and r[1, 2, 2, 2].any()
    assert not r[:, 1, 3].any()  # 8 m: blocked at every level
    assert not r[:, 2, 3, :2].any() and r[2, 2, 3, 2].any()  # 6 m: only 7 m passes (two steps away)
    assert not r[:, 3, 1, 0].any() and r[1, 3, 1, 1].any()  # 3 m: a height equal to the altitude blocks


@pytest.mark.parametrize("max_climb, expected", [(1, [{0}, {0, 1}, {0, 1, 2}, {0, 1, 2, 3}]),
                                                 (2, [{0}, {0, 1, 2}, {0, 1, 2, 3}, {0, 1, 2, 3}]),
                                                 (3, [{0}, {0, 1, 2, 3}, {0, 1, 2, 3}, {0, 1, 2, 3}])])
def test_max_climb_bounds_the_levels_reached_per_step(max_climb, expected):
    world = make_world(horizon=4)
    space = mdp_levels.build(world, make_motion(max_climb=max_climb), (2.0, 4.0, 6.0, 8.0), (2, 2, 0, 0))
    assert [set(np.unique(space.states(t)[:, 2]).tolist()) for t in range(4)] == expected


def test_cell_reservations_hold_every_level_and_level_reservations_one():
    T = 3
    world = make_world(horizon=T)
    cell = np.zeros((T, 5, 5), dtype=bool)
    cell[1, 2, 3] = True
    sp = mdp_levels.build(world, make_motion(), ALTS, (2, 2, 1, 0), reserved=cell)
    assert not sp.reachable[1, 2, 3].any() and sp.reachable[1, 2, 1].any()
    per = np.zeros((T, 5, 5, 3), dtype=bool)
    per[1, 2, 3, 1] = True
    sp = mdp_levels.build(world, make_motion(), ALTS, (2, 2, 1, 0), reserved=per)
    assert not sp.reachable[1, 2, 3, 1].any() and sp.reachable[1, 2, 3, 0].any() and sp.reachable[1, 2, 3, 2].any()


# ----------------------------------------------------------------------------------------------
# Solve
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("rule", ["paper", "authors"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_optimum_over_levels_equals_enumeration(rule, seed):
    rng = np.random.default_rng(seed)
    T = 3
    world = make_world(horizon=T, heights=HEIGHTS)
    motion = make_motion(headings=2, max_translation=1.0)
    reserved = rng.random((T, 5, 5)) < 0.15
    reserved[0] = False
    start = (2, 1, 1, 0)
    space = mdp_levels.build(world, motion, ALTS, start, reserved=reserved)
    reward = rng.random(space.reachable.shape) * 10
    eps = 2.5
    sol = mdp_levels.solve(space, reward, eps, rule)
    best = brute_best(world, motion, ALTS, start, T, reward, eps, rule, reserved)
    assert sol.value == pytest.approx(best, rel=1e-12)
    # the trajectory is feasible and earns exactly its value
    tr, acts = sol.trajectory, sol.actions
    total = sum(float(reward[(t,) + tuple(s)]) for t, s in enumerate(tr))
    flags = mdp_levels.stationary_flags(acts, rule == "authors")
    assert total + eps * flags.sum() == pytest.approx(sol.value, rel=1e-12)
    for t in range(1, T):
        x, y, lv, _h = tr[t]
        assert ok(world, ALTS, reserved, x, y, lv, t)
        assert abs(tr[t, 2] - tr[t - 1, 2]) <= 1


def test_values_over_the_reachable_boxes_equal_a_plain_loop_over_the_whole_map_bit_for_bit():
    # solve computes each step over the bounding box of the cells reachable then; from a corner
    # the early steps' boxes are a small part of the map
    rng = np.random.default_rng(7)
    T = 4
    world = make_world(horizon=T, heights=HEIGHTS)
    motion = make_motion(headings=4)
    space = mdp_levels.build(world, motion, ALTS, (0, 0, 0, 1), reserved=rng.random((T, 5, 5)) < 0.2)
    assert not space.reachable[1].any(axis=(2, 3)).all()
    reward = rng.integers(0, 3, space.reachable.shape).astype(float)  # many ties
    sol = mdp_levels.solve(space, reward, 0.5)
    bonus = np.where(mdp_levels.stationary_flags(space.actions), 0.5, 0.0)
    nx, ny, L, K = space.reachable.shape[1:]
    want = np.full(space.reachable.shape, -np.inf)
    want[T - 1][space.reachable[T - 1]] = reward[T - 1][space.reachable[T - 1]]
    for t in range(T - 2, -1, -1):
        for x, y, lv, h in itertools.product(range(nx), range(ny), range(L), range(K)):
            if space.reachable[t, x, y, lv, h]:
                best = -np.inf
                for b, (dx, dy, dl, dh) in zip(bonus, space.actions.tolist()):
                    if 0 <= x + dx < nx and 0 <= y + dy < ny and 0 <= lv + dl < L:
                        best = max(best, b + want[t + 1, x + dx, y + dy, lv + dl, (h + dh) % K])
                want[t, x, y, lv, h] = reward[t, x, y, lv, h] + best
    assert np.array_equal(sol.values, want)


def test_altitude_is_chosen_where_it_pays():
    # reward only at 7 m over the 6 m cell, two steps away; from 3 m the robot must climb twice
    T = 3
    world = make_world(horizon=T, heights={(2, 3): 6.0})
    space = mdp_levels.build(world, make_motion(), ALTS, (2, 1, 0, 0))
    reward = np.zeros(space.reachable.shape)
    reward[2, 2, 3, 2, :] = 100.0
    sol = mdp_levels.solve(space, reward, 1.0)
    assert sol.value == 100.0  # every path up moves: no stationary reward on the way
    assert sol.trajectory[:, 2].tolist() == [0, 1, 2]
    assert sol.trajectory[-1, :2].tolist() == [2, 3]


def test_one_level_is_the_plain_mdp_bit_for_bit():
    rng = np.random.default_rng(3)
    T = 5
    world = make_world(horizon=T, heights={(2, 2): 6.0, (3, 3): 6.0})
    motion = make_motion(headings=8)
    reserved = rng.random((T, 5, 5)) < 0.2
    plain = mdp.build(world, motion, (1, 1, 3), reserved=reserved)
    lev = mdp_levels.build(world, motion, (5.0,), (1, 1, 0, 3), reserved=reserved)
    np.testing.assert_array_equal(lev.reachable[:, :, :, 0], plain.reachable)
    reward = rng.random(plain.reachable.shape) * 50
    for rule in ("paper", "authors"):
        a = mdp.solve(plain, reward, 7.0, rule)
        b = mdp_levels.solve(lev, reward[:, :, :, None, :], 7.0, rule)
        assert a.value == b.value
        np.testing.assert_array_equal(b.trajectory[:, [0, 1, 3]], a.trajectory)
        np.testing.assert_array_equal(b.values[:, :, :, 0], a.values)


def test_zero_reward_stays_put_at_its_level():
    world = make_world(horizon=4)
    space = mdp_levels.build(world, make_motion(), ALTS, (2, 2, 2, 1))
    sol = mdp_levels.solve(space, np.zeros(space.reachable.shape), 0.0)
    assert sol.trajectory.tolist() == [[2, 2, 2, 1]] * 4


def test_ties_prefer_the_lower_level_after_staying():
    # equal reward one level up and one down: level changes are ordered 0, -1, +1
    world = make_world(horizon=2)
    space = mdp_levels.build(world, make_motion(), ALTS, (2, 2, 1, 0))
    reward = np.zeros(space.reachable.shape)
    reward[1, 2, 2, 0, 0] = reward[1, 2, 2, 2, 0] = 5.0
    assert mdp_levels.solve(space, reward).trajectory[1].tolist() == [2, 2, 0, 0]


@pytest.mark.parametrize("start, match", [((2, 2, 3, 0), "start level 3 out of range"),
                                          ((3, 1, 0, 0), "blocked at level 0"),
                                          ((2, 2, 0), "four integers"),
                                          ((9, 2, 0, 0), "off the map")])
def test_bad_starts_are_refused(start, match):
    with pytest.raises(ValueError, match=match):
        mdp_levels.build(make_world(heights=HEIGHTS), make_motion(), ALTS, start)


def test_bad_reserved_and_reward_shapes_are_refused():
    world = make_world(horizon=3)
    with pytest.raises(ValueError, match="reserved must have shape"):
        mdp_levels.build(world, make_motion(), ALTS, (1, 1, 0, 0), reserved=np.zeros((3, 5, 5, 2), dtype=bool))
    space = mdp_levels.build(world, make_motion(), ALTS, (1, 1, 0, 0))
    with pytest.raises(ValueError, match="reward must have shape"):
        mdp_levels.solve(space, np.zeros((3, 5, 5, 4)))


def test_level_changes_order_and_bound():
    m = make_motion(max_climb=2)
    assert m.level_changes(5).tolist() == [0, -1, 1, -2, 2]
    assert m.level_changes(2).tolist() == [0, -1, 1]
    assert m.level_changes(1).tolist() == [0]
