"""Multi-robot view planners; all return a :class:`PlanResult`.

- :func:`~.sequential.plan_sequential` — paper Alg. "Sequential Greedy View Planning", with or
  without inter-robot collision constraints;
- :func:`~.sequential.plan_round_robin` — the authors' ``iterations`` option: after the first
  pass, re-plan each robot given all the others;
- :func:`~.formation.plan_formation` — the formation baseline (paper section "Formation Planning").

``plan(name, scenario, oracle, start)`` dispatches by name (``sequential``, ``nocol``,
``round-robin``, ``formation``). ``compat`` names a :class:`Compat` preset: ``"paper"`` (the
default) implements the paper; ``"authors-code"`` reproduces the authors' code wherever it deviates
from the paper (REFERENCE.md); ``"authors-stationary"``, ``"authors-camera"``,
``"authors-formation"``, ``"authors-averaging"`` and ``"authors-inside"`` switch on one deviation
alone, so the reproduction can measure each one's effect.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..scenario import Camera

__all__ = ["RobotPlan", "PlanResult", "Compat", "PLANNERS", "COMPAT_MODES", "compat_flags", "plan"]

#: Planner names accepted by :func:`plan` and the CLI.
PLANNERS = ("sequential", "nocol", "round-robin", "formation")


@dataclass(frozen=True)
class Compat:
    """Which deviations of the authors' code from the paper to reproduce (REFERENCE.md)."""

    stationary: bool = False  # stationary reward for dx + dy == 0 (also the anti-diagonal moves)
    shared_camera_cache: bool = False  # views cached by state only: the first robot's camera is reused
    formation: bool = False  # plain sum of the first group's densities, only the first group optimised
    averaging: bool = False  # per-robot mean over H + 1 per-step rows, the last one empty
    inside_views: bool = False  # a camera inside an obstacle sees through the near plane's window


#: Named presets of :class:`Compat`.
COMPAT_PRESETS = {
    "paper": Compat(),
    "authors-code": Compat(stationary=True, shared_camera_cache=True, formation=True, averaging=True,
                           inside_views=True),
    "authors-stationary": Compat(stationary=True),
    "authors-camera": Compat(shared_camera_cache=True),
    "authors-formation": Compat(formation=True),
    "authors-averaging": Compat(averaging=True),
    "authors-inside": Compat(inside_views=True),
}
#: ``paper``: the paper's method. ``authors-code``: the authors' code, quirks included; the others
#: switch on one quirk alone.
COMPAT_MODES = tuple(COMPAT_PRESETS)


def compat_flags(name: str) -> Compat:
    """The :class:`Compat` flags of preset ``name``."""
    try:
        return COMPAT_PRESETS[name]
    except KeyError:
        raise ValueError(f"compat must be one of {', '.join(COMPAT_MODES)}, got {name!r}") from None


@dataclass(frozen=True, eq=False)
class RobotPlan:
    """One robot's trajectory and what it saw."""

    name: str
    camera: Camera
    poses: np.ndarray  # (T, 4) float64: x, y, z, yaw
    densities: np.ndarray  # (T, n_faces) float32 px/m^2 seen at each step
    states: np.ndarray | None = None  # (T, 3) int64 x, y, heading (None: continuous formation poses)
    stationary: np.ndarray | None = None  # (T-1,) bool: the action at t earned the stationary reward
    states_explored: int = 0  # reachable states of its MDP (the last solve, for round robin)


@dataclass(frozen=True, eq=False)
class PlanResult:
    """What every planner returns: trajectories, per-step view reward, objective and timings."""

    scenario: str
    planner: str
    start: int | None  # start configuration (None for the formation, which ignores starts)
    compat: str
    robots: tuple[RobotPlan, ...]
    view_reward: np.ndarray  # (T,) float64: R_v(t) = sum_f sqrt(sum_i density_i(t, f)), paper eq. view_reward
    stationary_reward: float  # sum over robots and steps of R_s (paper eq. stationary)
    timings: dict[str, float] = field(default_factory=dict)  # seconds: render, build, solve, total
    cache: dict[str, int] = field(default_factory=dict)  # oracle hits / misses during this plan
    info: dict = field(default_factory=dict)  # planner-specific details (rounds, orientations, ...)

    @property
    def objective(self) -> float:
        """Paper eq. (reward): sum over steps of the view reward plus all stationary rewards."""
        return float(self.view_reward.sum()) + float(self.stationary_reward)

    @property
    def horizon(self) -> int:
        return int(len(self.view_reward))

    @property
    def n_robots(self) -> int:
        return len(self.robots)


def plan(name: str, scenario, oracle, start: int = 0, compat: str = "paper", **kwargs) -> PlanResult:
    """Run planner ``name`` (one of :data:`PLANNERS`) on start configuration ``start``."""
    from .formation import plan_formation
    from .sequential import plan_round_robin, plan_sequential

    compat_flags(compat)  # validates the name
    if name == "sequential":
        return plan_sequential(scenario, oracle, start, constraints=True, compat=compat, **kwargs)
    if name == "nocol":
        return plan_sequential(scenario, oracle, start, constraints=False, compat=compat, **kwargs)
    if name == "round-robin":
        return plan_round_robin(scenario, oracle, start, compat=compat, **kwargs)
    if name == "formation":
        return plan_formation(scenario, oracle, compat=compat, **kwargs)
    raise ValueError(f"unknown planner {name!r}; expected one of {', '.join(PLANNERS)}")
