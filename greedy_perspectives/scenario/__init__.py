"""Scenarios: the world, the actors, the robots and their cameras, as validated frozen values.

A scenario is one YAML file with a height map (``.npy``) and a start-configuration CSV beside
it; the format is documented in ``docs/scenarios.md``. :func:`load` parses and validates it and
returns a :class:`Scenario`; every problem is reported as a :class:`~greedy_perspectives.errors.
ScenarioError` naming the file and the key path (``actors[1].trajectory: 14 poses, horizon is 15``).

The package, one concept a module:

- :mod:`.model`: the frozen values (units in their fields), the named camera defaults and pose
  limits, and the one home of the state/pose bounds (:func:`check_states`, :func:`check_poses`);
- :mod:`.reader`: YAML reading and validation (:func:`load`, :func:`from_dict`);
- :mod:`.starts`: the start-configuration CSV and the checks of start poses;
- :mod:`.catalog`: the shipped scenarios, :func:`resolve`, and :data:`PAPER_SCENARIOS`;
- :mod:`.describe`: the text summary and map of ``scenario show``.

Conventions (``../shared/REFERENCE.md``, "World" and "Discrete planning model") are stated in
:mod:`.model`. Every name importable from the former single module ``scenario.py`` (private
helpers included) is importable from here.
"""

# ruff: noqa: F401  (the private helpers below are re-exported for the modules and tests that import them)

from __future__ import annotations

from ..errors import ScenarioError  # noqa: F401  (was importable from the single module)
from .bounds import (
    Bound,
    BoundsError,
    check_actor_poses,
    check_actor_rows,
    check_pose_array,
    check_poses,
    check_states,
    check_time_step,
    pose_bounds,
    state_bounds,
)
from .catalog import PAPER_SCENARIOS, SCENARIO_FILE, resolve, shipped_names
from .describe import describe, text_map
from .heightmap import _height_map
from .model import (
    _BOUND_TOL,
    DEFAULT_FAR,
    DEFAULT_NEAR,
    DEFAULT_RENDER_SCALE,
    MAX_ABS_YAW,
    MAX_ALTITUDE,
    POSE_COLUMNS,
    STATE_COLUMNS,
    Actor,
    Box,
    Camera,
    Cylinder,
    FormationSettings,
    MotionModel,
    PlannerSettings,
    Robot,
    Scenario,
    World,
    _readonly,
    start_state_of,
)
from .reader import (
    _ACTOR_KEYS,
    _CAMERA_KEYS,
    _FORMATION_KEYS,
    _MOTION_KEYS,
    _PLANNER_KEYS,
    _ROBOT_KEYS,
    _SHAPE_KEYS,
    _TOP_KEYS,
    _WORLD_KEYS,
    _actor,
    _camera,
    _formation,
    _motion,
    _planner,
    _robot,
    _shape,
    _starts,
    _world,
    from_dict,
    load,
)
from .starts import _check_starts, _csv_line, read_starts_csv
from .yamlnode import _MISSING, _check_number, _expected, _Node, _number_list, _show, _type_name

__all__ = [
    "Box",
    "Camera",
    "Cylinder",
    "Actor",
    "Robot",
    "World",
    "MotionModel",
    "PlannerSettings",
    "FormationSettings",
    "Scenario",
    "load",
    "resolve",
    "shipped_names",
    "SCENARIO_FILE",
    # added with the package
    "from_dict",
    "read_starts_csv",
    "start_state_of",
    "PAPER_SCENARIOS",
    "describe",
    "text_map",
    "DEFAULT_RENDER_SCALE",
    "DEFAULT_NEAR",
    "DEFAULT_FAR",
    "MAX_ALTITUDE",
    "MAX_ABS_YAW",
    "STATE_COLUMNS",
    "POSE_COLUMNS",
    "Bound",
    "BoundsError",
    "state_bounds",
    "pose_bounds",
    "check_states",
    "check_poses",
    "check_pose_array",
    "check_actor_poses",
    "check_actor_rows",
    "check_time_step",
]
