"""Requests -> parts, without a server or GL: splitting, answer-row indices, range checks, counts."""

from __future__ import annotations

import base64

import numpy as np
import pytest

from greedy_perspectives.service import MAX_QUERIES, RequestError, ViewGroup
from greedy_perspectives.service.parts import Part, check_counts, covers, group_parts, query_parts
from greedy_perspectives.service.schema import DensitiesRequest


def _b64(rows, dtype: str) -> str:
    return base64.b64encode(np.array(rows, dtype=dtype).tobytes()).decode()


def test_a_state_group_is_one_part_at_mixed_steps_with_its_answer_rows(split):
    parts, arrays = group_parts(split, [ViewGroup(robot=1, states=[[1, 2, 3, 4], [5, 6, 7, 0]])], offset=10)
    assert len(parts) == 1
    p = parts[0]
    assert (p.kind, p.t, p.camera) == ("states", -1, split.robots[1].camera)
    np.testing.assert_array_equal(p.rows, [[1, 2, 3, 4], [5, 6, 7, 0]])
    np.testing.assert_array_equal(p.index, [10, 11])
    assert arrays[0].dtype == np.int64 and arrays[0].shape == (2, 4)


def test_pose_rows_split_into_one_part_per_step_in_increasing_t_keeping_request_order(split):
    rows = [[1.0, 1, 5, 0, 3], [2.0, 1, 5, 0, 0], [3.0, 1, 5, 0, 3], [4.0, 1, 5, 0, 0]]
    parts, arrays = group_parts(split, [ViewGroup(robot=0, states=[]), ViewGroup(camera=2, poses=rows)])
    assert [(p.kind, p.t) for p in parts] == [("poses", 0), ("poses", 3)]  # the empty group has no part
    np.testing.assert_array_equal(parts[0].rows[:, 0], [2.0, 4.0])
    np.testing.assert_array_equal(parts[0].index, [1, 3])
    np.testing.assert_array_equal(parts[1].rows[:, 0], [1.0, 3.0])
    np.testing.assert_array_equal(parts[1].index, [0, 2])
    assert parts[0].rows.shape == (2, 4)  # t dropped: the part's t
    assert [a.shape for a in arrays] == [(0, 4), (4, 5)]


def test_query_objects_group_by_kind_and_camera_with_rows_after_the_groups(split):
    body = DensitiesRequest.model_validate({"queries": [
        {"robot": 0, "x": 1, "y": 1, "heading": 0, "t": 0},
        {"camera": 1, "x": 1.5, "y": 2.5, "z": 5, "yaw": 0, "t": 2},
        {"robot": 0, "x": 2, "y": 1, "heading": 1, "t": 3},
        {"robot": 3, "x": 3, "y": 1, "heading": 2, "t": 4}]})
    parts = query_parts(split, body.queries, offset=7)
    got = {(p.kind, p.camera, p.t): p.index.tolist() for p in parts}
    cams = split.robots
    assert got == {("states", cams[0].camera, -1): [7, 9], ("states", cams[3].camera, -1): [10],
                   ("poses", cams[1].camera, 2): [8]}


def test_covers_says_whether_a_part_is_the_whole_answer_in_order(split):
    cam = split.robots[0].camera
    whole = Part("states", cam, -1, np.zeros((3, 4), dtype=np.int64), np.arange(3))
    shuffled = Part("states", cam, -1, np.zeros((3, 4), dtype=np.int64), np.array([0, 2, 1]))
    assert covers(whole, 3) and not covers(whole, 4) and not covers(shuffled, 3)
    assert covers(Part("states", cam, -1, np.zeros((0, 4), dtype=np.int64), np.arange(0)), 0)


BAD = [  # (group, field, message): the first bad entry, lowest column first
    ({"robot": 0, "states": [[1, -1, 0, 0], [30, 1, 0, 0]]}, "views[0].states[1][0]",
     "off the map: x must be in 0..29, got 30"),
    ({"robot": 0, "states": [[1, 1, 0, 15]]}, "views[0].states[0][3]",
     "time step out of range: t must be in 0..14, got 15"),
    ({"robot": 0, "poses": [[1, 2, 5, 101, 0]]}, "views[0].poses[0][3]",
     "yaw out of range: yaw must be in -100..100, got 101"),
    ({"robot": 0, "poses": [[1, 2, -0.5, 0, 0]]}, "views[0].poses[0][2]",
     "altitude out of range: z must be in 0..1000, got -0.5"),
    ({"robot": 0, "poses": {"dtype": "float64", "shape": [2, 5],
                            "base64": _b64([[1, 2, 5, 0, 0], [1, 2, 5, 0, 0.5]], "<f8")}},
     "views[0].poses[1][4]", "t must be an integer, got np.float64(0.5)"),
    ({"robot": 0, "poses": {"dtype": "float64", "shape": [1, 5], "base64": _b64([[1, 2, np.inf, 0, 40]], "<f8")}},
     "views[0].poses[0][2]", "z must be a finite number, got np.float64(inf)"),  # before any range
    ({"robot": 0, "states": {"dtype": "int32", "shape": [1, 4], "base64": "AAAA"}}, "views[0].states.base64",
     "decodes to 3 bytes; shape [1, 4] of int32 needs 16"),
    ({"robot": 0, "states": {"dtype": "int32", "shape": [1, 4], "base64": "AA=A"}}, "views[0].states.base64",
     "not valid base64 (Discontinuous padding not allowed)"),
    ({"robot": 5, "states": [[1, 1, 0, 0]]}, "views[0].robot", "unknown robot 5; split has robots 0..3"),
]


@pytest.mark.parametrize("group,field,message", BAD, ids=[b[1] + " " + b[2].split(":")[0] for b in BAD])
def test_bad_rows_are_422_naming_the_first_bad_entry(split, group, field, message):
    with pytest.raises(RequestError) as info:
        group_parts(split, [ViewGroup.model_validate(group)])
    assert (info.value.status, info.value.field, info.value.message) == (422, field, f"{field}: {message}")


def test_query_objects_name_their_field_when_out_of_range(split):
    body = DensitiesRequest.model_validate({"queries": [{"robot": 0, "x": 1, "y": 1, "heading": 0, "t": 0},
                                                        {"robot": 0, "x": 1, "y": 1, "heading": 9, "t": 0}]})
    with pytest.raises(RequestError) as info:
        query_parts(split, body.queries, 0)
    assert info.value.field == "queries[1].heading"
    assert info.value.message == "queries[1].heading: not a heading: heading must be in 0..7, got 9"


def test_counts_refuse_batches_over_the_limit_with_413():
    ok = ViewGroup(robot=0, states=[[1, 1, 0, 0]] * 3)
    assert check_counts([ok, ok], extra=2) == [3, 3]
    binary = ViewGroup(robot=0, states={"dtype": "int32", "shape": [MAX_QUERIES + 1, 4], "base64": ""})
    with pytest.raises(RequestError) as info:
        check_counts([ok, binary])
    assert (info.value.status, info.value.field) == (413, "views[1].states")
    with pytest.raises(RequestError) as info:
        check_counts([ok], extra=MAX_QUERIES - 2)
    assert (info.value.status, info.value.field) == (413, "views")
    assert info.value.message == f"views: {MAX_QUERIES + 1} views in one request, the limit is {MAX_QUERIES}"
