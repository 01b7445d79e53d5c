"""Densities with the actors at explicit poses (``actors=`` of oracle/core.py), the renderer's
``counts_posed`` entry and ``geometry.place_actors`` behind it, and ``check_actor_poses``.

Exact expectations: poses equal to a stored step give that step's answer bit for bit (through the
memo and through the posed render path), a moved actor changes only what it should, and repeated
pose sets hit the memo while different ones never share an answer.
"""

from __future__ import annotations

import numpy as np
import pytest

from greedy_perspectives.camera import state_poses
from greedy_perspectives.geometry import place_actors
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.scenario import BoundsError, check_actor_poses

from .oracle_world import states_near_actors


def _stored(sc, t: int) -> np.ndarray:
    return np.stack([a.trajectory[t] for a in sc.actors])  # (A, 3)


def test_place_actors_reproduces_a_stored_step_bit_for_bit(split, split_renderer):
    geo = split_renderer.geometry
    for t in (0, 7, 14):
        tris, corners = place_actors(split.actors, _stored(split, t))
        assert tris.dtype == np.float32 and np.array_equal(tris, geo.actor_triangles[t])
        assert np.array_equal(corners, geo.actor_corners[t])


def test_counts_posed_at_stored_poses_equals_counts_at_that_step(split, split_renderer):
    st = states_near_actors(split, (3,), 60, seed=4)
    poses = state_poses(split.world, 8, st[:, :3])
    cam = split.robots[0].camera
    want = split_renderer.counts(cam, poses, 3)
    assert (want > 0).any(axis=1).sum() >= 10
    got = split_renderer.counts_posed(cam, poses, *place_actors(split.actors, _stored(split, 3)))
    assert np.array_equal(got, want)
    # and the per-step path is untouched afterwards (the one-step view is restored)
    assert np.array_equal(split_renderer.counts(cam, poses, 3), want)
    assert split_renderer.geometry.horizon == split.horizon


def test_stored_poses_answer_as_t_alone_and_share_its_memo(split, split_renderer):
    st = states_near_actors(split, (5,), 40, seed=5)
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        plain = o.densities(1, st)
        hits = o.stats.hits
        # the same poses given for another step's rows: step 5's entries, no render
        other = st.copy()
        other[:, 3] = 11
        calls = o.stats.render_calls
        assert np.array_equal(o.densities(1, other, actors=_stored(split, 5)), plain)
        assert o.stats.render_calls == calls and o.stats.hits == hits + len(st)
        pose = state_poses(split.world, 8, st[:3, :3])
        assert np.array_equal(o.densities_at(1, pose, 0, actors=_stored(split, 5)), o.densities_at(1, pose, 5))


def test_a_moved_actor_changes_the_answer_and_repeats_hit(split, split_renderer):
    st = states_near_actors(split, (5,), 40, seed=6)
    moved = _stored(split, 5)
    moved[0, :2] += (1.5, -0.5)
    moved[1, 2] += 0.3
    cam = split.robots[0].camera
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        plain = o.densities(0, st)
        calls = o.stats.render_calls
        d = o.densities(0, st, actors=moved)
        assert o.stats.render_calls == calls + 1 and not np.array_equal(d, plain)
        counts = split_renderer.counts_posed(cam, state_poses(split.world, 8, st[:, :3]),
                                             *place_actors(split.actors, moved))
        assert np.array_equal(d, (counts * cam.count_scale / o.face_areas).astype(np.float32))
        hits = o.stats.hits
        assert np.array_equal(o.densities(0, st, actors=moved.copy()), d)  # a repeated prediction hits
        assert o.stats.hits == hits + len(st) and o.stats.render_calls == calls + 1
        again = moved.copy()
        again[0, 0] += 1e-9  # a different pose set is never answered from another's entries
        o.densities(0, st[:5], actors=again)
        assert o.stats.render_calls == calls + 2
        # continuous poses: memoised per pose set as well
        pose = state_poses(split.world, 8, st[:4, :3])
        a = o.densities_at(0, pose, 5, actors=moved)
        assert np.array_equal(a, d[:4])
        calls = o.stats.render_calls
        assert np.array_equal(o.densities_at(0, pose, 9, actors=moved), a) and o.stats.render_calls == calls


def test_bad_actor_poses_are_refused_with_the_place(split, split_renderer):
    st = states_near_actors(split, (5,), 3, seed=7)
    good = _stored(split, 5)
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        with pytest.raises(ValueError, match=r"actors must be an \(2, 3\) array"):
            o.densities(0, st, actors=good[:1])
        bad = good.copy()
        bad[1, 2] = np.nan
        with pytest.raises(BoundsError, match=r"actors\[1\]\[2\]: theta must be a finite number"):
            o.densities_at(0, state_poses(split.world, 8, st[:, :3]), 5, actors=bad)
        bad = good.copy()
        bad[0, 1] = -3.0
        with pytest.raises(BoundsError, match=r"actors\[0\]\[1\]: off the map: y must be in 0\.\.") as info:
            o.densities(0, st, actors=bad)
        assert info.value.kind == "actors" and info.value.row == 0 and info.value.column == 1
        assert o.stats.misses == 0  # nothing rendered
    z = check_actor_poses(split, np.array([[3.0, 3.0, -0.0]] * 2))
    assert z.tobytes() == np.array([[3.0, 3.0, 0.0]] * 2).tobytes()  # -0.0 keyed as 0.0


def _window(sc):
    """States at steps 3..6 and one actor pose set per row: the stored poses at steps 3 and 5, a
    prediction (every actor moved) at steps 4 and 6."""
    st = states_near_actors(sc, (3, 4, 5, 6), 30, seed=8)
    sets = np.stack([_stored(sc, t) for t in range(sc.horizon)])  # (T, A, 3)
    predicted = st[:, 3] % 2 == 0
    per_row = sets[st[:, 3]].copy()
    per_row[predicted] += np.array([0.4, -0.3, 0.1])
    return st, per_row, predicted


def test_one_actor_pose_set_per_row_answers_as_each_set_alone(split, split_renderer):
    st, per_row, predicted = _window(split)
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        got = o.densities(1, st, actors=per_row)
        calls = o.stats.render_calls
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        for t in (3, 4, 5, 6):
            rows = st[:, 3] == t
            want = o.densities(1, st[rows], actors=per_row[rows][0])
            assert np.array_equal(got[rows], want)
        assert np.array_equal(got[~predicted], o.densities(1, st[~predicted]))  # stored sets: their own step
    assert calls == 4  # the 2 stored steps and the 2 predicted sets, each rendered once
    assert (got[predicted] > 0).any()


def test_stored_sets_of_many_steps_are_one_query_counted_as_one_query_per_set_and_step(split, split_renderer):
    """A window whose every step holds step 0's actors (what constant velocity predicts at the first
    replan), beside step 9's actors at steps 9 and 10 (Split's actors stand still from step 8 to 9:
    asked at 9 for the rows of 9, at 8, the first, for those of 10): the same answers and the same
    hits and misses as one query per (set, step) in order, with each state rendered once (one job
    per stored step asked, not one per step of the window)."""
    st = states_near_actors(split, (1, 2, 3, 9, 10), 25, seed=9)
    st = np.concatenate([st, st[:5]])  # rows asked twice within one (set, step)
    st[st[:, 3] == 2, :3] = st[st[:, 3] == 1, :3][: int((st[:, 3] == 2).sum())]  # step 2 repeats step 1's cells
    late = st[:, 3] >= 9
    per_row = np.where(late[:, None, None], _stored(split, 9)[None], _stored(split, 0)[None])
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        got = o.densities(1, st, actors=per_row)
        stats = (o.stats.hits, o.stats.misses, o.stats.render_calls)
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        want = np.empty_like(got)
        for set_rows in (~late, late):
            for t in np.unique(st[set_rows, 3]):
                rows = set_rows & (st[:, 3] == t)
                want[rows] = o.densities(1, st[rows], actors=per_row[rows][0])
        alone = (o.stats.hits, o.stats.misses)
    assert np.array_equal(got, want) and (got > 0).any()
    assert stats[:2] == alone and stats[0] > 0  # step 2's cells are step 1's: hits, as before
    asked = {1: 0, 2: 0, 3: 0, 9: 9, 10: 8}  # step of the row -> the stored step it is asked at
    assert stats[2] == len(set(asked.values()))
    known, misses = set(), 0  # the rule: a row misses if no earlier (set, step) asked its state
    for t in (1, 2, 3, 9, 10):  # the first set's steps, then the second's
        group = [(x, y, h, asked[t]) for x, y, h, tt in st.tolist() if tt == t]
        misses += sum(q not in known for q in group)  # rows asked twice within one step: both
        known |= set(group)
    assert stats[1] == misses and misses > len(known)  # the sample holds rows asked twice


def test_stored_sets_at_their_own_steps_count_as_one_query_per_step(split, split_renderer):
    """Each row's set stored at its own step (a scripted prediction), rows asked twice included:
    the answers, hits and misses of one query per step."""
    st = states_near_actors(split, (3, 4, 11), 20, seed=10)
    st = np.concatenate([st, st[::4]])
    per_row = np.stack([_stored(split, t) for t in st[:, 3]])
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        got = o.densities(1, st, actors=per_row)
        stats = (o.stats.hits, o.stats.misses, o.stats.render_calls)
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        for t in (3, 4, 11):
            rows = st[:, 3] == t
            assert np.array_equal(got[rows], o.densities(1, st[rows]))
        alone = (o.stats.hits, o.stats.misses, o.stats.render_calls)
    assert stats == alone and stats[:2] == (0, len(st))  # cold: every row a miss, rows asked twice too


def test_actor_sets_per_row_of_a_wrong_shape_or_a_bad_row_are_refused(split, split_renderer):
    st, per_row, _ = _window(split)
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        with pytest.raises(ValueError, match=rf"actors must be \(2, 3\) for every row or \({len(st)}, 2, 3\)"):
            o.densities(1, st, actors=per_row[1:])
        bad = per_row.copy()
        bad[7, 1, 0] = np.nan
        with pytest.raises(ValueError, match=r"actors of row 7: actors\[1\]\[0\]: x must be a finite number"):
            o.densities(1, st, actors=bad)
        assert o.stats.misses == 0  # nothing rendered
