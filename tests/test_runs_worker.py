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
