"""Planning states with or without altitude levels, behind one set of small functions.

A scenario without ``motion.altitudes`` plans on the paper's states ``(x, y, heading)`` with
:mod:`greedy_perspectives.mdp`, exactly as before altitude levels existed (same code, same numbers,
same oracle keys). A scenario with them plans on ``(x, y, level, heading)`` with
:mod:`greedy_perspectives.mdp_levels`. The planners call only the functions below, which dispatch
on :func:`has_levels`, so they carry no if-chains of their own:

- :func:`start_rows`: the start states of a configuration (``(N, 3)`` or ``(N, 4)`` int64);
- :func:`build_space` / :func:`solve_space`: the MDP of one robot;
- :func:`densities`: the oracle's answers for states with their time step in the last column.
  All levels are one ``densities`` query, each state at its level's altitude (the oracle keeps
  a dense memo per altitude; the flight altitude's is keyed as without levels);
- :func:`poses`: states to poses ``x, y, z, yaw`` (z: the level's altitude);
- :func:`stationary`: which actions earn the stationary reward;
- :func:`occupied`: what a robot's trajectory reserves for the others (``planner.inter_robot``).
"""

from __future__ import annotations

import numpy as np

from .. import mdp, mdp_levels
from ..camera import state_poses
from ..oracle.protocol import DensityOracle
from ..scenario import Scenario

__all__ = ["has_levels", "start_rows", "build_space", "solve_space", "densities", "poses", "stationary",
           "occupied", "reserve_cell", "check_supported"]

Space = mdp.StateSpace | mdp_levels.LevelSpace
Solution = mdp.Solution | mdp_levels.LevelSolution


def has_levels(scenario: Scenario) -> bool:
    """Whether the scenario plans over altitude levels (``motion.altitudes`` given)."""
    return bool(scenario.motion.altitudes)


def check_supported(scenario: Scenario, planner: str) -> None:
    """``ValueError`` for a planner that does not plan over altitude levels on a scenario that has them."""
    if has_levels(scenario):
        raise ValueError(f"planner {planner!r} does not plan over altitude levels; scenario {scenario.name!r} "
                         f"has motion.altitudes {list(scenario.motion.altitudes)} (use sequential, nocol, "
                         f"round-robin or exact, or a single altitude)")


def start_rows(scenario: Scenario, k: int) -> np.ndarray:
    """``(N, 3) int64`` ``x, y, heading`` or, with levels, ``(N, 4) int64`` ``x, y, level, heading``."""
    st = scenario.start_states(k)
    if not has_levels(scenario):
        return st
    return np.column_stack([st[:, :2], scenario.start_levels(k), st[:, 2]]).astype(np.int64)


def build_space(scenario: Scenario, start: np.ndarray, reserved: np.ndarray | None = None,
                horizon: int | None = None) -> Space:
    """One robot's reachable states from the start row ``start`` (see :func:`start_rows`)."""
    s = tuple(int(v) for v in start)
    if has_levels(scenario):
        return mdp_levels.build(scenario.world, scenario.motion, scenario.altitudes, s, horizon, reserved)  # type: ignore[arg-type]
    return mdp.build(scenario.world, scenario.motion, s, horizon, reserved)  # type: ignore[arg-type]


def solve_space(space: Space, reward: np.ndarray, eps: float, rule: str) -> Solution:
    """The optimal trajectory of ``space`` under ``reward`` (shape ``space.reachable.shape``)."""
    if isinstance(space, mdp_levels.LevelSpace):
        return mdp_levels.solve(space, reward, eps, rule)
    return mdp.solve(space, reward, eps, rule)


def index_of(states: np.ndarray) -> tuple[np.ndarray, ...]:
    """The dense-array index ``(t, x, y, [level,] heading)`` of states with ``t`` last."""
    return (states[:, -1],) + tuple(states[:, :-1].T)


def densities(oracle: DensityOracle, scenario: Scenario, robot: int, states: np.ndarray) -> np.ndarray:
    """``(n, F) float32`` px/m^2 of ``robot`` from states ``(n, 4)`` ``x, y, heading, t`` or
    ``(n, 5)`` ``x, y, level, heading, t``: one query, each row at its level's altitude (module doc)."""
    states = np.asarray(states, dtype=np.int64)
    if states.shape[1] == 4:
        return oracle.densities(robot, states)
    altitude = np.asarray(scenario.altitudes, dtype=np.float64)[states[:, 2]]
    return oracle.densities(robot, states[:, [0, 1, 3, 4]], altitude=altitude)


def poses(scenario: Scenario, states: np.ndarray) -> np.ndarray:
    """``(n, 4) float64`` poses ``x, y, z, yaw`` (m, m, m, rad) of states ``(n, 3 | 4 [+ t])`` as
    :func:`start_rows` lays them out: the cell centre, at the level's altitude with levels."""
    states = np.asarray(states)
    K = scenario.motion.headings
    if not has_levels(scenario):
        return state_poses(scenario.world, K, states)
    out = state_poses(scenario.world, K, states[:, [0, 1, 3]])
    out[:, 2] = np.asarray(scenario.altitudes, dtype=np.float64)[states[:, 2]]
    return out


def stationary(actions: np.ndarray, authors: bool) -> np.ndarray:
    """``(n,) bool`` stationary actions among ``(n, 3)`` ``dx, dy, dh`` or ``(n, 4)`` ``dx, dy, dl, dh``."""
    a = np.asarray(actions)
    if a.shape[1] == 4:
        return mdp_levels.stationary_flags(a, authors)
    return (a[:, 0] + a[:, 1] == 0) if authors else (a[:, 0] == 0) & (a[:, 1] == 0)


def per_level(scenario: Scenario) -> bool:
    """Whether reservations are per level (``planner.inter_robot: cell-and-level`` with levels)."""
    return has_levels(scenario) and scenario.planner.inter_robot == "cell-and-level"


def empty_reserved(scenario: Scenario) -> np.ndarray:
    """``(T, nx, ny)`` or, per level, ``(T, nx, ny, L)`` bool: nothing reserved."""
    nx, ny = scenario.world.shape
    shape = (scenario.horizon, nx, ny) + ((scenario.n_levels,) if per_level(scenario) else ())
    return np.zeros(shape, dtype=bool)


def occupied(scenario: Scenario, res: np.ndarray, traj: np.ndarray) -> None:
    """Mark in ``res`` (:func:`empty_reserved`) what trajectory ``traj (T, 3 | 4)`` holds at each step."""
    steps = np.arange(len(traj))
    if res.ndim == 4:
        res[steps, traj[:, 0], traj[:, 1], traj[:, 2]] = True
    else:
        res[steps, traj[:, 0], traj[:, 1]] = True


def reserve_cell(res: np.ndarray, start: np.ndarray) -> None:
    """Mark in ``res`` the start row ``start``'s cell (at its level when per level) at every step."""
    if res.ndim == 4:
        res[:, start[0], start[1], start[2]] = True
    else:
        res[:, start[0], start[1]] = True


def same_place(scenario: Scenario, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(n_a, n_b) bool``: whether states ``a (n_a, >=3)`` and ``b (n_b, >=3)`` collide under the
    scenario's inter-robot rule (the same cell; with ``cell-and-level`` the same cell and level)."""
    k = 3 if per_level(scenario) else 2
    return (a[:, None, :k] == b[None, :, :k]).all(axis=2)
