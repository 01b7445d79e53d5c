"""Figures of the optimality-gap study (:mod:`greedy_perspectives.runs.study_exact`): the
histogram of each planner's ratio to the exact optimum, and the worst instance's two plans."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..planners import PlanResult
from ..runs.study_exact import COMPARISONS, StudyResult
from ..scenario import Scenario
from .canvas import plt, save
from .maps import draw_actors, draw_map, draw_robots

__all__ = ["ratio_histogram", "worst_instance"]


def ratio_histogram(result: StudyResult, path: str | os.PathLike) -> Path:
    """One histogram panel per :data:`COMPARISONS` (objective / optimum, bins of 0.005 up to 1)."""
    fig, axes = plt.subplots(1, len(COMPARISONS), figsize=(4.2 * len(COMPARISONS), 3.2), sharey=True)
    lo = min(float(result.ratios(p, r).min()) for p, r in COMPARISONS)
    bins = np.arange(np.floor(lo / 0.005) * 0.005, 1.0 + 0.0051, 0.005)
    for ax, (planner, ref) in zip(axes, COMPARISONS, strict=True):
        q = result.ratios(planner, ref)
        ax.hist(np.minimum(q, 1.0), bins=bins, color="#4477aa", edgecolor="white")
        ax.set_title(f"{planner} / {ref}: mean {q.mean():.4f}, min {q.min():.4f}", fontsize=9)
        ax.set_xlabel("objective / optimum")
    axes[0].set_ylabel(f"instances (of {len(result.instances)})")
    fig.tight_layout()
    return save(fig, path)


def worst_instance(scenario: Scenario, greedy: PlanResult, exact: PlanResult, path: str | os.PathLike) -> Path:
    """Bird's-eye view of the greedy plan and the optimal plan of one instance, side by side."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.2))
    for ax, res in zip(axes, (greedy, exact), strict=True):
        draw_map(ax, scenario)
        draw_actors(ax, scenario)
        draw_robots(ax, res)
        ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
        ax.set_title(f"{res.planner}: objective {res.objective:.1f}", fontsize=10)
    fig.suptitle(f"{scenario.name}: {greedy.planner} at {greedy.objective / exact.objective:.4f} of the optimum",
                 fontsize=11)
    fig.tight_layout()
    return save(fig, path)
