"""``summary.csv``: one tidy row per run of a results folder, read back from the run files.

Rows are sorted by (group, scenario, planner, compat, robots, start), the formation's ``None``
start first, so two sweeps of the same runs give the same file. :data:`TIMING_COLUMNS` are the
only columns that differ between two reproductions (wall times and the oracle cache's state).
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

from ..files import write_text_atomic
from .record import run_dir

__all__ = ["SUMMARY_COLUMNS", "TIMING_COLUMNS", "load_runs", "summary_rows", "write_summary"]

SUMMARY_COLUMNS = [
    "group", "scenario", "planner", "compat", "start", "robots", "per_robot_view_reward", "mean_view_reward",
    "objective", "collision_rate", "env_collisions", "inter_robot_collisions", "states_explored",
    "cache_hits", "cache_misses", "render_seconds", "build_seconds", "solve_seconds", "total_seconds",
]
#: Columns that measure time (and cache state): the only ones that differ between two reproductions.
TIMING_COLUMNS = ("cache_hits", "cache_misses", "render_seconds", "build_seconds", "solve_seconds", "total_seconds")


def load_runs(out: str | os.PathLike[str]) -> list[dict]:
    """Every run JSON under ``<out>/runs``, sorted deterministically."""
    runs = []
    for path in sorted(run_dir(out).glob("*.json")):
        with open(path) as fh:
            runs.append(json.load(fh))
    runs.sort(key=lambda r: (r.get("group", ""), r["scenario"], r["planner"], r["compat"],
                             r.get("robots", 0), -1 if r["start"] is None else r["start"]))
    return runs


def summary_rows(runs: list[dict]) -> list[dict]:
    """The rows of ``summary.csv`` (columns :data:`SUMMARY_COLUMNS`) for ``runs``, in their order."""
    rows = []
    for r in runs:
        sec = r["seconds"]
        rows.append({
            "group": r.get("group", "main"), "scenario": r["scenario"], "planner": r["planner"],
            "compat": r["compat"], "start": "" if r["start"] is None else r["start"], "robots": r["robots"],
            "per_robot_view_reward": repr(float(r["per_robot_view_reward"])),
            "mean_view_reward": repr(float(r["mean_view_reward"])), "objective": repr(float(r["objective"])),
            "collision_rate": r["collision_rate"], "env_collisions": r["env_collisions"],
            "inter_robot_collisions": r["inter_robot_collisions"], "states_explored": sum(r["states_explored"]),
            "cache_hits": r["cache"].get("hits", 0), "cache_misses": r["cache"].get("misses", 0),
            "render_seconds": f"{sec.get('render', 0.0):.4f}", "build_seconds": f"{sec.get('build', 0.0):.4f}",
            "solve_seconds": f"{sec.get('solve', 0.0):.4f}", "total_seconds": f"{sec.get('total', 0.0):.4f}",
        })
    return rows


def write_summary(out: str | os.PathLike[str]) -> Path:
    """``<out>/summary.csv``: one tidy row per run (columns :data:`SUMMARY_COLUMNS`), written atomically."""
    rows = summary_rows(load_runs(out))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=SUMMARY_COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    path = Path(out) / "summary.csv"
    write_text_atomic(path, buf.getvalue())
    return path
