"""The service's app over real HTTP: uvicorn on 127.0.0.1 (a free port), real GL, no mocks.

A module-wide server runs in a thread (its worker thread owns the GL contexts); the reference is an
in-process oracle in the test thread. Covers every route, the error mapping (every documented bad
input gets its status and a message naming the field), concurrency, the OpenAPI schema (fuzzed
with schemathesis) and the shipped examples (curl.sh, the example planner) against the server.
The client's own forms and the plan through the client are in test_client.py.
"""

from __future__ import annotations

import http.client
import json
import os
import subprocess
import sys
import threading

import numpy as np
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error

from greedy_perspectives import service
from greedy_perspectives.client import OracleClient, PoseViews, StateViews, decode_png
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.scenario import Camera

from . import service_support as sup
from .service_support import ROOT, D, I, R

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """``split`` and ``corridor`` served from a thread on a free port, with a fresh cache."""
    with sup.thread_server(["split", "corridor"], tmp_path_factory.mktemp("service-cache")) as srv:
        yield srv


@pytest.fixture(scope="module")
def reference(server):
    """In-process oracles (memory only) on the same scenarios, in the test thread."""
    oracles = {name: RewardOracle(sc, cache_dir=False, quiet=True) for name, sc in server.scenarios.items()}
    yield oracles
    for o in oracles.values():
        o.close()


# ----------------------------------------------------------------------------------------------
# answers equal the in-process oracle's
# ----------------------------------------------------------------------------------------------


def test_health_reports_ready_worker_and_every_loaded_scenario(server):
    h = server.client.health()
    assert h["status"] == "ok" and h["scenarios"] == ["split", "corridor"]
    assert h["worker"]["alive"] and set(h["worker"]["oracles"]) == {"split", "corridor"}
    assert server.client.scenarios() == ["split", "corridor"]


def test_describe_gives_faces_with_actor_and_area_robots_cameras_horizon_grid_and_blocked_cells(server, reference):
    for name, sc in server.scenarios.items():
        d = server.client.describe(name)
        geo = reference[name].geometry
        assert d["horizon"] == sc.horizon and d["n_faces"] == geo.n_faces
        assert [f["name"] for f in d["faces"]] == list(geo.face_names)
        np.testing.assert_array_equal(server.client.face_areas(name), geo.face_areas)
        np.testing.assert_array_equal(server.client.face_actor(name), geo.face_actor)
        assert (d["grid"]["nx"], d["grid"]["ny"]) == sc.world.shape
        assert sorted(map(tuple, d["blocked_cells"])) == sorted(map(tuple, np.argwhere(sc.world.blocked).tolist()))
        assert [r["camera"]["tilt"] for r in d["robots"]] == [r.camera.tilt for r in sc.robots]
        np.testing.assert_array_equal(np.array(d["start_states"][0]), sc.start_states(0))
        assert d["limits"]["max_queries_per_request"] == service.MAX_QUERIES


def test_query_objects_mixing_discrete_and_continuous_views_answer_in_request_order(server, reference):
    sc = server.scenarios["split"]
    states = sup.states(sc, 5, seed=4)[:8]
    rows = sup.poses_near_actors(sc, 6, seed=5)
    queries, expected = [], []
    for k in range(max(len(states), len(rows))):
        if k < len(states):
            x, y, h, t = (int(v) for v in states[k])
            queries.append({"robot": k % sc.n_robots, "x": x, "y": y, "heading": h, "t": t})
            expected.append(reference["split"].densities(k % sc.n_robots, states[k:k + 1])[0])
        if k < len(rows):
            x, y, z, yaw, t = rows[k]
            queries.append({"camera": 2, "x": x, "y": y, "z": z, "yaw": yaw, "t": int(t)})
            expected.append(reference["split"].densities_at(2, rows[k:k + 1, :4], int(t))[0])
    views, got = server.client.query([StateViews(3, states)], queries)
    assert np.array_equal(sup.bits(views[0]), sup.bits(reference["split"].densities(3, states)))
    assert np.array_equal(sup.bits(got), sup.bits(np.array(expected)))


def test_view_reward_and_marginal_gain_follow_the_paper_equations_on_the_oracle_densities(server, reference):
    sc = server.scenarios["split"]
    oracle = reference["split"]
    t0 = 4
    team = sc.start_states(0)  # several robots at one time step
    team_states = [np.array([[*team[r], t0]]) for r in range(sc.n_robots)]
    rows = sup.poses_near_actors(sc, 10, seed=6)  # a whole trajectory of poses (steps may repeat)
    views = [StateViews(r, s) for r, s in enumerate(team_states)] + [PoseViews(1, rows)]
    prior = np.random.default_rng(0).uniform(0, 5e4, (sc.horizon, oracle.n_faces))
    prior[:, ::3] = 0.0

    d_team = np.stack([oracle.densities(r, s)[0] for r, s in enumerate(team_states)])
    d_traj = sup.local_poses(oracle, 1, rows)
    coverage = np.zeros((sc.horizon, oracle.n_faces))
    coverage[t0] += d_team.astype(np.float64).sum(axis=0)
    np.add.at(coverage, rows[:, 4].astype(int), d_traj.astype(np.float64))

    alone = server.client.view_reward(views[:sc.n_robots])
    assert alone.reward == pytest.approx(oracle.view_reward(d_team), rel=1e-12)  # eq. view_reward
    assert alone.marginal_gain == pytest.approx(alone.reward, rel=1e-12)  # no prior: the gain is the reward

    res = server.client.view_reward(views, prior)
    np.testing.assert_allclose(res.coverage, coverage, rtol=1e-6)
    np.testing.assert_allclose(res.step_rewards, np.sqrt(coverage).sum(axis=1), rtol=1e-12)
    assert res.reward == pytest.approx(np.sqrt(coverage).sum(), rel=1e-12)
    assert res.marginal_gain == pytest.approx((np.sqrt(prior + coverage) - np.sqrt(prior)).sum(), rel=1e-12)
    gains = server.client.marginal_gain(views, prior)
    t_all = np.concatenate([[t0] * sc.n_robots, rows[:, 4].astype(int)])
    d_all = np.concatenate([d_team, d_traj])
    expected = np.array([oracle.marginal_gain(d_all[i:i + 1], prior[t_all[i]])[0] for i in range(len(d_all))])
    np.testing.assert_allclose(gains, expected, rtol=1e-12)  # eq. sequential, per view


def test_image_is_the_png_of_the_in_process_renderers_first_person_view(server, reference):
    sc = server.scenarios["split"]
    state = sc.start_states(0)[0]
    got = server.client.image(0, 3, state=state)
    from greedy_perspectives.camera import state_poses

    pose = state_poses(sc.world, sc.motion.headings, state[None])[0]
    ref = reference["split"].image(sc.robots[0].camera, pose, 3, inside="near-clip")  # the plain render
    assert got.shape == (300, 400, 3) and np.array_equal(got, ref)
    half = server.client.image(1, 0, pose=[15.5, 1.5, 5.0, 0.3], scale=0.5)
    assert half.shape == (150, 200, 3)
    png = server.client.image_png(0, 3, state=state)
    assert png.startswith(b"\x89PNG") and np.array_equal(decode_png(png), got)


def test_binary_rows_and_binary_answers_on_the_wire(server, reference):
    """The documented forms by hand: int32 / float64 base64 rows in, raw float32 rows out."""
    import base64 as b64

    sc = server.scenarios["split"]
    states = sup.states(sc, 20, seed=31)
    rows = sup.poses_near_actors(sc, 9, seed=32)
    body = {"views": [{"robot": 2, "states": {"dtype": "int32", "shape": list(states.shape),
                                              "base64": b64.b64encode(states.astype("<i4").tobytes()).decode()}},
                      {"camera": 1, "poses": {"dtype": "float64", "shape": [len(rows), 5],
                                              "base64": b64.b64encode(rows.astype("<f8").tobytes()).decode()}},
                      {"robot": 0, "states": []}],
            "queries": [{"robot": 1, "x": 15, "y": 1, "heading": 0, "t": 0}], "format": "binary"}
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=60)
    try:
        conn.request("POST", D, body=json.dumps(body), headers={"Content-Type": "application/json"})
        resp = conn.getresponse()
        data = resp.read()
        assert resp.status == 200 and resp.getheader("Content-Type") == "application/octet-stream"
        f = int(resp.getheader("X-N-Faces"))
        assert resp.getheader("X-Views-Rows") == f"{len(states)},{len(rows)},0"
        assert resp.getheader("X-Queries-Rows") == "1"
    finally:
        conn.close()
    got = np.frombuffer(data, dtype="<f4").reshape(-1, f)
    oracle = reference["split"]
    ref = np.concatenate([oracle.densities(2, states), sup.local_poses(oracle, 1, rows),
                          oracle.densities(1, np.array([[15, 1, 0, 0]]))])
    assert np.array_equal(sup.bits(got), sup.bits(ref))
    # the same groups in view-reward (binary rows; the answer stays JSON)
    del body["queries"], body["format"]
    status, res = sup.post(server.port, R, body)
    assert status == 200 and len(res["view_gains"]) == 3 and len(res["view_gains"][1]) == len(rows)


def test_warm_discrete_states_are_answered_without_the_worker_queue_and_equal_the_oracle(server, reference):
    sc = server.scenarios["split"]
    states = sup.states(sc, 300, seed=41)
    client = OracleClient(server.url, "split")
    first = client.densities(3, states)  # cold (or partly): through the worker
    before = client.health()["worker"]
    again = client.densities(3, states)  # all in memory: looked up on the event loop
    after = client.health()["worker"]
    assert after["cached_jobs"] - before["cached_jobs"] == 1
    assert after["batches"] == before["batches"] and after["jobs"] - before["jobs"] == 1
    ref = reference["split"].densities(3, states)
    assert np.array_equal(sup.bits(first), sup.bits(ref)) and np.array_equal(sup.bits(again), sup.bits(ref))
    # a request with one unknown state goes to the worker, whole
    cold = Camera(focal=2400.0, width=4000, height=3000, tilt=1.33, render_scale=0.1)
    views, _ = client.query([StateViews(3, states[:5]), StateViews(camera=cold, states=states[:5])])
    assert client.health()["worker"]["cached_jobs"] == after["cached_jobs"]
    assert np.array_equal(sup.bits(views[1]), sup.bits(reference["split"].densities(cold, states[:5])))


# ----------------------------------------------------------------------------------------------
# concurrency
# ----------------------------------------------------------------------------------------------


def _run_clients(server, work, n: int, timeout: float) -> None:
    """Run ``work(client, k)`` for k in 0..n-1, each on its own thread with its own client; fail
    the test on any exception or any thread still running after ``timeout`` seconds."""
    errors: list[BaseException] = []

    def run(k: int) -> None:
        client = OracleClient(server.url, "split", timeout=60)
        try:
            work(client, k)
        except BaseException as exc:  # reported below
            errors.append(exc)
        finally:
            client.close()

    threads = [threading.Thread(target=run, args=(k,)) for k in range(n)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(timeout)
    assert not errors and not any(th.is_alive() for th in threads), errors


@pytest.mark.slow
def test_warm_lookups_on_the_event_loop_race_cold_renders_on_the_worker_and_all_answers_are_right(server, reference):
    """Warm discrete-state requests (answered on the event loop under the oracle lock) while other
    clients make the worker render new states, poses and inline cameras (writing the same memo)."""
    sc = server.scenarios["split"]
    warm = sup.states(sc, 200, seed=51)
    server.client.densities(0, warm)  # now in memory
    cams = [Camera(focal=2000.0 + 37 * k, width=4000, height=3000, tilt=1.25, render_scale=0.1) for k in range(3)]
    jobs = []  # (kind, camera, rows, expected)
    rng = np.random.default_rng(52)
    for _ in range(12):
        sel = warm[rng.permutation(len(warm))[:150]]
        jobs.append(("states", 0, sel, reference["split"].densities(0, sel)))
    for k, cam in enumerate(cams):
        st = sup.states(sc, 60, seed=60 + k)
        jobs.append(("states", cam, st, reference["split"].densities(cam, st)))
        rows = sup.poses_near_actors(sc, 40, seed=70 + k)
        jobs.append(("poses", cam, rows, sup.local_poses(reference["split"], cam, rows)))
    rng.shuffle(jobs)
    before = server.client.health()["worker"]
    results: dict[int, np.ndarray] = {}

    def run(client: OracleClient, lane: int) -> None:
        for i in range(lane, len(jobs), 4):
            kind, cam, rows, _ = jobs[i]
            results[i] = client.densities(cam, rows) if kind == "states" else client.densities_at(cam, rows)

    _run_clients(server, run, 4, timeout=120)
    for i, (_, _, _, expected) in enumerate(jobs):
        assert np.array_equal(sup.bits(results[i]), sup.bits(expected)), i
    after = server.client.health()["worker"]
    assert after["jobs"] - before["jobs"] == len(jobs) and after["failed_jobs"] == before["failed_jobs"]
    assert after["cached_jobs"] > before["cached_jobs"]


@pytest.mark.slow
def test_six_concurrent_clients_times_ten_requests_all_get_correct_answers_and_none_is_lost(server, reference):
    sc = server.scenarios["split"]
    plans = []
    for k in range(6):
        rng = np.random.default_rng(100 + k)
        states = [sup.states(sc, 40, seed=1000 * k + i)[rng.permutation(40 + 4 * sc.horizon)[:64]] for i in range(10)]
        plans.append([(i % sc.n_robots, s) for i, s in enumerate(states)])
    expected = [[reference["split"].densities(r, s) for r, s in plan] for plan in plans]
    before = server.client.health()["worker"]
    results: list[list] = [[None] * 10 for _ in range(6)]

    def run(client: OracleClient, k: int) -> None:
        for i, (robot, states) in enumerate(plans[k]):
            results[k][i] = client.densities(robot, states)

    _run_clients(server, run, 6, timeout=60)
    for k in range(6):
        for i in range(10):
            assert np.array_equal(sup.bits(results[k][i]), sup.bits(expected[k][i]))
    after = server.client.health()["worker"]
    assert after["jobs"] - before["jobs"] == 60 and after["failed_jobs"] == before["failed_jobs"]


# ----------------------------------------------------------------------------------------------
# bad input
# ----------------------------------------------------------------------------------------------

def _b64(rows: list, dtype: str) -> str:
    import base64 as b64

    return b64.b64encode(np.array(rows, dtype=dtype).tobytes()).decode()


_OK_ROW = "[15, 1, 0, 0]"
BAD = [
    # (id, path, body, status, field)
    ("malformed-json", D, '{"views": [', 400, "body"),
    ("empty-body", D, "", 400, "body"),
    ("not-an-object", D, "[1, 2]", 422, "body"),
    ("robot-is-a-string", D, '{"views": [{"robot": "0", "states": [[1, 2, 3, 4]]}]}', 422, "views[0].robot"),
    ("robot-is-a-bool", D, '{"views": [{"robot": true, "states": [[1, 2, 3, 4]]}]}', 422, "views[0].robot"),
    ("state-entry-is-a-string", D, '{"views": [{"robot": 0, "states": [[1, 2, "3", 4]]}]}',
     422, "views[0].states[0][2]"),
    ("state-entry-is-a-float", D, '{"views": [{"robot": 0, "states": [[1, 2, 3.5, 4]]}]}',
     422, "views[0].states[0][2]"),
    ("state-row-too-short", D, '{"views": [{"robot": 0, "states": [[1, 2, 3]]}]}', 422, "views[0].states[0][3]"),
    ("nan-literal", D, '{"views": [{"robot": 0, "poses": [[NaN, 2, 5, 0, 0]]}]}', 422, "views[0].poses[0][0]"),
    ("infinity-literal", D, '{"views": [{"robot": 0, "poses": [[1, Infinity, 5, 0, 0]]}]}',
     422, "views[0].poses[0][1]"),
    ("minus-infinity", D, '{"queries": [{"robot": 0, "x": 1, "y": 2, "z": -Infinity, "yaw": 0, "t": 0}]}', 422,
     "queries[0].z"),
    ("overflow-to-inf", D, '{"views": [{"robot": 0, "poses": [[1, 2, 5, 1e400, 0]]}]}', 422, "views[0].poses[0][3]"),
    ("huge-integer", D, '{"views": [{"robot": 1099511627776, "states": [[1, 2, 3, 4]]}]}', 422, "views[0].robot"),
    ("unknown-scenario", "/scenarios/nosuch/densities", '{"views": []}', 404, "scenario"),
    ("unknown-robot", D, '{"views": [{"robot": 4, "states": [' + _OK_ROW + ']}]}', 422, "views[0].robot"),
    ("unknown-robot-camera", D, '{"views": [{"camera": -1, "poses": [[1, 2, 5, 0, 0]]}]}', 422, "views[0].camera"),
    ("unknown-robot-in-query", D, '{"queries": [{"robot": 7, "x": 1, "y": 2, "heading": 0, "t": 0}]}', 422,
     "queries[0].robot"),
    ("t-out-of-range", D, '{"views": [{"robot": 0, "states": [[1, 2, 3, 15]]}]}', 422, "views[0].states[0][3]"),
    ("t-negative-pose", D, '{"views": [{"robot": 0, "poses": [[1, 2, 5, 0, -1]]}]}', 422, "views[0].poses[0][4]"),
    ("t-out-of-range-query", D, '{"queries": [{"robot": 0, "x": 1, "y": 2, "z": 5, "yaw": 0, "t": 99}]}', 422,
     "queries[0].t"),
    ("state-off-the-map", D, '{"views": [{"robot": 0, "states": [' + _OK_ROW + ', [30, 2, 3, 4]]}]}', 422,
     "views[0].states[1][0]"),
    ("state-negative-y", D, '{"views": [{"robot": 0, "states": [[1, -1, 3, 4]]}]}', 422, "views[0].states[0][1]"),
    ("heading-out-of-range", D, '{"views": [{"robot": 0, "states": [[1, 1, 8, 4]]}]}', 422, "views[0].states[0][2]"),
    ("pose-off-the-map", D, '{"views": [{"robot": 0, "poses": [[-0.5, 2, 5, 0, 0]]}]}', 422, "views[0].poses[0][0]"),
    ("pose-too-high", D, '{"views": [{"robot": 0, "poses": [[1, 2, 5000, 0, 0]]}]}', 422, "views[0].poses[0][2]"),
    ("robot-and-camera", D, '{"views": [{"robot": 0, "camera": 1, "states": [' + _OK_ROW + ']}]}', 422, "views[0]"),
    ("neither-states-nor-poses", D, '{"views": [{"robot": 0}]}', 422, "views[0]"),
    ("unknown-key", D, '{"views": [{"robot": 0, "states": [], "colour": 1}]}', 422, "views[0].colour"),
    ("inline-camera-bad-scale", D, '{"views": [{"camera": {"focal": 2500, "width": 4000, "height": 3000, "tilt": 1.4, '
     '"render_scale": 0}, "poses": [[1, 2, 5, 0, 0]]}]}', 422, "views[0].camera.render_scale"),
    ("inline-camera-missing-focal", D, '{"views": [{"camera": {"width": 4000, "height": 3000, "tilt": 1.4}, '
     '"poses": [[1, 2, 5, 0, 0]]}]}', 422, "views[0].camera.focal"),
    ("inline-camera-too-large", D, '{"views": [{"camera": {"focal": 2500, "width": 40000, "height": 3000, '
     '"tilt": 1.4}, '
     '"poses": [[1, 2, 5, 0, 0]]}]}', 422, "views[0].camera"),
    ("inline-camera-far-before-near", D, '{"views": [{"camera": {"focal": 2500, "width": 400, "height": 300, '
     '"tilt": 1.4, "near": 5, "far": 1}, "poses": [[1, 2, 5, 0, 0]]}]}', 422, "views[0].camera"),
    ("bad-format", D, '{"views": [], "format": "xml"}', 422, "format"),
    ("one-group-over-the-limit", D, json.dumps({"views": [{"robot": 0, "states": [[1, 1, 0, 0]] * 4097}]}), 413,
     "views[0].states"),
    ("groups-over-the-limit", D, json.dumps({"views": [{"robot": 0, "states": [[1, 1, 0, 0]] * 2100}] * 2}),
     413, "views"),
    ("body-over-the-limit", D, '{"views": [], "pad": "' + "x" * (service.MAX_BODY_BYTES + 10) + '"}', 413, "body"),
    ("reward-over-the-limit", R, json.dumps({"views": [{"robot": 0, "states": [[1, 1, 0, 0]] * 3000}] * 2}), 413,
     "views"),
    ("prior-wrong-shape", R, '{"views": [{"robot": 0, "states": [' + _OK_ROW + ']}], "prior": [[1, 2]]}', 422, "prior"),
    ("prior-negative", R, json.dumps({"views": [], "prior": [[-1.0] + [0.0] * 23] * 15}), 422, "prior[0][0]"),
    ("prior-nan", R, '{"views": [], "prior": [[NaN]]}', 422, "prior[0][0]"),
    # the binary row forms
    ("binary-bad-base64", D, '{"views": [{"robot": 0, "states": {"dtype": "int32", "shape": [1, 4], '
     '"base64": "!!!!"}}]}', 422, "views[0].states.base64"),
    ("binary-bad-padding", D, '{"views": [{"robot": 0, "states": {"dtype": "int32", "shape": [1, 4], '
     '"base64": "AAAAAAA"}}]}', 422, "views[0].states.base64"),
    ("binary-wrong-length", D, '{"views": [{"robot": 0, "states": {"dtype": "int32", "shape": [2, 4], '
     '"base64": "' + _b64([[15, 1, 0, 0]], "<i4") + '"}}]}', 422, "views[0].states.base64"),
    ("binary-wrong-dtype", D, '{"views": [{"robot": 0, "states": {"dtype": "float64", "shape": [1, 4], '
     '"base64": "' + _b64([[15, 1, 0, 0]], "<f8") + '"}}]}', 422, "views[0].states.dtype"),
    ("binary-wrong-columns", D, '{"views": [{"robot": 0, "poses": {"dtype": "float64", "shape": [1, 4], '
     '"base64": "' + _b64([[1, 2, 5, 0]], "<f8") + '"}}]}', 422, "views[0].poses.shape[1]"),
    ("binary-missing-shape", D, '{"views": [{"robot": 0, "states": {"dtype": "int32", "base64": ""}}]}', 422,
     "views[0].states.shape"),
    ("binary-nan", D, '{"views": [{"robot": 0, "poses": {"dtype": "float64", "shape": [2, 5], '
     '"base64": "' + _b64([[1, 2, 5, 0, 0], [1, float("nan"), 5, 0, 0]], "<f8") + '"}}]}', 422,
     "views[0].poses[1][1]"),
    ("binary-infinity", D, '{"views": [{"robot": 0, "poses": {"dtype": "float64", "shape": [1, 5], '
     '"base64": "' + _b64([[1, 2, 5, float("inf"), 0]], "<f8") + '"}}]}', 422, "views[0].poses[0][3]"),
    ("binary-t-not-integer", D, '{"views": [{"robot": 0, "poses": {"dtype": "float64", "shape": [1, 5], '
     '"base64": "' + _b64([[1, 2, 5, 0, 0.5]], "<f8") + '"}}]}', 422, "views[0].poses[0][4]"),
    ("binary-state-off-the-map", D, '{"views": [{"robot": 0, "states": {"dtype": "int32", "shape": [2, 4], '
     '"base64": "' + _b64([[15, 1, 0, 0], [15, 30, 0, 0]], "<i4") + '"}}]}', 422, "views[0].states[1][1]"),
    ("binary-t-out-of-range", D, '{"views": [{"robot": 0, "states": {"dtype": "int32", "shape": [1, 4], '
     '"base64": "' + _b64([[15, 1, 0, -1]], "<i4") + '"}}]}', 422, "views[0].states[0][3]"),
    ("binary-pose-too-high", R, '{"views": [{"robot": 0, "poses": {"dtype": "float64", "shape": [1, 5], '
     '"base64": "' + _b64([[1, 2, 5000, 0, 0]], "<f8") + '"}}]}', 422, "views[0].poses[0][2]"),
    ("binary-over-the-limit", D, '{"views": [{"robot": 0, "states": {"dtype": "int32", "shape": [4097, 4], '
     '"base64": "' + _b64([[15, 1, 0, 0]] * 4097, "<i4") + '"}}]}', 413, "views[0].states"),
    ("binary-groups-over-the-limit", D, json.dumps({"views": [{"robot": 0, "states": {
        "dtype": "int32", "shape": [2100, 4], "base64": _b64([[15, 1, 0, 0]] * 2100, "<i4")}}] * 2}), 413, "views"),
    ("bad-format-reward", R, '{"views": [], "format": "binary"}', 422, "format"),
    ("image-missing-t", I, '{"robot": 0, "state": [15, 1, 0]}', 422, "t"),
    ("image-state-and-pose", I, '{"robot": 0, "state": [15, 1, 0], "pose": [1, 2, 5, 0], "t": 0}', 422, "body"),
    ("image-too-large", I, '{"robot": 0, "state": [15, 1, 0], "t": 0, "scale": 8}', 422, "scale"),
    ("image-off-the-map", I, '{"robot": 0, "state": [15, 31, 0], "t": 0}', 422, "state[1]"),
    ("image-t-out-of-range", I, '{"robot": 0, "pose": [1, 2, 5, 0], "t": 15}', 422, "t"),
]


@pytest.mark.parametrize("path,body,status,field", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_input_gets_its_documented_status_and_a_message_naming_the_field(server, path, body, status, field):
    got_status, err = sup.post(server.port, path, body)
    assert (got_status, err["status"], err["field"]) == (status, status, field), err
    assert err["message"].startswith(field) and len(err["message"].splitlines()) == 1


def test_after_every_bad_input_the_server_still_answers_correctly(server, reference):
    for _, path, body, _, _ in BAD:
        sup.post(server.port, path, body)
    h = server.client.health()
    assert h["status"] == "ok" and h["worker"]["alive"]
    states = sup.states(server.scenarios["split"], 30, seed=21)
    got = server.client.densities(2, states)
    assert np.array_equal(sup.bits(got), sup.bits(reference["split"].densities(2, states)))


#: Exact messages of a few refusals (the wording is part of the HTTP contract, docs/service.md).
MESSAGES = [
    (D, '{"views": [{"robot": 0, "states": [[15, 30, 0, 0]]}]}',
     "views[0].states[0][1]: off the map: y must be in 0..29, got 30"),
    (D, '{"views": [{"robot": 0, "states": [[1, 1, 8, 4]]}]}',
     "views[0].states[0][2]: not a heading: heading must be in 0..7, got 8"),
    (D, '{"views": [{"robot": 0, "poses": [[1, 2, 5000, 0, 0]]}]}',
     "views[0].poses[0][2]: altitude out of range: z must be in 0..1000, got 5000"),
    (D, '{"views": [{"robot": 0, "poses": [[1, 2, 5, 0, -1]]}]}',
     "views[0].poses[0][4]: time step out of range: t must be in 0..14, got -1"),
    (D, '{"views": [{"robot": 0, "states": [[1, 2, 3.5, 4]]}]}',
     "views[0].states[0][2] (heading): Input should be a valid integer"),
    (D, '{"views": [{"robot": 9, "states": [[1, 1, 0, 0]]}]}',
     "views[0].robot: unknown robot 9; split has robots 0..3"),
    (D, '{"queries": [{"robot": 0, "x": 1, "y": 2, "z": 5, "yaw": 200, "t": 0}]}',
     "queries[0].yaw: yaw out of range: yaw must be in -100..100, got 200"),
    (D, '{"views": [{"robot": 0, "states": {"dtype": "int32", "shape": [2, 4], '
        '"base64": "AAAAAAAAAAAAAAAAAAAAAA=="}}]}',
     "views[0].states.base64: decodes to 16 bytes; shape [2, 4] of int32 needs 32"),
    (I, '{"robot": 0, "state": [15, 31, 0], "t": 0}', "state[1]: off the map: y must be in 0..29, got 31"),
    (R, '{"views": [{"robot": 0, "states": [[15, 1, 0, 0]]}], "prior": [[1]]}',
     "prior: expected 15 rows (time steps) of 24 values (faces), got 1 rows of 1 values"),
    ("/scenarios/nosuch/densities", '{"views": []}',
     "scenario: unknown scenario 'nosuch'; loaded: 'split' or 'corridor'"),
]


@pytest.mark.parametrize("path,body,message", MESSAGES, ids=[m[2].split(":")[0] for m in MESSAGES])
def test_refusals_keep_their_exact_messages(server, path, body, message):
    status, err = sup.post(server.port, path, body)
    assert err["message"] == message and status == err["status"]


# ----------------------------------------------------------------------------------------------
# fuzzing the OpenAPI schema
# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def openapi_schema(server):
    return schemathesis.openapi.from_url(f"{server.url}/openapi.json")


OPERATIONS = [("GET", "/health"), ("GET", "/scenarios"), ("GET", "/scenarios/{scenario}"),
              ("POST", "/scenarios/{scenario}/densities"), ("POST", "/scenarios/{scenario}/view-reward"),
              ("POST", "/scenarios/{scenario}/image")]


def test_the_openapi_schema_lists_every_endpoint(openapi_schema):
    listed = {(r.ok().method.upper(), r.ok().path) for r in openapi_schema.get_all_operations()}
    assert listed == set(OPERATIONS)


@pytest.mark.parametrize("method,path", OPERATIONS, ids=[f"{m} {p}" for m, p in OPERATIONS])
def test_fuzzing_every_endpoint_of_the_openapi_schema_finds_no_server_error(openapi_schema, method, path):
    # (schemathesis' own pytest plugin does not run on this pytest: drive its strategies with hypothesis)
    operation = openapi_schema[path][method]

    @given(case=operation.as_strategy())
    @settings(max_examples=25, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    def fuzz(case) -> None:
        case.call_and_validate(checks=[not_a_server_error], timeout=60)

    fuzz()


# ----------------------------------------------------------------------------------------------
# the shipped examples against the server
# ----------------------------------------------------------------------------------------------


def test_the_example_planner_improves_on_its_starting_plan_through_the_client_only(server):
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "sampling_planner.py"), "--url", server.url,
                        "--scenario", "split", "--samples", "12", "--iterations", "5", "--json"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["after"] >= res["after_greedy"] > res["before"] > 0
    assert len(res["plan"]) == server.scenarios["split"].horizon


def test_the_curl_examples_run_against_the_server(server, tmp_path):
    env = dict(os.environ, TMPDIR=str(tmp_path))
    r = subprocess.run(["bash", str(ROOT / "examples" / "curl.sh"), server.url, "split"], capture_output=True,
                       text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr
    assert '"status":"ok"' in r.stdout and "(HTTP 422)" in r.stdout and "views[0].states[0][3]" in r.stdout
