"""The feasible formation (planners/tracking.py): exact tracks on small synthetic worlds, the
documented tie rule, and no motion, obstacle or inter-robot violation on the paper scenarios."""

from __future__ import annotations

import math

import numpy as np
import pytest

from greedy_perspectives import scenario as S
from greedy_perspectives.metrics import evaluate
from greedy_perspectives.planners import PLANNERS, plan
from greedy_perspectives.planners.tracking import assign_slots, slot_poses, track_slots
from greedy_perspectives.runs.variants import fast_motion

from .test_mdp import FLIGHT, make_world


def world(nx: int = 5, ny: int = 5, horizon: int = 5, blocked=()) -> S.World:
    """test_mdp's flat 1 m world (cells in ``blocked`` taller than the flight altitude), 5 x 5 x 5."""
    return make_world(nx, ny, horizon, blocked)


MOTION = S.MotionModel(headings=8, max_translation=1.5, max_heading_change=math.pi / 4 + 1e-9)


def targets(T: int, *slots: tuple[float, float, float]) -> np.ndarray:
    """``(T, N, 4)``: robot i's slot fixed at ``(x, y, yaw)`` for every step."""
    return np.array([[[x, y, FLIGHT, yaw] for x, y, yaw in slots] for _ in range(T)])


def test_registered():
    assert "formation-tracking" in PLANNERS


def test_exact_track_to_a_fixed_slot():
    # from (0, 0) heading 0 towards the centre of (3, 0) facing yaw pi/2 (heading 2): one cell and
    # one heading step per step, then it stays
    tr = track_slots(world(), MOTION, np.array([[0, 0, 0]]), targets(5, (3.5, 0.5, math.pi / 2)))
    assert tr[:, 0].tolist() == [[0, 0, 0], [1, 0, 1], [2, 0, 2], [3, 0, 2], [3, 0, 2]]


def test_exact_track_around_an_obstacle():
    # (2, 0) blocked: from (1, 0) the closest valid state is (2, 1) (1.80 m), then (3, 0)
    tr = track_slots(world(blocked=[(2, 0)]), MOTION, np.array([[0, 0, 2]]), targets(5, (3.5, 0.5, math.pi / 2)))
    assert tr[:, 0, :2].tolist() == [[0, 0], [1, 0], [2, 1], [3, 0], [3, 0]]


def test_distance_tie_goes_to_the_first_move_stay():
    # the slot sits on the border of (2, 2) and (3, 2): staying and moving +x are both 0.5 m away
    tr = track_slots(world(), MOTION, np.array([[2, 2, 0]]), targets(3, (3.0, 2.5, 0.0)))
    assert tr[:, 0].tolist() == [[2, 2, 0]] * 3


def test_heading_tie_goes_to_the_first_turn_and_heading_error_breaks_distance_ties():
    # yaw pi/8 is half-way between headings 0 and 1: a tie, the turn order keeps dh = 0 first
    tr = track_slots(world(), MOTION, np.array([[2, 2, 0]]), targets(2, (2.5, 2.5, math.pi / 8)))
    assert tr[1, 0].tolist() == [2, 2, 0]
    # a hair past it heading 1 is nearer
    tr = track_slots(world(), MOTION, np.array([[2, 2, 0]]), targets(2, (2.5, 2.5, math.pi / 8 + 1e-6)))
    assert tr[1, 0].tolist() == [2, 2, 1]


def test_earlier_robot_takes_the_cell_and_the_later_one_yields():
    # both robots want (1, 0): robot 0 moves first and takes it; robot 1's next best ties between
    # staying and (1, 1) (1 m each): it stays
    tr = track_slots(world(), MOTION, np.array([[0, 0, 0], [2, 0, 0]]), targets(2, (1.5, 0.5, 0.0), (1.5, 0.5, 0.0)))
    assert tr[1].tolist() == [[1, 0, 0], [2, 0, 0]]


def test_no_robot_enters_the_current_cell_of_a_robot_still_to_move():
    # robot 0 wants (1, 0), where robot 1 sits until it moves away (after robot 0): robot 0 waits a step
    tr = track_slots(world(), MOTION, np.array([[0, 0, 0], [1, 0, 0]]),
                     targets(3, (1.5, 0.5, 0.0), (3.5, 0.5, 0.0)))
    assert tr[:, 0, :2].tolist() == [[0, 0], [0, 0], [1, 0]]
    assert tr[:, 1, :2].tolist() == [[1, 0], [2, 0], [3, 0]]


def test_slot_assignment_nearest_free_slot_in_robot_order():
    slots0 = np.array([[0.5, 0.5, FLIGHT, 0.0], [4.5, 4.5, FLIGHT, 0.0], [4.5, 0.5, FLIGHT, 0.0]])
    assert assign_slots(world(), np.array([[4, 4, 0], [4, 3, 0], [0, 1, 0]]), slots0) == [1, 2, 0]
    # more robots than slots: every slot is free again once all are taken
    assert assign_slots(world(), np.array([[0, 0, 0], [0, 1, 0], [4, 4, 0], [0, 2, 0]]), slots0[:2]) == [0, 1, 1, 0]


def test_bad_starts_are_refused():
    with pytest.raises(ValueError, match="one cell"):
        track_slots(world(), MOTION, np.array([[1, 1, 0], [1, 1, 3]]), targets(2, (0, 0, 0), (0, 0, 0)))
    with pytest.raises(ValueError, match="blocked"):
        track_slots(world(blocked=[(1, 1)]), MOTION, np.array([[1, 1, 0]]), targets(2, (0, 0, 0)))


def _check_feasible(sc: S.Scenario, motion: S.MotionModel, tr: np.ndarray) -> None:
    moves = {tuple(int(v) for v in m) for m in motion.translations(sc.world.grid_size)}
    turns = {int(v) % motion.headings for v in motion.heading_changes()}
    T, N, _ = tr.shape
    for t in range(T - 1):
        for i in range(N):
            d = tuple(int(v) for v in tr[t + 1, i, :2] - tr[t, i, :2])
            assert d in moves, (sc.name, t, i, d)
            assert int(tr[t + 1, i, 2] - tr[t, i, 2]) % motion.headings in turns
    assert not sc.world.blocked[tr[..., 0], tr[..., 1]].any()
    for t in range(T):
        cells = {(int(x), int(y)) for x, y, _ in tr[t]}
        assert len(cells) == N, (sc.name, t)


@pytest.mark.parametrize("fast", [False, True])
def test_never_violates_motion_obstacles_or_other_robots(paper_scenario: S.Scenario, fast: bool):
    """Random slots all over each paper map (so robots crowd and hit walls), starts 0, 3 and 7."""
    sc = fast_motion(paper_scenario) if fast else paper_scenario
    rng = np.random.default_rng(16)
    nx, ny = sc.world.shape
    for k in (0, 3, 7):
        T, N = sc.horizon, sc.n_robots
        tg = np.zeros((T, N, 4))
        tg[..., 0] = rng.uniform(0, nx, (T, N))
        tg[..., 1] = rng.uniform(0, ny, (T, N))
        tg[..., 3] = rng.uniform(-math.pi, math.pi, (T, N))
        tg[:, : N // 2, :2] = tg[:, :1, :2]  # half the team chases one point
        _check_feasible(sc, sc.motion, track_slots(sc.world, sc.motion, sc.start_states(k), tg))


def test_plan_on_split_is_the_tracked_formation_scored_like_every_planner(split, tmp_path):
    from greedy_perspectives.oracle import RewardOracle

    with RewardOracle(split, cache_dir=tmp_path) as oracle:
        res = plan("formation-tracking", split, oracle, 2)
        slots = slot_poses(split, oracle)
        starts = split.start_states(2)
        assign = assign_slots(split.world, starts, slots[0])
        tr = track_slots(split.world, split.motion, starts, slots[:, assign])
        assert np.stack([r.states for r in res.robots], axis=1).tolist() == tr.tolist()
        T = split.horizon
        for i, r in enumerate(res.robots):
            states = np.concatenate([tr[:, i], np.arange(T)[:, None]], axis=1)
            assert np.array_equal(r.densities, oracle.densities(i, states))
    m = evaluate(res, split)
    assert (m.env_collisions, m.inter_robot_collisions) == (0, 0)
    assert res.info["slots"] == assign and res.start == 2 and res.robots_counted == split.n_robots
    _check_feasible(split, split.motion, tr)


def test_slots_are_memoised_per_oracle_and_compat(split, tmp_path):
    from greedy_perspectives.oracle import RewardOracle
    from greedy_perspectives.planners import tracking

    with RewardOracle(split, cache_dir=tmp_path) as oracle:
        first = slot_poses(split, oracle)
        assert slot_poses(split, oracle) is first and not first.flags.writeable
        other = slot_poses(split, oracle, "authors-formation")
        assert other is not first and slot_poses(split, oracle, "authors-formation") is other
        tracking._SLOT_MEMO.clear()
        again = slot_poses(split, oracle)
        assert again is not first and np.array_equal(again, first)  # the memo only saves the work
    with RewardOracle(split, cache_dir=tmp_path) as fresh:  # another oracle: its own entry
        assert slot_poses(split, fresh) is not again
