"""The reward maths (rewards.py): the view reward and its marginal gain (paper eqs. view_reward
and sequential) on exact small inputs and as monotone submodular set functions, scoring a set of
views, the joint group choice, and the averages of a run. No rendering.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hs
from hypothesis.extra import numpy as hnp

from greedy_perspectives import rewards
from greedy_perspectives.rewards import (
    AVERAGING_MODES,
    best_joint,
    marginal_gain,
    mean_view_reward,
    per_robot_view_reward,
    score_views,
    view_reward,
)


def test_view_reward_is_sum_over_faces_of_sqrt_of_sum_over_robots():
    d = np.array([[1.0, 4.0, 0.0], [3.0, 5.0, 0.0]])  # 2 robots x 3 faces
    assert view_reward(d) == pytest.approx(math.sqrt(1 + 3) + math.sqrt(4 + 5) + 0.0)
    assert isinstance(view_reward(d), float)
    batch = np.stack([d, np.array([[16.0, 0.0, 9.0], [0.0, 0.0, 0.0]])])  # (2, robots, faces)
    np.testing.assert_allclose(view_reward(batch), [5.0, 4.0 + 3.0])
    assert view_reward(np.zeros((3, 24))) == 0.0


def test_marginal_gain_is_difference_of_view_rewards():
    prior = np.array([4.0, 0.0, 9.0, 1.0])
    views = np.array([[5.0, 1.0, 0.0, 3.0], [0.0, 0.0, 0.0, 0.0], [12.0, 16.0, 7.0, 8.0]])
    g = marginal_gain(views, prior)
    assert g.shape == (3,)
    by_hand = [(3 - 2) + 1 + 0 + (2 - 1), 0.0, (4 - 2) + 4 + (4 - 3) + (3 - 1)]
    np.testing.assert_allclose(g, by_hand)
    for k in range(3):
        assert g[k] == pytest.approx(view_reward((prior + views[k])[None]) - view_reward(prior[None]))


densities_strategy = hnp.arrays(np.float64, hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=5),
                                elements=hs.floats(0, 1e6, allow_nan=False, allow_infinity=False))


def _f(d: np.ndarray, subset) -> float:
    return view_reward(d[list(subset)]) if subset else 0.0


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(densities_strategy)
def test_view_reward_is_monotone_and_submodular_in_the_set_of_views(d):
    n = len(d)
    scale = 1e-9 * (1.0 + view_reward(d))
    for x in range(n):
        rest = [i for i in range(n) if i != x]
        for size_b in range(len(rest) + 1):
            for b in itertools.combinations(rest, size_b):
                gain_b = _f(d, b + (x,)) - _f(d, b)
                assert gain_b >= -scale  # monotone
                assert marginal_gain(d[x][None], d[list(b)].sum(axis=0))[0] == pytest.approx(gain_b, abs=scale)
                for size_a in range(size_b + 1):
                    for a in itertools.combinations(b, size_a):
                        assert _f(d, a + (x,)) - _f(d, a) >= gain_b - scale  # diminishing returns


@settings(max_examples=100, deadline=None)
@given(densities_strategy, hs.data())
def test_marginal_gain_shrinks_as_prior_grows(d, data):
    extra = data.draw(hnp.arrays(np.float64, d.shape[1], elements=hs.floats(0, 1e6)))
    prior = d[1:].sum(axis=0) if len(d) > 1 else np.zeros(d.shape[1])
    small = marginal_gain(d[:1], prior)[0]
    big = marginal_gain(d[:1], prior + extra)[0]
    assert small >= 0.0 and big >= 0.0
    assert big <= small + 1e-9 * (1.0 + small)


# ------------------------------------------------------------------------------------------------
# a set of views scored together (the service's view-reward answer)
# ------------------------------------------------------------------------------------------------


def test_score_views_exact_values_with_and_without_a_prior():
    d = np.array([[1.0, 3.0], [3.0, 6.0], [16.0, 0.0]])  # 3 views x 2 faces
    steps = np.array([0, 0, 2])
    s = score_views(d, steps, horizon=3)
    assert s.coverage.tolist() == [[4.0, 9.0], [0.0, 0.0], [16.0, 0.0]]
    assert s.step_rewards.tolist() == [5.0, 0.0, 4.0] and s.reward == 9.0
    assert s.step_gains.tolist() == [5.0, 0.0, 4.0] and s.marginal_gain == 9.0  # no prior: gain = reward
    assert s.view_gains.tolist() == [1.0 + math.sqrt(3.0), math.sqrt(3.0) + math.sqrt(6.0), 4.0]
    prior = np.array([[5.0, 0.0], [1.0, 1.0], [9.0, 16.0]])
    p = score_views(d, steps, 3, prior)
    assert p.coverage.tolist() == s.coverage.tolist() and p.step_rewards.tolist() == [5.0, 0.0, 4.0]
    assert p.step_gains.tolist() == [(3.0 - math.sqrt(5.0)) + 3.0, 0.0, 2.0]
    assert p.view_gains.tolist() == [(math.sqrt(6.0) - math.sqrt(5.0)) + math.sqrt(3.0),
                                     (math.sqrt(8.0) - math.sqrt(5.0)) + math.sqrt(6.0), 5.0 - 3.0]
    assert p.marginal_gain == pytest.approx(6.0 - math.sqrt(5.0) + 2.0, rel=1e-15)


def test_score_views_agrees_with_view_reward_and_marginal_gain():
    rng = np.random.default_rng(3)
    d = rng.uniform(0, 50, (7, 5))
    steps = np.array([0, 1, 1, 3, 3, 3, 0])
    prior = rng.uniform(0, 20, (4, 5))
    s = score_views(d, steps, 4, prior)
    for t in range(4):
        rows = d[steps == t]
        assert s.step_rewards[t] == pytest.approx(view_reward(rows) if len(rows) else 0.0, rel=1e-12)
        assert s.step_gains[t] == pytest.approx(marginal_gain(rows.sum(axis=0)[None], prior[t])[0], rel=1e-12)
    np.testing.assert_allclose(s.view_gains, marginal_gain(d, prior[steps]), rtol=1e-12)
    empty = score_views(np.zeros((0, 5)), np.zeros(0, dtype=np.int64), 4, prior)
    assert empty.reward == 0.0 and empty.marginal_gain == 0.0 and empty.view_gains.shape == (0,)


@pytest.mark.parametrize("args, match", [
    ((np.zeros((2, 3)), np.zeros(3, dtype=int), 4), "densities must be"),
    ((np.zeros(3), np.zeros(3, dtype=int), 4), "densities must be"),
    ((np.zeros((2, 3)), np.zeros(2, dtype=int), 4, np.zeros((3, 3))), r"prior must be \(4, 3\)"),
], ids=["steps length", "1-D", "prior shape"])
def test_score_views_rejects_mismatched_shapes(args, match):
    with pytest.raises(ValueError, match=match):
        score_views(*args)


# ------------------------------------------------------------------------------------------------
# the joint choice of one option per group (the formation's orientations)
# ------------------------------------------------------------------------------------------------


def brute_force(D):
    A, n_opts, _ = D.shape
    vals = {c: float(np.sqrt(sum(D[a, o] for a, o in enumerate(c))).sum())
            for c in itertools.product(range(n_opts), repeat=A)}
    best = max(vals.values())
    return next(c for c in itertools.product(range(n_opts), repeat=A) if vals[c] == best), best


@pytest.mark.parametrize("seed", range(5))
def test_best_joint_equals_brute_force_with_the_lexicographic_tie_break(seed):
    rng = np.random.default_rng(seed)
    D = rng.integers(0, 4, (3, 4, 5)).astype(np.float64)  # small integers: many exact ties
    choice, value = best_joint(D)
    assert (choice, value) == brute_force(D)


def test_best_joint_ties_keep_the_first_choice_even_across_batches():
    assert best_joint(np.zeros((2, 3, 4))) == ((0, 0), 0.0)
    D = np.zeros((1, 9000, 1))  # more combinations than one scoring batch (8192)
    D[0, 10, 0] = D[0, 8500, 0] = 4.0
    assert best_joint(D) == ((10,), 2.0)


def test_best_joint_beyond_the_limit_is_coordinate_ascent_from_zero():
    # group 0 alone prefers option 1; with it, group 1 prefers option 2: ascent finds the optimum
    D = np.zeros((2, 3, 2))
    D[0, 1] = [9.0, 0.0]
    D[1, 2] = [0.0, 16.0]
    D[1, 1] = [7.0, 0.0]
    assert best_joint(D, limit=8) == ((1, 2), 7.0) == best_joint(D)
    # a local optimum: from (0, 0) group 0 moves to 1 (5 > sqrt 10 + sqrt 3), then nothing helps
    # alone, though (0, 1) is better (sqrt 7 + sqrt 6)
    L = np.array([[[6.0, 3.0], [0.0, 9.0]], [[4.0, 0.0], [1.0, 3.0]]])
    assert best_joint(L) == ((0, 1), math.sqrt(7.0) + math.sqrt(6.0))
    assert best_joint(L, limit=3) == ((1, 0), 5.0)
    # a group moves only to a strictly better option: (1, 1) then stays, though (0, 1) ties
    E = np.array([[[1.0, 3.0], [3.0, 1.0]], [[2.0, 4.0], [4.0, 4.0]]])
    assert best_joint(E) == ((0, 1), math.sqrt(5.0) + math.sqrt(7.0))
    assert best_joint(E, limit=1) == ((1, 1), math.sqrt(7.0) + math.sqrt(5.0))


# ------------------------------------------------------------------------------------------------
# averages of a run (paper Table "results")
# ------------------------------------------------------------------------------------------------


def test_mean_and_per_robot_view_reward_under_both_averagings():
    rv = [2.0, 4.0, 9.0]
    assert AVERAGING_MODES == ("paper", "authors-code")
    assert mean_view_reward(rv) == 5.0 and mean_view_reward(rv, "authors-code") == 15.0 / 4
    assert per_robot_view_reward(rv, 2) == 2.5 and per_robot_view_reward(rv, 3, "authors-code") == 15.0 / 4 / 3
    with pytest.raises(ValueError, match="averaging must be 'paper' or 'authors-code'"):
        mean_view_reward(rv, "median")


def test_coordinate_ascent_sweeps_again_until_no_group_moves():
    # sweep 1: group 0 stays at 0 (2 > sqrt 3), group 1 moves to 1 (3 > 2); sweep 2: given group 1,
    # group 0 now moves to 1 (sqrt 5 + sqrt 3 > 3); sweep 3 changes nothing. One sweep would stop at (0, 1).
    D = np.array([[[4.0, 0.0], [0.0, 3.0]], [[0.0, 0.0], [5.0, 0.0]]])
    assert best_joint(D, limit=1) == ((1, 1), math.sqrt(5.0) + math.sqrt(3.0)) == best_joint(D)
    assert best_joint(np.zeros((2, 3, 2)), limit=1) == ((0, 0), 0.0)  # nothing moves: it stops at once


def test_view_reward_of_one_step_is_a_python_float_and_gains_sum_over_the_last_axis():
    # found by mutation testing (make mutation)
    r = rewards.view_reward([[1.0, 4.0], [3.0, 5.0]])  # faces: sqrt(4) + sqrt(9)
    assert type(r) is float and r == 5.0
    d = np.array([[[0.0, 9.0], [16.0, 0.0]]])  # (1, 2 views, 2 faces), prior 0: (1, 2) gains 3 and 4
    assert rewards.marginal_gain(d, np.zeros(2)).tolist() == [[3.0, 4.0]]


def test_best_joint_searches_exhaustively_up_to_exactly_its_limit():
    # Two groups whose option 1 views face 0 (1 px/m^2) and option 0 face 1 (0.25), and a third group
    # that sees nothing: (0, 1, .) and (1, 0, .) tie at sqrt(1) + sqrt(0.25) = 1.5, the best. The
    # exhaustive search keeps the lexicographically first, (0, 1, 0); coordinate ascent from zeros
    # moves group 0 first and stops at (1, 0, 0). O ** A = 8 joint choices.
    D = np.zeros((3, 2, 2))
    D[:2, 0, 1] = 0.25
    D[:2, 1, 0] = 1.0
    assert rewards.best_joint(D, limit=8) == ((0, 1, 0), 1.5)  # exactly at the limit: exhaustive
    assert rewards.best_joint(D, limit=7) == ((1, 0, 0), 1.5)  # past it (O * A = 6 would not be)
