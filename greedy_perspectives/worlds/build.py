"""The scenario document of a new world: the paper's settings written out, robots' start sets drawn.

:data:`PAPER` holds every setting a new scenario gets unless the user overrides it, each from the
paper or REFERENCE.md (the values of the five shipped scenarios): flight altitude 5 m, 0.3 s
steps, 8 headings, one cell and one heading step per step, cameras with focal 2500 px,
4000 x 3000 px, tilt 1.4 rad (10 deg below the horizon, the paper's text) and render scale 0.1,
stationary reward 100, inter-robot constraints on, 5 round-robin passes, and a formation of one
robot per actor at 5 m radius and 5 m height with 8 orientations (Split, Merge and Corridor's).
Actors are the authors' 1 x 1 x 2.5 m boxes, or cylinders of 0.3 m radius, 1.8 m height and 8
sides (a pedestrian; the paper's "polygonal cylinders").

:func:`draw_starts` draws ``n_starts`` configurations of ``n_robots`` distinct cells among the
cells below the flight altitude, uniformly without replacement, and a heading each, from
``numpy.random.default_rng(seed)``: configuration by configuration, cells then headings. A pose is
the cell centre with ``theta = 2 pi k / K`` written 5e-5 rad past the heading so that the
loader's truncation rule gives heading ``k`` exactly (docs/scenarios.md, "Start pose").
"""

from __future__ import annotations

import json
import math

import numpy as np

from ..errors import ScenarioError
from .grid import HeightGrid, free_cells

__all__ = ["PAPER", "SHAPES", "draw_starts", "scenario_yaml", "starts_csv"]

PAPER = {
    "flight_altitude": 5.0, "time_step": 0.3, "headings": 8, "max_translation": 1.5,
    "max_heading_change": 0.7854, "focal": 2500, "width": 4000, "height": 3000, "tilt": 1.4,
    "render_scale": 0.1, "near": 0.1, "far": 1000, "stationary_reward": 100,
    "inter_robot_constraints": True, "round_robin_iterations": 5, "formation_robots_per_actor": 1,
    "formation_radius": 5.0, "formation_height": 5.0, "formation_orientations": 8,
}
#: ``--shape``: the scenario's shape mapping of an actor.
SHAPES = {
    "box": "{type: box, width: 1, length: 1, height: 2.5}",
    "cylinder": "{type: cylinder, radius: 0.3, height: 1.8, sides: 8}",
}


def draw_starts(grid: HeightGrid, flight_altitude: float, n_robots: int, n_starts: int, seed: int,
                headings: int = 8) -> list[np.ndarray]:
    """``n_starts`` arrays ``(n_robots, 4) float64`` (x, y, z m; theta rad) by the module's rule."""
    cells = free_cells(grid.heights, flight_altitude)
    if n_robots > len(cells):
        raise ScenarioError(grid.source, "", f"--robots {n_robots} is more than the {len(cells)} free cells of the "
                                             f"map (height < flight altitude {flight_altitude:g} m)")
    rng = np.random.default_rng(seed)
    step = 2.0 * math.pi / headings
    out = []
    for _ in range(n_starts):
        pick = cells[rng.choice(len(cells), size=n_robots, replace=False)]
        k = rng.integers(0, headings, size=n_robots)
        xy = (pick + 0.5) * grid.grid_size
        theta = np.round(k * step + 5e-5, 4)
        out.append(np.column_stack([xy, np.full(n_robots, flight_altitude), theta]))
    return out


def starts_csv(configs: list[np.ndarray]) -> str:
    rows = ["x,y,z,theta"] + [",".join(f"{v:.10g}" for v in row) for c in configs for row in c]
    return "\n".join(rows) + "\n"


def _num(v: float) -> str:
    return f"{round(float(v), 4):.10g}"


def scenario_yaml(name: str, description: str, grid: HeightGrid, actors: list[tuple[str, np.ndarray]], *,
                  shape: str, n_robots: int, settings: dict, source_note: str) -> str:
    """The text of ``scenario.yaml``: every setting written out, with comments (``settings``: :data:`PAPER`
    with the user's overrides; ``actors``: ``[(name, (H, 3) x, y, theta)]``)."""
    s = settings
    cam = (f"{{focal: {s['focal']}, width: {s['width']}, height: {s['height']}, tilt: {s['tilt']}, "
           f"render_scale: {s['render_scale']}, near: {s['near']}, far: {s['far']}}}")
    nx, ny = grid.shape
    lines = [
        f"# {name}: written by greedy-perspectives scenario {source_note}. Format: docs/scenarios.md.",
        f"# The map's origin {tuple(round(v, 6) for v in grid.origin)} m of the source frame is (0, 0) here.",
        f"name: {json.dumps(name)}",
        f"description: {json.dumps(description)}",
        "",
        "world:",
        f"  height_map: map.npy        # {nx} x {ny} cells of {grid.grid_size:g} m; map[i, j] = height (m)",
        f"  grid_size: {grid.grid_size:g}               # m",
        f"  flight_altitude: {s['flight_altitude']:g}         # m; cells at least this high block the robots",
        f"  time_step: {s['time_step']:g}             # s per step",
        f"  horizon: {len(actors[0][1])}                # steps (every trajectory has this many poses)",
        "",
        "motion:                      # per step: stay or one of the 8 neighbours, turn by -1, 0, +1 heading",
        f"  headings: {s['headings']}",
        f"  max_translation: {s['max_translation']:g}       # m per step",
        f"  max_heading_change: {s['max_heading_change']:g}  # rad per step (2 pi / 8 = 0.785398)",
        "",
        "robots:                      # cameras: the paper's (focal px, size px, tilt rad from straight down)",
        "  - name: robot0",
        f"    camera: &cam {cam}",
    ]
    lines += [f"  - {{name: robot{i}, camera: *cam}}" for i in range(1, n_robots)]
    lines += ["", "actors:"]
    for aname, tr in actors:
        lines += [f"  - name: {json.dumps(str(aname))}", f"    shape: {SHAPES[shape]}",
                  "    trajectory:    # [x (m), y (m), theta (rad)] per step"]
        lines += [f"      - [{_num(x)}, {_num(y)}, {_num(t)}]" for x, y, t in tr]
    lines += [
        "",
        "planner:",
        f"  stationary_reward: {s['stationary_reward']:g}      # reward per robot per step without translation",
        f"  inter_robot_constraints: {str(s['inter_robot_constraints']).lower()}",
        f"  round_robin_iterations: {s['round_robin_iterations']}",
        "",
        "formation:                   # the formation baseline",
        f"  robots_per_actor: {s['formation_robots_per_actor']}",
        f"  radius: {s['formation_radius']:g}                   # m from the actor",
        f"  height: {s['formation_height']:g}                   # m",
        f"  orientations: {s['formation_orientations']}",
        "  camera: *cam",
        "",
        "starts: starts.csv           # x,y,z,theta rows; configuration k is rows k*N .. k*N+N-1",
    ]
    return "\n".join(lines) + "\n"
