"""runs.queue: the one hand-out order of the local pool and of Ray."""

from __future__ import annotations

from greedy_perspectives.runs.queue import WorkQueue
from greedy_perspectives.runs.tasks import Task


def test_workers_keep_to_their_scenario_and_spread_over_scenarios():
    """Two workers on two scenarios render each scenario's views once while both have runs left
    (docs/scaling.md's *rendered* column, written by ``bench executors``, measures the effect)."""
    tasks = [Task("split", "sequential", k) for k in range(3)] + [Task("merge", "sequential", k) for k in range(2)]
    q = WorkQueue(tasks)
    got = [(w, q.take(w)) for w in ("a", "b", "a", "b", "a")]
    assert [(w, t.scenario, t.start) for w, t in got] == [
        ("a", "split", 0), ("b", "merge", 0), ("a", "split", 1), ("b", "merge", 1), ("a", "split", 2)]
    assert len(q) == 0
    # a worker whose scenario is used up joins the one with the fewest workers
    q = WorkQueue(tasks + [Task("corridor", "sequential", 0)])
    order = [(w, q.take(w).scenario) for w in ("a", "b", "c", "c", "c", "c")]
    assert order[:3] == [("a", "split"), ("b", "merge"), ("c", "corridor")]
    assert order[3][1] in ("split", "merge") and len(q) == 0


def test_one_worker_gets_the_runs_in_the_given_order_fresh_cache_runs_apart():
    tasks = [Task("large", "sequential", 0), Task("large", "sequential", 1),
             Task("large", "sequential", 0, robots=1, fresh_cache=True), Task("split", "sequential", 0),
             Task("large", "sequential", 0, robots=2, fresh_cache=True)]
    q = WorkQueue(tasks)
    got = [q.take(0) for _ in range(len(tasks))]
    # groups (fresh_cache, scenario) in order of first appearance, each in its given order
    assert got == [tasks[0], tasks[1], tasks[2], tasks[4], tasks[3]]


def test_a_forgotten_worker_frees_its_group_and_pop_any_drains_the_rest():
    tasks = [Task("split", "sequential", k) for k in range(2)] + [Task("merge", "sequential", 0)]
    q = WorkQueue(tasks)
    assert q.take("a").scenario == "split"
    q.forget("a")  # "a" died: split has no worker, so the next newcomer goes there again
    assert q.take("b").scenario == "split" and q.busy[(False, "split")] == 1
    assert q.pop_any() == Task("merge", "sequential", 0) and len(q) == 0
