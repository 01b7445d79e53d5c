"""The GL objects a :class:`~.renderer.Renderer` draws into, each owned and released by it
(``Renderer._keep`` / ``close``): :class:`_Target`, an unsigned-integer ID framebuffer of one
size with its depth buffer and a host array to read into, and :class:`_ViewTable`, the per-view
shader inputs of a batch as one float texture.
"""

from __future__ import annotations

import moderngl
import numpy as np

__all__: list[str] = []

_HOST_DTYPES = {"u1": np.uint8, "u2": np.uint16, "u4": np.uint32}


class _Target:
    """An ID framebuffer of one size, and a host buffer to read rectangles into."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int], dtype: str, texture: bool):
        self.size = size
        self.dtype = dtype
        self.color: moderngl.Texture | moderngl.Renderbuffer
        if texture:
            self.color = ctx.texture(size, 1, dtype=dtype)
        else:
            self.color = ctx.renderbuffer(size, components=1, dtype=dtype)
        self.depth = ctx.depth_renderbuffer(size)
        self.fbo = ctx.framebuffer(color_attachments=[self.color], depth_attachment=self.depth)
        self.host = np.empty(size[0] * size[1], dtype=_HOST_DTYPES[dtype])

    def release(self) -> None:
        for obj in (self.fbo, self.color, self.depth):
            obj.release()


class _ViewTable:
    """Per-view shader inputs as one RGBA32F texture, one row of 7 texels per view.

    Texels 0-3: the clip-from-world matrix columns; 4: the scissor rectangle in NDC
    (x0, y0, x1, y1); 5: the eye position and ``max_w``; 6: the view's ID base (its row times
    ``n_faces + 1``, exact in float32 below 2**24) and the near plane's reach (see
    :func:`~.culling.near_reach`). One upload per batch; each draw then sets a single integer uniform, and
    the ID image of every view holds ``base + face + 1``.
    """

    ROWS = 4096

    def __init__(self, ctx: moderngl.Context):
        self.texture = ctx.texture((7, self.ROWS), 4, dtype="f4")
        self.texture.filter = (moderngl.NEAREST, moderngl.NEAREST)

    def upload(self, mvp: np.ndarray, rect_ndc: np.ndarray, eyes: np.ndarray, max_w: np.ndarray,
               id_stride: int = 0, near_reach: float = 0.0) -> None:
        n = len(mvp)
        data = np.zeros((n, 7, 4), dtype=np.float32)
        data[:, 0:4, :] = np.transpose(mvp, (0, 2, 1))  # columns
        data[:, 4, :] = rect_ndc
        data[:, 5, :3] = eyes
        data[:, 5, 3] = max_w
        data[:, 6, 0] = np.arange(n) * id_stride
        data[:, 6, 1] = near_reach
        self.texture.write(data.tobytes(), viewport=(0, 0, 7, n))

    def release(self) -> None:
        self.texture.release()
