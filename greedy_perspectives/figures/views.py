"""Figures with first-person views: paper Fig. "traj" and the plan animation (GIF).

The views come from an :class:`ImageSource`, anything with ``image(camera, pose, t, size)`` ->
``(height, width, 3) uint8`` (top row first): a :class:`~greedy_perspectives.oracle.RewardOracle`,
a :class:`~greedy_perspectives.render.Renderer`, or the report's re-renderer. These functions
draw; they never build an oracle or a renderer themselves.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..files import write_bytes_atomic
from ..scenario import Camera, Scenario
from .canvas import actor_color, label, not_run, plt, robot_color, save, write_frames
from .maps import (
    MARKERS,
    draw_actor_ends,
    draw_actor_shapes,
    draw_actors,
    draw_frustum,
    draw_map,
    draw_paths,
    marker_key,
)

__all__ = ["ImageSource", "trajectory_views", "plan_animation"]

_MARKS = ["P", "X", "*", "h", "v"]  # one marker per time of trajectory_views (none of maps.MARKERS)


class ImageSource(Protocol):
    """Renders a colour first-person view."""

    def image(self, camera: Camera, pose: np.ndarray, t: int,
              size: tuple[int, int] | None = None) -> np.ndarray:
        """``(height, width, 3) uint8`` view of ``camera`` at ``pose (4,)`` x, y, z, yaw (m, m, m,
        rad) at step ``t``; ``size`` = ``(width, height)`` px."""
        ...


def _view_images(views: ImageSource, poses: list[np.ndarray], cameras: list[Camera], t: int,
                 size: tuple[int, int]) -> list[np.ndarray]:
    """Every robot's ``(h, w, 3) uint8`` view at step ``t``, robots in order."""
    return [views.image(cam, np.asarray(p)[t], t, size) for p, cam in zip(poses, cameras)]


def _plan_panel(ax: Axes, scenario: Scenario, poses: list[np.ndarray], cameras: list[Camera], names: list[str],
                times: tuple[int, ...], title: str | None) -> None:
    """The bird's-eye panel of :func:`trajectory_views`: paths, and at each time in ``times`` a
    marker per robot (with its camera wedge) and per actor."""
    n = len(poses)
    draw_map(ax, scenario)
    draw_actors(ax, scenario)
    draw_paths(ax, poses, names)
    for j, t in enumerate(times):
        mark = _MARKS[j % len(_MARKS)]
        for i, p in enumerate(poses):
            p = np.asarray(p)
            if t < len(p):
                ax.plot(p[t, 0], p[t, 1], mark, color=robot_color(i, n), mec="k", mew=0.7, ms=7, zorder=9)
                draw_frustum(ax, p[t], cameras[i], robot_color(i, n), length=2.5, alpha=0.3)
        for a, actor in enumerate(scenario.actors):
            if t < len(actor.trajectory):
                ax.plot(*actor.trajectory[t, :2], mark, color=actor_color(a), mec="k", mew=0.7, ms=7, zorder=9)
        ax.plot([], [], mark, color="w", mec="k", ms=8, label=f"t = {t}")
    handles, _ = ax.get_legend_handles_labels()
    handles += marker_key(heading=True, wedge=True)
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.08), fontsize=7, framealpha=0.85,
              ncol=min(6, max(4, (len(handles) + 2) // 3)))
    ax.set_title(title or f"{label(scenario.name)}: joint plan", fontsize=10)


def _view_cell(a: Axes, img: np.ndarray | None, color: Any) -> None:
    """One view of the grid: the image (or "t out of range"), framed in the robot's colour."""
    if img is not None:
        a.imshow(img)
    else:
        not_run(a, "t out of range")
    a.set_xticks([])
    a.set_yticks([])
    for sp in a.spines.values():
        sp.set_edgecolor(color)
        sp.set_linewidth(2.2)


def trajectory_views(scenario: Scenario, poses: list[np.ndarray], cameras: list[Camera], renderer: ImageSource,
                     path: str | os.PathLike, times: tuple[int, ...] = (2, 9, 14),
                     names: list[str] | None = None, captions: dict[tuple[int, int], str] | None = None,
                     title: str | None = None, size: tuple[int, int] = (240, 180)) -> Path:
    """Paper Fig. "traj": a bird's-eye panel of the joint plan (``poses``: one ``(T, 4)`` array
    x, y, z, yaw per robot; positions at ``times`` marked) and a grid of first-person views of
    ``size`` = ``(width, height)`` px, one row per robot and one column per time in ``times``,
    rendered by ``renderer``. ``captions[(robot, t)]`` is printed under a view. PNG to ``path``."""
    from matplotlib.gridspec import GridSpec, GridSpecFromSubplotSpec

    n = len(poses)
    names = names or [f"robot {i}" for i in range(n)]
    grid_w = 2.05 * len(times)
    grid_h = 1.72 * n + 0.5
    map_w = max(5.0, min(7.0, grid_h))
    fig = plt.figure(figsize=(map_w + grid_w + 0.6, max(grid_h, map_w + 0.9)))
    outer = GridSpec(1, 2, figure=fig, width_ratios=[map_w, grid_w], wspace=0.1, left=0.05, right=0.99,
                     top=0.93, bottom=0.06)
    inner = GridSpecFromSubplotSpec(n, len(times), subplot_spec=outer[0, 1], wspace=0.05, hspace=0.32)
    _plan_panel(fig.add_subplot(outer[0, 0]), scenario, poses, cameras, names, times, title)
    for j, t in enumerate(times):
        imgs = _view_images(renderer, poses, cameras, t, size) if t < scenario.horizon else [None] * n
        for i in range(n):
            a = fig.add_subplot(inner[i, j])
            _view_cell(a, imgs[i], robot_color(i, n))
            if i == 0:
                a.set_title(f"t = {t}", fontsize=10)
            if j == 0:
                a.set_ylabel(names[i], fontsize=8)
            if captions and (i, t) in captions:
                a.set_xlabel(captions[(i, t)], fontsize=7)
    return save(fig, path, dpi=110)


def _animation_layout(n: int, view_size: tuple[int, int], title: str) -> tuple[Figure, Axes, list[Axes]]:
    """The animation's figure: a 4.4-inch bird's-eye panel and ``n`` view axes beside it (1, 2, 3
    or 6 columns, centred on the map), each framed in its robot's colour."""
    cols = 1 if n <= 2 else 2 if n <= 4 else 3 if n <= 9 else 6
    rows = int(np.ceil(n / cols))
    M = 4.4  # bird's-eye panel, inches
    ch = min(1.55 if n <= 4 else 1.05, (M - 0.3 * (rows - 1)) / rows)  # view height (a name above each)
    cw = ch * view_size[0] / view_size[1]
    left, gap, top, bottom = 0.55, 0.35, 0.62, 1.15  # the key below the map and the views
    W = left + M + gap + cols * cw + (cols - 1) * 0.08 + 0.15
    H = bottom + M + top
    fig = plt.figure(figsize=(W, H))
    ax = fig.add_axes((left / W, bottom / H, M / W, M / H))
    y0 = bottom + M / 2 + (rows * ch + (rows - 1) * 0.3) / 2  # views centred on the map
    vaxes = []
    for i in range(n):
        r, c = divmod(i, cols)
        a = fig.add_axes(((left + M + gap + c * (cw + 0.08)) / W, (y0 - (r + 1) * ch - r * 0.3) / H, cw / W, ch / H))
        a.set_xticks([])
        a.set_yticks([])
        for sp in a.spines.values():
            sp.set_edgecolor(robot_color(i, n))
            sp.set_linewidth(2.5)
        vaxes.append(a)
    fig.text(0.5, 1 - 0.12 / H, title, ha="center", va="top", fontsize=10)
    return fig, ax, vaxes


def _draw_frame(ax: Axes, scenario: Scenario, poses: list[np.ndarray], cameras: list[Camera], t: int) -> None:
    """The bird's-eye panel at step ``t``: actors' whole paths faint and their paths so far, their
    footprints, each robot's path so far, camera wedge and position."""
    n = len(poses)
    ax.clear()
    draw_map(ax, scenario)
    ax.tick_params(labelsize=7)
    ax.xaxis.label.set_fontsize(8)
    ax.yaxis.label.set_fontsize(8)
    for a, actor in enumerate(scenario.actors):
        tr = actor.trajectory
        ax.plot(tr[:, 0], tr[:, 1], "-", color=actor_color(a), lw=1, alpha=0.35)
        ax.plot(tr[:t + 1, 0], tr[:t + 1, 1], "-", color=actor_color(a), lw=2)
    draw_actor_ends(ax, scenario, alpha=0.6)
    draw_actor_shapes(ax, scenario, t)
    for i, p in enumerate(poses):
        p = np.asarray(p)
        c = robot_color(i, n)
        ax.plot(p[:t + 1, 0], p[:t + 1, 1], "-", color=c, lw=1.2, zorder=6)
        ax.plot(p[0, 0], p[0, 1], MARKERS["robot_start"], color=c, mec="k", mew=0.5, ms=5, zorder=7)
        draw_frustum(ax, p[t], cameras[i], c, length=5.0 if n > 9 else 6.0, alpha=0.25)
        ax.plot(p[t, 0], p[t, 1], MARKERS["robot_now"], color=c, mec="k", mew=0.6, ms=5, zorder=8)
    dt = scenario.world.time_step
    ax.set_title(f"step {t} of 0..{scenario.horizon - 1}  (t = {t * dt:.1f} s)", fontsize=10, fontweight="bold")


def _label_views(vaxes: list[Axes], names: list[str]) -> None:
    """Each view's robot name above it, in the robot's colour."""
    n = len(names)
    for i, (a, name) in enumerate(zip(vaxes, names)):
        a.set_title(name, fontsize=7 if n > 4 else 8, color=robot_color(i, n), pad=2)


def _animation_key(fig: Figure, scenario: Scenario, names: list[str]) -> None:
    """The animation's legend, below the map and the views: actors, robots, the markers."""
    from matplotlib.lines import Line2D

    n = len(names)
    h = [Line2D([], [], color=actor_color(a), lw=2, label=actor.name) for a, actor in enumerate(scenario.actors)]
    h += [Line2D([], [], color=robot_color(i, n), lw=1.5, label=name) for i, name in enumerate(names)]
    h += marker_key(now=True, wedge=True, footprint=True)
    fig.legend(handles=h, loc="lower center", ncol=min(6, max(4, (len(h) + 2) // 3)), fontsize=7, frameon=False,
               bbox_to_anchor=(0.5, 0.0))


def _save_gif(fig: Figure, draw: Callable[[int], object], frames: int, path: Path, fps: float, dpi: int) -> None:
    """Write the ``frames`` frames ``draw(t)`` makes of ``fig`` as a GIF to a temporary file beside
    ``path``, then atomically to ``path``."""
    from matplotlib.animation import PillowWriter

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".gif", dir=path.parent)
    os.close(fd)
    try:
        write_frames(fig, draw, frames, PillowWriter(fps=fps), tmp, dpi)  # type: ignore[arg-type]  # a float works
        plt.close(fig)
        write_bytes_atomic(path, Path(tmp).read_bytes())
    finally:
        Path(tmp).unlink(missing_ok=True)


def plan_animation(scenario: Scenario, poses: list[np.ndarray], cameras: list[Camera], renderer: ImageSource,
                   path: str | os.PathLike, fps: float = 4.0, title: str | None = None,
                   view_size: tuple[int, int] | None = None, dpi: int = 80,
                   names: list[str] | None = None) -> Path:
    """Animated GIF of a plan at ``fps`` frames per second, one frame per time step of the
    horizon: bird's-eye view (map, actors, robots with 2-D camera frusta and their paths so far)
    beside every robot's first-person view of ``view_size`` = ``(width, height)`` px (default
    200 x 150, or 128 x 96 for teams over 4) rendered by ``renderer``. ``poses``: one ``(T, 4)``
    array x, y, z, yaw per robot; ``names``: the robots' names (default ``robot 0``, ...), above
    each view and in the legend below (actors, robots, the markers of :data:`~.maps.MARKERS`).
    Each frame's title says the step and its time. Returns ``path``."""
    n = len(poses)
    names = names or [f"robot {i}" for i in range(n)]
    view_size = view_size or ((200, 150) if n <= 4 else (128, 96))
    fig, ax, vaxes = _animation_layout(n, view_size, title or f"{label(scenario.name)}")
    _label_views(vaxes, names)
    _animation_key(fig, scenario, names)
    blank = np.zeros((view_size[1], view_size[0], 3), dtype=np.uint8)
    ims = [a.imshow(blank, aspect="auto") for a in vaxes]

    def frame(t: int) -> list[Any]:
        _draw_frame(ax, scenario, poses, cameras, t)
        for im, img in zip(ims, _view_images(renderer, poses, cameras, t, view_size)):
            im.set_data(img)
        return ims

    path = Path(path)
    _save_gif(fig, frame, scenario.horizon, path, fps, dpi)
    return path
