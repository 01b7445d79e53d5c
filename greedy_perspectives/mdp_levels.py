"""The single-robot planning MDP with altitude as a decision: states ``(x, y, level, heading, t)``.

The model of :mod:`greedy_perspectives.mdp` with one more state component (issue 16, part 1): the
robot flies at one of the scenario's altitude levels (``motion.altitudes``, level ``l`` at
``altitudes[l]`` m) and an action ``(dx, dy, dl, dh)`` also changes the level by ``dl``, one of
:meth:`MotionModel.level_changes <greedy_perspectives.scenario.MotionModel.level_changes>`
(``|dl| <= max_climb``; a level off ``0..L-1`` is no move). A cell blocks a level when its height is
``>= altitudes[l]`` (``Scenario.level_blocked``); other robots reserve a cell at every level
(``reserved (T, nx, ny)``, the ``cell`` rule) or at one level (``reserved (T, nx, ny, L)``,
``cell-and-level``). The start cell is always allowed at ``t = 0`` at the start level.

:func:`build` and :func:`solve` are those of :mod:`greedy_perspectives.mdp` over dense
``(T, nx, ny, L, K)`` arrays: the only Python loops run over the time steps and the actions, never
over states. The stationary reward ``epsilon`` goes to actions that do not move the camera's
position: ``dx == dy == 0`` and ``dl == 0`` (``"paper"``), or the authors' ``dx + dy == 0`` and
``dl == 0`` (``"authors"``). With one level and ``dl`` always 0 this is exactly the
:mod:`~greedy_perspectives.mdp` model (the tests check equal values and trajectories).

Tie-break rule (deterministic, part of the contract): among actions of equal value the first one
wins in the order moves-major, then level changes, then turns: the moves in
``MotionModel.translations`` order, the level changes in ``MotionModel.level_changes`` order (stay,
-1, +1, -2, ...: the lower level first) and the turns in ``MotionModel.heading_changes`` order.
It is ``np.argmax``'s first-maximum rule, without tolerances: the turns of one (move, level
change) pair, which all earn the same bonus, are compared on their value-to-go, and the pairs on
bonus plus the best turn's value-to-go (``_backward``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .mdp import _check_horizon, _push, _readonly
from .scenario import MotionModel, World

__all__ = ["LevelSpace", "LevelSolution", "build", "solve", "stationary_flags"]


def stationary_flags(actions: np.ndarray, authors: bool = False) -> np.ndarray:
    """``(n,) bool``: which actions ``(dx, dy, dl, dh)`` earn the stationary reward: no change of
    position (``dx == dy == 0``, or the authors' ``dx + dy == 0``) and no change of level."""
    a = np.asarray(actions)
    flat = a[:, 0] + a[:, 1] == 0 if authors else (a[:, 0] == 0) & (a[:, 1] == 0)
    return flat & (a[:, 2] == 0)


@dataclass(frozen=True, eq=False)
class LevelSpace:
    """Reachable states ``(x, y, level, heading)`` per step of one robot, stored densely."""

    start: tuple[int, int, int, int]  # (x, y, level, heading) at t = 0
    reachable: np.ndarray  # (T, nx, ny, L, K) bool, read-only
    free: np.ndarray  # (T, nx, ny, L) bool, read-only: cells and levels the robot may occupy
    moves: np.ndarray  # (n_moves, 2) int64: (dx, dy), MotionModel.translations order
    climbs: np.ndarray  # (n_climbs,) int64: dl, MotionModel.level_changes order
    turns: np.ndarray  # (n_turns,) int64: dh, MotionModel.heading_changes order
    headings: int  # K
    altitudes: tuple[float, ...]  # m, one per level

    @property
    def horizon(self) -> int:
        return int(self.reachable.shape[0])

    @property
    def n_states(self) -> int:
        """Number of reachable states ``(x, y, level, heading, t)``."""
        return int(np.count_nonzero(self.reachable))

    @property
    def actions(self) -> np.ndarray:
        """``(n_actions, 4) int64`` actions ``(dx, dy, dl, dh)`` in tie-break order."""
        grid = np.meshgrid(np.arange(len(self.moves)), np.arange(len(self.climbs)), np.arange(len(self.turns)),
                           indexing="ij")
        m, c, h = (g.reshape(-1) for g in grid)
        out = np.column_stack([self.moves[m], self.climbs[c], self.turns[h]]).astype(np.int64)
        return _readonly(out)

    def states(self, t: int) -> np.ndarray:
        """``(n, 4) int64`` states ``(x, y, level, heading)`` reachable at step ``t`` (C order)."""
        if not 0 <= int(t) < self.horizon:
            raise ValueError(f"time step {t} out of range 0..{self.horizon - 1}")
        return np.argwhere(self.reachable[int(t)]).astype(np.int64, copy=False)

    def all_states(self) -> np.ndarray:
        """``(n_states, 5) int64`` states ``(x, y, level, heading, t)``, by ``t`` then C order."""
        txylh = np.argwhere(self.reachable).astype(np.int64, copy=False)
        return np.ascontiguousarray(txylh[:, [1, 2, 3, 4, 0]])


@dataclass(frozen=True, eq=False)
class LevelSolution:
    """The optimal plan from the start state and the value function behind it."""

    trajectory: np.ndarray  # (T, 4) int64: (x, y, level, heading); trajectory[0] == start
    actions: np.ndarray  # (T-1, 4) int64: (dx, dy, dl, dh)
    value: float  # sum_t reward[t, state_t] + stationary rewards
    values: np.ndarray  # (T, nx, ny, L, K) float64: value-to-go, -inf where unreachable


def _shift_level(a: np.ndarray, dl: int, fill: float | bool, pull: bool) -> np.ndarray:
    """Shift ``a (nx, ny, L, K)`` along the level axis: ``out[..., l + dl, :] = a[..., l, :]``
    (``pull``: ``out[..., l, :] = a[..., l + dl, :]``); levels with no source get ``fill``."""
    d = -dl if pull else dl
    out = np.full_like(a, fill)
    n = a.shape[2]
    if 0 <= d < n:
        out[:, :, d:] = a[:, :, :n - d]
    elif -n < d < 0:
        out[:, :, :n + d] = a[:, :, -d:]
    return out


def build(world: World, motion: MotionModel, altitudes: Sequence[float], start: tuple[int, int, int, int],
          horizon: int | None = None, reserved: np.ndarray | None = None) -> LevelSpace:
    """Reachable states from ``start = (x, y, level, heading)`` at ``t = 0``, breadth-first by
    array shifts. ``altitudes`` (m, one per level) decide which cells block which level.
    ``reserved``: ``(T, nx, ny) bool`` (a cell held at every level) or ``(T, nx, ny, L) bool`` (at
    one level). ``ValueError`` for a start off the map, off the levels, blocked at its level or with
    a bad heading, a horizon below 1 or a ``reserved`` of another shape or dtype."""
    hm = np.asarray(world.height_map, dtype=np.float64)
    nx, ny = hm.shape
    alts = tuple(float(z) for z in altitudes)
    L, K = len(alts), int(motion.headings)
    if L < 1 or K < 1:
        raise ValueError(f"need at least one altitude and one heading, got {L} and {K}")
    T = _check_horizon(world.horizon if horizon is None else horizon)
    blocked = hm[:, :, None] >= np.asarray(alts)[None, None, :]  # (nx, ny, L) bool
    sx, sy, sl, sh = _check_start(hm, blocked, alts, K, start)
    free = _free(blocked, T, (sx, sy, sl), reserved)
    moves = np.asarray(motion.translations(world.grid_size), dtype=np.int64).reshape(-1, 2)
    climbs = np.asarray(motion.level_changes(L), dtype=np.int64).reshape(-1)
    turns = np.asarray(motion.heading_changes(), dtype=np.int64).reshape(-1)
    reachable = np.zeros((T, nx, ny, L, K), dtype=bool)
    reachable[0, sx, sy, sl, sh] = True
    for t in range(T - 1):
        turned = np.zeros((nx, ny, L, K), dtype=bool)
        for dh in turns:
            turned |= np.roll(reachable[t], int(dh), axis=3)
        climbed = np.zeros_like(turned)
        for dl in climbs:
            climbed |= _shift_level(turned, int(dl), False, pull=False)
        nxt = np.zeros_like(turned)
        for dx, dy in moves:
            nxt |= _push(climbed, int(dx), int(dy), False)
        reachable[t + 1] = nxt & free[t + 1][..., None]
    return LevelSpace(start=(sx, sy, sl, sh), reachable=_readonly(reachable), free=_readonly(free),
                      moves=_readonly(moves), climbs=_readonly(climbs), turns=_readonly(turns), headings=K,
                      altitudes=alts)


def _check_start(hm: np.ndarray, blocked: np.ndarray, alts: tuple[float, ...], K: int,
                 start: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    arr = np.asarray(start)
    if arr.shape != (4,) or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"start must be four integers (x, y, level, heading), got {start!r}")
    sx, sy, sl, sh = (int(v) for v in arr)
    nx, ny, L = blocked.shape
    if not (0 <= sx < nx and 0 <= sy < ny):
        raise ValueError(f"start cell ({sx}, {sy}) is off the map (x in 0..{nx - 1}, y in 0..{ny - 1})")
    if not 0 <= sl < L:
        raise ValueError(f"start level {sl} out of range 0..{L - 1}")
    if blocked[sx, sy, sl]:
        raise ValueError(f"start cell ({sx}, {sy}) is blocked at level {sl} (height {hm[sx, sy]:g} >= "
                         f"altitude {alts[sl]:g})")
    if not 0 <= sh < K:
        raise ValueError(f"start heading {sh} out of range 0..{K - 1}")
    return sx, sy, sl, sh


def _free(blocked: np.ndarray, T: int, start: tuple[int, int, int], reserved: np.ndarray | None) -> np.ndarray:
    """``(T, nx, ny, L) bool``: not blocked at the level, not reserved; the start at ``t = 0``."""
    nx, ny, L = blocked.shape
    free = np.broadcast_to(~blocked, (T, nx, ny, L)).copy()
    if reserved is not None:
        reserved = np.asarray(reserved)
        if reserved.shape not in ((T, nx, ny), (T, nx, ny, L)):
            raise ValueError(f"reserved must have shape (T, nx, ny) = {(T, nx, ny)} or (T, nx, ny, L) = "
                             f"{(T, nx, ny, L)}, got {reserved.shape}")
        if reserved.dtype != np.bool_:
            raise ValueError(f"reserved must be a bool array, got dtype {reserved.dtype}")
        free &= ~(reserved[..., None] if reserved.ndim == 3 else reserved)
    free[0, start[0], start[1], start[2]] = True
    return free


def solve(space: LevelSpace, reward: np.ndarray, stationary_reward: float = 0.0,
          stationary_rule: str = "paper") -> LevelSolution:
    """The optimal trajectory from ``space.start`` by one backward pass over the DAG.

    ``reward (T, nx, ny, L, K)`` float64 per state (finite where reachable). Objective and errors
    as :func:`greedy_perspectives.mdp.solve`; stationary actions as the module doc says."""
    if stationary_rule not in ("paper", "authors"):
        raise ValueError(f"unknown stationary_rule {stationary_rule!r}; expected one of paper, authors")
    eps = float(stationary_reward)
    if not math.isfinite(eps):
        raise ValueError(f"stationary_reward must be finite, got {stationary_reward!r}")
    reach = space.reachable
    reward = np.asarray(reward)
    if reward.shape != reach.shape:
        raise ValueError(f"reward must have shape (T, nx, ny, L, K) = {reach.shape}, got {reward.shape}")
    reward = reward.astype(np.float64, copy=False)
    if not np.isfinite(reward[reach]).all():
        raise ValueError("reward must be finite on every reachable state")
    actions = space.actions
    bonus = np.where(stationary_flags(actions, stationary_rule == "authors"), eps, 0.0)  # (n_actions,)
    values, policy = _backward(space, reward, bonus)
    value = float(values[(0,) + tuple(space.start)])
    if value == -np.inf:
        raise ValueError(f"no feasible trajectory of {space.horizon} steps from the start state {space.start} "
                         f"(every continuation is blocked or reserved)")
    T, K = space.horizon, space.headings
    traj = np.empty((T, 4), dtype=np.int64)
    taken = np.empty((max(T - 1, 0), 4), dtype=np.int64)
    s = np.array(space.start, dtype=np.int64)
    traj[0] = s
    n_t = len(space.turns)
    for t in range(T - 1):
        pair = int(policy[(t,) + tuple(s)])
        m, c = divmod(pair, len(space.climbs))
        target = s[:3] + np.array([space.moves[m][0], space.moves[m][1], space.climbs[c]])
        a = actions[pair * n_t + _turn(space, values[t + 1], target, int(s[3]))]
        taken[t] = a
        s = s + a
        s[3] %= K
        traj[t + 1] = s
    values.flags.writeable = False
    return LevelSolution(trajectory=_readonly(traj), actions=_readonly(taken), value=value, values=values)


def _backward(space: LevelSpace, reward: np.ndarray, bonus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values ``(T, nx, ny, L, K)`` (``-inf`` unreachable or dead end) and the policy
    ``(T-1, nx, ny, L, K) int64``: the index ``m * n_climbs + c`` of the best (move, level change)
    pair, the first maximum in order; :func:`_turn` picks the turn when the policy is followed.

    The bonus depends on the move and level change only, and a turn's value only on the target
    state, so the maximum is taken in stages: over the turns (``turned[x, y, l, h] = max_j
    V[x, y, l, (h + dh_j) % K]``), then over the (move, level change) pairs of ``bonus + turned``
    at the target. The values are those of one maximum over all actions, bit for bit (adding the
    same bonus keeps the maximum). Step ``t`` is computed over the bounding box of the cells
    reachable at ``t`` only, as :func:`greedy_perspectives.mdp.solve` does (the same values).
    ``policy`` is 0 outside it."""
    reach = space.reachable
    T = reach.shape[0]
    n_m, n_c, n_t = len(space.moves), len(space.climbs), len(space.turns)
    shape = reach.shape[1:]  # (nx, ny, L, K)
    nx, ny = shape[:2]
    r = int(np.abs(space.moves).max()) if n_m else 0  # the longest move, cells
    pair_bonus = bonus.reshape(n_m, n_c, n_t)[:, :, 0].reshape((n_m * n_c,) + (1,) * 4)
    values = np.full(reach.shape, -np.inf, dtype=np.float64)
    policy = np.zeros((max(T - 1, 0),) + shape, dtype=np.int64)
    values[T - 1] = np.where(reach[T - 1], reward[T - 1], -np.inf)
    padded = np.full((n_c, nx + 2 * r, ny + 2 * r) + shape[2:], -np.inf)  # climbed values, -inf off the map
    for t in range(T - 2, -1, -1):
        xs, ys = np.nonzero(reach[t].any(axis=(2, 3)))
        if not len(xs):
            continue  # nothing reachable at t: values stay -inf
        x0, x1, y0, y1 = int(xs.min()), int(xs.max()) + 1, int(ys.min()), int(ys.max()) + 1
        nxt = values[t + 1]
        turned = nxt if n_t == 1 else np.max([np.roll(nxt, -int(dh), axis=3) for dh in space.turns], axis=0)
        q = np.empty((n_m, n_c, x1 - x0, y1 - y0) + shape[2:], dtype=np.float64)  # over the box only
        for c, dl in enumerate(space.climbs):
            padded[c, r:r + nx, r:r + ny] = _shift_level(turned, int(dl), -np.inf, pull=True)  # reads level l + dl
            for m, (dx, dy) in enumerate(space.moves):
                q[m, c] = padded[c, r + x0 + int(dx):r + x1 + int(dx), r + y0 + int(dy):r + y1 + int(dy)]
        flat = q.reshape((n_m * n_c,) + q.shape[2:])  # a view, pairs in action order
        flat += pair_bonus
        k = np.argmax(flat, axis=0)  # first maximum over (move, level change)
        box = (slice(x0, x1), slice(y0, y1))
        values[t][box] = np.where(reach[t][box], reward[t][box] + flat.max(axis=0), -np.inf)
        policy[t][box] = k
    return values, policy


def _turn(space: LevelSpace, nxt: np.ndarray, target: np.ndarray, h: int) -> int:
    """The turn index from source heading ``h`` into ``target = (x, y, level)`` at ``t + 1``: the
    first maximum of ``nxt[x, y, level, (h + dh_j) % K]`` over the turns ``j`` in order."""
    K = space.headings
    row = nxt[int(target[0]), int(target[1]), int(target[2])]  # (K,)
    return int(np.argmax(row[(h + space.turns) % K]))
