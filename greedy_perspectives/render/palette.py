"""The one palette: the colour of each actor (and robot) in rendered images and in figures.

Actor ``a`` is drawn in ``ACTOR_RGB[a % N_ACTOR_COLORS]`` by the renderer (first-person colour
views, shaded per face) and in the same colour by :mod:`greedy_perspectives.figures` (bird's-eye
maps, plots), so an actor looks the same in a view and on the map beside it.

The canonical form is :data:`ACTOR_RGB`, ``(8, 3) float64`` in 0..1: the renderer's colours, which
its colour images are made of (changing them would change the images the ``render`` command and
the service's image endpoint return; no cache key or density depends on them). The other forms
are derived from it by one rule, round half up to 8 bits: ``ACTOR_RGB8 = floor(255 * ACTOR_RGB +
0.5)`` as ``uint8``, and ``ACTOR_HEX[a] = "#rrggbb"`` of ``ACTOR_RGB8[a]``.

Robots are never rendered (the views are theirs); :data:`ROBOT_HEX` is the figures' colour per
robot, for teams of up to 8: matplotlib's tab10 less the blue, red and grey that mark the planners
in the result plots (``figures.PLANNER_STYLE``), with a dark grey last.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ACTOR_RGB", "ACTOR_RGB8", "ACTOR_HEX", "N_ACTOR_COLORS", "ROBOT_HEX", "actor_rgb", "actor_hex"]

#: ``(8, 3) float64`` RGB in 0..1 of actors 0, 1, 2, ... (cycled for more actors). Canonical.
ACTOR_RGB = np.array([
    (0.90, 0.30, 0.25), (0.20, 0.55, 0.90), (0.25, 0.75, 0.35), (0.95, 0.70, 0.15),
    (0.65, 0.35, 0.85), (0.10, 0.75, 0.75), (0.90, 0.45, 0.70), (0.55, 0.45, 0.30),
])
ACTOR_RGB.setflags(write=False)
N_ACTOR_COLORS = len(ACTOR_RGB)

#: ``(8, 3) uint8`` 0..255: :data:`ACTOR_RGB` rounded half up to 8 bits.
ACTOR_RGB8 = np.floor(ACTOR_RGB * 255.0 + 0.5).astype(np.uint8)
ACTOR_RGB8.setflags(write=False)

#: ``"#rrggbb"`` of :data:`ACTOR_RGB8`, for matplotlib.
ACTOR_HEX: tuple[str, ...] = tuple("#{:02x}{:02x}{:02x}".format(*(int(v) for v in rgb)) for rgb in ACTOR_RGB8)

#: ``"#rrggbb"`` of robots 0, 1, 2, ... in figures (figures use tab20 for teams over 8).
ROBOT_HEX: tuple[str, ...] = ("#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22",
                              "#555555")


def actor_rgb(actor: int) -> np.ndarray:
    """``(3,) float64`` RGB in 0..1 of actor index ``actor`` (cycled)."""
    return ACTOR_RGB[actor % N_ACTOR_COLORS]


def actor_hex(actor: int) -> str:
    """``"#rrggbb"`` of actor index ``actor`` (cycled)."""
    return ACTOR_HEX[actor % N_ACTOR_COLORS]
