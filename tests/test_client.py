"""The HTTP client against a real ``greedy-perspectives serve`` process on 127.0.0.1 (real GL).

The key property: :class:`OracleClient` is a :class:`DensityOracle`, so a planner run through it
gives the in-process plan bit for bit. Also: every answer/row form is bit-equal to the in-process
oracle, big batches are split into requests the service takes, errors carry status and field,
and importing the client loads neither the renderer nor the scenario reader.
"""

from __future__ import annotations

import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from greedy_perspectives import load
from greedy_perspectives.camera import state_poses
from greedy_perspectives.client import ClientStats, OracleClient, ServiceError
from greedy_perspectives.oracle import DensityOracle, RewardOracle
from greedy_perspectives.planners import plan
from greedy_perspectives.scenario import Camera

from . import service_support as sup
from .oracle_world import states_near_actors

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """``serve split corridor --port 0`` with a fresh cache; the client's default scenario is split."""
    proc, url = sup.serve_process(tmp_path_factory.mktemp("client-cache"), "split", "corridor", "--port", "0")
    try:
        client = OracleClient(url, "split")
        sup.wait_ready(client)
        yield SimpleNamespace(url=url, client=client, scenarios={"split": load("split"), "corridor": load("corridor")})
    finally:
        sup.stop(proc)


@pytest.fixture(scope="module")
def reference(server):
    """In-process oracles (memory only) on the same scenarios."""
    oracles = {name: RewardOracle(sc, cache_dir=False, quiet=True) for name, sc in server.scenarios.items()}
    yield oracles
    for o in oracles.values():
        o.close()


# ----------------------------------------------------------------------------------------------
# the DensityOracle protocol
# ----------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_planning_split_through_the_client_equals_the_in_process_plan_bit_for_bit(server):
    sc = load("split")
    with RewardOracle(sc, cache_dir=False, quiet=True) as oracle:
        local = plan("sequential", sc, oracle, start=0)
    client = OracleClient(server.url, "split")
    remote = plan("sequential", load("split"), client, start=0)
    assert remote.objective == local.objective and remote.stationary_reward == local.stationary_reward
    assert np.array_equal(remote.view_reward.view(np.uint64), local.view_reward.view(np.uint64))
    assert remote.info == local.info and len(remote.robots) == len(local.robots) == sc.n_robots
    for a, b in zip(remote.robots, local.robots):
        assert a.name == b.name and a.camera == b.camera and a.states_explored == b.states_explored
        assert np.array_equal(a.states, b.states) and np.array_equal(a.stationary, b.stationary)
        assert np.array_equal(a.poses.view(np.uint64), b.poses.view(np.uint64))
        assert np.array_equal(sup.bits(a.densities), sup.bits(b.densities))
    # the client counts every view the service answered as a miss, in several requests of <= 4096
    asked = local.cache["hits"] + local.cache["misses"]
    assert remote.cache == {"hits": 0, "misses": asked} and client.stats.render_calls >= asked / 4096
    assert remote.timings["render"] == pytest.approx(client.stats.render_seconds)


def test_the_client_is_a_density_oracle_of_its_default_scenario(server, reference):
    client = OracleClient(server.url, "split")
    assert isinstance(client, DensityOracle)
    oracle = reference["split"]
    assert client.n_faces == oracle.n_faces
    assert np.array_equal(client.face_areas, oracle.face_areas) and client.face_areas.dtype == np.float64
    assert np.array_equal(client.face_actor, oracle.face_actor) and client.face_actor.dtype == np.int64
    # the 0.1 methods still work, for any loaded scenario, and arithmetic gives plain arrays
    np.testing.assert_array_equal(client.face_areas("corridor"), reference["corridor"].face_areas)
    np.testing.assert_array_equal(client.face_actor(), oracle.face_actor)
    assert type(client.face_areas * 2) is np.ndarray and type(client.face_areas("corridor")) is np.ndarray
    assert isinstance(client.stats, ClientStats) and client.stats.as_dict()["hits"] == 0


def test_inside_modes_other_than_blind_are_refused_before_any_request(server):
    client = OracleClient(server.url, "split")
    with pytest.raises(ValueError, match="inside must be 'blind' over HTTP"):
        client.densities(0, [[15, 1, 0, 0]], inside="near-clip")
    with pytest.raises(ValueError, match="inside must be 'blind' over HTTP"):
        client.densities_at(0, [[15.5, 1.5, 5.0, 0.0]], 0, inside="near-clip")
    assert client.stats.render_calls == 0
    assert np.array_equal(client.densities(0, [[15, 1, 0, 0]], inside="blind"), client.densities(0, [[15, 1, 0, 0]]))


@pytest.mark.slow
def test_batches_over_the_request_limit_are_sent_in_order_in_several_requests(server, reference):
    sc = server.scenarios["split"]
    client = OracleClient(server.url, "split")
    limit = client.describe()["limits"]["max_queries_per_request"]
    states = sup.states(sc, limit + 300, seed=11)
    got = client.densities(2, states)
    assert client.stats.render_calls == 2 and client.stats.misses == len(states)
    assert np.array_equal(sup.bits(got), sup.bits(reference["split"].densities(2, states)))
    rows = sup.poses_near_actors(sc, limit + 5, seed=12)
    rows[:, 4] = 3
    got = client.densities_at(1, rows[:, :4], 3)
    assert client.stats.render_calls == 4
    assert np.array_equal(sup.bits(got), sup.bits(reference["split"].densities_at(1, rows[:, :4], 3)))


# ----------------------------------------------------------------------------------------------
# every form on the wire is bit-equal
# ----------------------------------------------------------------------------------------------


FORMS = [("json", "json"), ("base64", "json"), ("base64", "binary"), ("binary", "binary"), ("binary", "json")]


@pytest.mark.parametrize("fmt,rows", FORMS, ids=[f"{f}-answers-{r}-rows" for f, r in FORMS])
def test_discrete_densities_over_http_are_bit_equal_to_the_in_process_oracle(server, reference, fmt, rows):
    client = OracleClient(server.url, "split", format=fmt, rows=rows)
    sc = server.scenarios["split"]
    for robot in range(sc.n_robots):
        states = sup.states(sc, 200, seed=robot)
        ref = reference["split"].densities(robot, states)
        got = client.densities(robot, states)
        assert got.dtype == np.float32 and got.shape == ref.shape
        assert np.array_equal(sup.bits(got), sup.bits(ref))
        assert ref.sum() > 0  # some of them see the actors
    # a second scenario on the same server, with its own faces
    sc = server.scenarios["corridor"]
    states = sup.states(sc, 50, seed=9)
    assert np.array_equal(sup.bits(client.densities(1, states, scenario="corridor")),
                          sup.bits(reference["corridor"].densities(1, states)))


@pytest.mark.parametrize("fmt,rows", FORMS, ids=[f"{f}-answers-{r}-rows" for f, r in FORMS])
def test_continuous_densities_over_http_are_bit_equal_for_robot_and_inline_cameras(server, reference, fmt, rows):
    client = OracleClient(server.url, "split", format=fmt, rows=rows)
    sc = server.scenarios["split"]
    rows = sup.poses_near_actors(sc, 120, seed=3)
    inline = Camera(focal=2000.0, width=4000, height=3000, tilt=1.3, render_scale=0.1)
    for camera in (0, 1, inline):
        ref = sup.local_poses(reference["split"], camera, rows)
        assert ref.sum() > 0
        got = client.densities_at(camera, rows)
        assert np.array_equal(sup.bits(got), sup.bits(ref))
    # the oracle's own signature: (n, 4) poses at one step t
    sel = rows[:, 4] == rows[0, 4]
    got = client.densities_at(1, rows[sel, :4], int(rows[0, 4]))
    assert np.array_equal(sup.bits(got), sup.bits(reference["split"].densities_at(1, rows[sel, :4], int(rows[0, 4]))))


def test_states_at_an_altitude_level_over_http_equal_the_in_process_oracle(server, reference):
    sc = server.scenarios["split"]
    states = sup.states(sc, 120, seed=4)
    for z in (3.0, 7.0):
        ref = reference["split"].densities(0, states, altitude=z)
        assert ref.sum() > 0 and not np.array_equal(ref, reference["split"].densities(0, states))
        assert np.array_equal(sup.bits(server.client.densities(0, states, altitude=z)), sup.bits(ref))
    with pytest.raises(ValueError, match=rf"altitude must be a number or one per state \(shape \({len(states)},\)\), "
                       r"got shape \(2,\)"):
        server.client.densities(0, states, altitude=[3.0, 7.0])
    per_row = np.where(np.arange(len(states)) % 2 == 0, 3.0, 7.0)
    assert np.array_equal(sup.bits(server.client.densities(0, states, altitude=per_row)),
                          sup.bits(reference["split"].densities(0, states, altitude=per_row)))


# ----------------------------------------------------------------------------------------------
# errors and imports
# ----------------------------------------------------------------------------------------------


def test_client_raises_an_error_carrying_the_http_status_field_and_message(server):
    with pytest.raises(ServiceError) as info:
        server.client.densities(9, np.array([[1, 1, 0, 0]]))
    assert info.value.status == 422 and info.value.field == "views[0].robot"
    assert "unknown robot 9" in info.value.message and "HTTP 422" in str(info.value)
    with pytest.raises(ServiceError) as info:
        OracleClient(server.url, "nosuch").describe()
    assert info.value.status == 404 and info.value.field == "scenario"


def test_an_unreachable_service_is_a_service_error_with_status_0():
    port = sup.free_port()
    with pytest.raises(ServiceError) as info:
        OracleClient(f"http://127.0.0.1:{port}", "split", timeout=5).health()
    assert info.value.status == 0 and info.value.field == "connection"


def test_importing_the_client_loads_neither_the_renderer_nor_the_scenario_reader():
    code = ("import sys, greedy_perspectives.client as c; c.OracleClient; "
            "print(' '.join(m for m in ('moderngl', 'yaml', 'glfw', 'fastapi', 'pydantic', "
            "'greedy_perspectives.scenario', 'greedy_perspectives.oracle', 'greedy_perspectives.render') "
            "if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "", (r.stdout, r.stderr)


def test_actor_poses_over_http_equal_the_in_process_oracle_and_bad_ones_are_422(server, reference):
    sc = server.scenarios["split"]
    moved = np.stack([a.trajectory[6] for a in sc.actors])
    moved[0, :2] += (1.0, 0.5)
    states = states_near_actors(sc, (6,), 20, seed=3)
    want = reference["split"].densities(0, states, actors=moved)
    assert not np.array_equal(want, reference["split"].densities(0, states))  # the move shows
    assert np.array_equal(server.client.densities(0, states, actors=moved), want)
    poses = state_poses(sc.world, 8, states[:4, :3])
    assert np.array_equal(server.client.densities_at(0, poses, 6, actors=moved),
                          reference["split"].densities_at(0, poses, 6, actors=moved))
    for bad, field in ((moved[:1], "views[0].actors"), (np.where([[False] * 3, [False, True, False]], np.nan, moved),
                                                        "views[0].actors[1][1]")):
        with pytest.raises(ServiceError) as info:
            server.client.densities(0, states, actors=bad)
        assert info.value.status == 422 and info.value.field == field


def test_one_actor_pose_set_per_row_over_http_equals_the_in_process_oracle(server, reference):
    sc = server.scenarios["split"]
    st = states_near_actors(sc, (6, 7), 15, seed=9)
    per_row = np.stack([np.stack([a.trajectory[t] for a in sc.actors]) for t in st[:, 3]])
    per_row[st[:, 3] == 7, 0, :2] += (1.0, 0.5)  # step 7 predicted, step 6 stored
    want = reference["split"].densities(0, st, actors=per_row)
    assert np.array_equal(server.client.densities(0, st, actors=per_row), want)
    with pytest.raises(ValueError, match="one \\(n_actors, 3\\) set per state"):
        server.client.densities(0, st, actors=per_row[:3])
