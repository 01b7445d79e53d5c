"""The receding-horizon study's figure (:mod:`greedy_perspectives.runs.study_receding`): view
reward of real-time replanning as a fraction of the offline known-trajectory plan, against the
window for each predictor, and against the prediction noise."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .canvas import label, plt, save

__all__ = ["fraction_figure"]

_COLOURS = ("#4477aa", "#cc6677", "#117733", "#ddaa33", "#882255", "#44aa99")
_WINDOWS = (2, 4, 8, None)  # x axis of the left panel; None is H


def fraction_figure(summary: list[dict[str, Any]], path: str | os.PathLike) -> Path:
    """Left: mean fraction of the offline view reward against the window W (2, 4, 8, H), solid
    ``scripted``, dashed ``constant-velocity``, one colour per scenario. Right: ``noisy`` at W = 8
    against sigma (0 is ``scripted`` W = 8)."""
    names = list(dict.fromkeys(r["scenario"] for r in summary))
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.5, 3.8), sharey=True)
    x = list(range(len(_WINDOWS)))
    for i, name in enumerate(names):
        colour = _COLOURS[i % len(_COLOURS)]
        rs = [r for r in summary if r["scenario"] == name]
        for predictor, style in (("scripted", "-"), ("constant-velocity", "--")):
            by_w = {r["window"]: r["mean"] for r in rs if r["predictor"] == predictor}
            xs = [j for j, w in enumerate(_WINDOWS) if w in by_w]
            ax.plot(xs, [by_w[_WINDOWS[j]] for j in xs], style, marker="o", ms=3.5, color=colour,
                    label=label(name) if predictor == "scripted" else None)
        noisy = sorted((r["noise"], r["mean"]) for r in rs if r["predictor"] == "noisy")
        base = [r["mean"] for r in rs if r["predictor"] == "scripted" and r["window"] == 8]
        pts = [(0.0, base[0])] + noisy if base else noisy
        bx.plot([p[0] for p in pts], [p[1] for p in pts], "-", marker="o", ms=3.5, color=colour, label=label(name))
    ax.set_xticks(x, [("H" if w is None else str(w)) for w in _WINDOWS])
    ax.set_xlabel("window W (steps planned ahead; H: the whole remaining horizon)")
    ax.set_ylabel("view reward / offline known-trajectory plan")
    ax.plot([], [], "-", color="#555555", label="scripted (true future)")
    ax.plot([], [], "--", color="#555555", label="constant velocity")
    ax.legend(fontsize=7, loc="lower right", ncol=2)
    ax.axhline(1.0, color="#999999", lw=0.8)
    bx.axhline(1.0, color="#999999", lw=0.8)
    bx.set_xlabel("noisy predictor at W = 8: sigma (m, times sqrt(steps ahead))")
    bx.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return save(fig, path)
