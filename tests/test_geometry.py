"""World geometry (greedy_perspectives/geometry.py): actor meshes with closed-form face areas, map
cells, actor poses along trajectories, face numbering across actors, and the digest."""

from __future__ import annotations

import math

import numpy as np
import pytest

from greedy_perspectives.geometry import SceneGeometry, actor_mesh, map_cells
from greedy_perspectives.scenario import Actor, Box, Cylinder, World


def _world(height_map, horizon: int = 1) -> World:
    return World(height_map=np.asarray(height_map, dtype=np.float64), grid_size=1.0, flight_altitude=5.0,
                 time_step=0.3, horizon=horizon)


def _outward_and_closed(vertices: np.ndarray, centre: np.ndarray) -> None:
    """Every triangle's normal points away from ``centre`` (CCW seen from outside) and the
    area-weighted normals sum to zero (a closed surface)."""
    n = np.cross(vertices[:, 1] - vertices[:, 0], vertices[:, 2] - vertices[:, 0])  # 2 x area x unit normal
    out = (n * (vertices.mean(axis=1) - centre)).sum(axis=1)
    assert (out > 0).all()
    np.testing.assert_allclose(n.sum(axis=0), 0.0, atol=1e-12)


# ------------------------------------------------------------------------------------------------
# actor meshes
# ------------------------------------------------------------------------------------------------


def test_box_actor_has_12_faces_of_1_25_and_0_5_square_metres():
    mesh = actor_mesh(Box(1.0, 1.0, 2.5))
    assert mesh.n_faces == 12 and len(mesh.face_names) == 12
    sides = [i for i, nm in enumerate(mesh.face_names) if nm.startswith("side")]
    caps = [i for i, nm in enumerate(mesh.face_names) if nm.startswith(("top", "bottom"))]
    assert len(sides) == 8 and len(caps) == 4
    np.testing.assert_allclose(mesh.face_areas[sides], 1.25, rtol=1e-12)
    np.testing.assert_allclose(mesh.face_areas[caps], 0.5, rtol=1e-12)
    assert mesh.face_areas.sum() == pytest.approx(2 * 1 + 4 * 2.5)  # the box's surface


def test_box_faces_are_named_in_order_and_one_triangle_each():
    mesh = actor_mesh(Box(2.0, 1.0, 3.0))
    sides = ("top", "bottom", "side+x", "side-x", "side+y", "side-y")
    assert mesh.face_names == tuple(f"{s}.{k}" for s in sides for k in (0, 1))
    assert mesh.face_of_triangle.tolist() == list(range(12))
    assert mesh.vertices.shape == (12, 3, 3) and mesh.vertices.dtype == np.float64


def test_box_mesh_is_closed_wound_outward_and_bounded_by_its_corners():
    mesh = actor_mesh(Box(2.0, 1.0, 3.0))  # width along x, length along y, standing on z = 0
    _outward_and_closed(mesh.vertices, np.array([0.0, 0.0, 1.5]))
    lo, hi = mesh.corners.min(axis=0), mesh.corners.max(axis=0)
    assert lo.tolist() == [-1.0, -0.5, 0.0] and hi.tolist() == [1.0, 0.5, 3.0]
    assert len({tuple(c) for c in mesh.corners}) == 8


@pytest.mark.parametrize("sides,radius,height", [(3, 1.0, 2.0), (6, 0.5, 2.5), (13, 0.7, 1.8)])
def test_cylinder_with_n_sides_has_n_plus_2_faces_with_closed_form_areas(sides, radius, height):
    mesh = actor_mesh(Cylinder(radius, height, sides))
    assert mesh.n_faces == sides + 2
    side = 2 * radius * math.sin(math.pi / sides) * height
    cap = sides / 2 * radius ** 2 * math.sin(2 * math.pi / sides)
    np.testing.assert_allclose(mesh.face_areas[:sides], side, rtol=1e-12)
    names = mesh.face_names
    np.testing.assert_allclose(mesh.face_areas[names.index("cap.top")], cap, rtol=1e-12)
    np.testing.assert_allclose(mesh.face_areas[names.index("cap.bottom")], cap, rtol=1e-12)


def test_cylinder_mesh_is_closed_and_wound_outward():
    mesh = actor_mesh(Cylinder(0.7, 1.8, 7))
    assert mesh.face_names == tuple(f"side{k}" for k in range(7)) + ("cap.top", "cap.bottom")
    assert len(mesh.vertices) == 2 * 7 + 2 * (7 - 2)  # two triangles per side, a fan per cap
    _outward_and_closed(mesh.vertices, np.array([0.0, 0.0, 0.9]))


# ------------------------------------------------------------------------------------------------
# the map
# ------------------------------------------------------------------------------------------------


def test_map_cells_are_the_positive_cells_in_c_order_as_float32():
    hm = np.zeros((3, 4))
    hm[2, 1], hm[0, 3], hm[1, 0] = 2.5, 4.0, 1.0
    cells = map_cells(_world(hm))
    assert cells.dtype == np.float32
    assert cells.tolist() == [[0.0, 3.0, 4.0], [1.0, 0.0, 1.0], [2.0, 1.0, 2.5]]
    assert map_cells(_world(np.zeros((2, 2)))).shape == (0, 3)


# ------------------------------------------------------------------------------------------------
# the scene
# ------------------------------------------------------------------------------------------------


def _two_actors() -> SceneGeometry:
    box = Actor("a", Box(2.0, 1.0, 3.0), np.array([[5.0, 5.0, 0.0], [6.0, 4.0, math.pi / 2]]))
    cyl = Actor("c", Cylinder(0.5, 2.0, 5), np.array([[1.0, 2.0, 0.0], [1.0, 3.0, 0.0]]))
    hm = np.zeros((10, 10))
    hm[2, 3] = 3.0
    return SceneGeometry.build(_world(hm, horizon=2), [box, cyl])


def test_faces_are_numbered_actor_by_actor_with_prefixed_names_and_areas():
    geo = _two_actors()
    assert geo.n_faces == 12 + 7 and geo.n_actors == 2 and geo.horizon == 2
    assert geo.face_actor.tolist() == [0] * 12 + [1] * 7
    assert geo.face_names[0] == "a/top.0" and geo.face_names[12] == "c/side0" and geo.face_names[-1] == "c/cap.bottom"
    assert np.array_equal(geo.face_areas[:12], actor_mesh(Box(2.0, 1.0, 3.0)).face_areas)
    assert geo.triangle_face.tolist() == list(range(12)) + [12 + f for f in actor_mesh(Cylinder(0.5, 2.0, 5))
                                                            .face_of_triangle.tolist()]


def test_actor_is_moved_to_its_trajectory_point_and_turned_by_its_heading():
    geo = _two_actors()
    assert geo.actor_triangles.shape == (2, 12 + 16, 3, 3) and geo.actor_triangles.dtype == np.float32
    box0 = geo.actor_triangles[0, :12].reshape(-1, 3)
    assert box0.min(axis=0).tolist() == [4.0, 4.5, 0.0] and box0.max(axis=0).tolist() == [6.0, 5.5, 3.0]
    # at t = 1 the box stands at (6, 4) turned by pi/2: its 2 m width now lies along y
    box1 = geo.actor_triangles[1, :12].reshape(-1, 3)
    np.testing.assert_allclose(box1.min(axis=0), [5.5, 3.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(box1.max(axis=0), [6.5, 5.0, 3.0], atol=1e-6)
    np.testing.assert_allclose(geo.actor_corners[1, 0].min(axis=0), [5.5, 3.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(geo.actor_corners[1, 0].max(axis=0), [6.5, 5.0, 3.0], atol=1e-12)
    assert geo.actor_corners.shape == (2, 2, 8, 3)


def test_scene_arrays_are_read_only():
    geo = _two_actors()
    for arr in (geo.cells, geo.actor_triangles, geo.triangle_face, geo.actor_corners, geo.face_areas, geo.face_actor):
        with pytest.raises(ValueError):
            arr.flat[0] = 0


def test_digest_is_stable_and_changes_with_anything_drawn():
    a, b = _two_actors(), _two_actors()
    assert a.digest() == b.digest() and len(a.digest()) == 64
    hm = np.zeros((10, 10))
    hm[2, 3] = 3.5  # one cell 0.5 m taller
    box = Actor("a", Box(2.0, 1.0, 3.0), np.array([[5.0, 5.0, 0.0], [6.0, 4.0, math.pi / 2]]))
    cyl = Actor("c", Cylinder(0.5, 2.0, 5), np.array([[1.0, 2.0, 0.0], [1.0, 3.0, 0.0]]))
    taller = SceneGeometry.build(_world(hm, horizon=2), [box, cyl])
    moved = SceneGeometry.build(_world(np.where(hm > 0, 3.0, 0.0), horizon=2),
                                [box, Actor("c", cyl.shape, cyl.trajectory + [0.0, 0.001, 0.0])])
    assert len({a.digest(), taller.digest(), moved.digest()}) == 3


def test_paper_scenario_geometry_has_twelve_faces_per_box_actor_and_one_row_per_map_cell(paper_scenario):
    geo = SceneGeometry.from_scenario(paper_scenario)
    assert all(isinstance(a.shape, Box) for a in paper_scenario.actors)
    assert geo.n_faces == 12 * len(paper_scenario.actors)
    assert geo.actor_triangles.shape[:2] == (paper_scenario.horizon, 12 * len(paper_scenario.actors))
    assert len(geo.cells) == int((paper_scenario.world.height_map > 0).sum())
