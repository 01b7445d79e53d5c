"""runs.worker: one process's worker keeps its oracles between runs and reports failures."""

from __future__ import annotations

import json

import pytest

from greedy_perspectives.runs.tasks import Task
from greedy_perspectives.runs.worker import Worker

pytestmark = pytest.mark.gl


def test_a_worker_writes_runs_keeps_its_oracle_and_reports_a_failed_run(tmp_path):
    cache = tmp_path / "cache"
    w = Worker(cache_dir=cache)
    try:
        stem, error, seconds = w.run(Task("merge", "formation", None, group="g"), tmp_path)
        assert (stem, error) == ("merge-formation", None) and seconds > 0
        rec = json.loads((tmp_path / "merge-formation.json").read_text())
        assert (rec["group"], rec["robots_requested"], rec["fresh_cache"]) == ("g", None, False)
        assert (tmp_path / "merge-formation.csv").is_file() and list(cache.rglob("*.gpc"))
        oracle = w.oracle("merge")
        stem, error, _ = w.run(Task("merge", "no-such-planner", 0), tmp_path)
        assert stem == "merge-no-such-planner-0" and error.startswith("ValueError: unknown planner 'no-such-planner'")
        again, error, _ = w.run(Task("merge", "formation", None, compat="authors-code"), tmp_path)
        assert error is None and w.oracle("merge") is oracle  # the same oracle served every run
    finally:
        w.close()
    assert w.oracles == {}


#: record keys that measure time or the cache's state (summary.csv's TIMING_COLUMNS), or say where
#: the run came from: the only ones a derived scaling run may differ in from one planned alone
_MEASURED = {"seconds", "cache", "derived_from", "scenario_path"}


@pytest.mark.slow
def test_a_scaling_task_writes_every_robot_count_as_planning_each_alone_would(tmp_path, monkeypatch):
    derived, alone, fallback = tmp_path / "derived", tmp_path / "alone", tmp_path / "fallback"
    w = Worker(cache_dir=tmp_path / "cache")
    try:
        stem, error, _ = w.run(Task("split", "sequential", 1, robots=4, fresh_cache=True, group="scaling",
                                    prefixes=True), derived)
        assert (stem, error) == ("split-sequential-k04-1", None)
        for n in (1, 2, 3):
            assert w.run(Task("split", "sequential", 1, robots=n, fresh_cache=True, group="scaling"), alone)[1] is None
        # where first_robots refuses (a protected start), the worker plans the smaller runs alone
        monkeypatch.setattr("greedy_perspectives.planners.sequential.first_robots",
                            lambda *a: (_ for _ in ()).throw(ValueError("protected")))
        assert w.run(Task("split", "sequential", 1, robots=4, fresh_cache=True, group="scaling",
                          prefixes=True), fallback)[1] is None
    finally:
        w.close()
    full = json.loads((derived / "split-sequential-k04-1.json").read_text())
    assert "derived_from" not in full
    times = []
    for n in (1, 2, 3):
        name = f"split-sequential-k0{n}-1"
        d, a, f = (json.loads((folder / f"{name}.json").read_text()) for folder in (derived, alone, fallback))
        assert d["derived_from"] == "split-sequential-k04-1" and "derived_from" not in f
        assert {k: v for k, v in d.items() if k not in _MEASURED} == {k: v for k, v in a.items() if k not in _MEASURED}
        assert {k: v for k, v in f.items() if k not in _MEASURED} == {k: v for k, v in a.items() if k not in _MEASURED}
        assert (derived / f"{name}.csv").read_bytes() == (alone / f"{name}.csv").read_bytes()
        assert d["robots"] == d["robots_requested"] == n and d["fresh_cache"] is True and d["group"] == "scaling"
        times.append(d["seconds"]["total"])
    # each robot count is timed up to its last robot, from the same cold start
    assert times == sorted(times) and times[-1] <= full["seconds"]["total"]
