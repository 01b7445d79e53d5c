"""Named deviations of the authors' code from the paper (REFERENCE.md), as flags and presets.

``paper`` (the default) implements the paper; ``authors-code`` reproduces the authors' code
wherever it deviates from it; ``authors-stationary``, ``authors-camera``, ``authors-formation``,
``authors-averaging``, ``authors-inside`` and ``authors-start-cells`` switch on one deviation
alone, so the reproduction can measure each one's effect.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Compat", "COMPAT_PRESETS", "COMPAT_MODES", "compat_flags", "averaging_of"]


@dataclass(frozen=True)
class Compat:
    """Which deviations of the authors' code from the paper to reproduce (REFERENCE.md)."""

    stationary: bool = False  # stationary reward for dx + dy == 0 (also the anti-diagonal moves)
    shared_camera_cache: bool = False  # views cached by state only: the first robot's camera is reused
    formation: bool = False  # plain sum of the first group's densities, only the first group optimised
    averaging: bool = False  # per-robot mean over H + 1 per-step rows, the last one empty
    inside_views: bool = False  # a camera inside an obstacle sees through the near plane's window
    start_cells: bool = False  # inter-robot constraint also forbids every other robot's start cell at every step


#: Named presets of :class:`Compat`.
COMPAT_PRESETS = {
    "paper": Compat(),
    "authors-code": Compat(stationary=True, shared_camera_cache=True, formation=True, averaging=True,
                           inside_views=True, start_cells=True),
    "authors-stationary": Compat(stationary=True),
    "authors-camera": Compat(shared_camera_cache=True),
    "authors-formation": Compat(formation=True),
    "authors-averaging": Compat(averaging=True),
    "authors-inside": Compat(inside_views=True),
    "authors-start-cells": Compat(start_cells=True),
}
#: ``paper``: the paper's method. ``authors-code``: the authors' code, quirks included; the others
#: switch on one quirk alone.
COMPAT_MODES = tuple(COMPAT_PRESETS)


def compat_flags(name: str) -> Compat:
    """The :class:`Compat` flags of preset ``name``; ``ValueError`` naming the presets otherwise."""
    try:
        return COMPAT_PRESETS[name]
    except KeyError:
        raise ValueError(f"compat must be one of {', '.join(COMPAT_MODES)}, got {name!r}") from None


def averaging_of(compat: str, planner: str) -> str:
    """How a run's per-robot view reward is averaged (:data:`greedy_perspectives.rewards.AVERAGING_MODES`):
    ``authors-code`` (over ``H + 1`` rows) when the preset has ``averaging`` and the planner is
    not the formation (the authors' scripts average only the sequential runs' per-step CSVs that
    way), else ``paper``."""
    return "authors-code" if compat_flags(compat).averaging and planner != "formation" else "paper"
