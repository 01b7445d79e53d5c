"""Scenarios: the world, the actors, the robots and their cameras, as validated frozen values.

A scenario is one YAML file with a height map (``.npy``) and a start-configuration CSV beside
it; the format is documented in ``docs/scenarios.md``. :func:`load` parses and validates it and
returns a :class:`Scenario`; every problem is reported as a :class:`~greedy_perspectives.errors.
ScenarioError` naming the file and the key path (``actors[1].trajectory: 14 poses, horizon is 15``).

Conventions (``../shared/REFERENCE.md``, "World" and "Discrete planning model"):

- height-map cell ``map[i, j]`` is the solid box ``x in [i, i+1) g, y in [j, j+1) g, z in [0, h]``;
- a cell is blocked for the robots when its height is ``>= flight_altitude``;
- heading ``k`` of ``K`` is the yaw ``2 pi k / K``; at yaw 0 a camera looks along world ``+y``;
- a start pose ``(x, y, z, theta)`` becomes the state ``(floor(x/g), floor(y/g), h)`` with ``h`` =
  ``theta / (2 pi / K)`` truncated toward zero and wrapped into ``0..K-1`` (the authors' rule).
"""

from __future__ import annotations

import csv
import difflib
import math
import os
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import yaml

from .errors import ScenarioError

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
]

#: File name looked for when a scenario is given as a directory.
SCENARIO_FILE = "scenario.yaml"

# Tolerance for "within the maximum translation / rotation" comparisons, so that a bound written
# as 0.7854 admits the heading step 2 pi / 8 = 0.785398... and sqrt(2) is admitted by 1.4143.
_BOUND_TOL = 1e-6


# ----------------------------------------------------------------------------------------------
# Values
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Camera:
    """A pinhole camera with the principal point at the image centre (REFERENCE.md, "Robots and cameras").

    ``tilt`` rotates the camera about the robot's x axis, in rad from straight down: 0 looks
    down, pi/2 looks at the horizon along the robot's +y. Views are rendered at
    ``render_scale`` of the image size and pixel counts are multiplied by ``1 / render_scale**2``.
    """

    focal: float  # px, full resolution
    width: int  # px, full resolution
    height: int  # px, full resolution
    tilt: float  # rad from straight down
    render_scale: float = 0.1
    near: float = 0.1  # m
    far: float = 1000.0  # m

    @property
    def render_size(self) -> tuple[int, int]:
        """``(width, height)`` in px of the rendered (scaled) image."""
        return (max(1, round(self.width * self.render_scale)), max(1, round(self.height * self.render_scale)))

    @property
    def fov_y(self) -> float:
        """Vertical field of view in rad: ``2 atan(height / 2 / focal)``."""
        return 2.0 * math.atan(0.5 * self.height / self.focal)

    @property
    def aspect(self) -> float:
        return self.width / self.height

    @property
    def count_scale(self) -> float:
        """Factor from a rendered pixel count to a full-resolution one: ``1 / render_scale**2``,
        computed from the actual sizes (4000 / 400 * 3000 / 300 = 100 exactly for the paper's
        cameras, where ``1 / 0.1**2`` would be 99.99999999999999)."""
        rw, rh = self.render_size
        return (self.width / rw) * (self.height / rh)


@dataclass(frozen=True)
class Box:
    """A box actor, centred on its trajectory point and standing on z = 0."""

    width: float  # m, along the actor's x axis
    length: float  # m, along the actor's y axis
    height: float  # m

    kind = "box"


@dataclass(frozen=True)
class Cylinder:
    """A polygonal cylinder actor (the paper's "polygonal cylinders") with ``sides`` flat sides."""

    radius: float  # m, circumradius of the polygon
    height: float  # m
    sides: int

    kind = "cylinder"


@dataclass(frozen=True, eq=False)
class Actor:
    """One actor: a shape and one pose ``[x, y, theta]`` per time step."""

    name: str
    shape: Box | Cylinder
    trajectory: np.ndarray  # (horizon, 3) float64: x (m), y (m), theta (rad)


@dataclass(frozen=True)
class Robot:
    """One robot: its camera, and optionally a start pose of its own (used when no CSV is given)."""

    name: str
    camera: Camera
    start: tuple[float, float, float, float] | None = None  # x, y, z (m), theta (rad)


@dataclass(frozen=True, eq=False)
class World:
    """The static world: a 2.5-D height map on a square grid, the flight altitude and the clock."""

    height_map: np.ndarray  # (nx, ny) float64, metres
    grid_size: float  # m
    flight_altitude: float  # m
    time_step: float  # s
    horizon: int  # number of time steps (one actor pose and one view per step)
    height_map_file: str = ""

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.height_map.shape)  # type: ignore[return-value]

    @property
    def blocked(self) -> np.ndarray:
        """``(nx, ny) bool``: cells a robot may not enter (height >= flight altitude)."""
        return self.height_map >= self.flight_altitude

    @property
    def blocks_flight(self) -> bool:
        """Whether any obstacle reaches the flight altitude (Table I, "Env Collision")."""
        return bool(self.blocked.any())

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """The grid cell holding the point ``(x, y)``."""
        return (math.floor(x / self.grid_size), math.floor(y / self.grid_size))

    def cell_centre(self, i: int, j: int) -> tuple[float, float, float]:
        """The pose position of a state in cell ``(i, j)``: the cell centre at the flight altitude."""
        g = self.grid_size
        return ((i + 0.5) * g, (j + 0.5) * g, self.flight_altitude)


@dataclass(frozen=True)
class MotionModel:
    """Per-step motion bounds (paper section "Motion Model").

    ``max_translation`` (m) and ``max_heading_change`` (rad) bound one time step; when the
    scenario gives velocities instead they have been multiplied by the time step (``source``
    says which form the file used).
    """

    headings: int
    max_translation: float  # m per step
    max_heading_change: float  # rad per step
    source: str = "per-step"  # "per-step" or "velocity"

    def translations(self, grid_size: float) -> np.ndarray:
        """``(n, 2) int64`` cell offsets ``(dx, dy)`` within ``max_translation``, stay first.

        Order (part of the documented tie-break rule): by squared length, then dx, then dy.
        """
        r = int(math.floor(self.max_translation / grid_size + _BOUND_TOL))
        offsets = [
            (dx, dy)
            for dx in range(-r, r + 1)
            for dy in range(-r, r + 1)
            if math.hypot(dx, dy) * grid_size <= self.max_translation * (1 + _BOUND_TOL) + _BOUND_TOL
        ]
        offsets.sort(key=lambda d: (d[0] * d[0] + d[1] * d[1], d[0], d[1]))
        return np.array(offsets, dtype=np.int64).reshape(-1, 2)

    def heading_changes(self) -> np.ndarray:
        """``(n,) int64`` heading steps within ``max_heading_change``, ordered 0, -1, +1, -2, ..."""
        step = 2.0 * math.pi / self.headings
        kmax = int(math.floor(self.max_heading_change / step + _BOUND_TOL))
        kmax = min(kmax, self.headings // 2)
        out: list[int] = [0]
        for k in range(1, kmax + 1):
            for s in (-k, k):
                if s % self.headings not in [o % self.headings for o in out]:
                    out.append(s)
        return np.array(out, dtype=np.int64)


@dataclass(frozen=True)
class PlannerSettings:
    """Settings of the sequential planners (paper eq. stationary; Alg. 1)."""

    stationary_reward: float = 100.0  # epsilon of eq. stationary, per robot per step without translation
    inter_robot_constraints: bool = True
    round_robin_iterations: int = 5


@dataclass(frozen=True)
class FormationSettings:
    """Settings of the formation baseline (paper section "Formation Planning")."""

    robots_per_actor: int
    radius: float  # m
    height: float  # m
    camera: Camera
    orientations: int = 8


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario. ``starts`` holds every start configuration as ``(n_robots, 4)`` poses."""

    name: str
    description: str
    world: World
    motion: MotionModel
    actors: tuple[Actor, ...]
    robots: tuple[Robot, ...]
    planner: PlannerSettings
    formation: FormationSettings | None
    starts: tuple[np.ndarray, ...]  # each (n_robots, 4) float64: x, y, z, theta
    path: str = ""
    starts_file: str = ""

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    @property
    def n_actors(self) -> int:
        return len(self.actors)

    @property
    def horizon(self) -> int:
        return self.world.horizon

    @property
    def n_starts(self) -> int:
        return len(self.starts)

    def start_poses(self, k: int = 0) -> np.ndarray:
        """``(n_robots, 4) float64`` start poses of configuration ``k``."""
        if not 0 <= k < len(self.starts):
            raise IndexError(f"start configuration {k} out of range 0..{len(self.starts) - 1}")
        return self.starts[k]

    def start_states(self, k: int = 0) -> np.ndarray:
        """``(n_robots, 3) int64`` discrete start states ``(x, y, heading)`` of configuration ``k``."""
        return start_state_of(self.start_poses(k), self.world.grid_size, self.motion.headings)

    def with_robots(self, n: int) -> "Scenario":
        """The same scenario with only its first ``n`` robots (the paper's scaling experiment)."""
        if not 1 <= n <= self.n_robots:
            raise ValueError(f"n must be in 1..{self.n_robots}, got {n}")
        return replace(self, robots=self.robots[:n], starts=tuple(_readonly(s[:n]) for s in self.starts))


def start_state_of(poses: np.ndarray, grid_size: float, headings: int) -> np.ndarray:
    """Discrete states ``(n, 3) int64`` of continuous poses ``(n, >=4)``: the authors' rounding rule."""
    poses = np.asarray(poses, dtype=np.float64)
    ij = np.floor(poses[:, :2] / grid_size).astype(np.int64)
    h = np.trunc(poses[:, 3] / (2.0 * math.pi / headings)).astype(np.int64) % headings
    return np.concatenate([ij, h[:, None]], axis=1)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.flags.writeable = False
    return a


# ----------------------------------------------------------------------------------------------
# Validation helpers
# ----------------------------------------------------------------------------------------------

_MISSING = object()


def _type_name(v: Any) -> str:
    return type(v).__name__


def _show(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


class _Node:
    """A mapping being read, with its key path for messages."""

    def __init__(self, data: Any, path: str, file: str):
        self.file = file
        self.path = path
        if not isinstance(data, Mapping):
            raise ScenarioError(file, path or "(top level)", f"expected a mapping, got {_show(data)} ({_type_name(data)})")
        self.data = data

    def key(self, k: str) -> str:
        return f"{self.path}.{k}" if self.path else k

    def error(self, k: str, message: str) -> ScenarioError:
        return ScenarioError(self.file, self.key(k), message)

    def raw(self, k: str, default: Any = _MISSING, expected: str = "") -> Any:
        if k not in self.data or self.data[k] is None:
            if default is _MISSING:
                raise self.error(k, f"missing ({expected})" if expected else "missing")
            return default
        return self.data[k]

    def number(self, k: str, *, default: Any = _MISSING, minimum: float | None = None,
               positive: bool = False, integer: bool = False) -> Any:
        if default is not _MISSING and self.data.get(k) is None:
            return default
        v = self.raw(k, _MISSING, _expected(integer, minimum, positive))
        return _check_number(v, self.file, self.key(k), integer=integer, minimum=minimum, positive=positive)

    def boolean(self, k: str, default: Any = _MISSING) -> bool:
        v = self.raw(k, default, "true or false")
        if not isinstance(v, bool):
            raise self.error(k, f"expected true or false, got {_show(v)} ({_type_name(v)})")
        return v

    def string(self, k: str, default: Any = _MISSING) -> str:
        v = self.raw(k, default, "a string")
        if not isinstance(v, str):
            raise self.error(k, f"expected a string, got {_show(v)} ({_type_name(v)})")
        return v

    def child(self, k: str, default: Any = _MISSING) -> "_Node | None":
        v = self.raw(k, default, "a mapping")
        if v is None:
            return None
        return _Node(v, self.key(k), self.file)

    def items(self, k: str, expected: str) -> list[Any]:
        v = self.raw(k, _MISSING, expected)
        if not isinstance(v, list):
            raise self.error(k, f"expected {expected}, got {_show(v)} ({_type_name(v)})")
        return v

    def check(self, allowed: Sequence[str]) -> None:
        """Reject keys not in ``allowed``, with a did-you-mean suggestion (before anything is read,
        so a misspelt required key is reported as misspelt, not as missing)."""
        for k in self.data:
            if k not in allowed:
                name = str(k)
                close = difflib.get_close_matches(name, list(allowed), n=1, cutoff=0.6)
                hint = f" (did you mean '{close[0]}'?)" if close else f" (expected one of: {', '.join(allowed)})"
                raise ScenarioError(self.file, self.key(name), f"unknown key{hint}")


def _expected(integer: bool, minimum: float | None, positive: bool) -> str:
    what = "an integer" if integer else "a number"
    if positive:
        return f"{what} > 0"
    if minimum is not None:
        return f"{what} >= {minimum:g}"
    return what


def _check_number(v: Any, file: str, key: str, *, integer: bool = False, minimum: float | None = None,
                  positive: bool = False) -> Any:
    expected = _expected(integer, minimum, positive)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(file, key, f"expected {expected}, got {_show(v)} ({_type_name(v)})")
    if isinstance(v, float) and not math.isfinite(v):
        raise ScenarioError(file, key, f"must be finite, got {v}")
    if integer:
        if isinstance(v, float):
            if not v.is_integer():
                raise ScenarioError(file, key, f"expected {expected}, got {v}")
            v = int(v)
    else:
        v = float(v)
    if positive and not v > 0:
        raise ScenarioError(file, key, f"must be > 0, got {v:g}")
    if minimum is not None and v < minimum:
        raise ScenarioError(file, key, f"must be >= {minimum:g}, got {v:g}")
    return v


def _number_list(v: Any, file: str, key: str, length: int, what: str) -> list[float]:
    if not isinstance(v, (list, tuple)) or len(v) != length:
        raise ScenarioError(file, key, f"expected {what} ({length} numbers), got {_show(v)}")
    return [_check_number(x, file, f"{key}[{i}]") for i, x in enumerate(v)]


# ----------------------------------------------------------------------------------------------
# Sections
# ----------------------------------------------------------------------------------------------

_TOP_KEYS = ("name", "description", "world", "motion", "actors", "robots", "planner", "formation", "starts")
_WORLD_KEYS = ("height_map", "grid_size", "flight_altitude", "time_step", "horizon")
_MOTION_KEYS = ("headings", "max_translation", "max_heading_change", "max_speed", "max_yaw_rate")
_CAMERA_KEYS = ("focal", "width", "height", "tilt", "render_scale", "near", "far")
_ACTOR_KEYS = ("name", "shape", "trajectory")
_ROBOT_KEYS = ("name", "camera", "start")
_PLANNER_KEYS = ("stationary_reward", "inter_robot_constraints", "round_robin_iterations")
_FORMATION_KEYS = ("robots_per_actor", "radius", "height", "orientations", "camera")
_SHAPE_KEYS = {"box": ("type", "width", "length", "height"), "cylinder": ("type", "radius", "height", "sides")}


def _camera(node: _Node) -> Camera:
    node.check(_CAMERA_KEYS)
    cam = Camera(
        focal=node.number("focal", positive=True),
        width=node.number("width", positive=True, integer=True),
        height=node.number("height", positive=True, integer=True),
        tilt=node.number("tilt"),
        render_scale=node.number("render_scale", default=0.1, positive=True),
        near=node.number("near", default=0.1, positive=True),
        far=node.number("far", default=1000.0, positive=True),
    )
    if cam.far <= cam.near:
        raise node.error("far", f"must be greater than near ({cam.near:g}), got {cam.far:g}")
    if cam.render_scale > 1:
        raise node.error("render_scale", f"must be <= 1, got {cam.render_scale:g}")
    return cam


def _height_map(node: _Node, base: Path) -> tuple[np.ndarray, str]:
    rel = node.string("height_map")
    path = base / rel
    key = node.key("height_map")
    if not path.is_file():
        raise ScenarioError(node.file, key, f"file not found: {path}")
    try:
        hm = np.load(path, allow_pickle=False)
    except Exception as exc:  # numpy raises several types for unreadable files
        raise ScenarioError(node.file, key, f"cannot read {path} as a .npy array ({exc})") from None
    if not isinstance(hm, np.ndarray) or hm.ndim != 2:
        shape = getattr(hm, "shape", None)
        raise ScenarioError(node.file, key, f"{path}: expected a 2-D array, got shape {shape}")
    if hm.size == 0:
        raise ScenarioError(node.file, key, f"{path}: the height map is empty")
    if not np.issubdtype(hm.dtype, np.number) or np.issubdtype(hm.dtype, np.complexfloating):
        raise ScenarioError(node.file, key, f"{path}: expected real numbers, got dtype {hm.dtype}")
    hm = hm.astype(np.float64)
    if not np.isfinite(hm).all():
        i, j = np.argwhere(~np.isfinite(hm))[0]
        raise ScenarioError(node.file, key, f"{path}: heights must be finite, cell [{i}, {j}] is {hm[i, j]}")
    if (hm < 0).any():
        i, j = np.argwhere(hm < 0)[0]
        raise ScenarioError(node.file, key, f"{path}: heights must be >= 0, cell [{i}, {j}] is {hm[i, j]:g}")
    return _readonly(hm), rel


def _world(node: _Node, base: Path) -> World:
    node.check(_WORLD_KEYS)
    hm, rel = _height_map(node, base)
    world = World(
        height_map=hm,
        grid_size=node.number("grid_size", default=1.0, positive=True),
        flight_altitude=node.number("flight_altitude", positive=True),
        time_step=node.number("time_step", positive=True),
        horizon=node.number("horizon", minimum=1, integer=True),
        height_map_file=rel,
    )
    return world


def _motion(node: _Node, time_step: float) -> MotionModel:
    node.check(_MOTION_KEYS)
    headings = node.number("headings", minimum=1, integer=True)
    per_step = [k for k in ("max_translation", "max_heading_change") if k in node.data]
    velocity = [k for k in ("max_speed", "max_yaw_rate") if k in node.data]
    if per_step and velocity:
        raise node.error(velocity[0], f"give either max_translation/max_heading_change (per step) or "
                                      f"max_speed/max_yaw_rate (per second), not both (found {per_step[0]})")
    if velocity:
        speed = node.number("max_speed", minimum=0)
        yaw_rate = node.number("max_yaw_rate", minimum=0)
        motion = MotionModel(headings, speed * time_step, yaw_rate * time_step, "velocity")
    else:
        motion = MotionModel(headings, node.number("max_translation", minimum=0),
                             node.number("max_heading_change", minimum=0), "per-step")
    return motion


def _shape(node: _Node) -> Box | Cylinder:
    kind = node.string("type")
    if kind not in _SHAPE_KEYS:
        close = difflib.get_close_matches(kind, list(_SHAPE_KEYS), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise node.error("type", f"expected 'box' or 'cylinder', got {kind!r}{hint}")
    node.check(_SHAPE_KEYS[kind])
    if kind == "box":
        shape: Box | Cylinder = Box(node.number("width", positive=True), node.number("length", positive=True),
                                    node.number("height", positive=True))
    else:
        shape = Cylinder(node.number("radius", positive=True), node.number("height", positive=True),
                         node.number("sides", minimum=3, integer=True))
    return shape


def _actor(node: _Node, index: int, horizon: int) -> Actor:
    node.check(_ACTOR_KEYS)
    name = node.string("name", default=f"actor{index}")
    shape = _shape(node.child("shape"))
    traj = node.items("trajectory", "a list of [x, y, theta] poses")
    key = node.key("trajectory")
    if len(traj) != horizon:
        raise ScenarioError(node.file, key, f"{len(traj)} poses, horizon is {horizon}")
    poses = [_number_list(p, node.file, f"{key}[{i}]", 3, "[x, y, theta]") for i, p in enumerate(traj)]
    return Actor(name=name, shape=shape, trajectory=_readonly(np.array(poses, dtype=np.float64).reshape(horizon, 3)))


def _robot(node: _Node, index: int) -> Robot:
    node.check(_ROBOT_KEYS)
    name = node.string("name", default=f"robot{index}")
    camera = _camera(node.child("camera"))
    start = node.raw("start", None)
    if start is not None:
        start = tuple(_number_list(start, node.file, node.key("start"), 4, "[x, y, z, theta]"))
    return Robot(name=name, camera=camera, start=start)


def _planner(node: _Node | None) -> PlannerSettings:
    if node is None:
        return PlannerSettings()
    node.check(_PLANNER_KEYS)
    d = PlannerSettings()
    p = PlannerSettings(
        stationary_reward=node.number("stationary_reward", default=d.stationary_reward, minimum=0),
        inter_robot_constraints=node.boolean("inter_robot_constraints", default=d.inter_robot_constraints),
        round_robin_iterations=node.number("round_robin_iterations", default=d.round_robin_iterations,
                                           minimum=1, integer=True),
    )
    return p


def _formation(node: _Node | None) -> FormationSettings | None:
    if node is None:
        return None
    node.check(_FORMATION_KEYS)
    f = FormationSettings(
        robots_per_actor=node.number("robots_per_actor", minimum=1, integer=True),
        radius=node.number("radius", positive=True),
        height=node.number("height", positive=True),
        orientations=node.number("orientations", default=8, minimum=1, integer=True),
        camera=_camera(node.child("camera")),
    )
    return f


def read_starts_csv(path: Path, n_robots: int) -> list[np.ndarray]:
    """Start configurations from a CSV of ``x,y,z,theta`` rows; configuration k is rows kN..kN+N-1.

    A header line ``x,y,z,theta`` is optional; blank lines are skipped and stray spaces around
    numbers are tolerated (the shipped corridor file has ``9,8 ,5,1.5``).
    """
    file = str(path)
    if not path.is_file():
        raise ScenarioError(file, "", "file not found")
    rows: list[list[float]] = []
    with open(path, newline="") as fh:
        for lineno, fields in enumerate(csv.reader(fh), start=1):
            cells = [c.strip() for c in fields]
            if not any(cells):
                continue
            if not rows and [c.lower() for c in cells] == ["x", "y", "z", "theta"]:
                continue
            where = f"line {lineno}"
            if len(cells) != 4:
                raise ScenarioError(file, where, f"expected 4 comma-separated numbers x,y,z,theta, "
                                                 f"got {len(cells)} fields: {','.join(fields)!r}")
            values = []
            for name, c in zip("x y z theta".split(), cells):
                try:
                    v = float(c)
                except ValueError:
                    raise ScenarioError(file, where, f"{name}: expected a number, got {c!r}") from None
                if not math.isfinite(v):
                    raise ScenarioError(file, where, f"{name}: must be finite, got {c}")
                values.append(v)
            rows.append(values)
    if not rows:
        raise ScenarioError(file, "", "no start poses")
    if len(rows) % n_robots:
        raise ScenarioError(file, "", f"{len(rows)} rows is not a multiple of the {n_robots} robots "
                                      f"(configuration k is rows k*{n_robots} .. k*{n_robots}+{n_robots - 1})")
    arr = np.array(rows, dtype=np.float64)
    return [arr[k:k + n_robots] for k in range(0, len(rows), n_robots)]


def _check_starts(configs: list[np.ndarray], world: World, file: str,
                  where: Callable[[int, int], str]) -> None:
    nx, ny = world.shape
    blocked = world.blocked
    for k, poses in enumerate(configs):
        seen: dict[tuple[int, int], int] = {}
        for r, (x, y, z, _theta) in enumerate(poses):
            i, j = world.cell_of(x, y)
            loc = where(k, r)
            if not (0 <= i < nx and 0 <= j < ny):
                raise ScenarioError(file, loc, f"start ({x:g}, {y:g}) is outside the map "
                                               f"(x in [0, {nx * world.grid_size:g}), y in [0, {ny * world.grid_size:g}))")
            if blocked[i, j]:
                raise ScenarioError(file, loc, f"start ({x:g}, {y:g}) is inside blocked cell [{i}, {j}] "
                                               f"(height {world.height_map[i, j]:g} >= flight altitude "
                                               f"{world.flight_altitude:g})")
            if abs(z - world.flight_altitude) > 1e-9:
                raise ScenarioError(file, loc, f"start z = {z:g}, robots fly at the flight altitude "
                                               f"{world.flight_altitude:g}")
            if (i, j) in seen:
                raise ScenarioError(file, loc, f"robots {seen[(i, j)]} and {r} both start in cell [{i}, {j}]")
            seen[(i, j)] = r


# ----------------------------------------------------------------------------------------------
# Loading
# ----------------------------------------------------------------------------------------------


def shipped_names() -> list[str]:
    """Names of the scenarios shipped with the package (the paper's five)."""
    root = resources.files("greedy_perspectives.scenarios")
    return sorted(p.name for p in root.iterdir() if p.is_dir() and (p / SCENARIO_FILE).is_file())


def resolve(spec: str | os.PathLike) -> Path:
    """The scenario file for ``spec``: a YAML file, a directory holding ``scenario.yaml``, or a shipped name."""
    path = Path(spec)
    if path.is_dir():
        path = path / SCENARIO_FILE
    if path.is_file():
        return path
    text = str(spec)
    if os.sep not in text and not text.endswith((".yaml", ".yml")):
        root = resources.files("greedy_perspectives.scenarios")
        candidate = root / text / SCENARIO_FILE
        if candidate.is_file():
            return Path(str(candidate))
        names = shipped_names()
        close = difflib.get_close_matches(text, names, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else f"; shipped scenarios: {', '.join(names)}"
        raise ScenarioError(text, "", f"no such file or shipped scenario{hint}")
    raise ScenarioError(text, "", "file not found")


def load(spec: str | os.PathLike) -> Scenario:
    """Load and validate a scenario (a path or a shipped name); raises :class:`ScenarioError`."""
    path = resolve(spec)
    file = str(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(file, "", f"cannot read file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ScenarioError(file, where, f"invalid YAML: {problem}") from None
    if data is None:
        raise ScenarioError(file, "", "the file is empty")
    return from_dict(data, path)


def from_dict(data: Any, path: str | os.PathLike) -> Scenario:
    """Validate an already-parsed scenario mapping; relative files resolve against ``path``'s folder."""
    path = Path(path)
    file = str(path)
    base = path.parent
    top = _Node(data, "", file)
    top.check(_TOP_KEYS)
    name = top.string("name", default=base.name or path.stem)
    description = top.string("description", default="")
    world = _world(top.child("world"), base)
    motion = _motion(top.child("motion"), world.time_step)

    actors_raw = top.items("actors", "a list of actors")
    if not actors_raw:
        raise top.error("actors", "at least one actor is needed")
    actors = tuple(_actor(_Node(a, f"actors[{i}]", file), i, world.horizon) for i, a in enumerate(actors_raw))

    robots_raw = top.items("robots", "a list of robots")
    if not robots_raw:
        raise top.error("robots", "at least one robot is needed")
    robots = tuple(_robot(_Node(r, f"robots[{i}]", file), i) for i, r in enumerate(robots_raw))

    planner = _planner(top.child("planner", None))
    formation = _formation(top.child("formation", None))

    starts_rel = top.raw("starts", None)
    has_own = [r.start is not None for r in robots]
    if starts_rel is not None:
        if not isinstance(starts_rel, str):
            raise top.error("starts", f"expected the name of a CSV file, got {_show(starts_rel)}")
        if any(has_own):
            i = has_own.index(True)
            raise ScenarioError(file, f"robots[{i}].start", "give start poses either per robot or in the "
                                                            "starts CSV, not both")
        csv_path = base / starts_rel
        configs = read_starts_csv(csv_path, len(robots))
        _check_starts(configs, world, str(csv_path),
                      lambda k, r: f"configuration {k}, robot {r} (line {_csv_line(csv_path, k * len(robots) + r)})")
        starts_file = starts_rel
    else:
        if not all(has_own):
            i = has_own.index(False)
            raise ScenarioError(file, f"robots[{i}].start", "missing (give every robot a start pose, or a "
                                                            "'starts' CSV file at the top level)")
        configs = [np.array([r.start for r in robots], dtype=np.float64)]
        _check_starts(configs, world, file, lambda k, r: f"robots[{r}].start")
        starts_file = ""
    return Scenario(
        name=name,
        description=description,
        world=world,
        motion=motion,
        actors=actors,
        robots=robots,
        planner=planner,
        formation=formation,
        starts=tuple(_readonly(c) for c in configs),
        path=file,
        starts_file=starts_file,
    )


def _csv_line(path: Path, row: int) -> int:
    """1-based line number of data row ``row`` (0-based) in a starts CSV, for messages."""
    n = -1
    with open(path, newline="") as fh:
        for lineno, fields in enumerate(csv.reader(fh), start=1):
            cells = [c.strip() for c in fields]
            if not any(cells) or (n < 0 and [c.lower() for c in cells] == ["x", "y", "z", "theta"]):
                continue
            n += 1
            if n == row:
                return lineno
    return -1
