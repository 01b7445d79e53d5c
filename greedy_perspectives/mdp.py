"""The single-robot planning MDP: a DAG over discrete states, solved by one backward pass.

Paper section "Single-Robot Planning" (and REFERENCE.md, "Discrete planning model"). A robot's
state is ``(x, y, h, t)``: its cell, its heading ``h`` in ``0..K-1`` and the time step
``t in 0..T-1``. An action ``(dx, dy, dh)`` moves the robot by one of the offsets of
:meth:`MotionModel.translations <greedy_perspectives.scenario.MotionModel.translations>`, turns
it by one of the steps of :meth:`~greedy_perspectives.scenario.MotionModel.heading_changes`
(the heading wraps mod ``K``) and advances ``t`` by 1. Because time only increases the transition
graph is a directed acyclic graph, layered by ``t``:

- :func:`build` runs the paper's breadth-first search from the start state, one layer at a time:
  ``reachable[t + 1]`` is the union, over the actions, of ``reachable[t]`` shifted by the action
  and masked by ``free[t + 1]`` (the cells on the map that are not blocked by the environment,
  ``World.blocked``, and not reserved by other robots at ``t + 1``). The start cell is always
  allowed at ``t = 0``.
- :func:`solve` computes the optimal value-to-go with a single backward pass (backward
  induction, the paper's "one backward pass of value iteration")::

      V[T-1] = reward[T-1]
      V[t]   = reward[t] + max over valid actions a of (R_s(a) + V[t+1][successor(a)])

  and then follows the greedy policy forward from the start. ``R_s`` is the stationary reward of
  paper eq. (stationary): ``epsilon`` for a stationary action and 0 otherwise. Two rules decide
  which actions are stationary: ``"paper"`` (the default) counts an action stationary when it does
  not translate, ``dx == 0 and dy == 0`` (any heading change); ``"authors"`` reproduces the
  authors' C++ check ``dx + dy == 0``, which also rewards the anti-diagonal moves ``(1, -1)`` and
  ``(-1, 1)`` (REFERENCE.md, "Reward").

Tie-break rule (deterministic, part of the contract): among actions of equal value the first one
wins in the order moves-major, turns-minor, where the moves are in ``MotionModel.translations``
order (stay first, then by squared length, then dx, then dy) and the turns in
``MotionModel.heading_changes`` order (0, -1, +1, -2, ...). It is implemented with ``np.argmax``
over the stacked action values (the first maximum wins), without tolerances, so the same inputs
give bit-identical outputs. With an all-zero reward the robot therefore stays put with its
heading unchanged.

Everything is vectorised over dense ``(T, nx, ny, K)`` arrays: the only Python loops run over the
time steps and over the actions (27 for the paper's motion model), never over states. The cost is
``O(T * n_actions * nx * ny * K)`` for :func:`build`; :func:`solve` computes step ``t`` only over
the bounding box of the cells reachable at ``t`` (for a receding window of 8 steps from one start
that is about a tenth of Split's map; the values are the same bit for bit). The number of reachable
states is ``O(T^3)`` (paper section "Time Scaling Analysis").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .scenario import MotionModel, World

__all__ = ["StateSpace", "Solution", "build", "reachable_union", "solve", "STATIONARY_RULES"]

#: Names of the stationary rules accepted by :func:`solve`.
STATIONARY_RULES = ("paper", "authors")


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class StateSpace:
    """Reachable states of one robot: the MDP's DAG, stored densely.

    The edges are implicit: from a reachable state at ``t < T-1`` every action of
    :attr:`actions` whose target cell is on the map and ``free[t + 1]`` leads to a reachable state
    at ``t + 1``.
    """

    start: tuple[int, int, int]  # (x, y, heading) at t = 0
    reachable: np.ndarray  # (T, nx, ny, K) bool, read-only
    free: np.ndarray  # (T, nx, ny) bool, read-only: cells the robot may occupy at each step
    moves: np.ndarray  # (n_moves, 2) int64, read-only: (dx, dy), MotionModel.translations order
    turns: np.ndarray  # (n_turns,) int64, read-only: dh, MotionModel.heading_changes order
    headings: int  # K

    @property
    def horizon(self) -> int:
        """``T``, the number of time steps (states at ``t = 0..T-1``)."""
        return int(self.reachable.shape[0])

    @property
    def shape(self) -> tuple[int, int]:
        """``(nx, ny)``, the map size in cells."""
        return (int(self.reachable.shape[1]), int(self.reachable.shape[2]))

    @property
    def n_states(self) -> int:
        """Number of reachable states ``(x, y, h, t)`` over all time steps."""
        return int(np.count_nonzero(self.reachable))

    @property
    def actions(self) -> np.ndarray:
        """``(n_moves * n_turns, 3) int64`` actions ``(dx, dy, dh)`` in tie-break order (moves-major)."""
        n_m, n_t = len(self.moves), len(self.turns)
        out = np.empty((n_m * n_t, 3), dtype=np.int64)
        out[:, :2] = np.repeat(self.moves, n_t, axis=0)
        out[:, 2] = np.tile(self.turns, n_m)
        return _readonly(out)

    def states(self, t: int) -> np.ndarray:
        """``(n, 3) int64`` states ``(x, y, h)`` reachable at step ``t``, in C order of ``np.nonzero``."""
        t = int(t)
        if not 0 <= t < self.horizon:
            raise ValueError(f"time step {t} out of range 0..{self.horizon - 1}")
        return np.argwhere(self.reachable[t]).astype(np.int64, copy=False)

    def all_states(self) -> np.ndarray:
        """``(n_states, 4) int64`` states ``(x, y, h, t)``, ordered by ``t`` then C order."""
        txyh = np.argwhere(self.reachable).astype(np.int64, copy=False)  # (n, 4): t, x, y, h
        return np.ascontiguousarray(txyh[:, [1, 2, 3, 0]])


@dataclass(frozen=True, eq=False)
class Solution:
    """The optimal single-robot plan from the start state, and the value function behind it."""

    trajectory: np.ndarray  # (T, 3) int64, read-only: states (x, y, h); trajectory[0] == start
    actions: np.ndarray  # (T-1, 3) int64, read-only: (dx, dy, dh) taken from trajectory[t]
    value: float  # optimal objective from the start: sum_t reward[t, x_t] + stationary rewards
    values: np.ndarray  # (T, nx, ny, K) float64, read-only: optimal value-to-go, -inf where unreachable


# ----------------------------------------------------------------------------------------------
# Shifting helpers: move a dense (nx, ny, ...) array by a cell offset, filling with a constant.
# ----------------------------------------------------------------------------------------------


def _axis_slices(d: int, n: int) -> tuple[slice, slice]:
    """Slices ``(src, dst)`` along one axis so that ``dst[i] = src[i - d]`` for in-range ``i``."""
    if d >= 0:
        return slice(0, max(n - d, 0)), slice(min(d, n), n)
    return slice(min(-d, n), n), slice(0, max(n + d, 0))


def _push(a: np.ndarray, dx: int, dy: int, fill: float | bool) -> np.ndarray:
    """``out[x + dx, y + dy] = a[x, y]`` (forward shift); cells with no source get ``fill``."""
    out = np.full_like(a, fill)
    sx, tx = _axis_slices(dx, a.shape[0])
    sy, ty = _axis_slices(dy, a.shape[1])
    out[tx, ty] = a[sx, sy]
    return out


# ----------------------------------------------------------------------------------------------
# Build
# ----------------------------------------------------------------------------------------------


def build(world: World, motion: MotionModel, start: tuple[int, int, int], horizon: int | None = None,
          reserved: np.ndarray | None = None) -> StateSpace:
    """Reachable states of one robot from ``start`` (breadth-first over time, by array shifts).

    ``start`` is the discrete state ``(x, y, heading)`` at ``t = 0`` (e.g. a row of
    :meth:`Scenario.start_states <greedy_perspectives.scenario.Scenario.start_states>`). ``horizon``
    is the number of time steps ``T`` (default ``world.horizon``). ``reserved`` is an optional
    ``(T, nx, ny) bool`` array of cells other robots hold at each step (inter-robot constraints);
    a move is valid iff its target cell is on the map, not ``world.blocked`` and not
    ``reserved[t + 1]``. The start cell is always allowed at ``t = 0``, even when reserved; keeping
    the problem feasible after that is the caller's business (a dead end gets value ``-inf`` in
    :func:`solve`).

    Raises ``ValueError`` for a start off the map, in a blocked cell or with a heading outside
    ``0..K-1``, a horizon below 1, or a ``reserved`` array of the wrong shape.
    """
    blocked = np.asarray(world.blocked, dtype=bool)  # (nx, ny) bool
    nx, ny = blocked.shape
    K = int(motion.headings)
    if K < 1:
        raise ValueError(f"motion.headings must be >= 1, got {K}")
    T = _check_horizon(world.horizon if horizon is None else horizon)
    sx, sy, sh = _check_start(world, blocked, K, start)
    free = _free_cells(blocked, T, (sx, sy), reserved)

    moves, turns = _actions(world, motion)
    reachable = np.zeros((T, nx, ny, K), dtype=bool)  # (T, nx, ny, K) bool
    reachable[0, sx, sy, sh] = True
    _spread(reachable, free, moves, turns)

    return StateSpace(
        start=(sx, sy, sh),
        reachable=_readonly(reachable),
        free=_readonly(free),
        moves=_readonly(moves),
        turns=_readonly(turns),
        headings=K,
    )


def reachable_union(world: World, motion: MotionModel, starts: np.ndarray, horizon: int) -> np.ndarray:
    """``(T, nx, ny, K) bool``: the states reachable from any of ``starts`` (``(n, 3)`` int
    ``x, y, heading``, each checked as :func:`build` checks its start) with no cell reserved; the
    union of the ``reachable`` arrays of :func:`build` from each start, in one pass."""
    blocked = np.asarray(world.blocked, dtype=bool)  # (nx, ny) bool
    nx, ny = blocked.shape
    K = int(motion.headings)
    T = _check_horizon(horizon)
    reachable = np.zeros((T, nx, ny, K), dtype=bool)
    for start in np.asarray(starts).reshape(-1, 3):
        sx, sy, sh = _check_start(world, blocked, K, tuple(start))
        reachable[0, sx, sy, sh] = True
    moves, turns = _actions(world, motion)
    _spread(reachable, np.broadcast_to(~blocked, (T, nx, ny)), moves, turns)
    return reachable


def _actions(world: World, motion: MotionModel) -> tuple[np.ndarray, np.ndarray]:
    """``(moves (n_moves, 2) int64 cells, turns (n_turns,) int64 heading steps)`` of the motion model."""
    moves = np.asarray(motion.translations(world.grid_size), dtype=np.int64).reshape(-1, 2)
    turns = np.asarray(motion.heading_changes(), dtype=np.int64).reshape(-1)
    return moves, turns


def _spread(reachable: np.ndarray, free: np.ndarray, moves: np.ndarray, turns: np.ndarray) -> None:
    """Fill ``reachable (T, nx, ny, K) bool`` layer by layer from its layer 0 (in place): a state
    at ``t + 1`` is reachable when some action leads to it from a reachable state at ``t`` and its
    cell is ``free[t + 1]`` (``free (T, nx, ny) bool``)."""
    T, nx, ny, K = reachable.shape
    # Turns first, then moves, each as slices (views) of padded copies, not shifted copies:
    # turned[..., h] = OR over dh of reachable[t][..., (h - dh) % K], headings repeated in `twice`;
    # reachable[t + 1][x, y] = OR over (dx, dy) of turned[x - dx, y - dy], False off the map.
    r = int(np.abs(moves).max()) if len(moves) else 0  # the longest move, cells
    offsets = [(-int(dh)) % K for dh in turns]
    twice = np.zeros((nx, ny, 2 * K), dtype=bool)  # (nx, ny, 2K) bool
    padded = np.zeros((nx + 2 * r, ny + 2 * r, K), dtype=bool)  # (nx+2r, ny+2r, K) bool: turned
    turned = padded[r:r + nx, r:r + ny]
    for t in range(T - 1):
        twice[..., :K] = reachable[t]
        twice[..., K:] = reachable[t]
        turned[...] = twice[..., offsets[0]:offsets[0] + K] if offsets else False
        for o in offsets[1:]:
            turned |= twice[..., o:o + K]
        nxt = reachable[t + 1]
        for dx, dy in moves:
            nxt |= padded[r - int(dx):r - int(dx) + nx, r - int(dy):r - int(dy) + ny]
        nxt &= free[t + 1][:, :, None]


def _check_horizon(T: object) -> int:
    """``T`` as an int >= 1, else ValueError."""
    if isinstance(T, bool) or not isinstance(T, (int, np.integer)):
        raise ValueError(f"horizon must be an integer, got {T!r}")
    T = int(T)
    if T < 1:
        raise ValueError(f"horizon must be >= 1, got {T}")
    return T


def _check_start(world: World, blocked: np.ndarray, K: int, start: tuple[int, int, int]) -> tuple[int, int, int]:
    """``start`` as ``(x, y, heading)`` ints on a free cell of the map, else ValueError."""
    nx, ny = blocked.shape
    start_arr = np.asarray(start)
    if start_arr.shape != (3,) or not np.issubdtype(start_arr.dtype, np.integer):
        raise ValueError(f"start must be three integers (x, y, heading), got {start!r}")
    sx, sy, sh = (int(v) for v in start_arr)
    if not (0 <= sx < nx and 0 <= sy < ny):
        raise ValueError(f"start cell ({sx}, {sy}) is off the map (x in 0..{nx - 1}, y in 0..{ny - 1})")
    if blocked[sx, sy]:
        raise ValueError(f"start cell ({sx}, {sy}) is blocked (height {world.height_map[sx, sy]:g} >= "
                         f"flight altitude {world.flight_altitude:g})")
    if not 0 <= sh < K:
        raise ValueError(f"start heading {sh} out of range 0..{K - 1}")
    return sx, sy, sh


def _free_cells(blocked: np.ndarray, T: int, start_cell: tuple[int, int], reserved: np.ndarray | None) -> np.ndarray:
    """``(T, nx, ny) bool`` cells the robot may occupy: not blocked, not ``reserved`` (checked:
    shape ``(T, nx, ny)``, dtype bool); the start cell always at ``t = 0``."""
    nx, ny = blocked.shape
    free = np.broadcast_to(~blocked, (T, nx, ny)).copy()  # (T, nx, ny) bool
    if reserved is not None:
        reserved = np.asarray(reserved)
        if reserved.shape != (T, nx, ny):
            raise ValueError(f"reserved must have shape (T, nx, ny) = {(T, nx, ny)}, got {reserved.shape}")
        if reserved.dtype != np.bool_:
            raise ValueError(f"reserved must be a bool array, got dtype {reserved.dtype}")
        free &= ~reserved
    free[0, start_cell[0], start_cell[1]] = True  # the start cell is always allowed at t = 0
    return free


# ----------------------------------------------------------------------------------------------
# Solve
# ----------------------------------------------------------------------------------------------


def _stationary_mask(actions: np.ndarray, rule: str) -> np.ndarray:
    """``(n_actions,) bool``: which actions ``(dx, dy, dh)`` earn the stationary reward."""
    if rule == "paper":
        return (actions[:, 0] == 0) & (actions[:, 1] == 0)
    if rule == "authors":
        return actions[:, 0] + actions[:, 1] == 0
    raise ValueError(f"unknown stationary_rule {rule!r}; expected one of {', '.join(STATIONARY_RULES)}")


def solve(space: StateSpace, reward: np.ndarray, stationary_reward: float = 0.0,
          stationary_rule: str = "paper") -> Solution:
    """The optimal trajectory from ``space.start`` by one backward pass over the DAG.

    ``reward`` is the ``(T, nx, ny, K) float64`` per-state reward; only the reachable entries are
    read (they must be finite). Every stationary action (``stationary_rule``: ``"paper"``,
    ``dx == dy == 0``; or ``"authors"``, ``dx + dy == 0``, the authors' C++ rule) earns
    ``stationary_reward``. The objective of a trajectory is
    ``sum_{t=0}^{T-1} reward[t, x_t, y_t, h_t] + sum_{t=0}^{T-2} R_s(a_t)``.

    Tie-break rule: among actions of equal value the first wins in the order moves-major,
    turns-minor, where the moves are in ``MotionModel.translations`` order (stay first, then by
    squared length, then dx, then dy) and the turns in ``MotionModel.heading_changes`` order
    (0, -1, +1, ...). It is ``np.argmax`` over the stacked action values (first maximum wins, no
    tolerance), so the same inputs give bit-identical outputs.

    ``values[t]`` is the optimal value-to-go of each state at ``t`` (reward from ``t`` to ``T-1``
    included); it is ``-inf`` for unreachable states and for reachable dead ends (states from
    which no valid continuation to ``T-1`` exists). Raises ``ValueError`` for a reward of the wrong
    shape or with non-finite reachable entries, a non-finite stationary reward, an unknown rule,
    or when no feasible trajectory of ``T`` steps leaves the start.
    """
    reach = space.reachable  # (T, nx, ny, K) bool
    T = reach.shape[0]
    actions = space.actions  # (n_actions, 3) int64, tie-break order
    stationary = _stationary_mask(actions, stationary_rule)  # (n_actions,) bool
    eps = float(stationary_reward)
    if not math.isfinite(eps):
        raise ValueError(f"stationary_reward must be finite, got {stationary_reward!r}")
    reward = _check_reward(reward, reach)
    bonus = np.where(stationary, eps, 0.0)  # (n_actions,) float64
    values, policy = _backward(space, reward, bonus)

    sx, sy, sh = space.start
    value = float(values[0, sx, sy, sh])
    if value == -np.inf:
        raise ValueError(f"no feasible trajectory of {T} steps from the start state {space.start} "
                         f"(every continuation is blocked or reserved)")
    trajectory, taken = _follow(space, actions, policy)
    values.flags.writeable = False
    return Solution(trajectory=_readonly(trajectory), actions=_readonly(taken), value=value, values=values)


def _check_reward(reward: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """``reward`` as float64 of ``reach``'s shape, finite on every reachable state, else ValueError."""
    reward = np.asarray(reward)
    if reward.shape != reach.shape:
        raise ValueError(f"reward must have shape (T, nx, ny, K) = {reach.shape}, got {reward.shape}")
    if not np.issubdtype(reward.dtype, np.number) or np.issubdtype(reward.dtype, np.complexfloating):
        raise ValueError(f"reward must be a real array, got dtype {reward.dtype}")
    reward = reward.astype(np.float64, copy=False)
    if not np.isfinite(reward[reach]).all():
        raise ValueError("reward must be finite on every reachable state")
    return reward


def _backward(space: StateSpace, reward: np.ndarray, bonus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Backward induction: ``values (T, nx, ny, K) float64`` (``-inf`` where unreachable or a dead
    end) and ``policy (T-1, nx, ny, K) int64`` (the best action index, first maximum wins; 0 where
    unreachable).

    Step ``t`` is computed only over the bounding box of ``reachable[t]`` (a window plan from one
    start reaches a small part of the map early on), from ``V[t+1]`` padded with ``-inf`` around
    the map and with its headings repeated, so that each action's successor values are a view
    (no copy) and ``q[a] = bonus[a] + V[t+1][x+dx, y+dy, (h+dh) % K]`` is one addition: the same
    operations, in the same order, as over the whole map, so the values are the same bit for bit.
    """
    reach = space.reachable
    T, nx, ny, K = reach.shape
    turns = [int(dh) % K for dh in space.turns]  # a turn dh reads headings (h + dh) % K: offset dh % K
    n_turns = len(turns)
    r = int(np.abs(space.moves).max()) if len(space.moves) else 0  # the longest move, cells
    values = np.full((T, nx, ny, K), -np.inf, dtype=np.float64)  # (T, nx, ny, K) float64
    policy = np.zeros((max(T - 1, 0), nx, ny, K), dtype=np.int64)  # (T-1, nx, ny, K) action index
    values[T - 1] = np.where(reach[T - 1], reward[T - 1], -np.inf)
    padded = np.full((nx + 2 * r, ny + 2 * r, 2 * K), -np.inf)  # (nx+2r, ny+2r, 2K): V[t+1], -inf off the map
    for t in range(T - 2, -1, -1):
        xs, ys = np.nonzero(reach[t].any(axis=2))
        if not len(xs):
            continue  # nothing reachable at t: values stay -inf
        x0, x1, y0, y1 = int(xs.min()), int(xs.max()) + 1, int(ys.min()), int(ys.max()) + 1
        padded[r:r + nx, r:r + ny, :K] = values[t + 1]
        padded[r:r + nx, r:r + ny, K:] = values[t + 1]
        q = np.empty((len(bonus), x1 - x0, y1 - y0, K), dtype=np.float64)  # (n_actions, bx, by, K)
        for m, (dx, dy) in enumerate(space.moves):
            succ = padded[r + x0 + int(dx):r + x1 + int(dx), r + y0 + int(dy):r + y1 + int(dy)]
            for j, s in enumerate(turns):
                a = m * n_turns + j
                np.add(bonus[a], succ[:, :, s:s + K], out=q[a])
        best = np.argmax(q, axis=0)  # (bx, by, K) int64: first maximum wins (the tie-break rule)
        best_q = np.take_along_axis(q, best[None], axis=0)[0]  # (bx, by, K) float64
        box = (slice(x0, x1), slice(y0, y1))
        values[t][box] = np.where(reach[t][box], reward[t][box] + best_q, -np.inf)
        policy[t][box] = best
    return values, policy


def _follow(space: StateSpace, actions: np.ndarray, policy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The greedy policy followed forward from the start: ``(T, 3)`` states, ``(T-1, 3)`` actions."""
    T, K = space.horizon, space.headings
    trajectory = np.empty((T, 3), dtype=np.int64)  # (T, 3) int64
    taken = np.empty((max(T - 1, 0), 3), dtype=np.int64)  # (T-1, 3) int64
    x, y, h = space.start
    trajectory[0] = (x, y, h)
    for t in range(T - 1):
        dx, dy, dh = (int(v) for v in actions[policy[t, x, y, h]])
        taken[t] = (dx, dy, dh)
        x, y, h = x + dx, y + dy, (h + dh) % K
        trajectory[t + 1] = (x, y, h)
    return trajectory, taken
