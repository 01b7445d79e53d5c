"""Bird's-eye maps (paper Fig. "tests"): height map, actor paths and footprints, robot paths.

Coordinates are the world's: x right, y up, metres; yaw 0 looks along +y (a heading arrow or
camera wedge at yaw ``psi`` points along ``(-sin psi, cos psi)``). The height map is grey (darker
is taller, hatched where it blocks the flight altitude); each actor has its palette colour, each
robot :func:`~.canvas.robot_color`.

Markers mean the same in every figure (:data:`MARKERS`, explained by :func:`marker_key`): an
actor's start is a circle and its end a square, a robot's start a triangle, its heading at the
last drawn step an arrow, its position at the current step of an animation a diamond; the marked
times of Fig. "traj" use other shapes (``P``, ``X``, ``*``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..planners import PlanResult
from ..scenario import Box, Camera, Scenario
from .canvas import ACTOR_COLORS, ROBOT_COLORS, Color, actor_color, label, panel_grid, plt, robot_color, save

__all__ = ["draw_map", "draw_actors", "draw_robots", "birdseye", "draw_actor_shapes", "draw_frustum",
           "draw_paths", "scenario_maps", "MARKERS", "marker_key", "draw_actor_ends"]

#: The markers of every map (module docstring).
MARKERS = {"actor_start": "o", "actor_end": "s", "robot_start": "^", "robot_now": "D"}


def marker_key(robot_start: bool = True, heading: bool = False, now: bool = False, wedge: bool = False,
               footprint: bool = False) -> list:
    """Legend handles explaining the markers a figure uses (black, colour-free: the colours are
    the actors' and robots' own entries)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    h: list = [Line2D([], [], marker=MARKERS["actor_start"], color="k", mfc="w", ls="", label="actor start"),
               Line2D([], [], marker=MARKERS["actor_end"], color="k", mfc="w", ls="", label="actor end")]
    if footprint:
        h.append(Patch(facecolor="#cccccc", edgecolor="k", label="actor now (footprint)"))
    if robot_start:
        h.append(Line2D([], [], marker=MARKERS["robot_start"], color="k", mfc="w", ls="", label="robot start"))
    if heading:
        h.append(Line2D([], [], marker=r"$\rightarrow$", color="k", ls="", ms=10, label="robot heading, last step"))
    if now:
        h.append(Line2D([], [], marker=MARKERS["robot_now"], color="k", mfc="w", ls="", label="robot now"))
    if wedge:
        h.append(Patch(facecolor="#bbbbbb", alpha=0.6, label="camera field of view"))
    return h


def draw_actor_ends(ax: Axes, scenario: Scenario, alpha: float = 1.0) -> None:
    """Every actor's start (circle) and end (square) in its colour."""
    for a, actor in enumerate(scenario.actors):
        tr, c = actor.trajectory, actor_color(a)
        ax.plot(tr[0, 0], tr[0, 1], MARKERS["actor_start"], color=c, ms=6, mec="k", mew=0.6, alpha=alpha, zorder=6)
        ax.plot(tr[-1, 0], tr[-1, 1], MARKERS["actor_end"], color=c, ms=7, mec="k", mew=0.6, alpha=alpha, zorder=6)


def _blocked_patch(blocked: np.ndarray, g: float) -> Any:
    """The cells ``blocked (nx, ny) bool`` as one hatched patch of ``g``-metre squares: one path,
    so Agg hatches it once (a collection of one patch per cell hatched each cell on its own, about
    a tenth of a second per frame of an animation on Forest). It looks the same; the antialiased
    pixels on the edge of a hatched area can differ slightly (the report's scenario maps: 741 of
    1.6 million pixels)."""
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    ij = np.argwhere(blocked).astype(np.float64) * g  # (n, 2) lower-left corners, m
    square = np.array([[0.0, 0.0], [g, 0.0], [g, g], [0.0, g], [0.0, 0.0]])
    verts = (ij[:, None, :] + square[None]).reshape(-1, 2)
    codes = np.tile([MplPath.MOVETO, MplPath.LINETO, MplPath.LINETO, MplPath.LINETO, MplPath.CLOSEPOLY], len(ij))
    return PathPatch(MplPath(verts, codes), facecolor="none", edgecolor="#bbbbbb", hatch="////", lw=0)


def draw_map(ax: Axes, scenario: Scenario) -> None:
    """The height map on ``ax`` (x right, y up, metres), hatched cells blocking the flight altitude."""
    w = scenario.world
    nx, ny = w.shape
    g = w.grid_size
    hm = w.height_map
    top = max(float(hm.max()), w.flight_altitude)
    ax.imshow(hm.T, origin="lower", extent=(0, nx * g, 0, ny * g), cmap="Greys", vmin=0, vmax=top * 1.15,
              interpolation="nearest")
    if w.blocks_flight:
        ax.add_patch(_blocked_patch(w.blocked, g))
    ax.set_xlim(0, nx * g)
    ax.set_ylim(0, ny * g)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_actors(ax: Axes, scenario: Scenario, upto: int | None = None) -> None:
    """Every actor's path (steps ``0..upto``, all if None): line, start circle, end square."""
    for a, actor in enumerate(scenario.actors):
        tr = actor.trajectory if upto is None else actor.trajectory[:upto + 1]
        c = actor_color(a)
        ax.plot(tr[:, 0], tr[:, 1], "-", color=c, lw=2.2, alpha=0.9, label=actor.name)
        # above the footprints (zorder 5), so the start shows where the footprint at t = 0 lies
        ax.plot(tr[0, 0], tr[0, 1], MARKERS["actor_start"], color=c, ms=6, mec="k", mew=0.6, zorder=6)
        ax.plot(tr[-1, 0], tr[-1, 1], MARKERS["actor_end"], color=c, ms=7, mec="k", mew=0.6, zorder=6)


def draw_robots(ax: Axes, result: PlanResult, upto: int | None = None) -> None:
    """Every planned robot's path (steps ``0..upto``; dashed when it has no grid states), its start
    triangle and its heading at the last drawn step."""
    for i, r in enumerate(result.robots):
        p = r.poses if upto is None else r.poses[:upto + 1]
        c = ROBOT_COLORS[i % len(ROBOT_COLORS)]
        ax.plot(p[:, 0], p[:, 1], "--" if r.states is None else "-", color=c, lw=1.3, alpha=0.9, label=r.name)
        ax.plot(p[0, 0], p[0, 1], MARKERS["robot_start"], color=c, ms=6, mec="k", mew=0.5)
        yaw = p[-1, 3]
        ax.arrow(p[-1, 0], p[-1, 1], -0.9 * np.sin(yaw), 0.9 * np.cos(yaw), color=c, width=0.08,
                 head_width=0.45, length_includes_head=True)


def _plan_title(scenario: Scenario, result: PlanResult | None) -> str:
    if result is None:
        return scenario.name
    start = "" if result.start is None else f", start {result.start}"
    compat = "" if result.compat == "paper" else f" ({result.compat})"
    return f"{scenario.name}: {result.planner}{start}{compat}"


def birdseye(scenario: Scenario, result: PlanResult | None = None, path: str | os.PathLike | None = None,
             title: str | None = None) -> Figure | Path:
    """Bird's-eye figure of ``scenario`` and optionally a plan: the saved PNG's path if ``path``
    is given, else the open :class:`~matplotlib.figure.Figure` (the caller closes it)."""
    fig, ax = plt.subplots(figsize=(6.2, 6.2))
    draw_map(ax, scenario)
    draw_actors(ax, scenario)
    if result is not None:
        draw_robots(ax, result)
    handles, _ = ax.get_legend_handles_labels()
    handles += marker_key(robot_start=result is not None, heading=result is not None)
    # below the map, so that it covers none of it
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.09), fontsize=7, framealpha=0.85,
              ncol=min(5, max(3, (len(handles) + 1) // 2)))
    ax.set_title(title or _plan_title(scenario, result), fontsize=10)
    if path is not None:
        return save(fig, path)
    return fig


def draw_actor_shapes(ax: Axes, scenario: Scenario, t: int, alpha: float = 1.0) -> None:
    """Every actor's footprint at step ``t`` (clamped to its last step): a rotated rectangle, or
    the cylinder's polygon."""
    from matplotlib.patches import Polygon

    for a, actor in enumerate(scenario.actors):
        x, y, th = actor.trajectory[min(t, len(actor.trajectory) - 1)]
        s = actor.shape
        if isinstance(s, Box):
            hw, hl = s.width / 2, s.length / 2
            pts = np.array([[-hw, -hl], [hw, -hl], [hw, hl], [-hw, hl]])
        else:
            ang = 2 * np.pi * np.arange(s.sides) / s.sides
            pts = s.radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        c, sn = np.cos(th), np.sin(th)
        pts = pts @ np.array([[c, sn], [-sn, c]]) + [x, y]
        ax.add_patch(Polygon(pts, closed=True, facecolor=actor_color(a), edgecolor="k",
                             lw=0.7, alpha=alpha, zorder=5))


def draw_frustum(ax: Axes, pose: np.ndarray, camera: Camera, color: Color, length: float = 7.0,
                 alpha: float = 0.22) -> None:
    """The horizontal field of view of ``camera`` at ``pose`` ``(4,)`` = x, y, z, yaw (m, m, m,
    rad) as a 2-D wedge of radius ``length`` m; yaw 0 looks along +y."""
    from matplotlib.patches import Wedge

    fov_x = np.degrees(2 * np.arctan(0.5 * camera.width / camera.focal))
    axis = np.degrees(pose[3]) + 90.0
    ax.add_patch(Wedge((pose[0], pose[1]), length, axis - fov_x / 2, axis + fov_x / 2, facecolor=color,
                       edgecolor=color, lw=0.8, alpha=alpha, zorder=3))


def draw_paths(ax: Axes, poses: list[np.ndarray], names: list[str] | None = None, upto: int | None = None,
               arrows: bool = True, lw: float = 1.4) -> None:
    """Robot paths from ``(T, 4)`` pose arrays x, y, z, yaw (steps ``0..upto``): line, start
    triangle and (``arrows``) the heading at the last drawn step."""
    for i, p in enumerate(poses):
        p = np.asarray(p) if upto is None else np.asarray(p)[:upto + 1]
        c = robot_color(i, len(poses))
        ax.plot(p[:, 0], p[:, 1], "-", color=c, lw=lw, alpha=0.95, zorder=6,
                label=None if names is None else names[i])
        ax.plot(p[0, 0], p[0, 1], MARKERS["robot_start"], color=c, ms=6, mec="k", mew=0.5, zorder=7)
        if arrows:
            yaw = p[-1, 3]
            ax.arrow(p[-1, 0], p[-1, 1], -0.9 * np.sin(yaw), 0.9 * np.cos(yaw), color=c, width=0.08,
                     head_width=0.45, length_includes_head=True, zorder=7)


def _map_panel(ax: Axes, sc: Scenario, starts: int | None) -> None:
    """One panel of :func:`scenario_maps`."""
    draw_map(ax, sc)
    draw_actors(ax, sc)
    draw_actor_shapes(ax, sc, 0)
    if starts is not None and starts < sc.n_starts:
        p = sc.start_poses(starts)
        ax.plot(p[:, 0], p[:, 1], MARKERS["robot_start"], color="k", ms=5, mfc="w", mew=0.9, zorder=8,
                label=f"robot starts (config {starts})")
    ax.set_title(f"{label(sc.name)}: {sc.n_robots} robots, {sc.n_actors} actors, H={sc.horizon}", fontsize=9)
    ax.tick_params(labelsize=7)
    ax.xaxis.label.set_fontsize(8)
    ax.yaxis.label.set_fontsize(8)


def _map_legend(panels: list[Axes], spare: Axes | None, starts: int | None) -> None:
    """The key of :func:`scenario_maps`: in the spare grid cell, else in the first panel."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    c0 = ACTOR_COLORS[0]
    h = [Line2D([], [], color=c0, lw=2.2, label="actor trajectory (one colour per actor)"),
         Patch(facecolor=c0, edgecolor="k", label="actor footprint at t = 0"),
         *marker_key(robot_start=False),
         Patch(facecolor="#777777", edgecolor="#bbbbbb", hatch="////", label="blocks the flight altitude"),
         Patch(facecolor="#bbbbbb", label="lower obstacle (occludes only)")]
    if starts is not None:
        h.append(Line2D([], [], marker=MARKERS["robot_start"], color="k", mfc="w", ls="",
                        label=f"robot start (config {starts})"))
    if spare is not None:
        spare.legend(handles=h, loc="center", fontsize=9, frameon=False)
    else:
        panels[0].legend(handles=h, loc="lower left", fontsize=6, framealpha=0.85)


def scenario_maps(scenarios: list[Scenario], path: str | os.PathLike, starts: int | None = 0) -> Path:
    """Paper Fig. "tests": every scenario's height map with its actor trajectories (start circle,
    end square, footprint at t = 0) and, if ``starts`` is given, that start configuration's robots;
    a grid of 3 columns, written as PNG to ``path`` (returned)."""
    fig, panels, spare = panel_grid(len(scenarios), 4.0, 4.1)
    for ax, sc in zip(panels, scenarios):
        _map_panel(ax, sc, starts)
    if panels:
        _map_legend(panels, spare, starts)
    fig.tight_layout()
    return save(fig, path)
