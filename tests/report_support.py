"""Helpers shared by the report and figure tests: real sweeps into session folders, and
synthetic run records.

:func:`swept` runs a list of tasks into ``<session tmp>/<name>`` with one oracle disk cache
shared by every report and figure test module (the sweep is resumable, so a module asking for a
folder another module already filled plans nothing, and a plan another folder already rendered
reads its views from the cache). :func:`record` builds a run record with the fields the report
reads, for tests of exact aggregates.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from greedy_perspectives.runs import Task, sweep


def swept(tmp_path_factory: pytest.TempPathFactory, name: str, tasks: list[Task]) -> Path:
    """The results folder ``<session tmp>/<name>`` after sweeping ``tasks`` into it (1 worker)."""
    base = tmp_path_factory.getbasetemp()
    out = base / name
    rep = sweep(tasks, out, workers=1, cache_dir=base / "report-oracle-cache")
    assert rep.ok, rep.failed
    return out


def split_sequential_0(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The run record of Split, Sequential, start 0, paper mode."""
    out = swept(tmp_path_factory, "split-sequential-0", [Task("split", "sequential", 0, "paper")])
    return json.loads((out / "runs" / "split-sequential-0.json").read_text())


def record(scenario: str = "split", planner: str = "sequential", compat: str = "paper", start: int | None = 0,
           group: str | None = "main", per: float = 10.0, **fields: Any) -> dict[str, Any]:
    """A run record with the fields the report reads (``per``: per-robot view reward); ``group``
    None leaves the key out (old run files had none: it means ``main``)."""
    r: dict[str, Any] = {"scenario": scenario, "planner": planner, "compat": compat, "start": start,
                         "per_robot_view_reward": per, "mean_view_reward": per * 4, "view_reward": [per * 4] * 3,
                         "robots": 4, "robots_counted": 4, "collision_rate": 0.0, "inter_robot_collisions": 0,
                         "env_collisions": 0, "seconds": {"total": 1.0, "render": 0.5, "build": 0.1, "solve": 0.2},
                         "cache": {"hits": 3, "misses": 1}, "states_explored": [10, 20], "trajectories": []}
    if group is not None:
        r["group"] = group
    r.update(fields)
    return r
