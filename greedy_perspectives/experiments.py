"""Running planners and recording runs: the layer under ``plan``, ``sweep`` and ``reproduce``.

A run is one planner on one scenario and start configuration. :func:`run_record` turns its
:class:`~greedy_perspectives.planners.PlanResult` and metrics into the JSON object documented in
``docs/cli.md`` (a stable interface); :func:`write_run` writes that JSON and a per-step CSV,
atomically.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from . import __version__
from .files import write_json_atomic, write_text_atomic
from .metrics import RunMetrics, evaluate
from .planners import PlanResult, plan
from .scenario import Scenario

__all__ = ["run_plan", "run_record", "write_run", "run_stem"]


def run_plan(scenario: Scenario, oracle, planner: str, start: int | None, compat: str = "paper",
             **kwargs) -> tuple[PlanResult, RunMetrics]:
    """Plan and evaluate one run (metrics averaged as ``compat`` says)."""
    result = plan(planner, scenario, oracle, 0 if start is None else start, compat=compat, **kwargs)
    averaging = "authors-code" if compat == "authors-code" and planner != "formation" else "paper"
    return result, evaluate(result, scenario, averaging=averaging)


def run_stem(scenario: str, planner: str, start: int | None, compat: str) -> str:
    """File name stem of a run: ``split-sequential-3`` (``-authors`` appended in compat mode)."""
    s = f"{scenario}-{planner}" + ("" if start is None else f"-{start}")
    return s + ("-authors" if compat == "authors-code" else "")


def _clean(x):
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, (np.floating,)):
        return _clean(float(x))
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def run_record(result: PlanResult, metrics: RunMetrics, scenario: Scenario) -> dict:
    """The JSON object of one run (``docs/cli.md``)."""
    robots = []
    for r in result.robots:
        entry = {"name": r.name, "tilt": r.camera.tilt, "poses": np.round(r.poses, 9).tolist(),
                 "states_explored": int(r.states_explored)}
        if r.states is not None:
            entry["states"] = r.states.tolist()
        if r.stationary is not None:
            entry["stationary"] = r.stationary.astype(int).tolist()
        robots.append(entry)
    rec = {
        "scenario": result.scenario,
        "planner": result.planner,
        "start": result.start,
        "compat": result.compat,
        "per_robot_view_reward": metrics.per_robot_view_reward,
        "view_reward": [float(v) for v in result.view_reward],
        "mean_view_reward": metrics.mean_view_reward,
        "objective": result.objective,
        "stationary_reward": result.stationary_reward,
        "collision_rate": metrics.collision_rate,
        "env_collisions": metrics.env_collisions,
        "inter_robot_collisions": metrics.inter_robot_collisions,
        "robots": metrics.robots,
        "robots_counted": metrics.robots_counted,
        "averaging": metrics.averaging,
        "seconds": dict(result.timings),
        "states_explored": list(metrics.states_explored),
        "cache": dict(result.cache),
        "info": result.info,
        "trajectories": robots,
        "version": __version__,
    }
    return _clean(rec)


def _csv_text(result: PlanResult) -> str:
    """Per-step CSV: t, R_v(t), and each robot's pose (and state) at t."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["t", "view_reward"]
    for r in result.robots:
        head += [f"{r.name}.{k}" for k in ("x", "y", "z", "yaw")]
        if r.states is not None:
            head += [f"{r.name}.{k}" for k in ("cx", "cy", "heading")]
    w.writerow(head)
    for t in range(result.horizon):
        row = [t, repr(float(result.view_reward[t]))]
        for r in result.robots:
            row += [repr(float(v)) for v in r.poses[t]]
            if r.states is not None:
                row += [int(v) for v in r.states[t]]
        w.writerow(row)
    return buf.getvalue()


def write_run(folder: str | Path, record: dict, result: PlanResult) -> tuple[Path, Path]:
    """Write ``<stem>.json`` and ``<stem>.csv`` into ``folder`` atomically; returns their paths."""
    folder = Path(folder)
    stem = run_stem(record["scenario"], record["planner"], record["start"], record["compat"])
    js, cs = folder / f"{stem}.json", folder / f"{stem}.csv"
    write_text_atomic(cs, _csv_text(result))
    write_json_atomic(js, record)  # last: a run counts as done once its JSON exists
    return js, cs
