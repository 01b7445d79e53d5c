"""The headless renderer (greedy_perspectives/render/renderer.py): exact agreement of the planning
path with the full-frame reference on the paper scenarios, geometric truths on small synthetic
scenes, memory, and lifetime.

Issue "Headless renderer and cached reward oracle". Everything here renders for real (EGL, Mesa
llvmpipe). The paper scenarios' renderers are the session's (``renderers``, ``paper_renderer``,
``split_renderer`` of conftest.py, GL-checked after each test); synthetic scenes get their own
(``make_renderer``, closed with ``with``: one context is cheap, about 15 ms). Several live
renderers in one thread must not disturb each other (``test_two_live_renderers_do_not_disturb_each_other``).
Mesh construction and face areas are in test_geometry.py, the culling maths in test_culling.py.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from greedy_perspectives.camera import state_poses
from greedy_perspectives.geometry import SceneGeometry
from greedy_perspectives.render import Renderer
from greedy_perspectives.scenario import Actor, Box, Camera, Cylinder, World

pytestmark = pytest.mark.gl

#: Seed offsets of the paper scenarios' random views (the order these tests were written in).
SEED_INDEX = {"split": 0, "merge": 1, "corridor": 2, "forest": 3, "large": 4}

#: The paper scenarios for the ``paper_scenario`` fixture: the exactness checks on scenarios
#: other than Split take 4 to 9 s each (the full-frame reference path), so they are ``slow``
#: and the quick loop checks Split only.
PAPER = [name if name == "split" else pytest.param(name, marks=pytest.mark.slow) for name in SEED_INDEX]
on_paper_scenarios = pytest.mark.parametrize("paper_scenario", PAPER, indirect=True)

#: A full-resolution camera with the paper camera's focal-to-size ratio (2500 / 4000 = 500 / 800).
SMALL = Camera(focal=500.0, width=800, height=600, tilt=math.pi / 2, render_scale=1.0)

# ------------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------------


def make_world(height_map, horizon: int = 1, flight_altitude: float = 5.0) -> World:
    return World(height_map=np.asarray(height_map, dtype=np.float64), grid_size=1.0,
                 flight_altitude=flight_altitude, time_step=0.3, horizon=horizon)


def box_actor(name: str, poses, width=1.0, length=1.0, height=2.5) -> Actor:
    return Actor(name=name, shape=Box(width, length, height),
                 trajectory=np.asarray(poses, dtype=np.float64).reshape(-1, 3))


def geometry(height_map, actors, horizon: int = 1) -> SceneGeometry:
    return SceneGeometry.build(make_world(height_map, horizon), actors)


def cameras_of(sc) -> list[Camera]:
    """The distinct cameras of a scenario's robots, in robot order."""
    return list(dict.fromkeys(r.camera for r in sc.robots))


def sample_states(sc, t: int, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` states (x, y, heading): half uniform over the map, half within 6 cells of an actor at
    step ``t`` (uniform states see an actor only about 10 % of the time)."""
    nx, ny = sc.world.shape
    k = sc.motion.headings
    half = n // 2
    uniform = np.stack([rng.integers(0, nx, half), rng.integers(0, ny, half), rng.integers(0, k, half)], axis=1)
    centres = np.array([a.trajectory[t, :2] for a in sc.actors])
    c = centres[rng.integers(0, len(centres), n - half)]
    xy = np.floor(c + rng.uniform(-6, 6, (n - half, 2))).astype(np.int64)
    xy[:, 0] = np.clip(xy[:, 0], 0, nx - 1)
    xy[:, 1] = np.clip(xy[:, 1], 0, ny - 1)
    near = np.concatenate([xy, rng.integers(0, k, (n - half, 1))], axis=1)
    return np.concatenate([uniform, near])


STATES_PER_STEP = 80  # x 3 time steps (first, middle, last) = 240 states per camera


_STATE_CASES: dict[str, list] = {}


def paper_cases(sc, renderer: Renderer) -> list:
    """``[(camera, t, poses, reference counts)]`` for paper scenario ``sc``, computed once per
    session with ``renderer`` (the reference path does not depend on its reduction or occlusion test)."""
    name = sc.name
    if name not in _STATE_CASES:
        rng = np.random.default_rng(20240 + SEED_INDEX[name])
        cases = []
        for cam in cameras_of(sc):
            for t in sorted({0, sc.horizon // 2, sc.horizon - 1}):
                poses = state_poses(sc.world, sc.motion.headings, sample_states(sc, t, STATES_PER_STEP, rng))
                cases.append((cam, t, poses, renderer.counts(cam, poses, t, reference=True)))
        _STATE_CASES[name] = cases
    return _STATE_CASES[name]


def assert_cases_equal(renderer: Renderer, cases) -> None:
    for cam, t, poses, ref in cases:
        got = renderer.counts(cam, poses, t)
        bad = np.flatnonzero((got != ref).any(axis=1))
        assert not len(bad), (f"tilt {cam.tilt}, t {t}: {len(bad)} of {len(poses)} views differ, first pose "
                              f"{poses[bad[0]]}: {got[bad[0]]} vs reference {ref[bad[0]]}")


# ------------------------------------------------------------------------------------------------
# the planning path equals the full-frame reference, exactly, on the paper scenarios
# ------------------------------------------------------------------------------------------------


@on_paper_scenarios
def test_planning_path_counts_equal_reference_on_random_states_of_paper_scenario(paper_scenario, paper_renderer):
    sc, r = paper_scenario, paper_renderer
    assert sorted({c.tilt for c in cameras_of(sc)}) == [1.2, 1.4]  # both shipped tilts are exercised
    cases = paper_cases(sc, r)
    per_camera: dict[Camera, int] = {}
    for cam, _t, poses, _ref in cases:
        per_camera[cam] = per_camera.get(cam, 0) + len(poses)
    assert len(per_camera) == 2 and min(per_camera.values()) >= 200
    # the comparison is not vacuous: many views see actor pixels
    seeing = sum(int((ref.sum(axis=1) > 0).sum()) for *_, ref in cases)
    assert seeing >= 60, f"only {seeing} views see an actor"
    assert_cases_equal(r, cases)


def test_a_view_counts_the_same_in_any_batch_including_past_the_view_tables_rows(split, split_renderer):
    # Every state of Split's step 9 (7,200 views) in one call, which the renderer cuts at the
    # view table's 4,096 rows (``_ViewTable.ROWS``), against the same views in calls of 1,000 made
    # in reverse order: each view then sits in another row of the table and beside other views.
    # Views past row 4,096 of the one call are also checked against the full-frame reference.
    from greedy_perspectives.render.targets import _ViewTable

    sc, r, t = split, split_renderer, 9
    nx, ny = sc.world.shape
    states = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(sc.motion.headings), indexing="ij"),
                      axis=-1).reshape(-1, 3)
    poses = state_poses(sc.world, sc.motion.headings, states)
    assert len(poses) > _ViewTable.ROWS
    cam = cameras_of(sc)[0]
    whole = r.counts(cam, poses, t)
    starts = list(range(0, len(poses), 1000))[::-1]
    parts = {s: r.counts(cam, poses[s:s + 1000], t) for s in starts}
    assert np.array_equal(np.concatenate([parts[s] for s in sorted(parts)]), whole)
    late = _ViewTable.ROWS + np.flatnonzero(whole[_ViewTable.ROWS:].sum(axis=1) > 0)
    assert len(late) >= 100, f"only {len(late)} views past row {_ViewTable.ROWS} see an actor"
    pick = late[:: max(1, len(late) // 40)]
    assert np.array_equal(whole[pick], r.counts(cam, poses[pick], t, reference=True))


@pytest.mark.parametrize(("alignment", "stride"), [(16, 112), (64, 128), (256, 256), (1, 112)])
def test_view_table_rows_start_at_multiples_of_the_uniform_buffer_offset_alignment(alignment, stride, split_renderer):
    # 16 is llvmpipe's alignment, 256 that of many GPUs, where a row of 112 bytes would make every
    # second bind_to_uniform_block offset invalid (GL_INVALID_VALUE).
    from greedy_perspectives.render.targets import _ViewTable

    assert _ViewTable.row_stride(alignment) == stride
    table = split_renderer.table
    here = int(split_renderer.ctx.info["GL_UNIFORM_BUFFER_OFFSET_ALIGNMENT"])
    assert table.stride % here == 0 and table.stride >= _ViewTable.BLOCK


@on_paper_scenarios
def test_counts_without_occlusion_pretest_equal_reference(paper_scenario, renderers):
    r = renderers(paper_scenario.name, occlusion_test=False)
    assert_cases_equal(r, paper_cases(paper_scenario, r))


@pytest.mark.parametrize("name", ["split", pytest.param("forest", marks=pytest.mark.slow)])
def test_compute_shader_reduction_counts_equal_reference(name, scenarios, renderers):
    r = renderers(name, reduction="compute")
    assert_cases_equal(r, paper_cases(scenarios(name), r))


def continuous_poses(sc, t: int, rng: np.random.Generator) -> np.ndarray:
    """Random poses (x, y in the map, z in [3, 8] m, any yaw), poses within 0.5 m of the map edge
    (inside and just outside), and poses well inside tall map cells."""
    nx, ny = sc.world.shape
    g = sc.world.grid_size
    n_free, n_edge = 60, 24
    free = np.stack([rng.uniform(0, nx * g, n_free), rng.uniform(0, ny * g, n_free),
                     rng.uniform(3, 8, n_free), rng.uniform(0, 2 * math.pi, n_free)], axis=1)
    edge = np.stack([rng.uniform(0, nx * g, n_edge), rng.uniform(0, ny * g, n_edge),
                     rng.uniform(3, 8, n_edge), rng.uniform(0, 2 * math.pi, n_edge)], axis=1)
    side = rng.integers(0, 4, n_edge)
    off = rng.uniform(-0.5, 0.5, n_edge)
    edge[side == 0, 0] = off[side == 0]
    edge[side == 1, 0] = nx * g + off[side == 1]
    edge[side == 2, 1] = off[side == 2]
    edge[side == 3, 1] = ny * g + off[side == 3]
    # inside obstacles: cells at least 3.5 m tall that no actor footprint touches, the eye at least
    # NEAR_ZONE from every face of its cell
    hm = sc.world.height_map
    corners = SceneGeometry.from_scenario(sc).actor_corners[t]  # (A, 8, 3)
    lo, hi = corners[..., :2].min(axis=1) - 0.5, corners[..., :2].max(axis=1) + 0.5
    cand = []
    for i, j in zip(*np.nonzero(hm >= 3.5)):
        touches = ((lo[:, 0] < (i + 1) * g) & (hi[:, 0] > i * g) & (lo[:, 1] < (j + 1) * g) & (hi[:, 1] > j * g)).any()
        if not touches:
            cand.append((i, j))
    cand = np.array(cand)
    pick = cand[rng.integers(0, len(cand), 24)]
    tops = hm[pick[:, 0], pick[:, 1]]
    inside = np.stack([(pick[:, 0] + rng.uniform(0.2, 0.8, len(pick))) * g,
                       (pick[:, 1] + rng.uniform(0.2, 0.8, len(pick))) * g,
                       rng.uniform(3.0, np.minimum(8.0, tops - 0.2)),
                       rng.uniform(0, 2 * math.pi, len(pick))], axis=1)
    return np.concatenate([free, edge, inside])


#: The near plane (0.1 m) clips surfaces closer than its corners, 0.1 sqrt(1 + 0.8^2 + 0.6^2) =
#: 0.141 m from the eye for the paper's camera: eyes closer than this to a map face are tested on
#: their own (``test_*_near_plane*`` below); the random-pose comparison keeps 0.2 m away.
NEAR_ZONE = 0.2


def map_surface_distance(world: World, eyes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(distance to the nearest map-box surface, inside some map box)`` of each eye ``(n, 3)``."""
    g = world.grid_size
    i, j = np.nonzero(world.height_map > 0)
    lo = np.stack([i * g, j * g, np.zeros(len(i))], axis=1)
    hi = np.stack([(i + 1) * g, (j + 1) * g, world.height_map[i, j]], axis=1)
    e = eyes[:, None, :]
    outside = np.linalg.norm(np.maximum(np.maximum(lo - e, e - hi), 0.0), axis=-1)  # (n, C)
    inner = np.minimum(e - lo, hi - e).min(axis=-1)  # > 0 only inside
    inside = inner > 0
    dist = np.where(inside, inner, outside)
    return dist.min(axis=1), inside.any(axis=1)


@on_paper_scenarios
def test_continuous_poses_match_reference_and_camera_inside_obstacle_sees_nothing(paper_scenario, paper_renderer):
    sc, r = paper_scenario, paper_renderer
    rng = np.random.default_rng(777 + SEED_INDEX[sc.name])
    seeing = compared = n_inside = 0
    for cam in cameras_of(sc):
        for t in (0, sc.horizon - 1):
            poses = continuous_poses(sc, t, rng)
            dist, inside = map_surface_distance(sc.world, poses[:, :3])
            poses = poses[dist >= NEAR_ZONE]
            inside = inside[dist >= NEAR_ZONE]
            ref = r.counts(cam, poses, t, reference=True)
            got = r.counts(cam, poses, t)
            bad = np.flatnonzero((got != ref).any(axis=1))
            assert not len(bad), f"tilt {cam.tilt}, t {t}: pose {poses[bad[0]]}: {got[bad[0]]} vs {ref[bad[0]]}"
            assert not ref[inside].any(), f"a camera inside an obstacle saw {ref[inside].sum()} px"
            seeing += int((ref[~inside].sum(axis=1) > 0).sum())
            compared += len(poses)
            n_inside += int(inside.sum())
    assert compared >= 250 and n_inside >= 40
    assert seeing >= 10  # the outside poses are not all blind


# Eyes closer to a map face than the near plane. A wall of cells x in [8, 11), y in [7, 8), 6 m tall.
NEAR_WALL = np.zeros((20, 20))
NEAR_WALL[8:11, 7] = 6.0
PAPER_CAMERA_H = Camera(2500.0, 4000, 3000, math.pi / 2)  # looking along +y at yaw 0


def _near_wall_counts(make_renderer, actor: Actor, pose) -> dict[str, int]:
    geo = geometry(NEAR_WALL, [actor])
    p = np.array([pose], dtype=np.float64)
    with make_renderer(geo) as r:
        out = {"reference": int(r.counts(PAPER_CAMERA_H, p, 0, reference=True).sum()),
               "planning": int(r.counts(PAPER_CAMERA_H, p, 0).sum())}
    with make_renderer(geo, occlusion_test=False) as r:
        out["planning without pre-test"] = int(r.counts(PAPER_CAMERA_H, p, 0).sum())
    return out


def test_planning_path_does_not_see_through_a_wall_closer_than_the_near_plane(make_renderer):
    # The eye is 5 cm in front of the wall's -y face, looking at it; a 12 m long actor (x in
    # [11.5, 12.5], y in [2, 14]) stands beside and behind the wall. The parts of it inside the
    # field of view (offset / depth <= 0.8: y > 9.4) lie behind the 1 m thick wall: the segment
    # from the eye enters it at y = 7 with x < 9.6 and leaves it at y = 8 with x < 10.8, inside
    # x in [8, 11). The full-frame reference sees nothing (the wall's far face, 1.05 m away, hides
    # it); the planning path must agree, with or without the occlusion pre-test. (Part of the
    # actor is behind the eye, so the pre-test cannot prove it hidden and the view is drawn.)
    long_actor = Actor("a", Box(1.0, 12.0, 2.5), np.array([[12.0, 8.0, 0.0]]))
    got = _near_wall_counts(make_renderer, long_actor, [9.5, 6.95, 2.0, 0.0])
    assert got == {"reference": 0, "planning": 0, "planning without pre-test": 0}, got
    # 0.3 m from the wall (beyond the near plane's reach) all three already agree
    far = _near_wall_counts(make_renderer, long_actor, [9.5, 6.7, 2.0, 0.0])
    assert far == {"reference": 0, "planning": 0, "planning without pre-test": 0}, far


def test_camera_inside_an_obstacle_closer_to_its_face_than_the_near_plane_sees_nothing(make_renderer):
    # The eye is inside the wall, 3 cm from its +y face, looking through it at an actor at (9.5, 12).
    actor = box_actor("a", [9.5, 12.0, 0.0])
    got = _near_wall_counts(make_renderer, actor, [9.5, 7.97, 2.0, 0.0])
    assert got == {"reference": 0, "planning": 0, "planning without pre-test": 0}, got
    # the control: from just outside that face the actor is seen by every path alike
    seen = _near_wall_counts(make_renderer, actor, [9.5, 8.3, 2.0, 0.0])
    assert seen["reference"] > 0 and len(set(seen.values())) == 1, seen


# ------------------------------------------------------------------------------------------------
# geometric truths on synthetic scenes
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("d", [2.5, 5.0, 10.0])
def test_face_seen_head_on_from_distance_d_has_density_f_over_d_squared(d, make_renderer):
    # A 1 x 1 x 2.5 box at (10, 10); the camera looks horizontally along +y (yaw 0, tilt pi/2)
    # from (10, 9.5 - d, 1.25): the optical axis hits the centre of the side-y face (1 m x 2.5 m).
    # Its image is (f/d) px per metre: at d = 2.5 it is 200 x 500 px, inside the 800 x 600 image.
    geo = geometry(np.zeros((20, 20)), [box_actor("a", [10.0, 10.0, 0.0])])
    pose = np.array([[10.0, 9.5 - d, 1.25, 0.0]])
    with make_renderer(geo) as r:
        counts = r.counts(SMALL, pose, 0)[0]
        assert np.array_equal(counts, r.counts(SMALL, pose, 0, reference=True)[0])
    names = geo.face_names
    front = [i for i, n in enumerate(names) if n.startswith("a/side-y.")]
    density = counts * SMALL.count_scale / geo.face_areas
    expected = (SMALL.focal / d) ** 2
    w_px, h_px = SMALL.focal / d, 2.5 * SMALL.focal / d
    # The face's edges project onto pixel boundaries (the principal point is at the image centre),
    # so the face covers w x h pixel centres up to rounding: allow one pixel row or column along
    # each edge, 2 (w + h) px of w h.
    face = counts[front].sum() / (w_px * h_px)
    assert abs(face - 1.0) <= 2 * (w_px + h_px) / (w_px * h_px), face
    # Each triangle additionally has the diagonal (about sqrt(w^2 + h^2) px long) as an edge whose
    # pixels go to one triangle or the other.
    tri_tol = (w_px + h_px + math.hypot(w_px, h_px)) / (w_px * h_px / 2)
    for i in front:
        assert abs(density[i] / expected - 1.0) <= tri_tol, (names[i], density[i], expected)
    # the side faces are edge-on, the top is above the eye: none of them gets a pixel (the bottom
    # face is checked in test_back_facing_bottom_face_gets_no_pixels_on_a_silhouette_edge)
    edge_on = [i for i, n in enumerate(names) if n.startswith(("a/side+x", "a/side-x", "a/top"))]
    assert not counts[edge_on].any(), {names[i]: int(counts[i]) for i in edge_on if counts[i]}


def test_back_facing_bottom_face_gets_no_pixels_on_a_silhouette_edge(make_renderer):
    # As above at d = 10: the front face's bottom edge (z = 0, 1.25 m below the eye) projects to
    # 1.25 / 10 * 500 = 62.5 px below the centre, i.e. exactly through the centres of pixel row
    # 237 (bottom-up). The bottom face (z = 0, seen from above: its back) projects onto the rows
    # just above that edge, behind the front face, and touches it only along that edge. Physically
    # every pixel there belongs to the front face; the bottom face must get none, whichever
    # triangle the rasteriser's tie rules give the edge row to.
    geo = geometry(np.zeros((20, 20)), [box_actor("a", [10.0, 10.0, 0.0])])
    pose = np.array([[10.0, 9.5 - 10.0, 1.25, 0.0]])
    bottom = [i for i, n in enumerate(geo.face_names) if n.startswith("a/bottom")]
    with make_renderer(geo) as r:
        fast = r.counts(SMALL, pose, 0)[0]
        ref = r.counts(SMALL, pose, 0, reference=True)[0]
    assert fast.sum() > 0
    assert not fast[bottom].any() and not ref[bottom].any(), (fast[bottom], ref[bottom])


def test_density_follows_the_inverse_square_law_at_the_paper_render_scale(make_renderer):
    # the same inverse-square law with the paper's camera at render scale 0.1 (counts x 100)
    sc_cam = Camera(focal=2500.0, width=4000, height=3000, tilt=math.pi / 2, render_scale=0.1)
    assert sc_cam.count_scale == 100.0
    geo = geometry(np.zeros((30, 30)), [box_actor("a", [15.0, 20.0, 0.0])])
    poses = np.array([[15.0, 19.5 - 8.0, 1.25, 0.0], [15.0, 19.5 - 16.0, 1.25, 0.0]])
    with make_renderer(geo) as r:
        counts = r.counts(sc_cam, poses, 0)
    front = [i for i, n in enumerate(geo.face_names) if n.startswith("a/side-y.")]
    dens = counts[:, front].sum(axis=1) * sc_cam.count_scale / geo.face_areas[front].sum()
    # At 400 x 300 px (focal 250 px) the 1 x 2.5 m face centred on the axis spans x = 200 +- 125/d,
    # y = 150 +- 312.5/d px; GL covers the pixels whose centres (k + 0.5) lie inside: exactly
    # 32 x 78 px at d = 8 ([184.4, 215.6] x [110.9, 189.1]) and 16 x 40 px at d = 16
    # ([192.2, 207.8] x [130.5, 169.5]). So the count is exact, and the density is off the inverse
    # square law only by that pixel rounding: +2.2 % (d = 8) and +4.9 % (d = 16), computed here.
    assert counts[:, front].sum(axis=1).tolist() == [32 * 78, 16 * 40]
    for k, (d, w, h) in enumerate(((8.0, 32, 78), (16.0, 16, 40))):
        rounding = (w * h) / ((250 / d) ** 2 * 2.5)  # covered pixels / projected area in px
        assert dens[k] / (2500 / d) ** 2 == pytest.approx(rounding, rel=1e-6)
        assert abs(rounding - 1) < 0.05


@pytest.mark.slow
def test_wall_of_map_cells_between_camera_and_actor_hides_every_face(make_renderer):
    # A wall 6 m tall along y in [7, 8), x in [3, 17); the actor stands at (10, 12). From any eye
    # with x in [4, 16], y < 7 and z < 6, the segment to any actor point (y >= 11.5, z <= 2.5,
    # x in [9.3, 10.7]) crosses the slab y in [7, 8) below z = 6 and inside x in [3, 17).
    hm = np.zeros((20, 20))
    hm[3:17, 7] = 6.0
    actor = box_actor("a", [10.0, 12.0, 0.3])
    rng = np.random.default_rng(5)
    n = 150
    poses = np.stack([rng.uniform(4, 16, n), rng.uniform(0.5, 6.5, n), rng.uniform(0.3, 5.9, n),
                      rng.uniform(-0.6, 0.6, n)], axis=1)  # facing roughly +y
    cams = [Camera(2500.0, 4000, 3000, tilt) for tilt in (1.4, math.pi / 2, 1.2)]
    with make_renderer(geometry(hm, [actor])) as r:
        for cam in cams:
            assert not r.counts(cam, poses, 0).any()
            assert not r.counts(cam, poses, 0, reference=True).any()
    with make_renderer(geometry(np.zeros((20, 20)), [actor])) as r:  # the control: no wall
        seen = sum(int((r.counts(cam, poses, 0).sum(axis=1) > 0).sum()) for cam in cams)
    assert seen >= 50


def test_actor_hidden_behind_another_actor_gets_zero_and_front_actor_is_seen(make_renderer):
    # Front actor at (10, 6), back actor at (10, 10), both 1 x 1 x 2.5. Eyes with |x - 10| <= 0.3,
    # z in [0.3, 2.3], y in [1, 4]: every segment to a back-actor point enters the front box
    # through its side-y face, at least 0.15 m inside its outline (several pixels).
    front = box_actor("front", [10.0, 6.0, 0.0])
    back = box_actor("back", [10.0, 10.0, 0.0])
    rng = np.random.default_rng(9)
    n = 120
    poses = np.stack([rng.uniform(9.7, 10.3, n), rng.uniform(1, 4, n), rng.uniform(0.3, 2.3, n),
                      rng.uniform(-0.25, 0.25, n)], axis=1)
    cam = Camera(2500.0, 4000, 3000, math.pi / 2)
    geo = geometry(np.zeros((20, 20)), [front, back])
    with make_renderer(geo) as r:
        fast = r.counts(cam, poses, 0)
        ref = r.counts(cam, poses, 0, reference=True)
    assert np.array_equal(fast, ref)
    back_faces = geo.face_actor == 1
    assert not fast[:, back_faces].any()
    assert (fast[:, ~back_faces].sum(axis=1) > 0).all()  # the front actor is seen from every pose
    with make_renderer(geometry(np.zeros((20, 20)), [back])) as r:  # the control: back actor alone
        alone = r.counts(cam, poses, 0)
    assert (alone.sum(axis=1) > 0).all()


def test_actor_behind_camera_or_outside_frustum_counts_nothing(make_renderer):
    geo = geometry(np.zeros((30, 30)), [box_actor("a", [15.0, 15.0, 0.0])])
    cam = Camera(2500.0, 4000, 3000, math.pi / 2)  # horizontal half field of view atan(0.8) = 38.7 deg
    poses = np.array([
        [15.0, 19.0, 1.25, 0.0],  # 4 m past the actor, looking away (+y): behind the camera
        [15.0, 19.0, 1.25, math.pi],  # same place looking back (-y): sees it (control)
        [15.0 - 2.0, 15.0 - 8.0, 1.25, 0.0],  # looking +y, actor 14 deg left of the axis: seen (control)
        [15.0 - 8.0, 15.0 - 2.0, 1.25, 0.0],  # looking +y, actor 76 deg off axis: outside
        [15.0, 15.0, 8.0, 0.0],  # straight above it, looking at the horizon: outside (below the frustum)
    ])
    with make_renderer(geo) as r:
        for c in (r.counts(cam, poses, 0), r.counts(cam, poses, 0, reference=True)):
            seen = c.sum(axis=1) > 0
            assert seen.tolist() == [False, True, True, False, False]
        assert not r.ids(cam, poses[0], 0).any()


def _outside_frustum_by_hand(cam: Camera, poses: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """``(n,) bool``: the box of ``corners`` ``(8, 3)`` m lies outside the view frustum of each pose
    ``(n, 4)`` (x, y, z, yaw), from the documented camera convention alone (camera.py's docstring,
    REFERENCE.md), without the matrices under test: heading ``yaw`` looks along
    ``(-sin yaw, cos yaw, 0)`` (0: +y), the optical axis is tilted ``tilt`` from straight down
    towards it, the image's x axis is the robot's x axis ``(cos yaw, sin yaw, 0)``. The convex box is
    outside when every corner is behind the near plane or outside one side plane."""
    yaw = poses[:, 3]
    ahead = np.stack([-np.sin(yaw), np.cos(yaw), np.zeros_like(yaw)], axis=1)
    forward = math.sin(cam.tilt) * ahead + math.cos(cam.tilt) * np.array([0.0, 0.0, -1.0])
    right = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=1)
    up = np.cross(right, forward)
    d = corners[None, :, :] - poses[:, None, :3]  # (n, 8, 3)
    depth, xc, yc = (np.einsum("nkj,nj->nk", d, a) for a in (forward, right, up))
    tx, ty = cam.width / 2 / cam.focal, cam.height / 2 / cam.focal  # tangents of the half angles
    return ((depth < cam.near).all(axis=1) | (xc > tx * depth).all(axis=1) | (xc < -tx * depth).all(axis=1)
            | (yc > ty * depth).all(axis=1) | (yc < -ty * depth).all(axis=1))


def test_the_hand_frustum_test_agrees_with_hand_picked_poses():
    cam = Camera(2500.0, 4000, 3000, 1.4)
    box = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (0.0, 2.0)])
    poses = np.array([[0.0, -10.0, 3.0, 0.0],  # 10 m behind the box along -y, heading 0 (+y): sees it
                      [0.0, 10.0, 3.0, 0.0],  # 10 m beyond it, looking away along +y
                      [-10.0, 0.0, 3.0, -math.pi / 2],  # heading -pi/2 looks along +x: sees it
                      [-10.0, 0.0, 3.0, math.pi / 2],  # looks along -x, away
                      [0.0, -3.0, 3.0, 0.0]])  # box centre 34 deg below the horizon: within the 31 deg
    # half angle (atan(1500 / 2500)) of the optical axis, 10 deg below the horizon
    assert _outside_frustum_by_hand(cam, poses, box).tolist() == [False, True, False, True, False]
    high = np.array([[0.0, -3.0, 30.0, 0.0]])  # 30 m up and 3 m away: below the frustum's lower plane
    assert _outside_frustum_by_hand(cam, high, box).tolist() == [True]


def test_random_poses_with_actor_outside_the_frustum_count_nothing(make_renderer):
    # Random poses classified by hand geometry (_outside_frustum_by_hand, not the camera matrices):
    # an actor box outside the frustum gets no pixel, on both paths, at four tilts.
    geo = geometry(np.zeros((30, 30)), [box_actor("a", [15.0, 15.0, 0.4])])
    corners = np.asarray(geo.actor_corners[0, 0], dtype=np.float64)  # (8, 3)
    rng = np.random.default_rng(3)
    n = 300
    ang = rng.uniform(0, 2 * math.pi, n)
    dist = rng.uniform(1.5, 12, n)
    poses = np.stack([15 + dist * np.cos(ang), 15 + dist * np.sin(ang), rng.uniform(0.2, 9, n),
                      rng.uniform(0, 2 * math.pi, n)], axis=1)
    outside_total = seen_total = 0
    with make_renderer(geo) as r:
        for tilt in (0.0, 1.2, 1.4, math.pi / 2):
            cam = Camera(2500.0, 4000, 3000, tilt)
            outside = _outside_frustum_by_hand(cam, poses, corners)
            for c in (r.counts(cam, poses, 0), r.counts(cam, poses, 0, reference=True)):
                assert not c[outside].any(), tilt
            seen = r.counts(cam, poses, 0).sum(axis=1) > 0
            seen_total += int(seen.sum())
            outside_total += int(outside.sum())
    assert outside_total >= 200 and seen_total >= 100  # both kinds are well represented


@pytest.mark.slow
def test_bottom_face_is_never_seen_from_above_the_ground(make_renderer):
    hm = np.zeros((30, 30))
    hm[10:12, 20:23] = 3.0
    actors = [box_actor("a", [[15.0, 15.0, 0.3], [12.0, 17.0, 1.0]]),
              Actor("c", Cylinder(0.6, 2.0, 7), np.array([[18.0, 12.0, 0.0], [18.0, 13.0, 0.5]]))]
    geo = geometry(hm, actors, horizon=2)
    bottom = np.array([n.endswith(("bottom.0", "bottom.1", "cap.bottom")) for n in geo.face_names])
    assert bottom.sum() == 3
    rng = np.random.default_rng(11)
    n = 400
    seen = 0
    with make_renderer(geo) as r:
        for t in (0, 1):
            centres = np.array([a.trajectory[t, :2] for a in actors])
            ang = rng.uniform(0, 2 * math.pi, n)
            dist = rng.uniform(1.0, 10, n)
            # low eyes too: the bottom face is nearly edge-on there
            z = np.concatenate([rng.uniform(0.02, 0.5, n // 2), rng.uniform(0.5, 10, n - n // 2)])
            c = centres[rng.integers(0, len(centres), n)]
            poses = np.stack([c[:, 0] + dist * np.cos(ang), c[:, 1] + dist * np.sin(ang), z,
                              ang + math.pi / 2 + rng.uniform(-0.5, 0.5, n)], axis=1)  # facing that actor
            # eyes outside every actor (1 m from each centre: both fit in a 0.75 m radius) and
            # outside the map boxes: from inside a solid one would see its bottom's inside
            clear = (np.linalg.norm(poses[:, None, :2] - centres[None], axis=-1) > 1.0).all(axis=1)
            clear &= map_surface_distance(make_world(hm), poses[:, :3])[0] > 0.0
            poses = poses[clear]
            assert len(poses) > 300
            for tilt in (0.3, 1.2, 1.4, math.pi / 2, 2.0):
                cam = Camera(2500.0, 4000, 3000, tilt)
                for c in (r.counts(cam, poses, t), r.counts(cam, poses, t, reference=True)):
                    seen_bottom = {geo.face_names[i]: int(c[:, i].sum()) for i in np.flatnonzero(bottom)}
                    assert not c[:, bottom].any(), seen_bottom
                    seen += int((c.sum(axis=1) > 0).sum())
    assert seen >= 500


def _rotate_xy(x, y, k: int, extent: float):
    """Rotate points by k x 90 deg about the centre of a square map of side ``extent``."""
    for _ in range(k % 4):
        x, y = extent - y, x
    return x, y


@pytest.mark.parametrize("k", [1, 2, 3])
def test_rotating_scene_and_camera_about_z_leaves_face_counts_unchanged(k, split, split_renderer, make_renderer):
    # Split's map and actors, rotated by k x 90 deg about the map centre, with every camera pose
    # rotated the same way. A 90 deg rotation maps cell (i, j) to (N - 1 - j, i), i.e.
    # np.rot90(map, 1)[N - 1 - j, i] == map[i, j]; an actor pose (x, y, theta) goes to
    # (N - y, x, theta + pi/2) and a camera yaw to yaw + pi/2. The image is then mathematically
    # the same; only float32 rounding of world coordinates (about 1e-4 px at these distances)
    # differs, so only pixel centres lying (within that rounding) on an edge can change face:
    # a few pixels per view. Bound: at most 5 px per (view, face) and 0.01 % of all counted pixels
    # in total (measured here: at most 2 px, about 0.002 %). A wrong axis, sign or transpose in
    # the map, actor or camera conventions would change whole faces.
    sc = split
    hm = sc.world.height_map
    n = hm.shape[0]
    assert hm.shape == (n, n)
    i, j = np.nonzero(hm > 0)
    rot_map = np.rot90(hm, k)
    if k == 1:
        assert np.array_equal(rot_map[n - 1 - j, i], hm[i, j])
    actors = []
    for a in sc.actors:
        x, y = _rotate_xy(a.trajectory[:, 0], a.trajectory[:, 1], k, float(n))
        actors.append(Actor(a.name, a.shape, np.stack([x, y, a.trajectory[:, 2] + k * math.pi / 2], axis=1)))
    geo1 = SceneGeometry.build(make_world(rot_map, sc.horizon), actors)
    rng = np.random.default_rng(100 + k)
    batches = []
    for t in (2, 9, 14):
        st = sample_states(sc, t, 150, rng)
        poses = state_poses(sc.world, sc.motion.headings, st)
        x, y = _rotate_xy(poses[:, 0], poses[:, 1], k, float(n))
        batches.append((t, poses, np.stack([x, y, poses[:, 2], poses[:, 3] + k * math.pi / 2], axis=1)))
    cams = cameras_of(sc)
    before = [split_renderer.counts(c, p0, t) for c in cams for t, p0, _ in batches]
    with make_renderer(geo1) as r:
        after = [r.counts(c, p1, t) for c in cams for t, _, p1 in batches]
    b, a = np.concatenate(before), np.concatenate(after)
    assert (b.sum(axis=1) > 0).sum() >= 100
    diff = np.abs(a - b)
    assert diff.max() <= 5, diff.max()
    assert diff.sum() <= 1e-4 * b.sum(), (diff.sum(), b.sum())


def test_cylinder_actors_render_and_counts_equal_reference(split, make_renderer):
    sc = split
    actors = [Actor(a.name, Cylinder(0.6, 2.5, 7), a.trajectory) for a in sc.actors]
    geo = SceneGeometry.build(sc.world, actors)
    assert geo.n_faces == 2 * 9
    rng = np.random.default_rng(21)
    seen = np.zeros(geo.n_faces, dtype=bool)
    with make_renderer(geo) as r:
        for cam in cameras_of(sc):
            for t in (1, 8, 13):
                poses = state_poses(sc.world, sc.motion.headings, sample_states(sc, t, 80, rng))
                fast = r.counts(cam, poses, t)
                assert np.array_equal(fast, r.counts(cam, poses, t, reference=True))
                seen |= fast.any(axis=0)
    names = np.array(geo.face_names)
    assert all(any(n.endswith(f"/side{k}") for n in names[seen]) for k in range(7))  # every side seen
    assert any(n.endswith("cap.top") for n in names[seen])


# The map path: a single 6 m tall cell (10, 8) right in front of a camera at (10.5, 5.5, 2) looking
# along +y. Its near face (y = 8, 2.5 m away, x in [10, 11]) covers image columns
# 400 +- 0.5 / 2.5 * 500 = [300, 500) and, being 4 m above and 2 m below the eye, every row. A
# 4 m wide actor at (10.5, 12) (near face 6 m away) spans 400 +- 2 / 6 * 500 = [233.3, 566.7] px:
# the box must cut the hole [300, 500) into it. Column edges fall on pixel boundaries.
BOX_CELL = (10, 8)
BOX_POSE = np.array([10.5, 5.5, 2.0, 0.0])


def _box_scene(with_box: bool) -> SceneGeometry:
    hm = np.zeros((20, 20))
    if with_box:
        hm[BOX_CELL] = 6.0
    # t = 0: the wide actor behind the box; t = 1: the actor far behind the camera
    wide = box_actor("wide", [[10.5, 12.0, 0.0], [10.5, 1.0, 0.0]], width=4.0)
    return geometry(hm, [wide], horizon=2)


def test_geometry_shader_draws_map_cell_as_box_hiding_the_actor_behind_it(make_renderer):
    with make_renderer(_box_scene(False)) as r:
        control = r.ids(SMALL, BOX_POSE, 0)
    with make_renderer(_box_scene(True)) as r:
        ids = r.ids(SMALL, BOX_POSE, 0)
        fast = r.counts(SMALL, BOX_POSE[None], 0)[0]
        ref = r.counts(SMALL, BOX_POSE[None], 0, reference=True)[0]
    assert ids.shape == (600, 800) and control.shape == (600, 800)
    rows = np.flatnonzero((control > 0).any(axis=1))
    cols = np.flatnonzero((control > 0).any(axis=0))
    assert cols.min() == 233 and cols.max() == 566  # pixel centres in [233.3, 566.7]: the actor alone
    assert (control[rows][:, 300:500] > 0).all()
    # with the box: its columns are empty (the map writes ID 0), the actor is left and right of it
    assert not ids[:, 300:500].any()
    assert (ids[rows][:, 233:300] > 0).all() and (ids[rows][:, 500:567] > 0).all()
    assert np.array_equal(ids[:, :300], control[:, :300]) and np.array_equal(ids[:, 500:], control[:, 500:])
    # both counting paths agree with the image: exactly the actor pixels outside the hole
    expected = int((control[:, :300] > 0).sum() + (control[:, 500:] > 0).sum())
    assert fast.sum() == ref.sum() == expected
    assert np.array_equal(fast, ref)


def test_pass_stats_count_views_passes_map_draws_and_pixels(make_renderer):
    from greedy_perspectives.camera import mvp_matrices
    from greedy_perspectives.render.culling import cull_views

    with make_renderer(_box_scene(True)) as r:
        assert (r.stats.views, r.stats.passes, r.stats.pixels) == (0, 0, 0)
        # t = 0: the actor seen past the box (one pass, map cells drawn); t = 1: the actor is
        # behind the camera (culled: a view counted, no pass)
        r.counts(SMALL, BOX_POSE[None], 0)
        geo = r.geometry
        rect = cull_views(mvp_matrices(SMALL, BOX_POSE[None]), geo.actor_corners[0], SMALL.render_size,
                          SMALL.near).rects[0]
        assert rect[2] * rect[3] > 0
        s = r.stats
        assert (s.views, s.rasterised, s.passes, s.map_draws) == (1, 1, 1, 1)
        assert s.pixels == int(rect[2] * rect[3])
        assert s.plan_seconds > 0 and s.draw_seconds > 0
        r.counts(SMALL, BOX_POSE[None], 1)
        assert (s.views, s.rasterised, s.passes, s.pixels) == (2, 1, 1, int(rect[2] * rect[3]))
        r.counts(SMALL, BOX_POSE[None], 0, reference=True)  # the reference path is not counted
        assert s.views == 2
        s.reset()
        assert (s.views, s.rasterised, s.passes, s.map_draws, s.pixels) == (0, 0, 0, 0, 0)
        assert s.plan_seconds == 0.0 and s.draw_seconds == 0.0


def test_a_pass_draws_no_map_cell_that_cannot_reach_its_scissor(make_renderer):
    # A cell on the way from the eye (10.5, 2, 1.25), looking along +y, to an actor 10 m ahead.
    # 0.3 m tall, its top projects about 44 px below the actor's rectangle: it lies between
    # them in plan (relevant_cells keeps it) but no pass draws it. 1.2 m tall, it hides the
    # actor's lower part and is drawn.
    from greedy_perspectives.render.culling import relevant_cells

    pose = np.array([[10.5, 2.0, 1.25, 0.0]])
    actor = box_actor("a", [10.5, 12.0, 0.0])
    seen = {}
    for height in (0.3, 1.2):
        hm = np.zeros((20, 20))
        hm[10, 6] = height
        geo = geometry(hm, [actor])
        assert relevant_cells(pose[:, :3], geo.actor_corners[0].mean(axis=1)[:, :2], np.array([0.75]),
                              geo.cells, geo.grid_size).all()
        with make_renderer(geo) as r:
            fast = r.counts(SMALL, pose, 0)
            assert np.array_equal(fast, r.counts(SMALL, pose, 0, reference=True))
            seen[height] = (r.stats.passes, r.stats.map_draws, int(fast.sum()))
    assert seen[0.3][:2] == (1, 0) and seen[1.2][:2] == (1, 1)
    assert 0 < seen[1.2][2] < seen[0.3][2]


def test_a_pass_draws_the_run_of_actors_whose_rectangles_meet_its_scissor(make_renderer):
    # Three actors 10 m ahead at x = 4, 10.5 and 17, each in a pass of its own (their rectangles
    # are far apart), and a fourth right behind the middle one that it partly hides: the middle
    # pass draws actors 1 and 2 (and the hidden part stays hidden), the others one actor each.
    from greedy_perspectives.camera import mvp_matrices
    from greedy_perspectives.render.culling import cull_views, scissor_units
    from greedy_perspectives.render.draws import actor_ranges, unit_arrays

    actors = [box_actor("left", [4.0, 12.0, 0.0]), box_actor("mid", [10.5, 12.0, 0.0]),
              box_actor("behind", [10.9, 13.5, 0.0], height=3.0), box_actor("right", [17.0, 12.0, 0.0])]
    geo = geometry(np.zeros((20, 20)), actors)
    pose = np.array([[10.5, 2.0, 1.25, 0.0]])
    with make_renderer(geo) as r:
        fast = r.counts(SMALL, pose, 0)
        assert np.array_equal(fast, r.counts(SMALL, pose, 0, reference=True))
        cull = cull_views(mvp_matrices(SMALL, pose), geo.actor_corners[0], SMALL.render_size, SMALL.near)
        ks, scissors = unit_arrays(scissor_units(cull.actor_rects, cull.actor_visible))
        ranges = actor_ranges(r._actor_vertex_start, ks, scissors, cull.actor_visible, cull.actor_rects)
    per_actor = 36  # a box: 12 triangles
    assert sorted(map(tuple, ranges.tolist())) == [(0, per_actor), (per_actor, 2 * per_actor),
                                                   (3 * per_actor, per_actor)]
    for a in range(4):
        assert fast[0, geo.face_actor == a].sum() > 0  # every actor is seen, the one behind in part


def test_ids_and_image_are_top_row_first_and_image_differs_exactly_where_the_actor_is(make_renderer):
    with make_renderer(_box_scene(True)) as r:
        ids0 = r.ids(SMALL, BOX_POSE, 0)
        ids1 = r.ids(SMALL, BOX_POSE, 1)
        img0 = r.image(SMALL, BOX_POSE, 0)
        img1 = r.image(SMALL, BOX_POSE, 1)
        small = r.image(SMALL, BOX_POSE, 0, size=(200, 150))
    assert img0.shape == (600, 800, 3) and img0.dtype == np.uint8
    assert small.shape == (150, 200, 3) and small.dtype == np.uint8
    assert not ids1.any()  # at t = 1 the actor is behind the camera
    actor = ids0 > 0
    # the actor (z in [0, 2.5], eye at 2 m) is mostly below the eye: in the lower half, top row first
    rows = np.flatnonzero(actor.any(axis=1))
    assert rows.min() > 250 and rows.max() > 450
    # top rows: sky (blue above red); bottom rows outside the box: ground (not sky)
    assert (img0[:20, :, 2].astype(int) > img0[:20, :, 0]).all()
    differs = (img0 != img1).any(axis=2)
    assert not differs[~actor].any()  # nothing but the actor changed
    assert differs[actor].mean() >= 0.99


# ------------------------------------------------------------------------------------------------
# several renderers in one process
# ------------------------------------------------------------------------------------------------


def test_two_live_renderers_do_not_disturb_each_other(split, split_renderer, scenarios, make_renderer):
    # Each Renderer owns its own GL context. Creating (or closing) a second one must not change
    # what the first one counts: the first must make its context current before drawing.
    merge = scenarios("merge")
    cam = split.robots[1].camera
    rng = np.random.default_rng(1)
    poses = state_poses(split.world, 8, sample_states(split, 2, 200, rng))
    a = split_renderer
    before = a.counts(cam, poses, 2)
    assert before.any()
    with make_renderer(SceneGeometry.from_scenario(merge)) as b:
        b.counts(cam, poses, 2)
        with_b = a.counts(cam, poses, 2)
    after_b_closed = a.counts(cam, poses, 2)
    assert np.array_equal(with_b, before), "a renderer's counts changed while another renderer was alive"
    assert np.array_equal(after_b_closed, before), "a renderer's counts changed after another one was closed"


# ------------------------------------------------------------------------------------------------
# memory
# ------------------------------------------------------------------------------------------------


def run_memory_probe(name: str) -> dict:
    """Run ``tests/memory_probe.py name`` in a fresh interpreter (only the renderer allocates
    there, not the rest of the suite) and return its JSON answer."""
    probe = Path(__file__).with_name("memory_probe.py")
    p = subprocess.run([sys.executable, str(probe), name], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.mark.gl
@pytest.mark.slow
def test_rss_stays_flat_over_hundreds_of_thousands_of_views():
    # Split: two full sweeps of every time step (216,000 views) after a warm-up sweep, in a fresh
    # process. A clean renderer grows by about 2 MB there; a per-batch leak of one 400 x 300 x 4
    # byte target (0.5 MB) over the 30 measured batches adds 15 MB, a leak of 100 bytes per
    # requested view 21.6 MB (24 MB measured with one injected by hand): the bound is 15 MB.
    m = run_memory_probe("sweeps")
    print(f"RSS growth over {m['views']} views: {m['growth_mb']:.1f} MB")
    assert m["seen"] > 1000
    assert m["growth_mb"] < 15.0, f"RSS grew by {m['growth_mb']:.1f} MB over {m['views']} views"


@pytest.mark.gl
def test_creating_and_closing_renderers_does_not_leak():
    # One live Split renderer that has rendered costs about 10 MB of RSS (GL objects, llvmpipe
    # buffers): 20 leaked ones would add about 200 MB. Bound: 30 MB over 20 cycles, fresh process.
    m = run_memory_probe("renderers")
    print(f"RSS growth over 20 renderers: {m['growth_mb']:.1f} MB")
    assert m["growth_mb"] < 30.0, f"RSS grew by {m['growth_mb']:.1f} MB over 20 renderers"


# ------------------------------------------------------------------------------------------------
# lifetime and input checks
# ------------------------------------------------------------------------------------------------


def _tiny() -> SceneGeometry:
    hm = np.zeros((10, 10))
    hm[2, 2] = 3.0
    return geometry(hm, [box_actor("a", [[5.0, 5.0, 0.0], [5.0, 6.0, 0.0]])], horizon=2)


def test_closed_renderer_raises_runtime_error_and_close_twice_is_fine():
    r = Renderer(_tiny())
    pose = np.array([[5.0, 1.0, 2.0, 0.0]])
    assert r.counts(SMALL, pose, 0).any()
    r.close()
    r.close()
    assert r.backend == "closed"
    with pytest.raises(RuntimeError):
        r.counts(SMALL, pose, 0)
    with pytest.raises(RuntimeError):
        r.counts(SMALL, pose, 0, reference=True)
    with pytest.raises(RuntimeError):
        r.ids(SMALL, pose[0], 0)
    with pytest.raises(RuntimeError):
        r.image(SMALL, pose[0], 0)
    with Renderer(_tiny()) as r2:
        pass
    r2.close()  # after the context manager closed it


@pytest.mark.parametrize("poses", [
    np.zeros((3,)), np.zeros((2, 3)), np.zeros((2, 5)), np.zeros((2, 4, 1)),
    np.array([[5.0, 1.0, np.nan, 0.0]]), np.array([[5.0, np.inf, 2.0, 0.0]]),
], ids=["1-D", "n x 3", "n x 5", "3-D", "nan", "inf"])
def test_bad_poses_raise_value_error(poses, make_renderer):
    with make_renderer(_tiny()) as r:
        with pytest.raises(ValueError):
            r.counts(SMALL, poses, 0)
        with pytest.raises(ValueError):
            r.counts(SMALL, poses, 0, reference=True)


@pytest.mark.parametrize("t", [-1, 2, 100])
def test_time_step_out_of_range_raises_value_error(t, make_renderer):
    pose = np.array([[5.0, 1.0, 2.0, 0.0]])
    with make_renderer(_tiny()) as r:
        with pytest.raises(ValueError, match="time step"):
            r.counts(SMALL, pose, t)
        with pytest.raises(ValueError, match="time step"):
            r.ids(SMALL, pose[0], t)


@pytest.mark.parametrize("t", [0.5, 1.0, True], ids=["0.5", "1.0", "True"])
def test_non_integer_time_step_raises_value_error(t, make_renderer):
    pose = np.array([[5.0, 1.0, 2.0, 0.0]])
    with make_renderer(_tiny()) as r:
        with pytest.raises(ValueError, match="time step"):
            r.counts(SMALL, pose, t)


def test_unknown_reduction_raises_value_error():
    with pytest.raises(ValueError, match="reduction"):
        Renderer(_tiny(), reduction="atomics")


def test_near_clip_from_inside_obstacles_equals_the_plain_full_frame_render(scenarios, renderers):
    """The authors' view from inside an obstacle (``inside="near-clip"``): Forest's formation robots
    that sit inside trees, every step. The fast path must equal the plain full-frame draw (what the
    authors' renderer does: no special case for a camera inside a box), and ``blind`` sees nothing."""
    from greedy_perspectives.planners.formation import formation_poses

    sc = scenarios("forest")
    r = renderers("forest")
    cam = sc.formation.camera
    n_inside = n_seeing = 0
    for t in range(0, sc.horizon, 3):
        poses = formation_poses(sc, t).reshape(-1, 4)
        poses = poses[r.inside_obstacle(poses)]
        if not len(poses):
            continue
        got = r.counts(cam, poses, t, inside="near-clip")
        ref = r.counts(cam, poses, t, reference=True, inside="near-clip")
        bad = np.flatnonzero((got != ref).any(axis=1))
        assert not len(bad), f"t {t}: pose {poses[bad[0]]}: {got[bad[0]].sum()} vs {ref[bad[0]].sum()} px"
        assert not r.counts(cam, poses, t).any()  # blind: inside an obstacle sees nothing
        n_inside += len(poses)
        n_seeing += int((ref.sum(axis=1) > 0).sum())
    assert n_inside >= 5 and n_seeing >= 1, (n_inside, n_seeing)  # the case occurs and is not trivially empty

# ------------------------------------------------------------------------------------------------
# depth ties: an actor face wins against a coplanar map face (render/renderer.py, ACTOR_DEPTH_OFFSET)
# ------------------------------------------------------------------------------------------------


def _top_counts(make_renderer, cell_height: float | None, camera: Camera, poses):
    """The actor top's pixels (fast path, reference path) from ``poses`` (one pose: two ints; an
    ``(n, 4)`` array: two ``(n,)`` arrays) with a map cell ``[10, 11) x [10, 11)`` of
    ``cell_height`` (None: no cell) under the 1 x 1 x 2.5 m actor centred on (10, 10)."""
    hm = np.zeros((20, 20))
    if cell_height is not None:
        hm[10, 10] = cell_height
    geo = geometry(hm, [box_actor("a", [10.0, 10.0, 0.0])])
    top = [i for i, n in enumerate(geo.face_names) if n.startswith("a/top")]
    p = np.asarray(poses, dtype=np.float64)
    with make_renderer(geo) as r:
        fast = r.counts(camera, p.reshape(-1, 4), 0)[:, top].sum(axis=1)
        ref = r.counts(camera, p.reshape(-1, 4), 0, reference=True)[:, top].sum(axis=1)
    return (int(fast[0]), int(ref[0])) if p.ndim == 1 else (fast, ref)


def test_actor_face_wins_a_depth_tie_against_a_coplanar_map_cell(make_renderer):
    # Straight down from 10 m above the actor's top (z = 12.5, focal 500 px): the 1 x 1 m top spans
    # exactly 50 x 50 px around the image centre (edges on pixel boundaries), 2500 px. A map cell as
    # tall as the actor covers a quarter of it, coplanar: the actor wins the tie, all 2500 px stay.
    down = Camera(focal=500.0, width=800, height=600, tilt=0.0, render_scale=1.0)
    above = [10.0, 10.0, 12.5, 0.0]
    assert _top_counts(make_renderer, None, down, above) == (2500, 2500)
    assert _top_counts(make_renderer, 2.5, down, above) == (2500, 2500)
    # 1 cm taller, the cell is in front: it hides its quarter, 25 x 25 px, exactly
    assert _top_counts(make_renderer, 2.51, down, above) == (1875, 1875)
    # oblique paper cameras all around (tilt 1.0 rad, 3-8 m up, 3-12 m away, facing the actor): the
    # coplanar cell changes nothing either (without the rule 188 of these 200 views lose pixels)
    paper_cam = Camera(focal=2500.0, width=4000, height=3000, tilt=1.0)
    rng = np.random.default_rng(3)
    a, d = rng.uniform(0, 2 * np.pi, 200), rng.uniform(3, 12, 200)
    x, y = 10 + d * np.sin(a), 10 - d * np.cos(a)
    oblique = np.stack([x, y, rng.uniform(3, 8, 200), np.arctan2(x - 10, 10 - y) + rng.uniform(-0.3, 0.3, 200)], 1)
    free = _top_counts(make_renderer, None, paper_cam, oblique)
    assert (free[0] > 0).sum() > 150
    coplanar = _top_counts(make_renderer, 2.5, paper_cam, oblique)
    assert np.array_equal(coplanar[0], free[0]) and np.array_equal(coplanar[1], free[1])
