"""The wire codec on its own: exact round trips, refusals naming the key, view groups, PNG, imports."""

from __future__ import annotations

import base64
import subprocess
import sys
import zlib

import numpy as np
import pytest

from greedy_perspectives import wire
from greedy_perspectives.render.png import encode_png
from greedy_perspectives.scenario import Camera


@pytest.mark.parametrize("dtype,values", [
    ("int32", [[0, 29, 7, 14], [-2 ** 31, 2 ** 31 - 1, 0, 1]]),
    ("float64", [[1.5, 2.25, 5.0, -3.141592653589793, 4.0], [np.nextafter(0.0, 1.0), 1e300, 0.0, -0.0, 14.0]]),
    ("float32", [[np.float32(1 / 3), np.float32(6.7e5)], [np.float32(1e-40), 0.0]]),
])
def test_base64_arrays_round_trip_exactly_and_little_endian(dtype, values):
    a = np.array(values, dtype=wire.DTYPES[dtype])
    enc = wire.encode_array(a, dtype)
    assert enc["dtype"] == dtype and enc["shape"] == list(a.shape)
    assert base64.b64decode(enc["base64"]) == a.astype(wire.DTYPES[dtype].newbyteorder("<")).tobytes()
    back = wire.decode_array(enc, validate=True)
    assert back.dtype == wire.DTYPES[dtype] and np.array_equal(back.view(np.uint8), a.view(np.uint8))


@pytest.mark.parametrize("obj,key,message", [
    ({"dtype": "int32", "shape": [1, 4], "base64": "!!!!"}, "base64", "not valid base64"),
    ({"dtype": "int32", "shape": [1, 4], "base64": "AAAAAAA"}, "base64", "not valid base64"),
    ({"dtype": "int32", "shape": [2, 4], "base64": base64.b64encode(bytes(16)).decode()}, "base64",
     "decodes to 16 bytes; shape [2, 4] of int32 needs 32"),
    ({"dtype": "int64", "shape": [1, 4], "base64": ""}, "dtype", "must be one of int32, float64, float32"),
    ({"dtype": "int32", "shape": [-1, 4], "base64": ""}, "shape", "entries must be >= 0"),
])
def test_decoding_refuses_bad_arrays_naming_the_key(obj, key, message):
    with pytest.raises(wire.WireError) as info:
        wire.decode_array(obj, validate=True)
    assert info.value.key == key and message in info.value.message and isinstance(info.value, ValueError)


def test_answers_decode_from_every_form_to_the_same_float32_bits():
    a = np.array([[0.1, 2.5e5, 0.0], [7.0, 1e-7, 3.4e38]], dtype=np.float32)
    for obj in (wire.encode_answer(a, "base64"), wire.encode_answer(a, "json").tolist()):
        got = wire.decode_answer(obj, 3)
        assert got.dtype == np.float32 and np.array_equal(got.view(np.uint32), a.view(np.uint32))
        got[0, 0] = 1.0  # a fresh, writable array
    assert wire.decode_answer([], 3).shape == (0, 3)
    body, n_faces = wire.binary_answer(a)
    assert n_faces == 3 and bytes(body) == a.astype("<f4").tobytes()
    back = wire.decode_binary(bytearray(body), n_faces)
    assert np.array_equal(back.view(np.uint32), a.view(np.uint32)) and back.flags.writeable


def test_rows_split_into_groups_then_the_rest_without_copies():
    a = np.arange(12.0).reshape(6, 2)
    groups, rest = wire.split_rows(a, [2, 0, 3])
    assert [g.shape[0] for g in groups] == [2, 0, 3] and rest.shape == (1, 2)
    assert np.shares_memory(groups[2], a) and rest[0, 0] == 10.0


def test_state_views_go_as_int32_base64_unless_a_value_needs_more_bits():
    rows = np.array([[15, 1, 0, 0], [3, 4, 7, 14]])
    group = wire.StateViews(2, rows).to_json(binary=True)
    assert group["robot"] == 2 and np.array_equal(wire.decode_array(group["states"]), rows)
    wide = wire.StateViews(0, [[2 ** 40, 1, 0, 0]]).to_json(binary=True)
    assert wide["states"].tolist() == [[2 ** 40, 1, 0, 0]]  # JSON, for the server to name
    with pytest.raises(ValueError, match="states must be integers"):
        wire.StateViews(0, [[1.5, 1, 0, 0]]).to_json()


def test_pose_views_carry_t_as_an_integer_and_check_their_shape():
    p = wire.PoseViews(1, [[1.5, 2.5, 5.0, 0.25]], t=3)
    assert p.rows() == [[1.5, 2.5, 5.0, 0.25, 3]] and isinstance(p.rows()[0][4], int)
    assert np.array_equal(wire.decode_array(p.to_json(binary=True)["poses"]), [[1.5, 2.5, 5.0, 0.25, 3.0]])
    with pytest.raises(ValueError, match="time step column must hold integers"):
        wire.PoseViews(0, [[1, 2, 5, 0, 0.5]]).array()
    with pytest.raises(ValueError, match=r"with t, poses must be \(n, 4\)"):
        wire.PoseViews(0, [[1, 2, 5, 0, 0]], t=0).array()


def test_view_groups_take_the_camera_first_as_the_client_calls_do_and_errors_name_the_argument():
    one = wire.StateViews(0, [15, 1, 0, 0]).to_json()  # the example: one row, robot first
    assert one["robot"] == 0 and one["states"].tolist() == [[15, 1, 0, 0]]
    assert wire.StateViews(robot=1, states=[[15, 1, 0, 0]]).to_json()["robot"] == 1
    cam = Camera(focal=2000.0, width=4000, height=3000, tilt=1.3)
    assert wire.StateViews(cam, [[15, 1, 0, 0]]).to_json()["camera"]["focal"] == 2000.0
    with pytest.raises(TypeError, match=r"StateViews\(robot, states\): the first argument is the robot .* "
                                        r"got list \(1, 4\)"):
        wire.StateViews([[15, 1, 0, 0]], 0)  # the old order
    with pytest.raises(TypeError, match=r"PoseViews\(camera, poses\): the first argument is the camera"):
        wire.PoseViews([[1.0, 2.0, 5.0, 0.0, 0]])
    with pytest.raises(ValueError, match=r"states must be \(n, 4\) rows x, y, heading, t; got shape \(3,\)"):
        wire.StateViews(0, [15, 1, 0]).to_json()
    with pytest.raises(TypeError, match="exactly one of robot"):
        wire.StateViews(0, [[15, 1, 0, 0]], camera=cam)


def test_cameras_are_named_by_index_or_given_inline():
    cam = Camera(focal=2000.0, width=4000, height=3000, tilt=1.3)
    assert wire.camera_json(np.int64(2)) == 2
    inline = wire.camera_json(cam)
    assert inline["focal"] == 2000.0 and inline["render_scale"] == cam.render_scale and "render_size" not in inline
    assert wire.camera_json({"focal": 1.0, "render_size": [1, 1]}) == {"focal": 1.0}
    with pytest.raises(TypeError):
        wire.camera_json(True)


def test_png_answers_decode_to_the_rendered_pixels():
    rgb = np.random.default_rng(0).integers(0, 256, (5, 7, 3), dtype=np.uint8)
    assert np.array_equal(wire.decode_png(encode_png(rgb)), rgb)
    with pytest.raises(ValueError, match="not a PNG"):
        wire.decode_png(b"GIF89a")
    raw = zlib.compress(b"\x01" + bytes(3))  # one row, one pixel, filter 1
    png = encode_png(np.zeros((1, 1, 3), dtype=np.uint8)).replace(zlib.compress(bytes(4), 6), raw)
    with pytest.raises(ValueError, match="row filters other than 0"):
        wire.decode_png(png)


def test_the_codec_imports_only_the_standard_library_and_numpy():
    code = ("import sys; before = set(sys.modules); import greedy_perspectives.wire; "
            "new = {m.split('.')[0] for m in set(sys.modules) - before}; print(' '.join(sorted(new)))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    third_party = set(r.stdout.split()) - set(sys.stdlib_module_names) - {"numpy", "greedy_perspectives"}
    assert not third_party, third_party
