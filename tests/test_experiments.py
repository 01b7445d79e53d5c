"""The old import paths ``greedy_perspectives.experiments`` and ``greedy_perspectives.distributed``
re-export the runs layer (the same objects), and ``greedy_perspectives.cli`` its old helpers."""

from __future__ import annotations

from greedy_perspectives import distributed as D
from greedy_perspectives import experiments as E
from greedy_perspectives import runs
from greedy_perspectives.runs import distributed as RD
from greedy_perspectives.runs import queue, record, worker


def test_experiments_re_exports_the_runs_layer():
    for name in ("run_plan", "run_record", "write_run", "run_stem", "Task", "SweepReport", "make_tasks", "sweep",
                 "pending", "load_runs", "write_summary", "reproduce_tasks", "SUMMARY_COLUMNS", "TIMING_COLUMNS",
                 "PAPER_SCENARIOS", "run_dir", "summary_rows", "load_name"):
        assert getattr(E, name) is getattr(runs, name), name
    assert E._Worker is worker.Worker and E._clean is record._clean and E._csv_text is record._csv_text
    assert E._init_worker is worker.init_worker and E._run_in_worker is worker.run_in_worker


def test_distributed_re_exports_the_ray_executor_and_the_one_queue():
    assert D._Queue is queue.WorkQueue
    for name in ("run_distributed", "EXECUTORS", "RAY_HINT", "forwarded_environment", "_probe", "_ray_init"):
        assert getattr(D, name) is getattr(RD, name), name


def test_cli_keeps_its_old_helpers():
    from greedy_perspectives import cli

    assert cli.parse_starts("0-2", 10) == [0, 1, 2]
    assert cli.main and cli.describe and cli.text_map and cli._plan_row and cli._PLAN_HEAD
