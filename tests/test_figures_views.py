"""figures.views: Fig. "traj" and the plan animation from a real run, with views from any image
source (the oracle's public ``image``, or a renderer)."""

from __future__ import annotations

import pytest
from PIL import Image

from greedy_perspectives import figures as F
from greedy_perspectives.oracle import RewardOracle
from tests.figures_support import capture_figures, check_png, marker_lines, plan_of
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


def test_the_animation_frame_has_a_legend_robot_names_and_the_step_number(split):
    import numpy as np

    from greedy_perspectives.figures import views as V

    T = split.horizon
    poses = [np.column_stack([np.full(T, 3.0 + i), np.linspace(2, 20, T), np.full(T, 5.0), np.zeros(T)])
             for i in range(split.n_robots)]
    cams = [r.camera for r in split.robots]
    names = [r.name for r in split.robots]
    fig, ax, vaxes = V._animation_layout(len(poses), (200, 150), "t")
    V._label_views(vaxes, names)
    V._animation_key(fig, split, names)
    V._draw_frame(ax, split, poses, cams, 7)
    assert ax.get_title() == "step 7 of 0..14  (t = 2.1 s)"
    assert [a.get_title() for a in vaxes] == names
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[:len(split.actors) + len(names)] == [a.name for a in split.actors] + names
    assert {"actor start", "actor end", "robot now", "camera field of view"} <= set(labels)
    F.canvas.plt.close(fig)


def test_trajectory_views_shows_each_robots_own_view_at_each_time_and_marks_where_it_is(
        split_run, split, oracle, tmp_path, monkeypatch):
    import numpy as np

    from greedy_perspectives.figures import views as V

    figs = capture_figures(monkeypatch, V)
    poses, cams = plan_of(split_run, split)
    times, n = (2, 9), len(poses)
    F.trajectory_views(split, poses, cams, oracle, tmp_path / "t.png", times=times, size=(120, 90))
    plan_ax, cells = figs[0].axes[0], figs[0].axes[1:]
    assert len(cells) == n * len(times)
    shown = {}
    for j, t in enumerate(times):  # one column per time, one row per robot (cells added column by column)
        for i in range(n):
            a = cells[j * n + i]
            assert a.get_title() == (f"t = {t}" if i == 0 else "")
            shown[(i, t)] = np.asarray(a.get_images()[0].get_array())
            assert np.array_equal(shown[(i, t)], oracle.image(cams[i], poses[i][t], t, (120, 90))), (i, t)
    assert len({v.tobytes() for v in shown.values()}) == len(shown)  # every view differs: nothing repeated
    for j, t in enumerate(times):
        marks = marker_lines(plan_ax, V._MARKS[j])
        robots = {tuple(ln.get_xydata()[0]) for ln in marks[:n]}
        assert robots == {tuple(np.asarray(p)[t, :2]) for p in poses}, t


def test_write_frames_draws_each_frame_once_in_order_and_grabs_it_after():
    import matplotlib.pyplot as plt

    from greedy_perspectives.figures.canvas import write_frames

    events: list[tuple[str, object]] = []

    class Writer:  # matplotlib's manual-writer protocol: saving(fig, path, dpi), grab_frame()
        def saving(self, fig, path, dpi):
            import contextlib

            events.append(("saving", (path, dpi)))
            return contextlib.nullcontext()

        def grab_frame(self):
            events.append(("grab", None))

    fig = plt.figure()
    try:
        write_frames(fig, lambda t: events.append(("draw", t)), 3, Writer(), "out.gif", 80)
    finally:
        plt.close(fig)
    assert events == [("saving", ("out.gif", 80)), ("draw", 0), ("grab", None), ("draw", 1), ("grab", None),
                      ("draw", 2), ("grab", None)]
