"""greedy-perspectives: multi-drone view planning with an occlusion-aware reward oracle.

Implements Suresh, Rauniyar, Corah, Scherer, "Greedy Perspectives: Multi-Drone View Planning for
Collaborative Perception in Cluttered Environments". The data flows one way:
scenario -> geometry -> render -> oracle -> mdp -> planners -> metrics -> runs -> report.
The CLI (``cli/``) and the service (``service/``) are thin layers over those.

Importing the package is cheap: :class:`Scenario`, :func:`load` and the errors are loaded on
first use (PEP 562), so ``import greedy_perspectives.client`` pulls in neither the scenario
reader (YAML) nor the renderer (moderngl).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

__all__ = ["__version__", "GreedyPerspectivesError", "ScenarioError", "Scenario", "load"]

#: public name -> the module that defines it (imported on first access)
_LAZY = {"GreedyPerspectivesError": ".errors", "ScenarioError": ".errors", "Scenario": ".scenario", "load": ".scenario"}

if TYPE_CHECKING:
    from .errors import GreedyPerspectivesError, ScenarioError
    from .scenario import Scenario, load


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
