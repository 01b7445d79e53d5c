"""figures.views: Fig. "traj" and the plan animation from a real run, with views from any image
source (the oracle's public ``image``, or a renderer)."""

from __future__ import annotations

import pytest
from PIL import Image

from greedy_perspectives import figures as F
from greedy_perspectives.oracle import RewardOracle
from tests.figures_support import check_png, plan_of
from tests.report_support import split_sequential_0

pytestmark = [pytest.mark.slow, pytest.mark.gl]


@pytest.fixture(scope="module")
def split_run(tmp_path_factory):
    return split_sequential_0(tmp_path_factory)


@pytest.fixture(scope="module")
def oracle(split):
    o = RewardOracle(split, cache_dir=False)
    yield o
    o.close()


def test_trajectory_views_renders_a_robots_by_times_grid_png(split_run, split, oracle, tmp_path):
    poses, cams = plan_of(split_run, split)
    caps = {(0, 2): "actor0 1.0% · actor1 2.0%"}
    w, h = check_png(F.trajectory_views(split, poses, cams, oracle, tmp_path / "traj.png", times=(2, 9, 14),
                                        captions=caps))
    assert w > h


def test_plan_animation_writes_a_small_gif_with_one_frame_per_step(split_run, split, split_renderer, tmp_path):
    poses, cams = plan_of(split_run, split)
    path = F.plan_animation(split, poses, cams, split_renderer, tmp_path / "plan.gif", fps=8)
    assert path.stat().st_size < 3_000_000
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.n_frames == split.horizon
        w, h = im.size
        assert 300 <= w <= 2000 and 200 <= h <= 1200
        assert abs(im.info.get("duration", 0) - 125) <= 10  # 8 fps (GIF stores centiseconds)
