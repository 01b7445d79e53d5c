"""What every planner returns: :class:`PlanResult`, one :class:`RobotPlan` per robot flown.

Arrays are indexed by time step ``t in 0..T-1``. Poses are ``x, y, z, yaw`` in m, m, m, rad;
densities px/m^2 (see :class:`greedy_perspectives.oracle.DensityOracle`). Results are frozen
values: planners build them once; nothing mutates them afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..rewards import mean_view_reward, per_robot_view_reward
from ..scenario import Camera
from .compat import averaging_of

__all__ = ["RobotPlan", "PlanResult"]


@dataclass(frozen=True, eq=False)
class RobotPlan:
    """One robot's trajectory and what it saw."""

    name: str
    camera: Camera
    poses: np.ndarray  # (T, 4) float64: x, y, z, yaw
    densities: np.ndarray  # (T, n_faces) float32 px/m^2 seen at each step
    states: np.ndarray | None = None  # (T, 3) int64 x, y, heading [(T, 4) x, y, level, heading] or None
    stationary: np.ndarray | None = None  # (T-1,) bool: the action at t earned the stationary reward
    states_explored: int = 0  # reachable states of its MDP (the last solve, for round robin)


@dataclass(frozen=True, eq=False)
class PlanResult:
    """What every planner returns: trajectories, per-step view reward, objective and timings.

    ``robots_counted``: the divisor of the per-robot view reward, the scenario's number of robots
    (Forest: 2, though its formation flies 3); ``None``: the robots flown.
    """

    scenario: str
    planner: str
    start: int | None  # start configuration (None for the formation, which ignores starts)
    compat: str
    robots: tuple[RobotPlan, ...]
    view_reward: np.ndarray  # (T,) float64: R_v(t) = sum_f sqrt(sum_i density_i(t, f)), paper eq. view_reward
    stationary_reward: float  # sum over robots and steps of R_s (paper eq. stationary)
    timings: dict[str, float] = field(default_factory=dict)  # seconds: render, build, solve, total
    cache: dict[str, int] = field(default_factory=dict)  # oracle hits / misses during this plan
    info: dict[str, Any] = field(default_factory=dict)  # planner-specific details (rounds, orientations, ...)
    robots_counted: int | None = None
    #: measured (not deterministic) per-planner details that ``plan --json`` shows at the top level
    #: (the receding planner's ``replans`` and ``replan_seconds``); ``info`` stays a function of the inputs
    measured: dict[str, Any] = field(default_factory=dict)
    #: sequential pass only, one per robot in planning order: the plan's timings (seconds: render,
    #: build, solve, total) and cache counts (hits, misses) so far when that robot's trajectory was
    #: fixed, i.e. what a run of the robots up to it measured (:func:`~.sequential.first_robots`)
    marks: tuple[dict[str, float], ...] = ()

    @property
    def objective(self) -> float:
        """Paper eq. (reward): sum over steps of the view reward plus all stationary rewards."""
        return float(self.view_reward.sum()) + float(self.stationary_reward)

    @property
    def horizon(self) -> int:
        """Number of time steps ``T``."""
        return int(len(self.view_reward))

    @property
    def n_robots(self) -> int:
        """Robots flown."""
        return len(self.robots)

    @property
    def averaging(self) -> str:
        """``paper`` or ``authors-code`` (see :func:`~.compat.averaging_of`)."""
        return averaging_of(self.compat, self.planner)

    @property
    def mean_view_reward(self) -> float:
        """The mean of ``R_v(t)`` over the steps, averaged as :attr:`averaging` says."""
        return mean_view_reward(self.view_reward, self.averaging)

    @property
    def per_robot_view_reward(self) -> float:
        """:attr:`mean_view_reward` over :attr:`robots_counted`: the figure ``plan`` prints and
        Table "results" reports (``metrics.evaluate`` gives the same number)."""
        counted = self.n_robots if self.robots_counted is None else self.robots_counted
        return per_robot_view_reward(self.view_reward, counted, self.averaging)
