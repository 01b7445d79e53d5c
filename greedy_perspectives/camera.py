"""Camera model: poses, view and projection matrices (REFERENCE.md, "Robots and cameras").

- The camera sits at the robot's position and looks down its own -z axis. Its orientation in
  the robot frame is a rotation about the robot's x axis by ``tilt`` (rad from straight down), so
  at tilt 1.4 the optical axis is ``(0, sin 1.4, -cos 1.4)``: 10 deg below the horizon along the
  robot's +y. The robot's heading (yaw) rotates about world z: world-from-camera is
  ``Rz(yaw) @ Rx(tilt)``.
- OpenGL perspective with ``fovY = 2 atan(height / 2 / focal)``, aspect ``width / height``, the
  principal point at the image centre, and the camera's near and far planes.
- A discrete state ``(x, y, heading)`` has the pose ``((x + 0.5) g, (y + 0.5) g, flight altitude,
  2 pi heading / K)``; at altitude level ``z`` (``motion.altitudes``) the same with ``z`` for
  the flight altitude.

Matrices are float64 ``(4, 4)`` acting on column vectors (``clip = P @ V @ [x, y, z, 1]``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # annotations only: the service's client imports this module without the scenario reader
    from .scenario import Camera, World

__all__ = ["projection", "view_matrices", "mvp_matrices", "state_poses", "cell_poses", "camera_rotation"]


def projection(camera: Camera) -> np.ndarray:
    """``(4, 4) float64`` OpenGL perspective matrix of ``camera``."""
    f = 1.0 / math.tan(camera.fov_y / 2.0)  # = 2 focal / height
    n, fa = camera.near, camera.far
    p = np.zeros((4, 4))
    p[0, 0] = f / camera.aspect
    p[1, 1] = f
    p[2, 2] = (fa + n) / (n - fa)
    p[2, 3] = 2.0 * fa * n / (n - fa)
    p[3, 2] = -1.0
    return p


def camera_rotation(yaw: np.ndarray, tilt: float) -> np.ndarray:
    """``(n, 3, 3) float64`` world-from-camera rotations ``Rz(yaw) @ Rx(tilt)``."""
    yaw = np.asarray(yaw, dtype=np.float64).reshape(-1)
    cz, sz = np.cos(yaw), np.sin(yaw)
    ct, st = math.cos(tilt), math.sin(tilt)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, ct, -st], [0.0, st, ct]])
    rz = np.zeros((len(yaw), 3, 3))
    rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = cz, -sz, sz, cz, 1.0
    return rz @ rx


def view_matrices(poses: np.ndarray, tilt: float) -> np.ndarray:
    """``(n, 4, 4) float64`` camera-from-world matrices of poses ``(n, 4)`` = ``x, y, z, yaw``."""
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4)
    r = camera_rotation(poses[:, 3], tilt)
    rt = np.transpose(r, (0, 2, 1))
    v = np.zeros((len(poses), 4, 4))
    v[:, :3, :3] = rt
    v[:, :3, 3] = -np.einsum("nij,nj->ni", rt, poses[:, :3])
    v[:, 3, 3] = 1.0
    return v


def mvp_matrices(camera: Camera, poses: np.ndarray) -> np.ndarray:
    """``(n, 4, 4) float64`` clip-from-world matrices ``P @ V`` for poses ``(n, 4)``."""
    return projection(camera)[None] @ view_matrices(poses, camera.tilt)


def state_poses(world: World, headings: int, states: np.ndarray,
                altitude: float | np.ndarray | None = None) -> np.ndarray:
    """``(n, 4) float64`` poses ``x, y, z, yaw`` of discrete states ``(n, >=3)`` = ``x, y, heading``:
    the cell centre at ``altitude`` (m; ``None``: the world's flight altitude)."""
    z = world.flight_altitude if altitude is None else altitude
    return cell_poses(world.grid_size, headings, states, z)


def cell_poses(grid_size: float, headings: int, states: np.ndarray, altitude: float | np.ndarray) -> np.ndarray:
    """:func:`state_poses` from the grid's cell size (m) and heading count alone (what a client of
    the service knows): the same float64 operations, so the same poses bit for bit. ``altitude``:
    m, one value or one per state ``(n,)``."""
    states = np.asarray(states)
    out = np.empty((len(states), 4))
    out[:, 0] = (states[:, 0] + 0.5) * grid_size
    out[:, 1] = (states[:, 1] + 0.5) * grid_size
    out[:, 2] = altitude
    out[:, 3] = (2.0 * math.pi / headings) * states[:, 2]
    return out
