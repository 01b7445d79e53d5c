"""Old import path of the runs layer: everything moved to :mod:`greedy_perspectives.runs`.

Re-exports the names importers use (public and the private ones tests and docs name), so
``from greedy_perspectives.experiments import sweep`` keeps working.
"""

from __future__ import annotations

from .runs.record import _clean, _csv_text, run_dir, run_record, run_stem, write_run
from .runs.summary import SUMMARY_COLUMNS, TIMING_COLUMNS, load_runs, summary_rows, write_summary
from .runs.sweep import SweepReport, sweep
from .runs.tasks import PAPER_SCENARIOS, Task, load_name, make_tasks, pending, reproduce_tasks
from .runs.worker import Worker as _Worker
from .runs.worker import init_worker as _init_worker
from .runs.worker import run_in_worker as _run_in_worker
from .runs.worker import run_plan

__all__ = ["run_plan", "run_record", "write_run", "run_stem", "Task", "SweepReport", "make_tasks", "sweep",
           "pending", "load_runs", "write_summary", "reproduce_tasks", "SUMMARY_COLUMNS", "TIMING_COLUMNS",
           "PAPER_SCENARIOS", "run_dir", "summary_rows", "load_name", "_Worker", "_init_worker", "_run_in_worker",
           "_clean", "_csv_text"]
