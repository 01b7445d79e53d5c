"""The second render process (oracle/pool.py): the job order and pieces, answers equal bit for bit
to one process, the helper's start with the oracle, and a helper that dies mid-run.

Each test that renders in two processes starts a real helper (``python -m``, its own EGL context;
about 1 s) and compares against a one-process oracle on the same states.
"""

from __future__ import annotations

import logging
import threading
import time
from contextlib import contextmanager

import numpy as np
import pytest

from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.oracle.pool import MIN_POSES, job_order
from greedy_perspectives.planners import plan

from .oracle_world import states_near_actors


def test_jobs_go_out_largest_first_with_ties_by_index():
    assert job_order([5, 3, 3, 1]) == [0, 1, 2, 3]
    assert job_order([1, 3, 5, 3]) == [2, 1, 3, 0]
    assert job_order([4, 4]) == [0, 1]
    assert job_order([]) == []


def _many_steps(sc, n_per_step: int) -> np.ndarray:
    """States at every time step, half near the actors (so real views are rasterised)."""
    st = states_near_actors(sc, tuple(range(sc.horizon)), n_per_step, seed=3)
    assert len(np.unique(st[:, 3])) == sc.horizon
    return st


def test_two_processes_answer_bit_for_bit_as_one(split):
    st = _many_steps(split, 300)
    assert len(st) >= MIN_POSES
    with RewardOracle(split, cache_dir=False, quiet=True) as one:
        want = [one.densities(r, st) for r in (0, 1)]  # tilt 1.2 and 1.4
    with RewardOracle(split, cache_dir=False, quiet=True, render_processes=2) as two:
        assert two.wait_for_render_helper()  # so that it takes some of these small queries
        got = [two.densities(r, st) for r in (0, 1)]
        assert two._pool is not None and two._pool.jobs_there > 0  # the helper did render
        assert two.stats.render_calls == 2 * split.horizon
    for w, g in zip(want, got, strict=True):
        assert w.dtype == g.dtype and np.array_equal(w, g)
        assert (w > 0).any()


def test_a_plan_with_two_render_processes_equals_the_plan_with_one(split):
    with RewardOracle(split, cache_dir=False, quiet=True) as one:
        a = plan("sequential", split, one, start=0)
    with RewardOracle(split, cache_dir=False, quiet=True, render_processes=2) as two:
        assert two.wait_for_render_helper()
        b = plan("sequential", split, two, start=0)
        assert two._pool is not None and two._pool.jobs_there > 0
    assert np.array_equal(a.view_reward, b.view_reward)
    for ra, rb in zip(a.robots, b.robots, strict=True):
        assert np.array_equal(ra.states, rb.states) and np.array_equal(ra.densities, rb.densities)


def test_a_helper_that_dies_is_replaced_by_this_process_with_the_same_answers(split, caplog):
    caplog.set_level(logging.WARNING, logger="greedy_perspectives.oracle")
    st = _many_steps(split, 600)  # the second query's 7 steps still hold >= MIN_POSES unique states
    with RewardOracle(split, cache_dir=False, quiet=True) as one:
        want = one.densities(1, st)
    with RewardOracle(split, cache_dir=False, quiet=True, render_processes=2) as two:
        first = two.densities(1, st[st[:, 3] < 8])  # starts the helper
        pool = two._pool
        assert pool is not None and pool.alive
        pool._proc.kill()
        pool._proc.wait()
        got = two.densities(1, st)
        assert not pool.alive
    assert np.array_equal(first, want[st[:, 3] < 8])
    assert np.array_equal(got, want)
    msgs = [r.getMessage() for r in caplog.records if r.name == "greedy_perspectives.oracle"]
    assert any("render helper process failed" in m and "same answers" in m for m in msgs), msgs


def test_small_queries_stay_in_this_process_and_close_is_idempotent(split):
    st = states_near_actors(split, (0, 1), 20, seed=4)
    with RewardOracle(split, cache_dir=False, quiet=True, render_processes=2) as two:
        two.densities(1, st)
        pool = two._pool
        assert pool is not None and pool.jobs_there == 0  # 40 poses < MIN_POSES: rendered here
    two.close()
    two.close()
    assert not pool.alive


@pytest.mark.parametrize("bad", [0, 3, -1, "2"])
def test_render_processes_other_than_1_or_2_is_a_value_error(split, bad):
    with pytest.raises(ValueError, match="render_processes must be 1 or 2"):
        RewardOracle(split, cache_dir=False, render_processes=bad)


def test_jobs_are_cut_into_equal_pieces_of_at_most_total_over_PIECES_poses():
    from greedy_perspectives.oracle.pool import MIN_PIECE, PIECES, job_pieces

    assert (PIECES, MIN_PIECE) == (32, 1000)
    # total 8,100: the cap is MIN_PIECE = 1,000 poses
    assert job_pieces([5000, 100, 3000]) == [(0, 0, 1000), (0, 1000, 2000), (0, 2000, 3000), (0, 3000, 4000),
                                             (0, 4000, 5000), (1, 0, 100), (2, 0, 1000), (2, 1000, 2000),
                                             (2, 2000, 3000)]
    # Split's whole sweep: 15 steps of 7,200 states, cap ceil(108,000 / 32) = 3,375: three parts each
    pieces = job_pieces([7200] * 15)
    assert len(pieces) == 45 and pieces[:3] == [(0, 0, 2400), (0, 2400, 4800), (0, 4800, 7200)]
    # a part that does not divide: the later parts are one longer
    assert job_pieces([2501]) == [(0, 0, 833), (0, 833, 1667), (0, 1667, 2501)]
    assert job_pieces([]) == []


def test_pieces_of_cut_jobs_come_back_in_order_equal_to_one_process(split):
    nx, ny = split.world.shape
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(split.motion.headings), (2, 9), indexing="ij"),
                 axis=-1).reshape(-1, 4)
    g = g[(g[:, 0] + g[:, 1]) % 4 == 0]  # two steps of 1,800 states: 2 pieces each
    assert len(g) == 3600
    with RewardOracle(split, cache_dir=False, quiet=True) as one:
        want = one.densities(2, g)
    with RewardOracle(split, cache_dir=False, quiet=True, render_processes=2) as two:
        assert two.wait_for_render_helper()
        got = two.densities(2, g)
        assert two._pool is not None and two._pool.jobs_there > 0
        assert two.stats.render_calls == 2  # one call per job, whatever its pieces
    assert np.array_equal(want, got) and (want > 0).any()


def test_one_job_is_cut_into_pieces_that_both_processes_render(split):
    nx, ny = split.world.shape
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(split.motion.headings), (6,), indexing="ij"),
                 axis=-1).reshape(-1, 4)[::3]  # one step of 2,400 states: one job, 2 pieces
    assert len(g) == 2400 and len(g) >= MIN_POSES
    with RewardOracle(split, cache_dir=False, quiet=True) as one:
        want = one.densities(1, g)
    with RewardOracle(split, cache_dir=False, quiet=True, render_processes=2) as two:
        assert two.wait_for_render_helper()
        got = two.densities(1, g)
        assert two._pool is not None and two._pool.jobs_there > 0  # the helper took a piece of the one job
        assert two.stats.render_calls == 1
    assert np.array_equal(want, got) and (want > 0).any()


def test_the_helper_takes_a_piece_ahead_only_if_one_is_left_for_this_process():
    from collections import deque

    from greedy_perspectives.oracle.pool import _Work

    work = _Work(deque([4, 2, 7]))
    assert work.next() == 4  # the helper's first piece
    assert work.next(leave=1) == 2  # its piece ahead: 7 is still left here
    assert work.next(leave=1) is None  # not the last one
    assert work.next() == 7 and work.next() is None


def test_the_helper_gets_the_first_piece_before_this_process_renders(split):
    """Two pieces (1,000 and 800 poses): the helper is handed the larger, first in order, before
    this process takes a piece, and no piece ahead, so this process renders the other one."""
    from greedy_perspectives.camera import state_poses
    from greedy_perspectives.oracle.pool import render_job

    st = _many_steps(split, 1000)
    jobs = [(state_poses(split.world, 8, st[st[:, 3] == t][:n, :3]), t, None) for t, n in ((4, 1000), (9, 800))]
    assert [len(j[0]) for j in jobs] == [1000, 800]
    cam = split.robots[1].camera
    with RewardOracle(split, cache_dir=False, quiet=True, render_processes=2) as two:
        assert two.wait_for_render_helper()
        here: list[int] = []

        def render(camera, job, inside):
            here.append(len(job[0]))
            return render_job(two.renderer, camera, job, inside)

        got = two._pool.counts(cam, jobs, "blind", render)
        assert here == [800] and two._pool.jobs_there == 1
        for job, g in zip(jobs, got, strict=True):
            assert np.array_equal(g, two.renderer.counts(cam, job[0], job[1]))


def test_the_helper_starts_with_the_oracle_and_one_still_starting_is_not_waited_for(split):
    with RewardOracle(split, cache_dir=False, quiet=True) as one:
        assert one._pool is None and not one.wait_for_render_helper(timeout=0.1)
    two = RewardOracle(split, cache_dir=False, quiet=True, render_processes=2)
    pool = two._pool
    assert pool is not None and pool.alive  # started before any query
    proc = pool._proc
    two.close()  # long before its start-up (about 1 s) is over: ended, not waited for
    assert not pool.alive and proc.returncode is not None


def test_a_helper_whose_oracle_closed_while_it_started_ends_without_a_traceback(split):
    # the oracle side of the pipe is gone before the helper says it is ready (a short plan): the
    # helper's loop, run here, must end quietly (it printed a BrokenPipeError traceback)
    import socket
    from multiprocessing.connection import Connection

    from greedy_perspectives.geometry import SceneGeometry
    from greedy_perspectives.oracle.pool import _serve

    mine, theirs = socket.socketpair()
    oracle_side, helper_side = Connection(mine.detach()), Connection(theirs.detach())
    oracle_side.send((SceneGeometry.from_scenario(split), None, "readback"))
    oracle_side.close()
    _serve(helper_side)  # raised BrokenPipeError before
    helper_side.close()


def test_predicted_actor_poses_render_in_both_processes_equal_to_one(split):
    nx, ny = split.world.shape
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(split.motion.headings), (4, 5), indexing="ij"),
                 axis=-1).reshape(-1, 4)
    g = g[(g[:, 0] + g[:, 1]) % 3 == 0]  # 2,400 states at each of 2 steps
    per_row = np.stack([np.stack([a.trajectory[t] for a in split.actors]) for t in g[:, 3]])
    per_row[:, :, :2] += (0.5, -0.5)  # both steps predicted: no stored step
    with RewardOracle(split, cache_dir=False, quiet=True) as one:
        want = one.densities(1, g, actors=per_row)
    with RewardOracle(split, cache_dir=False, quiet=True, render_processes=2) as two:
        assert two.wait_for_render_helper()
        got = two.densities(1, g, actors=per_row)
        assert two._pool is not None and two._pool.jobs_there > 0  # the helper drew moved actors
    assert np.array_equal(want, got) and (want > 0).any()


def _whole_steps(sc, steps) -> np.ndarray:
    nx, ny = sc.world.shape
    return np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(sc.motion.headings), steps, indexing="ij"),
                    axis=-1).reshape(-1, 4)


@contextmanager
def _query_in_a_thread(sc, g: np.ndarray):
    """``(pool, query thread, answer list, want)``: a two-process oracle (helper ready) asking
    robot 1's ``g`` in a thread just started, and what one process answers."""
    with RewardOracle(sc, cache_dir=False, quiet=True) as one:
        want = one.densities(1, g)
    with RewardOracle(sc, cache_dir=False, quiet=True, render_processes=2) as two:
        assert two.wait_for_render_helper()
        pool = two._pool
        assert pool is not None
        answer: list[np.ndarray] = []
        query = threading.Thread(target=lambda: answer.append(two.densities(1, g)), daemon=True)
        query.start()
        yield pool, query, answer, want


def test_pieces_and_answers_larger_than_a_socket_buffer_do_not_deadlock(split, monkeypatch):
    # Two pieces at the helper at a time: a piece (7,200 poses, 230 KB) and its answer (7,200 x 25
    # int64, 1.4 MB) each exceed what a socket buffer holds, so one thread writing the next piece
    # while the helper writes its answer would block both processes; the sender thread keeps them
    # apart. The query must end with the answers of one process.
    import pickle
    import socket

    import greedy_perspectives.oracle.pool as pool_mod

    monkeypatch.setattr(pool_mod, "PIECES", 2)
    monkeypatch.setattr(pool_mod, "MIN_PIECE", 1)
    g = _whole_steps(split, (3, 4, 5, 6))
    piece_bytes = len(pickle.dumps(g[:7200].astype(np.float64)))
    a, b = socket.socketpair()
    assert piece_bytes > a.getsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF) // 2 + b.getsockopt(
        socket.SOL_SOCKET, socket.SO_RCVBUF) // 2
    a.close()
    b.close()
    with _query_in_a_thread(split, g) as (pool, query, answer, want):
        query.join(timeout=120)  # it takes a few seconds; a deadlock would never end
        stuck = query.is_alive()
        if stuck:  # end the helper so that the query (and the test run) can finish
            pool._proc.kill()
            query.join()
        assert not stuck, "the query and the helper blocked each other"
        assert pool.alive and pool.jobs_there > 0
    assert np.array_equal(want, answer[0]) and (want > 0).any()


def test_the_helper_waits_idle_after_a_query_and_takes_pieces_of_the_next(split):
    # every piece handed to the helper is answered before the query returns, and the pool knows
    # the helper is free again: a later query must use it too (were it thought busy, the feeder
    # would wait for a "ready" that never comes and the helper would take nothing)
    g = _whole_steps(split, (1, 2))
    with RewardOracle(split, cache_dir=False, quiet=True, render_processes=2) as two:
        assert two.wait_for_render_helper()
        pool = two._pool
        assert pool is not None
        for k, step in enumerate((1, 3, 5)):
            before = pool.jobs_there
            two.densities(1 + k % 2, _whole_steps(split, (step, step + 1)))
            assert pool._free and pool.alive and pool.jobs_there > before, (step, before, pool.jobs_there)
        # what the helper reports of its time: rendering, and far less waiting for its next piece
        # (the wait before each query's first piece, when no query ran, is left out)
        assert pool.helper_seconds["rendering"] > 0
        assert 0 <= pool.helper_seconds["waiting"] < pool.helper_seconds["rendering"]
    assert len(g) == 14400


def test_a_helper_killed_in_the_middle_of_a_query_leaves_its_pieces_to_this_process(split, caplog):
    # the helper dies while it holds pieces (one rendering, the next in its pipe, perhaps a send
    # blocked on it): the query must still end, with every piece rendered here instead
    caplog.set_level(logging.WARNING, logger="greedy_perspectives.oracle")
    g = _whole_steps(split, tuple(range(2, 10)))  # 57,600 states: pieces of 1,800
    with _query_in_a_thread(split, g) as (pool, query, answer, want):
        deadline = time.monotonic() + 60
        while pool.jobs_there < 2 and query.is_alive() and time.monotonic() < deadline:
            time.sleep(0.005)
        assert pool.jobs_there >= 2 and query.is_alive(), "the helper took no pieces before the query ended"
        pool._proc.kill()
        query.join(timeout=120)
        assert not query.is_alive(), "the query did not end after the helper died"
        assert not pool.alive
    assert np.array_equal(want, answer[0])
    msgs = [r.getMessage() for r in caplog.records if r.name == "greedy_perspectives.oracle"]
    assert any("render helper process failed" in m for m in msgs), msgs


def test_a_helper_that_answers_an_error_mid_query_is_ended_and_its_pieces_come_back(split, caplog):
    # the helper stays alive after an error answer and may hold the next piece: the pool must end
    # it (not wait on it) and render what it held here; the error's text goes to the warning
    from greedy_perspectives.geometry import SceneGeometry
    from greedy_perspectives.oracle.pool import RenderPool

    caplog.set_level(logging.WARNING, logger="greedy_perspectives.oracle")
    geo = SceneGeometry.from_scenario(split)
    cam = split.robots[1].camera
    poses = np.column_stack([np.full(2000, 10.5), np.full(2000, 3.5), np.full(2000, 5.0),
                             np.linspace(0, 6, 2000)])
    broken = (np.zeros((1, 3, 3), np.float32), np.zeros((1, 8, 3)))  # not the scene's actor layout
    jobs = [(poses, t, broken) for t in (2, 3, 4, 5)]  # 8 pieces: whichever the helper takes fails there
    pool = RenderPool(geo)
    try:
        assert pool.wait_ready(60)
        def render(camera, job, inside):  # this process: zeros, slowly enough that the helper gets pieces
            time.sleep(0.05)
            return np.zeros((len(job[0]), geo.n_faces), np.int64)

        got = pool.counts(cam, jobs, "blind", render)
        assert not pool.alive
    finally:
        pool.close()
    assert [a.shape for a in got] == [(2000, geo.n_faces)] * 4 and not any(a.any() for a in got)
    msgs = [r.getMessage() for r in caplog.records if r.name == "greedy_perspectives.oracle"]
    assert any("render helper process failed" in m and "actor_triangles must be" in m for m in msgs), msgs
