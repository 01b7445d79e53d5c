"""Reading and validating a scenario file (the format: ``docs/scenarios.md``).

:func:`load` resolves a path or a shipped name (:func:`~.catalog.resolve`), parses the YAML and
hands the mapping to :func:`from_dict`, which validates it section by section and returns a frozen
:class:`~.model.Scenario`. Relative files (the height map, the starts CSV) resolve against the
scenario file's folder. The YAML layer (safe loading, typed getters with key paths) is
:mod:`.yamlnode`, the height-map file :mod:`.heightmap`, the starts CSV :mod:`.starts`.

Every problem is reported as one :class:`~greedy_perspectives.errors.ScenarioError` naming the
file and the key path (``actors[1].trajectory: 14 poses, horizon is 15``). Unknown keys are
rejected before anything in their mapping is read, with a did-you-mean suggestion, so a misspelt
required key is reported as misspelt, not as missing. Booleans are never numbers; numbers must be
finite; an *integer* also accepts a float with no fractional part.

Also rejected, each with a named limit of :mod:`.model` and its reason: a ``name`` that is not a
slug (:data:`~.model.NAME_CHARACTERS`: it names output files and URLs), a key given twice in one
mapping (YAML would keep only the last), two robots or two actors with one name (they head CSV
columns), heights above :data:`~.model.MAX_HEIGHT`, rendered sizes above
:data:`~.model.MAX_RENDER_SIDE`, and headings, translations, horizons, cylinder sides, formation
sizes and a dense memo past their ``MAX_*`` bounds. A file that is not UTF-8, nested too deeply or
holds a CSV field past the csv module's limit is one error too, never a traceback. Values shown in
messages are cut short without being expanded (an aliased YAML value may be huge when printed).
"""

from __future__ import annotations

import difflib
import os
import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import ScenarioError
from .catalog import resolve
from .heightmap import HEIGHT_WHY, _height_map
from .model import (
    DEFAULT_FAR,
    DEFAULT_NEAR,
    DEFAULT_RENDER_SCALE,
    INTER_ROBOT_RULES,
    MAX_CLIMB,
    MAX_CYLINDER_SIDES,
    MAX_HEADINGS,
    MAX_HEIGHT,
    MAX_HORIZON,
    MAX_LEVELS,
    MAX_MEMO_BYTES,
    MAX_ORIENTATIONS,
    MAX_RENDER_SIDE,
    MAX_ROBOTS_PER_ACTOR,
    MAX_TRANSLATION_CELLS,
    NAME_CHARACTERS,
    NAME_PATTERN,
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
)
from .starts import _check_starts, _csv_line, read_starts_csv
from .yamlnode import _check_number, _Node, _number_list, _show, _type_name, _UniqueKeyLoader

__all__ = ["load", "from_dict"]

# ----------------------------------------------------------------------------------------------
# Sections
# ----------------------------------------------------------------------------------------------

_TOP_KEYS = ("name", "description", "world", "motion", "actors", "robots", "planner", "formation", "starts")
_WORLD_KEYS = ("height_map", "grid_size", "flight_altitude", "time_step", "horizon")
_MOTION_KEYS = ("headings", "max_translation", "max_heading_change", "max_speed", "max_yaw_rate", "altitudes",
                "max_climb")
_CAMERA_KEYS = ("focal", "width", "height", "tilt", "render_scale", "near", "far")
_ACTOR_KEYS = ("name", "shape", "trajectory")
_ROBOT_KEYS = ("name", "camera", "start")
_PLANNER_KEYS = ("stationary_reward", "inter_robot_constraints", "round_robin_iterations", "inter_robot")
_FORMATION_KEYS = ("robots_per_actor", "radius", "height", "orientations", "camera")
_SHAPE_KEYS = {"box": ("type", "width", "length", "height"), "cylinder": ("type", "radius", "height", "sides")}


def _camera(node: _Node) -> Camera:
    node.check(_CAMERA_KEYS)
    cam = Camera(
        focal=node.number("focal", positive=True),
        width=node.number("width", positive=True, integer=True),
        height=node.number("height", positive=True, integer=True),
        tilt=node.number("tilt"),
        render_scale=node.number("render_scale", default=DEFAULT_RENDER_SCALE, positive=True),
        near=node.number("near", default=DEFAULT_NEAR, positive=True),
        far=node.number("far", default=DEFAULT_FAR, positive=True),
    )
    if cam.far <= cam.near:
        raise node.error("far", f"must be greater than near ({cam.near:g}), got {cam.far:g}")
    if cam.render_scale > 1:
        raise node.error("render_scale", f"must be <= 1, got {cam.render_scale:g}")
    rw, rh = cam.render_size
    if max(rw, rh) > MAX_RENDER_SIDE:
        side = "width" if rw >= rh else "height"
        raise node.error(side, f"renders at {rw} x {rh} px (render_scale {cam.render_scale:g}), more than "
                               f"MAX_RENDER_SIDE {MAX_RENDER_SIDE} px per side (GL framebuffer size); lower "
                               f"{side} or render_scale")
    return cam


_TRANSLATION_WHY = f"MAX_TRANSLATION_CELLS: {MAX_TRANSLATION_CELLS} cells of the grid, the successors of a state"


def _world(node: _Node, base: Path) -> World:
    node.check(_WORLD_KEYS)
    hm, rel = _height_map(node, base)
    world = World(
        height_map=hm,
        grid_size=node.number("grid_size", default=1.0, positive=True),
        flight_altitude=node.number("flight_altitude", positive=True, maximum=MAX_HEIGHT, why=HEIGHT_WHY),
        time_step=node.number("time_step", positive=True),
        horizon=node.number("horizon", minimum=1, integer=True, maximum=MAX_HORIZON,
                            why="MAX_HORIZON: one actor pose per step; memo and plans grow with it"),
        height_map_file=rel,
    )
    return world


def _motion(node: _Node, world: World) -> MotionModel:
    """The motion model; its altitudes as :func:`_altitudes` reads them."""
    time_step, grid_size = world.time_step, world.grid_size
    node.check(_MOTION_KEYS)
    headings = node.number("headings", minimum=1, integer=True, maximum=MAX_HEADINGS,
                           why="MAX_HEADINGS: the state graph and the memo grow with it")
    per_step = [k for k in ("max_translation", "max_heading_change") if k in node.data]
    velocity = [k for k in ("max_speed", "max_yaw_rate") if k in node.data]
    if per_step and velocity:
        raise node.error(velocity[0], f"give either max_translation/max_heading_change (per step) or "
                                      f"max_speed/max_yaw_rate (per second), not both (found {per_step[0]})")
    reach = MAX_TRANSLATION_CELLS * grid_size  # m per step
    if velocity:
        speed = node.number("max_speed", minimum=0, maximum=reach / time_step,
                            why=f"{_TRANSLATION_WHY}, per time step {time_step:g} s")
        yaw_rate = node.number("max_yaw_rate", minimum=0)
        motion = MotionModel(headings, speed * time_step, yaw_rate * time_step, "velocity")
    else:
        motion = MotionModel(headings, node.number("max_translation", minimum=0, maximum=reach,
                                                   why=_TRANSLATION_WHY),
                             node.number("max_heading_change", minimum=0), "per-step")
    max_climb = node.number("max_climb", default=1, minimum=1, integer=True, maximum=MAX_CLIMB,
                            why=f"MAX_CLIMB: at most {MAX_CLIMB} levels apart")
    return replace(motion, altitudes=_altitudes(node, world.flight_altitude), max_climb=max_climb)


def _altitudes(node: _Node, flight_altitude: float) -> tuple[float, ...]:
    """``motion.altitudes``: 1..MAX_LEVELS strictly increasing altitudes (m), each > 0 and <=
    MAX_HEIGHT. Absent, or the flight altitude alone, is the paper's single level: ``()``."""
    if node.data.get("altitudes") is None:
        return ()
    raw = node.raw("altitudes")
    expected = f"a list of 1 to {MAX_LEVELS} increasing altitudes in m, e.g. [3, 5, 7]"
    if not isinstance(raw, list) or not raw:
        raise node.error("altitudes", f"expected {expected}, got {_show(raw)} ({_type_name(raw)})")
    if len(raw) > MAX_LEVELS:
        raise node.error("altitudes", f"{len(raw)} levels, more than MAX_LEVELS {MAX_LEVELS} (the state graph "
                                      f"and the renders grow with them)")
    key = node.key("altitudes")
    alts = [_check_number(v, node.file, f"{key}[{i}]", positive=True) for i, v in enumerate(raw)]
    for i, z in enumerate(alts):
        if z > MAX_HEIGHT:
            raise ScenarioError(node.file, f"{key}[{i}]", f"must be <= {MAX_HEIGHT:g} ({HEIGHT_WHY}), got {z:g}")
        if i and not z > alts[i - 1]:
            raise ScenarioError(node.file, f"{key}[{i}]", f"altitudes must be strictly increasing, got {z:g} "
                                                          f"after {alts[i - 1]:g}")
    if alts == [float(flight_altitude)]:
        return ()
    return tuple(alts)


def _shape(node: _Node) -> Box | Cylinder:
    kind = node.string("type")
    if kind not in _SHAPE_KEYS:
        close = difflib.get_close_matches(kind, list(_SHAPE_KEYS), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise node.error("type", f"expected 'box' or 'cylinder', got {kind!r}{hint}")
    node.check(_SHAPE_KEYS[kind])
    if kind == "box":
        shape: Box | Cylinder = Box(node.number("width", positive=True), node.number("length", positive=True),
                                    node.number("height", positive=True, maximum=MAX_HEIGHT, why=HEIGHT_WHY))
    else:
        shape = Cylinder(node.number("radius", positive=True),
                         node.number("height", positive=True, maximum=MAX_HEIGHT, why=HEIGHT_WHY),
                         node.number("sides", minimum=3, integer=True, maximum=MAX_CYLINDER_SIDES,
                                     why="MAX_CYLINDER_SIDES: one reward face each"))
    return shape


def _actor(node: _Node, index: int, horizon: int) -> Actor:
    node.check(_ACTOR_KEYS)
    name = node.string("name", default=f"actor{index}")
    shape = _shape(node.section("shape"))
    traj = node.items("trajectory", "a list of [x, y, theta] poses")
    key = node.key("trajectory")
    if len(traj) != horizon:
        raise ScenarioError(node.file, key, f"{len(traj)} poses, horizon is {horizon}")
    poses = [_number_list(p, node.file, f"{key}[{i}]", 3, "[x, y, theta]") for i, p in enumerate(traj)]
    return Actor(name=name, shape=shape, trajectory=_readonly(np.array(poses, dtype=np.float64).reshape(horizon, 3)))


def _robot(node: _Node, index: int) -> Robot:
    node.check(_ROBOT_KEYS)
    name = node.string("name", default=f"robot{index}")
    camera = _camera(node.section("camera"))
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
        inter_robot=node.string("inter_robot", default=d.inter_robot),
    )
    if p.inter_robot not in INTER_ROBOT_RULES:
        close = difflib.get_close_matches(p.inter_robot, list(INTER_ROBOT_RULES), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise node.error("inter_robot", f"expected one of {', '.join(INTER_ROBOT_RULES)}, got "
                                        f"{p.inter_robot!r}{hint}")
    return p


def _formation(node: _Node | None) -> FormationSettings | None:
    if node is None:
        return None
    node.check(_FORMATION_KEYS)
    f = FormationSettings(
        robots_per_actor=node.number("robots_per_actor", minimum=1, integer=True, maximum=MAX_ROBOTS_PER_ACTOR,
                                     why="MAX_ROBOTS_PER_ACTOR: one camera and one render each"),
        radius=node.number("radius", positive=True),
        height=node.number("height", positive=True, maximum=MAX_HEIGHT, why=HEIGHT_WHY),
        orientations=node.number("orientations", default=8, minimum=1, integer=True, maximum=MAX_ORIENTATIONS,
                                 why="MAX_ORIENTATIONS: one render batch each"),
        camera=_camera(node.section("camera")),
    )
    return f


def _starts(top: _Node, robots: tuple[Robot, ...], world: World, base: Path,
            altitudes: tuple[float, ...] = ()) -> tuple[list[np.ndarray], str]:
    """The start configurations, from the ``starts`` CSV or the robots' own ``start`` poses (one of
    the two, never both), checked; and the CSV's name as written (``""`` without one)."""
    file = top.file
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
                      lambda k, r: f"configuration {k}, robot {r} (line {_csv_line(csv_path, k * len(robots) + r)})",
                      altitudes)
        return configs, starts_rel
    if not all(has_own):
        i = has_own.index(False)
        raise ScenarioError(file, f"robots[{i}].start", "missing (give every robot a start pose, or a "
                                                        "'starts' CSV file at the top level)")
    configs = [np.array([r.start for r in robots], dtype=np.float64)]
    _check_starts(configs, world, file, lambda k, r: f"robots[{r}].start", altitudes)
    return configs, ""


_NAME_RE = re.compile(NAME_PATTERN)


def _name(top: _Node, fallback: str) -> str:
    """The scenario's name: a slug (:data:`~.model.NAME_PATTERN`), since it names output files
    (``<name>-<planner>-<start>.json``) and URLs (``/scenarios/<name>``). Without a ``name`` key,
    the folder's name with every other character replaced by ``-``."""
    if top.data.get("name") is None:
        slug = re.sub(r"[^A-Za-z0-9._-]", "-", fallback).lstrip("._-")[:64]
        return slug or "scenario"
    name = top.string("name")
    if not _NAME_RE.fullmatch(name):
        raise top.error("name", f"{_show(name)} is not a valid name ({NAME_CHARACTERS}): it names output "
                                f"files and URLs")
    return name


def _unique_names(file: str, section: str, names: list[str]) -> None:
    """Two robots (or actors) may not share a name: they head the columns of run CSVs."""
    first: dict[str, int] = {}
    for i, n in enumerate(names):
        if n in first:
            raise ScenarioError(file, f"{section}[{i}].name", f"{n!r} is already the name of "
                                                             f"{section}[{first[n]}]; names must differ")
        first[n] = i


def _check_memo(top: _Node, world: World, motion: MotionModel, actors: tuple[Actor, ...]) -> None:
    """The oracle's dense memo (horizon x nx x ny x headings x faces float32) fits MAX_MEMO_BYTES."""
    faces = sum(a.shape.sides + 2 if isinstance(a.shape, Cylinder) else 6 for a in actors)  # geometry.actor_mesh
    nx, ny = world.shape
    size = world.horizon * nx * ny * motion.headings * faces * 4
    if size > MAX_MEMO_BYTES:
        raise ScenarioError(top.file, "world", f"the reward memo would take {size / 2**30:.1f} GiB (horizon "
                                               f"{world.horizon} x {nx} x {ny} cells x {motion.headings} headings "
                                               f"x {faces} faces x 4 bytes), more than MAX_MEMO_BYTES "
                                               f"{MAX_MEMO_BYTES // 2**30} GiB; use a smaller map, horizon or "
                                               f"headings")


# ----------------------------------------------------------------------------------------------
# Loading
# ----------------------------------------------------------------------------------------------


def load(spec: str | os.PathLike) -> Scenario:
    """Load and validate a scenario (a path or a shipped name); raises :class:`ScenarioError`."""
    path = resolve(spec)
    file = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(file, "", f"cannot read file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(file, "", f"not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset "
                                      f"{exc.start})") from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader)
    except RecursionError:
        raise ScenarioError(file, "", "invalid YAML: nested too deeply") from None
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
    name = _name(top, base.name or path.stem)
    description = top.string("description", default="")
    world = _world(top.section("world"), base)
    motion = _motion(top.section("motion"), world)

    actors_raw = top.items("actors", "a list of actors")
    if not actors_raw:
        raise top.error("actors", "at least one actor is needed")
    actors = tuple(_actor(_Node(a, f"actors[{i}]", file), i, world.horizon) for i, a in enumerate(actors_raw))

    robots_raw = top.items("robots", "a list of robots")
    if not robots_raw:
        raise top.error("robots", "at least one robot is needed")
    robots = tuple(_robot(_Node(r, f"robots[{i}]", file), i) for i, r in enumerate(robots_raw))
    _unique_names(file, "actors", [a.name for a in actors])
    _unique_names(file, "robots", [r.name for r in robots])
    _check_memo(top, world, motion, actors)

    planner = _planner(top.child("planner", None))
    formation = _formation(top.child("formation", None))
    configs, starts_file = _starts(top, robots, world, base, motion.altitudes)
    return Scenario(name=name, description=description, world=world, motion=motion, actors=actors,
                    robots=robots, planner=planner, formation=formation,
                    starts=tuple(_readonly(c) for c in configs), path=file, starts_file=starts_file)
