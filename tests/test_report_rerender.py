"""report.rerender: the report's only rendering, through the oracle's public interface, checked
against a plain face-ID render and against the run files."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from greedy_perspectives import paper
from greedy_perspectives.report.claims import VIEW_FRACTION
from greedy_perspectives.report.data import plan_inputs
from greedy_perspectives.report.rerender import (
    PLAIN,
    Rerenderer,
    _traj_verdict,
    rescore_own_cameras,
    split_views,
    view_fractions,
)
from tests.report_support import split_sequential_0


@pytest.fixture(scope="module")
def rr():
    r = Rerenderer()
    yield r
    r.close()


@pytest.fixture(scope="module")
def split_run(tmp_path_factory):
    return split_sequential_0(tmp_path_factory)


@pytest.mark.gl
@pytest.mark.slow
def test_view_fractions_are_the_actor_pixels_of_a_plain_face_id_render(split, split_run, rr, split_renderer):
    oracle = rr.oracle(split)
    poses, cams, _ = plan_inputs(split_run, split)
    seen = 0
    for P, cam in zip(poses, cams):
        for t in paper.TRAJ_TIMES:
            ids = split_renderer.ids(cam, P[t], t)
            vis = ids[ids > 0] - 1
            expected = [float(c) / ids.size for c in np.bincount(oracle.face_actor[vis], minlength=split.n_actors)]
            got = view_fractions(oracle, cam, P[t], t, split.n_actors)
            assert got == expected  # exact: the counts come back from the float32 densities
            seen += sum(f > 0 for f in got)
    assert seen >= len(poses) * len(paper.TRAJ_TIMES)  # the plan looks at the actors


def test_view_fractions_refuse_renders_too_large_for_exact_counts(split, rr):
    big = replace(split.robots[0].camera, render_scale=1.0)  # 4000 x 3000 px
    with pytest.raises(ValueError, match="4000x3000 px render is too large"):
        view_fractions(rr.oracle(split), big, np.array([15.0, 15.0, 5.0, 0.0]), 0, split.n_actors)


def test_traj_verdict_pairs_at_the_middle_time_and_all_together_at_the_ends():
    views = {(i, t): [0, 1] for i in range(4) for t in (2, 14)}
    views |= {(0, 9): [0], (1, 9): [0], (2, 9): [1], (3, 9): [1]}
    ok, desc, parts = _traj_verdict(views, 4, 2, (2, 9, 14))
    assert ok and parts == [True, True, True]
    assert desc == ["t=2: 4/4 view both actors", "t=9: 4/4 view one actor (robots per actor: 2, 2)",
                    "t=14: 4/4 view both actors"]
    views[(3, 9)] = [0]
    assert _traj_verdict(views, 4, 2, (2, 9, 14))[2] == [True, False, True]
    del views[(1, 14)]
    ok, desc, parts = _traj_verdict(views, 4, 2, (2, 9, 14))
    assert not ok and desc[2] == "t=14: beyond the horizon"


@pytest.mark.gl
@pytest.mark.slow
def test_split_views_of_a_run_list_the_actors_above_the_view_fraction(split, split_run, rr):
    tv = split_views(split_run, split, rr.oracle(split))
    assert sorted(tv["fractions"]) == [(i, t) for i in range(split.n_robots) for t in paper.TRAJ_TIMES]
    for k, fr in tv["fractions"].items():
        assert tv["views"][k] == [a for a, f in enumerate(fr) if f >= VIEW_FRACTION]
    assert tv["summary"].startswith("t=2: ") and len(tv["parts"]) == 3
    assert tv["verdict"] == all(tv["parts"]) and (tv["start"], tv["compat"]) == (0, "paper")


@pytest.mark.gl
@pytest.mark.slow
def test_rescoring_a_paper_mode_run_with_its_own_cameras_gives_its_recorded_reward(split, split_run, rr):
    [score] = rescore_own_cameras([split_run], split, rr.oracle(split))
    assert score == pytest.approx(split_run["per_robot_view_reward"], rel=1e-12)


@pytest.mark.gl
def test_rerenderer_keeps_one_memory_oracle_per_scenario_and_plain_views(split):
    r = Rerenderer()
    try:
        o = r.oracle(split)
        assert r.oracle(split) is o and o.cache_dir is None and r.gl_info is None
        cam, pose = split.robots[0].camera, split.start_poses(0)[0]
        img = r.views(split).image(cam, pose, 3, size=(80, 60))
        assert img.shape == (60, 80, 3) and img.dtype == np.uint8
        assert np.array_equal(img, o.image(cam, pose, 3, size=(80, 60), inside=PLAIN))
        assert set(r.gl_info) >= {"backend", "renderer"}
    finally:
        r.close()
        r.close()  # idempotent
    assert r.oracles == {}
