"""Multi-robot view planners; all return a :class:`PlanResult`.

- :func:`~.sequential.plan_sequential` — paper Alg. "Sequential Greedy View Planning", with or
  without inter-robot collision constraints;
- :func:`~.sequential.plan_round_robin` — the authors' ``iterations`` option: after the first
  pass, re-plan each robot given all the others;
- :func:`~.formation.plan_formation` — the formation baseline (paper section "Formation Planning");
- :func:`~.tracking.plan_formation_tracking` — the feasible formation: the formation's slots tracked
  under the motion model and the environment and inter-robot constraints;
- :func:`~.exact.plan_exact` — the exact joint optimum of a small team (dynamic programming over the
  joint state; a size guard refuses large instances);
- :func:`~.receding.plan_receding` — receding-horizon sequential planning on predicted actor
  motion (:mod:`.predictors`), scored on the true trajectories.

``plan(name, scenario, oracle, start)`` dispatches by name through the registry :data:`PLANNERS`
(``sequential``, ``nocol``, ``round-robin``, ``formation``, ``exact``, ``receding``,
``formation-tracking``, in that order). ``compat`` names a
:class:`Compat` preset (:mod:`.compat`): ``"paper"`` (the default) implements the paper;
``"authors-code"`` reproduces the authors' code wherever it deviates from the paper
(REFERENCE.md); ``"authors-stationary"``, ``"authors-camera"``, ``"authors-formation"``,
``"authors-averaging"``, ``"authors-inside"`` and ``"authors-start-cells"`` switch on one deviation alone, so the
reproduction can measure each one's effect.

Planners use only the :class:`~greedy_perspectives.oracle.DensityOracle` members of the oracle,
so they run unchanged against :class:`~greedy_perspectives.client.OracleClient`.
"""

from __future__ import annotations

from typing import Any, Protocol

from ..oracle.protocol import DensityOracle
from ..scenario import Scenario
from .compat import COMPAT_MODES, COMPAT_PRESETS, Compat, averaging_of, compat_flags
from .exact import plan_exact
from .formation import plan_formation
from .predictors import PREDICTORS, Predictor
from .receding import plan_receding
from .result import PlanResult, RobotPlan
from .sequential import plan_round_robin, plan_sequential
from .tracking import plan_formation_tracking

__all__ = ["RobotPlan", "PlanResult", "Compat", "PLANNERS", "COMPAT_MODES", "COMPAT_PRESETS", "compat_flags",
           "averaging_of", "plan", "PlannerFn", "PREDICTORS", "Predictor", "plan_receding"]


class PlannerFn(Protocol):
    """A registered planner: ``(scenario, oracle, start, compat, **options) -> PlanResult``."""

    def __call__(self, scenario: Scenario, oracle: DensityOracle, start: int, compat: str,
                 **kwargs: Any) -> PlanResult: ...


def _sequential(scenario: Scenario, oracle: DensityOracle, start: int, compat: str, **kw: Any) -> PlanResult:
    return plan_sequential(scenario, oracle, start, constraints=True, compat=compat, **kw)


def _nocol(scenario: Scenario, oracle: DensityOracle, start: int, compat: str, **kw: Any) -> PlanResult:
    return plan_sequential(scenario, oracle, start, constraints=False, compat=compat, **kw)


def _round_robin(scenario: Scenario, oracle: DensityOracle, start: int, compat: str, **kw: Any) -> PlanResult:
    return plan_round_robin(scenario, oracle, start, compat=compat, **kw)


def _formation(scenario: Scenario, oracle: DensityOracle, start: int, compat: str, **kw: Any) -> PlanResult:
    return plan_formation(scenario, oracle, compat=compat, **kw)  # the formation ignores starts


def _exact(scenario: Scenario, oracle: DensityOracle, start: int, compat: str, **kw: Any) -> PlanResult:
    return plan_exact(scenario, oracle, start, compat=compat, **kw)


def _receding(scenario: Scenario, oracle: DensityOracle, start: int, compat: str, **kw: Any) -> PlanResult:
    return plan_receding(scenario, oracle, start, compat=compat, **kw)


def _formation_tracking(scenario: Scenario, oracle: DensityOracle, start: int, compat: str, **kw: Any) -> PlanResult:
    return plan_formation_tracking(scenario, oracle, start, compat=compat, **kw)


#: Planner names accepted by :func:`plan` and the CLI, each with its function.
PLANNERS: dict[str, PlannerFn] = {
    "sequential": _sequential,  # paper Alg. 1 with inter-robot constraints
    "nocol": _nocol,  # paper Alg. 1 without them
    "round-robin": _round_robin,
    "formation": _formation,
    "exact": _exact,  # the joint optimum, small instances only
    "receding": _receding,  # receding horizon on predicted actor motion (window, replan_every, predictor)
    "formation-tracking": _formation_tracking,  # the formation's slots under the motion model and constraints
}


def plan(name: str, scenario: Scenario, oracle: DensityOracle, start: int = 0, compat: str = "paper",
         **kwargs: Any) -> PlanResult:
    """Run planner ``name`` (one of :data:`PLANNERS`) on start configuration ``start`` with the
    ``compat`` preset; ``kwargs`` go to the planner (``order``, ``rounds``, ``constraints``).
    ``ValueError`` for an unknown name or preset."""
    compat_flags(compat)  # validates the name
    fn = PLANNERS.get(name)
    if fn is None:
        raise ValueError(f"unknown planner {name!r}; expected one of {', '.join(PLANNERS)}")
    return fn(scenario, oracle, start, compat, **kwargs)
