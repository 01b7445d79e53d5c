"""Bad scenario files, one table row each: what is wrong, and the exact one-line error.

Each row edits a fresh copy of the shipped Split folder (its parsed YAML, its raw text, its starts
CSV or its height map) and expects :func:`greedy_perspectives.scenario.load` to raise a
:class:`ScenarioError` whose text is exactly the row's message, with ``{yaml}``, ``{csv}`` and
``{map}`` standing for the files' paths. The CLI surface of the same errors (``scenario
validate`` goes on past a bad file, exit 2) is tested at the end. Issue 11 section 3 added the
rows about names, duplicate keys and names, limits, encodings, nesting and "billion laughs".
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from greedy_perspectives import scenario as S
from greedy_perspectives.cli import cli
from greedy_perspectives.errors import ScenarioError
from greedy_perspectives.scenario import model

from .conftest import SCENARIOS

Edit = Callable[[Path, dict], "str | bytes | None"]  # returns raw YAML to write instead of the dump


def put(where: str, value: Any) -> Edit:
    """Set ``data[where]`` (a dotted path with [i] indices, e.g. ``robots[0].camera.width``)."""

    def edit(folder: Path, data: dict) -> None:
        parts = where.replace("[", ".").replace("]", "").split(".")
        node: Any = data
        for p in parts[:-1]:
            node = node[int(p)] if p.isdigit() else node[p]
        last = parts[-1]
        if value is DELETE:
            del node[int(last) if last.isdigit() else last]
        else:
            node[int(last) if last.isdigit() else last] = value
        return None

    return edit


DELETE = object()


def edits(*steps: Edit) -> Edit:
    def edit(folder: Path, data: dict) -> None:
        for s in steps:
            s(folder, data)

    return edit


def text(raw: str | bytes) -> Edit:
    return lambda folder, data: raw


def replaced(old: str, new: str) -> Edit:
    """The shipped text with ``old`` (once) replaced by ``new``."""

    def edit(folder: Path, data: dict) -> str:
        t = (SCENARIOS / "split" / "scenario.yaml").read_text()
        assert t.count(old) == 1, old
        return t.replace(old, new)

    return edit


def csv_text(raw: str | bytes) -> Edit:
    def edit(folder: Path, data: dict) -> None:
        (folder / "starts.csv").write_bytes(raw if isinstance(raw, bytes) else raw.encode())

    return edit


def height_map(make: Callable[[np.ndarray], Any]) -> Edit:
    def edit(folder: Path, data: dict) -> None:
        hm = np.load(SCENARIOS / "split" / "map.npy")
        np.save(folder / "map.npy", make(hm.copy()), allow_pickle=True)

    return edit


def cell(i: int, j: int, v: float) -> Callable[[np.ndarray], np.ndarray]:
    def make(hm: np.ndarray) -> np.ndarray:
        hm[i, j] = v
        return hm

    return make


def laughs(depth: int = 30) -> str:
    """A YAML "billion laughs": ``depth`` anchors, each a list of ten aliases of the one before
    (printed in full, the last one would be 10**depth items)."""
    lines = ["[&a0 [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]"]
    lines += [f", &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]" for k in range(1, depth)]
    return "".join(lines) + "]"


def deep_list(n: int) -> str:
    return "[" * n + "]" * n


def starts_rows(rows: list[str]) -> Edit:
    return csv_text("x,y,z,theta\n" + "\n".join(rows) + "\n")


GOOD_STARTS = ["15,1,5,0", "12,3,5,-1.5", "16,6,5,0", "19,3,5,0"]
BOX = {"type": "box", "width": 1, "length": 1, "height": 2.5}
CAM = {"focal": 2500, "width": 4000, "height": 3000, "tilt": 1.2, "render_scale": 0.1}
LAUGH = "[[1, 2, 3, 4, ...], [[1, 2, 3, 4, ...], [1, 2, 3, 4, ...]..."  # the first 60 characters
SLUG = "letters, digits, '.', '_' and '-', starting with a letter or digit, at most 64"
T = "{yaml}: "


def bad_name(name: str, shown: str) -> tuple[str, Edit, str]:
    return (f"name {shown}", put("name", name),
            T + f"name: {shown} is not a valid name ({SLUG}): it names output files and URLs")


def _with_laughs_start(folder: Path, data: dict) -> str:
    """Start poses per robot instead of the CSV, robot 0's a "billion laughs"."""
    data.pop("starts")
    for i, r in enumerate(data["robots"]):
        r["start"] = [15 + i, 1, 5, 0]
    return yaml.safe_dump(data, sort_keys=False).replace("start:\n  - 15\n  - 1\n  - 5\n  - 0", "start: " + laughs(), 1)


# id, edit, exact message
ROWS: list[tuple[str, Edit, str]] = [
    # -- the name is a slug (issue 11: path traversal through the name) --
    bad_name("../../../escaped", "'../../../escaped'"),
    bad_name("a/b", "'a/b'"),
    bad_name("..", "'..'"),
    bad_name(".", "'.'"),
    bad_name("", "''"),
    bad_name(".hidden", "'.hidden'"),
    bad_name("-rf", "'-rf'"),
    bad_name("_x", "'_x'"),
    bad_name("has space", "'has space'"),
    bad_name("a\\b", "'a\\\\b'"),
    bad_name("tab\tname", "'tab\\tname'"),
    bad_name("new\nline", "'new\\nline'"),
    bad_name("semi;colon", "'semi;colon'"),
    bad_name("q?x", "'q?x'"),
    bad_name("hash#x", "'hash#x'"),
    bad_name("pct%2e", "'pct%2e'"),
    bad_name("naïve", "'naïve'"),
    bad_name("a:b", "'a:b'"),
    bad_name("x" * 65, "'" + "x" * 22 + "..." + "x" * 23 + "'"),
    ("name not a string", put("name", 5), T + "name: expected a string, got 5 (int)"),
    ("name a list", put("name", ["a"]), T + "name: expected a string, got ['a'] (list)"),
    # -- a key twice in one mapping, two robots or actors with one name --
    ("duplicate key in world", replaced("  horizon: 15                # time steps",
                                        "  horizon: 15\n  horizon: 14"),
     T + "line 12: invalid YAML: duplicate key 'horizon' (first at line 11; YAML would keep only the last)"),
    ("duplicate top-level key", replaced("name: split\n", "name: split\nname: other\n"),
     T + "line 4: invalid YAML: duplicate key 'name' (first at line 3; YAML would keep only the last)"),
    ("duplicate key in a flow mapping", replaced("{name: robot2, camera: *tilt1_4}",
                                                 "{name: robot2, name: robot9, camera: *tilt1_4}"),
     T + "line 30: invalid YAML: duplicate key 'name' (first at line 30; YAML would keep only the last)"),
    ("duplicate robot name", put("robots[2].name", "robot1"),
     T + "robots[2].name: 'robot1' is already the name of robots[1]; names must differ"),
    ("duplicate actor name", put("actors[1].name", "actor0"),
     T + "actors[1].name: 'actor0' is already the name of actors[0]; names must differ"),
    ("duplicate default robot name", edits(put("robots[1].name", DELETE), put("robots[0].name", "robot1")),
     T + "robots[1].name: 'robot1' is already the name of robots[0]; names must differ"),
    # -- named limits (issue 11: validation accepts what later crashes or hangs) --
    ("horizon 100000", put("world.horizon", 100000),
     T + "world.horizon: must be <= 1000 (MAX_HORIZON: one actor pose per step; memo and plans grow with it), "
         "got 100000"),
    ("horizon 1001", put("world.horizon", 1001),
     T + "world.horizon: must be <= 1000 (MAX_HORIZON: one actor pose per step; memo and plans grow with it), "
         "got 1001"),
    ("headings 100000", put("motion.headings", 100000),
     T + "motion.headings: must be <= 360 (MAX_HEADINGS: the state graph and the memo grow with it), got 100000"),
    ("headings 361", put("motion.headings", 361),
     T + "motion.headings: must be <= 360 (MAX_HEADINGS: the state graph and the memo grow with it), got 361"),
    ("max_translation 10000", put("motion.max_translation", 10000),
     T + "motion.max_translation: must be <= 10 (MAX_TRANSLATION_CELLS: 10 cells of the grid, the successors "
         "of a state), got 10000"),
    ("max_translation 10.5", put("motion.max_translation", 10.5),
     T + "motion.max_translation: must be <= 10 (MAX_TRANSLATION_CELLS: 10 cells of the grid, the successors "
         "of a state), got 10.5"),
    ("max_translation scales with the grid", edits(put("world.grid_size", 0.5), put("motion.max_translation", 6)),
     T + "motion.max_translation: must be <= 5 (MAX_TRANSLATION_CELLS: 10 cells of the grid, the successors "
         "of a state), got 6"),
    ("max_speed too fast", edits(put("motion.max_translation", DELETE), put("motion.max_heading_change", DELETE),
                                 put("motion.max_speed", 1000), put("motion.max_yaw_rate", 1)),
     T + "motion.max_speed: must be <= 33.3333 (MAX_TRANSLATION_CELLS: 10 cells of the grid, the successors of "
         "a state, per time step 0.3 s), got 1000"),
    ("cylinder sides 10**7", put("actors[0].shape", {"type": "cylinder", "radius": 1, "height": 2, "sides": 10**7}),
     T + "actors[0].shape.sides: must be <= 256 (MAX_CYLINDER_SIDES: one reward face each), got 10000000"),
    ("cylinder sides 257", put("actors[0].shape", {"type": "cylinder", "radius": 1, "height": 2, "sides": 257}),
     T + "actors[0].shape.sides: must be <= 256 (MAX_CYLINDER_SIDES: one reward face each), got 257"),
    ("robots_per_actor 10**6", put("formation.robots_per_actor", 10**6),
     T + "formation.robots_per_actor: must be <= 64 (MAX_ROBOTS_PER_ACTOR: one camera and one render each), "
         "got 1000000"),
    ("robots_per_actor 65", put("formation.robots_per_actor", 65),
     T + "formation.robots_per_actor: must be <= 64 (MAX_ROBOTS_PER_ACTOR: one camera and one render each), got 65"),
    ("orientations 361", put("formation.orientations", 361),
     T + "formation.orientations: must be <= 360 (MAX_ORIENTATIONS: one render batch each), got 361"),
    ("formation height 1e4", put("formation.height", 1e4),
     T + "formation.height: must be <= 1000 (MAX_HEIGHT: float32 geometry), got 10000"),
    ("box height 3e38", put("actors[0].shape.height", 3e38),
     T + "actors[0].shape.height: must be <= 1000 (MAX_HEIGHT: float32 geometry), got 3e+38"),
    ("cylinder height 1e39", put("actors[1].shape", {"type": "cylinder", "radius": 1, "height": 1e39, "sides": 8}),
     T + "actors[1].shape.height: must be <= 1000 (MAX_HEIGHT: float32 geometry), got 1e+39"),
    ("flight altitude 1e4", put("world.flight_altitude", 1e4),
     T + "world.flight_altitude: must be <= 1000 (MAX_HEIGHT: float32 geometry), got 10000"),
    ("height map cell 3e38", height_map(cell(3, 4, 3e38)),
     T + "world.height_map: {map}: heights must be <= 1000 m (MAX_HEIGHT: float32 geometry), cell [3, 4] is 3e+38"),
    ("height map cell 1001", height_map(cell(0, 1, 1001)),
     T + "world.height_map: {map}: heights must be <= 1000 m (MAX_HEIGHT: float32 geometry), cell [0, 1] is 1001"),
    ("render width 10**5 at scale 1", put("robots[0].camera", {**CAM, "width": 100000, "render_scale": 1}),
     T + "robots[0].camera.width: renders at 100000 x 3000 px (render_scale 1), more than MAX_RENDER_SIDE 2048 px "
         "per side (GL framebuffer size); lower width or render_scale"),
    ("render height 30000 at scale 0.1", put("robots[1].camera", {**CAM, "height": 30000}),
     T + "robots[1].camera.height: renders at 400 x 3000 px (render_scale 0.1), more than MAX_RENDER_SIDE 2048 px "
         "per side (GL framebuffer size); lower height or render_scale"),
    ("render 4000 x 3000 at scale 1", put("robots[0].camera", {**CAM, "render_scale": 1}),
     T + "robots[0].camera.width: renders at 4000 x 3000 px (render_scale 1), more than MAX_RENDER_SIDE 2048 px "
         "per side (GL framebuffer size); lower width or render_scale"),
    ("formation camera too large", put("formation.camera", {**CAM, "width": 40000, "render_scale": 0.1}),
     T + "formation.camera.width: renders at 4000 x 300 px (render_scale 0.1), more than MAX_RENDER_SIDE 2048 px "
         "per side (GL framebuffer size); lower width or render_scale"),
    ("memo over 2 GiB", edits(height_map(lambda hm: np.zeros((300, 300))), put("motion.headings", 360)),
     T + "world: the reward memo would take 21.7 GiB (horizon 15 x 300 x 300 cells x 360 headings x 12 faces x 4 "
         "bytes), more than MAX_MEMO_BYTES 2 GiB; use a smaller map, horizon or headings"),
    # -- huge or deep values, encodings (issue 11: billion laughs, tracebacks) --
    ("billion laughs as horizon", replaced("horizon: 15  ", "horizon: " + laughs() + "  "),
     T + f"world.horizon: expected an integer >= 1, got {LAUGH} (list)"),
    ("billion laughs as name", replaced("name: split\n", "name: " + laughs() + "\n"),
     T + f"name: expected a string, got {LAUGH} (list)"),
    ("billion laughs as a camera",
     replaced("{name: robot3, camera: *tilt1_4}", "{name: robot3, camera: " + laughs() + "}"),
     T + f"robots[3].camera: expected a mapping, got {LAUGH} (list)"),
    ("billion laughs as a start", _with_laughs_start,
     T + f"robots[0].start: expected [x, y, z, theta] (4 numbers), got {LAUGH}"),
    ("yaml not UTF-8", text(b"name: split\ndescription: caf\xe9\n"),
     T + "not UTF-8 text (byte 0xe9 at offset 28)"),
    ("yaml UTF-16", text("name: split\n".encode("utf-16")), T + "not UTF-8 text (byte 0xff at offset 0)"),
    ("yaml nested 100k deep", text("name: split\nworld: " + deep_list(100_000) + "\n"),
     T + "line 2: invalid YAML: nested more than 64 levels deep (MAX_YAML_DEPTH)"),
    ("yaml mapping nested 100k deep", text("a: " + "{a: " * 100_000 + "1" + "}" * 100_000 + "\n"),
     T + "line 1: invalid YAML: nested more than 64 levels deep (MAX_YAML_DEPTH)"),
    ("yaml nested 64 deep is fine for YAML", text("name: split\nworld: " + deep_list(63) + "\n"),
     T + "world: expected a mapping, got [[[[...]]]] (list)"),
    ("starts not UTF-8", csv_text(b"x,y,z,theta\n15,1,5,0\xff\n"), "{csv}: not UTF-8 text (byte 0xff)"),
    ("starts field over 128 KiB", csv_text("x,y,z,theta\n15,1,5,0\n" + "1" * 200_000 + ",1,5,0\n"),
     "{csv}: line 3: unreadable CSV (field larger than field limit (131072))"),
    ("starts quoted field over 128 KiB", csv_text('x,y,z,theta\n"' + "1" * 140_000 + '",1,5,0\n'),
     "{csv}: line 2: unreadable CSV (field larger than field limit (131072))"),
    # -- the checks that held before (issue 11 found 83 of 111 kinds right): kept as rows --
    ("empty file", text(""), T + "the file is empty"),
    ("top level a list", text("- 1\n- 2\n"), T + "(top level): expected a mapping, got [1, 2] (list)"),
    ("invalid YAML", text("name: [1, 2\n"), T + "line 2: invalid YAML: expected ',' or ']', but got '<stream end>'"),
    ("tab indentation", text("world:\n\thorizon: 3\n"), T + "line 2: invalid YAML: found character '\\t' that "
                                                        "cannot start any token"),
    ("unknown top key", put("descripton", 3), T + "descripton: unknown key (did you mean 'description'?)"),
    ("unknown top key far from any", put("zzz", 3), T + "zzz: unknown key (expected one of: name, description, "
                                                   "world, motion, actors, robots, planner, formation, starts)"),
    ("world missing", put("world", DELETE), T + "world: missing (a mapping)"),
    ("world a list", put("world", [1]), T + "world: expected a mapping, got [1] (list)"),
    ("unknown world key", put("world.horizont", 3), T + "world.horizont: unknown key (did you mean 'horizon'?)"),
    ("horizon missing", put("world.horizon", DELETE), T + "world.horizon: missing (an integer >= 1)"),
    ("horizon 0", put("world.horizon", 0), T + "world.horizon: must be >= 1, got 0"),
    ("horizon -3", put("world.horizon", -3), T + "world.horizon: must be >= 1, got -3"),
    ("horizon 1.5", put("world.horizon", 1.5), T + "world.horizon: expected an integer >= 1, got 1.5"),
    ("horizon true", put("world.horizon", True), T + "world.horizon: expected an integer >= 1, got True (bool)"),
    ("horizon a string", put("world.horizon", "ten"), T + "world.horizon: expected an integer >= 1, got 'ten' (str)"),
    ("horizon nan", put("world.horizon", float("nan")), T + "world.horizon: must be finite, got nan"),
    ("horizon inf", put("world.horizon", float("inf")), T + "world.horizon: must be finite, got inf"),
    ("horizon 14 vs 15 poses", put("world.horizon", 14), T + "actors[0].trajectory: 15 poses, horizon is 14"),
    ("grid_size -1", put("world.grid_size", -1), T + "world.grid_size: must be > 0, got -1"),
    ("grid_size 0", put("world.grid_size", 0), T + "world.grid_size: must be > 0, got 0"),
    ("time_step 0", put("world.time_step", 0), T + "world.time_step: must be > 0, got 0"),
    ("time_step a list", put("world.time_step", [1]), T + "world.time_step: expected a number > 0, got [1] (list)"),
    ("flight_altitude a string", put("world.flight_altitude", "high"),
     T + "world.flight_altitude: expected a number > 0, got 'high' (str)"),
    ("flight_altitude 0", put("world.flight_altitude", 0), T + "world.flight_altitude: must be > 0, got 0"),
    ("height_map missing file", put("world.height_map", "nope.npy"),
     T + "world.height_map: file not found: {dir}/nope.npy"),
    ("height_map not a string", put("world.height_map", 3), T + "world.height_map: expected a string, got 3 (int)"),
    ("height map 1-D", height_map(lambda hm: hm[0]),
     T + "world.height_map: {map}: expected a 2-D array, got shape (30,)"),
    ("height map 3-D", height_map(lambda hm: hm[None]),
     T + "world.height_map: {map}: expected a 2-D array, got shape (1, 30, 30)"),
    ("height map empty", height_map(lambda hm: np.zeros((0, 5))),
     T + "world.height_map: {map}: the height map is empty"),
    ("height map nan", height_map(cell(2, 3, np.nan)),
     T + "world.height_map: {map}: heights must be finite, cell [2, 3] is nan"),
    ("height map inf", height_map(cell(0, 0, np.inf)),
     T + "world.height_map: {map}: heights must be finite, cell [0, 0] is inf"),
    ("height map negative", height_map(cell(5, 6, -1)),
     T + "world.height_map: {map}: heights must be >= 0, cell [5, 6] is -1"),
    ("height map strings", height_map(lambda hm: np.array([["a", "b"]])),
     T + "world.height_map: {map}: expected real numbers, got dtype <U1"),
    ("height map complex", height_map(lambda hm: hm.astype(complex)),
     T + "world.height_map: {map}: expected real numbers, got dtype complex128"),
    ("height map booleans", height_map(lambda hm: hm > 1),
     T + "world.height_map: {map}: expected real numbers, got dtype bool"),
    ("motion missing", put("motion", DELETE), T + "motion: missing (a mapping)"),
    ("headings 0", put("motion.headings", 0), T + "motion.headings: must be >= 1, got 0"),
    ("headings 7.5", put("motion.headings", 7.5), T + "motion.headings: expected an integer >= 1, got 7.5"),
    ("both motion forms", put("motion.max_speed", 1),
     T + "motion.max_speed: give either max_translation/max_heading_change (per step) or max_speed/max_yaw_rate "
         "(per second), not both (found max_translation)"),
    ("max_translation -1", put("motion.max_translation", -1), T + "motion.max_translation: must be >= 0, got -1"),
    ("max_heading_change missing", put("motion.max_heading_change", DELETE),
     T + "motion.max_heading_change: missing (a number >= 0)"),
    ("unknown motion key", put("motion.max_sped", 1), T + "motion.max_sped: unknown key (did you mean 'max_speed'?)"),
    ("actors empty", put("actors", []), T + "actors: at least one actor is needed"),
    ("actors a string", put("actors", "x"), T + "actors: expected a list of actors, got 'x' (str)"),
    ("actors missing", put("actors", DELETE), T + "actors: missing (a list of actors)"),
    ("actor not a mapping", put("actors[0]", 3), T + "actors[0]: expected a mapping, got 3 (int)"),
    ("shape type sphere", put("actors[0].shape", {"type": "sphere"}),
     T + "actors[0].shape.type: expected 'box' or 'cylinder', got 'sphere'"),
    ("shape type boxx", put("actors[0].shape", {**BOX, "type": "boxx"}),
     T + "actors[0].shape.type: expected 'box' or 'cylinder', got 'boxx' (did you mean 'box'?)"),
    ("box with a radius", put("actors[0].shape", {**BOX, "radius": 1}),
     T + "actors[0].shape.radius: unknown key (expected one of: type, width, length, height)"),
    ("box width 0", put("actors[0].shape.width", 0), T + "actors[0].shape.width: must be > 0, got 0"),
    ("box length -2", put("actors[1].shape.length", -2), T + "actors[1].shape.length: must be > 0, got -2"),
    ("cylinder sides 2", put("actors[0].shape", {"type": "cylinder", "radius": 1, "height": 2, "sides": 2}),
     T + "actors[0].shape.sides: must be >= 3, got 2"),
    ("cylinder without radius", put("actors[0].shape", {"type": "cylinder", "height": 2, "sides": 6}),
     T + "actors[0].shape.radius: missing (a number > 0)"),
    ("trajectory short", put("actors[0].trajectory", [[1, 2, 0]] * 14), T + "actors[0].trajectory: 14 poses, "
                                                                           "horizon is 15"),
    ("trajectory not a list", put("actors[0].trajectory", 5),
     T + "actors[0].trajectory: expected a list of [x, y, theta] poses, got 5 (int)"),
    ("trajectory pose of two", put("actors[1].trajectory[3]", [1, 2]),
     T + "actors[1].trajectory[3]: expected [x, y, theta] (3 numbers), got [1, 2]"),
    ("trajectory pose a string", put("actors[0].trajectory[0][1]", "y"),
     T + "actors[0].trajectory[0][1]: expected a number, got 'y' (str)"),
    ("trajectory pose nan", put("actors[0].trajectory[2][0]", float("nan")),
     T + "actors[0].trajectory[2][0]: must be finite, got nan"),
    ("actor name a number", put("actors[0].name", 7), T + "actors[0].name: expected a string, got 7 (int)"),
    ("robots empty", put("robots", []), T + "robots: at least one robot is needed"),
    ("robot camera missing", put("robots[0].camera", DELETE), T + "robots[0].camera: missing (a mapping)"),
    ("focal 0", put("robots[0].camera", {**CAM, "focal": 0}), T + "robots[0].camera.focal: must be > 0, got 0"),
    ("width 0", put("robots[0].camera", {**CAM, "width": 0}), T + "robots[0].camera.width: must be > 0, got 0"),
    ("width 400.5", put("robots[0].camera", {**CAM, "width": 400.5}),
     T + "robots[0].camera.width: expected an integer > 0, got 400.5"),
    ("tilt missing", put("robots[0].camera", {k: v for k, v in CAM.items() if k != "tilt"}),
     T + "robots[0].camera.tilt: missing (a number)"),
    ("far below near", put("robots[0].camera", {**CAM, "near": 5, "far": 1}),
     T + "robots[0].camera.far: must be greater than near (5), got 1"),
    ("render_scale 2", put("robots[0].camera", {**CAM, "render_scale": 2}),
     T + "robots[0].camera.render_scale: must be <= 1, got 2"),
    ("render_scale 0", put("robots[0].camera", {**CAM, "render_scale": 0}),
     T + "robots[0].camera.render_scale: must be > 0, got 0"),
    ("camera key misspelt", put("robots[0].camera", {**CAM, "focall": 1}),
     T + "robots[0].camera.focall: unknown key (did you mean 'focal'?)"),
    ("robot start and starts CSV", put("robots[0].start", [15, 1, 5, 0]),
     T + "robots[0].start: give start poses either per robot or in the starts CSV, not both"),
    ("no starts at all", put("starts", DELETE),
     T + "robots[0].start: missing (give every robot a start pose, or a 'starts' CSV file at the top level)"),
    ("starts not a string", put("starts", 5), T + "starts: expected the name of a CSV file, got 5"),
    ("planner a list", put("planner", [1]), T + "planner: expected a mapping, got [1] (list)"),
    ("round_robin_iterations 0", put("planner", {"round_robin_iterations": 0}),
     T + "planner.round_robin_iterations: must be >= 1, got 0"),
    ("inter_robot_constraints 1", put("planner", {"inter_robot_constraints": 1}),
     T + "planner.inter_robot_constraints: expected true or false, got 1 (int)"),
    ("stationary_reward -1", put("planner", {"stationary_reward": -1}),
     T + "planner.stationary_reward: must be >= 0, got -1"),
    ("formation radius 0", put("formation.radius", 0), T + "formation.radius: must be > 0, got 0"),
    ("formation robots_per_actor 0", put("formation.robots_per_actor", 0),
     T + "formation.robots_per_actor: must be >= 1, got 0"),
    ("starts CSV missing", put("starts", "none.csv"), "{dir}/none.csv: file not found"),
    ("starts CSV empty", csv_text("x,y,z,theta\n"), "{csv}: no start poses"),
    ("starts CSV three fields", starts_rows(["15,1,5"]),
     "{csv}: line 2: expected 4 comma-separated numbers x,y,z,theta, got 3 fields: '15,1,5'"),
    ("starts CSV not a number", starts_rows(["15,one,5,0"]), "{csv}: line 2: y: expected a number, got 'one'"),
    ("starts CSV inf", starts_rows(["15,1,5,inf"]), "{csv}: line 2: theta: must be finite, got inf"),
    ("starts CSV not a multiple", starts_rows(GOOD_STARTS[:3]),
     "{csv}: 3 rows is not a multiple of the 4 robots (configuration k is rows k*4 .. k*4+3)"),
    ("start off the map", starts_rows(["31,1,5,0"] + GOOD_STARTS[1:]),
     "{csv}: configuration 0, robot 0 (line 2): start (31, 1) is outside the map (x in [0, 30), y in [0, 30))"),
    ("start at a negative x", starts_rows(["-0.5,1,5,0"] + GOOD_STARTS[1:]),
     "{csv}: configuration 0, robot 0 (line 2): start (-0.5, 1) is outside the map (x in [0, 30), y in [0, 30))"),
    ("start in a blocked cell", starts_rows(GOOD_STARTS[:3] + ["14,12,5,0"]),
     "{csv}: configuration 0, robot 3 (line 5): start (14, 12) is inside blocked cell [14, 12] (height 5.5 >= "
     "flight altitude 5)"),
    ("start off the flight altitude", starts_rows(["15,1,4,0"] + GOOD_STARTS[1:]),
     "{csv}: configuration 0, robot 0 (line 2): start z = 4, robots fly at the flight altitude 5"),
    ("two starts in one cell", starts_rows(GOOD_STARTS[:3] + ["15.5,1.5,5,0"]),
     "{csv}: configuration 0, robot 3 (line 5): robots 0 and 3 both start in cell [15, 1]"),
]


def _apply(tmp_path: Path, edit: Edit) -> dict[str, str]:
    folder = tmp_path / "s"
    shutil.copytree(SCENARIOS / "split", folder)
    path = folder / "scenario.yaml"
    data = yaml.safe_load(path.read_text())
    raw = edit(folder, data)
    if raw is None:
        raw = yaml.safe_dump(data, sort_keys=False)
    path.write_bytes(raw if isinstance(raw, bytes) else raw.encode())
    return {"yaml": str(path), "csv": str(folder / "starts.csv"), "map": str(folder / "map.npy"), "dir": str(folder)}


def test_the_table_has_one_row_per_kind():
    ids = [r[0] for r in ROWS]
    assert len(ids) == len(set(ids)) and len(ids) >= 120


@pytest.mark.parametrize("what,edit,message", ROWS, ids=[r[0] for r in ROWS])
def test_bad_scenario(tmp_path, what, edit, message):
    paths = _apply(tmp_path, edit)
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError) as info:
        S.load(paths["yaml"])
    assert time.perf_counter() - t0 < 10  # a bounded time: "billion laughs" took 64 s to a MemoryError
    assert str(info.value) == message.format(**paths)


@pytest.mark.parametrize("name", ["split", "my_scenario-2.v1", "A", "x" * 64, "0day"])
def test_names_that_are_slugs_load(tmp_path, name):
    paths = _apply(tmp_path, put("name", name))
    assert S.load(paths["yaml"]).name == name


def test_a_folder_name_that_is_no_slug_becomes_one(tmp_path):
    folder = tmp_path / "my split (copy)"
    shutil.copytree(SCENARIOS / "split", folder)
    path = folder / "scenario.yaml"
    data = yaml.safe_load(path.read_text())
    del data["name"]
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    assert S.load(path).name == "my-split--copy-"


def test_the_limits_are_the_named_constants():
    assert model.MAX_HEIGHT == model.MAX_ALTITUDE == 1000.0
    assert (model.MAX_RENDER_SIDE, model.MAX_HEADINGS, model.MAX_TRANSLATION_CELLS, model.MAX_HORIZON,
            model.MAX_CYLINDER_SIDES, model.MAX_ROBOTS_PER_ACTOR) == (2048, 360, 10, 1000, 256, 64)
    from greedy_perspectives.service import limits
    assert limits.MAX_RENDER_SIDE == model.MAX_RENDER_SIDE  # one limit for files and requests


def test_heading_changes_is_linear_in_the_headings():
    m = model.MotionModel(360, 1.0, 2 * np.pi, "per-step")
    t0 = time.perf_counter()
    changes = m.heading_changes()
    assert time.perf_counter() - t0 < 1.0  # O(K^2) took minutes for K = 100000
    assert changes.tolist()[:5] == [0, -1, 1, -2, 2] and len(changes) == 360
    assert sorted(c % 360 for c in changes) == list(range(360))
    assert model.MotionModel(8, 1.0, 0.7854).heading_changes().tolist() == [0, -1, 1]
    assert model.MotionModel(4, 1.0, 10.0).heading_changes().tolist() == [0, -1, 1, -2]


def test_validate_goes_on_past_each_bad_file_and_exits_2(tmp_path):
    bad = []
    for k, edit in enumerate([text(b"name: \xff\n"), text("world: " + deep_list(100_000)),
                              csv_text("x,y,z,theta\n" + "1" * 200_000 + ",1,5,0\n")]):
        paths = _apply(tmp_path / str(k), edit)
        bad.append(paths["yaml"])
    r = CliRunner().invoke(cli, ["scenario", "validate", bad[0], "merge", bad[1], bad[2], "split"])
    assert r.exit_code == 2, r.output
    assert r.exception is None or isinstance(r.exception, SystemExit)
    lines = [ln for ln in r.output.splitlines() if not ln.startswith("warning:")]  # actor/obstacle overlaps
    assert [ln.split(":")[0] for ln in lines] == ["error", "ok", "error", "error", "ok"]
    assert "Traceback" not in r.output
