"""The altitude study (issue 16, part 1): the sequential planner choosing its altitude among
:data:`ALTITUDES` against the paper's fixed :data:`FIXED_ALTITUDE`, on the paper's scenarios.

:func:`variant_scenario` writes, for a shipped scenario, the same scenario with
``motion.altitudes: [3, 5, 7]`` (``max_climb`` 1, ``inter_robot: cell``: a robot's cell is closed
to the others at every level) under the name ``<name>-altitudes``; its map and starts are the
shipped files (by absolute path), its starts at 5 m start at level 1. :func:`altitude_tasks` is the
run list: for each scenario and start, ``sequential`` (inter-robot constraints on, ``paper`` mode)
on the shipped scenario (group ``altitude-fixed``) and on its variant (group ``altitude``).
:func:`altitude_sweep` runs them with the ordinary resumable sweep into ``<folder>/runs``
(``<out>/altitude`` in a reproduction, so the paper's ``runs/`` and ``summary.csv`` stay as they
are), and :func:`altitude_rows` reads the table back from the run files:

- per-robot view reward (mean over starts) fixed and with altitudes, the relative gain, and the
  starts where choosing altitude gains more than :data:`PAYS_PCT` percent;
- where the robots fly: the share of robot-steps at each level; of the steps at the top level,
  the share over a cell that blocks the fixed altitude (flying over an obstacle the 5 m robots
  must go around); and the mean horizontal distance to the nearest actor at each level;
- the cost: reachable states (the MDP's size), views rendered (cache misses; the ratio is NaN
  when the fixed runs rendered nothing, as after a reproduction's main sweep), build + solve
  seconds and total plan seconds, each as the variant's mean over the fixed one's.

Times depend on the cache (a run rendering nothing is fast): the state and render counts are the
cache-independent cost; ``study altitude --fresh-cache`` times every run cold.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..files import write_text_atomic
from ..scenario import PAPER_SCENARIOS, Scenario, load, resolve
from .summary import load_runs
from .sweep import SweepReport, sweep
from .tasks import Task

__all__ = ["ALTITUDES", "FIXED_ALTITUDE", "PAYS_PCT", "REPRODUCE_STARTS", "variant_scenario", "altitude_tasks",
           "altitude_sweep", "altitude_rows", "VARIANT_SUFFIX"]

ALTITUDES = (3.0, 5.0, 7.0)  # m: the levels the planner chooses from (issue 16)
FIXED_ALTITUDE = 5.0  # m: the paper's flight altitude, every shipped scenario's
PAYS_PCT = 0.5  # %: a start where altitude gains more than this counts as one where it pays
#: Starts of each scenario the study runs inside ``reproduce`` (the first of those asked for): all
#: 10, as issue 16 asks. The reproduction's budget is 15 min cold on 2 cores; with the scaling
#: experiment taken from one whole-team run per start, a cold reproduce with all 10 fits (measured
#: in docs/performance.md). ``study altitude`` runs every start by default too.
REPRODUCE_STARTS = 10
VARIANT_SUFFIX = "-altitudes"


def variant_scenario(name: str, folder: str | os.PathLike[str], altitudes: Sequence[float] = ALTITUDES) -> Path:
    """Write ``<folder>/<name>-altitudes/scenario.yaml``: shipped scenario ``name`` with
    ``motion.altitudes`` (module doc); returns its path. Idempotent (same text every time)."""
    src = resolve(name)
    data = yaml.safe_load(src.read_text(encoding="utf-8"))
    data["name"] = f"{data.get('name', name)}{VARIANT_SUFFIX}"
    data["description"] = (f"{data.get('description', '')} Variant: altitude chosen among "
                           f"{', '.join(f'{z:g}' for z in altitudes)} m (issue 16).").strip()
    data["world"]["height_map"] = str((src.parent / data["world"]["height_map"]).resolve())
    if data.get("starts"):
        data["starts"] = str((src.parent / data["starts"]).resolve())
    data["motion"]["altitudes"] = [float(z) for z in altitudes]
    data["motion"]["max_climb"] = 1
    data.setdefault("planner", {})["inter_robot"] = "cell"
    path = Path(folder) / f"{name}{VARIANT_SUFFIX}" / "scenario.yaml"
    text = yaml.safe_dump(data, sort_keys=False)
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        write_text_atomic(path, text)
    return path


def altitude_tasks(folder: str | os.PathLike[str], names: Sequence[str] | None = None,
                   starts: Sequence[int] | None = None, fresh_cache: bool = False) -> list[Task]:
    """The study's runs (module doc) on ``names`` (default the paper's five) and ``starts``
    (default all); variant scenarios are written under ``<folder>/scenarios``."""
    tasks = []
    for name in names or PAPER_SCENARIOS:
        sc = load(name)
        ks = range(sc.n_starts) if starts is None else [k for k in starts if 0 <= k < sc.n_starts]
        variant = str(variant_scenario(name, Path(folder) / "scenarios"))
        for k in ks:
            tasks.append(Task(name, "sequential", k, "paper", fresh_cache=fresh_cache, group="altitude-fixed"))
            tasks.append(Task(variant, "sequential", k, "paper", fresh_cache=fresh_cache, group="altitude"))
    return tasks


def altitude_sweep(folder: str | os.PathLike[str], names: Sequence[str] | None = None,
                   starts: Sequence[int] | None = None, fresh_cache: bool = False, **sweep_options: Any) -> SweepReport:
    """Run :func:`altitude_tasks` into ``<folder>/runs`` (resumable; ``sweep_options`` go to
    :func:`~.sweep.sweep`: workers, backend, cache_dir, progress, force, ...)."""
    return sweep(altitude_tasks(folder, names, starts, fresh_cache), folder, **sweep_options)


def _where(run: dict[str, Any], sc: Scenario) -> dict[str, np.ndarray]:
    """Per robot-step of a variant run: its level, whether its cell blocks the fixed altitude,
    and its horizontal distance (m) to the nearest actor."""
    poses = np.array([t["poses"] for t in run["trajectories"]], dtype=np.float64)  # (N, T, 4)
    levels = np.array([t["levels"] for t in run["trajectories"]], dtype=np.int64)  # (N, T)
    g = sc.world.grid_size
    cells = np.floor(poses[..., :2] / g).astype(np.int64)
    over = sc.world.height_map[cells[..., 0], cells[..., 1]] >= FIXED_ALTITUDE  # (N, T)
    actors = np.stack([a.trajectory[:, :2] for a in sc.actors], axis=1)  # (T, A, 2)
    d = np.linalg.norm(poses[:, :, None, :2] - actors[None], axis=3).min(axis=2)  # (N, T)
    return {"level": levels.ravel(), "over": over.ravel(), "dist": d.ravel()}


def _mean(xs: list[float]) -> float:
    return float(np.mean(xs)) if xs else math.nan


def altitude_rows(folder: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """One row per scenario with runs in ``<folder>/runs`` (paper order): the table's numbers
    (module doc), over the starts that have both runs."""
    runs = load_runs(folder)
    fixed = {(r["scenario"], r["start"]): r for r in runs if r.get("group") == "altitude-fixed"}
    var = {(r["scenario"][: -len(VARIANT_SUFFIX)], r["start"]): r for r in runs if r.get("group") == "altitude"}
    rows = []
    for name in PAPER_SCENARIOS:
        ks = sorted(k for (s, k) in fixed if s == name and (s, k) in var)
        if not ks:
            continue
        f = [fixed[(name, k)] for k in ks]
        v = [var[(name, k)] for k in ks]
        sc = load(variant_scenario(name, Path(folder) / "scenarios"))
        where = [_where(r, sc) for r in v]
        level = np.concatenate([w["level"] for w in where])
        over = np.concatenate([w["over"] for w in where])
        dist = np.concatenate([w["dist"] for w in where])
        top = level == len(ALTITUDES) - 1
        gains = [100.0 * (b["per_robot_view_reward"] / a["per_robot_view_reward"] - 1.0) for a, b in zip(f, v)]

        def ratio(key: Any, f: list[dict[str, Any]] = f, v: list[dict[str, Any]] = v) -> float:
            den = _mean([key(a) for a in f])  # 0 when the fixed runs rendered nothing (a warm cache)
            return _mean([key(b) for b in v]) / den if den > 0 else math.nan

        rows.append({
            "scenario": name, "starts": ks,
            "fixed": _mean([r["per_robot_view_reward"] for r in f]),
            "altitudes": _mean([r["per_robot_view_reward"] for r in v]),
            "gain_pct": _mean(gains), "gains_pct": gains,
            "pays": int(sum(g > PAYS_PCT for g in gains)),
            "level_share": [float((level == lv).mean()) for lv in range(len(ALTITUDES))],
            "top_over_blocked": float(over[top].mean()) if top.any() else math.nan,
            "dist_by_level": [float(dist[level == lv].mean()) if (level == lv).any() else math.nan
                              for lv in range(len(ALTITUDES))],
            "states_ratio": ratio(lambda r: sum(r["states_explored"])),
            "rendered_ratio": ratio(lambda r: r["cache"].get("misses", 0)),
            "altitudes_rendered": _mean([r["cache"].get("misses", 0) for r in v]),
            "solve_ratio": ratio(lambda r: r["seconds"]["build"] + r["seconds"]["solve"]),
            "time_ratio": ratio(lambda r: r["seconds"]["total"]),
            "fixed_seconds": _mean([r["seconds"]["total"] for r in f]),
            "altitudes_seconds": _mean([r["seconds"]["total"] for r in v]),
            "fixed_collisions": int(sum(r["env_collisions"] + r["inter_robot_collisions"] for r in f)),
            "altitudes_collisions": int(sum(r["env_collisions"] + r["inter_robot_collisions"] for r in v)),
        })
    return rows
