"""figures.maps: bird's-eye maps are valid PNGs, show the height map, the actors' and robots' paths
they are given, and draw actors in the renderer's palette."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from PIL import Image

from greedy_perspectives import figures as F
from greedy_perspectives import paper
from greedy_perspectives.render.palette import ACTOR_RGB8
from tests.figures_support import check_png


def test_birdseye_still_writes_a_png_and_without_a_path_returns_the_figure(split, tmp_path):
    check_png(F.birdseye(split, path=tmp_path / "b.png"))
    fig = F.birdseye(split)
    assert isinstance(fig, Figure)
    F.canvas.plt.close(fig)


def test_scenario_maps_of_all_five_scenarios_is_a_valid_png(scenarios, tmp_path):
    w, h = check_png(F.scenario_maps([scenarios(s) for s in paper.SCENARIOS], tmp_path / "maps.png"))
    assert w > h  # a 3 x 2 grid


def test_actor_footprints_are_filled_with_the_palettes_colours(split, tmp_path):
    path = F.scenario_maps([split], tmp_path / "split.png")
    with Image.open(path) as im:
        px = np.asarray(im.convert("RGB")).reshape(-1, 3)
    for a in range(split.n_actors):  # opaque footprint patches: the exact 8-bit palette colour
        assert (px == ACTOR_RGB8[a]).all(axis=1).sum() > 20, a


def _plan_result(sc, planner="formation", start=None):
    """A synthetic plan on ``sc``: every robot on a straight line at the flight altitude."""
    from greedy_perspectives.planners import PlanResult, RobotPlan

    T = sc.horizon
    robots = tuple(RobotPlan(r.name, r.camera, poses=np.column_stack([np.linspace(2 + i, 20, T), np.full(T, 3.0 + i),
                                                                      np.full(T, 5.0), np.full(T, 7.17)]),
                             densities=np.zeros((T, 1), np.float32)) for i, r in enumerate(sc.robots))
    return PlanResult(sc.name, planner, start, "paper", robots, view_reward=np.ones(T), stationary_reward=0.0,
                      timings={}, cache={}, info={})


def _markers(ax):
    return [(ln.get_marker(), ln.get_label()) for ln in ax.get_lines() if ln.get_marker() not in ("None", None, "")]


def test_birdseye_explains_its_markers_outside_the_map_and_names_no_start_for_the_formation(split):
    fig = F.birdseye(split, _plan_result(split))
    ax = fig.axes[0]
    assert ax.get_title() == "split: formation"  # no "start None"
    leg = ax.get_legend()
    labels = [t.get_text() for t in leg.get_texts()]
    assert {"actor start", "actor end", "robot start", "robot heading, last step"} <= set(labels), labels
    fig.canvas.draw()
    box, axbox = leg.get_window_extent(), ax.get_window_extent()
    assert box.y1 <= axbox.y0, "the legend covers none of the map"
    F.canvas.plt.close(fig)
    fig = F.birdseye(split, _plan_result(split, "sequential", 3))
    assert fig.axes[0].get_title() == "split: sequential, start 3"
    F.canvas.plt.close(fig)


def test_actor_and_robot_markers_mean_the_same_in_every_map(split):
    from greedy_perspectives.figures import views as V

    result = _plan_result(split, "sequential", 0)
    poses = [r.poses for r in result.robots]
    cams = [r.camera for r in result.robots]
    fig_b = F.birdseye(split, result)
    fig_t, ax_t = F.canvas.plt.subplots()
    V._plan_panel(ax_t, split, poses, cams, [r.name for r in result.robots], (2, 9, 14), None)
    fig_a, ax_a, _ = V._animation_layout(len(poses), (200, 150), "t")
    V._draw_frame(ax_a, split, poses, cams, 7)
    for ax in (fig_b.axes[0], ax_t, ax_a):
        got = _markers(ax)
        starts = {tuple(ln.get_xydata()[0]) for ln in ax.get_lines() if ln.get_marker() == F.MARKERS["actor_start"]}
        ends = {tuple(ln.get_xydata()[0]) for ln in ax.get_lines() if ln.get_marker() == F.MARKERS["actor_end"]}
        assert starts == {tuple(a.trajectory[0, :2]) for a in split.actors}, (got, "circles are actor starts only")
        assert ends == {tuple(a.trajectory[-1, :2]) for a in split.actors}, (got, "squares are actor ends only")
    for f in (fig_b, fig_t, fig_a):
        F.canvas.plt.close(f)


def test_birdseye_shows_the_height_map_the_actors_and_every_robots_path(split):
    result = _plan_result(split, "sequential", 0)
    fig = F.birdseye(split, result)
    ax = fig.axes[0]
    (img,) = ax.get_images()
    hm = split.world.height_map
    assert np.array_equal(np.asarray(img.get_array()), hm.T)  # x to the right, y up (origin lower)
    g = split.world.grid_size
    assert img.get_extent() == [0, hm.shape[0] * g, 0, hm.shape[1] * g]
    paths = {ln.get_label(): ln.get_xydata() for ln in ax.get_lines()}
    for r in result.robots:
        assert np.array_equal(paths[r.name], r.poses[:, :2]), r.name
    for a in split.actors:
        assert np.array_equal(paths[a.name], a.trajectory[:, :2]), a.name
    # the heading arrow of the last step points along (-sin yaw, cos yaw)
    arrow = np.asarray(ax.patches[-1].get_xy())  # the last robot's arrow, in metres
    tip = arrow[np.argmax(arrow @ np.array([-np.sin(7.17), np.cos(7.17)]))]
    last = result.robots[-1].poses[-1]
    assert np.allclose(tip, last[:2] + 0.9 * np.array([-np.sin(7.17), np.cos(7.17)]), atol=1e-6)
    F.canvas.plt.close(fig)


def test_blocked_cells_are_one_hatched_patch_that_looks_like_one_patch_per_cell():
    import io

    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    from greedy_perspectives.figures.canvas import plt
    from greedy_perspectives.figures.maps import _blocked_patch

    blocked = np.zeros((6, 5), dtype=bool)
    blocked[1:3, 1] = blocked[4, 2:5] = blocked[0, 4] = True  # adjacent and lone cells

    def pixels(add) -> np.ndarray:
        fig = plt.figure(figsize=(3, 3))
        ax = fig.add_axes((0.1, 0.1, 0.8, 0.8))
        ax.set_xlim(0, 12)
        ax.set_ylim(0, 10)
        add(ax)
        buf = io.BytesIO()
        fig.savefig(buf, format="rgba", dpi=80)
        plt.close(fig)
        return np.frombuffer(buf.getvalue(), dtype=np.uint8)

    cells = [Rectangle((i * 2.0, j * 2.0), 2.0, 2.0) for i, j in zip(*np.nonzero(blocked))]
    per_cell = pixels(lambda ax: ax.add_collection(
        PatchCollection(cells, facecolor="none", edgecolor="#bbbbbb", hatch="////", lw=0)))
    one = pixels(lambda ax: ax.add_patch(_blocked_patch(blocked, 2.0)))
    assert len(_blocked_patch(blocked, 2.0).get_path().vertices) == 5 * int(blocked.sum())
    assert np.array_equal(per_cell, one) and (one != 255).any()  # the hatch is drawn, the same pixels
