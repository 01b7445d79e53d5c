"""The request models and error types on their own (no server): what they accept and refuse."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from greedy_perspectives.scenario import DEFAULT_FAR, DEFAULT_NEAR, DEFAULT_RENDER_SCALE, Camera
from greedy_perspectives.service import (
    CameraSpec,
    DensitiesRequest,
    ErrorBody,
    ImageRequest,
    PoseQuery,
    RequestError,
    ServiceBusy,
    StateQuery,
    ViewGroup,
)
from greedy_perspectives.service.schema import BinaryStates


def _loc(exc: ValidationError) -> tuple:
    return tuple(exc.errors()[0]["loc"])


def test_an_inline_camera_has_the_scenario_defaults_and_becomes_the_same_camera():
    spec = CameraSpec(focal=2500.0, width=4000, height=3000, tilt=1.4)
    assert (spec.render_scale, spec.near, spec.far) == (DEFAULT_RENDER_SCALE, DEFAULT_NEAR, DEFAULT_FAR)
    assert spec.to_camera() == Camera(focal=2500.0, width=4000, height=3000, tilt=1.4)


@pytest.mark.parametrize("fields,needle", [
    ({"near": 5.0, "far": 1.0}, "far (1) must be greater than near (5)"),
    ({"width": 40000}, "renders 4000 x 300 px; at most 2048 px a side"),
    ({"render_scale": 0}, "greater than 0"),
], ids=["far-before-near", "too-large", "zero-scale"])
def test_an_inline_camera_refuses_what_cannot_render(fields, needle):
    with pytest.raises(ValidationError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        CameraSpec.model_validate({"focal": 2500.0, "width": 4000, "height": 3000, "tilt": 1.4, **fields})


@pytest.mark.parametrize("value", [True, "3", 3.0, 2 ** 31], ids=["bool", "string", "float", "past-int32"])
def test_integers_are_strict_json_integers_of_32_bits(value):
    with pytest.raises(ValidationError) as info:
        ViewGroup.model_validate({"robot": value, "states": []})
    assert _loc(info.value)[0] == "robot"


def test_a_view_group_has_exactly_one_camera_and_one_kind_of_rows():
    with pytest.raises(ValidationError, match="exactly one of 'robot' or 'camera'"):
        ViewGroup.model_validate({"robot": 0, "camera": 1, "states": []})
    with pytest.raises(ValidationError, match="exactly one of 'states' or 'poses'"):
        ViewGroup.model_validate({"robot": 0, "states": [], "poses": []})
    rows = ViewGroup.model_validate({"camera": 2, "poses": [[1.5, 2.5, 5, 0.1, 3]]})
    assert (rows.kind, rows.n) == ("poses", 1)
    binary = ViewGroup.model_validate({"robot": 0, "states": {"dtype": "int32", "shape": [7, 4], "base64": ""}})
    assert isinstance(binary.rows, BinaryStates) and (binary.kind, binary.n) == ("states", 7)


def test_query_objects_are_states_when_they_have_a_heading_and_poses_otherwise():
    body = DensitiesRequest.model_validate({"queries": [{"robot": 0, "x": 1, "y": 2, "heading": 3, "t": 4},
                                                        {"camera": 1, "x": 1, "y": 2, "z": 5, "yaw": 0, "t": 4}]})
    assert [type(q) for q in body.queries] == [StateQuery, PoseQuery] and body.format == "json"
    with pytest.raises(ValidationError):
        DensitiesRequest.model_validate({"queries": [{"robot": 0, "x": 1, "y": 2, "z": 5, "yaw": float("nan"),
                                                      "t": 0}]})


def test_an_image_request_has_exactly_one_of_state_or_pose_and_a_bounded_scale():
    assert ImageRequest.model_validate({"robot": 0, "state": [1, 2, 3], "t": 0}).scale == 1.0
    with pytest.raises(ValidationError, match="exactly one of 'state' or 'pose'"):
        ImageRequest.model_validate({"robot": 0, "state": [1, 2, 3], "pose": [1, 2, 5, 0], "t": 0})
    with pytest.raises(ValidationError):
        ImageRequest.model_validate({"robot": 0, "state": [1, 2, 3], "t": 0, "scale": 17})


def test_errors_carry_status_field_and_a_message_that_starts_with_the_field():
    err = RequestError(422, "views[0].robot", "unknown robot 9")
    assert (err.status, err.field, err.message) == (422, "views[0].robot", "views[0].robot: unknown robot 9")
    busy = ServiceBusy("the service is shutting down")
    assert (busy.status, busy.field, busy.message) == (503, "service", "service: the service is shutting down")
    assert set(ErrorBody.model_fields) == {"status", "field", "message"}
