"""Sequential greedy view planning (paper Alg. "Sequential Greedy View Planning") and round robin.

Robots are planned one after the other (default: index order). Robot ``i`` solves its
single-robot MDP (:mod:`greedy_perspectives.mdp`) where the reward of a state at step ``t`` is the
marginal view reward of its view on top of the densities the robots before it collect at ``t``
(paper eq. sequential), plus the stationary reward epsilon for every action that does not
translate (eq. stationary). Its trajectory is then fixed: its densities join the coverage, and
with inter-robot constraints its cells are reserved at each step.

Inter-robot constraints (paper section "Multi-Robot Planning"): robot ``i`` may not enter a cell
held at ``t`` by a robot planned before it (the states that collide with the fixed trajectories
are filtered out). The authors' code also forbids the start cell of every other robot at every
step, so a robot not planned yet can always stay where it starts (REFERENCE.md, "Discrete
planning model"); that is the compat flag ``start_cells`` (``authors-start-cells``, part of
``authors-code``).

Under the paper's rule a robot planned early may take a later robot's start cell at ``t >= 1``
and so leave the later robot with no collision-free trajectory at all (boxed in by obstacles and
earlier robots). Rule for that case, deterministic: the stuck robot's start cell becomes
*protected* (forbidden to every other robot at every step, the authors' rule for that one robot)
and the pass restarts from the first robot in the order; each restart protects one more robot, so
at worst every start is protected, where staying put is always feasible. ``info["protected_starts"]``
lists the protected robots (all of them with ``start_cells``). Round robin keeps the same rule
when re-planning (a robot's current trajectory stays feasible, so re-planning never gets stuck).

Altitude levels (``motion.altitudes``, :mod:`.levels`): the robots' states gain a level and the
MDP is :mod:`greedy_perspectives.mdp_levels`; a planned robot reserves its cell at every level
(``planner.inter_robot: cell``, the default) or at its level only (``cell-and-level``).

Without constraints this is greedy submodular maximisation over a partition matroid: within 1/2
of the optimum (Fisher et al. 1978). With them there is no such guarantee.

A robot's plan never depends on the robots planned after it, so the first ``n`` robots of a
sequential run in index order are the run of the scenario's first ``n`` robots (when no start had
to be protected): :func:`first_robots` gives that run, its timings from the ``marks`` the pass
takes after each robot. The scaling experiment (paper Fig. "scale") uses it to get every robot
count from one run per start.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..oracle.protocol import DensityOracle
from ..rewards import marginal_gain, view_reward
from ..scenario import Scenario
from . import levels
from .compat import compat_flags
from .result import PlanResult, RobotPlan

__all__ = ["plan_sequential", "plan_round_robin", "stationary_flags", "first_robots"]


def stationary_flags(actions: np.ndarray, authors: bool = False) -> np.ndarray:
    """``(n,) bool``: which actions ``(dx, dy, dh)`` earn the stationary reward.

    Paper: the action does not translate (``dx == dy == 0``). ``authors``: the authors'
    ``dx + dy == 0``, which also rewards the anti-diagonal moves (REFERENCE.md, "Reward").
    """
    a = np.asarray(actions)
    if authors:
        return a[:, 0] + a[:, 1] == 0
    return (a[:, 0] == 0) & (a[:, 1] == 0)


class _DensitySource:
    """Densities for a robot's states; in ``authors-code`` mode, the authors' state-keyed cache.

    Their cache is keyed by state only, so the first robot to explore a state fixes the camera
    its view is rendered with for every later robot of the run (REFERENCE.md: robots reuse robot
    0's camera, tilt 1.2, for every state robot 0 explored). This emulates that exactly.
    """

    def __init__(self, scenario: Scenario, oracle: DensityOracle, shared: bool):
        self.sc = scenario
        self.oracle = oracle
        self.shared = shared
        nx, ny = scenario.world.shape
        lv = (scenario.n_levels,) if levels.has_levels(scenario) else ()
        self.owner = np.full((scenario.horizon, nx, ny) + lv + (scenario.motion.headings,), -1, dtype=np.int16)

    def __call__(self, robot: int, states: np.ndarray) -> np.ndarray:  # (n, 4) x, y, h, t or (n, 5) x, y, l, h, t
        if not self.shared:
            return levels.densities(self.oracle, self.sc, robot, states)
        idx = levels.index_of(states)
        owner = self.owner[idx]
        new = owner < 0
        owner = np.where(new, robot, owner)
        self.owner[tuple(c[new] for c in idx)] = robot
        out = np.empty((len(states), self.oracle.n_faces), dtype=np.float32)
        for r in np.unique(owner):
            sel = owner == r
            out[sel] = levels.densities(self.oracle, self.sc, int(r), states[sel])
        return out


class _Planner:
    """State shared by the robots of one sequential (or round-robin) run."""

    def __init__(self, scenario: Scenario, oracle: DensityOracle, start: int, constraints: bool, compat: str):
        self.sc = scenario
        self.oracle = oracle
        self.constraints = constraints
        self.compat = compat
        flags = compat_flags(compat)
        self.authors_stationary = flags.stationary
        self.rule = "authors" if flags.stationary else "paper"
        self.eps = float(scenario.planner.stationary_reward)
        self.starts = levels.start_rows(scenario, start)  # (N, 3) x, y, h or (N, 4) x, y, level, h
        self.source = _DensitySource(scenario, oracle, flags.shared_camera_cache)
        self.T = scenario.horizon
        self.nx, self.ny = scenario.world.shape
        self.K = scenario.motion.headings
        self.seconds = {"build": 0.0, "solve": 0.0}
        self.t_start = time.perf_counter()
        st = oracle.stats
        self.stats0 = (st.hits, st.misses, st.render_seconds)
        self.marks: list[dict[str, float]] = []  # after each robot of the (last) first pass
        n = scenario.n_robots
        self.protected: set[int] = set(range(n)) if flags.start_cells else set()  # start cells kept free

    def reserved_for(self, i: int, others: dict[int, np.ndarray]) -> np.ndarray | None:
        """``(T, nx, ny) bool`` cells robot ``i`` may not enter (``(T, nx, ny, L)``, cells per
        level, with ``planner.inter_robot: cell-and-level``): the start cells of the other
        :attr:`protected` robots at every step and the cells of the already planned robots
        ``others`` (robot -> (T, 3 | 4) states) at each step."""
        if not self.constraints:
            return None
        res = levels.empty_reserved(self.sc)
        for j, row in enumerate(self.starts):
            if j != i and j in self.protected:
                levels.reserve_cell(res, row)
        for j, traj in others.items():
            if j != i:
                levels.occupied(self.sc, res, traj)
        return res

    def solve_robot(self, i: int, coverage: np.ndarray,
                    reserved: np.ndarray | None) -> tuple[levels.Solution, np.ndarray, int]:
        """Best trajectory of robot ``i`` given ``coverage (T, n_faces)`` from the other robots."""
        t0 = time.perf_counter()
        space = levels.build_space(self.sc, self.starts[i], reserved=reserved)
        self.seconds["build"] += time.perf_counter() - t0
        if not space.reachable[-1].any():  # no collision-free trajectory of T steps
            raise _Stuck(i)
        states = space.all_states()  # (n, 4) x, y, h, t [or (n, 5) x, y, l, h, t]; one batch per step
        dens = self.source(i, states)  # (n, F) float32
        gains = marginal_gain(dens, coverage[states[:, -1]])  # (n,) float64
        reward = np.zeros(space.reachable.shape)  # (T, nx, ny, [L,] K)
        idx = levels.index_of(states)
        reward[idx] = gains
        t0 = time.perf_counter()
        sol = levels.solve_space(space, reward, self.eps, self.rule)
        self.seconds["solve"] += time.perf_counter() - t0
        index = np.full(space.reachable.shape, -1, dtype=np.int64)
        index[idx] = np.arange(len(states))
        tr = np.asarray(sol.trajectory)
        steps = np.arange(self.T)
        traj_dens = dens[index[(steps,) + tuple(tr.T)]]  # (T, F)
        return sol, traj_dens, space.n_states

    def timings(self) -> tuple[dict[str, float], dict[str, int]]:
        """Seconds (render, build, solve, total) and cache counts (hits, misses) of the plan so far."""
        st = self.oracle.stats
        seconds = {"render": st.render_seconds - self.stats0[2], "build": self.seconds["build"],
                   "solve": self.seconds["solve"], "total": time.perf_counter() - self.t_start}
        return seconds, {"hits": st.hits - self.stats0[0], "misses": st.misses - self.stats0[1]}

    def mark(self) -> None:
        """Note :meth:`timings` now, after a robot's trajectory was fixed in the first pass."""
        seconds, cache = self.timings()
        self.marks.append({**seconds, **cache})

    def value_of(self, traj: np.ndarray, dens: np.ndarray, coverage: np.ndarray) -> float:
        """Robot objective of a fixed trajectory: marginal view rewards plus stationary rewards."""
        actions = np.diff(traj, axis=0)
        stationary = levels.stationary(actions, self.authors_stationary)
        return float(marginal_gain(dens, coverage).sum()) + self.eps * float(stationary.sum())

    def robot_plan(self, i: int, traj: np.ndarray, dens: np.ndarray, n_states: int) -> RobotPlan:
        actions = np.diff(traj, axis=0)  # (T-1, 3 | 4); the heading column does not matter here
        robot = self.sc.robots[i]
        return RobotPlan(name=robot.name, camera=robot.camera, poses=levels.poses(self.sc, traj),
                         densities=dens, states=traj, stationary=levels.stationary(actions, self.authors_stationary),
                         states_explored=int(n_states))


class _Stuck(Exception):
    """Robot ``robot`` has no collision-free trajectory given the robots planned before it."""

    def __init__(self, robot: int):
        super().__init__(robot)
        self.robot = robot


def _first_pass(p: _Planner, order: list[int]) -> tuple[np.ndarray, dict[int, Any]]:
    """The sequential pass: ``coverage (T, F)`` and, per robot, ``(solution, densities, states
    explored)``; a stuck robot gets its start cell protected and the pass restarts (module doc)."""
    while True:
        coverage = np.zeros((p.T, p.oracle.n_faces))
        trajs: dict[int, np.ndarray] = {}
        out: dict[int, Any] = {}
        p.marks = []
        try:
            for i in order:
                sol, dens, n_states = p.solve_robot(i, coverage, p.reserved_for(i, trajs))
                trajs[i] = np.asarray(sol.trajectory)
                coverage += dens
                out[i] = (sol, dens, n_states)
                p.mark()
        except _Stuck as stuck:
            if stuck.robot in p.protected:  # cannot happen: staying put is then always feasible
                raise RuntimeError(f"robot {stuck.robot} stuck with its start cell protected") from None
            p.protected.add(stuck.robot)
            continue
        return coverage, out


def _order(scenario: Scenario, order: Sequence[int] | None) -> list[int]:
    if order is None:
        return list(range(scenario.n_robots))
    order = [int(i) for i in order]
    if sorted(order) != list(range(scenario.n_robots)):
        raise ValueError(f"order must be a permutation of 0..{scenario.n_robots - 1}, got {order}")
    return order


def _result(p: _Planner, name: str, start: int, plans: dict[int, RobotPlan], info: dict[str, Any],
            marks: tuple[dict[str, float], ...] = ()) -> PlanResult:
    robots = tuple(plans[i] for i in sorted(plans))
    timings, cache = p.timings()
    return _assemble(p.sc.name, name, start, p.compat, robots, p.eps, timings, cache, info, marks)


def _assemble(scenario: str, name: str, start: int, compat: str, robots: tuple[RobotPlan, ...], eps: float,
              timings: dict[str, float], cache: dict[str, int], info: dict[str, Any],
              marks: tuple[dict[str, float], ...] = ()) -> PlanResult:
    dens = np.stack([r.densities for r in robots], axis=1)  # (T, N, F)
    stationary = eps * float(sum(int(r.stationary.sum()) for r in robots if r.stationary is not None))
    return PlanResult(scenario=scenario, planner=name, start=start, compat=compat, robots=robots,
                      view_reward=np.asarray(view_reward(dens), dtype=np.float64), stationary_reward=stationary,
                      timings=timings, cache=cache, info=info, robots_counted=len(robots), marks=marks)


def first_robots(result: PlanResult, scenario: Scenario, n: int) -> PlanResult:
    """The run of ``scenario``'s first ``n`` robots, taken from ``result``, a sequential (or
    nocol) run of all of them in index order (module doc): the same trajectories, view rewards,
    objective and info as planning them alone, and the timings and cache counts the pass had when
    robot ``n - 1`` was fixed. ``ValueError`` when ``result`` cannot give it: another planner or
    order, a protected start (planning fewer robots would protect none), or no marks."""
    if result.planner not in ("sequential", "nocol"):
        raise ValueError(f"first_robots needs a sequential or nocol run, got {result.planner!r}")
    n_all = result.n_robots
    if not 1 <= n <= n_all:
        raise ValueError(f"n must be in 1..{n_all}, got {n}")
    if list(result.info.get("order", [])) != list(range(n_all)) or len(result.marks) != n_all:
        raise ValueError("first_robots needs a run in index order with one mark per robot")
    if compat_flags(result.compat).start_cells:
        raise ValueError("the start-cells rule reserves every robot's start cell: fewer robots plan differently")
    if result.info.get("protected_starts"):
        raise ValueError(f"robots {result.info['protected_starts']} had their start cells protected: the first "
                         f"{n} robots planned alone may differ, so plan them alone")
    mark = result.marks[n - 1]
    timings = {k: float(mark[k]) for k in ("render", "build", "solve", "total")}
    cache = {"hits": int(mark["hits"]), "misses": int(mark["misses"])}
    info = {**result.info, "order": list(range(n)), "robot_values": list(result.info["robot_values"][:n])}
    return _assemble(result.scenario, result.planner, 0 if result.start is None else result.start, result.compat,
                     result.robots[:n], float(scenario.planner.stationary_reward), timings, cache, info,
                     result.marks[:n])


def plan_sequential(scenario: Scenario, oracle: DensityOracle, start: int = 0, constraints: bool | None = None,
                    order: Sequence[int] | None = None, compat: str = "paper") -> PlanResult:
    """Paper Alg. 1 on start configuration ``start``: each robot optimal given those before it.

    ``constraints``: inter-robot collision constraints (default: the scenario's planner setting).
    ``order``: planning order (default: index order).
    """
    if constraints is None:
        constraints = scenario.planner.inter_robot_constraints
    p = _Planner(scenario, oracle, start, bool(constraints), compat)
    order = _order(scenario, order)
    _, first = _first_pass(p, order)
    plans = {i: p.robot_plan(i, np.asarray(sol.trajectory), dens, n) for i, (sol, dens, n) in first.items()}
    name = "sequential" if constraints else "nocol"
    return _result(p, name, start, plans,
                   {"order": order, "constraints": bool(constraints),
                    "robot_values": [first[i][0].value for i in order], "protected_starts": sorted(p.protected)},
                   tuple(p.marks))


def plan_round_robin(scenario: Scenario, oracle: DensityOracle, start: int = 0, rounds: int | None = None,
                     constraints: bool | None = None, order: Sequence[int] | None = None,
                     compat: str = "paper") -> PlanResult:
    """Sequential planning, then up to ``rounds`` rounds (default: the scenario's
    ``round_robin_iterations``) re-planning each robot given all the others.

    A robot's new plan replaces the old one only if its objective given the others is strictly
    higher (by more than 1e-9 relative), so the joint objective never decreases and equal-valued
    alternatives never cycle; it stops early after a round without improvement.
    """
    if constraints is None:
        constraints = scenario.planner.inter_robot_constraints
    if rounds is None:
        rounds = scenario.planner.round_robin_iterations
    if rounds < 1:
        raise ValueError(f"rounds must be >= 1, got {rounds}")
    p = _Planner(scenario, oracle, start, bool(constraints), compat)
    order = _order(scenario, order)
    coverage, first = _first_pass(p, order)  # the first pass is the sequential planner
    trajs = {i: np.asarray(sol.trajectory) for i, (sol, _, _) in first.items()}
    dens = {i: d for i, (_, d, _) in first.items()}
    explored = {i: n for i, (_, _, n) in first.items()}
    objectives = [float(np.sum(view_reward(np.stack([dens[i] for i in order], axis=1))))]
    changes = []
    done = 1
    for r in range(1, rounds):
        improved = 0
        for i in order:
            others = coverage - dens[i]
            old = p.value_of(trajs[i], dens[i], others)
            sol, d, n = p.solve_robot(i, others, p.reserved_for(i, trajs))
            explored[i] = n
            if sol.value > old + 1e-9 * max(1.0, abs(old)):
                trajs[i], dens[i] = np.asarray(sol.trajectory), d
                coverage = others + d
                improved += 1
        done = r + 1
        changes.append(improved)
        objectives.append(float(np.sum(view_reward(np.stack([dens[i] for i in order], axis=1)))))
        if not improved:
            break
    plans = {i: p.robot_plan(i, trajs[i], dens[i], explored[i]) for i in order}
    return _result(p, "round-robin", start, plans,
                   {"order": order, "constraints": bool(constraints), "protected_starts": sorted(p.protected),
                    "rounds": done, "max_rounds": rounds,
                    "robots_changed_per_round": changes, "view_reward_sum_per_round": objectives})
