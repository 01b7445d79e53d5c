"""The world sources with exact expected values on tiny inputs: resampling, occupancy classes,
image orientation, mesh rasterising, tracks resampling and theta, the crowd model, start draws,
and the atomic writer. Issue "Your own world"."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from PIL import Image

from greedy_perspectives.errors import ScenarioError
from greedy_perspectives.worlds import build, crowd, generate, heightmap, mesh, occupancy, tracks
from greedy_perspectives.worlds.grid import HeightGrid, resample_max, walkable
from greedy_perspectives.worlds.writer import write_scenario


def test_resample_max_keeps_every_obstacle():
    src = np.zeros((10, 10))
    src[3, 7] = 2.0  # a 0.1 m pixel at x in [0.3, 0.4), y in [0.7, 0.8)
    out = resample_max(src, 0.1, 0.25)  # 1 m -> 4 cells of 0.25 m; cell 1 spans [0.25, 0.5)
    assert out.shape == (4, 4)
    assert np.argwhere(out).tolist() == [[1, 2], [1, 3]]  # y in [0.7, 0.8) straddles cells 2 and 3
    assert resample_max(src, 0.1, 1.0).tolist() == [[2.0]]
    assert resample_max(src, 0.05, 0.1).shape == (5, 5)  # 0.5 m of source: 5 cells


def test_occupancy_classes_follow_map_server():
    px = np.array([[0, 100, 205, 254]], dtype=np.float64)
    # p = (255 - v) / 255 = 1, 0.61, 0.196, 0.004: occupied, unknown, unknown (not < 0.196), free
    got = occupancy.classify(px, negate=False, occupied_thresh=0.65, free_thresh=0.196).tolist()
    assert got == [[occupancy.OCCUPIED, occupancy.UNKNOWN, occupancy.UNKNOWN, occupancy.FREE]]
    neg = occupancy.classify(px, negate=True, occupied_thresh=0.65, free_thresh=0.196).tolist()
    assert neg == [[occupancy.FREE, occupancy.UNKNOWN, occupancy.OCCUPIED, occupancy.OCCUPIED]]
    raw = occupancy.classify(np.array([[0.0, 50, 100, 255]]), negate=False, occupied_thresh=0.65, free_thresh=0.196,
                             mode="raw").tolist()
    assert raw == [[occupancy.FREE, occupancy.UNKNOWN, occupancy.OCCUPIED, occupancy.UNKNOWN]]


def test_occupancy_image_row_zero_is_the_top_and_origin_is_kept(tmp_path):
    img = np.full((4, 6), 254, dtype=np.uint8)
    img[0, 1] = 0  # top row, second column: x in [1, 2), y in [3, 4) of a 6 x 4 m map
    img[3, 5] = 205  # bottom-right: unknown
    Image.fromarray(img, mode="L").save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 1.0\norigin: [-3.5, 2.0, 0.0]\n")
    g = occupancy.load_occupancy(tmp_path / "m.yaml", 1.0, obstacle_height=6.0)
    assert g.shape == (6, 4) and g.origin == (-3.5, 2.0)
    assert {tuple(c): g.heights[tuple(c)] for c in np.argwhere(g.heights)} == {(1, 3): 6.0, (5, 0): 6.0}
    free = occupancy.load_occupancy(tmp_path / "m.yaml", 2.0, unknown="free")
    assert free.shape == (3, 2) and np.argwhere(free.heights).tolist() == [[0, 1]]


def test_grayscale_image_heights_by_level_and_bit_depth(tmp_path):
    a = np.zeros((2, 3), dtype=np.uint16)
    a[1, 2] = 65535  # bottom row, last column: cell (2, 0)
    a[0, 0] = 32768
    Image.fromarray(a).save(tmp_path / "h.png")
    g = heightmap.load_heightmap(tmp_path / "h.png", 1.0, max_height=10.0)
    assert g.heights.shape == (3, 2)
    assert g.heights[2, 0] == 10.0 and g.heights[0, 1] == pytest.approx(32768 / 65535 * 10.0)
    g = heightmap.load_heightmap(tmp_path / "h.png", 1.0, metres_per_level=0.001)
    assert g.heights[2, 0] == pytest.approx(65.535)
    np.save(tmp_path / "h.npy", np.arange(6.0).reshape(3, 2))
    assert heightmap.load_heightmap(tmp_path / "h.npy", 1.0).heights.tolist() == [[0, 1], [2, 3], [4, 5]]
    with pytest.raises(ScenarioError, match="exactly one of --max-height M or --metres-per-level"):
        heightmap.load_heightmap(tmp_path / "h.png", 1.0)


def test_mesh_box_and_thin_wall_rasterise_to_their_heights(tmp_path):
    box = trimesh.creation.box(extents=(2.0, 1.0, 3.0))  # centred: x in [-1, 1], y in [-0.5, 0.5], z in [-1.5, 1.5]
    ground = trimesh.Trimesh(vertices=[[-3, -2, -1.5], [3, -2, -1.5], [3, 2, -1.5], [-3, 2, -1.5]],
                             faces=[[0, 1, 2], [0, 2, 3]])
    trimesh.util.concatenate([box, ground]).export(tmp_path / "site.stl")
    g = mesh.load_mesh(tmp_path / "site.stl", 1.0, samples=1)
    assert g.shape == (6, 4) and g.origin == (-3.0, -2.0)
    # cells 2, 3 along x (x in [-1, 1]) and 1, 2 along y (y in [-1, 1]): centres -0.5/0.5 hit only
    # the box's top for y in [-0.5, 0.5]: cells y = 1 (centre -0.5) and y = 2 (centre 0.5) edges
    assert g.heights[2:4, 1:3].tolist() == [[3.0, 3.0], [3.0, 3.0]]
    assert g.heights.sum() == 12.0
    wall = trimesh.Trimesh(vertices=[[0, 0, 0], [0, 5, 0], [0, 5, 4], [0, 0, 4], [3, 0, 0], [3, 5, 0]],
                           faces=[[0, 1, 2], [0, 2, 3], [0, 4, 5], [0, 5, 1]])
    wall.export(tmp_path / "wall.ply")
    w = mesh.load_mesh(tmp_path / "wall.ply", 1.0)
    assert w.shape == (3, 5) and sorted(map(tuple, np.argwhere(w.heights == 4.0))) == [(0, 0), (0, 4)]


def test_mesh_y_up_is_turned_z_up(tmp_path):
    box = trimesh.creation.box(extents=(2.0, 3.0, 1.0))  # y is up: 3 m tall
    box.apply_translation((1.0, 1.5, 0.5))
    box.export(tmp_path / "b.glb")
    g = mesh.load_mesh(tmp_path / "b.glb", 1.0, up="y")
    assert g.shape == (2, 1) and g.heights.tolist() == [[3.0], [3.0]]


def test_tracks_frames_fps_resampling_and_theta_from_motion(tmp_path):
    f = tmp_path / "obsmat.txt"  # ETH style: no header, whitespace, frame then id
    f.write_text("0 4 0.0 9 0.0\n10 4 1.0 9 0.0\n20 4 1.0 9 1.0\n0 5 3.0 9 3.0\n20 5 3.0 9 3.0\n")
    tr = tracks.read_tracks(f, columns={"frame": "0", "id": "1", "x": "2", "y": "4"}, fps=10.0)
    assert [t.name for t in tr] == ["4", "5"] and tr[0].t.tolist() == [0.0, 1.0, 2.0]
    (name, a), (_, b) = tracks.resample(tr, 0.5, origin=(0.0, -1.0))
    assert name == "4" and a.shape == (5, 3)
    assert a[:, :2].tolist() == [[0, 1], [0.5, 1], [1, 1], [1, 1.5], [1, 2]]
    assert a[:, 2].tolist() == [0.0, 0.0, math.pi / 2, math.pi / 2, math.pi / 2]  # last step keeps the one before
    assert b[:, 2].tolist() == [0.0] * 5  # never moves: 0
    assert tracks.theta_from_motion(np.array([[0, 0], [0, 0], [0, 1.0], [0, 1.0]])).tolist() == [math.pi / 2] * 4


def test_tracks_with_theta_are_interpolated_unwrapped(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("id,t,x,y,theta\na,0,0,0,3.0\na,1,1,0,-3.0\n")
    (_, a), = tracks.resample(tracks.read_tracks(f), 0.5)
    assert a[1, 2] == pytest.approx((3.0 + (2 * math.pi - 3.0)) / 2)  # through pi, not through 0


def test_crowd_is_deterministic_and_never_enters_obstacles():
    h = generate.make_heights("forest", 20, 20, seed=5)
    a = crowd.simulate_crowd(h, 1.0, 6, seed=2, time_step=0.3, horizon=30)
    b = crowd.simulate_crowd(h, 1.0, 6, seed=2, time_step=0.3, horizon=30)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    xy = np.stack([t[:, :2] for t in a])
    cells = np.floor(xy).astype(int)
    assert walkable(h)[cells[..., 0], cells[..., 1]].all()
    step = np.hypot(*np.diff(xy, axis=1).transpose(2, 0, 1))
    assert step.max() <= 1.3 * 1.3 * 0.3 + 1e-9  # capped speed
    assert np.hypot(*(xy[:, -1] - xy[:, 0]).T).min() > 1.0  # everyone walks somewhere


def test_crowd_that_does_not_fit_is_an_error():
    h = np.full((5, 5), 7.0)
    h[1:3, 1:3] = 0.0
    with pytest.raises(crowd.CrowdError, match="a crowd of 5 cannot be placed: the largest walkable area has 4 cells"):
        crowd.simulate_crowd(h, 1.0, 5, seed=0, time_step=0.3, horizon=3)


def test_distance_field_does_not_cut_corners():
    walk = np.ones((3, 3), dtype=bool)
    walk[1, 0] = False  # (0, 0) -> (1, 1) diagonal passes the blocked (1, 0)
    d = crowd.distance_field(walk, (0, 0))
    assert d[1, 1] == 2.0 and d[2, 0] == 4.0 and d[2, 2] == pytest.approx(2 + math.sqrt(2))


def test_starts_are_distinct_free_cells_with_exact_headings():
    h = np.zeros((4, 3))
    h[0, :] = 5.0  # blocked
    g = HeightGrid(h, 2.0, source="m")
    configs = build.draw_starts(g, 5.0, 9, 10, seed=1)
    assert len(configs) == 10
    for c in configs:
        cells = np.floor(c[:, :2] / 2.0).astype(int)
        assert len({tuple(x) for x in cells}) == 9 and (cells[:, 0] >= 1).all()
        k = np.trunc(c[:, 3] / (2 * math.pi / 8)).astype(int)
        assert np.allclose(c[:, 3], k * 2 * math.pi / 8, atol=1e-4) and (c[:, 2] == 5.0).all()
    with pytest.raises(ScenarioError, match="--robots 10 is more than the 9 free cells"):
        build.draw_starts(g, 5.0, 10, 1, seed=1)


def test_writer_leaves_nothing_when_the_scenario_does_not_load(tmp_path):
    g = HeightGrid(np.zeros((3, 3)), 1.0, source="m")
    with pytest.raises(ScenarioError, match="the written scenario does not load"):
        write_scenario(tmp_path / "out", g, "name: x\nworld: {}\n", "x,y,z,theta\n", 8)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", sorted(generate.KINDS))
def test_generated_maps_are_deterministic_and_of_their_kind(kind):
    a, b = generate.make_heights(kind, 30, 20, 9), generate.make_heights(kind, 30, 20, 9)
    assert a.shape == (30, 20) and np.array_equal(a, b)
    assert not np.array_equal(a, generate.make_heights(kind, 30, 20, 10))
    assert (a >= 5.0).any() == (kind != "open")
    assert len(crowd.largest_area(walkable(a))) >= 0.4 * a.size
