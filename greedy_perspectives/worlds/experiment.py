"""The paper's experiment set on your own scenarios: ``reproduce --scenario DIR [DIR ...]``.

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

import os
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import ScenarioError
from ..experiments import Task, load_runs, make_tasks
from ..files import write_text_atomic
from ..scenario import Scenario, load

__all__ = ["user_tasks", "write_user_report", "PLANNERS"]

#: planners run on every user scenario, in table order.
PLANNERS = ("sequential", "nocol", "formation")
_LABEL = {"sequential": "Sequential", "nocol": "Seq. w/o inter-robot", "formation": "Formation"}


def _scenarios(dirs: list[str]) -> dict[str, tuple[str, Scenario]]:
    out: dict[str, tuple[str, Scenario]] = {}
    for d in dirs:
        sc = load(d)
        if sc.name in out:
            raise ScenarioError(str(d), "name", f"{sc.name!r} is also the name of {out[sc.name][0]}: runs are "
                                                "filed by name, so give each scenario its own")
        out[sc.name] = (str(d), sc)
    return out


def user_tasks(dirs: list[str], starts: list[int] | None = None, scaling: bool = True) -> list[Task]:
    """The runs of the module docstring for the scenario folders ``dirs``."""
    tasks: list[Task] = []
    for name, (d, sc) in _scenarios(dirs).items():
        planners = [p for p in PLANNERS if p != "formation" or sc.formation is not None]
        tasks += make_tasks([d], planners, starts, ("paper",), "main")
        if scaling and sc.n_robots > 1:
            ks = range(sc.n_starts) if starts is None else [k for k in starts if 0 <= k < sc.n_starts]
            tasks += [Task(d, "sequential", k, "paper", robots=n, fresh_cache=True, group="scaling")
                      for n in range(1, sc.n_robots + 1) for k in ks]
    return tasks


def _ms(values) -> tuple[float, float, int]:
    v = np.asarray(list(values), dtype=np.float64)
    return (float(v.mean()), float(v.std()), len(v)) if len(v) else (float("nan"), float("nan"), 0)


def _results_table(runs: list[dict], name: str) -> list[str]:
    rows = ["| planner | runs | per-robot view reward | r_c | env. collisions | inter-robot pairs | time (s) |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for p in PLANNERS:
        rs = [r for r in runs if r["scenario"] == name and r["planner"] == p and r.get("group") == "main"]
        if not rs:
            continue
        v, rc, t = _ms(r["per_robot_view_reward"] for r in rs), _ms(r["collision_rate"] for r in rs), \
            _ms(r["seconds"].get("total", 0.0) for r in rs)
        rows.append(f"| {_LABEL[p]} | {v[2]} | {v[0]:.1f} ± {v[1]:.1f} | {rc[0]:.1f} | "
                    f"{sum(r['env_collisions'] for r in rs)} | {sum(r['inter_robot_collisions'] for r in rs)} | {t[0]:.2f} |")
    return rows


def _scaling_rows(runs: list[dict], name: str) -> list[dict]:
    by: dict[int, list[dict]] = {}
    for r in runs:
        if r["scenario"] == name and r.get("group") == "scaling":
            by.setdefault(int(r["robots"]), []).append(r)
    rows = []
    for k in sorted(by):
        t, per, tot = (_ms(r["seconds"].get("total", 0.0) for r in by[k]), _ms(r["per_robot_view_reward"] for r in by[k]),
                       _ms(r["mean_view_reward"] for r in by[k]))
        rows.append({"robots": k, "n": t[2], "time_mean": t[0], "time_std": t[1], "per_mean": per[0],
                     "per_std": per[1], "total_mean": tot[0], "total_std": tot[1]})
    return rows


def _plans_figure(sc: Scenario, runs: list[dict], path: Path) -> Path | None:
    from .. import figures

    recs = {r["planner"]: r for r in runs if r["scenario"] == sc.name and r.get("group") == "main"
            and r["start"] in (0, None)}
    shown = [p for p in PLANNERS if p in recs]
    if not shown:
        return None
    fig, axes = figures.plt.subplots(1, len(shown), figsize=(5.2 * len(shown), 4.6), squeeze=False)
    for ax, p in zip(axes[0], shown):
        figures.draw_map(ax, sc)
        figures.draw_actors(ax, sc)
        poses = [np.asarray(tr["poses"]) for tr in recs[p]["trajectories"]]
        figures.draw_paths(ax, poses, [tr["name"] for tr in recs[p]["trajectories"]])
        ax.set_title(f"{sc.name}: {_LABEL[p]}" + ("" if p == "formation" else ", start 0"))
    return figures.save(fig, path)


def write_user_report(out: str | os.PathLike, dirs: list[str], figures: bool = True,
                      progress: Callable[[str], None] | None = None) -> Path:
    """Write ``<out>/REPORT.md`` (and tables/, figures/) for the scenario folders ``dirs``."""
    out = Path(out)
    say = progress or (lambda m: None)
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
            lines += ["| robots | runs | per-robot view reward | total view reward | time (s) |", "| --- | --- | --- | --- | --- |"]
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
