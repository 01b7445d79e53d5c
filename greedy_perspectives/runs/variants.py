"""Motion variants of a scenario: the same world, actors, robots and starts under another motion
model (a scenario override, not a new planner). A sweep task names one by :data:`MOTION_VARIANTS`
key (``Task.motion``); ``paper`` is the scenario as written.

``fast``: ``max_translation = FAST_TRANSLATION_CELLS * grid_size`` = 2 sqrt 2 cells, so every
offset with ``|dx|, |dy| <= 2`` is one step (25 moves instead of the paper's 9): two cells per step
in any direction, diagonals included (up to 2.83 m per step, 9.4 m/s at 0.3 s). The paper
scenarios' actors move 1.0-2.0 m per step on average (Forest to Split) and at most 2.0-2.83 m in
Corridor, Forest and Large, 3.16 m in Split and Merge: so the fast robots keep up with every actor
step but those few, as the formation robots riding with the actors do. The heading bound is
unchanged. The state graph's actions grow from 27 to 75 per state and a robot's
reachable region from ``(2t + 1)^2`` to ``(4t + 1)^2`` cells at step ``t`` (capped by the map).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

from ..scenario import Scenario

__all__ = ["MOTION_VARIANTS", "FAST_TRANSLATION_CELLS", "fast_motion", "motion_variant"]

#: cells per step of the ``fast`` variant: 2 sqrt 2 (the diagonal of two cells), so (2, 2) is one step
FAST_TRANSLATION_CELLS = 2.0 * math.sqrt(2.0)


def fast_motion(sc: Scenario) -> Scenario:
    """``sc`` with ``max_translation`` two cells per step in any direction (module doc)."""
    return replace(sc, motion=replace(sc.motion, max_translation=FAST_TRANSLATION_CELLS * sc.world.grid_size))


#: Motion variants by name: a function of the scenario.
MOTION_VARIANTS: dict[str, Callable[[Scenario], Scenario]] = {
    "paper": lambda sc: sc,  # the scenario as written
    "fast": fast_motion,
}


def motion_variant(sc: Scenario, name: str) -> Scenario:
    """``sc`` under motion variant ``name``; ``ValueError`` naming the variants otherwise."""
    fn = MOTION_VARIANTS.get(name)
    if fn is None:
        raise ValueError(f"unknown motion variant {name!r}; expected one of {', '.join(MOTION_VARIANTS)}")
    return fn(sc)
