"""An animation of any run: bird's-eye view beside every robot's first-person view, one frame per step.

Each frame shows, at step t: the map, the actors (footprints in :func:`render.palette.actor_hex`, paths
so far), the robots (2-D camera frusta, paths so far, labelled with their names), a legend, the step
number, every robot's first-person view (rendered by the oracle, the ``render`` image) with its own
view reward at t, and the team's view reward R_v up to t with its running mean.

``.mp4`` (H.264, yuv420p) is written with ffmpeg (an error naming the fix if it is missing); ``.gif``
with Pillow (matplotlib's dependency). :func:`ffmpeg_exe` finds ffmpeg: the one on the PATH, else the
static binary of the ``imageio-ffmpeg`` package (the ``mp4`` extra). :func:`default_suffix` picks
``.mp4`` where ffmpeg exists, else ``.gif``.
The file is written to a temporary name beside it and renamed (atomic).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import GreedyPerspectivesError
from ..oracle import RewardOracle
from ..render.palette import actor_hex
from ..runs.record import run_stem
from ..scenario import Scenario
from .runfile import Run, run_from_record

__all__ = ["write_animation", "animate_record", "check_format", "default_suffix", "ffmpeg_exe", "FORMATS"]

FORMATS = (".gif", ".mp4")


def ffmpeg_exe() -> str | None:
    """The ffmpeg executable: ``ffmpeg`` on the PATH, else ``imageio_ffmpeg``'s bundled binary
    (``pip install 'greedy-perspectives[mp4]'``), else ``None``."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except RuntimeError:  # the package without a binary for this platform
        return None


def default_suffix() -> str:
    """``.mp4`` where ffmpeg exists (:func:`ffmpeg_exe`), else ``.gif``."""
    return ".mp4" if ffmpeg_exe() else ".gif"


def check_format(path: str | os.PathLike) -> str:
    """The suffix of ``path`` if it can be written here, else a one-line error."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise GreedyPerspectivesError(f"{path}: expected a .gif or .mp4 file name for the animation")
    if suffix == ".mp4" and not ffmpeg_exe():
        raise GreedyPerspectivesError(f"{path}: writing MP4 needs ffmpeg (pip install 'greedy-perspectives[mp4]', "
                                      f"or apt-get install ffmpeg), or write a .gif")
    return suffix


def _layout(n: int, view_size: tuple[int, int]) -> tuple[Any, Any, Any, list[Any]]:
    import matplotlib.pyplot as plt

    from ..figures import robot_color

    cols = 1 if n <= 2 else 2 if n <= 4 else 3 if n <= 9 else 6
    rows = int(np.ceil(n / cols))
    M, gap, left, bottom, top, plot_h = 4.4, 0.35, 0.55, 0.45, 0.55, 1.25
    ch = min(1.7 if n <= 4 else 1.15, (M - 0.3 * rows) / rows)
    cw = ch * view_size[0] / view_size[1]
    W = left + M + gap + cols * cw + (cols - 1) * 0.08 + 0.2
    H = bottom + M + top + plot_h + 0.8
    fig = plt.figure(figsize=(W, H))
    ax = fig.add_axes((left / W, (bottom + plot_h + 0.8) / H, M / W, M / H))
    pax = fig.add_axes((left / W, bottom / H, (W - left - 0.3) / W, plot_h / H))
    y0 = bottom + plot_h + 0.8 + M / 2 + (rows * ch + (rows - 1) * 0.3) / 2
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
    return fig, ax, pax, vaxes


def _draw_birdseye(ax: Any, run: Run, t: int) -> None:
    from matplotlib.lines import Line2D

    from ..figures import draw_actor_shapes, draw_frustum, draw_map, robot_color

    sc, n = run.scenario, len(run.names)
    ax.clear()
    draw_map(ax, sc)
    ax.tick_params(labelsize=7)
    ax.xaxis.label.set_size(8)
    ax.yaxis.label.set_size(8)
    handles = []
    for a, actor in enumerate(sc.actors):
        c = actor_hex(a)
        tr = actor.trajectory
        ax.plot(tr[:, 0], tr[:, 1], "-", color=c, lw=1, alpha=0.35)
        ax.plot(tr[:t + 1, 0], tr[:t + 1, 1], "-", color=c, lw=2)
        handles.append(Line2D([], [], color=c, lw=2, label=actor.name))
    draw_actor_shapes(ax, sc, t)
    span = max(sc.world.shape) * sc.world.grid_size
    for i, p in enumerate(run.poses):
        rc = robot_color(i, n)
        ax.plot(p[:t + 1, 0], p[:t + 1, 1], "-", color=rc, lw=1.2, zorder=6)
        draw_frustum(ax, p[t], run.cameras[i], rc, length=0.2 * span, alpha=0.25)
        ax.plot(p[t, 0], p[t, 1], "o", color=rc, mec="k", mew=0.6, ms=5, zorder=8)
        ax.annotate(run.names[i], (p[t, 0], p[t, 1]), xytext=(4, 4), textcoords="offset points", fontsize=6,
                    color="k", zorder=9)
        handles.append(Line2D([], [], marker="o", color=rc, mec="k", lw=1.2, ms=4, label=run.names[i]))
    ax.legend(handles=handles, loc="upper right", fontsize=6, framealpha=0.8, ncol=2 if len(handles) > 6 else 1)
    ax.set_title(f"t = {t} / {sc.horizon - 1}  ({t * sc.world.time_step:.1f} s)", fontsize=9)


def _draw_reward(pax: Any, run: Run, t: int) -> None:
    v = run.view_reward
    pax.clear()
    pax.plot(np.arange(len(v)), v, "-", color="#cccccc", lw=1)
    pax.plot(np.arange(t + 1), v[:t + 1], "-o", color="#d62728", lw=1.6, ms=3)
    pax.set_xlim(-0.3, len(v) - 0.7)
    pax.set_ylim(0, max(1e-9, float(v.max())) * 1.1)
    pax.set_xlabel("t", fontsize=8, labelpad=1)
    pax.set_ylabel("R_v(t)", fontsize=8)
    pax.tick_params(labelsize=7)
    pax.set_title(f"team view reward R_v({t}) = {v[t]:.1f}, running mean {v[:t + 1].mean():.1f} "
                  f"(sum_f sqrt(px/m^2))", fontsize=8)


def write_animation(run: Run, path: str | os.PathLike, fps: float = 4.0, view_size: tuple[int, int] | None = None,
                    dpi: int = 80, oracle: RewardOracle | None = None,
                    progress: Callable[[str], None] | None = None) -> Path:
    """Write the animation of ``run`` to ``path`` (.gif or .mp4), rendered with ``oracle`` (default:
    a new one for the run's scenario, closed after); returns the path."""
    suffix = check_format(path)
    n = len(run.names)
    view_size = view_size or ((200, 150) if n <= 4 else (128, 96))
    own = oracle is None
    oracle = oracle or RewardOracle(run.scenario)
    try:
        return _write(run, Path(path), suffix, fps, view_size, dpi, oracle, progress)
    finally:
        if own:
            oracle.close()


def _write(run: Run, out: Path, suffix: str, fps: float, view_size: tuple[int, int], dpi: int,
           oracle: RewardOracle, progress: Callable[[str], None] | None) -> Path:
    """:func:`write_animation` with its oracle."""
    import matplotlib
    import matplotlib.pyplot as plt
    from matplotlib.animation import FFMpegWriter, PillowWriter

    from ..figures.canvas import label, write_frames
    from ..files import write_bytes_atomic
    from .scene import run_densities

    n = len(run.names)
    rewards = np.sqrt(run_densities(run, oracle).astype(np.float64)).sum(axis=2)  # (n, T)
    fig, ax, pax, vaxes = _layout(n, view_size)
    ims = [a.imshow(np.zeros((view_size[1], view_size[0], 3), np.uint8), aspect="auto") for a in vaxes]
    rec = run.record
    start = "" if rec.get("start") is None else f", start {rec['start']}"
    compat = "" if rec.get("compat", "paper") == "paper" else f" ({rec['compat']})"
    fig.suptitle(f"{label(run.scenario.name)}: {rec['planner']}{start}{compat}", fontsize=10)

    def frame(t: int) -> list[Any]:
        if progress:
            progress(f"frame {t + 1}/{run.horizon}")
        _draw_birdseye(ax, run, t)
        _draw_reward(pax, run, t)
        for i, (im, a) in enumerate(zip(ims, vaxes)):
            im.set_data(oracle.image(run.cameras[i], run.poses[i, t], t, size=view_size, inside=run.inside))
            a.set_title(f"{run.names[i]}: {rewards[i, t]:.0f}", fontsize=7, pad=2)
        return ims

    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=suffix, dir=out.parent)
    os.close(fd)
    try:
        # matplotlib takes any positive frame rate (its stubs say int)
        # H.264 in yuv420p needs even sides: one white column/row pads an odd figure size
        writer: Any = (FFMpegWriter(fps=fps, codec="libx264", extra_args=[  # type: ignore[arg-type]
                           "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2:color=white", "-pix_fmt", "yuv420p"])
                       if suffix == ".mp4" else PillowWriter(fps=fps))  # type: ignore[arg-type]
        with matplotlib.rc_context({"animation.ffmpeg_path": ffmpeg_exe() or "ffmpeg"}):
            write_frames(fig, frame, run.horizon, writer, tmp, dpi)
        write_bytes_atomic(out, Path(tmp).read_bytes())
    finally:
        plt.close(fig)
        Path(tmp).unlink(missing_ok=True)
    return out


def animate_record(record: dict[str, Any], scenario: Scenario, folder: str | os.PathLike,
                   oracle: RewardOracle | None = None, stem: str | None = None) -> Path:
    """``plan --out DIR --animate``: the animation of a just-planned run record as ``DIR/<stem>.mp4``
    (ffmpeg) or ``.gif``, rendered with ``oracle`` (the planner's: its cache is warm)."""
    stem = stem or run_stem(record["scenario"], record["planner"], record["start"], record["compat"])
    run = run_from_record(record, scenario, label=stem)
    return write_animation(run, Path(folder) / f"{stem}{default_suffix()}", oracle=oracle)
