"""Where a sweep's time goes: the driver's price of one scissored pass, and the passes per state.

The planning path (:mod:`greedy_perspectives.render.renderer`) draws each view that may see an
actor as one or more scissored passes: a clear of the rectangle, a map draw where cells may
occlude, an actor draw, a read-back (the flush). :func:`pass_costs` times those pieces on the
driver itself, in a context of its own with a ``400 x 300`` unsigned-integer target like the
renderer's (so no renderer change moves them), as medians over interleaved rounds:

- ``clear_read_us``: a scissored clear of a 1-pixel rectangle and its read-back (the fixed part);
- ``pixel_ns``: what one more pixel costs in the clear and the read-back, from a ``60 x 60``
  rectangle (the size of a typical pass) against the 1-pixel one;
- ``draw_us``: one more draw call of 24 triangles (two box actors) inside the 1-pixel rectangle;
- ``fragment_ns``: one more fragment (rasterised, depth-tested, written), from one triangle
  covering the ``60 x 60`` rectangle, its draw call's price taken off.

:func:`pass_model` puts them beside a sweep's :class:`~greedy_perspectives.render.reduce.PassStats`:
the sweep splits into CPU planning (culling, numpy) and drawing (GL calls, rasterising, read-backs,
bincounts); of the drawing, ``passes * (clear_read + draw) + map_draws * draw`` is what the fixed
prices of trivial passes explain and ``pixels * pixel`` the clear and read-back of the pixels;
``rest_us_per_pass`` is what is left per pass: the fragments of actor and map faces (at
``fragment_ns`` each, several per pixel where faces lie over each other), the geometry shader, the
vertex shaders and the Python around each pass.
The shaders here are two lines each and inline: they measure the driver, not the renderer.
"""

from __future__ import annotations

import statistics
import time

import moderngl
import numpy as np

from ..render.context import create_context
from ..render.reduce import PassStats

__all__ = ["pass_costs", "pass_model", "SIZE", "BIG_SIDE"]

SIZE = (400, 300)  # px: the paper's camera at 1/10 scale, the renderer's target size
BIG_SIDE = 60  # px: the side of the "typical pass" rectangle (the paper scenarios: 2,300-5,300 px a pass)
_REPEATS = 300  # passes per timed piece

_VERT = "#version 330\nin vec3 in_pos;\nvoid main() { gl_Position = vec4(in_pos, 1.0); }\n"
_FRAG = "#version 330\nout uint out_id;\nvoid main() { out_id = 1u; }\n"


def _cover() -> np.ndarray:
    """``(3, 3) float32`` NDC vertices of one triangle covering the whole image."""
    return np.array([[-1.0, -1.0, 0.5], [3.0, -1.0, 0.5], [-1.0, 3.0, 0.5]], dtype=np.float32)


def _triangles() -> np.ndarray:
    """``(24 * 3, 3) float32`` NDC vertices: two boxes' worth of triangles across the image."""
    rng = np.random.default_rng(0)
    return rng.uniform(-0.9, 0.9, (24 * 3, 3)).astype(np.float32)


def _time_passes(ctx: moderngl.Context, fbo: moderngl.Framebuffer, vao: moderngl.VertexArray | None,
                 rect: tuple[int, int, int, int], host: np.ndarray) -> float:
    """Seconds per pass of :data:`_REPEATS` passes: clear ``rect``, draw ``vao`` if given, read ``rect``."""
    t0 = time.perf_counter()
    for _ in range(_REPEATS):
        ctx.scissor = rect
        fbo.clear(depth=1.0)
        if vao is not None:
            vao.render(moderngl.TRIANGLES)
        fbo.read_into(host, viewport=rect, components=1, dtype="u4")
    return (time.perf_counter() - t0) / _REPEATS


def pass_costs(backend: str | None = None, rounds: int = 3) -> dict:
    """``{"clear_read_us", "pixel_ns", "draw_us", "fragment_ns", "rounds", "renderer"}`` (module
    docstring), from the driver of ``backend`` (``None``: the default of ``create_context``)."""
    gl = create_context(backend)
    ctx = gl.ctx
    try:
        color = ctx.renderbuffer(SIZE, components=1, dtype="u4")
        depth = ctx.depth_renderbuffer(SIZE)
        fbo = ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
        prog = ctx.program(vertex_shader=_VERT, fragment_shader=_FRAG)
        vao = ctx.vertex_array(prog, [(ctx.buffer(_triangles().tobytes()), "3f", "in_pos")])
        cover = ctx.vertex_array(prog, [(ctx.buffer(_cover().tobytes()), "3f", "in_pos")])
        ctx.enable(moderngl.DEPTH_TEST)
        fbo.use()
        host = np.empty(SIZE[0] * SIZE[1], dtype=np.uint32)
        small, big = (10, 10, 1, 1), (100, 100, BIG_SIDE, BIG_SIDE)
        _time_passes(ctx, fbo, vao, big, host)  # warm up the shaders
        t: dict[str, list[float]] = {"small": [], "big": [], "draw": [], "cover": [], "cover_small": []}
        for _ in range(rounds):
            t["small"].append(_time_passes(ctx, fbo, None, small, host))
            t["big"].append(_time_passes(ctx, fbo, None, big, host))
            t["draw"].append(_time_passes(ctx, fbo, vao, small, host))
            t["cover"].append(_time_passes(ctx, fbo, cover, big, host))
            t["cover_small"].append(_time_passes(ctx, fbo, cover, small, host))
        med = {k: statistics.median(v) for k, v in t.items()}
        more = BIG_SIDE * BIG_SIDE - 1
        fragment = (med["cover"] - med["big"]) - (med["cover_small"] - med["small"])  # the draw's own price off
        return {"clear_read_us": round(med["small"] * 1e6, 2),
                "pixel_ns": round((med["big"] - med["small"]) / more * 1e9, 3),
                "draw_us": round((med["draw"] - med["small"]) * 1e6, 2),
                "fragment_ns": round(fragment / more * 1e9, 3), "rounds": rounds, "renderer": gl.renderer}
    finally:
        gl.release()


def pass_model(stats: PassStats, seconds: float, costs: dict) -> dict:
    """A sweep's passes beside its wall time ``seconds`` and :func:`pass_costs`'s prices: per-state
    figures, the sweep's split into CPU planning and drawing, and the share of the drawing time
    the fixed and the per-pixel prices of a trivial pass explain (module docstring)."""
    fixed = (stats.passes * (costs["clear_read_us"] + costs["draw_us"]) + stats.map_draws * costs["draw_us"]) * 1e-6
    pixel = stats.pixels * costs["pixel_ns"] * 1e-9
    views, passes, drawing = max(stats.views, 1), max(stats.passes, 1), stats.draw_seconds

    def share(x: float) -> float | None:
        return round(x / drawing, 3) if drawing > 0 else None

    return {"views": stats.views, "rasterised_share": round(stats.rasterised / views, 4),
            "passes_per_state": round(stats.passes / views, 4), "mean_pass_px": round(stats.pixels / passes, 1),
            "map_draws_per_pass": round(stats.map_draws / passes, 4), "seconds": round(seconds, 4),
            "plan_seconds": round(stats.plan_seconds, 4), "draw_seconds": round(drawing, 4),
            "draw_us_per_pass": round(drawing / passes * 1e6, 1),
            "fixed_price_share": share(fixed), "pixel_price_share": share(pixel),
            "rest_us_per_pass": round((drawing - fixed - pixel) / passes * 1e6, 1)}
