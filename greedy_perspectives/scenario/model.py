"""Scenario values: the frozen types a scenario is made of, and the named limits a file must keep.

The frozen value types (:class:`Camera`, :class:`World`, :class:`Scenario`, ...) carry their units
in their field comments; arrays inside them are read-only. Conventions (``../shared/REFERENCE.md``,
"World" and "Discrete planning model"):

- height-map cell ``map[i, j]`` is the solid box ``x in [i, i+1) g, y in [j, j+1) g, z in [0, h]``;
- a cell is blocked for the robots when its height is ``>= flight_altitude``;
- heading ``k`` of ``K`` is the yaw ``2 pi k / K``; at yaw 0 a camera looks along world ``+y``;
- a start pose ``(x, y, z, theta)`` becomes the state ``(floor(x/g), floor(y/g), h)`` with ``h`` =
  ``theta / (2 pi / K)`` truncated toward zero and wrapped into ``0..K-1`` (the authors' rule).

The state and pose bounds every query is checked against are :mod:`.bounds`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

# ----------------------------------------------------------------------------------------------
# Named defaults and limits (each with its unit and reason)
# ----------------------------------------------------------------------------------------------

DEFAULT_RENDER_SCALE = 0.1  # 1: render 4000 x 3000 px as 400 x 300, counts x 100 (docs/scenarios.md)
DEFAULT_NEAR = 0.1  # m: near clipping distance of a camera
DEFAULT_FAR = 1000.0  # m: far clipping distance, beyond any shipped map
MAX_ALTITUDE = 1000.0  # m: poses need 0 <= z <= this (catches millimetres given for metres)
MAX_ABS_YAW = 100.0  # rad: poses need |yaw| <= this (about 16 turns; catches degrees for radians)

# Limits a scenario file must keep (checked at load, scenario/reader.py), so that validation
# rejects what would later crash or hang (each with its unit and reason).
NAME_PATTERN = r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}"  # scenario names: output file names and URL parts
NAME_CHARACTERS = "letters, digits, '.', '_' and '-', starting with a letter or digit, at most 64"
MAX_HEIGHT = MAX_ALTITUDE  # m: height-map cells, actor heights, flight and formation altitude
#   (float32 geometry: past ~1e7 m a metre is lost, near 3e38 m it overflows)
MAX_RENDER_SIDE = 2048  # px: rendered width or height (render_scale x size): GL framebuffers
MAX_HEADINGS = 360  # headings per turn (1 degree): the state graph and memo grow with it
MAX_TRANSLATION_CELLS = 10  # cells: max_translation / grid_size; successors grow as its square
MAX_HORIZON = 1000  # time steps: one actor pose per step is in the file; memo and plans grow with it
MAX_CYLINDER_SIDES = 256  # sides of a cylinder actor: one reward face each
MAX_ROBOTS_PER_ACTOR = 64  # formation robots around one actor: one camera and one render each
MAX_ORIENTATIONS = 360  # formation orientations per step: one render batch each
MAX_MEMO_BYTES = 2 * 1024**3  # bytes: the oracle's dense memo, horizon x nx x ny x headings x faces x 4
MAX_LEVELS = 16  # altitude levels (motion.altitudes): the state graph and the renders grow with them
MAX_CLIMB = MAX_LEVELS - 1  # levels per step (motion.max_climb): more than every level is meaningless
#: ``planner.inter_robot``: what two robots may not share at one step. ``cell``: the grid cell at
#: any level (the default: vertical separation is not assumed safe); ``cell-and-level``: the cell
#: at the same altitude level (robots may stack).
INTER_ROBOT_RULES = ("cell", "cell-and-level")

# Tolerance for "within the maximum translation / rotation" comparisons, so that a bound written
# as 0.7854 admits the heading step 2 pi / 8 = 0.785398... and sqrt(2) is admitted by 1.4143.
_BOUND_TOL = 1e-6

STATE_COLUMNS = ("x", "y", "heading", "t")
POSE_COLUMNS = ("x", "y", "z", "yaw", "t")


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
    render_scale: float = DEFAULT_RENDER_SCALE  # rendered size / full size
    near: float = DEFAULT_NEAR  # m
    far: float = DEFAULT_FAR  # m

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
        """``width / height`` (dimensionless)."""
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
        """``(nx, ny)`` cells."""
        return tuple(self.height_map.shape)

    @property
    def blocked(self) -> np.ndarray:
        """``(nx, ny) bool``: cells a robot may not enter (height >= flight altitude)."""
        return self.height_map >= self.flight_altitude

    @property
    def blocks_flight(self) -> bool:
        """Whether any obstacle reaches the flight altitude (Table I, "Env Collision")."""
        return bool(self.blocked.any())

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """The grid cell holding the point ``(x, y)`` (m)."""
        return (math.floor(x / self.grid_size), math.floor(y / self.grid_size))

    def cell_centre(self, i: int, j: int) -> tuple[float, float, float]:
        """The pose position (m) of a state in cell ``(i, j)``: the cell centre at the flight altitude."""
        g = self.grid_size
        return ((i + 0.5) * g, (j + 0.5) * g, self.flight_altitude)


@dataclass(frozen=True)
class MotionModel:
    """Per-step motion bounds (paper section "Motion Model").

    ``max_translation`` (m) and ``max_heading_change`` (rad) bound one time step; when the
    scenario gives velocities instead they have been multiplied by the time step (``source``
    says which form the file used).

    ``altitudes`` (m, strictly increasing) are the flight levels a robot may choose, level ``l``
    at ``altitudes[l]``; ``()`` (the default) is the single level at the world's flight altitude
    (:attr:`Scenario.altitudes`), the paper's model. ``max_climb`` bounds the level change per
    step (levels; it has no effect with one level).
    """

    headings: int
    max_translation: float  # m per step
    max_heading_change: float  # rad per step
    source: str = "per-step"  # "per-step" or "velocity"
    altitudes: tuple[float, ...] = ()  # m, increasing; () = (world.flight_altitude,)
    max_climb: int = 1  # levels per step

    def level_changes(self, n_levels: int) -> np.ndarray:
        """``(n,) int64`` level steps within ``max_climb`` among ``n_levels`` levels, ordered
        0, -1, +1, -2, +2, ... (part of the tie-break rule: staying at a level first, then down)."""
        kmax = min(int(self.max_climb), max(int(n_levels) - 1, 0))
        out = [0]
        for k in range(1, kmax + 1):
            out += [-k, k]
        return np.array(out, dtype=np.int64)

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
        taken = {0}  # headings reached so far, mod K (a set: O(K), not O(K^2))
        for k in range(1, kmax + 1):
            for s in (-k, k):
                if s % self.headings not in taken:
                    taken.add(s % self.headings)
                    out.append(s)
        return np.array(out, dtype=np.int64)


@dataclass(frozen=True)
class PlannerSettings:
    """Settings of the sequential planners (paper eq. stationary; Alg. 1)."""

    stationary_reward: float = 100.0  # epsilon of eq. stationary, per robot per step without translation
    inter_robot_constraints: bool = True
    round_robin_iterations: int = 5
    inter_robot: str = "cell"  # one of INTER_ROBOT_RULES: what two robots may not share at a step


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
    starts: tuple[np.ndarray, ...]  # each (n_robots, 4) float64: x, y, z (m), theta (rad)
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

    @property
    def altitudes(self) -> tuple[float, ...]:
        """The flight levels in m, increasing: ``motion.altitudes``, or the flight altitude alone."""
        return tuple(self.motion.altitudes) or (float(self.world.flight_altitude),)

    @property
    def n_levels(self) -> int:
        """Number of altitude levels (1: the paper's single flight altitude)."""
        return len(self.altitudes)

    def start_levels(self, k: int = 0) -> np.ndarray:
        """``(n_robots,) int64`` altitude level of each start pose of configuration ``k`` (the level
        whose altitude is the pose's z; the reader checks that there is one)."""
        return level_of(self.start_poses(k)[:, 2], self.altitudes)

    def level_blocked(self) -> np.ndarray:
        """``(n_levels, nx, ny) bool``: cells blocked at each level (height >= that altitude)."""
        hm = self.world.height_map
        return np.stack([hm >= z for z in self.altitudes])

    def with_robots(self, n: int) -> Scenario:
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


ALTITUDE_TOL = 1e-9  # m: a start's z matches a level's altitude within this (the CSV's decimals)


def level_of(z: ArrayLike, altitudes: tuple[float, ...]) -> np.ndarray:
    """``(n,) int64`` index of the level whose altitude equals each ``z (n,)`` m (within
    :data:`ALTITUDE_TOL`), ``-1`` where none does."""
    z = np.asarray(z, dtype=np.float64).reshape(-1)
    alt = np.asarray(altitudes, dtype=np.float64)
    match = np.abs(z[:, None] - alt[None, :]) <= ALTITUDE_TOL  # (n, L)
    return np.where(match.any(axis=1), np.argmax(match, axis=1), -1).astype(np.int64)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.flags.writeable = False
    return a
