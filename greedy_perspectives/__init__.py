"""greedy-perspectives: multi-drone view planning with an occlusion-aware reward oracle.

Implements Suresh, Rauniyar, Corah, Scherer, "Greedy Perspectives: Multi-Drone View Planning for
Collaborative Perception in Cluttered Environments". The data flows one way:
scenario -> geometry -> render -> oracle -> mdp -> planners -> metrics -> experiments.
"""

__version__ = "0.1.0"

from .errors import GreedyPerspectivesError, ScenarioError  # noqa: E402
from .scenario import Scenario, load  # noqa: E402

__all__ = ["__version__", "GreedyPerspectivesError", "ScenarioError", "Scenario", "load"]
