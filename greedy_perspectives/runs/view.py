"""One robot's first-person view: its per-face densities and, optionally, a PNG (``render``).

:func:`render_view` owns the reward oracle it builds. The view is given by a discrete ``state``
(cell x, cell y, heading index), a continuous ``pose`` (x, y, z in m, yaw in rad) or, with
neither, by the robot's pose in start configuration ``start``. Bad indices raise
:class:`~.inputs.InputError` naming the argument.

A view that exists but cannot be what was meant (the camera off the map, below the ground, or
inside an obstacle, where the paper's rule sees nothing) is still rendered, and
:attr:`View.warnings` says why it is empty or odd; the ``render`` command prints them as
``warning: ...`` lines on stderr and exits 0 (docs/cli.md).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..camera import state_poses
from ..rewards import view_reward
from ..scenario import Scenario, load
from ..scenario.model import MAX_RENDER_SIDE
from .inputs import InputError, check_index, check_scale

__all__ = ["View", "render_view", "pose_warnings"]


@dataclass(frozen=True, eq=False)
class View:
    """What ``render`` prints: the view's place and its per-face densities."""

    scenario: str
    robot: str  # the robot's name
    tilt: float  # rad, the robot's camera tilt
    t: int
    state: tuple[int, int, int] | None  # the discrete state rendered, or None for a given pose
    pose: tuple[float, float, float, float]  # x, y, z (m), yaw (rad)
    face_names: tuple[str, ...]
    face_areas: np.ndarray  # (n_faces,) float64 m^2
    densities: np.ndarray  # (n_faces,) float32 px/m^2
    view_reward: float  # sum_f sqrt(density_f)
    output: str | None  # the PNG written, if any
    warnings: tuple[str, ...] = ()  # why the view cannot be what was meant (module docstring)


def _state(sc: Scenario, robot: int, state: Sequence[int] | None, start: int) -> np.ndarray:
    """``(1, 3) int64``: the state to render, checked against the map and the headings."""
    if state is not None:
        st = np.array([[int(v) for v in state]])
    else:
        check_index(start, sc.n_starts, "start")
        st = sc.start_states(start)[robot:robot + 1]
    nx, ny = sc.world.shape
    x, y, h = (int(v) for v in st[0])
    if not (0 <= x < nx and 0 <= y < ny and 0 <= h < sc.motion.headings):
        raise InputError(f"state must have x in 0..{nx - 1}, y in 0..{ny - 1}, heading in "
                         f"0..{sc.motion.headings - 1}", "state")
    return st


def pose_warnings(sc: Scenario, pose: Sequence[float]) -> tuple[str, ...]:
    """Why a camera at ``pose`` (x, y, z in m, yaw in rad) cannot see the scene as meant: off the
    map, below the ground, or inside an obstacle (its cell at least as tall as the camera)."""
    x, y, z = (float(v) for v in pose[:3])
    nx, ny = sc.world.shape
    g = sc.world.grid_size
    out = []
    if not (0 <= x < nx * g and 0 <= y < ny * g):
        out.append(f"the pose ({x:g}, {y:g}) m is off the map (x and y in 0..{nx * g:g} m x 0..{ny * g:g} m)")
    if z < 0:
        out.append(f"the camera is below the ground (z = {z:g} m)")
    i, j = sc.world.cell_of(x, y)
    if 0 <= i < nx and 0 <= j < ny and sc.world.height_map[i, j] >= z:
        out.append(f"the camera is inside an obstacle: cell ({i}, {j}) is {sc.world.height_map[i, j]:g} m tall and "
                   f"the camera is at z = {z:g} m (the paper's rule sees nothing from inside an obstacle)")
    return tuple(out)


def render_view(scenario: str | Scenario, robot: int = 0, t: int = 0, state: Sequence[int] | None = None,
                pose: Sequence[float] | None = None, start: int = 0, output: str | os.PathLike[str] | None = None,
                scale: float = 1.0, cache_dir: str | os.PathLike[str] | None | bool = None,
                backend: str | None = None) -> View:
    """Render ``robot``'s view at step ``t``; with ``output``, write it as a PNG of the render size
    times ``scale`` (finite, > 0, each side 1..MAX_RENDER_SIDE px, else an InputError).
    ``cache_dir``/``backend``: the oracle's options."""
    from ..oracle import RewardOracle
    from ..render.image import write_png

    sc = scenario if isinstance(scenario, Scenario) else load(scenario)
    check_index(robot, sc.n_robots, "robot")
    check_index(t, sc.horizon, "t")
    if state is not None and pose is not None:
        raise InputError("give --state or --pose, not both")
    if pose is not None:
        st, p = None, np.array([list(pose)], dtype=float)
    else:
        st = _state(sc, robot, state, start)
        p = state_poses(sc.world, sc.motion.headings, st)
    camera = sc.robots[robot].camera
    size = check_scale(scale, camera.render_size, MAX_RENDER_SIDE)  # checked before anything renders
    with RewardOracle(sc, cache_dir=cache_dir, backend=backend) as oracle:
        d = oracle.densities_at(robot, p, t)[0]
        if output:
            # the plain render, as the render command always drew
            write_png(output, oracle.image(camera, p[0], t, size=size, inside="near-clip"))
        names = tuple(oracle.geometry.face_names)
        areas = np.asarray(oracle.face_areas)
    return View(scenario=sc.name, robot=sc.robots[robot].name, tilt=camera.tilt, t=t,
                state=None if st is None else (int(st[0, 0]), int(st[0, 1]), int(st[0, 2])),
                pose=(float(p[0, 0]), float(p[0, 1]), float(p[0, 2]), float(p[0, 3])), face_names=names,
                face_areas=areas, densities=d,
                view_reward=float(view_reward(d[None])), output=None if output is None else str(output),
                warnings=pose_warnings(sc, p[0]))

