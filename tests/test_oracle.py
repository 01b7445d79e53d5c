"""The cached reward oracle: densities from real renders, memory and disk caches, damaged cache
files, cache keys, the view reward and its marginal gain, and input checks.

Oracles are used one at a time (``with``): each owns a renderer, hence a GL context.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hs
from hypothesis.extra import numpy as hnp

from greedy_perspectives import scenario as scenario_mod
from greedy_perspectives.camera import state_poses
from greedy_perspectives.oracle import RewardOracle, marginal_gain, view_reward


@pytest.fixture(scope="module")
def split():
    return scenario_mod.load("split")


def states_near_actors(sc, times, per_step: int, seed: int) -> np.ndarray:
    """``(n, 4) int64`` states x, y, heading, t within 5 cells of an actor, with some duplicates."""
    rng = np.random.default_rng(seed)
    nx, ny = sc.world.shape
    rows = []
    for t in times:
        centres = np.array([a.trajectory[t, :2] for a in sc.actors])
        c = centres[rng.integers(0, len(centres), per_step)]
        xy = np.floor(c + rng.uniform(-5, 5, (per_step, 2))).astype(np.int64)
        xy[:, 0] = np.clip(xy[:, 0], 0, nx - 1)
        xy[:, 1] = np.clip(xy[:, 1], 0, ny - 1)
        rows.append(np.concatenate([xy, rng.integers(0, sc.motion.headings, (per_step, 1)),
                                    np.full((per_step, 1), t)], axis=1))
    st = np.concatenate(rows)
    return np.concatenate([st, st[:5]])  # duplicates within one call


TIMES = (2, 9, 14)


def chunk_files(cache_dir):
    return sorted(cache_dir.rglob("*.gpc"))


# ------------------------------------------------------------------------------------------------
# densities
# ------------------------------------------------------------------------------------------------


def test_densities_are_counts_times_count_scale_over_face_area(split):
    st = states_near_actors(split, TIMES, 40, seed=1)
    with RewardOracle(split, cache_dir=False) as o:
        for robot in (0, 1):  # tilt 1.2 and 1.4
            cam = split.robots[robot].camera
            assert cam.count_scale == 100.0  # 4000 x 3000 rendered at 400 x 300
            d = o.densities(robot, st)
            assert d.dtype == np.float32 and d.shape == (len(st), 24)
            expected = np.zeros(d.shape)
            for t in TIMES:
                rows = st[:, 3] == t
                counts = o.renderer.counts(cam, state_poses(split.world, 8, st[rows, :3]), t)
                expected[rows] = counts * 100.0 / o.face_areas
            np.testing.assert_allclose(d, expected, rtol=1e-6)
            assert (d > 0).any(axis=1).sum() >= 15  # many views see something
            assert np.array_equal(d[-5:], d[:5])  # duplicates answered alike


def test_second_query_is_a_memory_hit_with_identical_values(split):
    st = states_near_actors(split, TIMES, 30, seed=2)
    n_unique = len(np.unique(st, axis=0))
    with RewardOracle(split, cache_dir=False) as o:
        first = o.densities(1, st)
        assert o.stats.misses == len(st) and o.stats.hits == 0
        calls = o.stats.render_calls
        second = o.densities(1, st)
        assert o.stats.hits == len(st) and o.stats.misses == len(st)
        assert o.stats.render_calls == calls
    assert np.array_equal(first, second)
    assert n_unique < len(st)


def test_new_oracle_on_same_cache_dir_loads_from_disk_without_rendering(split, tmp_path):
    st = states_near_actors(split, TIMES, 30, seed=3)
    poses = np.array([[12.3, 4.1, 5.0, 0.7], [16.0, 2.5, 6.5, 0.1]])
    with RewardOracle(split, cache_dir=tmp_path) as a:
        d_a = a.densities(1, st)
        p_a = a.densities_at(1, poses, 2)
    assert chunk_files(tmp_path)
    with RewardOracle(split, cache_dir=tmp_path) as b:
        d_b = b.densities(1, st)
        p_b = b.densities_at(1, poses, 2)
        assert b.stats.disk_loaded >= len(np.unique(st, axis=0)) + len(poses)
        assert b.stats.misses == 0 and b.stats.render_calls == 0
        assert b.stats.hits == len(st) + len(poses)
        assert b._renderer is None  # no GL context was even created
    assert np.array_equal(d_a, d_b) and np.array_equal(p_a, p_b)


def _truncate(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _flip(path):
    data = bytearray(path.read_bytes())
    for k in range(len(data) - 40, len(data) - 8):  # inside the payload (the densities)
        data[k] ^= 0x5A
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("damage", [_truncate, _flip], ids=["truncated", "bytes-flipped"])
def test_damaged_chunk_is_detected_reported_once_and_recomputed(split, tmp_path, capsys, damage):
    st = states_near_actors(split, TIMES, 30, seed=4)
    with RewardOracle(split, cache_dir=tmp_path) as a:
        a.densities(1, st)
    chunks = chunk_files(tmp_path)
    assert len(chunks) == len(TIMES)  # one chunk per rendered batch (one per time step)
    victim = chunks[1]
    damage(victim)
    capsys.readouterr()
    with RewardOracle(split, cache_dir=tmp_path) as b:
        got = b.densities(1, st)
        again = b.densities(1, st)
        assert b.stats.corrupt_chunks == [str(victim)]
        assert b.stats.misses > 0  # the damaged chunk's states were rendered again
    err = capsys.readouterr().err
    assert err.count("corrupted cache file") == 1 and str(victim) in err
    with RewardOracle(split, cache_dir=False) as fresh:
        expected = fresh.densities(1, st)
    assert np.array_equal(got, expected) and np.array_equal(again, expected)
    # the damaged file was moved aside and its entries written again: a third oracle is silent
    with RewardOracle(split, cache_dir=tmp_path) as c:
        third = c.densities(1, st)
        assert c.stats.corrupt_chunks == [] and c.stats.render_calls == 0
    assert capsys.readouterr().err == ""
    assert np.array_equal(third, expected)


# ------------------------------------------------------------------------------------------------
# cache keys
# ------------------------------------------------------------------------------------------------


def test_camera_key_differs_by_tilt_and_is_shared_by_robots_with_the_same_camera(split):
    o = RewardOracle(split, cache_dir=False)
    cams = [r.camera for r in split.robots]
    assert cams[0].tilt == 1.2 and cams[1].tilt == cams[2].tilt == 1.4
    assert o.camera_key(cams[0]) != o.camera_key(cams[1])
    assert o.camera_key(cams[1]) == o.camera_key(cams[2]) == o.camera_key(cams[3])
    st = states_near_actors(split, (5,), 20, seed=5)
    with o:
        a = o.densities(1, st)
        misses = o.stats.misses
        b = o.densities(2, st)  # robot 2 shares robot 1's camera: all hits
        assert o.stats.misses == misses
        c = o.densities(0, st)  # robot 0's camera differs: rendered
        assert o.stats.misses == misses + len(st)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_camera_key_changes_with_the_height_map(split, scenario_copy):
    folder, data, write = scenario_copy("split")
    hm = np.load(folder / "map.npy")
    hm[0, 0] += 0.5
    np.save(folder / "map.npy", hm)
    changed = scenario_mod.load(write())
    cam = split.robots[1].camera
    k0 = RewardOracle(split, cache_dir=False).camera_key(cam)
    assert RewardOracle(changed, cache_dir=False).camera_key(cam) != k0
    hm[0, 0] -= 0.5
    np.save(folder / "map.npy", hm)
    # restored: the key depends on the content, not on where the scenario lives
    assert RewardOracle(scenario_mod.load(folder / "scenario.yaml"), cache_dir=False).camera_key(cam) == k0


def test_camera_key_changes_with_an_actor_trajectory(split, scenario_copy):
    folder, data, write = scenario_copy("split")
    data["actors"][0]["trajectory"][3][0] += 0.25
    changed = scenario_mod.load(write())
    cam = split.robots[1].camera
    assert (RewardOracle(changed, cache_dir=False).camera_key(cam)
            != RewardOracle(split, cache_dir=False).camera_key(cam))


# ------------------------------------------------------------------------------------------------
# view reward and marginal gain (paper eqs. view_reward and sequential)
# ------------------------------------------------------------------------------------------------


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
# input checks
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("states", [
    np.array([[1, 2, 3]]), np.array([1, 2, 3, 4]), np.zeros((2, 4, 1), dtype=np.int64),
    np.array([[1.0, 2.0, 3.0, 4.0]]), np.array([[1.5, 2, 3, 4]]),
    np.array([[30, 2, 3, 4]]), np.array([[-1, 2, 3, 4]]), np.array([[1, 30, 3, 4]]), np.array([[1, -1, 3, 4]]),
    np.array([[1, 2, 8, 4]]), np.array([[1, 2, -1, 4]]), np.array([[1, 2, 3, 15]]), np.array([[1, 2, 3, -1]]),
], ids=["n x 3", "1-D", "3-D", "float dtype", "non-integer", "x high", "x negative", "y high", "y negative",
        "heading high", "heading negative", "t high", "t negative"])
def test_bad_states_raise_value_error(split, states):
    o = RewardOracle(split, cache_dir=False)
    with pytest.raises(ValueError):
        o.densities(1, states)
    assert o._renderer is None and o.stats.misses == 0  # rejected before any rendering


@pytest.mark.parametrize("robot", [4, -1, 10, True, 1.0, "1"])
def test_robot_index_out_of_range_raises_value_error(split, robot):
    o = RewardOracle(split, cache_dir=False)
    with pytest.raises(ValueError, match="robot"):
        o.densities(robot, np.array([[10, 5, 0, 2]]))
    with pytest.raises(ValueError, match="robot"):
        o.densities_at(robot, np.array([[10.5, 5.5, 5.0, 0.0]]), 2)


@pytest.mark.parametrize("poses,t", [
    (np.array([[10.5, 5.5, np.nan, 0.0]]), 2), (np.array([[np.inf, 5.5, 5.0, 0.0]]), 2),
    (np.array([[10.5, 5.5, 5.0]]), 2), (np.array([10.5, 5.5, 5.0, 0.0]), 2),
    (np.array([[10.5, 5.5, 5.0, 0.0]]), 15), (np.array([[10.5, 5.5, 5.0, 0.0]]), -1),
    (np.array([[10.5, 5.5, 5.0, 0.0]]), 2.0),
], ids=["nan", "inf", "n x 3", "1-D", "t high", "t negative", "t float"])
def test_bad_poses_raise_value_error(split, poses, t):
    o = RewardOracle(split, cache_dir=False)
    with pytest.raises(ValueError):
        o.densities_at(1, poses, t)
    assert o._renderer is None


def test_densities_at_continuous_pose_equals_densities_of_the_same_discrete_state(split):
    st = states_near_actors(split, (2, 9), 25, seed=6)
    with RewardOracle(split, cache_dir=False) as o:
        for robot in (0, 1):
            d = o.densities(robot, st)
            for t in (2, 9):
                rows = st[:, 3] == t
                poses = state_poses(split.world, split.motion.headings, st[rows, :3])
                assert np.array_equal(o.densities_at(robot, poses, t), d[rows])
            assert (d > 0).any()



def test_many_chunks_are_compacted_on_load_without_changing_values(split, tmp_path):
    # every call with new states writes one chunk; from 64 chunks on, loading merges them
    rng = np.random.default_rng(7)
    cells = rng.permutation(30 * 30)[:70]
    st = np.stack([cells // 30, cells % 30, rng.integers(0, 8, 70), np.full(70, 4)], axis=1)
    with RewardOracle(split, cache_dir=tmp_path) as a:
        one_by_one = np.concatenate([a.densities(1, st[k:k + 1]) for k in range(len(st))])
    assert len(chunk_files(tmp_path)) == 70
    with RewardOracle(split, cache_dir=tmp_path) as b:
        loaded = b.densities(1, st)
        assert b.stats.render_calls == 0 and b.stats.disk_loaded == 70
    assert len(chunk_files(tmp_path)) == 1
    with RewardOracle(split, cache_dir=tmp_path) as c:
        again = c.densities(1, st)
        assert c.stats.render_calls == 0 and c.stats.disk_loaded == 70
    assert np.array_equal(loaded, one_by_one) and np.array_equal(again, one_by_one)
