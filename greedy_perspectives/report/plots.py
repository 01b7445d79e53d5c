"""The report's figures: which plots are made, from which runs, under which file names.

:func:`make_figures` feeds :mod:`greedy_perspectives.figures` from the run files
(:class:`~.data.ReportData`); the first-person views of the trajectory figure and the animations
come from :class:`~.rerender.Rerenderer` (the report's only renderer). Each figure is one small
function in :func:`_figures`, keyed by its name; one that has no runs returns None ("not run"),
and one that fails is reported as ``"failed: <error>"`` without losing the report.

Files, under ``<out>/figures/``: ``scenarios.png``, ``results_normalised.png``,
``reward_over_time_<mode>.png``, ``scaling.png``, ``split_trajectory.png``,
``<scenario>_sequential.gif``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from .. import paper
from ..scenario import Scenario
from .data import MODE_TITLES, MODES, NOT_RUN, ReportData, first_start, plan_inputs, scaling_label, scaling_rows
from .rerender import Rerenderer

__all__ = ["make_figures"]


@dataclass
class _Inputs:
    """What every figure function reads."""

    fig_dir: Path
    data: ReportData
    scenarios: dict[str, Scenario]
    rr: Rerenderer
    traj: dict[str, dict[str, Any]]
    F: ModuleType  # greedy_perspectives.figures (imported on first use: it selects matplotlib's Agg)


def _scenario_maps(x: _Inputs) -> Path | None:
    names = [s for s in paper.SCENARIOS if s in x.scenarios]
    return x.F.scenario_maps([x.scenarios[s] for s in names], x.fig_dir / "scenarios.png")


def _results_normalised(x: _Inputs) -> Path | None:
    """Per-start view reward / the formation's, per mode; the published ratios as markers."""
    values = {}
    for mode in MODES:
        panel = {}
        for s in paper.SCENARIOS:
            f = x.data.formation(s, mode)
            if not f:
                continue
            d = {p: [v / f for v in x.data.values("main", s, p, mode)] for p in ("nocol", "sequential")}
            d = {p: v for p, v in d.items() if v}
            if d:
                panel[s] = d
        values[mode] = panel
    if not any(values.values()):
        return None
    T = paper.TABLE_II
    ref = {s: {"nocol": T[s].nocol_mean / T[s].formation, "sequential": T[s].seq_mean / T[s].formation}
           for s in paper.SCENARIOS}
    return x.F.normalised_boxplots(values, x.fig_dir / "results_normalised.png", list(paper.SCENARIOS),
                                   titles={m: f"{MODE_TITLES[m]}: per start, / Formation" for m in MODES},
                                   reference=ref)


def _reward_over_time(x: _Inputs, mode: str) -> Path | None:
    """R_v(t) of every planner run in ``mode`` (paper mode: also round robin)."""
    series = {}
    for s in paper.SCENARIOS:
        d = {}
        for p in ("formation", "nocol", "sequential"):
            rs = x.data.main(s, p, mode)
            if rs:
                d[p] = np.array([r["view_reward"] for r in rs])
        if mode == "paper":
            rs = x.data.get("round-robin", s, "round-robin", "paper")
            if rs:
                d["round-robin"] = np.array([r["view_reward"] for r in rs])
        if d:
            series[s] = d
    if not series:
        return None
    return x.F.reward_over_time(series, x.fig_dir / f"reward_over_time_{mode}.png", list(paper.SCENARIOS),
                                title=f"View reward R_v(t) over time, {MODE_TITLES[mode]} (mean ± std over starts)")


def _scaling(x: _Inputs) -> Path | None:
    rows = scaling_rows(x.data)
    if not rows:
        return None
    return x.F.scaling_figure(rows, x.fig_dir / "scaling.png",
                              title=f"Scaling: Sequential, {scaling_label(x.data)}, empty cache per run")


def _split_trajectory(x: _Inputs) -> Path | None:
    """Fig. "traj" of the first paper-mode Split Sequential run, captions from its split views."""
    rec = first_start(x.data, "split")
    if rec is None or "split" not in x.scenarios:
        return None
    sc = x.scenarios["split"]
    poses, cams, nm = plan_inputs(rec, sc)
    tv = x.traj.get("paper") or {}
    caps = {}
    for (i, t), fr in tv.get("fractions", {}).items():
        caps[(i, t)] = " · ".join(f"{sc.actors[a].name} {100 * f:.1f}%" for a, f in enumerate(fr))
    return x.F.trajectory_views(sc, poses, cams, x.rr.views(sc), x.fig_dir / "split_trajectory.png",
                                times=paper.TRAJ_TIMES, names=nm, captions=caps,
                                title=f"Split: Sequential plan, start {rec['start']} (paper mode)")


def _animation(x: _Inputs, s: str) -> Path | None:
    """The animation of the first paper-mode Sequential run of scenario ``s``."""
    rec = first_start(x.data, s)
    if rec is None:
        return None
    sc = x.scenarios[s]
    poses, cams, names = plan_inputs(rec, sc)
    return x.F.plan_animation(sc, poses, cams, x.rr.views(sc), x.fig_dir / f"{s}_sequential.gif",
                              title=f"{s.capitalize()}: Sequential, start {rec['start']} (paper mode)", names=names)


def _figures(scenarios: dict[str, Scenario]) -> list[tuple[str, Callable[[_Inputs], Path | None]]]:
    """Every figure's name and function, in the order they are made."""
    out: list[tuple[str, Callable[[_Inputs], Path | None]]] = [
        ("scenarios", _scenario_maps), ("results_normalised", _results_normalised)]
    out += [(f"reward_over_time_{m}", partial(_reward_over_time, mode=m)) for m in MODES]
    out += [("scaling", _scaling), ("split_trajectory", _split_trajectory)]
    out += [(f"{s}_gif", partial(_animation, s=s)) for s in paper.SCENARIOS if s in scenarios]
    return out


def make_figures(out: Path, data: ReportData, scenarios: dict[str, Scenario], renderers: Rerenderer,
                 traj: dict[str, dict[str, Any]], progress: Callable[[str], None],
                 only: set[str] | None = None) -> dict[str, str]:
    """Every figure (or those named in ``only``) under ``<out>/figures``; returns name -> path
    relative to ``out`` ("/"-separated), or name -> "failed: ..." / "not run". ``traj``: the
    :func:`~.rerender.split_views` results by mode (captions of the trajectory figure)."""
    from .. import figures as F

    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    x = _Inputs(fig_dir, data, scenarios, renderers, traj, F)
    made: dict[str, str] = {}
    for name, fn in _figures(scenarios):
        if only is not None and name not in only:
            continue
        try:
            p = fn(x)
            made[name] = NOT_RUN if p is None else os.path.relpath(p, out).replace(os.sep, "/")
        except Exception as exc:  # a broken figure must not lose the report
            made[name] = f"failed: {type(exc).__name__}: {exc}"
        if made[name] != NOT_RUN:  # a line per figure written (or failed), none for those without runs
            progress(f"figure {name}: {made[name]}")
    return made
