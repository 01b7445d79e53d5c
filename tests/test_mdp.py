"""Single-robot MDP: reachable sets and optimal values match brute force; tie-breaks are as documented."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from greedy_perspectives import mdp
from greedy_perspectives import scenario as S

FLIGHT = 5.0


# ----------------------------------------------------------------------------------------------
# Helpers: small worlds and independent brute-force references (plain Python, no numpy tricks)
# ----------------------------------------------------------------------------------------------


def make_world(nx: int = 6, ny: int = 6, horizon: int = 4, blocked=()) -> S.World:
    hm = np.zeros((nx, ny))
    for i, j in blocked:
        hm[i, j] = FLIGHT + 1.0
    return S.World(height_map=hm, grid_size=1.0, flight_altitude=FLIGHT, time_step=0.3, horizon=horizon)


def make_motion(headings: int = 8, max_translation: float = 1.5) -> S.MotionModel:
    # One heading step per time step, whatever K is.
    return S.MotionModel(headings=headings, max_translation=max_translation,
                         max_heading_change=2 * math.pi / headings + 1e-9)


BLOCKED_6x6 = [(2, 2), (2, 3), (4, 1), (0, 5)]


def valid_cell(world: S.World, reserved, x: int, y: int, t: int) -> bool:
    nx, ny = world.shape
    if not (0 <= x < nx and 0 <= y < ny):
        return False
    if world.height_map[x, y] >= world.flight_altitude:
        return False
    if reserved is not None and reserved[t][x][y]:
        return False
    return True


def action_list(world: S.World, motion: S.MotionModel) -> list[tuple[int, int, int]]:
    moves = [tuple(int(v) for v in m) for m in motion.translations(world.grid_size)]
    turns = [int(v) for v in motion.heading_changes()]
    return [(dx, dy, dh) for (dx, dy) in moves for dh in turns]


def bfs_layers(world: S.World, motion: S.MotionModel, start, horizon: int, reserved=None) -> list[set]:
    """Reachable (x, y, h) per time step by a plain breadth-first search over states."""
    K = motion.headings
    acts = action_list(world, motion)
    layers = [{tuple(int(v) for v in start)}]
    for t in range(horizon - 1):
        nxt = set()
        for (x, y, h) in layers[-1]:
            for dx, dy, dh in acts:
                if valid_cell(world, reserved, x + dx, y + dy, t + 1):
                    nxt.add((x + dx, y + dy, (h + dh) % K))
        layers.append(nxt)
    return layers


def is_stationary(a, rule: str) -> bool:
    dx, dy, _ = a
    return (dx == 0 and dy == 0) if rule == "paper" else (dx + dy == 0)


def objective(traj, acts, reward, eps: float, rule: str) -> float:
    total = sum(float(reward[t, x, y, h]) for t, (x, y, h) in enumerate(traj))
    return total + sum(eps for a in acts if is_stationary(a, rule))


def brute_force_best(world, motion, start, horizon, reward, eps, rule, reserved=None) -> float:
    """Max objective over every action sequence (enumerated exhaustively); -inf if none is feasible."""
    K = motion.headings
    acts = action_list(world, motion)
    best = -math.inf
    for seq in itertools.product(acts, repeat=horizon - 1):
        x, y, h = (int(v) for v in start)
        traj = [(x, y, h)]
        ok = True
        for t, (dx, dy, dh) in enumerate(seq):
            x, y, h = x + dx, y + dy, (h + dh) % K
            if not valid_cell(world, reserved, x, y, t + 1):
                ok = False
                break
            traj.append((x, y, h))
        if ok:
            best = max(best, objective(traj, seq, reward, eps, rule))
    return best


def assert_feasible(sol: mdp.Solution, world, motion, start, reserved=None) -> None:
    K = motion.headings
    acts = set(action_list(world, motion))
    assert tuple(sol.trajectory[0]) == tuple(start)
    for t, a in enumerate(sol.actions):
        a = tuple(int(v) for v in a)
        assert a in acts
        x, y, h = sol.trajectory[t]
        assert tuple(sol.trajectory[t + 1]) == (x + a[0], y + a[1], (h + a[2]) % K)
        assert valid_cell(world, reserved, int(x + a[0]), int(y + a[1]), t + 1)


# ----------------------------------------------------------------------------------------------
# Reachable set
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("headings", [4, 8])
@pytest.mark.parametrize("with_reserved", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reachable_set_equals_brute_force_bfs(headings, with_reserved, seed):
    rng = np.random.default_rng(seed)
    T = 5
    world = make_world(horizon=T, blocked=BLOCKED_6x6)
    motion = make_motion(headings)
    start = (1, 1, int(rng.integers(headings)))
    reserved = None
    if with_reserved:
        reserved = rng.random((T, 6, 6)) < 0.25
    space = mdp.build(world, motion, start, reserved=reserved)
    layers = bfs_layers(world, motion, start, T, reserved)
    assert space.reachable.shape == (T, 6, 6, headings)
    for t in range(T):
        assert {tuple(s) for s in space.states(t).tolist()} == layers[t]
    assert space.n_states == sum(len(layer) for layer in layers)


@pytest.mark.parametrize("headings", [4, 8])
def test_reachable_union_is_the_union_of_the_brute_force_sets_of_each_start(headings):
    T = 5
    world = make_world(horizon=T, blocked=BLOCKED_6x6)
    motion = make_motion(headings)
    starts = np.array([(1, 1, 0), (4, 4, headings - 1), (1, 1, 2)])  # two on the same cell
    union = mdp.reachable_union(world, motion, starts, T)
    layers = [bfs_layers(world, motion, tuple(int(v) for v in st), T, None) for st in starts]
    for t in range(T):
        assert {tuple(s) for s in np.argwhere(union[t]).tolist()} == set().union(*(la[t] for la in layers))
    one = mdp.reachable_union(world, motion, starts[1:2], T)
    assert np.array_equal(one, mdp.build(world, motion, (4, 4, headings - 1), T).reachable)
    with pytest.raises(ValueError, match="blocked"):
        mdp.reachable_union(world, motion, np.array([(1, 1, 0), (2, 2, 0)]), T)


def test_states_off_map_blocked_or_reserved_never_reachable():
    T = 6
    world = make_world(horizon=T, blocked=BLOCKED_6x6)
    rng = np.random.default_rng(7)
    reserved = rng.random((T, 6, 6)) < 0.3
    reserved[:, 1, 1] = False
    space = mdp.build(world, make_motion(8), (1, 1, 0), reserved=reserved)
    cells = space.reachable.any(axis=3)  # (T, nx, ny)
    assert not (cells & world.blocked[None]).any()
    assert not (cells[1:] & reserved[1:]).any()
    assert not (cells & ~space.free).any()
    states = space.all_states()
    assert ((states[:, 0] >= 0) & (states[:, 0] < 6) & (states[:, 1] >= 0) & (states[:, 1] < 6)).all()


def test_start_cell_reachable_at_t0_even_when_reserved_and_not_after():
    T = 4
    world = make_world(horizon=T)
    reserved = np.zeros((T, 6, 6), dtype=bool)
    reserved[:, 3, 3] = True  # the start cell is held at every step, t = 0 included
    reserved[2, 4, 4] = True  # and some other cell elsewhere
    space = mdp.build(world, make_motion(8), (3, 3, 5), reserved=reserved)
    assert space.reachable[0, 3, 3, 5] and space.free[0, 3, 3]
    assert space.states(0).tolist() == [[3, 3, 5]]
    assert not space.reachable[1:, 3, 3].any()
    assert not space.reachable[2, 4, 4].any()


def test_unobstructed_reachable_count_is_cubic_in_time():
    # On an open map every cell within Chebyshev distance t and every heading within t steps is
    # reachable: (2t + 1)^2 * min(2t + 1, K) states at step t, O(T^3) in total (paper "Time Scaling").
    T, K = 6, 8
    world = make_world(nx=15, ny=15, horizon=T)
    space = mdp.build(world, make_motion(K), (7, 7, 0))
    for t in range(T):
        assert len(space.states(t)) == (2 * t + 1) ** 2 * min(2 * t + 1, K)


def test_heading_wraps_modulo_k():
    world = make_world(horizon=2)
    space = mdp.build(world, make_motion(8), (3, 3, 0))
    assert set(np.unique(space.states(1)[:, 2]).tolist()) == {7, 0, 1}


def test_states_and_all_states_are_ordered_by_time_then_c_order():
    T = 4
    world = make_world(horizon=T, blocked=BLOCKED_6x6)
    space = mdp.build(world, make_motion(8), (1, 1, 0))
    allst = space.all_states()
    assert allst.dtype == np.int64 and allst.shape == (space.n_states, 4)
    expected = np.concatenate([np.column_stack([space.states(t), np.full(len(space.states(t)), t)])
                               for t in range(T)])
    np.testing.assert_array_equal(allst, expected)
    keys = [(t, x, y, h) for x, y, h, t in allst.tolist()]
    assert keys == sorted(keys)
    for t in range(T):
        st = space.states(t)
        assert st.dtype == np.int64
        np.testing.assert_array_equal(st, np.stack(np.nonzero(space.reachable[t]), axis=1))


def test_horizon_argument_overrides_world_horizon():
    world = make_world(horizon=10)
    space = mdp.build(world, make_motion(8), (2, 2, 0), horizon=3)
    assert space.reachable.shape[0] == 3 and space.free.shape[0] == 3 and space.horizon == 3


# ----------------------------------------------------------------------------------------------
# Solve
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("rule", ["paper", "authors"])
@pytest.mark.parametrize("headings", [4, 8])
@pytest.mark.parametrize("with_reserved", [False, True])
@pytest.mark.parametrize("seed", [0, 1])
def test_solve_value_equals_brute_force_enumeration(rule, headings, with_reserved, seed):
    rng = np.random.default_rng(100 + seed)
    T = 4
    world = make_world(horizon=T, blocked=BLOCKED_6x6)
    motion = make_motion(headings)
    start = (1, 2, int(rng.integers(headings)))
    reserved = None
    if with_reserved:
        reserved = rng.random((T, 6, 6)) < 0.3
        reserved[:, 1, 2] = False  # the start cell stays available, so a trajectory exists
    reward = rng.random((T, 6, 6, headings))
    eps = float(rng.choice([0.0, 0.3, 1.5]))
    space = mdp.build(world, motion, start, reserved=reserved)
    sol = mdp.solve(space, reward, stationary_reward=eps, stationary_rule=rule)
    best = brute_force_best(world, motion, start, T, reward, eps, rule, reserved)
    assert sol.value == pytest.approx(best, abs=1e-9)
    assert sol.trajectory.shape == (T, 3) and sol.actions.shape == (T - 1, 3)
    assert sol.trajectory.dtype == np.int64 and sol.actions.dtype == np.int64
    assert_feasible(sol, world, motion, start, reserved)
    achieved = objective([tuple(s) for s in sol.trajectory.tolist()], [tuple(a) for a in sol.actions.tolist()],
                         reward, eps, rule)
    assert achieved == pytest.approx(sol.value, abs=1e-9)


def test_solve_matches_brute_force_with_larger_translation_radius():
    # max_translation 2 m: 13 moves (radius-2 disc), 39 actions; checks the general shift code.
    rng = np.random.default_rng(5)
    T = 3
    world = make_world(horizon=T, blocked=BLOCKED_6x6)
    motion = make_motion(8, max_translation=2.0)
    assert len(motion.translations(1.0)) == 13
    reward = rng.random((T, 6, 6, 8))
    for rule in ("paper", "authors"):
        sol = mdp.solve(mdp.build(world, motion, (3, 3, 2)), reward, 0.4, rule)
        best = brute_force_best(world, motion, (3, 3, 2), T, reward, 0.4, rule)
        assert sol.value == pytest.approx(best, abs=1e-9)
        assert_feasible(sol, world, motion, (3, 3, 2))


def plain_values(world, motion, space, reward, eps, rule):
    """Value-to-go by a Python loop over every state of the whole map (no bounding box)."""
    T, nx, ny, K = space.reachable.shape
    acts = action_list(world, motion)
    bonus = [eps if (dx == 0 and dy == 0 if rule == "paper" else dx + dy == 0) else 0.0 for dx, dy, _ in acts]
    V = np.full((T, nx, ny, K), -np.inf)
    V[T - 1][space.reachable[T - 1]] = reward[T - 1][space.reachable[T - 1]]
    for t in range(T - 2, -1, -1):
        for x, y, h in itertools.product(range(nx), range(ny), range(K)):
            if space.reachable[t, x, y, h]:
                best = -np.inf
                for b, (dx, dy, dh) in zip(bonus, acts):
                    u, v = x + dx, y + dy
                    if 0 <= u < nx and 0 <= v < ny:
                        best = max(best, b + V[t + 1, u, v, (h + dh) % K])
                V[t, x, y, h] = reward[t, x, y, h] + best
    return V


@pytest.mark.parametrize("start, max_translation", [((0, 0, 3), 1.5), ((5, 4, 0), 2.0), ((3, 3, 5), 1.5)])
def test_values_over_the_reachable_boxes_equal_a_plain_loop_over_the_whole_map_bit_for_bit(start, max_translation):
    # solve computes each step only over the bounding box of the states reachable then; starts
    # at a corner, at an edge with radius-2 moves and inside, with reserved cells making dead ends
    rng = np.random.default_rng(sum(start))
    T = 5
    world = make_world(horizon=T, blocked=BLOCKED_6x6)
    motion = make_motion(8, max_translation=max_translation)
    reserved = rng.random((T, 6, 6)) < 0.25
    reward = rng.integers(0, 3, (T, 6, 6, 8)).astype(float)  # many ties
    for rule in ("paper", "authors"):
        space = mdp.build(world, motion, start, reserved=reserved)
        sol = mdp.solve(space, reward, 0.5, rule)
        expected = plain_values(world, motion, space, reward, 0.5, rule)
        assert np.array_equal(sol.values, expected)
        assert not space.reachable[1].any(axis=2).all()  # step 1's box is a part of the map


def test_values_are_minus_inf_exactly_where_unreachable():
    rng = np.random.default_rng(3)
    T = 4
    world = make_world(horizon=T, blocked=BLOCKED_6x6)
    space = mdp.build(world, make_motion(8), (1, 1, 0))
    sol = mdp.solve(space, rng.random((T, 6, 6, 8)))
    assert sol.values.dtype == np.float64 and sol.values.shape == (T, 6, 6, 8)
    np.testing.assert_array_equal(np.isfinite(sol.values), space.reachable)
    assert sol.value == sol.values[0, 1, 1, 0]


def test_reward_of_unreachable_states_is_not_read():
    rng = np.random.default_rng(4)
    T = 4
    world = make_world(horizon=T, blocked=BLOCKED_6x6)
    space = mdp.build(world, make_motion(8), (1, 1, 0))
    reward = rng.random((T, 6, 6, 8))
    garbage = reward.copy()
    garbage[~space.reachable] = np.nan
    a, b = mdp.solve(space, reward, 0.2), mdp.solve(space, garbage, 0.2)
    assert a.value == b.value
    np.testing.assert_array_equal(a.trajectory, b.trajectory)
    np.testing.assert_array_equal(a.values, b.values)


def test_zero_reward_without_stationary_bonus_stays_put_with_heading_unchanged():
    T = 5
    world = make_world(horizon=T)
    space = mdp.build(world, make_motion(8), (2, 3, 6))
    sol = mdp.solve(space, np.zeros((T, 6, 6, 8)))
    assert sol.value == 0.0
    assert sol.trajectory.tolist() == [[2, 3, 6]] * T
    assert sol.actions.tolist() == [[0, 0, 0]] * (T - 1)


def test_tie_break_prefers_first_move_then_first_turn_in_motion_model_order():
    world = make_world(horizon=2)
    motion = make_motion(8)
    space = mdp.build(world, motion, (3, 3, 4))
    # Equal reward one cell left and one cell right, on every heading: translations order puts
    # (-1, 0) before (1, 0), and turn 0 first.
    reward = np.zeros((2, 6, 6, 8))
    reward[1, 2, 3, :] = 1.0
    reward[1, 4, 3, :] = 1.0
    sol = mdp.solve(space, reward)
    assert sol.actions.tolist() == [[-1, 0, 0]]
    # Equal reward for turning either way while staying: heading_changes order puts -1 before +1.
    reward = np.zeros((2, 6, 6, 8))
    reward[1, 3, 3, 3] = 1.0
    reward[1, 3, 3, 5] = 1.0
    sol = mdp.solve(space, reward)
    assert sol.actions.tolist() == [[0, 0, -1]]
    assert sol.trajectory.tolist() == [[3, 3, 4], [3, 3, 3]]


def test_stationary_bonus_counts_turning_in_place_under_paper_rule():
    T = 4
    world = make_world(horizon=T)
    space = mdp.build(world, make_motion(8), (3, 3, 0))
    reward = np.zeros((T, 6, 6, 8))
    reward[3, 3, 3, 3] = 1.0  # reachable only by turning +1 three times in place
    sol = mdp.solve(space, reward, stationary_reward=0.5, stationary_rule="paper")
    assert sol.value == pytest.approx(1.0 + 3 * 0.5)
    assert sol.actions.tolist() == [[0, 0, 1]] * 3


def test_authors_rule_counts_anti_diagonal_moves_as_stationary():
    world = make_world(horizon=2)
    space = mdp.build(world, make_motion(8), (3, 3, 0))
    eps = 10.0
    reward = np.zeros((2, 6, 6, 8))
    reward[1, 4, 2, :] = 1.0  # reached by the anti-diagonal move (1, -1)
    authors = mdp.solve(space, reward, stationary_reward=eps, stationary_rule="authors")
    assert authors.value == pytest.approx(1.0 + eps)
    assert authors.actions.tolist() == [[1, -1, 0]]
    paper = mdp.solve(space, reward, stationary_reward=eps, stationary_rule="paper")
    assert paper.value == pytest.approx(eps)  # moving earns only 1 < eps: stay
    assert paper.actions.tolist() == [[0, 0, 0]]
    # The main diagonal (1, 1) is not stationary under either rule.
    reward = np.zeros((2, 6, 6, 8))
    reward[1, 4, 4, :] = 1.0
    authors = mdp.solve(space, reward, stationary_reward=eps, stationary_rule="authors")
    assert authors.value == pytest.approx(eps) and authors.actions.tolist() == [[0, 0, 0]]


def test_solve_is_bit_identical_on_repeated_calls():
    rng = np.random.default_rng(11)
    T = 6
    world = make_world(horizon=T, blocked=BLOCKED_6x6)
    # Rewards on a coarse lattice create many exact ties.
    reward = rng.integers(0, 3, size=(T, 6, 6, 8)).astype(np.float64)
    a = mdp.solve(mdp.build(world, make_motion(8), (1, 1, 0)), reward, 1.0, "authors")
    b = mdp.solve(mdp.build(world, make_motion(8), (1, 1, 0)), reward.copy(), 1.0, "authors")
    assert a.value == b.value
    assert a.values.tobytes() == b.values.tobytes()
    assert a.trajectory.tobytes() == b.trajectory.tobytes()
    assert a.actions.tobytes() == b.actions.tobytes()


def test_horizon_one_has_only_the_start_state():
    world = make_world(horizon=1)
    space = mdp.build(world, make_motion(8), (2, 2, 1))
    assert space.n_states == 1
    reward = np.zeros((1, 6, 6, 8))
    reward[0, 2, 2, 1] = 2.5
    sol = mdp.solve(space, reward, stationary_reward=3.0)
    assert sol.value == 2.5 and sol.trajectory.tolist() == [[2, 2, 1]] and sol.actions.shape == (0, 3)


def test_returned_arrays_are_read_only():
    world = make_world(horizon=3)
    space = mdp.build(world, make_motion(8), (2, 2, 0))
    sol = mdp.solve(space, np.zeros((3, 6, 6, 8)))
    for arr in (space.reachable, space.free, space.moves, space.turns, space.actions,
                sol.trajectory, sol.actions, sol.values):
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr.flat[0] = arr.flat[0]


def test_space_records_motion_model_actions_in_tie_break_order():
    world = make_world(horizon=3)
    motion = make_motion(8)
    space = mdp.build(world, motion, (2, 2, 0))
    np.testing.assert_array_equal(space.moves, motion.translations(1.0))
    np.testing.assert_array_equal(space.turns, motion.heading_changes())
    assert space.headings == 8 and space.start == (2, 2, 0)
    assert [tuple(a) for a in space.actions.tolist()] == action_list(world, motion)


# ----------------------------------------------------------------------------------------------
# Input validation
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("start, message", [
    ((6, 0, 0), "off the map"),
    ((0, -1, 0), "off the map"),
    ((2, 2, 0), "blocked"),
    ((1, 1, 8), "heading"),
    ((1, 1, -1), "heading"),
    ((1.5, 1, 0), "three integers"),
    ((1, 1), "three integers"),
])
def test_build_rejects_bad_start(start, message):
    world = make_world(blocked=BLOCKED_6x6)
    with pytest.raises(ValueError, match=message):
        mdp.build(world, make_motion(8), start)


def test_build_rejects_bad_horizon_and_reserved_shape():
    world = make_world(horizon=4)
    with pytest.raises(ValueError, match="horizon"):
        mdp.build(world, make_motion(8), (1, 1, 0), horizon=0)
    with pytest.raises(ValueError, match="reserved must have shape"):
        mdp.build(world, make_motion(8), (1, 1, 0), reserved=np.zeros((3, 6, 6), dtype=bool))
    with pytest.raises(ValueError, match="bool"):
        mdp.build(world, make_motion(8), (1, 1, 0), reserved=np.zeros((4, 6, 6)))


def test_solve_rejects_bad_reward_and_rule():
    world = make_world(horizon=3)
    space = mdp.build(world, make_motion(8), (1, 1, 0))
    with pytest.raises(ValueError, match="reward must have shape"):
        mdp.solve(space, np.zeros((3, 6, 6, 4)))
    with pytest.raises(ValueError, match="reward must have shape"):
        mdp.solve(space, np.zeros((3, 6, 6)))
    bad = np.zeros((3, 6, 6, 8))
    bad[0, 1, 1, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        mdp.solve(space, bad)
    with pytest.raises(ValueError, match="unknown stationary_rule"):
        mdp.solve(space, np.zeros((3, 6, 6, 8)), stationary_rule="code")
    with pytest.raises(ValueError, match="stationary_reward"):
        mdp.solve(space, np.zeros((3, 6, 6, 8)), stationary_reward=math.inf)


def test_solve_reports_when_reservations_leave_no_feasible_trajectory():
    T = 3
    world = make_world(horizon=T)
    reserved = np.zeros((T, 6, 6), dtype=bool)
    reserved[2] = True  # every cell is held at t = 2
    space = mdp.build(world, make_motion(8), (1, 1, 0), reserved=reserved)
    assert not space.reachable[2].any()
    with pytest.raises(ValueError, match="no feasible trajectory"):
        mdp.solve(space, np.zeros((T, 6, 6, 8)))


# ----------------------------------------------------------------------------------------------
# The shipped Split scenario
# ----------------------------------------------------------------------------------------------


def test_split_state_count_equals_brute_force_bfs_and_solves_quickly():
    sc = S.load("split")
    start = tuple(int(v) for v in sc.start_states(0)[0])
    T, K = sc.horizon, sc.motion.headings
    space = mdp.build(sc.world, sc.motion, start)
    layers = bfs_layers(sc.world, sc.motion, start, T)
    assert space.n_states == sum(len(layer) for layer in layers)
    # Plausible: at most (2t + 1)^2 cells times min(2t + 1, K) headings per step (O(T^3)), and
    # obstacles remove some of them.
    bound = sum(min((2 * t + 1) ** 2, sc.world.blocked.size) * min(2 * t + 1, K) for t in range(T))
    assert 0 < space.n_states <= bound
    assert space.reachable.shape == (T, 30, 30, K)

    reward = np.random.default_rng(0).random((T, 30, 30, K))
    sol = mdp.solve(space, reward, sc.planner.stationary_reward)
    assert_feasible(sol, sc.world, sc.motion, start)
    achieved = objective([tuple(s) for s in sol.trajectory.tolist()], [tuple(a) for a in sol.actions.tolist()],
                         reward, sc.planner.stationary_reward, "paper")
    assert achieved == pytest.approx(sol.value, rel=1e-12)


def test_states_outside_the_horizon_and_an_unknown_stationary_rule_are_rejected_by_name():
    # found by mutation testing (make mutation): t = H is out of range, and the messages name the fix
    space = mdp.build(make_world(horizon=4, blocked=BLOCKED_6x6), make_motion(8), (1, 1, 0))
    for t in (-1, 4):
        with pytest.raises(ValueError, match=rf"^time step {t} out of range 0\.\.3$"):
            space.states(t)
    with pytest.raises(ValueError, match=r"^unknown stationary_rule 'dx'; expected one of paper, authors$"):
        mdp.solve(space, np.zeros((4,) + space.reachable.shape[1:]), stationary_rule="dx")


def test_a_non_square_map_with_a_reserved_start_off_the_diagonal_matches_brute_force():
    # found by mutation testing (make mutation): 6 x 6 maps and starts (1, 1), (2, 2) hid an x/y
    # swap of the map's axes, of the start cell and of the horizon
    T, rng = 4, np.random.default_rng(7)
    world = make_world(nx=7, ny=4, horizon=T, blocked=[(2, 1), (5, 3)])
    motion = make_motion(8)
    start = (3, 1, 2)
    reserved = rng.random((T, 7, 4)) < 0.2
    reserved[:, 3, 1] = True  # the start cell is reserved, yet allowed at t = 0
    space = mdp.build(world, motion, start, reserved=reserved)
    layers = bfs_layers(world, motion, start, T, reserved)
    assert [{tuple(s) for s in space.states(t).tolist()} for t in range(T)] == layers
    reward = rng.random((T, 7, 4, 8))
    sol = mdp.solve(space, reward, stationary_reward=0.3)
    assert sol.value == pytest.approx(brute_force_best(world, motion, start, T, reward, 0.3, "paper", reserved),
                                      abs=1e-9)
    assert sol.trajectory.shape == (T, 3)


# ----------------------------------------------------------------------------------------------
# Edges the mutation run found untested (make mutation; issue 17)
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("d", [7, 12, -7, -12])
def test_a_shift_longer_than_the_map_leaves_only_the_fill(d):
    # (mutmut's max(n - d, 1) for max(n - d, 0) survives as an equivalent: a 1-row source
    # broadcasts into the empty target slice, the same result)
    a = np.arange(6 * 4, dtype=float).reshape(6, 4)
    assert np.array_equal(mdp._push(a, d, 0, -1.0), np.full((6, 4), -1.0))
    assert np.array_equal(mdp._push(a, 0, d, -1.0), np.full((6, 4), -1.0))
    assert np.array_equal(mdp._push(a, -d, -d, 0.0), np.zeros((6, 4)))


def test_a_shift_by_the_map_size_minus_one_keeps_exactly_one_row():
    a = np.arange(6 * 4, dtype=float).reshape(6, 4)
    out = mdp._push(a, 5, 0, -1.0)
    assert np.array_equal(out[5], a[0]) and np.array_equal(out[:5], np.full((5, 4), -1.0))


def test_one_heading_is_a_valid_motion_model_and_zero_headings_is_named():
    world = make_world(horizon=3)
    one = S.MotionModel(headings=1, max_translation=1.5, max_heading_change=0.0)
    space = mdp.build(world, one, (1, 1, 0))
    assert space.reachable.shape == (3, 6, 6, 1)
    # Reachable cells equal the plain BFS with the single heading (3 x 3 around (1, 1) at t = 1).
    layers = bfs_layers(world, one, (1, 1, 0), 3)
    for t in range(3):
        got = {tuple(int(v) for v in s[:3]) for s in np.argwhere(space.reachable[t])}
        assert got == layers[t]
    assert len(layers[1]) == 9
    zero = dataclasses.replace(one, headings=0)  # MotionModel does not check; build must
    with pytest.raises(ValueError, match=r"^motion\.headings must be >= 1, got 0$"):
        mdp.build(world, zero, (1, 1, 0))


@pytest.mark.parametrize("dtype,shown", [(object, "object"), (np.complex128, "complex128"), ("U1", "<U1")])
def test_solve_names_a_reward_that_is_not_a_real_array(dtype, shown):
    world = make_world(horizon=3)
    space = mdp.build(world, make_motion(8), (1, 1, 0))
    bad = np.zeros((3, 6, 6, 8)).astype(dtype)
    with pytest.raises(ValueError, match=rf"^reward must be a real array, got dtype {shown}$"):
        mdp.solve(space, bad)


def test_the_no_feasible_trajectory_message_names_the_horizon_and_the_start():
    T = 3
    world = make_world(horizon=T)
    reserved = np.zeros((T, 6, 6), dtype=bool)
    reserved[2] = True
    space = mdp.build(world, make_motion(8), (1, 1, 0), reserved=reserved)
    with pytest.raises(ValueError) as err:
        mdp.solve(space, np.zeros((T, 6, 6, 8)))
    assert str(err.value) == ("no feasible trajectory of 3 steps from the start state (1, 1, 0) "
                              "(every continuation is blocked or reserved)")


@pytest.mark.parametrize("start", [(0, 0, 0), (6, 0, 7), (0, 3, 0), (6, 3, 7)])
def test_a_start_on_any_edge_cell_of_a_non_square_map_is_accepted(start):
    # found by mutation testing (make mutation): `1 <= sx`, `0 < sy` and friends survived, since no
    # test started on row or column 0, nor with the last heading
    space = mdp.build(make_world(nx=7, ny=4, horizon=2), make_motion(8), start)
    assert space.start == start and space.reachable[(0,) + start]


@pytest.mark.parametrize("start, message", [
    ((-1, 0, 0), "start cell (-1, 0) is off the map (x in 0..6, y in 0..3)"),
    ((7, 0, 0), "start cell (7, 0) is off the map (x in 0..6, y in 0..3)"),
    ((0, 4, 0), "start cell (0, 4) is off the map (x in 0..6, y in 0..3)"),
    ((0, -1, 0), "start cell (0, -1) is off the map (x in 0..6, y in 0..3)"),
    ((1, 1, 8), "start heading 8 out of range 0..7"),
])
def test_a_bad_start_is_named_with_the_ranges_it_must_keep(start, message):
    # found by mutation testing: `sy <= ny` and off-by-one ranges in the messages survived
    with pytest.raises(ValueError) as err:
        mdp.build(make_world(nx=7, ny=4, horizon=2), make_motion(8), start)
    assert str(err.value) == message


@pytest.mark.parametrize("horizon", [True, 2.0, 2.5, "3"])
def test_a_horizon_that_is_not_an_integer_is_named(horizon):
    # found by mutation testing: `isinstance(T, bool) and ...` and a message-free error survived
    with pytest.raises(ValueError) as err:
        mdp.build(make_world(horizon=4), make_motion(8), (1, 1, 0), horizon=horizon)
    assert str(err.value) == f"horizon must be an integer, got {horizon!r}"
