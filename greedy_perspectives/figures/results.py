"""The result plots of the reproduction: paper Fig. "results", R_v(t) over time, Fig. "scale".

Every function takes plain numbers (lists, arrays, dicts of them), so the report can feed it from
the run files, and writes one PNG atomically, returning its path. A panel without data says
"not run" instead of being left out, so the layout never depends on which runs exist.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from .canvas import PLANNER_STYLE, label, not_run, panel_grid, plt, save

__all__ = ["normalised_boxplots", "reward_over_time", "scaling_figure", "MIN_BOX_STARTS", "SERIES_STYLE"]


def _offset(j: int, n: int, width: float) -> float:
    """x offset of planner ``j`` of ``n`` within a scenario's slot."""
    return (j - (n - 1) / 2) * width


#: Fewest starts for a box (quartiles of fewer values say nothing); every start is also a dot.
MIN_BOX_STARTS = 3


def _boxplot_panel(ax: Axes, data: dict[str, dict[str, list[float]]], scenarios: list[str],
                   planners: tuple[str, ...], title: str, reference: dict[str, dict[str, float]] | None) -> None:
    """One panel of :func:`normalised_boxplots`: ``data[scenario][planner]`` = normalised values,
    each start a dot in the planner's colour, and a box over them from :data:`MIN_BOX_STARTS` starts."""
    width = 0.8 / len(planners)
    ax.axhline(1.0, color=PLANNER_STYLE["formation"][0], lw=1.2, ls="--", zorder=1)
    any_data = False
    for j, planner in enumerate(planners):
        color, name = PLANNER_STYLE.get(planner, ("k", planner))
        pos, vals = [], []
        for i, s in enumerate(scenarios):
            v = data.get(s, {}).get(planner)
            if v:
                pos.append(i + _offset(j, len(planners), width))
                vals.append(v)
        if not vals:
            continue
        any_data = True
        boxed = [(p, v) for p, v in zip(pos, vals) if len(v) >= MIN_BOX_STARTS]
        if boxed:
            bp = ax.boxplot([v for _, v in boxed], positions=[p for p, _ in boxed], widths=width * 0.8,
                            patch_artist=True, manage_ticks=False, showfliers=False,
                            medianprops=dict(color="k", lw=1.2))
            for box in bp["boxes"]:
                box.set(facecolor=color, alpha=0.35, edgecolor=color)
        for p, v in zip(pos, vals):
            jitter = np.linspace(-0.25, 0.25, len(v)) * width if len(v) > 1 else np.zeros(1)
            ax.plot(p + jitter, v, "o", color=color, mec="k", mew=0.6, ms=5, zorder=5)
        n = sorted({len(v) for v in vals})
        starts = f"{n[0]}" if len(n) == 1 else f"{n[0]}–{n[-1]}"
        ax.plot([], [], "o", color=color, mec="k", mew=0.6,
                label=f"{name}: one dot per start (n={starts})" + ("; box: quartiles" if boxed else ""))
        if reference:
            rp = [i + _offset(j, len(planners), width) for i, s in enumerate(scenarios)
                  if planner in reference.get(s, {})]
            rv = [reference[s][planner] for s in scenarios if planner in reference.get(s, {})]
            ax.plot(rp, rv, "D", color="k", mfc="w", ms=5, mew=1.1, zorder=6,
                    label="paper (Table II mean)" if j == 0 else None)
    for i, s in enumerate(scenarios):
        if not data.get(s):
            ax.text(i, 1.0, "not run", ha="center", va="bottom", fontsize=7, color="#888888", rotation=90)
    ax.plot([], [], "--", color=PLANNER_STYLE["formation"][0], label="Formation (= 1)")
    ax.set_xticks(range(len(scenarios)))
    ax.set_xticklabels([label(s) for s in scenarios], fontsize=9)
    ax.set_xlim(-0.6, len(scenarios) - 0.4)
    ax.set_title(title, fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    if not any_data:
        not_run(ax)


def normalised_boxplots(values: dict[str, dict[str, dict[str, list[float]]]], path: str | os.PathLike,
                        scenarios: list[str], planners: tuple[str, ...] = ("nocol", "sequential"),
                        titles: dict[str, str] | None = None,
                        reference: dict[str, dict[str, float]] | None = None) -> Path:
    """Paper Fig. "results": per scenario, box plots of each sequential planner's per-start view
    reward divided by the formation's. ``values[panel][scenario][planner]`` = normalised values
    (dimensionless); one panel per key of ``values`` (e.g. per compat mode), sharing the y axis.
    ``reference[scenario][planner]``: the published mean ratio, drawn as a black marker on every
    panel. The y range covers every value, every reference and 1.0."""
    panels = list(values) or ["(no data)"]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.4 * len(panels), 3.9), squeeze=False, sharey=True)
    allv = [v for p in values.values() for s in p.values() for pl in s.values() for v in pl]
    allv += [v for s in (reference or {}).values() for v in s.values()] if allv else []
    for ax, panel in zip(axes[0], panels):
        _boxplot_panel(ax, values.get(panel, {}), scenarios, planners, (titles or {}).get(panel, panel), reference)
    if allv:
        lo, hi = min(allv + [1.0]), max(allv + [1.0])
        pad = 0.08 * (hi - lo + 1e-9)
        axes[0][0].set_ylim(lo - pad, hi + pad)
    axes[0][0].set_ylabel("view reward / formation's")
    axes[0][-1].legend(fontsize=7, loc="best", framealpha=0.85)
    fig.tight_layout()
    return save(fig, path)


def _series_panel(ax: Axes, name: str, data: dict[str, np.ndarray]) -> None:
    """One panel of :func:`reward_over_time`: mean line and (n > 1) a +-std band per planner."""
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    drawn: dict[str, np.ndarray] = {}
    for planner in ("formation", "nocol", "sequential", "round-robin"):
        if planner not in data or len(data[planner]) == 0:
            continue
        a = np.atleast_2d(np.asarray(data[planner], dtype=float))
        color, lab = PLANNER_STYLE[planner]
        t = np.arange(a.shape[1])
        m, sd = a.mean(axis=0), a.std(axis=0)
        ls, marker, ms = SERIES_STYLE[planner]
        same = [PLANNER_STYLE[p][1] for p, other in drawn.items() if np.array_equal(other, m)]
        text = lab if a.shape[0] == 1 else f"{lab} (n={a.shape[0]})"
        ax.plot(t, m, ls, color=color, lw=1.4, marker=marker, ms=ms, mfc="none", mew=1.1,
                label=text + (f" (= {', '.join(same)} in {label(name)})" if same else ""))
        drawn[planner] = m
        if a.shape[0] > 1:
            ax.fill_between(t, m - sd, m + sd, color=color, alpha=0.18, lw=0)
    if not data:
        not_run(ax)
    ax.set_title(label(name), fontsize=10)
    ax.set_xlabel("time step t", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)


#: Line style, marker and marker size of each planner in :func:`reward_over_time`: the markers
#: differ, so a line drawn exactly over another (e.g. no collision to avoid: Sequential = w/o)
#: still shows, and its legend entry says ``(= ... in <scenario>)``.
SERIES_STYLE: dict[str, tuple[str, str | None, float]] = {
    "formation": ("--", None, 0), "nocol": ("-", "o", 6.5), "sequential": ("-", "x", 5.0),
    "round-robin": (":", "^", 4.0)}


def _key(lab: str) -> str:
    return lab.split(" (n=")[0].split(" (= ")[0]


def _unique_legend(panels: list[Axes]) -> tuple[list[Any], list[str]]:
    """Legend handles and labels over ``panels``, one per planner (labels differing only in their
    ``(n=...)`` or ``(= ...)`` suffix count once, the first seen wins)."""
    handles: list[Any] = []
    labels: list[str] = []
    for ax in panels:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            key = _key(lab)
            if key not in [_key(x) for x in labels]:
                handles.append(h)
                labels.append(lab)
    return handles, labels


def reward_over_time(series: dict[str, dict[str, np.ndarray]], path: str | os.PathLike, scenarios: list[str],
                     title: str | None = None) -> Path:
    """``R_v(t)`` per scenario: mean +- std band over start configurations for each planner.
    ``series[scenario][planner]`` = ``(n_starts, T)`` array of R_v (formation: one row); one panel
    per name in ``scenarios`` (3 columns), the key in the spare cell or below the grid."""
    fig, panels, spare = panel_grid(len(scenarios), 4.2, 3.3)
    for ax, s in zip(panels, scenarios):
        _series_panel(ax, s, series.get(s, {}))
    for ax in panels[::3]:
        ax.set_ylabel(r"$R_v(t)$ (all robots)", fontsize=9)
    handles, labels = _unique_legend(panels)
    if handles and spare is not None:
        spare.legend(handles, labels, loc="center", fontsize=9, frameon=False,
                     title="mean ± std over start configurations\n(markers tell coinciding lines apart)")
    elif handles:
        fig.legend(handles, labels, loc="lower center", ncol=len(handles), fontsize=8, frameon=False,
                   bbox_to_anchor=(0.5, -0.02))
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0 if spare is not None else 0.06, 1, 1))
    return save(fig, path)


def _column(rows: Sequence[dict[str, Any]], key: str) -> np.ndarray:
    """``(len(rows),) float64`` of ``row[key]``."""
    return np.array([r[key] for r in rows], dtype=float)


def _time_panel(a1: Axes, rows: Sequence[dict[str, Any]], k: np.ndarray) -> None:
    """Left panel of :func:`scaling_figure`: planning time (s) vs robots, its parts, a linear fit
    and (if known) the views rendered (thousands) on a right axis."""
    a1.errorbar(k, _column(rows, "time_mean"), yerr=_column(rows, "time_std"), fmt="o-", color="#d62728", ms=4,
                capsize=2, label="planning time (total)")
    if all("render_mean" in r for r in rows):
        a1.plot(k, _column(rows, "render_mean"), "s:", color="#ff7f0e", ms=3, label="of which rendering")
    if all("solve_mean" in r for r in rows):
        a1.plot(k, _column(rows, "solve_mean"), "^:", color="#9467bd", ms=3, label="of which MDP build + solve")
    if len(k) >= 2:
        c = np.polyfit(k, _column(rows, "time_mean"), 1)
        a1.plot(k, np.polyval(c, k), "-", color="#999999", lw=0.9, label="linear fit")
    a1.set_xlabel("robots")
    a1.set_ylabel("planning time (s)")
    a1.grid(alpha=0.3)
    handles, labels = a1.get_legend_handles_labels()
    if all("views_mean" in r for r in rows):
        a4 = a1.twinx()
        a4.plot(k, _column(rows, "views_mean") / 1000.0, "d--", color="#7f7f7f", ms=3, lw=1,
                label="views rendered (right)")
        a4.set_ylabel("views rendered (thousands)", color="#7f7f7f")
        a4.tick_params(axis="y", colors="#7f7f7f")
        a4.set_ylim(bottom=0)
        h4, l4 = a4.get_legend_handles_labels()
        handles, labels = handles + h4, labels + l4
    a1.legend(handles, labels, fontsize=7, loc="upper left")


def _reward_panel(a2: Axes, rows: Sequence[dict[str, Any]], k: np.ndarray) -> None:
    """Right panel of :func:`scaling_figure`: total view reward (left axis) and per robot (right)."""
    a2.errorbar(k, _column(rows, "total_mean"), yerr=_column(rows, "total_std"), fmt="o-", color="#1f77b4", ms=4,
                capsize=2, label="total (mean of $R_v$)")
    a2.set_xlabel("robots")
    a2.set_ylabel("view reward, all robots", color="#1f77b4")
    a2.tick_params(axis="y", colors="#1f77b4")
    a2.grid(alpha=0.3)
    a3 = a2.twinx()
    a3.errorbar(k, _column(rows, "per_mean"), yerr=_column(rows, "per_std"), fmt="s--", color="#2ca02c", ms=3,
                capsize=2, label="per robot")
    a3.set_ylabel("view reward per robot", color="#2ca02c")
    a3.tick_params(axis="y", colors="#2ca02c")
    h1, l1 = a2.get_legend_handles_labels()
    h2, l2 = a3.get_legend_handles_labels()
    a2.legend(h1 + h2, l1 + l2, fontsize=8, loc="center right")


def scaling_figure(rows: Sequence[dict[str, Any]], path: str | os.PathLike, title: str | None = None) -> Path:
    """Paper Fig. "scale": planning time (left) and view reward (right: total on the left axis,
    per robot on the right axis) vs the number of robots, mean +- std over start configurations.
    ``rows``: one dict per team size with ``robots``, ``time_mean``, ``time_std`` (s),
    ``total_mean``, ``total_std``, ``per_mean``, ``per_std`` and optionally ``render_mean``,
    ``solve_mean`` (s) and ``views_mean`` (views rendered); no rows: two "not run" panels."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10.5, 3.8))
    if not rows:
        not_run(a1)
        not_run(a2)
    else:
        k = _column(rows, "robots")
        _time_panel(a1, rows, k)
        _reward_panel(a2, rows, k)
        for ax in (a1, a2):
            ax.set_xticks(k[:: max(1, len(k) // 9)] if len(k) > 9 else k)
    a1.set_title("computation time", fontsize=10)
    a2.set_title("view reward", fontsize=10)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save(fig, path)
