"""The altitude study's figure (:mod:`greedy_perspectives.runs.study_altitude`): per-robot view
reward with the altitude fixed and chosen, and where the robots that choose it fly."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..runs.study_altitude import ALTITUDES, FIXED_ALTITUDE
from .canvas import plt, save

__all__ = ["altitude_figure"]

_LEVEL_COLOURS = ("#cc6677", "#4477aa", "#117733", "#999933", "#882255")


def altitude_figure(rows: list[dict[str, Any]], path: str | os.PathLike) -> Path:
    """Left: per-robot view reward (mean and per start) fixed at 5 m and with altitudes, per
    scenario. Right: the share of robot-steps at each altitude level (altitudes chosen)."""
    names = [r["scenario"] for r in rows]
    x = np.arange(len(rows))
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.5, 3.6))
    w = 0.38
    ax.bar(x - w / 2, [r["fixed"] for r in rows], w, color="#bbbbbb", label=f"fixed {FIXED_ALTITUDE:g} m")
    ax.bar(x + w / 2, [r["altitudes"] for r in rows], w, color="#4477aa",
           label="chosen among " + ", ".join(f"{z:g}" for z in ALTITUDES) + " m")
    for i, r in enumerate(rows):
        ax.annotate(f"{r['gain_pct']:+.1f}%", (x[i] + w / 2, r["altitudes"]), ha="center", va="bottom", fontsize=8)
    ax.set_xticks(x, [n.capitalize() for n in names])
    ax.set_ylabel("per-robot view reward (mean over starts)")
    ax.legend(fontsize=8, loc="lower left")
    bottom = np.zeros(len(rows))
    for lv, z in enumerate(ALTITUDES):
        share = np.array([100.0 * r["level_share"][lv] for r in rows])
        bx.bar(x, share, 0.6, bottom=bottom, color=_LEVEL_COLOURS[lv % len(_LEVEL_COLOURS)], label=f"{z:g} m")
        bottom += share
    bx.set_xticks(x, [n.capitalize() for n in names])
    bx.set_ylabel("robot-steps at each altitude (%)")
    bx.set_ylim(0, 100)
    bx.legend(fontsize=8, loc="lower left", ncol=len(ALTITUDES))
    fig.tight_layout()
    return save(fig, path)
