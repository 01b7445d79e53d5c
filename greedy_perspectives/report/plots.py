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


def _animation_job(x: _Inputs, s: str) -> tuple[Any, ...] | None:
    """What :func:`_draw_animation` needs to draw scenario ``s``'s animation (the first paper-mode
    Sequential run), or None without such a run: plain data, so a worker process can draw it."""
    rec = first_start(x.data, s)
    if rec is None:
        return None
    sc = x.scenarios[s]
    poses, cams, names = plan_inputs(rec, sc)
    return (sc, poses, cams, names, str(x.fig_dir / f"{s}_sequential.gif"),
            f"{s.capitalize()}: Sequential, start {rec['start']} (paper mode)", x.rr.backend)


def _draw_animation(job: tuple[Any, ...], views: Any = None) -> Path:
    """Draw one :func:`_animation_job`, with ``views`` (an ImageSource), or else with plain views
    of a memory-only oracle of its own (in a worker process: no GL state crosses processes)."""
    from .. import figures as F

    sc, poses, cams, names, path, title, backend = job
    if views is not None:
        return F.plan_animation(sc, poses, cams, views, path, title=title, names=names)
    rr = Rerenderer(backend)
    try:
        return F.plan_animation(sc, poses, cams, rr.views(sc), path, title=title, names=names)
    finally:
        rr.close()


def _animation(x: _Inputs, s: str) -> Path | None:
    """The animation of the first paper-mode Sequential run of scenario ``s``, drawn here."""
    job = _animation_job(x, s)
    return None if job is None else _draw_animation(job, x.rr.views(x.scenarios[s]))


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
                 only: set[str] | None = None, workers: int | None = None) -> dict[str, str]:
    """Every figure (or those named in ``only``) under ``<out>/figures``; returns name -> path
    relative to ``out`` ("/"-separated), or name -> "failed: ..." / "not run". ``traj``: the
    :func:`~.rerender.split_views` results by mode (captions of the trajectory figure).

    Two animations or more (the slowest figures: about 10-20 s each) are drawn in ``workers``
    processes (default: up to 2, as the CPUs allow) while this one makes the other figures; the
    files are the same as drawn here. The names come back in the figures' order; a progress line
    goes out as each figure is done (the animations, last in that order, as they are collected)."""
    from .. import figures as F

    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    x = _Inputs(fig_dir, data, scenarios, renderers, traj, F)
    todo = [(name, fn) for name, fn in _figures(scenarios) if only is None or name in only]
    gifs = [name for name, _ in todo if name.endswith("_gif")]
    n_proc = min(len(gifs), workers or min(2, os.cpu_count() or 1))
    pool = _AnimationPool(x, gifs, n_proc) if n_proc > 1 and len(gifs) > 1 else None
    made: dict[str, str] = {}

    def done(name: str, what: str) -> None:
        made[name] = what
        if what != NOT_RUN:  # a line per figure written (or failed), none for those without runs
            progress(f"figure {name}: {what}")

    try:
        for name, fn in todo:
            if pool is None or name not in gifs:
                done(name, _made(out, partial(fn, x)))
        if pool is not None:
            for name in gifs:
                done(name, pool.result(name, out))
            if renderers.gl_info is None and pool.drawn:  # the header names the GL renderer
                renderers.note_gl(scenarios[pool.drawn[0].removesuffix("_gif")])
    finally:
        if pool is not None:
            pool.close()
    return {name: made[name] for name, _ in todo}


def _made(out: Path, make: Callable[[], Path | None]) -> str:
    """:func:`_shown` of ``make()``, or ``"failed: <error>"`` (a broken figure must not lose the
    report)."""
    try:
        return _shown(out, make())
    except Exception as exc:
        return f"failed: {type(exc).__name__}: {exc}"


def _shown(out: Path, path: Path | None) -> str:
    """``path`` relative to ``out`` (``/``-separated), or NOT_RUN for None."""
    return NOT_RUN if path is None else os.path.relpath(path, out).replace(os.sep, "/")


class _AnimationPool:
    """The animations ``gifs`` of a report drawn in up to ``n_proc`` worker processes at once
    (:class:`~greedy_perspectives.procs.ProcessMap`: no GL state crosses processes, and a script
    calling ``write_report`` is never run again in them)."""

    def __init__(self, x: _Inputs, gifs: list[str], n_proc: int):
        from ..procs import ProcessMap

        self.skipped: dict[str, str] = {}
        jobs: dict[str, tuple[Any, ...]] = {}
        for name in gifs:
            try:
                job = _animation_job(x, name.removesuffix("_gif"))
            except Exception as exc:
                self.skipped[name] = f"failed: {type(exc).__name__}: {exc}"
                continue
            if job is None:
                self.skipped[name] = NOT_RUN
            else:
                jobs[name] = job
        self.drawn = list(jobs)  # names being drawn, in order
        self._map = ProcessMap("greedy_perspectives.report.plots:_draw_animation", list(jobs.values()), n_proc)
        self._outcomes = iter(self._map)
        self._got: dict[str, str] = {}

    def result(self, name: str, out: Path) -> str:
        """Animation ``name``'s :func:`_made` string, waiting for its worker (asked in order)."""
        if name in self.skipped:
            return self.skipped[name]
        while name not in self._got:
            got = next(self._outcomes)
            which = self.drawn[len(self._got)]
            self._got[which] = (f"failed: {got.error}" if got.error is not None
                                else _shown(out, got.value))
        return self._got[name]

    def close(self) -> None:
        self._map.close()
