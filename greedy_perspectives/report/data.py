"""The report's input: the run files of a results folder, indexed, and the scenario files.

A *run record* is the dict a sweep wrote as ``<out>/runs/<stem>.json``
(:func:`greedy_perspectives.runs.load_runs`): keys ``group`` (``main``, ``quirks``,
``round-robin``, ``scaling``; missing means ``main``), ``scenario``, ``planner``, ``compat``,
``start`` (None for the formation), ``per_robot_view_reward``, ``view_reward`` (``R_v(t)`` per
step), ``seconds``, ``cache``, ``trajectories``, ... :class:`ReportData` indexes them; everything
the report says about runs is computed from it. This module reads files and aggregates numbers;
it never renders.

Order: records of one key are sorted by start (the formation's ``None`` first), so every
aggregate is independent of the order the files were listed in.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import paper
from ..runs.summary import load_runs
from ..scenario import Camera, Scenario

__all__ = ["ReportData", "Record", "NOT_RUN", "load_study", "MODES", "MODE_TITLES", "load_report_data",
           "load_scenarios", "scaling_rows", "scaling_label", "first_start", "plan_inputs", "mean_std", "h1_per_robot",
           "starts_note", "pct"]

#: A run record (one run file's JSON).
Record = dict[str, Any]

#: The text of a cell, verdict or figure whose runs are missing.
NOT_RUN = "not run"
#: The two modes of Table II: the authors' code (their numbers) and the paper's method (ours).
MODES = ("authors-code", "paper")
MODE_TITLES = {"authors-code": "authors-code mode", "paper": "paper mode"}


def mean_std(values: Iterable[float]) -> tuple[float, float, int]:
    """Mean, population std and count of ``values`` (``nan, nan, 0`` for none)."""
    a = np.asarray(list(values), dtype=np.float64)
    if a.size == 0:
        return math.nan, math.nan, 0
    return float(a.mean()), float(a.std()), int(a.size)


class ReportData:
    """The run records of a results folder, indexed by (group, scenario, planner, compat).

    Scaling runs are kept apart in :attr:`scaling_runs` (robots -> records) for one scenario,
    :attr:`scaling_scenario`: Large when it has scaling runs (the paper's), else the first name
    in sorted order; scaling runs of other scenarios are ignored.
    """

    def __init__(self, runs: list[Record]):
        self.runs = runs
        self.by: dict[tuple[str, str, str, str], list[Record]] = defaultdict(list)
        self.scaling_runs: dict[int, list[Record]] = defaultdict(list)
        names = sorted({r["scenario"] for r in runs if r.get("group") == "scaling"})
        #: the scenario of the scaling experiment (Large in the paper; the first other one otherwise)
        self.scaling_scenario: str | None = "large" if "large" in names else (names[0] if names else None)
        for r in runs:
            group = r.get("group", "main")
            if group == "scaling":
                if r["scenario"] == self.scaling_scenario:
                    self.scaling_runs[int(r.get("robots_requested") or r["robots"])].append(r)
                continue
            self.by[(group, r["scenario"], r["planner"], r["compat"])].append(r)
        for lst in list(self.by.values()) + list(self.scaling_runs.values()):
            lst.sort(key=lambda r: -1 if r["start"] is None else r["start"])

    def get(self, group: str, scenario: str, planner: str, compat: str) -> list[Record]:
        """The records of one key, by start (``[]`` if none)."""
        return self.by.get((group, scenario, planner, compat), [])

    def main(self, scenario: str, planner: str, compat: str) -> list[Record]:
        """:meth:`get` of the ``main`` group."""
        return self.get("main", scenario, planner, compat)

    def values(self, group: str, scenario: str, planner: str, compat: str) -> list[float]:
        """The per-robot view rewards of one key's records, by start."""
        return [float(r["per_robot_view_reward"]) for r in self.get(group, scenario, planner, compat)]

    def formation(self, scenario: str, compat: str) -> float | None:
        """The main formation run's per-robot view reward, or None if it was not run."""
        rs = self.main(scenario, "formation", compat)
        return float(rs[0]["per_robot_view_reward"]) if rs else None

    def groups(self) -> dict[str, int]:
        """Number of runs per group, groups in sorted order."""
        out: dict[str, int] = defaultdict(int)
        for r in self.runs:
            out[r.get("group", "main")] += 1
        return dict(sorted(out.items()))


def load_study(out: str | Path | None, folder: str, *keys: str) -> dict[str, Any] | None:
    """``<out>/<folder>/study.json`` as a dict when it is readable and has every one of ``keys``
    non-empty, else None (a study that did not run, or one killed before it wrote its last file)."""
    if out is None:
        return None
    try:
        obj = json.loads((Path(out) / folder / "study.json").read_text())
    except (OSError, ValueError):
        return None
    return obj if isinstance(obj, dict) and all(obj.get(k) for k in keys) else None


def load_report_data(out: str | Path) -> ReportData:
    """:class:`ReportData` of ``<out>/runs/*.json`` (no records if there is no ``runs`` folder)."""
    out = Path(out)
    return ReportData(load_runs(out) if (out / "runs").is_dir() else [])


def load_scenarios() -> dict[str, Scenario]:
    """The paper's scenarios by name, in Table II order; a scenario whose files do not load is
    left out (its rows say "not run")."""
    from ..scenario import load

    scenarios = {}
    for s in paper.SCENARIOS:
        try:
            scenarios[s] = load(s)
        except Exception:  # a missing scenario file leaves its rows "not run"
            pass
    return scenarios


def h1_per_robot(r: Record) -> float:
    """The authors' averaging recomputed from a run's ``R_v(t)`` list: sum over H steps / (H + 1),
    divided by the robots counted."""
    v = np.asarray(r["view_reward"], dtype=np.float64)
    return float(v.sum() / (len(v) + 1) / r["robots_counted"])


def starts_note(n: int) -> str:
    """``" (n=3)"`` unless all 10 start configurations were run."""
    return "" if n == 10 else f" (n={n})"


def pct(x: float) -> str:
    """A ratio minus one as a signed percentage: ``0.0123`` -> ``+1.2%``."""
    return f"{100 * x:+.1f}%"


def scaling_rows(data: ReportData) -> list[dict[str, Any]]:
    """One dict per team size of the scaling runs, by robots: ``robots``, ``n`` (runs), ``starts``,
    mean (and std) over the runs of planning time ``time_*``, ``render_mean`` and
    ``solve_*`` (build + solve) in s, ``views_mean`` (views rendered = cache misses), per-robot
    ``per_*`` and total ``total_*`` (mean R_v) view reward."""
    rows = []
    for k in sorted(data.scaling_runs):
        rs = data.scaling_runs[k]
        t = mean_std(r["seconds"].get("total", 0.0) for r in rs)
        rend = mean_std(r["seconds"].get("render", 0.0) for r in rs)
        per = mean_std(r["per_robot_view_reward"] for r in rs)
        tot = mean_std(r["mean_view_reward"] for r in rs)
        bs = mean_std(r["seconds"].get("build", 0.0) + r["seconds"].get("solve", 0.0) for r in rs)
        miss = mean_std(r["cache"].get("misses", 0) for r in rs)
        rows.append({"robots": k, "n": t[2], "time_mean": t[0], "time_std": t[1], "render_mean": rend[0],
                     "solve_mean": bs[0], "solve_std": bs[1], "views_mean": miss[0],
                     "per_mean": per[0], "per_std": per[1], "total_mean": tot[0], "total_std": tot[1],
                     "starts": sorted(r["start"] for r in rs)})
    return rows


def first_start(data: ReportData, s: str, planner: str = "sequential", mode: str = "paper") -> Record | None:
    """The main run of the lowest start of ``(s, planner, mode)``, or None."""
    rs = data.main(s, planner, mode)
    return rs[0] if rs else None


def plan_inputs(record: Record, scenario: Scenario) -> tuple[list[np.ndarray], list[Camera], list[str]]:
    """A run's plan as drawn: per robot the ``(T, 4) float64`` poses x, y, z, yaw (m, m, m, rad),
    the scenario's camera with the run's tilt, and the robot's name."""
    poses = [np.asarray(tr["poses"], dtype=np.float64) for tr in record["trajectories"]]
    cams = [replace(scenario.robots[i].camera, tilt=float(tr["tilt"])) for i, tr in enumerate(record["trajectories"])]
    names = [tr["name"] for tr in record["trajectories"]]
    return poses, cams, names


def scaling_label(data: ReportData) -> str:
    """``"Large, 1..18 robots"``: the scaling experiment's scenario and team sizes, or "not run"."""
    if not data.scaling_runs:
        return NOT_RUN
    ks = sorted(data.scaling_runs)
    return f"{(data.scaling_scenario or '').capitalize()}, {ks[0]}..{ks[-1]} robots"
