"""The formation baseline (paper section "Formation Planning"; REFERENCE.md "Formation baseline").

Every actor gets the same number ``m`` of robots. Robot ``j`` of actor ``a``'s group sits at the
angle ``j * phi`` in the actor's frame, at the formation radius and height, heading
``j * phi + pi/2`` so that its camera faces the actor; ``phi = pi/2`` for ``m = 2`` and ``2 pi / m``
otherwise. At each step every formation rotates about its actor by one of ``O`` orientations
``2 pi o / O``, chosen jointly to maximise the view reward of all actors (paper eq. view_reward with
every formation robot). The baseline ignores the motion model, the start poses and all collisions.

``compat="authors-code"`` (or ``"authors-formation"``) reproduces the authors' code instead: the
orientation maximises the plain sum (no square root) of the densities of every face seen by the
first actor's group, and only that group is optimised (a loop-bound bug); the other groups keep
orientation 0. Its robots, which ignore collisions, may sit inside obstacles; the authors' renderer
then shows what the near plane's window in the obstacle's faces lets through (``inside_views``),
where ours says such a camera sees nothing. (Of the readings of REFERENCE.md tried, summing every
face's density, rather than only the first actor's faces, together with that renderer behaviour
comes closest to the published Formation column; the gap, with and without that renderer
behaviour, is computed from the runs by :func:`greedy_perspectives.report.readme.effect_ranges`
and quoted in README.md's generated results block.)

Tie-break: the first maximum in lexicographic order of the orientation indices ``(o_0, o_1, ...)``
(:func:`greedy_perspectives.rewards.best_joint`, which also says what happens beyond its exhaustive
limit).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..oracle.protocol import DensityOracle
from ..rewards import best_joint, view_reward
from ..scenario import Scenario
from .compat import compat_flags
from .result import PlanResult, RobotPlan

__all__ = ["plan_formation", "formation_poses", "separation_angle"]

def separation_angle(m: int) -> float:
    """Paper: ``phi = pi / 2`` for two robots, ``2 pi / m`` otherwise."""
    return math.pi / 2 if m == 2 else 2.0 * math.pi / m


def formation_poses(scenario: Scenario, t: int, orientations: int | None = None) -> np.ndarray:
    """``(n_actors, O, m, 4) float64`` poses ``x, y, z, yaw`` of every formation robot at step ``t``
    for every orientation ``o`` (rotation ``2 pi o / O`` of the formation about its actor)."""
    f = scenario.formation
    if f is None:
        raise ValueError(f"scenario {scenario.name!r} has no formation section")
    n_orient = orientations or f.orientations
    m = f.robots_per_actor
    phi = separation_angle(m)
    actors = np.array([a.trajectory[t] for a in scenario.actors])  # (A, 3) x, y, theta
    ang = (actors[:, 2][:, None, None] + (2.0 * math.pi / n_orient) * np.arange(n_orient)[None, :, None]
           + phi * np.arange(m)[None, None, :])  # (A, O, m): angle of the robot around its actor
    out = np.empty(ang.shape + (4,))
    out[..., 0] = actors[:, 0][:, None, None] + f.radius * np.cos(ang)
    out[..., 1] = actors[:, 1][:, None, None] + f.radius * np.sin(ang)
    out[..., 2] = f.height
    out[..., 3] = ang + math.pi / 2  # the camera looks along -(cos, sin): at the actor
    return out


def plan_formation(scenario: Scenario, oracle: DensityOracle, compat: str = "paper") -> PlanResult:
    """The formation baseline over the whole horizon (see the module docstring); ``ValueError`` if
    the scenario has no formation section. Uses the oracle's ``densities_at``, one batch per step."""
    t_start = time.perf_counter()
    stats0 = (oracle.stats.hits, oracle.stats.misses, oracle.stats.render_seconds)
    f = scenario.formation
    if f is None:
        raise ValueError(f"scenario {scenario.name!r} has no formation section")
    A, n_orient, m, T = scenario.n_actors, f.orientations, f.robots_per_actor, scenario.horizon
    flags = compat_flags(compat)
    authors = flags.formation
    # the formation ignores collisions, so its robots can sit inside obstacles (trees in Forest)
    inside = "near-clip" if flags.inside_views else "blind"
    camera = f.camera
    chosen = np.zeros((T, A), dtype=np.int64)
    poses = np.empty((T, A * m, 4))
    dens = np.empty((T, A * m, oracle.n_faces), dtype=np.float32)
    for t in range(T):
        cand = formation_poses(scenario, t)  # (A, O, m, 4)
        d = oracle.densities_at(camera, cand.reshape(-1, 4), t, inside=inside)
        d = d.reshape(A, n_orient, m, -1)  # (A, O, m, F)
        group = d.astype(np.float64).sum(axis=2)  # (A, O, F)
        if authors:
            plain = group[0].sum(axis=1)  # (O,) plain sum of the first group's densities
            choice = (int(np.argmax(plain)),) + (0,) * (A - 1)
        else:
            choice, _ = best_joint(group)
        chosen[t] = choice
        sel = cand[np.arange(A), list(choice)]  # (A, m, 4)
        poses[t] = sel.reshape(-1, 4)
        dens[t] = d[np.arange(A), list(choice)].reshape(A * m, -1)
    robots = tuple(
        RobotPlan(name=f"formation{a}.{j}", camera=camera, poses=poses[:, a * m + j], densities=dens[:, a * m + j])
        for a in range(A) for j in range(m))
    st = oracle.stats
    return PlanResult(
        scenario=scenario.name, planner="formation", start=None, compat=compat, robots=robots,
        view_reward=np.asarray(view_reward(dens), dtype=np.float64), stationary_reward=0.0,
        timings={"render": st.render_seconds - stats0[2], "build": 0.0, "solve": 0.0,
                 "total": time.perf_counter() - t_start},
        cache={"hits": st.hits - stats0[0], "misses": st.misses - stats0[1]},
        info={"orientations": chosen.tolist(), "robots_per_actor": m, "radius": f.radius,
              "separation": separation_angle(m)},
        robots_counted=scenario.n_robots)
