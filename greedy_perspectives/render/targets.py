"""The GL objects a :class:`~.renderer.Renderer` draws into, each owned and released by it
(``Renderer._keep`` / ``close``): :class:`_Target`, an unsigned-integer ID framebuffer of one
size with its depth buffer and a host array to read into, and :class:`_ViewTable`, the per-view
shader inputs of a batch as one uniform buffer.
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
    """Per-view shader inputs of a batch as one uniform buffer, one ``View`` block (std140, 7 vec4,
    112 bytes) per view, a draw binding its view's row (:meth:`use`).

    vec4 0-3: the clip-from-world matrix columns; 4: the scissor rectangle in NDC
    (x0, y0, x1, y1); 5: the eye position and ``max_w``; 6: the view's ID base (its row times
    ``n_faces + 1``, exact in float32 below 2**24) and the near plane's reach (see
    :func:`~.culling.near_reach`). One upload per batch; each pass then binds one row, and
    the ID image of every view holds ``base + face + 1``.
    """

    ROWS = 4096
    BINDING = 0  # the uniform-block binding point of ``View`` in every program that reads it
    BLOCK = 7 * 16  # bytes of one ``View`` block (std140: 7 vec4)

    def __init__(self, ctx: moderngl.Context):
        self.stride = self.row_stride(int(ctx.info.get("GL_UNIFORM_BUFFER_OFFSET_ALIGNMENT") or 256))
        self.buffer = ctx.buffer(reserve=self.ROWS * self.stride)

    @staticmethod
    def row_stride(alignment: int) -> int:
        """Bytes from one row to the next: :data:`BLOCK` rounded up to the driver's
        ``GL_UNIFORM_BUFFER_OFFSET_ALIGNMENT`` (bytes; 16 on llvmpipe, 256 on many GPUs), as every
        offset :meth:`use` binds must be a multiple of it."""
        return -(-_ViewTable.BLOCK // alignment) * alignment

    @staticmethod
    def attach(prog: moderngl.Program) -> None:
        """Point ``prog``'s ``View`` block at :data:`BINDING` (the row :meth:`use` bound last)."""
        block = prog["View"]
        assert isinstance(block, moderngl.UniformBlock), "the program's View must be a uniform block"
        block.binding = _ViewTable.BINDING

    def upload(self, mvp: np.ndarray, rect_ndc: np.ndarray, eyes: np.ndarray, max_w: np.ndarray,
               id_stride: int = 0, near_reach: float = 0.0) -> None:
        n = len(mvp)
        data = np.zeros((n, self.stride // 16, 4), dtype=np.float32)
        data[:, 0:4, :] = np.transpose(mvp, (0, 2, 1))  # columns
        data[:, 4, :] = rect_ndc
        data[:, 5, :3] = eyes
        data[:, 5, 3] = max_w
        data[:, 6, 0] = np.arange(n) * id_stride
        data[:, 6, 1] = near_reach
        self.buffer.write(data.tobytes())

    def use(self, row: int) -> None:
        """Bind view ``row`` of the last upload as the ``View`` block of the next draws."""
        self.buffer.bind_to_uniform_block(self.BINDING, offset=row * self.stride, size=self.BLOCK)

    def release(self) -> None:
        self.buffer.release()
