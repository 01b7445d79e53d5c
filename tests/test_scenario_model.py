"""Scenario values (scenario/model.py) and the state/pose bounds (scenario/bounds.py): exact values, exact messages."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from greedy_perspectives import scenario as S
from greedy_perspectives.scenario.bounds import (
    BoundsError,
    check_pose_array,
    check_poses,
    check_states,
    check_time_step,
    pose_bounds,
    state_bounds,
)
from greedy_perspectives.scenario.model import (
    DEFAULT_FAR,
    DEFAULT_NEAR,
    DEFAULT_RENDER_SCALE,
    MAX_ABS_YAW,
    MAX_ALTITUDE,
)


@pytest.fixture(scope="module")
def split():
    return S.load("split")  # 30 x 30 cells of 1 m, 8 headings, 15 steps


def test_paper_motion_model_is_eight_neighbours_and_one_heading_step(split):
    sc = split
    moves = sc.motion.translations(sc.world.grid_size)
    assert len(moves) == 9 and moves[0].tolist() == [0, 0]
    assert sorted(map(tuple, moves.tolist())) == sorted((dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1))
    assert sc.motion.heading_changes().tolist() == [0, -1, 1]


def test_start_state_uses_floor_and_truncated_heading(split):
    # config 0 rows: (15,1,0) (12,3,-1.5) (16,6,-3.1415) (19,3,1.5)
    sc = split
    assert sc.start_states(0).tolist() == [[15, 1, 0], [12, 3, 7], [16, 6, 5], [19, 3, 1]]


def test_with_robots_keeps_the_first_k():
    sc = S.load("large").with_robots(3)
    assert sc.n_robots == 3 and all(s.shape == (3, 4) for s in sc.starts)
    assert np.array_equal(sc.starts[4], S.load("large").starts[4][:3])


def test_loaded_values_are_frozen():
    sc = S.load("split")
    with pytest.raises(ValueError):  # read-only array
        sc.world.height_map[0, 0] = 3.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.name = "x"  # type: ignore[misc]


def test_named_camera_defaults_and_pose_limits():
    assert (DEFAULT_RENDER_SCALE, DEFAULT_NEAR, DEFAULT_FAR, MAX_ALTITUDE, MAX_ABS_YAW) == (0.1, 0.1, 1000.0,
                                                                                          1000.0, 100.0)
    cam = S.Camera(focal=2500, width=4000, height=3000, tilt=1.2)
    assert (cam.render_scale, cam.near, cam.far) == (DEFAULT_RENDER_SCALE, DEFAULT_NEAR, DEFAULT_FAR)
    assert cam.render_size == (400, 300) and cam.count_scale == 100.0


# ----------------------------------------------------------------------------------------------
# Bounds
# ----------------------------------------------------------------------------------------------


def test_state_and_pose_bounds_of_split(split):
    assert [(b.name, b.range_text, b.reason) for b in state_bounds(split)] == [
        ("x", "0..29", "off the map"), ("y", "0..29", "off the map"), ("heading", "0..7", "not a heading"),
        ("t", "0..14", "time step out of range")]
    assert [(b.name, b.range_text) for b in pose_bounds(split)] == [
        ("x", "0..30"), ("y", "0..30"), ("z", "0..1000"), ("yaw", "-100..100"), ("t", "0..14")]
    assert [b.name for b in pose_bounds(split, box=False)] == ["t"]
    assert pose_bounds(split, box=False, with_t=False) == ()


@pytest.mark.parametrize("rows, message", [
    ([[15, 1, 0, 0], [30, 2, 0, 0]], "states[1][0]: off the map: x must be in 0..29, got 30"),
    ([[-1, 1, 0, 0]], "states[0][0]: off the map: x must be in 0..29, got -1"),
    ([[1, -1, 0, 0]], "states[0][1]: off the map: y must be in 0..29, got -1"),
    ([[1, 1, 8, 0]], "states[0][2]: not a heading: heading must be in 0..7, got 8"),
    ([[1, 1, 0, 0], [1, 1, 0, 15]], "states[1][3]: time step out of range: t must be in 0..14, got 15"),
    # tie-break: the first column (in order) holding a bad value, then its first row
    ([[1, -1, 9, 0], [30, 1, 0, 0]], "states[1][0]: off the map: x must be in 0..29, got 30"),
], ids=["x-high", "x-negative", "y-negative", "heading", "t", "column-first"])
def test_check_states_names_the_column_and_the_first_bad_row(split, rows, message):
    with pytest.raises(BoundsError) as info:
        check_states(split, np.array(rows, dtype=np.int64))
    assert str(info.value) == message
    assert isinstance(info.value, ValueError)
    e = info.value
    assert f"states[{e.row}][{e.column}]: {e.detail}" == message and e.kind == "states"


def test_check_states_error_carries_its_place_and_value(split):
    with pytest.raises(BoundsError) as info:
        check_states(split, np.array([[1, 1, 0, 0], [1, 1, 0, 0], [1, 30, 0, 0]], dtype=np.int32))
    e = info.value
    assert (e.row, e.column, e.name, int(e.value)) == (2, 1, "y", 30)
    assert e.detail == "off the map: y must be in 0..29, got 30"


@pytest.mark.parametrize("states, message", [
    (np.array([[1.0, 2.0, 3.0, 4.0]]), "states must be an (n, 4) integer array x, y, heading, t; got float64 (1, 4)"),
    (np.array([1, 2, 3, 4]), "states must be an (n, 4) integer array x, y, heading, t; got int64 (4,)"),
    (np.array([[1, 2, 3]]), "states must be an (n, 4) integer array x, y, heading, t; got int64 (1, 3)"),
], ids=["float", "1-D", "n x 3"])
def test_check_states_rejects_the_wrong_shape_or_dtype(split, states, message):
    with pytest.raises(ValueError) as info:
        check_states(split, states)
    assert str(info.value) == message and not isinstance(info.value, BoundsError)


def test_check_states_accepts_the_corners_and_returns_the_array(split):
    a = np.array([[0, 0, 0, 0], [29, 29, 7, 14]], dtype=np.int32)
    assert check_states(split, a) is a
    assert check_states(split, np.zeros((0, 4), dtype=np.int64)).shape == (0, 4)


@pytest.mark.parametrize("rows, message", [
    ([[1, 2, 5, 0, 0], [-0.5, 2, 5, 0, 0]], "poses[1][0]: off the map: x must be in 0..30, got -0.5"),
    ([[1, 30.25, 5, 0, 0]], "poses[0][1]: off the map: y must be in 0..30, got 30.25"),
    ([[1, 2, 5000, 0, 0]], "poses[0][2]: altitude out of range: z must be in 0..1000, got 5000"),
    ([[1, 2, 5, -100.5, 0]], "poses[0][3]: yaw out of range: yaw must be in -100..100, got -100.5"),
    ([[1, 2, 5, 0, 15]], "poses[0][4]: time step out of range: t must be in 0..14, got 15"),
    ([[1, 2, 5000, 0, 0], [-1, 2, 5, 0, 0]], "poses[1][0]: off the map: x must be in 0..30, got -1"),
], ids=["x", "y", "z", "yaw", "t", "column-first"])
def test_check_poses_with_a_t_column_names_the_column_and_the_first_bad_row(split, rows, message):
    with pytest.raises(BoundsError) as info:
        check_poses(split, np.array(rows))
    assert str(info.value) == message and info.value.kind == "poses"


def test_check_poses_accepts_the_closed_box(split):
    rows = [[0, 0, 0, -100, 0], [30, 30, 1000, 100, 14]]
    out = check_poses(split, rows)
    assert out.dtype == np.float64 and out.tolist() == rows


def test_check_poses_reports_a_non_finite_value_first_in_row_major_order(split):
    nan, inf = np.float64("nan"), np.float64("inf")
    with pytest.raises(BoundsError) as info:
        check_poses(split, np.array([[1, 2, 5000, 0, 0], [1, nan, inf, 0, 0]]))
    assert str(info.value) == f"poses[1][1]: y must be a finite number, got {nan!r}"
    with pytest.raises(BoundsError) as info:
        check_poses(split, np.array([[1, 2, 5, 0, 0.5]]))
    assert str(info.value) == f"poses[0][4]: t must be an integer, got {np.float64(0.5)!r}"
    assert (info.value.row, info.value.column, info.value.name) == (0, 4, "t")


def test_check_poses_at_a_time_step(split):
    pose = np.array([[10.5, 5.5, 5.0, 0.0]])
    assert check_poses(split, pose, 2).tolist() == pose.tolist()
    with pytest.raises(BoundsError) as info:
        check_poses(split, [[10.5, 5.5, 5.0, 100.25]], 2)
    assert str(info.value) == "poses[0][3]: yaw out of range: yaw must be in -100..100, got 100.25"
    for t, message in ((15, "time step 15 out of range 0..14"), (-1, "time step -1 out of range 0..14"),
                       (2.0, "time step must be an integer, got 2.0"),
                       (True, "time step must be an integer, got True")):
        with pytest.raises(ValueError) as err:
            check_poses(split, pose, t)
        assert str(err.value) == message


def test_check_poses_without_the_box_lets_a_camera_stand_anywhere(split):
    far_off = np.array([[-50.0, 99.0, 5000.0, 300.0]])
    assert check_poses(split, far_off, 2, box=False).tolist() == far_off.tolist()
    with pytest.raises(BoundsError, match=r"^poses\[0\]\[4\]: time step out of range"):
        check_poses(split, [[-50.0, 99.0, 5000.0, 300.0, 15]], box=False)
    with pytest.raises(BoundsError, match=r"^poses\[0\]\[0\]: x must be a finite number"):
        check_poses(split, [[np.inf, 0, 0, 0]], 2, box=False)


@pytest.mark.parametrize("poses, t, message", [
    ([[1, 2, 5]], 2, "poses must be an (n, 4) array x, y, z, yaw; got shape (1, 3)"),
    ([1, 2, 5, 0], 2, "poses must be an (n, 4) array x, y, z, yaw; got shape (4,)"),
    ([[1, 2, 5, 0]], None, "poses must be an (n, 5) array x, y, z, yaw, t; got shape (1, 4)"),
], ids=["n x 3", "1-D", "no t column"])
def test_check_poses_rejects_the_wrong_shape(split, poses, t, message):
    with pytest.raises(ValueError) as info:
        check_poses(split, poses, t)
    assert str(info.value) == message and not isinstance(info.value, BoundsError)


def test_scenario_free_helpers_for_a_renderer():
    assert check_pose_array([[1, 2, 3, 4]]).dtype == np.float64
    assert check_time_step(np.int64(3), 4) == 3 and type(check_time_step(np.int64(3), 4)) is int
    with pytest.raises(ValueError, match=r"^time step 4 out of range 0\.\.3$"):
        check_time_step(4, 4)
