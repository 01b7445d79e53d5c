"""World geometry: the height map as boxes and the actors as triangle meshes with one ID per face.

This is the step between a :class:`~greedy_perspectives.scenario.Scenario` and the renderer
(paper section "Evaluation of View Reward"): the renderer draws exactly what is here, and the
face areas here turn pixel counts into densities (paper eq. pixels).

- Map: every cell with height > 0 is a solid box ``[i, i+1) g x [j, j+1) g x [0, h]``; the ground
  plane is not drawn (an actor standing on it is never occluded by it).
- Actors: a ``box`` has 12 triangle faces (2 per side, bottom included), as the authors' code; a
  ``cylinder`` with N sides has N side quads (2 triangles, one face) and two N-gon caps (one face
  each): N + 2 faces. Meshes are closed and wound counter-clockwise seen from outside.
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass

import numpy as np

from .scenario import Actor, Box, Cylinder, Scenario, World

__all__ = ["ActorMesh", "SceneGeometry", "actor_mesh", "map_cells", "place_actors"]


@dataclass(frozen=True, eq=False)
class ActorMesh:
    """A mesh in the actor's own frame (origin on the ground at its centre, z up)."""

    vertices: np.ndarray  # (n_tri, 3, 3) float64: triangle corners, CCW from outside
    face_of_triangle: np.ndarray  # (n_tri,) int64: local face index of each triangle
    n_faces: int
    face_areas: np.ndarray  # (n_faces,) float64 m^2, summed from the triangles
    face_names: tuple[str, ...]  # e.g. "top.0", "side+x.1", "side3", "cap.top"
    corners: np.ndarray  # (8, 3) float64: the mesh's bounding box, for view culling


def _triangle_areas(tri: np.ndarray) -> np.ndarray:
    """``(n,) float64`` m^2 areas of triangles ``tri (n, 3, 3)`` (corners, m)."""
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def _box_quads(x0: float, y0: float, z0: float, x1: float, y1: float, z1: float) -> list[tuple[str, list]]:
    """The six faces of a box as CCW (from outside) quads, named."""
    p = {
        (a, b, c): (x1 if a else x0, y1 if b else y0, z1 if c else z0)
        for a in (0, 1) for b in (0, 1) for c in (0, 1)
    }
    return [
        ("top", [p[0, 0, 1], p[1, 0, 1], p[1, 1, 1], p[0, 1, 1]]),
        ("bottom", [p[0, 0, 0], p[0, 1, 0], p[1, 1, 0], p[1, 0, 0]]),
        ("side+x", [p[1, 0, 0], p[1, 1, 0], p[1, 1, 1], p[1, 0, 1]]),
        ("side-x", [p[0, 1, 0], p[0, 0, 0], p[0, 0, 1], p[0, 1, 1]]),
        ("side+y", [p[1, 1, 0], p[0, 1, 0], p[0, 1, 1], p[1, 1, 1]]),
        ("side-y", [p[0, 0, 0], p[1, 0, 0], p[1, 0, 1], p[0, 0, 1]]),
    ]


def actor_mesh(shape: Box | Cylinder) -> ActorMesh:
    """The triangle mesh of an actor shape, one face ID per triangle (box) or per polygon (cylinder)."""
    tris: list[list] = []
    faces: list[int] = []
    names: list[str] = []
    if isinstance(shape, Box):
        hw, hl = shape.width / 2.0, shape.length / 2.0
        for name, (a, b, c, d) in _box_quads(-hw, -hl, 0.0, hw, hl, shape.height):
            for k, tri in enumerate(([a, b, c], [a, c, d])):
                tris.append(tri)
                faces.append(len(names))
                names.append(f"{name}.{k}")
    elif isinstance(shape, Cylinder):
        n, r, h = shape.sides, shape.radius, shape.height
        ang = 2.0 * math.pi * np.arange(n) / n
        ring = np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)
        for k in range(n):
            (xa, ya), (xb, yb) = ring[k], ring[(k + 1) % n]
            a, b, c, d = (xa, ya, 0.0), (xb, yb, 0.0), (xb, yb, h), (xa, ya, h)
            tris += [[a, b, c], [a, c, d]]
            faces += [k, k]
            names.append(f"side{k}")
        top, bottom = len(names), len(names) + 1
        names += ["cap.top", "cap.bottom"]
        for k in range(1, n - 1):
            tris.append([(*ring[0], h), (*ring[k], h), (*ring[k + 1], h)])
            faces.append(top)
        for k in range(1, n - 1):
            tris.append([(*ring[0], 0.0), (*ring[k + 1], 0.0), (*ring[k], 0.0)])
            faces.append(bottom)
    else:  # pragma: no cover - the scenario loader admits only these two
        raise TypeError(f"unknown actor shape {shape!r}")
    vertices = np.array(tris, dtype=np.float64)
    face_of = np.array(faces, dtype=np.int64)
    areas = np.bincount(face_of, weights=_triangle_areas(vertices), minlength=len(names))
    lo, hi = vertices.reshape(-1, 3).min(axis=0), vertices.reshape(-1, 3).max(axis=0)
    corners = np.array([[hi[0] if a else lo[0], hi[1] if b else lo[1], hi[2] if c else lo[2]]
                        for a in (0, 1) for b in (0, 1) for c in (0, 1)], dtype=np.float64)
    return ActorMesh(vertices, face_of, len(names), areas, tuple(names), corners)


def map_cells(world: World) -> np.ndarray:
    """``(n_cells, 3) float32`` rows ``(i, j, height)`` of every cell with height > 0, in C order.

    The geometry shader extrudes each row into the box ``[i, i+1) g x [j, j+1) g x [0, height]``.
    """
    ii, jj = np.nonzero(world.height_map > 0)
    return np.stack([ii, jj, world.height_map[ii, jj]], axis=1).astype(np.float32)


def _pose_transform(traj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations ``(T, 3, 3)`` and translations ``(T, 3)`` of an actor trajectory ``(T, 3)``."""
    c, s = np.cos(traj[:, 2]), np.sin(traj[:, 2])
    rot = np.zeros((len(traj), 3, 3))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = c, -s, s, c, 1.0
    trans = np.stack([traj[:, 0], traj[:, 1], np.zeros(len(traj))], axis=1)
    return rot, trans


def _placed(mesh: ActorMesh, traj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``mesh`` at the poses ``traj (T, 3)`` ``x, y, theta``: triangles ``(T, n_tri, 3, 3)`` and
    bounding-box corners ``(T, 8, 3)``, float64 world coordinates (one computation for every use)."""
    rot, trans = _pose_transform(traj)
    # rotate every corner of every triangle, then translate
    tris = np.einsum("tij,nkj->tnki", rot, mesh.vertices) + trans[:, None, None, :]
    corners = np.einsum("tij,kj->tki", rot, mesh.corners) + trans[:, None, :]
    return tris, corners


@functools.lru_cache(maxsize=64)
def _shared_mesh(shape: Box | Cylinder) -> ActorMesh:
    """:func:`actor_mesh` of ``shape`` made once (shapes are frozen), arrays read-only: a receding
    replan places the actors at a new pose set about 30 times per window."""
    mesh = actor_mesh(shape)
    for a in (mesh.vertices, mesh.face_of_triangle, mesh.face_areas, mesh.corners):
        a.flags.writeable = False
    return mesh


def place_actors(actors: tuple[Actor, ...] | list[Actor], poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The actors drawn at explicit poses ``poses (n_actors, 3)`` float64 ``x, y, theta`` (m, m,
    rad) instead of a step of their trajectories: ``(triangles (n_tri, 3, 3) float32, corners
    (n_actors, 8, 3) float64)``, laid out as one step of :attr:`SceneGeometry.actor_triangles` /
    :attr:`SceneGeometry.actor_corners` (poses equal to step ``t``'s give those rows bit for bit)."""
    tris, corners = [], []
    for actor, pose in zip(actors, np.asarray(poses, dtype=np.float64)):
        t3, c3 = _placed(_shared_mesh(actor.shape), pose[None, :])
        tris.append(t3)
        corners.append(c3)
    return np.concatenate(tris, axis=1)[0].astype(np.float32), np.stack(corners, axis=1)[0]


@dataclass(frozen=True, eq=False)
class SceneGeometry:
    """Everything the renderer draws, for every time step; faces are numbered across all actors."""

    grid_size: float
    cells: np.ndarray  # (n_cells, 3) float32: i, j, height of cells with height > 0
    height_map: np.ndarray  # (nx, ny) float64
    actor_triangles: np.ndarray  # (T, n_tri, 3, 3) float32 world coordinates of every actor triangle
    triangle_face: np.ndarray  # (n_tri,) int64 global face index of each triangle
    actor_corners: np.ndarray  # (T, n_actors, 8, 3) float64 bounding-box corners, for culling
    face_areas: np.ndarray  # (n_faces,) float64 m^2
    face_actor: np.ndarray  # (n_faces,) int64 actor index of each face
    face_names: tuple[str, ...]  # "actor0/top.0", ...
    horizon: int

    @property
    def n_faces(self) -> int:
        """Number of actor faces, over all actors."""
        return len(self.face_areas)

    @property
    def n_actors(self) -> int:
        """Number of actors."""
        return int(self.actor_corners.shape[1])

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> SceneGeometry:
        """The geometry of a scenario's world and actors."""
        return cls.build(scenario.world, scenario.actors)

    @classmethod
    def build(cls, world: World, actors: tuple[Actor, ...] | list[Actor]) -> SceneGeometry:
        """The geometry of ``world``'s height map and ``actors`` moved along their trajectories;
        faces are numbered actor by actor, in the order of ``actors``. Arrays are read-only."""
        tris, tri_face, corners, areas, face_actor, names = [], [], [], [], [], []
        offset = 0
        for a_index, actor in enumerate(actors):
            mesh = actor_mesh(actor.shape)
            a_tris, a_corners = _placed(mesh, actor.trajectory)  # (T, n_tri, 3, 3), (T, 8, 3)
            tris.append(a_tris)
            corners.append(a_corners)
            tri_face.append(mesh.face_of_triangle + offset)
            areas.append(mesh.face_areas)
            face_actor.append(np.full(mesh.n_faces, a_index, dtype=np.int64))
            names += [f"{actor.name}/{n}" for n in mesh.face_names]
            offset += mesh.n_faces
        return cls(
            grid_size=float(world.grid_size),
            cells=_ro(map_cells(world)),
            height_map=world.height_map,
            actor_triangles=_ro(np.concatenate(tris, axis=1).astype(np.float32)),
            triangle_face=_ro(np.concatenate(tri_face)),
            actor_corners=_ro(np.stack(corners, axis=1)),
            face_areas=_ro(np.concatenate(areas)),
            face_actor=_ro(np.concatenate(face_actor)),
            face_names=tuple(names),
            horizon=int(world.horizon),
        )

    def digest(self) -> str:
        """A hash of everything drawn: part of the oracle's cache key."""
        h = hashlib.sha256()
        for arr in (np.float64(self.grid_size), self.cells, self.actor_triangles, self.triangle_face,
                    self.face_areas):
            a = np.ascontiguousarray(arr)
            h.update(str(a.dtype).encode() + str(a.shape).encode())
            h.update(a.tobytes())
        return h.hexdigest()


def _ro(a: np.ndarray) -> np.ndarray:
    """A C-contiguous, read-only copy (or view) of ``a``."""
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a
