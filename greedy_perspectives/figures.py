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


# ----------------------------------------------------------------------------------------------
# Reproduction figures (greedy_perspectives.report): every function takes plain arrays, so the
# report can feed them from run files, and writes one PNG or GIF atomically.
# ----------------------------------------------------------------------------------------------

__all__ += ["robot_color", "scenario_maps", "normalised_boxplots", "reward_over_time", "scaling_figure",
            "trajectory_views", "plan_animation", "draw_paths", "draw_frustum", "draw_actor_shapes",
            "PLANNER_STYLE"]

#: Colour and label of each planner in the result figures.
PLANNER_STYLE = {
    "formation": ("#7f7f7f", "Formation"),
    "nocol": ("#1f77b4", "Seq. w/o inter-robot"),
    "sequential": ("#d62728", "Sequential"),
    "round-robin": ("#2ca02c", "Round robin"),
}


def robot_color(i: int, n: int):
    """Colour of robot ``i`` of ``n``: :data:`ROBOT_COLORS`, or tab20 for larger teams."""
    if n <= len(ROBOT_COLORS):
        return ROBOT_COLORS[i % len(ROBOT_COLORS)]
    return plt.get_cmap("tab20")(i % 20)


def _panel_grid(n: int, w: float, h: float, ncols: int = 3):
    """A figure with ``n`` panels on a grid of ``ncols`` columns; returns ``(fig, panels, spare)``
    where ``spare`` is the first unused axis (hidden, for a legend) or None."""
    n = max(1, n)
    ncols = min(ncols, n if n > 1 else 1)
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(w * ncols, h * nrows), squeeze=False)
    flat = list(axes.flat)
    for a in flat[n:]:
        a.axis("off")
    return fig, flat[:n], (flat[n] if len(flat) > n else None)


def _not_run(ax, text: str = "not run") -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=11, color="#888888")


def _label(name: str) -> str:
    return name.capitalize()


def draw_actor_shapes(ax, scenario: Scenario, t: int, alpha: float = 1.0) -> None:
    """Every actor's footprint at step ``t`` (a rotated rectangle, or the cylinder's polygon)."""
    from matplotlib.patches import Polygon

    for a, actor in enumerate(scenario.actors):
        x, y, th = actor.trajectory[min(t, len(actor.trajectory) - 1)]
        s = actor.shape
        if getattr(s, "kind", "box") == "box":
            hw, hl = s.width / 2, s.length / 2
            pts = np.array([[-hw, -hl], [hw, -hl], [hw, hl], [-hw, hl]])
        else:
            ang = 2 * np.pi * np.arange(s.sides) / s.sides
            pts = s.radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        c, sn = np.cos(th), np.sin(th)
        pts = pts @ np.array([[c, sn], [-sn, c]]) + [x, y]
        ax.add_patch(Polygon(pts, closed=True, facecolor=ACTOR_COLORS[a % len(ACTOR_COLORS)], edgecolor="k",
                             lw=0.7, alpha=alpha, zorder=5))


def draw_frustum(ax, pose, camera, color: str, length: float = 7.0, alpha: float = 0.22) -> None:
    """The horizontal field of view of ``camera`` at ``pose`` (x, y, z, yaw) as a 2-D wedge; yaw 0
    looks along +y."""
    from matplotlib.patches import Wedge

    fov_x = np.degrees(2 * np.arctan(0.5 * camera.width / camera.focal))
    axis = np.degrees(pose[3]) + 90.0
    ax.add_patch(Wedge((pose[0], pose[1]), length, axis - fov_x / 2, axis + fov_x / 2, facecolor=color,
                       edgecolor=color, lw=0.8, alpha=alpha, zorder=3))


def draw_paths(ax, poses: list[np.ndarray], names: list[str] | None = None, upto: int | None = None,
               arrows: bool = True, lw: float = 1.4) -> None:
    """Robot paths from ``(T, 4)`` pose arrays (start triangle, heading arrow at the last step)."""
    for i, p in enumerate(poses):
        p = np.asarray(p) if upto is None else np.asarray(p)[:upto + 1]
        c = robot_color(i, len(poses))
        ax.plot(p[:, 0], p[:, 1], "-", color=c, lw=lw, alpha=0.95, zorder=6,
                label=None if names is None else names[i])
        ax.plot(p[0, 0], p[0, 1], "^", color=c, ms=6, mec="k", mew=0.5, zorder=7)
        if arrows:
            yaw = p[-1, 3]
            ax.arrow(p[-1, 0], p[-1, 1], -0.9 * np.sin(yaw), 0.9 * np.cos(yaw), color=c, width=0.08,
                     head_width=0.45, length_includes_head=True, zorder=7)


def scenario_maps(scenarios: list[Scenario], path: str | os.PathLike, starts: int | None = 0) -> Path:
    """Paper Fig. "tests": every scenario's height map with its actor trajectories (start circle,
    end square, footprint at t = 0) and, if ``starts`` is given, that start configuration's robots."""
    fig, panels, spare = _panel_grid(len(scenarios), 4.0, 4.1)
    for ax, sc in zip(panels, scenarios):
        draw_map(ax, sc)
        draw_actors(ax, sc)
        draw_actor_shapes(ax, sc, 0)
        if starts is not None and starts < sc.n_starts:
            p = sc.start_poses(starts)
            ax.plot(p[:, 0], p[:, 1], "^", color="k", ms=5, mfc="w", mew=0.9, zorder=8,
                    label=f"robot starts (config {starts})")
        ax.set_title(f"{_label(sc.name)}: {sc.n_robots} robots, {sc.n_actors} actors, H={sc.horizon}",
                     fontsize=9)
        ax.tick_params(labelsize=7)
        ax.xaxis.label.set_size(8)
        ax.yaxis.label.set_size(8)
    if panels:
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        h = [Line2D([], [], color=ACTOR_COLORS[0], lw=2.2, label="actor trajectory (one colour per actor)"),
             Patch(facecolor=ACTOR_COLORS[0], edgecolor="k", label="actor footprint at t = 0 (start)"),
             Line2D([], [], marker="s", color=ACTOR_COLORS[0], mec="k", ls="", label="actor at the last step"),
             Patch(facecolor="#777777", edgecolor="#bbbbbb", hatch="////", label="blocks the flight altitude"),
             Patch(facecolor="#bbbbbb", label="lower obstacle (occludes only)")]
        if starts is not None:
            h.append(Line2D([], [], marker="^", color="k", mfc="w", ls="", label=f"robot start (config {starts})"))
        if spare is not None:
            spare.legend(handles=h, loc="center", fontsize=9, frameon=False)
        else:
            panels[0].legend(handles=h, loc="lower left", fontsize=6, framealpha=0.85)
    fig.tight_layout()
    return save(fig, path)


def normalised_boxplots(values: dict[str, dict[str, dict[str, list[float]]]], path: str | os.PathLike,
                        scenarios: list[str], planners: tuple[str, ...] = ("nocol", "sequential"),
                        titles: dict[str, str] | None = None,
                        reference: dict[str, dict[str, float]] | None = None) -> Path:
    """Paper Fig. "results": per scenario, box plots of each sequential planner's per-start view
    reward divided by the formation's. ``values[panel][scenario][planner]`` = normalised values;
    one panel per key of ``values`` (e.g. per compat mode). ``reference[scenario][planner]``: the
    published mean ratio, drawn as a black marker on every panel."""
    panels = list(values) or ["(no data)"]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.4 * len(panels), 3.9), squeeze=False, sharey=True)
    width = 0.8 / len(planners)
    allv = [v for p in values.values() for s in p.values() for pl in s.values() for v in pl]
    allv += [v for s in (reference or {}).values() for v in s.values()] if allv else []
    for ax, panel in zip(axes[0], panels):
        data = values.get(panel, {})
        ax.axhline(1.0, color=PLANNER_STYLE["formation"][0], lw=1.2, ls="--", zorder=1)
        any_data = False
        for j, planner in enumerate(planners):
            color, label = PLANNER_STYLE.get(planner, ("k", planner))
            pos, vals = [], []
            for i, s in enumerate(scenarios):
                v = data.get(s, {}).get(planner)
                if v:
                    pos.append(i + (j - (len(planners) - 1) / 2) * width)
                    vals.append(v)
            if not vals:
                continue
            any_data = True
            bp = ax.boxplot(vals, positions=pos, widths=width * 0.8, patch_artist=True, manage_ticks=False,
                            medianprops=dict(color="k", lw=1.2), flierprops=dict(ms=3, mfc=color, mec=color))
            for box in bp["boxes"]:
                box.set(facecolor=color, alpha=0.55, edgecolor=color)
            ax.plot([], [], "s", color=color, alpha=0.7, label=label)
            if reference:
                rp = [i + (j - (len(planners) - 1) / 2) * width for i, s in enumerate(scenarios)
                      if planner in reference.get(s, {})]
                rv = [reference[s][planner] for s in scenarios if planner in reference.get(s, {})]
                ax.plot(rp, rv, "D", color="k", mfc="w", ms=5, mew=1.1, zorder=6,
                        label="paper (Table II mean)" if j == 0 else None)
        for i, s in enumerate(scenarios):
            if not data.get(s):
                ax.text(i, 1.0, "not run", ha="center", va="bottom", fontsize=7, color="#888888", rotation=90)
        ax.plot([], [], "--", color=PLANNER_STYLE["formation"][0], label="Formation (= 1)")
        ax.set_xticks(range(len(scenarios)))
        ax.set_xticklabels([_label(s) for s in scenarios], fontsize=9)
        ax.set_xlim(-0.6, len(scenarios) - 0.4)
        ax.set_title((titles or {}).get(panel, panel), fontsize=10)
        ax.grid(axis="y", alpha=0.3)
        if not any_data:
            _not_run(ax)
    if allv:
        lo, hi = min(allv + [1.0]), max(allv + [1.0])
        pad = 0.08 * (hi - lo + 1e-9)
        axes[0][0].set_ylim(lo - pad, hi + pad)
    axes[0][0].set_ylabel("view reward / formation's")
    axes[0][-1].legend(fontsize=7, loc="best", framealpha=0.85)
    fig.tight_layout()
    return save(fig, path)


def reward_over_time(series: dict[str, dict[str, np.ndarray]], path: str | os.PathLike, scenarios: list[str],
                     title: str | None = None) -> Path:
    """``R_v(t)`` per scenario: mean +- std band over start configurations for each planner.
    ``series[scenario][planner]`` = ``(n_starts, T)`` array (formation: one row)."""
    from matplotlib.ticker import MaxNLocator

    fig, panels, spare = _panel_grid(len(scenarios), 4.2, 3.3)
    for ax, s in zip(panels, scenarios):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        data = series.get(s, {})
        for planner in ("formation", "nocol", "sequential", "round-robin"):
            if planner not in data or len(data[planner]) == 0:
                continue
            a = np.atleast_2d(np.asarray(data[planner], dtype=float))
            color, label = PLANNER_STYLE[planner]
            t = np.arange(a.shape[1])
            m, sd = a.mean(axis=0), a.std(axis=0)
            ls = "--" if planner == "formation" else "-"
            ax.plot(t, m, ls, color=color, lw=1.4, label=label if a.shape[0] == 1 else f"{label} (n={a.shape[0]})")
            if a.shape[0] > 1:
                ax.fill_between(t, m - sd, m + sd, color=color, alpha=0.18, lw=0)
        if not data:
            _not_run(ax)
        ax.set_title(_label(s), fontsize=10)
        ax.set_xlabel("time step t", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in panels[::3]:
        ax.set_ylabel(r"$R_v(t)$ (all robots)", fontsize=9)
    handles, labels = [], []
    for ax in panels:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            key = lab.split(" (n=")[0]
            if key not in [x.split(" (n=")[0] for x in labels]:
                handles.append(h)
                labels.append(lab)
    if handles and spare is not None:
        spare.legend(handles, labels, loc="center", fontsize=9, frameon=False,
                     title="mean ± std over start configurations")
    elif handles:
        fig.legend(handles, labels, loc="lower center", ncol=len(handles), fontsize=8, frameon=False,
                   bbox_to_anchor=(0.5, -0.02))
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0 if spare is not None else 0.06, 1, 1))
    return save(fig, path)


def scaling_figure(rows: list[dict], path: str | os.PathLike, title: str | None = None) -> Path:
    """Paper Fig. "scale": planning time (left) and view reward (right: total on the left axis,
    per robot on the right axis) vs the number of robots, mean +- std over start configurations.
    ``rows``: dicts with ``robots``, ``time_mean``, ``time_std``, ``total_mean``, ``total_std``,
    ``per_mean``, ``per_std`` (and optionally ``render_mean``)."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10.5, 3.8))
    if not rows:
        _not_run(a1)
        _not_run(a2)
    else:
        k = np.array([r["robots"] for r in rows], dtype=float)
        g = lambda key: np.array([r[key] for r in rows], dtype=float)  # noqa: E731
        a1.errorbar(k, g("time_mean"), yerr=g("time_std"), fmt="o-", color="#d62728", ms=4, capsize=2,
                    label="planning time (total)")
        if all("render_mean" in r for r in rows):
            a1.plot(k, g("render_mean"), "s:", color="#ff7f0e", ms=3, label="of which rendering")
        if all("solve_mean" in r for r in rows):
            a1.plot(k, g("solve_mean"), "^:", color="#9467bd", ms=3, label="of which MDP build + solve")
        if len(k) >= 2:
            c = np.polyfit(k, g("time_mean"), 1)
            a1.plot(k, np.polyval(c, k), "-", color="#999999", lw=0.9, label="linear fit")
        a1.set_xlabel("robots")
        a1.set_ylabel("planning time (s)")
        a1.grid(alpha=0.3)
        handles, labels = a1.get_legend_handles_labels()
        if all("views_mean" in r for r in rows):
            a4 = a1.twinx()
            a4.plot(k, g("views_mean") / 1000.0, "d--", color="#7f7f7f", ms=3, lw=1, label="views rendered (right)")
            a4.set_ylabel("views rendered (thousands)", color="#7f7f7f")
            a4.tick_params(axis="y", colors="#7f7f7f")
            a4.set_ylim(bottom=0)
            h4, l4 = a4.get_legend_handles_labels()
            handles, labels = handles + h4, labels + l4
        a1.legend(handles, labels, fontsize=7, loc="upper left")
        a2.errorbar(k, g("total_mean"), yerr=g("total_std"), fmt="o-", color="#1f77b4", ms=4, capsize=2,
                    label="total (mean of $R_v$)")
        a2.set_xlabel("robots")
        a2.set_ylabel("view reward, all robots", color="#1f77b4")
        a2.tick_params(axis="y", colors="#1f77b4")
        a2.grid(alpha=0.3)
        a3 = a2.twinx()
        a3.errorbar(k, g("per_mean"), yerr=g("per_std"), fmt="s--", color="#2ca02c", ms=3, capsize=2,
                    label="per robot")
        a3.set_ylabel("view reward per robot", color="#2ca02c")
        a3.tick_params(axis="y", colors="#2ca02c")
        h1, l1 = a2.get_legend_handles_labels()
        h2, l2 = a3.get_legend_handles_labels()
        a2.legend(h1 + h2, l1 + l2, fontsize=8, loc="center right")
        for ax in (a1, a2):
            ax.set_xticks(k[:: max(1, len(k) // 9)] if len(k) > 9 else k)
    a1.set_title("computation time", fontsize=10)
    a2.set_title("view reward", fontsize=10)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save(fig, path)


def _view_images(renderer, scenario: Scenario, poses: list[np.ndarray], cameras: list, t: int,
                 size: tuple[int, int]) -> list[np.ndarray]:
    return [renderer.image(cam, np.asarray(p)[t], t, size) for p, cam in zip(poses, cameras)]


def trajectory_views(scenario: Scenario, poses: list[np.ndarray], cameras: list, renderer,
                     path: str | os.PathLike, times: tuple[int, ...] = (2, 9, 14),
                     names: list[str] | None = None, captions: dict[tuple[int, int], str] | None = None,
                     title: str | None = None, size: tuple[int, int] = (240, 180)) -> Path:
    """Paper Fig. "traj": a bird's-eye panel of the joint plan (positions at ``times`` marked) and
    a grid of first-person views, one row per robot and one column per time in ``times``, rendered
    by ``renderer`` (:meth:`Renderer.image`). ``captions[(robot, t)]`` is printed under a view."""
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
    ax = fig.add_subplot(outer[0, 0])
    draw_map(ax, scenario)
    draw_actors(ax, scenario)
    draw_paths(ax, poses, names)
    marks = ["o", "s", "D", "P", "X"]
    for j, t in enumerate(times):
        for i, p in enumerate(poses):
            p = np.asarray(p)
            if t < len(p):
                ax.plot(p[t, 0], p[t, 1], marks[j % len(marks)], color=robot_color(i, n),
                        mec="k", mew=0.7, ms=7, zorder=9)
                draw_frustum(ax, p[t], cameras[i], robot_color(i, n), length=2.5, alpha=0.3)
        for a, actor in enumerate(scenario.actors):
            if t < len(actor.trajectory):
                ax.plot(*actor.trajectory[t, :2], marks[j % len(marks)], color=ACTOR_COLORS[a % len(ACTOR_COLORS)],
                        mec="k", mew=0.7, ms=7, zorder=9)
        ax.plot([], [], marks[j % len(marks)], color="w", mec="k", label=f"t = {t}")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), fontsize=7, framealpha=0.85,
              ncol=min(6, n + scenario.n_actors + len(times)))
    ax.set_title(title or f"{_label(scenario.name)}: joint plan", fontsize=10)
    gs = inner
    for j, t in enumerate(times):
        imgs = _view_images(renderer, scenario, poses, cameras, t, size) if t < scenario.horizon else [None] * n
        for i in range(n):
            a = fig.add_subplot(gs[i, j])
            if imgs[i] is not None:
                a.imshow(imgs[i])
            else:
                _not_run(a, "t out of range")
            a.set_xticks([])
            a.set_yticks([])
            for sp in a.spines.values():
                sp.set_edgecolor(robot_color(i, n))
                sp.set_linewidth(2.2)
            if i == 0:
                a.set_title(f"t = {t}", fontsize=10)
            if j == 0:
                a.set_ylabel(names[i], fontsize=8)
            if captions and (i, t) in captions:
                a.set_xlabel(captions[(i, t)], fontsize=7)
    return save(fig, path, dpi=110)


def plan_animation(scenario: Scenario, poses: list[np.ndarray], cameras: list, renderer,
                   path: str | os.PathLike, fps: float = 4.0, title: str | None = None,
                   view_size: tuple[int, int] | None = None, dpi: int = 80) -> Path:
    """Animated GIF of a plan: bird's-eye view (map, actors, robots with 2-D camera frusta and
    their paths so far) beside every robot's first-person view, one frame per time step."""
    import tempfile

    from matplotlib.animation import FuncAnimation, PillowWriter

    n = len(poses)
    T = scenario.horizon
    cols = 1 if n <= 2 else 2 if n <= 4 else 3 if n <= 9 else 6
    rows = int(np.ceil(n / cols))
    view_size = view_size or ((200, 150) if n <= 4 else (128, 96))
    M = 4.4  # bird's-eye panel, inches
    ch = min(1.7 if n <= 4 else 1.15, (M - 0.1 * (rows - 1)) / rows)  # view height
    cw = ch * view_size[0] / view_size[1]
    left, gap, top, bottom = 0.55, 0.35, 0.62, 0.45
    W = left + M + gap + cols * cw + (cols - 1) * 0.08 + 0.15
    H = bottom + M + top
    fig = plt.figure(figsize=(W, H))
    ax = fig.add_axes([left / W, bottom / H, M / W, M / H])
    y0 = bottom + M / 2 + (rows * ch + (rows - 1) * 0.1) / 2  # views centred on the map
    vaxes = []
    for i in range(n):
        r, c = divmod(i, cols)
        a = fig.add_axes([(left + M + gap + c * (cw + 0.08)) / W, (y0 - (r + 1) * ch - r * 0.1) / H, cw / W, ch / H])
        a.set_xticks([])
        a.set_yticks([])
        for sp in a.spines.values():
            sp.set_edgecolor(robot_color(i, n))
            sp.set_linewidth(2.5)
        vaxes.append(a)
    blank = np.zeros((view_size[1], view_size[0], 3), dtype=np.uint8)
    ims = [a.imshow(blank, aspect="auto") for a in vaxes]
    fig.text(0.5, 1 - 0.12 / H, title or f"{_label(scenario.name)}", ha="center", va="top", fontsize=10)

    def frame(t: int):
        ax.clear()
        draw_map(ax, scenario)
        ax.tick_params(labelsize=7)
        ax.xaxis.label.set_size(8)
        ax.yaxis.label.set_size(8)
        for a, actor in enumerate(scenario.actors):
            tr = actor.trajectory
            ax.plot(tr[:, 0], tr[:, 1], "-", color=ACTOR_COLORS[a % len(ACTOR_COLORS)], lw=1, alpha=0.35)
            ax.plot(tr[:t + 1, 0], tr[:t + 1, 1], "-", color=ACTOR_COLORS[a % len(ACTOR_COLORS)], lw=2)
        draw_actor_shapes(ax, scenario, t)
        for i, p in enumerate(poses):
            p = np.asarray(p)
            c = robot_color(i, n)
            ax.plot(p[:t + 1, 0], p[:t + 1, 1], "-", color=c, lw=1.2, zorder=6)
            draw_frustum(ax, p[t], cameras[i], c, length=5.0 if n > 9 else 6.0, alpha=0.25)
            ax.plot(p[t, 0], p[t, 1], "o", color=c, mec="k", mew=0.6, ms=5, zorder=8)
        ax.set_title(f"t = {t} / {T - 1}", fontsize=9)
        for im, img in zip(ims, _view_images(renderer, scenario, poses, cameras, t, view_size)):
            im.set_data(img)
        return ims

    anim = FuncAnimation(fig, frame, frames=T, blit=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".gif", dir=path.parent)
    os.close(fd)
    try:
        anim.save(tmp, writer=PillowWriter(fps=fps), dpi=dpi)
        plt.close(fig)
        write_bytes_atomic(path, Path(tmp).read_bytes())
    finally:
        Path(tmp).unlink(missing_ok=True)
    return path
