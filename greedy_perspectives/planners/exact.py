"""The exact joint optimum of a small team: dynamic programming over the robots' joint state.

Same objective as the sequential planner (:mod:`.sequential`, paper eq. reward): the view reward
``sum_t sum_f sqrt(sum_i d_i(s_i(t), f))`` of the whole team plus the stationary reward ``epsilon``
of every robot's stationary action, maximised over *all* robots' trajectories jointly instead of
one robot after the other. With inter-robot constraints, joint states where two robots share a
cell at the same step are excluded (the paper's rule; with the compat flag ``start_cells`` each
robot also avoids every other robot's start cell at every step, as the sequential planner does
then). The camera of every robot is its own (the ``shared_camera_cache`` quirk is a property of the
authors' sequential runs and is not reproduced here).

Method. Each robot's reachable states per step come from :func:`greedy_perspectives.mdp.build`
(``n_i(t)`` states at step ``t``) with a successor table ``(n_i(t), n_actions)`` into step
``t + 1`` (-1 where the move leaves the map or hits a blocked cell). The joint value at step ``t``
is a dense array of shape ``(n_0(t), ..., n_{N-1}(t))``, ``-inf`` where infeasible::

    V[T-1] = R[T-1]
    V[t]   = R[t] + max_{a_0} (b_0[a_0] + max_{a_1} (b_1[a_1] + ... V[t+1][succ_0[a_0], succ_1[a_1], ...]))

where ``R[t]`` is the joint view reward (``-inf`` on colliding joint states) and ``b_i`` the
stationary bonus. The maxima are taken one robot's axis at a time (last robot first), so a step
costs ``n_actions`` gathers per robot, with no per-state Python loop.

Altitude levels (``motion.altitudes``): each robot's states are ``(x, y, level, heading)``
(:mod:`greedy_perspectives.mdp_levels`); two robots collide in the same cell at any level, or
under ``planner.inter_robot: cell-and-level`` in the same cell at the same level.

Tie-break rule (deterministic): among joint actions of equal value the first wins in lexicographic
order of ``(a_0, a_1, ...)``, each robot's actions in the single-robot order of
:attr:`greedy_perspectives.mdp.StateSpace.actions` (stay first; ``np.argmax``, no tolerance).

Size guard: the joint state count ``sum_t prod_i n_i(t)`` must not exceed ``limit`` (default
:data:`JOINT_STATE_LIMIT`), checked before any view is rendered; ``ValueError`` naming both
numbers otherwise. Two robots on the paper's small maps over a few steps fit; three fit on tiny
maps or short horizons.
"""

from __future__ import annotations

import time

import numpy as np

from ..oracle.protocol import DensityOracle
from ..rewards import view_reward
from ..scenario import Scenario
from . import levels
from .compat import compat_flags
from .result import PlanResult, RobotPlan

__all__ = ["plan_exact", "JOINT_STATE_LIMIT"]

#: Joint states (summed over steps) the exact planner accepts: their values are kept in float64
#: (8 bytes each: 160 MB at the limit), and one step's temporaries are a few times its layer.
JOINT_STATE_LIMIT = 20_000_000
_CHUNK = 1 << 16  # joint states whose view reward is computed per numpy batch


def _successors(space: levels.Space, actions: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per step ``t``: the states ``(n_t, 3)`` x, y, h (``(n_t, 4)`` x, y, level, h with levels),
    and for ``t < T-1`` the successor table ``(n_t, n_actions) int64`` (index into step ``t + 1``'s
    states, -1 where invalid). Actions are ``(dx, dy, [dl,] dh)``: every column but the heading
    shifts (padded by the longest shift, so a move off the map or the levels reads -1), the
    heading wraps mod ``K``."""
    T, *dims, K = space.reachable.shape
    layers = [space.states(t) for t in range(T)]
    m = int(np.abs(actions[:, :-1]).max(initial=0))  # padding around the map: the longest move
    succ = []
    for t in range(T - 1):
        index = np.full(tuple(n + 2 * m for n in dims) + (K,), -1, dtype=np.int64)
        nxt = layers[t + 1]
        index[tuple(nxt[:, :-1].T + m) + (nxt[:, -1],)] = np.arange(len(nxt))
        s = layers[t]
        table = np.empty((len(s), len(actions)), dtype=np.int64)
        for a, act in enumerate(actions):
            table[:, a] = index[tuple((s[:, :-1] + act[:-1]).T + m) + ((s[:, -1] + act[-1]) % K,)]
        succ.append(table)
    return layers, succ


def _joint_reward(dens: list[np.ndarray], cells: list[np.ndarray], constraints: bool) -> np.ndarray:
    """``(n_0, ..., n_{N-1}) float64``: ``sum_f sqrt(sum_i dens[i][s_i, f])``; ``-inf`` where two
    robots share a place (``cells[i] (n_i, 2)`` cells, or ``(n_i, 3)`` cells and levels under
    ``cell-and-level``) when ``constraints``."""
    shape = tuple(len(d) for d in dens)
    total = int(np.prod(shape))
    flat = np.empty(total, dtype=np.float64)
    for s in range(0, total, _CHUNK):
        idx = np.unravel_index(np.arange(s, min(s + _CHUNK, total)), shape)
        acc = dens[0][idx[0]].copy()
        for i in range(1, len(dens)):
            acc += dens[i][idx[i]]
        flat[s:s + len(acc)] = np.sqrt(acc).sum(axis=1)
    out = flat.reshape(shape)
    if constraints:
        n = len(dens)
        for i in range(n):
            for j in range(i + 1, n):
                same = (cells[i][:, None, :] == cells[j][None, :, :]).all(axis=2)  # (n_i, n_j)
                view = [1] * n
                view[i], view[j] = len(cells[i]), len(cells[j])
                out = np.where(same.reshape(view), -np.inf, out)
    return out


def _max_over_actions(W: np.ndarray, axis: int, succ: np.ndarray, bonus: np.ndarray) -> np.ndarray:
    """``max_a (bonus[a] + W.take(succ[:, a], axis))``: robot ``axis``'s step backwards."""
    pad = [(0, 0)] * W.ndim
    pad[axis] = (0, 1)
    Wp = np.pad(W, pad, constant_values=-np.inf)  # index -1 reads the -inf slice
    best = np.full(W.shape[:axis] + (len(succ),) + W.shape[axis + 1:], -np.inf)
    for a in range(succ.shape[1]):
        np.maximum(best, bonus[a] + np.take(Wp, succ[:, a], axis=axis), out=best)
    return best


def _guard(layers: list[list[np.ndarray]], limit: int) -> int:
    T = len(layers[0])
    total = sum(int(np.prod([len(lay[t]) for lay in layers], dtype=np.float64)) for t in range(T))
    if total > limit:
        sizes = ", ".join(str(sum(len(x) for x in lay)) for lay in layers)
        raise ValueError(f"exact planner: {total:,} joint states (per-robot reachable states {sizes}, multiplied "
                         f"per time step and summed over {T} steps) exceed the limit of {limit:,}; use fewer "
                         f"robots, a shorter horizon or a smaller map, or another planner")
    return total


def _forward(V: list[np.ndarray], succ: list[list[np.ndarray]], bonus: list[np.ndarray]) -> list[tuple[int, ...]]:
    """The optimal joint state indices per step from the start (index 0 of every robot at t = 0),
    first maximum in lexicographic order of the robots' actions (module doc)."""
    n = len(succ)
    j: tuple[int, ...] = (0,) * n
    path = [j]
    for t in range(len(V) - 1):
        Vp = np.pad(V[t + 1], [(0, 1)] * n, constant_values=-np.inf)
        q = Vp[np.ix_(*[succ[i][t][j[i]] for i in range(n)])]  # (n_actions,) * n
        for i in range(n - 1, -1, -1):  # the backward pass's summation order: last robot first
            shape = [1] * n
            shape[i] = len(bonus[i])
            q = bonus[i].reshape(shape) + q
        acts = np.unravel_index(int(np.argmax(q)), q.shape)
        j = tuple(int(succ[i][t][j[i], acts[i]]) for i in range(n))
        path.append(j)
    return path


def plan_exact(scenario: Scenario, oracle: DensityOracle, start: int = 0, constraints: bool | None = None,
               compat: str = "paper", limit: int = JOINT_STATE_LIMIT) -> PlanResult:
    """The optimal joint plan of all the scenario's robots on start configuration ``start``.

    ``constraints``: inter-robot collision constraints (default: the scenario's planner setting).
    ``ValueError`` when the joint state count exceeds ``limit`` (before any rendering), or when no
    collision-free joint plan exists.
    """
    t_start = time.perf_counter()
    stats0 = (oracle.stats.hits, oracle.stats.misses, oracle.stats.render_seconds)
    flags = compat_flags(compat)
    if constraints is None:
        constraints = scenario.planner.inter_robot_constraints
    constraints = bool(constraints)
    eps = float(scenario.planner.stationary_reward)
    starts = levels.start_rows(scenario, start)  # (N, 3) x, y, h or (N, 4) x, y, level, h
    N, T = len(starts), scenario.horizon
    spaces, layers, succ = [], [], []
    for i in range(N):
        reserved = None
        if constraints and flags.start_cells:
            reserved = levels.empty_reserved(scenario)
            for row in np.delete(starts, i, axis=0):
                levels.reserve_cell(reserved, row)
        space = levels.build_space(scenario, starts[i], reserved=reserved)
        lay, suc = _successors(space, space.actions)
        spaces.append(space)
        layers.append(lay)
        succ.append(suc)
    build_s = time.perf_counter() - t_start
    joint = _guard(layers, limit)
    actions = spaces[0].actions  # the same motion model for every robot
    b = np.where(levels.stationary(actions, flags.stationary), eps, 0.0)  # (n_actions,) float64
    bonus = [b] * N
    dens = [[levels.densities(oracle, scenario, i, np.column_stack([lay[t], np.full(len(lay[t]), t)]))
             for t in range(T)] for i, lay in enumerate(layers)]  # per robot, per step: (n_i(t), F) float32
    place = 3 if levels.per_level(scenario) else 2  # columns two robots may not share
    t0 = time.perf_counter()
    V: list[np.ndarray] = [np.empty(0)] * T
    for t in range(T - 1, -1, -1):
        R = _joint_reward([d[t].astype(np.float64) for d in dens], [lay[t][:, :place] for lay in layers], constraints)
        if t == T - 1:
            V[t] = R
            continue
        W = V[t + 1]
        for i in range(N - 1, -1, -1):
            W = _max_over_actions(W, i, succ[i][t], bonus[i])
        V[t] = R + W
    value = float(V[0].reshape(-1)[0])
    if value == -np.inf:
        raise ValueError(f"exact planner: no collision-free joint plan of {T} steps from start configuration {start}")
    path = _forward(V, succ, bonus)
    solve_s = time.perf_counter() - t0
    robots = []
    for i in range(N):
        traj = np.array([layers[i][t][path[t][i]] for t in range(T)], dtype=np.int64)  # (T, 3 | 4)
        d = np.stack([dens[i][t][path[t][i]] for t in range(T)])  # (T, F) float32
        r = scenario.robots[i]
        robots.append(RobotPlan(name=r.name, camera=r.camera, poses=levels.poses(scenario, traj),
                                densities=d, states=traj,
                                stationary=levels.stationary(np.diff(traj, axis=0), flags.stationary),
                                states_explored=spaces[i].n_states))
    stationary = eps * float(sum(int(r.stationary.sum()) for r in robots if r.stationary is not None))
    st = oracle.stats
    timings = {"render": st.render_seconds - stats0[2], "build": build_s, "solve": solve_s,
               "total": time.perf_counter() - t_start}
    return PlanResult(scenario=scenario.name, planner="exact", start=start, compat=compat, robots=tuple(robots),
                      view_reward=np.asarray(view_reward(np.stack([r.densities for r in robots], axis=1)),
                                             dtype=np.float64),
                      stationary_reward=stationary, timings=timings,
                      cache={"hits": st.hits - stats0[0], "misses": st.misses - stats0[1]},
                      info={"constraints": constraints, "joint_states": joint, "limit": limit, "value": value},
                      robots_counted=scenario.n_robots)
