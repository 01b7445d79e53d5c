"""Receding-horizon sequential planning on predicted actor motion (paper sections Problem and
Discussion: "a receding-horizon setting based on scripted or predicted actor trajectories").

At replan step ``k`` (``0, K, 2K, ...``) the robots know the actors' true poses at steps ``0..k``
and nothing later. A predictor (:mod:`.predictors`) gives their poses for steps
``k+1 .. k+L-1``, ``L - 1 = min(W, T-1-k)`` (the window clipped at the horizon). The sequential
greedy planner (paper Alg. 1, robots in ``order``, inter-robot constraints on) plans the
``L``-step window from the robots' current states: robot ``i``'s single-robot MDP
(:func:`greedy_perspectives.mdp.build` with horizon ``L``, local step ``j`` = global ``k + j``)
rewards each state with its marginal view gain on top of the robots before it in the window,
with the actors drawn at the predicted poses (``oracle.densities(..., actors=...)``, one actor
pose set per row). The window's states of all robots with one camera are one query, asked before
the robots plan (each robot's reachable states with no cell held by another robot, a superset of
what it explores), which :class:`~greedy_perspectives.oracle.RewardOracle` renders as one job list
in both render processes. Local step ``j = 0`` holds only the robots' current states; its reward
is the same for every window plan, so it is not asked (zero; the plan is the same bit for bit).
The robots execute the first ``min(K, L-1)`` steps; repeat until the horizon. The executed
trajectories are then scored on the **true** trajectories.

Constraints in a window are the offline planner's (:mod:`.sequential`), so that the ``scripted``
predictor with ``W >= T - 1`` gives exactly the offline sequential plan for every ``K``: robot
``i`` may not enter a cell that a robot planned before it in the window holds at that step, nor
the start cell (of the run's start configuration) of a *protected* robot at any step. Paper mode
protects no robot at first; compat ``start_cells`` (``authors-start-cells``, in ``authors-code``)
protects every robot. A robot with no feasible window plan gets its start cell protected and the
window pass restarts from the first robot in the order, as offline; a protected robot stays
protected for the rest of the run (so a later window's plan of a full-horizon scripted run is the
tail of the first). If a robot that is already protected is stuck (it has left its start cell),
the window is planned again with every other robot's *current* cell held at every step, which is
always feasible (every robot can hold its cell), recorded as a ``fallback`` in its replan entry.

``info`` of the result: ``window``, ``replan_every``, ``predictor``, ``noise``, ``seed``,
``order``, ``constraints``, ``protected_starts`` (sorted), ``fallbacks``; ``measured`` (top-level
keys of ``plan --json``): ``replans`` (per replan: ``step``, ``seconds`` (wall, predicting and
planning), ``states`` (explored), ``rendered`` (= ``misses``), ``hits``, ``misses``, ``render``,
``build``, ``solve`` seconds, ``fallback``) and ``replan_seconds`` ``{p50, p95, max}``.
Tie-breaks: those of :func:`greedy_perspectives.mdp.solve`; the noise of ``noisy`` is seeded.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import mdp
from ..camera import state_poses
from ..oracle.protocol import DensityOracle
from ..rewards import marginal_gain, view_reward
from ..scenario import Scenario
from .compat import compat_flags
from .levels import check_supported
from .predictors import PREDICTORS, Predictor, make_predictor
from .result import PlanResult, RobotPlan
from .sequential import stationary_flags

__all__ = ["plan_receding", "check_receding_options", "check_receding_scenario", "DEFAULT_WINDOW",
           "DEFAULT_REPLAN_EVERY", "DEFAULT_PREDICTOR"]

DEFAULT_WINDOW = 8  # steps planned ahead at each replan
DEFAULT_REPLAN_EVERY = 1  # steps executed between replans
DEFAULT_PREDICTOR = "constant-velocity"


def check_receding_options(window: Any, replan_every: Any, predictor: Any, noise: Any) -> None:
    """``ValueError`` naming the option (``window``, ``replan_every``, ``predictor``, ``noise``)
    unless ``window >= 1`` and ``1 <= replan_every <= window`` are integers, ``predictor`` is a
    name in :data:`~.predictors.PREDICTORS` or a callable and ``noise`` is finite and ``>= 0``."""
    for name, v in (("window", window), ("replan_every", replan_every)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
    if replan_every > window:
        raise ValueError(f"replan_every must be <= window ({window}), got {replan_every}")
    if not callable(predictor) and predictor not in PREDICTORS:
        raise ValueError(f"predictor must be one of {', '.join(PREDICTORS)} (or a callable), got {predictor!r}")
    if isinstance(noise, bool) or not isinstance(noise, (int, float)) or not math.isfinite(noise) or noise < 0:
        raise ValueError(f"noise must be a finite number >= 0 (m), got {noise!r}")


def check_receding_scenario(scenario: Scenario, compat: str) -> None:
    """``ValueError`` for what the receding planner cannot plan: a scenario with altitude levels,
    or a ``compat`` mode with the authors' shared camera cache (``authors-camera``,
    ``authors-code``); the message starts with ``compat`` in the second case."""
    check_supported(scenario, "receding")
    if compat_flags(compat).shared_camera_cache:
        raise ValueError(f"compat {compat!r}: the receding planner does not emulate the authors' shared camera "
                         "cache (use paper or an authors-* mode without it)")


class _Window:
    """One replan: the sequential greedy plan of an ``L``-step window from the current states."""

    def __init__(self, sc: Scenario, oracle: DensityOracle, k: int, predicted: np.ndarray, eps: float, rule: str):
        self.sc, self.oracle, self.k = sc, oracle, k
        self.predicted = predicted  # (L-1, A, 3) float64: the actors at local steps 1..L-1
        self.L = len(predicted) + 1
        self.eps, self.rule = eps, rule
        self.nx, self.ny = sc.world.shape
        self.K = sc.motion.headings
        self.seconds = {"build": 0.0, "solve": 0.0}
        self.states = np.zeros(sc.n_robots, dtype=np.int64)  # states explored per robot
        self._asked: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # robot -> (state index, densities), by ask()

    def ask(self, current: np.ndarray) -> None:
        """Ask the oracle once per camera for the window states of all its robots (the union of
        their reachable states from ``current (N, 3)`` with no cell held by another robot, one
        :func:`~greedy_perspectives.mdp.reachable_union`: a superset of what any of their window
        plans explores), so that a replan is one or two large queries, which the oracle shares
        between its render processes, and not one small query per robot. Local step 0 is not
        asked (zero): it holds only each robot's current state, whose reward (and marginal gain)
        is the same for every window plan, so no decision depends on it; the executed states are
        scored on the true actors afterwards (:func:`_score`)."""
        groups: dict[object, list[int]] = {}
        for i, robot in enumerate(self.sc.robots):
            groups.setdefault(robot.camera, []).append(i)
        for robots in groups.values():
            t0 = time.perf_counter()
            union = mdp.reachable_union(self.sc.world, self.sc.motion, current[robots], self.L)  # (L, nx, ny, K)
            self.seconds["build"] += time.perf_counter() - t0
            flat = np.flatnonzero(union)  # C order of (L, nx, ny, K): by local step, then x, y, h
            states = np.stack(np.unravel_index(flat, (self.L, self.nx, self.ny, self.K)), axis=1)[:, [1, 2, 3, 0]]
            dens = np.zeros((len(states), self.oracle.n_faces), dtype=np.float32)
            rows = states[:, 3] > 0
            q = states[rows].copy()
            q[:, 3] += self.k
            dens[rows] = self.oracle.densities(robots[0], q, actors=self.predicted[states[rows, 3] - 1])
            index = np.full((self.L, self.nx, self.ny, self.K), -1, dtype=np.int64)  # local state -> row of dens
            index.reshape(-1)[flat] = np.arange(len(flat))
            for i in robots:
                self._asked[i] = (index, dens)

    def _flat(self, states: np.ndarray) -> np.ndarray:
        """``(n,) int64`` flat indices into ``(L, nx, ny, K)`` of local states ``(n, 4)`` x, y, h, t."""
        x, y, h, t = states.T
        return np.ravel_multi_index((t, x, y, h), (self.L, self.nx, self.ny, self.K))

    def densities(self, robot: int, states: np.ndarray) -> np.ndarray:
        """``(n, F) float32`` for local states ``(n, 4)`` (t local) of one of ``robot``'s window
        plans, from what :meth:`ask` got."""
        index, dens = self._asked[robot]
        rows = index.reshape(-1)[self._flat(states)]
        if (rows < 0).any():  # cannot happen: a plan explores a subset of what ask() asked
            raise RuntimeError(f"robot {robot}: a window state was not asked")
        return dens[rows]

    def plan(self, current: np.ndarray, held: dict[int, tuple[int, int]],
             order: Sequence[int]) -> dict[int, np.ndarray]:
        """Window trajectories ``(L, 3)`` per robot from ``current (N, 3)``; ``held``: robot -> the
        cell ``(x, y)`` it reserves for the others at every step. :class:`_Stuck` names the first
        robot (in ``order``) left without a feasible window plan."""
        coverage = np.zeros((self.L, self.oracle.n_faces))
        trajs: dict[int, np.ndarray] = {}
        for i in order:
            reserved = np.zeros((self.L, self.nx, self.ny), dtype=bool)
            for j, (x, y) in held.items():
                if j != i:
                    reserved[:, x, y] = True
            for tr in trajs.values():
                reserved[np.arange(self.L), tr[:, 0], tr[:, 1]] = True
            t0 = time.perf_counter()
            start = (int(current[i, 0]), int(current[i, 1]), int(current[i, 2]))
            space = mdp.build(self.sc.world, self.sc.motion, start, horizon=self.L, reserved=reserved)
            self.seconds["build"] += time.perf_counter() - t0
            if not space.reachable[-1].any():  # no collision-free window plan
                raise _Stuck(i)
            states = space.all_states()
            self.states[i] += len(states)
            dens = self.densities(i, states)
            reward = np.zeros((self.L, self.nx, self.ny, self.K))
            x, y, h, t = states.T
            reward[t, x, y, h] = marginal_gain(dens, coverage[t])
            t0 = time.perf_counter()
            sol = mdp.solve(space, reward, self.eps, self.rule)
            self.seconds["solve"] += time.perf_counter() - t0
            index = np.full((self.L, self.nx, self.ny, self.K), -1, dtype=np.int64)
            index[t, x, y, h] = np.arange(len(states))
            tr = np.asarray(sol.trajectory)
            coverage += dens[index[np.arange(self.L), tr[:, 0], tr[:, 1], tr[:, 2]]]
            trajs[i] = tr
        return trajs


class _Stuck(Exception):
    """Robot ``robot`` has no feasible window plan given the robots planned before it."""

    def __init__(self, robot: int):
        super().__init__(robot)
        self.robot = robot


def _plan_window(win: _Window, current: np.ndarray, starts: np.ndarray, protected: set[int],
                 order: Sequence[int]) -> tuple[dict[int, np.ndarray], bool]:
    """The window's trajectories under the start-cell rule of the module doc (adds to
    ``protected``) and whether it fell back to holding every robot's current cell."""
    while True:
        held = {j: (int(starts[j, 0]), int(starts[j, 1])) for j in protected}
        try:
            return win.plan(current, held, order), False
        except _Stuck as stuck:
            if stuck.robot not in protected:
                protected.add(stuck.robot)
                continue
        held = {j: (int(current[j, 0]), int(current[j, 1])) for j in range(len(current))}
        return win.plan(current, held, order), True


def _percentiles(seconds: list[float]) -> dict[str, float]:
    a = np.asarray(seconds, dtype=np.float64)
    if not len(a):
        return {"p50": 0.0, "p95": 0.0, "max": 0.0}
    return {"p50": float(np.percentile(a, 50)), "p95": float(np.percentile(a, 95)), "max": float(a.max())}


def plan_receding(scenario: Scenario, oracle: DensityOracle, start: int = 0, window: int = DEFAULT_WINDOW,
                  replan_every: int = DEFAULT_REPLAN_EVERY, predictor: str | Predictor = DEFAULT_PREDICTOR,
                  noise: float = 0.5, seed: int = 0, order: Sequence[int] | None = None,
                  compat: str = "paper") -> PlanResult:
    """Receding-horizon sequential planning (module docstring) on start configuration ``start``.

    ``window`` W (steps planned ahead), ``replan_every`` K (steps executed per replan, ``<= W``),
    ``predictor`` (a name of :data:`~.predictors.PREDICTORS` or a :data:`~.predictors.Predictor`),
    ``noise`` (m, for ``noisy``) and ``seed``; ``order``: planning order (default index order).
    ``compat``: the stationary and start-cell rules apply (:func:`check_receding_scenario`).
    """
    check_receding_options(window, replan_every, predictor, noise)
    check_receding_scenario(scenario, compat)
    flags = compat_flags(compat)
    t_start = time.perf_counter()
    stats0 = (oracle.stats.hits, oracle.stats.misses, oracle.stats.render_seconds)
    sc = scenario
    T, N = sc.horizon, sc.n_robots
    order = list(range(N)) if order is None else [int(i) for i in order]
    if sorted(order) != list(range(N)):
        raise ValueError(f"order must be a permutation of 0..{N - 1}, got {order}")
    predict = predictor if callable(predictor) else make_predictor(predictor, sc, float(noise), int(seed))
    true = np.stack([a.trajectory for a in sc.actors], axis=1)  # (T, A, 3)
    eps = float(sc.planner.stationary_reward)
    rule = "authors" if flags.stationary else "paper"
    starts = sc.start_states(start).astype(np.int64)  # (N, 3)
    executed = np.zeros((T, N, 3), dtype=np.int64)
    executed[0] = starts
    replans: list[dict[str, Any]] = []
    totals = {"build": 0.0, "solve": 0.0}
    explored = np.zeros(N, dtype=np.int64)
    protected: set[int] = set(range(N)) if flags.start_cells else set()  # start cells kept free
    k = 0
    while k < T - 1:
        t0 = time.perf_counter()
        h0, m0, r0 = oracle.stats.hits, oracle.stats.misses, oracle.stats.render_seconds
        steps = min(window, T - 1 - k)
        pred = np.asarray(predict(true[:k + 1].copy(), steps), dtype=np.float64)
        if pred.shape != (steps, sc.n_actors, 3):
            raise ValueError(f"the predictor returned shape {pred.shape}, expected {(steps, sc.n_actors, 3)}")
        win = _Window(sc, oracle, k, pred, eps, rule)
        win.ask(executed[k])
        trajs, fallback = _plan_window(win, executed[k], starts, protected, order)
        run = min(replan_every, steps)
        for i in range(N):
            executed[k + 1:k + 1 + run, i] = trajs[i][1:1 + run]
        seconds = time.perf_counter() - t0
        st = oracle.stats
        replans.append({"step": k, "seconds": seconds, "states": int(win.states.sum()), "rendered": st.misses - m0,
                        "hits": st.hits - h0, "misses": st.misses - m0, "render": st.render_seconds - r0,
                        "build": win.seconds["build"], "solve": win.seconds["solve"], "fallback": fallback})
        totals["build"] += win.seconds["build"]
        totals["solve"] += win.seconds["solve"]
        explored += win.states
        k += run
    return _score(sc, oracle, start, compat, executed, t_start, stats0, totals, explored, {
        "window": int(window), "replan_every": int(replan_every),
        "predictor": predictor if isinstance(predictor, str) else getattr(predictor, "__name__", "custom"),
        "noise": float(noise), "seed": int(seed), "order": order, "constraints": True,
        "protected_starts": sorted(protected), "fallbacks": sum(r["fallback"] for r in replans)},
        {"replans": replans, "replan_seconds": _percentiles([r["seconds"] for r in replans])})


def _score(sc: Scenario, oracle: DensityOracle, start: int, compat: str, executed: np.ndarray, t_start: float,
           stats0: tuple[int, int, float], totals: dict[str, float], explored: np.ndarray,
           info: dict[str, Any], measured: dict[str, Any]) -> PlanResult:
    """The executed trajectories ``(T, N, 3)`` scored on the true actor trajectories
    (``states_explored``: per robot, summed over the replans)."""
    T, N, _ = executed.shape
    steps = np.arange(T)[:, None]
    authors = compat_flags(compat).stationary
    robots = []
    for i in range(N):
        traj = executed[:, i]
        dens = oracle.densities(i, np.concatenate([traj, steps], axis=1))  # true actors at every step
        robot = sc.robots[i]
        robots.append(RobotPlan(name=robot.name, camera=robot.camera,
                                poses=state_poses(sc.world, sc.motion.headings, traj), densities=dens,
                                states=traj.copy(), stationary=stationary_flags(np.diff(traj, axis=0), authors),
                                states_explored=int(explored[i])))
    dens_all = np.stack([r.densities for r in robots], axis=1)  # (T, N, F)
    eps = float(sc.planner.stationary_reward)
    stationary = eps * float(sum(int(r.stationary.sum()) for r in robots if r.stationary is not None))
    st = oracle.stats
    timings = {"render": st.render_seconds - stats0[2], "build": totals["build"], "solve": totals["solve"],
               "total": time.perf_counter() - t_start}
    return PlanResult(scenario=sc.name, planner="receding", start=start, compat=compat, robots=tuple(robots),
                      view_reward=np.asarray(view_reward(dens_all), dtype=np.float64), stationary_reward=stationary,
                      timings=timings, cache={"hits": st.hits - stats0[0], "misses": st.misses - stats0[1]},
                      info=info, robots_counted=sc.n_robots, measured=measured)
