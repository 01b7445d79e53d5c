"""What the service answers, as plain JSON-ready values: scenario descriptions and view rewards.

:func:`describe_scenario` is the body of ``GET /scenarios/{scenario}`` (computed once per scenario
when the app starts). :func:`reward_answer` is the body of ``POST .../view-reward``: the maths is
:func:`greedy_perspectives.rewards.score_views` (paper eqs. view_reward and sequential), this
module only lays it out. Arrays stay numpy (orjson writes them); ``coverage`` is in the
requested wire form (:func:`greedy_perspectives.wire.encode_answer`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..rewards import score_views
from ..scenario import Camera, Scenario
from ..wire import encode_answer, split_rows
from .limits import LIMITS

__all__ = ["Faces", "describe_scenario", "reward_answer"]

#: ``(areas (n_faces,) float64 m^2, actor of each face (n_faces,) int64, face names)``.
Faces = tuple[np.ndarray, np.ndarray, tuple[str, ...]]


def _camera(c: Camera) -> dict[str, Any]:
    return {"focal": c.focal, "width": c.width, "height": c.height, "tilt": c.tilt,
            "render_scale": c.render_scale, "near": c.near, "far": c.far, "render_size": list(c.render_size)}


def _shape(s: Any) -> dict[str, Any]:
    if s.kind == "box":
        return {"kind": "box", "width": s.width, "length": s.length, "height": s.height}
    return {"kind": "cylinder", "radius": s.radius, "height": s.height, "sides": s.sides}


def describe_scenario(sc: Scenario, oracle_faces: Faces) -> dict[str, Any]:
    """The JSON description of a scenario: grid, blocked cells, faces (actor, area), robots and
    cameras, actors, start configurations, motion model and the service limits."""
    areas, actors_of, names = oracle_faces
    w = sc.world
    nx, ny = w.shape
    m = sc.motion
    return {
        "name": sc.name, "description": sc.description, "horizon": sc.horizon, "time_step": w.time_step,
        "grid": {"nx": nx, "ny": ny, "cell_size": w.grid_size, "flight_altitude": w.flight_altitude,
                 "extent": [nx * w.grid_size, ny * w.grid_size]},
        "height_map": w.height_map.tolist(),
        "blocked_cells": np.argwhere(w.blocked).tolist(),
        "motion": {"headings": m.headings, "max_translation": m.max_translation,
                   "max_heading_change": m.max_heading_change,
                   "moves": m.translations(w.grid_size).tolist(), "heading_changes": m.heading_changes().tolist()},
        "n_faces": len(areas),
        "faces": [{"index": i, "name": names[i], "actor": int(actors_of[i]), "area": float(areas[i])}
                  for i in range(len(areas))],
        "actors": [{"index": i, "name": a.name, "shape": _shape(a.shape), "trajectory": a.trajectory.tolist()}
                   for i, a in enumerate(sc.actors)],
        "robots": [{"index": i, "name": r.name, "camera": _camera(r.camera)} for i, r in enumerate(sc.robots)],
        "starts": [s.tolist() for s in sc.starts],
        "start_states": [sc.start_states(k).tolist() for k in range(sc.n_starts)],
        "planner": {"stationary_reward": sc.planner.stationary_reward,
                    "inter_robot_constraints": sc.planner.inter_robot_constraints},
        "limits": LIMITS,
    }


def view_steps(arrays: Sequence[np.ndarray]) -> np.ndarray:
    """``(n,) int64`` time step of every view of the groups' rows (states ``(n, 4)``: column 3;
    poses ``(n, 5)``: column 4), groups one after another."""
    if not arrays:
        return np.zeros(0, dtype=np.int64)
    return np.concatenate([a[:, 3 if a.shape[1] == 4 else 4].astype(np.int64) for a in arrays])


def reward_answer(name: str, densities: np.ndarray, steps: np.ndarray, sizes: Sequence[int], horizon: int,
                  prior: np.ndarray | None, fmt: str) -> dict[str, Any]:
    """The view-reward answer of views ``densities (n, n_faces)`` px/m^2 at ``steps (n,)``, in
    groups of ``sizes`` rows, on top of ``prior (horizon, n_faces)`` (``None``: zero coverage):
    ``reward``, ``step_rewards``, ``marginal_gain``, ``step_gains``, ``view_gains`` per group and
    ``coverage`` in wire form ``fmt``."""
    score = score_views(densities.astype(np.float64), steps, horizon, prior)
    return {
        "scenario": name, "reward": score.reward, "step_rewards": score.step_rewards,
        "marginal_gain": score.marginal_gain, "step_gains": score.step_gains,
        "view_gains": split_rows(score.view_gains, sizes)[0],
        "coverage": encode_answer(score.coverage, fmt),
    }
