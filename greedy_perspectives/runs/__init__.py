"""Running planners and recording runs: the layer under ``plan``, ``sweep``, ``reproduce``, ``render``
and ``doctor``.

The data flows one way, and no module imports one below it in this list:

- :mod:`.record`: a run's JSON object (``docs/cli.md``), its per-step CSV, its file stem;
- :mod:`.summary`: ``summary.csv``, read back from the run files;
- :mod:`.inputs`: :class:`InputError` and the checks of run options (starts, indices);
- :mod:`.tasks`: :class:`Task` (one run of a sweep), the task lists, what is left to do;
- :mod:`.queue`: :class:`WorkQueue`, the one hand-out order of the local pool and Ray;
- :mod:`.worker`: :func:`run_plan` and the per-process :class:`Worker`;
- :mod:`.distributed`: Ray actors (``--executor ray``);
- :mod:`.sweep`: :func:`sweep`, resumable, over either executor;
- :mod:`.api`: :func:`plan_runs`, :func:`sweep_scenarios`, :func:`reproduce`, the CLI's entry points;
- :mod:`.view` / :mod:`.doctor`: :func:`render_view` and :func:`doctor`.
"""

from __future__ import annotations

from .api import plan_runs, reproduce, sweep_scenarios
from .doctor import DoctorReport, doctor
from .inputs import InputError, check_index, parse_starts
from .queue import WorkQueue
from .record import run_dir, run_record, run_stem, write_run
from .summary import SUMMARY_COLUMNS, TIMING_COLUMNS, load_runs, summary_rows, write_summary
from .sweep import EXECUTORS, SweepReport, sweep
from .tasks import PAPER_SCENARIOS, Task, load_name, make_tasks, pending, reproduce_tasks
from .view import View, render_view
from .worker import Worker, run_plan

__all__ = ["plan_runs", "sweep_scenarios", "reproduce", "render_view", "View", "doctor", "DoctorReport",
           "InputError", "parse_starts", "check_index", "WorkQueue", "run_dir", "run_record", "run_stem",
           "write_run", "SUMMARY_COLUMNS", "TIMING_COLUMNS", "load_runs", "summary_rows", "write_summary",
           "EXECUTORS", "SweepReport", "sweep", "PAPER_SCENARIOS", "Task", "load_name", "make_tasks", "pending",
           "reproduce_tasks", "Worker", "run_plan"]
