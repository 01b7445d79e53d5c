"""The in-process reward oracle (oracle/core.py): densities from real renders, the memory memo,
cache keys, the first-person image, input checks, the protocol and its warnings.

Oracles are used one at a time (``with``): each owns a renderer, hence a GL context.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import greedy_perspectives
from greedy_perspectives import rewards
from greedy_perspectives import scenario as scenario_mod
from greedy_perspectives.camera import state_poses
from greedy_perspectives.oracle import DensityOracle, RewardOracle, marginal_gain, view_reward
from greedy_perspectives.oracle.key import CODE_FILES, code_digest
from greedy_perspectives.oracle.memo import _pose_key, _pose_keys
from greedy_perspectives.render.programs import shader_digest

from .oracle_world import TIMES, states_near_actors

# ------------------------------------------------------------------------------------------------
# densities
# ------------------------------------------------------------------------------------------------


def test_densities_are_counts_times_count_scale_over_face_area(split, split_renderer):
    st = states_near_actors(split, TIMES, 40, seed=1)
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        for robot in (0, 1):  # tilt 1.2 and 1.4
            cam = split.robots[robot].camera
            assert cam.count_scale == 100.0  # 4000 x 3000 rendered at 400 x 300
            d = o.densities(robot, st)
            assert d.dtype == np.float32 and d.shape == (len(st), 24)
            expected = np.zeros(d.shape)
            for t in TIMES:
                rows = st[:, 3] == t
                counts = o.renderer.counts(cam, state_poses(split.world, 8, st[rows, :3]), t)
                expected[rows] = counts * 100.0 / o.face_areas
            np.testing.assert_allclose(d, expected, rtol=1e-6)
            assert (d > 0).any(axis=1).sum() >= 15  # many views see something
            assert np.array_equal(d[-5:], d[:5])  # duplicates answered alike


def test_second_query_is_a_memory_hit_with_identical_values(split, split_renderer):
    st = states_near_actors(split, TIMES, 30, seed=2)
    n_unique = len(np.unique(st, axis=0))
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        first = o.densities(1, st)
        assert o.stats.misses == len(st) and o.stats.hits == 0
        calls = o.stats.render_calls
        second = o.densities(1, st)
        assert o.stats.hits == len(st) and o.stats.misses == len(st)
        assert o.stats.render_calls == calls
    assert np.array_equal(first, second)
    assert n_unique < len(st)


def test_densities_at_continuous_pose_equals_densities_of_the_same_discrete_state(split, split_renderer):
    st = states_near_actors(split, (2, 9), 25, seed=6)
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        for robot in (0, 1):
            d = o.densities(robot, st)
            for t in (2, 9):
                rows = st[:, 3] == t
                poses = state_poses(split.world, split.motion.headings, st[rows, :3])
                assert np.array_equal(o.densities_at(robot, poses, t), d[rows])
            assert (d > 0).any()


def test_states_at_another_altitude_equal_densities_at_and_have_their_own_memo(split, split_renderer, tmp_path):
    st = states_near_actors(split, (2, 9), 25, seed=7)
    with RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer) as o:
        for z in (3.0, 7.0):
            d = o.densities(0, st, altitude=z)
            for t in (2, 9):
                rows = st[:, 3] == t
                poses = state_poses(split.world, split.motion.headings, st[rows, :3], altitude=z)
                assert poses[0, 2] == z
                assert np.array_equal(o.densities_at(0, poses, t), d[rows])
            assert (d > 0).any()
        flight = o.densities(0, st)
        assert np.array_equal(o.densities(0, st, altitude=split.world.flight_altitude), flight)
        assert not np.array_equal(o.densities(0, st, altitude=3.0), flight)
        keys = {o.camera_key(o.camera_of(0), altitude=z) for z in (None, 3.0, 5.0, 7.0)}
        assert len(keys) == 3  # 5 m is the flight altitude: the plain key
        flight_key = o.camera_key(o.camera_of(0))
        def tables_of_robot_0():
            return sum(o._camera_of_key[k] == flight_key for k in o._tables)
        assert tables_of_robot_0() == 3  # the flight altitude, 3 m and 7 m
        o.forget(0)
        assert tables_of_robot_0() == 0
    with RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer) as again:  # from disk
        calls = again.stats.render_calls
        assert np.array_equal(again.densities(0, st, altitude=7.0), d)
        assert again.stats.render_calls == calls


def test_one_altitude_per_row_equals_a_query_per_altitude(split, split_renderer, tmp_path):
    st = states_near_actors(split, (2, 9), 30, seed=9)
    z = np.array([3.0, 5.0, 7.0])[np.arange(len(st)) % 3]
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        mixed = o.densities(0, st, altitude=z)
        assert o.stats.misses == len(st) and o.stats.hits == 0  # every row of a cold query (duplicates too)
        calls = o.stats.render_calls
        assert calls == sum(len(np.unique(st[z == v][:, 3])) for v in (3.0, 5.0, 7.0))  # a job per altitude and step
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        for v in (3.0, 5.0, 7.0):
            assert np.array_equal(mixed[z == v], o.densities(0, st[z == v], altitude=v))
        assert np.array_equal(mixed[z == 5.0], o.densities(0, st[z == 5.0]))  # 5 m: the flight altitude


def test_actors_at_explicit_poses_with_one_altitude_per_row_equal_densities_at(split, split_renderer):
    st = states_near_actors(split, (6,), 20, seed=10)
    moved = np.stack([a.trajectory[6] for a in split.actors])
    moved[:, :2] += (1.5, 1.0)  # no stored step: the posed tables answer
    z = np.where(np.arange(len(st)) % 2 == 0, 3.0, 7.0)
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        got = o.densities(0, st, actors=moved, altitude=z)
        for v in (3.0, 7.0):
            poses = state_poses(split.world, split.motion.headings, st[z == v, :3], altitude=v)
            assert np.array_equal(got[z == v], o.densities_at(0, poses, 6, actors=moved))
        assert got.sum() > 0 and not np.array_equal(got, o.densities(0, st, altitude=z))  # the move shows


@pytest.mark.parametrize("altitude", [np.array([3.0, np.nan]), np.array([3.0]), np.array([[3.0, 5.0]]),
                                      np.array(["3", "5"])])
def test_a_bad_altitude_array_raises_value_error(split, altitude):
    with RewardOracle(split, cache_dir=False) as o:
        with pytest.raises(ValueError, match="one finite number per state"):
            o.densities(0, [[1, 1, 0, 0], [2, 2, 0, 0]], altitude=altitude)


@pytest.mark.parametrize("altitude", [float("nan"), float("inf"), "7", True])
def test_a_bad_altitude_raises_value_error(split, altitude):
    with RewardOracle(split, cache_dir=False) as o:
        with pytest.raises(ValueError, match="altitude must be a finite number of metres"):
            o.densities(0, [[1, 1, 0, 0]], altitude=altitude)


# ------------------------------------------------------------------------------------------------
# cache keys
# ------------------------------------------------------------------------------------------------


def test_camera_key_differs_by_tilt_and_is_shared_by_robots_with_the_same_camera(split, split_renderer):
    o = RewardOracle(split, cache_dir=False, renderer=split_renderer)
    cams = [r.camera for r in split.robots]
    assert cams[0].tilt == 1.2 and cams[1].tilt == cams[2].tilt == 1.4
    assert o.camera_key(cams[0]) != o.camera_key(cams[1])
    assert o.camera_key(cams[1]) == o.camera_key(cams[2]) == o.camera_key(cams[3])
    st = states_near_actors(split, (5,), 20, seed=5)
    with o:
        a = o.densities(1, st)
        misses = o.stats.misses
        b = o.densities(2, st)  # robot 2 shares robot 1's camera: all hits
        assert o.stats.misses == misses
        c = o.densities(0, st)  # robot 0's camera differs: rendered
        assert o.stats.misses == misses + len(st)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_camera_key_changes_with_the_height_map(split, scenario_copy):
    folder, data, write = scenario_copy("split")
    hm = np.load(folder / "map.npy")
    hm[0, 0] += 0.5
    np.save(folder / "map.npy", hm)
    changed = scenario_mod.load(write())
    cam = split.robots[1].camera
    k0 = RewardOracle(split, cache_dir=False).camera_key(cam)
    assert RewardOracle(changed, cache_dir=False).camera_key(cam) != k0
    hm[0, 0] -= 0.5
    np.save(folder / "map.npy", hm)
    # restored: the key depends on the content, not on where the scenario lives
    assert RewardOracle(scenario_mod.load(folder / "scenario.yaml"), cache_dir=False).camera_key(cam) == k0


def test_camera_key_changes_with_an_actor_trajectory(split, scenario_copy):
    folder, data, write = scenario_copy("split")
    data["actors"][0]["trajectory"][3][0] += 0.25
    changed = scenario_mod.load(write())
    cam = split.robots[1].camera
    assert (RewardOracle(changed, cache_dir=False).camera_key(cam)
            != RewardOracle(split, cache_dir=False).camera_key(cam))


# ------------------------------------------------------------------------------------------------
# input checks
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("states", [
    np.array([[1, 2, 3]]), np.array([1, 2, 3, 4]), np.zeros((2, 4, 1), dtype=np.int64),
    np.array([[1.0, 2.0, 3.0, 4.0]]), np.array([[1.5, 2, 3, 4]]),
    np.array([[30, 2, 3, 4]]), np.array([[-1, 2, 3, 4]]), np.array([[1, 30, 3, 4]]), np.array([[1, -1, 3, 4]]),
    np.array([[1, 2, 8, 4]]), np.array([[1, 2, -1, 4]]), np.array([[1, 2, 3, 15]]), np.array([[1, 2, 3, -1]]),
], ids=["n x 3", "1-D", "3-D", "float dtype", "non-integer", "x high", "x negative", "y high", "y negative",
        "heading high", "heading negative", "t high", "t negative"])
def test_bad_states_raise_value_error(split, states):
    o = RewardOracle(split, cache_dir=False)
    with pytest.raises(ValueError):
        o.densities(1, states)
    assert o._renderer is None and o.stats.misses == 0  # rejected before any rendering


@pytest.mark.parametrize("robot", [4, -1, 10, True, 1.0, "1"])
def test_robot_index_out_of_range_raises_value_error(split, robot):
    o = RewardOracle(split, cache_dir=False)
    with pytest.raises(ValueError, match="robot"):
        o.densities(robot, np.array([[10, 5, 0, 2]]))
    with pytest.raises(ValueError, match="robot"):
        o.densities_at(robot, np.array([[10.5, 5.5, 5.0, 0.0]]), 2)


@pytest.mark.parametrize("poses,t", [
    (np.array([[10.5, 5.5, np.nan, 0.0]]), 2), (np.array([[np.inf, 5.5, 5.0, 0.0]]), 2),
    (np.array([[10.5, 5.5, 5.0]]), 2), (np.array([10.5, 5.5, 5.0, 0.0]), 2),
    (np.array([[10.5, 5.5, 5.0, 0.0]]), 15), (np.array([[10.5, 5.5, 5.0, 0.0]]), -1),
    (np.array([[10.5, 5.5, 5.0, 0.0]]), 2.0),
], ids=["nan", "inf", "n x 3", "1-D", "t high", "t negative", "t float"])
def test_bad_poses_raise_value_error(split, poses, t):
    o = RewardOracle(split, cache_dir=False)
    with pytest.raises(ValueError):
        o.densities_at(1, poses, t)
    assert o._renderer is None


# ------------------------------------------------------------------------------------------------
# the first-person image
# ------------------------------------------------------------------------------------------------

OUTSIDE = np.array([15.5, 1.5, 5.0, 0.3])  # above the ground, looking at the actors
INSIDE = np.array([8.5, 10.5, 3.0, 0.0])  # inside the 7 m map box of cell (8, 10)


def test_image_is_the_renderers_colour_view_and_blind_inside_a_box_is_black(split, split_renderer):
    cam = split.robots[0].camera
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        img = o.image(0, OUTSIDE, 3)
        assert img.dtype == np.uint8 and img.shape == (cam.render_size[1], cam.render_size[0], 3)
        assert np.array_equal(img, o.renderer.image(cam, OUTSIDE, 3))
        assert np.array_equal(o.image(cam, OUTSIDE, 3, inside="near-clip"), img)
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 3  # sky, ground, map, actors
        small = o.image(cam, OUTSIDE, 3, size=(40, 30))
        assert small.shape == (30, 40, 3) and np.array_equal(small, o.renderer.image(cam, OUTSIDE, 3, size=(40, 30)))
        assert o.renderer.inside_obstacle(INSIDE[None])[0]
        blind = o.image(0, INSIDE, 3)
        assert blind.shape == img.shape and not blind.any()
        near = o.image(0, INSIDE, 3, inside="near-clip")
        assert near.any() and np.array_equal(near, o.renderer.image(cam, INSIDE, 3))
        assert o.stats.misses == 0  # images are not density queries


@pytest.mark.parametrize("kwargs, match", [
    ({"pose": OUTSIDE, "t": 3, "inside": "open"}, "inside"), ({"pose": OUTSIDE[:3], "t": 3}, "poses"),
    ({"pose": np.array([15.5, 1.5, np.nan, 0.0]), "t": 3}, "finite"), ({"pose": OUTSIDE, "t": 15}, "time step"),
    ({"pose": OUTSIDE, "t": 2.0}, "time step"), ({"pose": OUTSIDE, "t": True}, "time step"),
], ids=["inside", "short pose", "nan", "t high", "t float", "t bool"])
def test_image_rejects_bad_input_before_rendering(split, kwargs, match):
    o = RewardOracle(split, cache_dir=False)
    with pytest.raises(ValueError, match=match):
        o.image(0, **kwargs)
    with pytest.raises(ValueError, match="robot"):
        o.image(7, OUTSIDE, 3)
    assert o._renderer is None


# ------------------------------------------------------------------------------------------------
# the protocol, the memo and the public helpers
# ------------------------------------------------------------------------------------------------


def test_reward_oracle_implements_the_density_oracle_protocol(split):
    o = RewardOracle(split, cache_dir=False)
    assert isinstance(o, DensityOracle)
    assert o.n_faces == 24 and o.face_areas.shape == (24,) and o.face_areas.dtype == np.float64
    assert o.face_actor.dtype == np.int64 and o.face_actor.tolist() == [0] * 12 + [1] * 12
    assert (o.face_areas > 0).all() and o.stats.hits == o.stats.misses == 0
    assert not isinstance(object(), DensityOracle)


def test_reward_maths_re_exported_from_the_oracle_is_the_rewards_module():
    assert view_reward is rewards.view_reward and marginal_gain is rewards.marginal_gain
    assert RewardOracle.view_reward is rewards.view_reward and RewardOracle.marginal_gain is rewards.marginal_gain
    from greedy_perspectives.oracle import (  # noqa: F401
        CACHE_ENV,
        INSIDE_MODES,
        RENDERER_VERSION,
        OracleStats,
        _read_chunk,
        default_cache_dir,
    )
    assert INSIDE_MODES == ("blind", "near-clip") and CACHE_ENV == "GREEDY_PERSPECTIVES_CACHE"


def test_camera_key_is_the_documented_hash_so_existing_caches_stay_valid(split):
    import hashlib
    import json

    from greedy_perspectives.oracle import RENDERER_VERSION
    from greedy_perspectives.render.renderer import shader_digest as renderer_digest

    assert renderer_digest is shader_digest  # one home for the shader digest
    o = RewardOracle(split, cache_dir=False)
    cam = split.robots[0].camera
    desc = {"version": RENDERER_VERSION, "geometry": o.geometry.digest(), "shaders": shader_digest(),
            "code": code_digest(),
            "camera": [cam.focal, cam.width, cam.height, cam.tilt, cam.render_scale, cam.near, cam.far],
            "grid": [split.world.grid_size, split.world.flight_altitude, split.motion.headings]}
    assert o.camera_key(cam) == hashlib.sha256(json.dumps(desc, sort_keys=True).encode()).hexdigest()
    desc["inside"] = "near-clip"
    assert o.camera_key(cam, "near-clip") == hashlib.sha256(json.dumps(desc, sort_keys=True).encode()).hexdigest()
    with pytest.raises(ValueError, match="inside must be one of"):
        o.camera_key(cam, "see-through")


def test_lookup_memo_size_and_forget(split, split_renderer, tmp_path):
    st = states_near_actors(split, (4,), 10, seed=8)
    n = len(np.unique(st, axis=0))
    poses = np.array([[12.3, 4.1, 5.0, 0.7]])
    with RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer) as o:
        assert o.lookup(1, st) is None and o.memo_size(1) == (0, 0)
        d = o.densities(1, st)
        o.densities_at(1, poses, 4)
        hits = o.stats.hits
        assert np.array_equal(o.lookup(1, st), d) and o.stats.hits == hits  # lookups do not count
        assert o.lookup(0, st) is None  # robot 0 has another camera
        assert o.lookup(1, np.array([[0, 0, 0, 0]])) is None
        assert o.memo_size(1) == (n, 1) and o.memo_size(2) == (n, 1)  # robot 2 shares the camera
        o.forget(1, poses_only=True)
        assert o.memo_size(1) == (n, 0)
        o.forget(1)
        assert o.memo_size(1) == (0, 0) and o.lookup(1, st) is None
        calls = o.stats.render_calls
        assert np.array_equal(o.densities(1, st), d) and np.array_equal(o.densities_at(1, poses, 4)[0],
                                                                        o.densities_at(1, poses, 4)[0])
        assert o.stats.render_calls == calls  # reloaded from disk, not rendered


def test_an_unwritable_cache_is_logged_once_and_planning_goes_on(split, split_renderer, tmp_path, caplog):
    (tmp_path / "file").write_text("not a folder")
    st = np.array([[17, 2, 2, 0], [15, 2, 2, 1]])
    caplog.set_level(logging.WARNING, logger="greedy_perspectives.oracle")
    with RewardOracle(split, cache_dir=tmp_path / "file" / "cache", renderer=split_renderer) as o:
        d = o.densities(1, st)
        assert o.cache_dir is None  # the disk cache is off from here on
        assert np.array_equal(o.densities(1, st[::-1]), d[::-1])
    msgs = [r.getMessage() for r in caplog.records if r.name == "greedy_perspectives.oracle"]
    assert len(msgs) == 1 and msgs[0].startswith("greedy-perspectives: cannot write the oracle cache in ")
    caplog.clear()
    with RewardOracle(split, cache_dir=tmp_path / "file" / "cache", quiet=True, renderer=split_renderer) as q:
        assert np.array_equal(q.densities(1, st), d)
    assert not [r for r in caplog.records if r.name == "greedy_perspectives.oracle"]


def test_default_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    from greedy_perspectives.oracle import CACHE_ENV, default_cache_dir

    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "here"))
    assert default_cache_dir() == tmp_path / "here"
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "greedy-perspectives"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert default_cache_dir() == Path(os.path.expanduser("~")) / ".cache" / "greedy-perspectives"


# every input that decides an answer changes the key (the cache must never serve a stale answer)


@pytest.mark.parametrize("field, value", [
    ("focal", 2400.0), ("width", 4001), ("height", 2999), ("tilt", 1.3), ("render_scale", 0.2),
    ("near", 0.2), ("far", 900.0)])
def test_camera_key_changes_with_every_camera_parameter(split, field, value):
    o = RewardOracle(split, cache_dir=False)
    cam = split.robots[1].camera
    assert getattr(cam, field) != value
    assert o.camera_key(dataclasses.replace(cam, **{field: value})) != o.camera_key(cam)


def test_camera_key_changes_with_the_inside_mode(split):
    o = RewardOracle(split, cache_dir=False)
    cam = split.robots[1].camera
    assert o.camera_key(cam, "near-clip") != o.camera_key(cam, "blind") == o.camera_key(cam)


def test_camera_key_changes_with_the_shader_sources(split, monkeypatch):
    from greedy_perspectives.render import programs

    cam = split.robots[1].camera
    k0 = RewardOracle(split, cache_dir=False).camera_key(cam)
    plain = programs.shader_source
    monkeypatch.setattr(programs, "shader_source",
                        lambda name, defines=(): plain(name, defines) + ("// edit\n" if name == "count.comp" else ""))
    assert RewardOracle(split, cache_dir=False).camera_key(cam) != k0


def _package_copy(tmp_path):
    """A copy of the package's CODE_FILES under ``tmp_path`` (what code_digest reads)."""
    src = Path(greedy_perspectives.__file__).parent
    for name in CODE_FILES:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(src / name, tmp_path / name)
    return tmp_path


@pytest.mark.parametrize("name", CODE_FILES)
def test_camera_key_changes_when_the_code_that_decides_the_answer_changes(split, tmp_path, monkeypatch, name):
    from greedy_perspectives.oracle import key

    cam = split.robots[1].camera
    k0 = RewardOracle(split, cache_dir=False).camera_key(cam)
    root = _package_copy(tmp_path)
    monkeypatch.setattr(key, "_package_root", lambda: root)
    assert code_digest() == key.code_digest() and RewardOracle(split, cache_dir=False).camera_key(cam) == k0
    with open(root / name, "a") as fh:
        fh.write("\n# a culling or renderer edit without a RENDERER_VERSION bump\n")
    assert RewardOracle(split, cache_dir=False).camera_key(cam) != k0


def test_code_files_cover_every_package_module_the_renderer_uses():
    """A new module the renderer or the culling imports must join CODE_FILES or be listed here with why."""
    import ast

    excluded = {"scenario",  # Camera/World values: their numbers are in the key (camera, geometry digest)
                "render/context.py", "render/palette.py",  # GL context creation; colours of images only
                "render/images.py",  # first-person colour images: never part of a density answer
                "render/programs.py",  # shader loading: the shader digest is in the key
                "rewards.py", "oracle/protocol.py",  # reward maths on top of answers; the interface types
                "oracle/store.py",  # the chunk file format: its own magic and header checks
                "oracle/pool.py",  # runs renderer.py's counts in a second process (test_oracle_pool.py: equal)
                "oracle/key.py"}  # the cache key itself (CODE_FILES, code_digest): decides no answer
    root = Path(greedy_perspectives.__file__).parent
    for name in CODE_FILES:
        pkg = (root / name).parent
        for node in ast.walk(ast.parse((root / name).read_text())):
            if isinstance(node, ast.ImportFrom) and node.level > 0:
                base = pkg
                for _ in range(node.level - 1):
                    base = base.parent
                mod = base.joinpath(*(node.module or "").split("."))
                rel = mod.relative_to(root).as_posix()
                target = rel if mod.is_dir() else rel + ".py"
                assert target in CODE_FILES or target in excluded or rel in excluded, (
                    f"{name} imports {target}: add it to CODE_FILES or explain the exclusion")


def test_pose_keys_in_one_pass_are_the_bytes_of_one_key_per_pose():
    rng = np.random.default_rng(5)
    poses = rng.uniform(-40, 40, (300, 4))
    poses[0] = [-0.0, 0.0, 1e-300, -3.0]  # signed zero and a subnormal keep their own bytes
    keys = _pose_keys(7, poses)
    assert keys == [_pose_key(7, p) for p in poses] and len(set(keys)) == 300
    assert _pose_keys(7, poses.astype(np.float32)) == [_pose_key(7, p) for p in poses.astype(np.float32)]
    assert _pose_keys(7, poses[:0]) == [] and _pose_keys(8, poses[:1]) != _pose_keys(7, poses[:1])
