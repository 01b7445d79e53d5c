"""The paper's experiment set on your own scenarios: ``reproduce --scenario DIR [DIR ...]``.

:func:`reproduce_scenarios` is the API function behind it: :func:`user_tasks`, run with
:func:`greedy_perspectives.runs.sweep` (resumable), ``summary.csv``, then :func:`write_user_report`.

:func:`user_tasks` lists, per scenario, the runs the paper made on its own five (section
"Experiments"): the sequential planner with and without inter-robot constraints on every start
configuration, the formation baseline (when the scenario has a formation section), all in
``paper`` mode; and, where the scenario has more than one robot, the scaling experiment: the
sequential planner with the first 1..N robots on every start, each with a fresh cache so its time
includes its rendering (paper Fig. "scale"). The authors-code mode and its quirks exist to
match the published numbers, which user scenarios do not have, so they are left out.

:func:`write_user_report` writes ``REPORT.md``, ``tables/*.md`` and ``figures/`` from the run
files: per scenario a table of per-robot view reward (mean +- pstdev over starts, as the paper),
collision rate r_c, environment collisions, inter-robot pairs and planning time; the plans of
start configuration 0 on the map; and the scaling figure. There is no "published" column.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ScenarioError
from ..files import write_text_atomic
from ..runs.api import Progress
from ..runs.inputs import parse_starts
from ..runs.summary import load_runs, write_summary
from ..runs.sweep import SweepReport, sweep
from ..runs.tasks import Task, make_tasks, scaling_tasks
from ..scenario import Scenario, load

__all__ = ["reproduce_scenarios", "user_tasks", "write_user_report", "PLANNERS"]

log = logging.getLogger("greedy_perspectives.worlds")

#: planners run on every user scenario, in table order.
PLANNERS = ("sequential", "nocol", "formation")
_LABEL = {"sequential": "Sequential", "nocol": "Seq. w/o inter-robot", "formation": "Formation"}


def _scenarios(dirs: Sequence[str]) -> dict[str, tuple[str, Scenario]]:
    out: dict[str, tuple[str, Scenario]] = {}
    for d in dirs:
        sc = load(d)
        if sc.name in out:
            raise ScenarioError(str(d), "name", f"{sc.name!r} is also the name of {out[sc.name][0]}: runs are "
                                                "filed by name, so give each scenario its own")
        out[sc.name] = (str(d), sc)
    return out


def user_tasks(dirs: Sequence[str], starts: Sequence[int] | None = None, scaling: bool = True) -> list[Task]:
    """The runs of the module docstring for the scenario folders ``dirs``."""
    tasks: list[Task] = []
    for d, sc in _scenarios(dirs).values():
        planners = [p for p in PLANNERS if p != "formation" or sc.formation is not None]
        tasks += make_tasks([d], planners, None if starts is None else list(starts), ("paper",), "main")
        if scaling and sc.n_robots > 1:
            tasks += scaling_tasks(d, None if starts is None else list(starts))
    return tasks


def _ms(values: Iterable[float]) -> tuple[float, float, int]:
    v = np.asarray(list(values), dtype=np.float64)
    return (float(v.mean()), float(v.std()), len(v)) if len(v) else (float("nan"), float("nan"), 0)


def _results_table(runs: list[dict[str, Any]], name: str) -> list[str]:
    rows = ["| planner | runs | per-robot view reward | r_c | env. collisions | inter-robot pairs | time (s) |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for p in PLANNERS:
        rs = [r for r in runs if r["scenario"] == name and r["planner"] == p and r.get("group") == "main"]
        if not rs:
            continue
        v, rc, t = _ms(r["per_robot_view_reward"] for r in rs), _ms(r["collision_rate"] for r in rs), \
            _ms(r["seconds"].get("total", 0.0) for r in rs)
        rows.append(f"| {_LABEL[p]} | {v[2]} | {v[0]:.1f} ± {v[1]:.1f} | {rc[0]:.1f} | "
                    f"{sum(r['env_collisions'] for r in rs)} | {sum(r['inter_robot_collisions'] for r in rs)} | "
                    f"{t[0]:.2f} |")
    return rows


def _scaling_rows(runs: list[dict[str, Any]], name: str) -> list[dict[str, Any]]:
    by: dict[int, list[dict[str, Any]]] = {}
    for r in runs:
        if r["scenario"] == name and r.get("group") == "scaling":
            by.setdefault(int(r["robots"]), []).append(r)
    rows = []
    for k in sorted(by):
        t = _ms(r["seconds"].get("total", 0.0) for r in by[k])
        per, tot = _ms(r["per_robot_view_reward"] for r in by[k]), _ms(r["mean_view_reward"] for r in by[k])
        rows.append({"robots": k, "n": t[2], "time_mean": t[0], "time_std": t[1], "per_mean": per[0],
                     "per_std": per[1], "total_mean": tot[0], "total_std": tot[1]})
    return rows


def _plans_figure(sc: Scenario, runs: list[dict[str, Any]], path: Path) -> Path | None:
    from .. import figures
    from ..figures.canvas import panel_grid

    recs = {r["planner"]: r for r in runs if r["scenario"] == sc.name and r.get("group") == "main"
            and r["start"] in (0, None)}
    shown = [p for p in PLANNERS if p in recs]
    if not shown:
        return None
    fig, axes, _ = panel_grid(len(shown), 5.2, 4.6, ncols=len(shown))
    for ax, p in zip(axes, shown):
        figures.draw_map(ax, sc)
        figures.draw_actors(ax, sc)
        poses = [np.asarray(tr["poses"]) for tr in recs[p]["trajectories"]]
        figures.draw_paths(ax, poses, [tr["name"] for tr in recs[p]["trajectories"]])
        ax.set_title(f"{sc.name}: {_LABEL[p]}" + ("" if p == "formation" else ", start 0"))
    return figures.save(fig, path)


def write_user_report(out: str | os.PathLike[str], dirs: Sequence[str], figures: bool = True,
                      progress: Callable[[str], None] | None = None) -> Path:
    """Write ``<out>/REPORT.md`` (and tables/, figures/) for the scenario folders ``dirs``;
    ``progress(line)`` (default: the ``greedy_perspectives.worlds`` logger at INFO) hears each step."""
    out = Path(out)
    say = progress or log.info
    runs = load_runs(out) if (out / "runs").is_dir() else []
    say(f"report: {len(runs)} run files")
    lines = ["# Experiments on your scenarios", "",
             "The paper's experiment set (docs/worlds.md, \"Every experiment on any scenario\"), paper mode. "
             "Per-robot view reward: mean ± population standard deviation over start configurations. The formation "
             "flies robots_per_actor x actors robots; per-robot numbers divide by the scenario's robots for every "
             "planner (the paper's rule for Forest).", ""]
    for name, (d, sc) in _scenarios(dirs).items():
        table = _results_table(runs, name)
        write_text_atomic(out / "tables" / f"{name}_results.md", "\n".join(table) + "\n")
        lines += [f"## {name}", "", f"`{d}`: {sc.world.shape[0]} x {sc.world.shape[1]} cells, "
                  f"{int(sc.world.blocked.sum())} blocked, {sc.n_robots} robots, {sc.n_actors} actors, "
                  f"{sc.horizon} steps, {sc.n_starts} start configurations.", ""] + table + [""]
        scaling = _scaling_rows(runs, name)
        if scaling:
            lines += ["| robots | runs | per-robot view reward | total view reward | time (s) |",
                      "| --- | --- | --- | --- | --- |"]
            lines += [f"| {r['robots']} | {r['n']} | {r['per_mean']:.1f} ± {r['per_std']:.1f} | "
                      f"{r['total_mean']:.1f} ± {r['total_std']:.1f} | {r['time_mean']:.2f} ± {r['time_std']:.2f} |"
                      for r in scaling] + [""]
        if figures:
            from ..figures import scaling_figure

            fig = _plans_figure(sc, runs, out / "figures" / f"{name}_plans.png")
            if fig is not None:
                lines += [f"![{name} plans](figures/{fig.name})", ""]
            if scaling:
                scaling_figure(scaling, out / "figures" / f"{name}_scaling.png", title=f"{name}: scaling")
                lines += [f"![{name} scaling](figures/{name}_scaling.png)", ""]
    path = out / "REPORT.md"
    write_text_atomic(path, "\n".join(lines))
    say(f"report: {path}")
    return path


def reproduce_scenarios(dirs: Sequence[str], starts: str | Sequence[int] = "all", scaling: bool = True,
                        figures: bool = True, out: str | os.PathLike[str] = "results", workers: int | None = None,
                        force: bool = False, executor: str = "local", address: str | None = None,
                        backend: str | None = None, cache_dir: str | os.PathLike[str] | None = None,
                        progress: Progress | None = None,
                        on_swept: Callable[[SweepReport], None] | None = None) -> tuple[SweepReport, Path]:
    """Run :func:`user_tasks` of the scenario folders ``dirs`` (``starts``: ``all``, ``K``, ``K-L``,
    ``K,L,...`` or a sequence; they must exist in the scenario with the most starts, and each
    scenario runs the ones it has) into ``out/runs``, write
    ``out/summary.csv``, call ``on_swept(report)``, then write the report (:func:`write_user_report`).
    Arguments as :func:`greedy_perspectives.runs.reproduce`; returns the sweep's report and the path
    of REPORT.md."""
    n_starts = max(sc.n_starts for _, sc in _scenarios(dirs).values())
    ks = None if isinstance(starts, str) and starts.strip().lower() == "all" else parse_starts(starts, n_starts)
    tasks = user_tasks(dirs, ks, scaling=scaling)
    report = sweep(tasks, out, workers=workers, force=force, executor=executor, backend=backend,
                   progress=progress, cache_dir=cache_dir, address=address)
    write_summary(out)
    if on_swept is not None:
        on_swept(report)
    return report, write_user_report(out, dirs, figures=figures)
