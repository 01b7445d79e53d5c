"""Figures with matplotlib (headless Agg backend): bird's-eye maps of scenarios and plans, and the
reproduction's plots.

- :mod:`.canvas`: the Agg backend, atomic PNG saving, colours (the renderer's palette,
  :mod:`greedy_perspectives.render.palette`) and the planners' styles;
- :mod:`.maps`: bird's-eye maps following the paper's Fig. "tests" (height map in grey, darker is
  taller, hatched where it blocks the flight altitude; actor paths with their start and end;
  robot paths with their start poses and final headings);
- :mod:`.results`: Fig. "results", R_v(t) over time, Fig. "scale", from plain numbers;
- :mod:`.views`: Fig. "traj" and the plan animation, with first-person views from an
  :class:`~.views.ImageSource`.

Every function that writes a file writes it atomically and returns its path.
"""

from __future__ import annotations

from .canvas import ACTOR_COLORS, PLANNER_STYLE, ROBOT_COLORS, Color, actor_color, robot_color, save
from .maps import (
           MARKERS,
           birdseye,
           draw_actor_shapes,
           draw_actors,
           draw_frustum,
           draw_map,
           draw_paths,
           draw_robots,
           marker_key,
           scenario_maps,
)
from .results import normalised_boxplots, reward_over_time, scaling_figure
from .views import ImageSource, plan_animation, trajectory_views

__all__ = ["birdseye", "save", "ACTOR_COLORS", "ROBOT_COLORS", "robot_color", "actor_color", "scenario_maps",
           "normalised_boxplots", "reward_over_time", "scaling_figure", "trajectory_views", "plan_animation",
           "draw_paths", "draw_frustum", "draw_actor_shapes", "draw_map", "draw_actors", "draw_robots",
           "PLANNER_STYLE", "ImageSource", "Color", "MARKERS", "marker_key"]
