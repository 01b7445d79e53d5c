"""The scene the viewer page draws: one JSON object built from runs of one scenario.

:func:`build_scene` returns plain lists and numbers (``json.dumps`` writes it as is):

- ``world``: grid size, cell counts, flight altitude, ``cells`` (rows ``i, j, height`` of every
  map cell with height > 0: the box ``[i, i+1) g x [j, j+1) g x [0, h]``, as the renderer draws);
- ``actors``: per actor its name, colour (:func:`render.palette.actor_hex`, as every figure), local
  mesh (``triangles``: n_tri x 3 x 3 m in the actor frame, ``face_of_triangle``: the actor's own
  face index of each, as :func:`geometry.actor_mesh`), the global index of its first face and its
  ``trajectory`` (H x [x, y, theta]: the mesh is rotated by theta about z, then moved to x, y);
- ``runs``: per run its label, planner, compat, start, the recorded team ``view_reward`` (H) and
  the one recomputed here, per robot its name, colour (:func:`figures.robot_color`), camera,
  ``poses`` (H x [x, y, z, yaw]), ``frustum`` (H x 4 x 3: far corners of the camera's view pyramid
  at ``FRUSTUM_LENGTH`` of the map's size, top-left, top-right, bottom-right, bottom-left in the
  image) and ``reward`` (H: that robot's own view reward sum_f sqrt(d_i(t, f))); and the team's
  per-face coverage up to each step: ``density`` (H x F: sum over s <= t and robots of
  d_i(s, f), px/m^2) and ``sqrt_reward`` (H x F: sum over s <= t of sqrt(sum_i d_i(s, f)), the
  face's share of the objective, sqrt(px/m^2)).

Densities come from the :class:`~greedy_perspectives.oracle.DensityOracle` the caller passes
(the same renderer as ``render``/``plan``), with the run's ``inside`` mode; one call per step and
camera. Values are rounded to 4 decimals (coverage, rewards) and 6 (poses) to keep the JSON small.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from ..camera import camera_rotation
from ..geometry import SceneGeometry, actor_mesh
from ..oracle.protocol import DensityOracle
from ..render.palette import actor_hex
from ..scenario import Camera, Scenario
from .runfile import Run

__all__ = ["build_scene", "run_scene", "run_densities", "frustum_corners", "frustum_length", "PoseOracle",
           "FRUSTUM_LENGTH", "UNITS"]

#: Frustum length drawn, as a fraction of the map's longer side (display only).
FRUSTUM_LENGTH = 0.12
UNITS = {"density": "px/m\u00b2 (accumulated)", "sqrt_reward": "\u221a(px/m\u00b2) (accumulated)",
         "reward": "\u03a3_f \u221a(px/m\u00b2)", "length": "m", "angle": "rad"}


class PoseOracle(Protocol):
    """What the scene needs of an oracle: :meth:`DensityOracle.densities_at
    <greedy_perspectives.oracle.protocol.DensityOracle.densities_at>`, ``(n, n_faces) float32`` px/m^2
    of ``poses (n, 4)`` x, y, z, yaw (m, m, m, rad) at step ``t``."""

    def densities_at(self, camera: Camera, poses: np.ndarray, t: int, inside: str = "blind") -> np.ndarray: ...


def run_densities(run: Run, oracle: PoseOracle) -> np.ndarray:
    """``(n_robots, T, n_faces) float32`` px/m^2 seen by each robot of ``run`` at each step."""
    n, T, _ = run.poses.shape
    out = None
    groups: dict[Camera, list[int]] = {}
    for i, cam in enumerate(run.cameras):  # robots sharing a camera share one call per step
        groups.setdefault(cam, []).append(i)
    for t in range(T):
        for cam, idx in groups.items():
            d = np.asarray(oracle.densities_at(cam, run.poses[idx, t], t, inside=run.inside), dtype=np.float32)
            if out is None:
                out = np.zeros((n, T, d.shape[1]), dtype=np.float32)
            out[idx, t] = d
    assert out is not None
    return out


def frustum_corners(camera: Camera, poses: np.ndarray, length: float) -> np.ndarray:
    """``(n, 4, 3) float64`` world points at ``length`` m along the optical axis of ``camera`` at
    ``poses`` (n, 4), at the image's top-left, top-right, bottom-right and bottom-left corners."""
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4)
    tx = 0.5 * camera.width / camera.focal
    ty = 0.5 * camera.height / camera.focal
    local = length * np.array([[-tx, ty, -1.0], [tx, ty, -1.0], [tx, -ty, -1.0], [-tx, -ty, -1.0]])
    rot = camera_rotation(poses[:, 3], camera.tilt)  # world-from-camera; the camera looks down -z
    return np.einsum("nij,kj->nki", rot, local) + poses[:, None, :3]


def _r(a: Any, nd: int) -> list[Any]:
    return np.round(np.asarray(a, dtype=np.float64), nd).tolist()


def _world(sc: Scenario) -> dict[str, Any]:
    w = sc.world
    geo = SceneGeometry.from_scenario(sc)
    nx, ny = w.shape
    return {"grid_size": w.grid_size, "nx": nx, "ny": ny, "flight_altitude": w.flight_altitude,
            "max_height": float(w.height_map.max()), "cells": _r(geo.cells, 6),
            "horizon": w.horizon, "time_step": w.time_step, "geometry": geo.digest()}


def _actors(sc: Scenario) -> list[dict[str, Any]]:
    out, offset = [], 0
    for a, actor in enumerate(sc.actors):
        mesh = actor_mesh(actor.shape)
        s = actor.shape
        out.append({"name": actor.name, "color": actor_hex(a), "kind": s.kind,
                    "triangles": _r(mesh.vertices, 6), "face_of_triangle": mesh.face_of_triangle.tolist(),
                    "face_names": list(mesh.face_names), "face_offset": offset, "n_faces": mesh.n_faces,
                    "height": float(s.height), "trajectory": _r(actor.trajectory, 6)})
        offset += mesh.n_faces
    return out


def _hex(c: str | tuple[float, ...]) -> str:
    if isinstance(c, str):
        return c
    return "#" + "".join(f"{round(255 * v):02x}" for v in c[:3])


def _run(run: Run, dens: np.ndarray, length: float) -> dict[str, Any]:
    from ..figures import robot_color

    n = len(run.names)
    team = dens.sum(axis=0, dtype=np.float64)  # (T, F)
    robots = []
    for i, cam in enumerate(run.cameras):
        robots.append({"name": run.names[i], "color": _hex(robot_color(i, n)),
                       "camera": {"focal": cam.focal, "width": cam.width, "height": cam.height, "tilt": cam.tilt,
                                  "render_size": list(cam.render_size), "fov_y": cam.fov_y},
                       "poses": _r(run.poses[i], 6), "frustum": _r(frustum_corners(cam, run.poses[i], length), 4),
                       "reward": _r(np.sqrt(dens[i].astype(np.float64)).sum(axis=1), 4)})
    rec = run.record
    return {"label": run.label, "source": run.source, "planner": rec["planner"], "compat": rec.get("compat", "paper"),
            "start": rec.get("start"), "inside": run.inside, "view_reward": _r(run.view_reward, 4),
            "view_reward_recomputed": _r(np.sqrt(team).sum(axis=1), 4), "robots": robots,
            "density": _r(np.cumsum(team, axis=0), 4), "sqrt_reward": _r(np.cumsum(np.sqrt(team), axis=0), 4)}


def frustum_length(sc: Scenario) -> float:
    """m: the drawn frustum length of ``sc`` (``FRUSTUM_LENGTH`` of the map's longer side)."""
    nx, ny = sc.world.shape
    return FRUSTUM_LENGTH * max(nx, ny) * sc.world.grid_size


def run_scene(run: Run, oracle: PoseOracle) -> dict[str, Any]:
    """One entry of the scene's ``runs``: ``run`` with its densities rendered by ``oracle``."""
    return _run(run, run_densities(run, oracle), frustum_length(run.scenario))


def build_scene(runs: list[Run], oracle: DensityOracle | None,
                progress: Callable[[str], None] | None = None, scenario: Scenario | None = None) -> dict[str, Any]:
    """The viewer's scene for ``runs`` (one scenario; :func:`runfile.load_runs` checks that), or
    with no runs the bare ``scenario`` (map and actors; ``serve``'s ``/viewer``, no oracle needed)."""
    if not runs and scenario is None:
        raise ValueError("no runs to show")
    sc = runs[0].scenario if runs else scenario
    assert sc is not None
    if runs and oracle is None:
        raise ValueError("runs need an oracle for their densities")
    out_runs = []
    for k, run in enumerate(runs):
        if progress:
            progress(f"rendering the views of {run.label} ({k + 1}/{len(runs)})")
        assert oracle is not None
        out_runs.append(run_scene(run, oracle))
    length = frustum_length(sc)
    return {"scenario": sc.name, "scenario_path": sc.path, "world": _world(sc),
            "actors": _actors(sc), "runs": out_runs, "units": UNITS,
            "frustum_length": length, "yaw_convention": "yaw 0 looks along +y; world-from-camera Rz(yaw) Rx(tilt)"}
