"""The planning path's two reductions: per-(view, face) pixel counts from a batch's scissored passes.

A batch's passes are ``units``: ``(k, rect)`` with view index ``k`` and ``rect = (x, y, w, h)`` px
in the bound ID target; ``draw(i)`` clears the rectangle of unit ``i`` and draws its view into it. The
ID of a pixel is the view's base plus face + 1 (``_ViewTable``), so a whole batch reduces at once.
Both return ``(n_views, n_faces + 1) int64`` counts, column 0 the pixels no face covers, and give
the same numbers (tests/test_renderer.py):

- :class:`Readback` (``reduction="readback"``, the default: fastest on llvmpipe) reads each
  rectangle into one host buffer and counts it with one ``np.bincount`` per :data:`HOST_PIXELS`;
- :func:`reduce_compute` (``reduction="compute"``, OpenGL 4.3) adds each rectangle into a storage
  buffer with a compute shader and reads it once.

:class:`PassStats` counts what the passes cost (``Renderer.stats``): on llvmpipe a pass has a
fixed price of its own (a scissored clear, one or two draws, a flush at its read-back) beside
its pixels, so passes per state explain a scenario's sweep rate (``bench render``'s ``passes``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import moderngl
import numpy as np

__all__ = ["HOST_PIXELS", "PassStats", "Readback", "reduce_compute"]

HOST_PIXELS = 1 << 22  # pixels: the read-back buffer (4 Mpx, 16 MB) before a bincount flush

Rect = tuple[int, int, int, int]  # x, y, width, height px
Unit = tuple[int, Rect]  # (view, rect)
Draw = Callable[[int], None]  # draw(i): clear unit i's rect and draw its view's pass into it


@dataclass
class PassStats:
    """Counters of the planning path's work since the renderer was made (or :meth:`reset`)."""

    views: int = 0  # views that reached the planning path (a camera inside an obstacle does not)
    rasterised: int = 0  # views that got at least one scissored pass (the others were culled)
    passes: int = 0  # scissored passes: each a clear, a map draw where cells may occlude, an actor draw, a read
    map_draws: int = 0  # passes that drew map cells
    pixels: int = 0  # pixels inside the passes' rectangles
    plan_seconds: float = 0.0  # CPU culling and pass planning (numpy), before the first GL draw
    draw_seconds: float = 0.0  # the passes: GL calls, the driver's rasterising, read-backs, bincounts

    def add(self, views: int, rasterised: int, units: Sequence[Unit], map_draws: int, plan_seconds: float,
            draw_seconds: float) -> None:
        """Count one batch: ``views`` asked, ``rasterised`` drawn in the passes ``units``."""
        self.views += views
        self.rasterised += rasterised
        self.passes += len(units)
        self.map_draws += map_draws
        self.pixels += sum(r[2] * r[3] for _, r in units)
        self.plan_seconds += plan_seconds
        self.draw_seconds += draw_seconds

    def reset(self) -> None:
        """Zero every counter."""
        for name, value in asdict(self).items():
            setattr(self, name, type(value)())


class Readback:
    """The read-back reduction, with its host buffer kept between batches (grown when a rectangle
    is bigger than :data:`HOST_PIXELS`)."""

    def __init__(self) -> None:
        self.host = np.empty(0, dtype=np.uint32)

    def __call__(self, fbo: moderngl.Framebuffer, n_views: int, nf1: int, units: Sequence[Unit],
                 draw: Draw) -> np.ndarray:
        total = np.zeros(n_views * nf1, dtype=np.int64)
        biggest = max(r[2] * r[3] for _, r in units)
        if len(self.host) < biggest:
            self.host = np.empty(max(HOST_PIXELS, biggest), dtype=np.uint32)
        host, fill = self.host, 0
        for i, (_, rect) in enumerate(units):
            area = rect[2] * rect[3]
            if fill + area > len(host):
                total += np.bincount(host[:fill], minlength=n_views * nf1)
                fill = 0
            draw(i)
            fbo.read_into(host, viewport=rect, components=1, dtype="u4", write_offset=fill * 4)
            fill += area
        if fill:
            total += np.bincount(host[:fill], minlength=n_views * nf1)
        return total.reshape(n_views, nf1)


def reduce_compute(ctx: moderngl.Context, prog: moderngl.ComputeShader, color: moderngl.Texture, n_views: int,
                   nf1: int, units: Sequence[Unit], draw: Draw) -> np.ndarray:
    """The compute-shader reduction over the ID texture ``color`` (``shaders/count.comp``)."""
    ssbo = ctx.buffer(reserve=n_views * nf1 * 4)
    try:
        ssbo.clear()
        color.bind_to_image(0, read=True, write=False)
        ssbo.bind_to_storage_buffer(1)
        for i, (_, rect) in enumerate(units):
            draw(i)
            prog["rect"].value = rect
            prog.run(group_x=math.ceil(rect[2] / 16), group_y=math.ceil(rect[3] / 16))
            ctx.memory_barrier()
        ctx.finish()
        return np.frombuffer(ssbo.read(), dtype=np.uint32).reshape(n_views, nf1).astype(np.int64)
    finally:
        ssbo.release()
