"""The feasible formation (``planner: formation-tracking``): the formation's slots, flown under the
scenario's motion model and every constraint the sequential planner keeps.

The slots are the poses the formation baseline (:mod:`.formation`, paper section "Formation
Planning") chooses at each step, orientation included: slot ``s`` is the formation's robot ``s``
in actor-major order (``formation0.0, formation0.1, ..., formation1.0, ...``). The scenario's own
robots fly them, from the start configuration's start states, with their own cameras. Slots are
assigned once, at ``t = 0``, greedily in robot index order: robot ``i`` takes the free slot whose
pose at ``t = 0`` is nearest its start pose (horizontal distance, rounded as below; ties: the
lowest slot index); when every slot is taken (more robots than slots) all slots are free again.
Forest has 3 slots and 2 robots, so one slot is not flown (the paper's formation flies 3 robots
there and divides by 2).

Per step ``t -> t + 1`` the robots move one after the other in index order. Robot ``i`` picks,
among the actions of the motion model (:meth:`MotionModel.translations
<greedy_perspectives.scenario.MotionModel.translations>` x :meth:`~greedy_perspectives.scenario.
MotionModel.heading_changes`), the successor state that is valid and closest to its slot at
``t + 1``:

- valid: the target cell is on the map, not blocked (``World.blocked``), not taken at ``t + 1`` by
  a robot that moved before it, and not the current cell of a robot that moves after it (so a
  later robot can always stay put: staying is always valid, and no robot is ever boxed in);
- closest: the smallest horizontal distance (m) from the state's pose (the cell centre) to the
  slot; ties by the smallest heading error ``|yaw - slot yaw|`` wrapped to ``[0, pi]``; then the
  first action in the MDP's order (moves-major, turns-minor: stay first, then by squared length,
  dx, dy; turns 0, -1, +1, ...; :mod:`greedy_perspectives.mdp`). Distances and heading errors are
  compared after rounding to :data:`TIE_DECIMALS` decimals (m and rad), so geometrically equal
  candidates tie whatever the float rounding of their computation.

So the plan never leaves the motion model, never enters a blocked cell and never puts two robots in
one cell at one step (tested). It is scored the same way as every planner: the densities each
robot's own camera sees from its states (the oracle's :meth:`densities`), paper eq. view_reward,
the stationary reward for each action that does not translate (the compat's stationary rule),
the per-robot view reward over the scenario's number of robots. ``info`` holds the slot of each
robot and how far the robots lag their slots (mean and max over robots and steps, m).
"""

from __future__ import annotations

import math
import time
import weakref
from collections import OrderedDict
from typing import Any

import numpy as np

from ..camera import state_poses
from ..oracle.protocol import DensityOracle
from ..rewards import view_reward
from ..scenario import MotionModel, Scenario, World
from .compat import compat_flags
from .formation import plan_formation
from .result import PlanResult, RobotPlan
from .sequential import stationary_flags

__all__ = ["plan_formation_tracking", "track_slots", "assign_slots", "slot_poses", "TIE_DECIMALS"]

#: Decimals (m, rad) to which slot distances and heading errors are rounded before comparing.
TIE_DECIMALS = 9
#: Formation plans :func:`slot_poses` keeps (one per scenario and compat of a worker, a few spare).
SLOT_MEMO_SIZE = 8
_SLOT_MEMO: OrderedDict[tuple[Any, ...], tuple[weakref.ref[Any], np.ndarray]] = OrderedDict()


def slot_poses(scenario: Scenario, oracle: DensityOracle, compat: str = "paper") -> np.ndarray:
    """``(T, S, 4) float64`` poses ``x, y, z, yaw`` of the formation's ``S`` slots at each step
    (the formation baseline's chosen poses, actor-major), read-only.

    Memoised (the last :data:`SLOT_MEMO_SIZE` answers): the same oracle object, compat, formation
    settings and actor trajectories give the same slots, so the starts of one scenario share one
    formation plan (on Large its joint orientation search, 8^6 per step, takes about 40 s).
    Entries hold the oracle weakly; a closed or collected oracle's entry is never served again."""
    key = (id(oracle), compat, scenario.formation,
           tuple(np.ascontiguousarray(a.trajectory, dtype=np.float64).tobytes() for a in scenario.actors))
    hit = _SLOT_MEMO.get(key)
    if hit is not None and hit[0]() is oracle:
        _SLOT_MEMO.move_to_end(key)
        return hit[1]
    form = plan_formation(scenario, oracle, compat=compat)
    slots = np.stack([r.poses for r in form.robots], axis=1)
    slots.flags.writeable = False
    _SLOT_MEMO[key] = (weakref.ref(oracle), slots)
    while len(_SLOT_MEMO) > SLOT_MEMO_SIZE:
        _SLOT_MEMO.popitem(last=False)
    return slots


def assign_slots(world: World, starts: np.ndarray, slots0: np.ndarray) -> list[int]:
    """Slot of each robot (module doc): ``starts (N, 3)`` states, ``slots0 (S, 4)`` slot poses at t = 0."""
    g = world.grid_size
    sx, sy = (np.asarray(starts)[:, 0] + 0.5) * g, (np.asarray(starts)[:, 1] + 0.5) * g
    free: list[int] = []
    out = []
    for i in range(len(starts)):
        if not free:
            free = list(range(len(slots0)))
        d = np.round(np.hypot(slots0[free, 0] - sx[i], slots0[free, 1] - sy[i]), TIE_DECIMALS)
        out.append(free.pop(int(np.argmin(d))))  # first minimum: the lowest free slot index
    return out


def _actions(motion: MotionModel, grid_size: float) -> np.ndarray:
    """``(n_actions, 3) int64`` actions ``(dx, dy, dh)`` in the MDP's order (moves-major)."""
    moves = np.asarray(motion.translations(grid_size), dtype=np.int64).reshape(-1, 2)
    turns = np.asarray(motion.heading_changes(), dtype=np.int64).reshape(-1)
    out = np.empty((len(moves) * len(turns), 3), dtype=np.int64)
    out[:, :2] = np.repeat(moves, len(turns), axis=0)
    out[:, 2] = np.tile(turns, len(moves))
    return out


def _check_starts(world: World, starts: np.ndarray) -> None:
    """Starts on the map, on free cells and in distinct cells, else ValueError."""
    nx, ny = world.shape
    for i, (x, y, _h) in enumerate(starts):
        if not (0 <= x < nx and 0 <= y < ny) or world.blocked[x, y]:
            raise ValueError(f"robot {i}: start cell ({x}, {y}) is off the map or blocked")
    cells = [(int(x), int(y)) for x, y, _ in starts]
    if len(set(cells)) != len(cells):
        raise ValueError(f"two robots start in one cell: {cells}")


def _best(cands: np.ndarray, valid: np.ndarray, slot: np.ndarray, g: float, K: int) -> int:
    """Index of the valid candidate ``(n, 3)`` closest to ``slot (4,)`` (module doc: distance, then
    heading error, then candidate order)."""
    cx, cy = (cands[:, 0] + 0.5) * g, (cands[:, 1] + 0.5) * g
    dist = np.round(np.hypot(cx - slot[0], cy - slot[1]), TIE_DECIMALS)
    diff = (2.0 * math.pi / K) * cands[:, 2] - slot[3]
    err = np.round(np.abs(np.angle(np.exp(1j * diff))), TIE_DECIMALS)  # wrapped to [0, pi]
    order = np.lexsort((np.arange(len(cands)), err, dist))  # last key first: distance, error, index
    return int(order[valid[order]][0])


def track_slots(world: World, motion: MotionModel, starts: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """``(T, N, 3) int64`` states ``x, y, heading`` of ``N`` robots tracking ``targets (T, N, 4)``
    (each robot's slot pose ``x, y, z, yaw`` per step) from ``starts (N, 3)``, by the module's rule.
    ValueError for starts off the map, blocked or sharing a cell."""
    starts = np.asarray(starts, dtype=np.int64).reshape(-1, 3)
    targets = np.asarray(targets, dtype=np.float64)
    T, N = targets.shape[0], starts.shape[0]
    if targets.shape != (T, N, 4):
        raise ValueError(f"targets must have shape (T, N, 4) with N = {N}, got {targets.shape}")
    _check_starts(world, starts)
    g, K = world.grid_size, int(motion.headings)
    nx, ny = world.shape
    actions = _actions(motion, g)
    blocked = np.asarray(world.blocked, dtype=bool)
    out = np.empty((T, N, 3), dtype=np.int64)
    out[0] = starts
    for t in range(T - 1):
        now = np.zeros((nx, ny), dtype=bool)  # current cells of the robots that have not moved yet
        now[out[t, :, 0], out[t, :, 1]] = True
        nxt = np.zeros((nx, ny), dtype=bool)  # cells taken at t + 1 by the robots that moved
        for i in range(N):
            x, y, h = out[t, i]
            now[x, y] = False
            cands = np.empty_like(actions)
            cands[:, 0], cands[:, 1], cands[:, 2] = x + actions[:, 0], y + actions[:, 1], (h + actions[:, 2]) % K
            on = (cands[:, 0] >= 0) & (cands[:, 0] < nx) & (cands[:, 1] >= 0) & (cands[:, 1] < ny)
            cx, cy = np.where(on, cands[:, 0], 0), np.where(on, cands[:, 1], 0)
            valid = on & ~blocked[cx, cy] & ~nxt[cx, cy] & ~now[cx, cy]
            out[t + 1, i] = cands[_best(cands, valid, targets[t + 1, i], g, K)]
            nxt[out[t + 1, i, 0], out[t + 1, i, 1]] = True
    return out


def plan_formation_tracking(scenario: Scenario, oracle: DensityOracle, start: int = 0,
                            compat: str = "paper") -> PlanResult:
    """The feasible formation on start configuration ``start`` (module doc); ``ValueError`` if the
    scenario has no formation section."""
    t_start = time.perf_counter()
    stats0 = (oracle.stats.hits, oracle.stats.misses, oracle.stats.render_seconds)
    flags = compat_flags(compat)
    slots = slot_poses(scenario, oracle, compat)  # (T, S, 4)
    T = slots.shape[0]
    N = scenario.n_robots
    starts = scenario.start_states(start)
    assign = assign_slots(scenario.world, starts, slots[0])
    targets = slots[:, assign]  # (T, N, 4)
    t0 = time.perf_counter()
    states = track_slots(scenario.world, scenario.motion, starts, targets)  # (T, N, 3)
    track_s = time.perf_counter() - t0
    K = scenario.motion.headings
    eps = float(scenario.planner.stationary_reward)
    robots, lag = [], []
    for i, robot in enumerate(scenario.robots):
        traj = states[:, i]  # (T, 3)
        dens = oracle.densities(i, np.concatenate([traj, np.arange(T)[:, None]], axis=1))  # (T, F)
        poses = state_poses(scenario.world, K, traj)
        lag.append(np.hypot(poses[:, 0] - targets[:, i, 0], poses[:, 1] - targets[:, i, 1]))
        robots.append(RobotPlan(name=robot.name, camera=robot.camera, poses=poses, densities=dens, states=traj,
                                stationary=stationary_flags(np.diff(traj, axis=0), flags.stationary),
                                states_explored=T))
    dens_all = np.stack([r.densities for r in robots], axis=1)  # (T, N, F)
    n_stat = sum(int(r.stationary.sum()) for r in robots if r.stationary is not None)
    lags = np.stack(lag)  # (N, T) m
    st = oracle.stats
    return PlanResult(
        scenario=scenario.name, planner="formation-tracking", start=start, compat=compat, robots=tuple(robots),
        view_reward=np.asarray(view_reward(dens_all), dtype=np.float64), stationary_reward=eps * n_stat,
        timings={"render": st.render_seconds - stats0[2], "build": 0.0, "solve": track_s,
                 "total": time.perf_counter() - t_start},
        cache={"hits": st.hits - stats0[0], "misses": st.misses - stats0[1]},
        info={"slots": assign, "slot_lag_mean_m": float(lags.mean()), "slot_lag_max_m": float(lags.max())},
        robots_counted=N)
