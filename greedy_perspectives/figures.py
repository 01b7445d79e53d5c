"""Figures with matplotlib (headless Agg backend): bird's-eye maps of scenarios and plans.

The bird's-eye view follows the paper's Fig. "tests": the height map in grey (darker is taller,
hatched where it blocks the flight altitude), actor paths with their start and end, and robot paths
with their start poses and final headings.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .files import write_bytes_atomic  # noqa: E402
from .planners import PlanResult  # noqa: E402
from .scenario import Scenario  # noqa: E402

__all__ = ["birdseye", "save", "ACTOR_COLORS", "ROBOT_COLORS"]

ACTOR_COLORS = ["#e24b40", "#338ce6", "#40bf59", "#f2b326", "#a659d9", "#1abfbf", "#e673b3", "#8c734d"]
ROBOT_COLORS = ["#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#555555"]


def save(fig, path: str | os.PathLike, dpi: int = 130) -> Path:
    """Save ``fig`` as PNG atomically and close it."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    write_bytes_atomic(path, buf.getvalue())
    return Path(path)


def draw_map(ax, scenario: Scenario) -> None:
    """The height map on ``ax`` (x right, y up, metres)."""
    w = scenario.world
    nx, ny = w.shape
    g = w.grid_size
    hm = w.height_map
    top = max(float(hm.max()), w.flight_altitude)
    ax.imshow(hm.T, origin="lower", extent=(0, nx * g, 0, ny * g), cmap="Greys", vmin=0, vmax=top * 1.15,
              interpolation="nearest")
    if w.blocks_flight:
        from matplotlib.collections import PatchCollection
        from matplotlib.patches import Rectangle

        cells = [Rectangle((i * g, j * g), g, g) for i, j in zip(*np.nonzero(w.blocked))]
        ax.add_collection(PatchCollection(cells, facecolor="none", edgecolor="#bbbbbb", hatch="////", lw=0))
    ax.set_xlim(0, nx * g)
    ax.set_ylim(0, ny * g)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_actors(ax, scenario: Scenario, upto: int | None = None) -> None:
    for a, actor in enumerate(scenario.actors):
        tr = actor.trajectory if upto is None else actor.trajectory[:upto + 1]
        c = ACTOR_COLORS[a % len(ACTOR_COLORS)]
        ax.plot(tr[:, 0], tr[:, 1], "-", color=c, lw=2.2, alpha=0.9, label=actor.name)
        ax.plot(tr[0, 0], tr[0, 1], "o", color=c, ms=6)
        ax.plot(tr[-1, 0], tr[-1, 1], "s", color=c, ms=7, mec="k", mew=0.6)


def draw_robots(ax, result: PlanResult, upto: int | None = None) -> None:
    for i, r in enumerate(result.robots):
        p = r.poses if upto is None else r.poses[:upto + 1]
        c = ROBOT_COLORS[i % len(ROBOT_COLORS)]
        ax.plot(p[:, 0], p[:, 1], "--" if r.states is None else "-", color=c, lw=1.3, alpha=0.9, label=r.name)
        ax.plot(p[0, 0], p[0, 1], "^", color=c, ms=6, mec="k", mew=0.5)
        # camera direction at the last drawn step: yaw 0 looks along +y
        yaw = p[-1, 3]
        ax.arrow(p[-1, 0], p[-1, 1], -0.9 * np.sin(yaw), 0.9 * np.cos(yaw), color=c, width=0.08,
                 head_width=0.45, length_includes_head=True)


def birdseye(scenario: Scenario, result: PlanResult | None = None, path: str | os.PathLike | None = None,
             title: str | None = None):
    """Bird's-eye figure of ``scenario`` and optionally a plan; saved to ``path`` if given."""
    fig, ax = plt.subplots(figsize=(6.2, 6.2))
    draw_map(ax, scenario)
    draw_actors(ax, scenario)
    if result is not None:
        draw_robots(ax, result)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8, ncol=2 if result is not None and result.n_robots > 4 else 1)
    ax.set_title(title or (f"{scenario.name}" + (f": {result.planner}, start {result.start}" if result else "")),
                 fontsize=10)
    if path is not None:
        return save(fig, path)
    return fig
