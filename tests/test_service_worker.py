"""The oracle worker thread without HTTP: batching, coalescing, back-pressure, fault isolation.

A real :class:`OracleWorker` (real GL on its own thread, a fresh cache) against an in-process
reference oracle on the test thread; jobs are submitted directly, as the app does.
"""

from __future__ import annotations

import numpy as np
import pytest

from greedy_perspectives import service
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.scenario import Camera
from greedy_perspectives.service.parts import Part

from . import service_support as sup

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def worker(tmp_path_factory, split):
    w = service.OracleWorker({"split": split}, cache_dir=tmp_path_factory.mktemp("worker-cache")).start()
    yield w
    w.stop()
    assert not w.alive


@pytest.fixture(scope="module")
def reference(split):
    with RewardOracle(split, cache_dir=False, quiet=True) as oracle:
        yield oracle


def _views(sc, **group):
    return service.group_parts(sc, [service.ViewGroup(**group)])[0]


def test_jobs_queued_while_the_worker_is_busy_run_as_one_batch_with_merged_oracle_calls(worker, reference, split):
    sc = split
    cold = Camera(focal=2500.0, width=4000, height=3000, tilt=1.37, render_scale=0.1)  # never seen: renders
    big = sup.states(sc, 1500, seed=77)
    rows = sup.poses_near_actors(sc, 20, seed=8)
    rows[:, 4] = 5  # one step, one camera: the five small jobs merge into one oracle call
    s0 = worker.stats.as_dict()
    pose_rows = [[*r[:4], int(r[4])] for r in rows.tolist()]
    # Hold the worker's lock (reentrant) while queueing: the worker cannot take a job until all six
    # are queued, so it must take them as one batch. Deterministic, whatever the machine's speed.
    with worker._cond:
        slow = worker.densities("split", _views(sc, camera=cold.__dict__, states=big.tolist()), len(big))
        small = [worker.densities("split", _views(sc, robot=1, poses=pose_rows[4 * i:4 * i + 4]), 4)
                 for i in range(5)]
    assert np.array_equal(sup.bits(slow.result(60)), sup.bits(reference.densities(cold, big)))
    for i, f in enumerate(small):
        assert np.array_equal(sup.bits(f.result(60)), sup.bits(sup.local_poses(reference, 1, rows[4 * i:4 * i + 4])))
    s1 = worker.stats.as_dict()
    # all six jobs in one batch; the five pose jobs (one camera, one step) in one oracle call
    assert s1["batches"] - s0["batches"] == 1
    assert s1["max_batch_jobs"] >= 6
    assert s1["oracle_calls"] - s0["oracle_calls"] == 2


def test_a_failing_job_fails_alone_and_the_jobs_batched_with_it_get_their_answers(worker, reference, split):
    good = sup.states(split, 40, seed=90)
    bad_rows = good[:3].copy()
    bad_rows[1, 0] = 99  # off the map: the oracle refuses it (the app's checks would have caught it)
    camera = split.robots[2].camera
    bad = [Part("states", camera, -1, bad_rows, np.arange(3, dtype=np.int64))]
    s0 = worker.stats.as_dict()
    with worker._cond:  # one batch, one merged (failing) oracle call, then one call per job
        ok = worker.densities("split", _views(split, robot=2, states=good.tolist()), len(good))
        failing = worker.densities("split", bad, 3)
    assert np.array_equal(sup.bits(ok.result(60)), sup.bits(reference.densities(2, good)))
    with pytest.raises(ValueError, match="x must be in"):
        failing.result(60)
    s1 = worker.stats.as_dict()
    assert s1["failed_jobs"] - s0["failed_jobs"] == 1 and s1["jobs"] - s0["jobs"] == 1
    assert worker.alive  # a failing batch never stops the worker


def test_warm_states_are_looked_up_on_the_calling_thread_and_poses_never_are(worker, reference, split):
    st = sup.states(split, 30, seed=91)
    parts = _views(split, robot=0, states=st.tolist())
    worker.densities("split", parts, len(st)).result(60)
    before = worker.stats.cached_jobs
    got = worker.cached_densities("split", parts, len(st))
    assert got is not None and np.array_equal(sup.bits(got), sup.bits(reference.densities(0, st)))
    assert worker.stats.cached_jobs == before + 1
    rows = sup.poses_near_actors(split, 4, seed=92)
    pose_parts = _views(split, robot=0, poses=[[*r[:4], int(r[4])] for r in rows.tolist()])
    worker.densities("split", pose_parts, 4).result(60)
    assert worker.cached_densities("split", pose_parts, 4) is None  # poses always go to the worker


def test_the_oracles_are_listed_read_only_and_the_faces_come_from_their_geometry(worker, reference, split):
    assert list(worker.oracles) == ["split"]
    with pytest.raises(TypeError):
        worker.oracles["other"] = worker.oracles["split"]  # type: ignore[index]
    areas, actors, names = worker.faces("split")
    np.testing.assert_array_equal(areas, reference.face_areas)
    np.testing.assert_array_equal(actors, reference.face_actor)
    assert names == reference.geometry.face_names
    idle = service.OracleWorker({"split": split})  # not started: no oracles, the same faces
    assert not idle.oracles and np.array_equal(idle.faces("split")[0], areas)


def test_a_full_queue_refuses_new_jobs_with_503_instead_of_growing(split):
    idle = service.OracleWorker({"split": split}, max_pending=10)  # never started: jobs stay queued
    parts = _views(split, robot=0, states=[[1, 1, 0, 0]] * 8)
    idle.densities("split", parts, 8)
    with pytest.raises(service.ServiceBusy) as info:
        idle.densities("split", parts, 8)
    assert info.value.status == 503 and "queued" in info.value.message
    idle.stop()
    with pytest.raises(service.ServiceBusy, match="shutting down"):
        idle.densities("split", parts, 8)
