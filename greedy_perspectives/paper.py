"""The paper's published numbers, as data (the only numbers the report does not compute).

Sources, both in ``/work/shared``:

- ``paper/000_1ad36388d61a6bf1.txt`` (LaTeX of "Greedy Perspectives: Multi-Drone View Planning for
  Collaborative Perception in Cluttered Environments"), section "Experiments": Table
  ``table:scenarios`` (Table I: test scenarios), Table ``table:results`` (Table II: per-robot view
  reward, mean +- std over 10 start configurations) and the claims in the text of subsections
  "Sequential Planner Performance" and "Scaling number of robots";
- ``REFERENCE.md``, section "Published results", which restates Table II and says that the std is
  the population one (pstdev) and that the per-robot view reward is the mean over time steps of
  ``R_v(t)`` divided by the number of robots (2 in Forest for both planners).

:mod:`greedy_perspectives.report` puts every value here beside the value it computes from the run
files, and checks the claims in :data:`CLAIMS` against our runs.
"""

from __future__ import annotations

from dataclasses import dataclass

from .scenario.catalog import PAPER_SCENARIOS

__all__ = ["ScenarioRow", "ResultRow", "TABLE_I", "TABLE_II", "SCENARIOS", "SEQ_VS_FORMATION_GAIN_PCT",
           "SEQ_VS_FORMATION_SCENARIOS", "FOREST_GAIN_PCT", "SIMILAR_SCENARIOS", "TRAJ_TIMES", "CLAIMS",
           "table_ii_gain_pct"]


@dataclass(frozen=True)
class ScenarioRow:
    """One row of the paper's Table I (``table:scenarios``)."""

    robots: int  # robots of the sequential planners
    actors: int
    steps: int  # time steps (horizon)
    env_collisions: bool  # "Env Collision": some obstacle reaches the flight altitude
    formation_robots: int  # robots the formation flies (Forest: 3, "for free")


@dataclass(frozen=True)
class ResultRow:
    """One row of the paper's Table II (``table:results``): per-robot view reward."""

    formation: float
    nocol_mean: float  # "Seq. w/o Inter-Robot"
    nocol_std: float
    collision_rate: float  # r_c, robots collided per trial, of the planner without constraints
    seq_mean: float  # "Sequential" (with inter-robot constraints)
    seq_std: float


#: Table II's row order: the one list of the five, :data:`greedy_perspectives.scenario.catalog.PAPER_SCENARIOS`.
SCENARIOS = PAPER_SCENARIOS

#: Table I (the paper lists Forest's robots as ``2*``: the formation gets a third one).
TABLE_I: dict[str, ScenarioRow] = {
    "split": ScenarioRow(robots=4, actors=2, steps=15, env_collisions=True, formation_robots=4),
    "large": ScenarioRow(robots=18, actors=6, steps=10, env_collisions=False, formation_robots=18),
    "merge": ScenarioRow(robots=4, actors=2, steps=17, env_collisions=True, formation_robots=4),
    "corridor": ScenarioRow(robots=2, actors=2, steps=17, env_collisions=True, formation_robots=2),
    "forest": ScenarioRow(robots=2, actors=3, steps=20, env_collisions=True, formation_robots=3),
}

#: Table II.
TABLE_II: dict[str, ResultRow] = {
    "split": ResultRow(formation=1380, nocol_mean=1352, nocol_std=34, collision_rate=0.4, seq_mean=1351, seq_std=35),
    "large": ResultRow(formation=1413, nocol_mean=1390, nocol_std=27, collision_rate=10.7, seq_mean=1381, seq_std=27),
    "merge": ResultRow(formation=1149, nocol_mean=1275, nocol_std=26, collision_rate=0.2, seq_mean=1274, seq_std=28),
    "corridor": ResultRow(formation=1612, nocol_mean=1808, nocol_std=86, collision_rate=0.8, seq_mean=1812, seq_std=85),
    "forest": ResultRow(formation=2114, nocol_mean=2534, nocol_std=73, collision_rate=0.2, seq_mean=2505, seq_std=116),
}

#: "sequential planning outperforms formation planning in three of five scenarios---by an average
#: of 13.9% in the Merge, Corridor and Forest scenarios" (the footnote: the collision-free version).
SEQ_VS_FORMATION_GAIN_PCT = 13.9
SEQ_VS_FORMATION_SCENARIOS = ("merge", "corridor", "forest")
#: "sequential planning also outperforms formation planning by 18% in the Forest scenario despite
#: having one fewer robot".
FOREST_GAIN_PCT = 18.0
#: "In the Split and Large test cases, all planners perform similarly."
SIMILAR_SCENARIOS = ("split", "large")
#: Fig. "traj" (Split): all robots view both actors at t = 2, pairs each view one actor by t = 9,
#: all view both again by t = 14.
TRAJ_TIMES = (2, 9, 14)

#: The claims the report checks, in the paper's words (keys are used by the report).
CLAIMS: dict[str, str] = {
    "gain": "Sequential planning outperforms formation planning by an average of 13.9% in Merge, Corridor and Forest.",
    "forest": "Sequential planning outperforms formation planning by 18% in Forest despite having one fewer robot.",
    "similar": "In the Split and Large test cases, all planners perform similarly.",
    "constraints": "Inter-robot non-collision constraints do not significantly impair the performance of "
                   "sequential planning.",
    "collide": "The sequential planner that ignores inter-robot collisions may allow robots to collide "
               "(r_c in Table II).",
    "no_collisions": "The collision-aware planners produce no inter-robot collisions.",
    "diminishing": "Scaling the number of robots (Large, 1-18) shows diminishing returns in view reward.",
    "linear": "Scaling the number of robots produces nearly linear growth in computation time.",
    "slows": "Growth in planning time slows substantially following the first robot (camera-view caching).",
    "traj": "Split (Fig. traj): the robots all view both actors at t=2, split into pairs each viewing one "
            "actor by t=9, and view both actors again by t=14.",
}


def table_ii_gain_pct(scenarios=SEQ_VS_FORMATION_SCENARIOS) -> float:
    """The paper's own Table II figure behind the 13.9% claim: the mean over ``scenarios`` of
    ``Sequential / Formation - 1``, in percent (13.9 for the three default scenarios)."""
    gains = [TABLE_II[s].seq_mean / TABLE_II[s].formation - 1.0 for s in scenarios]
    return 100.0 * sum(gains) / len(gains)
