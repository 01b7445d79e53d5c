"""The occlusion-aware face-pixel counter (paper section "Evaluation of View Reward").

One :class:`Renderer` owns one OpenGL context and every GL object made in it; use it as a
context manager (or call :meth:`Renderer.close`). It draws the height map as one point per cell
extruded by a geometry shader (``shaders/map.geom``) and the actors as triangles carrying their
face ID, into an unsigned-integer target with a depth buffer, and returns per-face pixel counts.

Two paths give identical counts (``tests/test_renderer.py`` checks it on every paper scenario):

- ``reference``: one full-frame draw of everything per view, the whole ID image read back and
  counted with ``np.bincount``; the plain method, kept as the ground truth and the benchmark's
  "naive" baseline.
- the planning path: views that cannot see an actor are culled on the CPU
  (:mod:`.culling`); the others are drawn inside scissor rectangles around the actors'
  projection. Each such pass draws only the map cells that may reach its scissor in front of the
  actors (tested on the CPU, so a pass with none makes no map draw) and the run of actors whose
  rectangles meet it; the geometry shader skips boxes outside the view's rectangle or behind the
  actors and box faces turned away from the eye. Only the rectangle is reduced, either by reading it
  back and counting with numpy (``reduction="readback"``, the default: fastest on llvmpipe) or by
  a compute shader adding into a storage buffer (``reduction="compute"``); both are :mod:`.reduce`.

First-person colour images (:meth:`Renderer.image`) are drawn by :mod:`.images` in the same context.

Depth ties (the stated rule): **an actor face wins a depth tie against the map.** Where an actor
face and a map face are coplanar (Large: 2.5 m cells that 2.5 m actors overlap at t = 3 and 4,
their tops at one height), plain depth testing would give each pixel to whichever surface's
interpolated depth rounds lower, so the counts would depend on triangle order and on which map
cells a pass draws. Actor triangles are therefore drawn with the polygon offset
:data:`ACTOR_DEPTH_OFFSET` (``glPolygonOffset(0, -8)``: 8 steps of the depth buffer's resolution
towards the eye), in both paths and in :meth:`Renderer.image`. That moves the actor forward by far
less than a millimetre at the paper's distances, so only ties (and rounding-level near-ties)
change hands; a map face genuinely in front (1 cm is plenty) still hides the actor.
"""

from __future__ import annotations

import time
from dataclasses import replace

import moderngl
import numpy as np

from ..camera import mvp_matrices
from ..geometry import SceneGeometry
from ..scenario import Camera
from .context import GLContext, create_context
from .culling import cull_views, near_reach, occluder_boxes, scissor_units, shown_actors
from .draws import actor_ranges, pass_cells, rect_ndc, unit_arrays
from .images import ImagePainter
from .palette import ACTOR_RGB
from .programs import SHADER_FILES, shader_digest, shader_source
from .reduce import PassStats, Readback, reduce_compute
from .targets import _Target, _ViewTable

__all__ = ["Renderer", "shader_source", "shader_digest", "SHADER_FILES", "REDUCTIONS", "ACTOR_COLORS",
           "ACTOR_DEPTH_OFFSET"]

REDUCTIONS = ("readback", "compute")

#: ``glPolygonOffset(factor, units)`` of actor triangles: an actor face wins a depth tie (module
#: doc). A constant 8 depth-buffer steps (``units``), no slope term (``factor`` 0): a slope term
#: grows without bound on faces seen edge-on and moved whole silhouettes (Split's formation by
#: 0.05 %); 2 steps left 3 of 200 oblique coplanar views of tests/test_renderer.py unresolved, 8 none.
ACTOR_DEPTH_OFFSET = (0.0, -8.0)

#: Colours of actors 0, 1, 2, ... in rendered images (RGB in 0..1; the one palette,
#: :data:`.palette.ACTOR_RGB`); map shades are grey.
ACTOR_COLORS = ACTOR_RGB


def _current(method):
    """Run ``method`` with the renderer's own GL context current (several renderers may live in
    one process; GL calls otherwise go to whichever context was made current last)."""
    import functools

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        if self._gl is None:
            raise RuntimeError("the renderer is closed")
        with self.ctx:
            return method(self, *args, **kwargs)

    return wrapper


class Renderer:
    """Counts the pixels of every actor face seen from camera poses; owns its GL context.

    ``geometry``: what to draw. ``backend``: ``egl``, ``osmesa``, ``glfw`` or ``None`` (auto).
    ``reduction``: ``readback`` or ``compute`` for the planning path. ``occlusion_test``: skip
    views whose actors are all hidden behind one map box (an exact CPU pre-test).
    """

    def __init__(self, geometry: SceneGeometry, backend: str | None = None, reduction: str = "readback",
                 occlusion_test: bool = True):
        if reduction not in REDUCTIONS:
            raise ValueError(f"reduction must be one of {REDUCTIONS}, got {reduction!r}")
        self.geometry = geometry
        self.reduction = reduction
        self.occlusion_test = occlusion_test
        self._objects: list = []
        self._targets: dict[tuple[int, int], _Target] = {}
        self._readback = Readback()
        self.stats = PassStats()  # what the planning path drew (reduce.PassStats)
        self._gl: GLContext | None = create_context(backend)
        self.ctx = self._gl.ctx
        try:
            self._setup(self.ctx)
        except BaseException:
            self.close()
            raise

    # -- set-up ---------------------------------------------------------------------------------

    def _keep(self, obj):
        self._objects.append(obj)
        return obj

    def _setup(self, ctx: moderngl.Context) -> None:
        geo = self.geometry
        self.n_faces = geo.n_faces
        # IDs are view base + face + 1 over a whole batch (see _ViewTable): 32-bit
        self._id_dtype = "u4"
        src = {n: shader_source(n) for n in SHADER_FILES if n != "count.comp"}
        self.map_prog = self._keep(ctx.program(vertex_shader=src["map.vert"], geometry_shader=src["map.geom"],
                                               fragment_shader=src["id.frag"]))
        self.actor_prog = self._keep(ctx.program(vertex_shader=src["actor.vert"], fragment_shader=src["id.frag"]))
        self.table = _ViewTable(ctx)
        for prog in (self.map_prog, self.actor_prog):
            self.table.attach(prog)
        self.map_prog["grid"].value = geo.grid_size

        self.n_cells = len(geo.cells)
        cells = geo.cells if self.n_cells else np.zeros((1, 3), np.float32)
        cell_buf = self._keep(ctx.buffer(np.ascontiguousarray(cells, dtype="f4").tobytes()))
        self.map_vao = self._keep(ctx.vertex_array(self.map_prog, [(cell_buf, "3f", "in_cell")]))
        # the planning path draws, per eye position, only the cells that may occlude an actor
        self._cell_index = self._keep(ctx.buffer(reserve=4 * max(self.n_cells, 1)))
        self.map_subset_vao = self._keep(ctx.vertex_array(self.map_prog, [(cell_buf, "3f", "in_cell")],
                                                          index_buffer=self._cell_index, index_element_size=4))
        self.occluders = occluder_boxes(geo.height_map, geo.grid_size)
        corners_xy = geo.actor_corners[..., :2]  # (T, A, 8, 2)
        self._actor_centres = corners_xy.mean(axis=2)  # (T, A, 2)
        self._actor_radii = np.linalg.norm(corners_xy - self._actor_centres[:, :, None], axis=-1).max(axis=2)

        tris = geo.actor_triangles  # (T, n_tri, 3, 3)
        self.n_actor_vertices = tris.shape[1] * 3
        # actor a's triangles are rows start[a] / 3 .. start[a + 1] / 3 of a step (actor by actor)
        tri_actor = geo.face_actor[geo.triangle_face]
        assert (np.diff(tri_actor) >= 0).all(), "actor triangles must be laid out actor by actor"
        self._actor_vertex_start = 3 * np.searchsorted(tri_actor, np.arange(geo.n_actors + 1))  # (A + 1,)
        pos = self._keep(ctx.buffer(np.ascontiguousarray(tris, dtype="f4").tobytes()))
        ids = np.repeat(geo.triangle_face + 1, 3).astype("u4")
        id_buf = self._keep(ctx.buffer(np.tile(ids, geo.horizon).tobytes()))
        self.actor_vao = self._keep(ctx.vertex_array(self.actor_prog, [(pos, "3f", "in_pos"), (id_buf, "u", "in_id")]))
        self.images = ImagePainter(ctx, geo, cell_buf, pos, self._keep)  # first-person colour views only

        self._count_prog = None
        if self.reduction == "compute":
            if ctx.version_code < 430:
                raise RuntimeError(f"reduction='compute' needs OpenGL 4.3, this context has {ctx.version_code}")
            self._count_prog = self._keep(ctx.compute_shader(shader_source("count.comp")))
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)

    def _target(self, size: tuple[int, int]) -> _Target:
        t = self._targets.get(size)
        if t is None:
            t = _Target(self.ctx, size, self._id_dtype, texture=self.reduction == "compute")
            self._targets[size] = t
        return t

    # -- lifetime -------------------------------------------------------------------------------

    def close(self) -> None:
        """Release every GL object and the context (idempotent)."""
        if self._gl is None:
            return
        self.ctx.__enter__()  # release this context's objects, not whichever context is current
        for t in self._targets.values():
            t.release()
        self._targets.clear()
        if hasattr(self, "images"):
            self.images.release()
        if hasattr(self, "table"):
            self.table.release()
        for obj in reversed(self._objects):
            obj.release()
        self._objects.clear()
        gl, self._gl = self._gl, None
        gl.release()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def backend(self) -> str:
        return self._gl.backend if self._gl else "closed"

    @property
    def info(self) -> dict:
        return {"backend": self.backend, "renderer": self.ctx.info.get("GL_RENDERER"),
                "version": self.ctx.info.get("GL_VERSION")}

    # -- counting -------------------------------------------------------------------------------

    def _check(self, poses: np.ndarray, t: int) -> np.ndarray:
        if self._gl is None:
            raise RuntimeError("the renderer is closed")
        poses = np.asarray(poses, dtype=np.float64)
        if poses.ndim != 2 or poses.shape[1] != 4:
            raise ValueError(f"poses must be (n, 4) x, y, z, yaw; got shape {poses.shape}")
        if not np.isfinite(poses).all():
            raise ValueError("poses must be finite")
        if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, np.integer)):
            raise ValueError(f"time step must be an integer, got {t!r}")
        if not 0 <= t < self.geometry.horizon:
            raise ValueError(f"time step {t} out of range 0..{self.geometry.horizon - 1}")
        return poses

    @_current
    def counts(self, camera: Camera, poses: np.ndarray, t: int, reference: bool = False,
               inside: str = "blind") -> np.ndarray:
        """``(n, n_faces) int64`` pixels of each face at render resolution, for poses ``(n, 4)`` at step ``t``.

        ``reference=True`` uses the plain full-frame path (same answer, much slower). ``inside``:
        ``blind`` (default): a camera inside an obstacle sees nothing, answered without drawing;
        ``near-clip``: it sees what a plain render shows, where the near plane cuts a window into
        the obstacle's faces (the authors' renderer).
        """
        if inside not in ("blind", "near-clip"):
            raise ValueError(f"inside must be 'blind' or 'near-clip', got {inside!r}")
        poses = self._check(poses, t)
        out = np.zeros((len(poses), self.n_faces), dtype=np.int64)
        blind = self.inside_obstacle(poses) if inside == "blind" else np.zeros(len(poses), dtype=bool)
        live = np.flatnonzero(~blind)
        if not len(live):
            return out
        mvp = mvp_matrices(camera, poses[live])
        step = _ViewTable.ROWS
        for s in range(0, len(live), step):
            part = slice(s, s + step)
            rows = live[part]
            if reference:
                out[rows] = self._counts_reference(camera, mvp[part], poses[rows], t)
            else:
                out[rows] = self._counts_fast(camera, mvp[part], poses[rows], t)
        return out

    @_current
    def counts_posed(self, camera: Camera, poses: np.ndarray, actor_triangles: np.ndarray,
                     actor_corners: np.ndarray, inside: str = "blind") -> np.ndarray:
        """:meth:`counts` with the actors drawn at other places than their stored trajectory:
        ``actor_triangles (n_tri, 3, 3) float32`` and ``actor_corners (n_actors, 8, 3) float64``
        laid out as one step of the geometry (:func:`~greedy_perspectives.geometry.place_actors`).
        Same paths, culling and answer as :meth:`counts` at a step whose actors stand there.

        It draws from a one-step actor buffer of its own and gives :meth:`counts` a one-step view
        of the actors for the call (restored afterwards), so nothing of the per-step path changes.
        """
        tris = np.ascontiguousarray(actor_triangles, dtype="f4")
        corners = np.asarray(actor_corners, dtype=np.float64)
        geo = self.geometry
        if tris.shape != geo.actor_triangles.shape[1:] or corners.shape != geo.actor_corners.shape[1:]:
            raise ValueError(f"actor_triangles must be {geo.actor_triangles.shape[1:]} and actor_corners "
                             f"{geo.actor_corners.shape[1:]}; got {tris.shape} and {corners.shape}")
        if getattr(self, "_posed_vao", None) is None:
            self._posed_pos = self._keep(self.ctx.buffer(reserve=tris.nbytes))
            ids = self._keep(self.ctx.buffer(np.repeat(geo.triangle_face + 1, 3).astype("u4").tobytes()))
            self._posed_vao = self._keep(self.ctx.vertex_array(
                self.actor_prog, [(self._posed_pos, "3f", "in_pos"), (ids, "u", "in_id")]))
        self._posed_pos.write(tris.tobytes())
        xy = corners[None, :, :, :2]
        centres = xy.mean(axis=2)  # (1, A, 2), as in _setup
        radii = np.linalg.norm(xy - centres[:, :, None], axis=-1).max(axis=2)
        saved = (self.geometry, self.actor_vao, self._actor_centres, self._actor_radii)
        self.geometry = replace(geo, actor_corners=corners[None], horizon=1)
        self.actor_vao, self._actor_centres, self._actor_radii = self._posed_vao, centres, radii
        try:
            return Renderer.counts.__wrapped__(self, camera, poses, 0, inside=inside)
        finally:
            self.geometry, self.actor_vao, self._actor_centres, self._actor_radii = saved

    def inside_obstacle(self, poses: np.ndarray) -> np.ndarray:
        """``(n,) bool``: the camera position lies inside a map box (0 < z < the cell's height)."""
        hm = self.geometry.height_map
        ij = np.floor(poses[:, :2] / self.geometry.grid_size).astype(np.int64)
        on = (ij[:, 0] >= 0) & (ij[:, 0] < hm.shape[0]) & (ij[:, 1] >= 0) & (ij[:, 1] < hm.shape[1])
        h = np.zeros(len(poses))
        h[on] = hm[ij[on, 0], ij[on, 1]]
        return on & (poses[:, 2] > 0) & (poses[:, 2] < h)

    def _draw_actors(self, t: int, first: int = 0, vertices: int | None = None) -> None:
        # Actor meshes are closed and wound counter-clockwise from outside: culling their back
        # faces keeps a face turned away (the bottom, say) from winning a depth tie on a
        # silhouette edge. The map is never culled (a camera by a wall must not see through it).
        # The polygon offset makes an actor face win a depth tie against a coplanar map face.
        # ``first``, ``vertices``: a range of step t's actor vertices (default: every actor).
        self.ctx.enable(moderngl.CULL_FACE)
        self.ctx.polygon_offset = ACTOR_DEPTH_OFFSET
        self.actor_vao.render(moderngl.TRIANGLES, vertices=self.n_actor_vertices if vertices is None else vertices,
                              first=t * self.n_actor_vertices + first)
        self.ctx.polygon_offset = (0.0, 0.0)
        self.ctx.disable(moderngl.CULL_FACE)

    def _counts_reference(self, camera: Camera, mvp: np.ndarray, poses: np.ndarray, t: int) -> np.ndarray:
        n = len(poses)
        target = self._target(camera.render_size)
        out = np.zeros((n, self.n_faces), dtype=np.int64)
        full = np.tile([-1.0, -1.0, 1.0, 1.0], (n, 1))
        self.table.upload(mvp, full, poses[:, :3], np.zeros(n))
        self.map_prog["cull"].value = 0
        target.fbo.use()
        self.ctx.scissor = None
        for k in range(n):
            self.table.use(k)
            target.fbo.clear(depth=1.0)
            if self.n_cells:
                self.map_vao.render(moderngl.POINTS, vertices=self.n_cells)
            self._draw_actors(t)
            target.fbo.read_into(target.host, components=1, dtype=target.dtype)
            out[k] = np.bincount(target.host, minlength=self.n_faces + 1)[1:]
        return out

    def _counts_fast(self, camera: Camera, mvp: np.ndarray, poses: np.ndarray, t: int) -> np.ndarray:
        started = time.perf_counter()
        size = camera.render_size
        out = np.zeros((len(poses), self.n_faces), dtype=np.int64)
        corners = self.geometry.actor_corners[t]
        cull = cull_views(mvp, corners, size, camera.near)
        boxes = self.occluders if self.occlusion_test else self.occluders[:0]
        reach = near_reach(camera)
        shown = shown_actors(cull, poses[:, :3], corners, boxes, reach)  # (n, A)
        idx = np.flatnonzero(shown.any(axis=1))
        if not len(idx):
            self.stats.add(len(poses), 0, (), 0, time.perf_counter() - started, 0.0)
            return out
        target = self._target(size)
        eyes = poses[idx, :3]
        # the geometry shader culls against the union over frustum-visible actors, hidden ones included
        self.table.upload(mvp[idx], rect_ndc(cull.rects[idx], size), eyes, cull.max_w[idx],
                          id_stride=self.n_faces + 1, near_reach=reach)
        self.map_prog["cull"].value = 1

        # Scissored passes: per view, disjoint rectangles covering its shown actors (only those
        # pixels can count; hidden actors' pixels are provably zero).
        units = scissor_units(cull.actor_rects[idx], shown[idx])
        ks, scissors = unit_arrays(units)
        actors = actor_ranges(self._actor_vertex_start, ks, scissors, cull.actor_visible[idx], cull.actor_rects[idx])
        cells = self._map_cells(ks, scissors, mvp[idx], cull.max_w[idx], eyes, t, size)
        drawing = time.perf_counter()
        target.fbo.use()

        def draw(i: int) -> None:
            self._draw_view(target, units[i], cells[i], actors[i], t)

        if self.reduction == "compute":
            assert isinstance(target.color, moderngl.Texture) and self._count_prog is not None
            counts = reduce_compute(self.ctx, self._count_prog, target.color, len(idx), self.n_faces + 1, units, draw)
        else:
            counts = self._readback(target.fbo, len(idx), self.n_faces + 1, units, draw)
        self.ctx.scissor = None
        out[idx] = counts[:, 1:]
        map_draws = int(np.count_nonzero(cells[:, 1]))
        self.stats.add(len(poses), len(idx), units, map_draws, drawing - started, time.perf_counter() - drawing)
        return out

    def _map_cells(self, ks: np.ndarray, scissors: np.ndarray, mvp: np.ndarray, max_w: np.ndarray,
                   eyes: np.ndarray, t: int, size: tuple[int, int]) -> np.ndarray:
        """:func:`~.draws.pass_cells` of the passes at step ``t``, their cell indices written to
        the index buffer the map subset is drawn from: ``(u, 2)`` first index and count per pass."""
        if not self.n_cells:
            return np.zeros((len(ks), 2), dtype=np.int64)
        geo = self.geometry
        out, cell = pass_cells(ks, scissors, mvp, max_w, eyes, self._actor_centres[t], self._actor_radii[t],
                               geo.cells, geo.grid_size, size)
        self._cell_index.orphan(max(4 * len(cell), 4))
        if len(cell):
            self._cell_index.write(cell.astype("u4").tobytes())
        return out

    def _draw_view(self, target: _Target, unit, cells, actors, t: int) -> None:
        k, rect = unit
        self.ctx.scissor = rect
        self.table.use(k)
        target.fbo.clear(depth=1.0)
        if cells[1]:
            self.map_subset_vao.render(moderngl.POINTS, vertices=int(cells[1]), first=int(cells[0]))
        self._draw_actors(t, int(actors[0]), int(actors[1]))

    # -- images ---------------------------------------------------------------------------------

    def _single_view(self, camera: Camera, pose, t: int) -> np.ndarray:
        poses = self._check(np.asarray(pose, dtype=np.float64).reshape(1, 4), t)
        self.table.upload(mvp_matrices(camera, poses), np.array([[-1.0, -1.0, 1.0, 1.0]]), poses[:, :3],
                          np.zeros(1))
        self.table.use(0)
        self.ctx.scissor = None
        return poses

    @_current
    def ids(self, camera: Camera, pose, t: int) -> np.ndarray:
        """``(height, width) int64`` face ID image (face index + 1, 0 = none), top row first; the
        reference path's full frame."""
        self._single_view(camera, pose, t)
        target = self._target(camera.render_size)
        target.fbo.use()
        target.fbo.clear(depth=1.0)
        self.map_prog["cull"].value = 0
        if self.n_cells:
            self.map_vao.render(moderngl.POINTS, vertices=self.n_cells)
        self._draw_actors(t)
        target.fbo.read_into(target.host, components=1, dtype=target.dtype)
        w, h = camera.render_size
        return target.host.reshape(h, w)[::-1].astype(np.int64)

    @_current
    def image(self, camera: Camera, pose, t: int, size: tuple[int, int] | None = None) -> np.ndarray:
        """``(height, width, 3) uint8`` colour first-person view: actors coloured per actor with
        face shading, the map shaded by height, sky blue; top row first."""
        self._single_view(camera, pose, t)
        return self.images.paint(t, size or camera.render_size, ACTOR_DEPTH_OFFSET)  # ties as in the counts
