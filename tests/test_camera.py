"""The camera model (greedy_perspectives/camera.py): poses of grid states, rotations, view and
projection matrices, exact where the arithmetic is exact and checked against pyrr's independent
``gluPerspective`` / ``lookAt`` (row-vector matrices, transposed here) elsewhere."""

from __future__ import annotations

import math

import numpy as np
import pyrr
import pytest

from greedy_perspectives.camera import camera_rotation, mvp_matrices, projection, state_poses, view_matrices
from greedy_perspectives.scenario import Camera, World

PAPER_CAMERAS = [Camera(2500.0, 4000, 3000, 1.4), Camera(2500.0, 4000, 3000, 1.2)]


def _world(grid_size: float = 1.0, altitude: float = 5.0) -> World:
    return World(height_map=np.zeros((4, 4)), grid_size=grid_size, flight_altitude=altitude, time_step=0.3,
                 horizon=2)


def _pyrr_projection(cam: Camera) -> np.ndarray:
    return pyrr.matrix44.create_perspective_projection(math.degrees(cam.fov_y), cam.aspect, cam.near, cam.far).T


# ------------------------------------------------------------------------------------------------
# states to poses
# ------------------------------------------------------------------------------------------------


def test_state_pose_is_the_cell_centre_at_flight_altitude_with_heading_two_pi_h_over_k():
    poses = state_poses(_world(grid_size=2.0, altitude=4.5), 8, np.array([[0, 0, 0], [3, 1, 2], [1, 2, 7]]))
    assert poses.dtype == np.float64 and poses.shape == (3, 4)
    assert poses.tolist() == [[1.0, 1.0, 4.5, 0.0], [7.0, 3.0, 4.5, math.pi / 2], [3.0, 5.0, 4.5, 7 * math.pi / 4]]


def test_state_poses_ignore_columns_after_the_heading():
    with_t = state_poses(_world(), 4, np.array([[1, 2, 3, 9]]))
    assert np.array_equal(with_t, state_poses(_world(), 4, np.array([[1, 2, 3]])))


# ------------------------------------------------------------------------------------------------
# rotations
# ------------------------------------------------------------------------------------------------


def test_tilt_1_4_looks_10_degrees_below_the_horizon_along_the_robots_plus_y():
    axis = camera_rotation(np.array([0.0]), 1.4)[0] @ np.array([0.0, 0.0, -1.0])
    assert axis.tolist() == [0.0, math.sin(1.4), -math.cos(1.4)]
    assert math.degrees(math.asin(-axis[2])) == pytest.approx(10.0, abs=0.22)  # 90 - 1.4 rad = 9.79 deg


def test_tilt_0_looks_straight_down_and_yaw_turns_the_axis_counter_clockwise():
    down = camera_rotation(np.array([0.3]), 0.0)[0] @ np.array([0.0, 0.0, -1.0])
    assert down.tolist() == [0.0, 0.0, -1.0]
    # heading pi/2: the robot's +y (the axis at tilt pi/2) points along world -x
    axis = camera_rotation(np.array([math.pi / 2]), math.pi / 2)[0] @ np.array([0.0, 0.0, -1.0])
    np.testing.assert_allclose(axis, [-1.0, 0.0, 0.0], atol=1e-15)


def test_rotations_are_proper_orthonormal_and_rz_times_rx():
    yaw = np.linspace(-4.0, 4.0, 9)
    r = camera_rotation(yaw, 1.2)
    assert r.shape == (9, 3, 3) and r.dtype == np.float64
    np.testing.assert_allclose(r @ np.transpose(r, (0, 2, 1)), np.broadcast_to(np.eye(3), r.shape), atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-15)
    for k, y in enumerate(yaw):
        expected = pyrr.matrix33.create_from_z_rotation(y) @ pyrr.matrix33.create_from_x_rotation(1.2)
        np.testing.assert_array_equal(r[k], expected)


# ------------------------------------------------------------------------------------------------
# view and projection matrices
# ------------------------------------------------------------------------------------------------


def test_view_matrix_sends_the_eye_to_the_origin_and_the_optical_axis_to_minus_z():
    poses = np.array([[3.0, -2.0, 5.0, 0.0], [1.0, 2.0, 3.0, math.pi / 2]])
    v = view_matrices(poses, math.pi / 2)
    assert v.shape == (2, 4, 4) and v.dtype == np.float64
    for k, (x, y, z, _yaw) in enumerate(poses):
        np.testing.assert_allclose(v[k] @ [x, y, z, 1.0], [0.0, 0.0, 0.0, 1.0], atol=1e-15)
    # pose 0 looks along +y: the point 2 m ahead is at camera (0, 0, -2)
    np.testing.assert_allclose(v[0] @ [3.0, 0.0, 5.0, 1.0], [0.0, 0.0, -2.0, 1.0], atol=1e-15)


@pytest.mark.parametrize("tilt", [0.3, 1.2, 1.4, math.pi / 2])
def test_view_matrices_equal_pyrr_look_at(tilt):
    poses = np.array([[3.0, -2.0, 5.0, 0.0], [1.0, 2.0, 3.0, 2.1], [-7.5, 0.25, 8.0, -1.0]])
    r = camera_rotation(poses[:, 3], tilt)
    for k, v in enumerate(view_matrices(poses, tilt)):
        eye = poses[k, :3]
        forward, up = -r[k][:, 2], r[k][:, 1]
        np.testing.assert_allclose(v, pyrr.matrix44.create_look_at(eye, eye + forward, up).T, atol=1e-13)


def test_projection_maps_a_pinhole_point_to_its_pixel_and_near_far_to_minus_one_one():
    cam = Camera(500.0, 800, 600, 1.0, render_scale=1.0, near=0.1, far=1000.0)
    p = projection(cam)
    # a point 1.2 m right of and 0.6 m above the axis, 5 m deep: pixel (400 + 120, 300 + 60)
    clip = p @ [1.2, 0.6, -5.0, 1.0]
    ndc = clip[:3] / clip[3]
    assert clip[3] == 5.0
    assert (ndc[0] + 1) / 2 * 800 == pytest.approx(520.0, abs=1e-9)
    assert (ndc[1] + 1) / 2 * 600 == pytest.approx(360.0, abs=1e-9)
    for depth, z in ((cam.near, -1.0), (cam.far, 1.0)):
        c = p @ [0.0, 0.0, -depth, 1.0]
        assert c[2] / c[3] == pytest.approx(z, abs=1e-12)


def test_projection_of_the_paper_cameras_equals_pyrr_glu_perspective_bit_for_bit():
    for cam in PAPER_CAMERAS:
        assert np.array_equal(projection(cam), _pyrr_projection(cam))


@pytest.mark.parametrize("focal,width,height,near,far", [
    (500.0, 800, 600, 0.1, 1000.0), (1234.5, 1920, 1080, 0.05, 300.0), (100.0, 64, 256, 0.5, 20.0),
])
def test_projection_equals_pyrr_glu_perspective(focal, width, height, near, far):
    cam = Camera(focal, width, height, 1.0, near=near, far=far)
    # pyrr converts the field of view to degrees and back: equal up to rounding of the last bits
    np.testing.assert_allclose(projection(cam), _pyrr_projection(cam), rtol=1e-14, atol=0.0)
    assert np.array_equal(projection(cam).astype(np.float32), _pyrr_projection(cam).astype(np.float32))


def test_mvp_is_projection_times_view():
    cam = PAPER_CAMERAS[0]
    poses = np.array([[3.0, -2.0, 5.0, 0.7], [1.0, 2.0, 3.0, -2.0]])
    m = mvp_matrices(cam, poses)
    assert m.shape == (2, 4, 4) and m.dtype == np.float64
    assert np.array_equal(m, projection(cam)[None] @ view_matrices(poses, cam.tilt))


# ------------------------------------------------------------------------------------------------
# the convention end to end, by hand (REFERENCE.md "Robots and cameras"): a camera mounted the
# wrong way (tilt -> pi - tilt, pitched up; heading offset; mirrored image) fails these directly
# ------------------------------------------------------------------------------------------------


def _pixel(cam: Camera, pose: list[float], point: list[float]) -> tuple[float, float, float]:
    """GL window coordinates (x right, y up from the bottom row, px) and depth (m) of a world point."""
    clip = mvp_matrices(cam, np.array([pose]))[0] @ [*point, 1.0]
    ndc = clip[:3] / clip[3]
    return (ndc[0] + 1) / 2 * cam.width, (ndc[1] + 1) / 2 * cam.height, clip[3]


@pytest.mark.parametrize("tilt, below_deg", [(1.4, 90 - math.degrees(1.4)), (1.2, 90 - math.degrees(1.2))])
def test_optical_axis_at_the_shipped_tilts_points_down_ahead_along_plus_y_at_heading_0(tilt, below_deg):
    axis = view_matrices(np.array([[0.0, 0.0, 5.0, 0.0]]), tilt)[0][2, :3] * -1.0  # camera -z in world
    np.testing.assert_allclose(axis, [0.0, math.sin(tilt), -math.cos(tilt)], atol=1e-15)
    assert axis[2] < 0 and axis[1] > 0  # below the horizon, ahead
    assert math.degrees(math.asin(-axis[2])) == pytest.approx(below_deg, abs=1e-12)  # 9.79 deg and 21.25 deg


@pytest.mark.parametrize("tilt", [1.4, 1.2])
def test_the_ground_point_on_the_optical_axis_is_the_image_centre_of_the_reference_camera(tilt):
    cam = Camera(2500.0, 4000, 3000, tilt)  # REFERENCE.md intrinsics
    # from 5 m up, the axis meets the ground 5 tan(tilt) m ahead (+y at heading 0): 28.99 m at 1.4
    x, y, depth = _pixel(cam, [0.0, 0.0, 5.0, 0.0], [0.0, 5.0 * math.tan(tilt), 0.0])
    assert (x, y) == (pytest.approx(2000.0, abs=1e-6), pytest.approx(1500.0, abs=1e-6))
    assert depth == pytest.approx(5.0 / math.cos(tilt), rel=1e-12)


def test_a_known_point_lands_on_the_pixel_computed_by_hand_from_focal_2500():
    cam = Camera(2500.0, 4000, 3000, 1.4)
    s, c = math.sin(1.4), math.cos(1.4)
    # 10 m along the axis, 1 m to the camera's right (world +x at heading 0) and 0.5 m up the image
    # (camera +y = world (0, cos 1.4, sin 1.4)): pixel (2000 + 2500 * 1/10, 1500 + 2500 * 0.5/10)
    point = [1.0, 10 * s + 0.5 * c, 5.0 - 10 * c + 0.5 * s]
    x, y, depth = _pixel(cam, [0.0, 0.0, 5.0, 0.0], point)
    assert (x, y, depth) == (pytest.approx(2250.0, abs=1e-6), pytest.approx(1625.0, abs=1e-6),
                             pytest.approx(10.0, abs=1e-12))


@pytest.mark.parametrize("heading, ahead, right", [
    (0, (0.0, 1.0), (1.0, 0.0)),  # heading 0: looks along +y, world +x on the image's right
    (2, (-1.0, 0.0), (0.0, 1.0)),  # heading 2 of 8 (pi/2, counter-clockwise): looks along -x
    (4, (0.0, -1.0), (-1.0, 0.0)),
])
def test_heading_k_turns_the_view_counter_clockwise_by_2_pi_k_over_8(heading, ahead, right):
    cam = Camera(2500.0, 4000, 3000, math.pi / 2)  # level camera: a point 10 m ahead at eye height
    pose = state_poses(_world(grid_size=1.0, altitude=5.0), 8, np.array([[0, 0, heading]]))[0].tolist()
    eye = np.array(pose[:3])
    x, y, depth = _pixel(cam, pose, (eye + [10 * ahead[0], 10 * ahead[1], 0.0]).tolist())
    assert (x, y, depth) == (pytest.approx(2000.0, abs=1e-6), pytest.approx(1500.0, abs=1e-6),
                             pytest.approx(10.0, abs=1e-9))
    x, _, _ = _pixel(cam, pose, (eye + [10 * ahead[0] + right[0], 10 * ahead[1] + right[1], 0.0]).tolist())
    assert x == pytest.approx(2250.0, abs=1e-6)  # 1 m to the right, 10 m away: +250 px


def test_a_single_yaw_or_pose_gives_a_stack_of_one_matrix():
    # found by mutation testing (make mutation): a scalar yaw must become one rotation, not a 0-d array
    one = camera_rotation(0.3, 1.4)
    assert one.shape == (1, 3, 3) and np.array_equal(one, camera_rotation(np.array([0.3]), 1.4))
    v = view_matrices(np.array([1.0, 2.0, 5.0, 0.3]), 1.4)
    assert v.shape == (1, 4, 4) and np.array_equal(v, view_matrices(np.array([[1.0, 2.0, 5.0, 0.3]]), 1.4))
