"""First-person colour images of a :class:`~.renderer.Renderer`: the GL objects only images use,
and the draw that makes one.

:class:`ImagePainter` is built by the renderer in its own context from buffers it already owns
(the map cells, the actor triangles) and registers every GL object it makes with the renderer's
``keep`` (so ``Renderer.close`` releases them); the colour framebuffers, one per image size, are
its own and go with :meth:`ImagePainter.release`. What an image shows: actors coloured per actor
(:data:`.palette.ACTOR_RGB`) with flat face shading, the map shaded by height, a ground plane under
the map and sky blue above; actors win depth ties with the map as in the counts
(``ACTOR_DEPTH_OFFSET``). Images never enter a density answer.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import moderngl
import numpy as np

from ..geometry import SceneGeometry
from .palette import ACTOR_RGB
from .programs import shader_source
from .targets import _ViewTable

__all__ = ["ImagePainter"]

SKY = (0.62, 0.78, 0.92, 1.0)  # RGBA 0..1: the clear colour above the map
GROUND = (0.62, 0.68, 0.52)  # RGB 0..1: the plane under the map (never counted: it occludes no actor)


def _triangle_normals(tris: np.ndarray) -> np.ndarray:
    """``(..., 3) float64`` unit normals of triangles ``(..., 3, 3)`` (m), by the right-hand rule."""
    n = np.cross(tris[..., 1, :] - tris[..., 0, :], tris[..., 2, :] - tris[..., 0, :])
    return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)


class ImagePainter:
    """The colour programs and vertex arrays of one renderer's scene, and its colour targets."""

    def __init__(self, ctx: moderngl.Context, geometry: SceneGeometry, cell_buf: moderngl.Buffer,
                 pos_buf: moderngl.Buffer, keep: Callable[[Any], Any]):
        geo, color = geometry, ("COLOR",)
        self.ctx = ctx
        self.map_prog = keep(ctx.program(vertex_shader=shader_source("map.vert"),
                                         geometry_shader=shader_source("map.geom", color),
                                         fragment_shader=shader_source("color.frag")))
        self.actor_prog = keep(ctx.program(vertex_shader=shader_source("actor.vert", color),
                                           fragment_shader=shader_source("color.frag")))
        for prog in (self.map_prog, self.actor_prog):
            _ViewTable.attach(prog)  # the renderer binds view 0's row there
        self.map_prog["grid"].value = geo.grid_size
        self.map_prog["max_height"].value = float(max(geo.height_map.max(), 1e-6))
        self.map_prog["cull"].value = 0
        self.map_vao = keep(ctx.vertex_array(self.map_prog, [(cell_buf, "3f", "in_cell")]))
        tris = geo.actor_triangles  # (T, n_tri, 3, 3) m
        face_color = ACTOR_RGB[geo.face_actor % len(ACTOR_RGB)]
        col = np.repeat(face_color[geo.triangle_face], 3, axis=0).astype("f4")
        col_buf = keep(ctx.buffer(np.tile(col, (geo.horizon, 1)).tobytes()))
        nrm = np.repeat(_triangle_normals(tris.astype(np.float64)), 3, axis=1).astype("f4")
        nrm_buf = keep(ctx.buffer(np.ascontiguousarray(nrm).tobytes()))
        self.actor_vao = keep(ctx.vertex_array(
            self.actor_prog, [(pos_buf, "3f", "in_pos"), (col_buf, "3f", "in_color"), (nrm_buf, "3f", "in_normal")]))
        gx, gy = geo.height_map.shape[0] * geo.grid_size, geo.height_map.shape[1] * geo.grid_size
        ground = np.array([[0, 0, 0], [gx, 0, 0], [gx, gy, 0], [0, 0, 0], [gx, gy, 0], [0, gy, 0]], dtype="f4")
        g_pos = keep(ctx.buffer(ground.tobytes()))
        g_col = keep(ctx.buffer(np.tile(np.array(GROUND, "f4"), (6, 1)).tobytes()))
        g_nrm = keep(ctx.buffer(np.tile(np.array([0.0, 0.0, 1.0], "f4"), (6, 1)).tobytes()))
        self.ground_vao = keep(ctx.vertex_array(
            self.actor_prog, [(g_pos, "3f", "in_pos"), (g_col, "3f", "in_color"), (g_nrm, "3f", "in_normal")]))
        self.n_cells = len(geo.cells)
        self.n_actor_vertices = tris.shape[1] * 3
        self._targets: dict[tuple[int, int], tuple[moderngl.Framebuffer, tuple[Any, ...]]] = {}

    def _target(self, size: tuple[int, int]) -> moderngl.Framebuffer:
        entry = self._targets.get(size)
        if entry is None:
            tex = self.ctx.texture(size, 4)
            depth = self.ctx.depth_renderbuffer(size)
            entry = self._targets[size] = (self.ctx.framebuffer(color_attachments=[tex], depth_attachment=depth),
                                           (tex, depth))
        return entry[0]

    def paint(self, t: int, size: tuple[int, int], depth_offset: tuple[float, float]) -> np.ndarray:
        """``(height, width, 3) uint8`` image of view 0 of the renderer's uploaded view table at
        step ``t``, ``size = (width, height)`` px, top row first; actor triangles drawn with the
        polygon offset ``depth_offset`` (the renderer's depth-tie rule)."""
        fbo = self._target(size)
        fbo.use()
        fbo.clear(*SKY, depth=1.0)
        self.ground_vao.render(moderngl.TRIANGLES)
        if self.n_cells:
            self.map_vao.render(moderngl.POINTS, vertices=self.n_cells)
        self.ctx.enable(moderngl.CULL_FACE)
        self.ctx.polygon_offset = depth_offset
        self.actor_vao.render(moderngl.TRIANGLES, vertices=self.n_actor_vertices, first=t * self.n_actor_vertices)
        self.ctx.polygon_offset = (0.0, 0.0)
        self.ctx.disable(moderngl.CULL_FACE)
        data = np.frombuffer(fbo.read(components=3), dtype=np.uint8).reshape(size[1], size[0], 3)
        return data[::-1].copy()

    def release(self) -> None:
        """Release the colour framebuffers (the rest is the renderer's, through ``keep``); idempotent."""
        for fbo, objs in self._targets.values():
            fbo.release()
            for o in objs:
                o.release()
        self._targets.clear()
