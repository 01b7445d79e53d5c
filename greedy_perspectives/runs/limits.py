"""The "under equal limits" experiment (issue 16, part 5): who wins when every plan keeps the same
motion model and constraints.

Runs, on the five paper scenarios x their starts, in ``paper`` mode:

- group ``main`` (shared with ``reproduce``): the formation as the paper (no motion model, no
  collisions) and the sequential planner with the scenario's motion model;
- group ``limits``: the feasible formation (``formation-tracking``, :mod:`greedy_perspectives.
  planners.tracking`) with the scenario's motion model;
- group ``limits-fast``: the sequential planner and the feasible formation under the ``fast``
  motion variant (:mod:`.variants`: two cells per step in any direction, as fast as the actors).

:func:`limits_tasks` lists the last two groups (``reproduce`` adds them to its sweep);
:func:`study_tasks` adds the ``main`` runs the table needs, for :func:`limits_study` (``study
limits``), which sweeps them into a results folder (resumable; the same run files ``reproduce``
writes) and writes ``LIMITS.md`` there (:func:`greedy_perspectives.report.limits.limits_markdown`).
"""

from __future__ import annotations

import os
from pathlib import Path

from .sweep import PROGRESS_EVERY_S, SweepReport, sweep
from .tasks import PAPER_SCENARIOS, Task, make_tasks

__all__ = ["limits_tasks", "study_tasks", "limits_study", "LIMITS_GROUPS"]

#: The groups of this experiment's own runs: (group, motion variant).
LIMITS_GROUPS = (("limits", "paper"), ("limits-fast", "fast"))


def limits_tasks(names: list[str] | None = None, starts: list[int] | None = None) -> list[Task]:
    """The feasible formation (paper and fast motion) and the sequential planner under fast motion
    on ``names`` (default: the paper scenarios) x ``starts`` (default: all), paper mode."""
    names = list(PAPER_SCENARIOS) if names is None else names
    tasks = [Task(t.scenario, t.planner, t.start, t.compat, group="limits")
             for t in make_tasks(names, ["formation-tracking"], starts)]
    tasks += [Task(t.scenario, t.planner, t.start, t.compat, group="limits-fast", motion="fast")
              for t in make_tasks(names, ["sequential", "formation-tracking"], starts)]
    return tasks


def study_tasks(names: list[str] | None = None, starts: list[int] | None = None) -> list[Task]:
    """:func:`limits_tasks` and the ``main`` runs the table compares them with (formation and
    sequential, paper mode): the same tasks, so the same run files, as ``reproduce``'s."""
    names = list(PAPER_SCENARIOS) if names is None else names
    return make_tasks(names, ["sequential", "formation"], starts, ("paper",), "main") + limits_tasks(names, starts)


def limits_study(out: str | os.PathLike[str], names: list[str] | None = None, starts: list[int] | None = None,
                 workers: int | None = None, backend: str | None = None,
                 cache_dir: str | os.PathLike[str] | None = None,
                 log_every: float | None = PROGRESS_EVERY_S) -> tuple[SweepReport, Path]:
    """Sweep :func:`study_tasks` into ``out/runs`` and write ``out/LIMITS.md``; returns the
    sweep's report and the path of LIMITS.md."""
    from ..files import write_text_atomic
    from ..report.data import load_report_data
    from ..report.limits import limits_markdown

    report = sweep(study_tasks(names, starts), out, workers=workers, backend=backend, cache_dir=cache_dir,
                   log_every=log_every)
    path = Path(out) / "LIMITS.md"
    write_text_atomic(path, "\n".join(limits_markdown(load_report_data(Path(out)), report.seconds)) + "\n")
    return report, path
