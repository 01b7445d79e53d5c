"""Shared figure plumbing: the headless Agg backend, atomic PNG saving, animation frames, panel
grids and styles.

Importing this module selects matplotlib's Agg backend (no display needed). Colours come from
:mod:`greedy_perspectives.render.palette`, the renderer's palette, so an actor has the same colour
on a map as in the rendered views beside it.
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..files import write_bytes_atomic  # noqa: E402
from ..render.palette import ACTOR_HEX, ROBOT_HEX, actor_hex  # noqa: E402

__all__ = ["ACTOR_COLORS", "ROBOT_COLORS", "PLANNER_STYLE", "Color", "save", "write_frames", "robot_color",
           "actor_color", "panel_grid", "not_run", "label"]

#: A matplotlib colour: ``"#rrggbb"`` or an RGBA tuple in 0..1.
Color = str | tuple[float, float, float, float]

#: ``"#rrggbb"`` of actors 0, 1, ... (:data:`~greedy_perspectives.render.palette.ACTOR_HEX`).
ACTOR_COLORS: list[str] = list(ACTOR_HEX)
#: ``"#rrggbb"`` of robots 0, 1, ... (:data:`~greedy_perspectives.render.palette.ROBOT_HEX`).
ROBOT_COLORS: list[str] = list(ROBOT_HEX)

#: Colour and label of each planner in the result figures.
PLANNER_STYLE: dict[str, tuple[str, str]] = {
    "formation": ("#7f7f7f", "Formation"),
    "nocol": ("#1f77b4", "Seq. w/o inter-robot"),
    "sequential": ("#d62728", "Sequential"),
    "round-robin": ("#2ca02c", "Round robin"),
}


def save(fig: Figure, path: str | os.PathLike, dpi: int = 130) -> Path:
    """Save ``fig`` as PNG at ``dpi`` (tight bounding box) atomically, close it; returns ``path``."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    write_bytes_atomic(path, buf.getvalue())
    return Path(path)


def write_frames(fig: Figure, draw: Callable[[int], object], frames: int, writer: Any,
                 path: str | os.PathLike, dpi: int) -> None:
    """Draw frames ``0 .. frames - 1`` of ``fig`` with ``draw(t)`` and hand each to ``writer`` (a
    matplotlib ``PillowWriter`` or ``FFMpegWriter``), which writes ``path`` at ``dpi``.

    The same frames as ``FuncAnimation(fig, draw, frames).save(path, writer, dpi)``, in half the
    time: under Agg, ``FuncAnimation`` draws the whole figure once after each frame
    (``draw_idle`` draws at once) and the writer draws it again to grab it; here only the writer
    draws (and no extra frame 0 is drawn first)."""
    with matplotlib.rc_context({"savefig.bbox": None}), writer.saving(fig, os.fspath(path), dpi):
        for t in range(frames):
            draw(t)
            writer.grab_frame()


def actor_color(actor: int) -> str:
    """``"#rrggbb"`` of actor index ``actor`` (the palette, cycled)."""
    return actor_hex(actor)


def robot_color(i: int, n: int) -> Color:
    """Colour of robot ``i`` of ``n``: :data:`ROBOT_COLORS`, or tab20 (RGBA) for larger teams."""
    if n <= len(ROBOT_COLORS):
        return ROBOT_COLORS[i % len(ROBOT_COLORS)]
    return plt.get_cmap("tab20")(i % 20)


def panel_grid(n: int, w: float, h: float, ncols: int = 3) -> tuple[Figure, list[Axes], Axes | None]:
    """A figure with ``n`` panels of ``w`` x ``h`` inches on a grid of ``ncols`` columns; returns
    ``(fig, panels, spare)`` where ``spare`` is the first unused axis (hidden, for a legend) or None."""
    n = max(1, n)
    ncols = min(ncols, n if n > 1 else 1)
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(w * ncols, h * nrows), squeeze=False)
    flat = list(axes.flat)
    for a in flat[n:]:
        a.axis("off")
    return fig, flat[:n], (flat[n] if len(flat) > n else None)


def not_run(ax: Axes, text: str = "not run") -> None:
    """Grey ``text`` in the middle of an empty panel."""
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=11, color="#888888")


def label(name: str) -> str:
    """A scenario's name as a title: ``split`` -> ``Split``."""
    return name.capitalize()
