"""The two operations behind ``scenario new`` and ``scenario generate``.

:func:`new_scenario` turns a map source (height map, ROS occupancy map or mesh) and an actor
source (a tracks file or a crowd) into a validated scenario folder; :func:`generate_scenario`
does the same for a procedural world. Seeds: the one ``seed`` is split with
``numpy.random.SeedSequence(seed).spawn(3)`` into the map's, the actors' and the starts'
streams (in that order), so changing ``--crowd`` does not move the robots' starts.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..scenario import Scenario
from . import build, crowd, generate, heightmap, mesh, occupancy, tracks
from .grid import HeightGrid
from .writer import check_out_dir, write_scenario

__all__ = ["MapSource", "ActorSource", "new_scenario", "generate_scenario", "load_map", "CROWD_HORIZON"]

#: steps of a crowd scenario unless given (Split's 15 steps of 0.3 s).
CROWD_HORIZON = 15


@dataclass(frozen=True)
class MapSource:
    """Where the map comes from: exactly one of ``heightmap``, ``occupancy``, ``mesh``."""

    heightmap: str | None = None
    occupancy: str | None = None
    mesh: str | None = None
    grid: float = 1.0  # m per scenario cell
    resolution: float | None = None  # m per height-map pixel (default: grid)
    max_height: float | None = None  # m at the image's top level
    metres_per_level: float | None = None
    obstacle_height: float = 7.0  # m, occupied cells (the paper maps' walls)
    unknown: str = "occupied"
    mesh_samples: int = 3
    up: str = "z"


@dataclass(frozen=True)
class ActorSource:
    """Where the actors come from: ``tracks`` (a file) or ``crowd`` (a count); ``scripted`` for generate."""

    tracks: str | None = None
    crowd: int | None = None
    columns: dict = field(default_factory=dict)
    fps: float | None = None
    t0: float | None = None
    horizon: int | None = None
    shape: str = "box"
    scripted: bool = False


def _seeds(seed: int) -> list[int]:
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(3)]


def load_map(src: MapSource) -> HeightGrid:
    given = [k for k in ("heightmap", "occupancy", "mesh") if getattr(src, k)]
    if len(given) != 1:
        raise ValueError(f"give exactly one of --heightmap, --occupancy, --mesh (got {len(given)})")
    if not src.grid > 0:
        raise ValueError(f"--grid must be > 0, got {src.grid:g}")
    if src.heightmap:
        return heightmap.load_heightmap(src.heightmap, src.grid, resolution=src.resolution,
                                        max_height=src.max_height, metres_per_level=src.metres_per_level)
    if src.occupancy:
        return occupancy.load_occupancy(src.occupancy, src.grid, obstacle_height=src.obstacle_height,
                                        unknown=src.unknown)
    assert src.mesh is not None  # exactly one source is given (checked above)
    return mesh.load_mesh(src.mesh, src.grid, samples=src.mesh_samples, up=src.up)


def _actors(grid: HeightGrid, src: ActorSource, time_step: float, seed: int, where: str):
    if (src.tracks is None) == (src.crowd is None):
        raise ValueError("give exactly one of --tracks FILE or --crowd N")
    if src.tracks is not None:
        tr = tracks.read_tracks(src.tracks, columns=src.columns, fps=src.fps)
        return tracks.resample(tr, time_step, src.horizon, src.t0, grid.origin), f"tracks {Path(src.tracks).name}"
    if src.crowd is None or src.crowd < 1:
        raise ValueError(f"--crowd must be >= 1, got {src.crowd}")
    horizon = src.horizon or CROWD_HORIZON
    make = crowd.scripted_walks if src.scripted else crowd.simulate_crowd
    try:
        trs = make(grid.heights, grid.grid_size, src.crowd, seed, time_step, horizon)
    except crowd.CrowdError as exc:
        raise ScenarioError(where, "", str(exc)) from None
    kind = "scripted walks" if src.scripted else "crowd"
    return [(f"actor{i}", t) for i, t in enumerate(trs)], f"{kind} of {src.crowd}"


def _finish(out_dir, grid: HeightGrid, actors, actor_note: str, src: ActorSource, robots: int, starts: int,
            seed: int, settings: dict, name: str | None, description: str, note: str, force: bool) -> Scenario:
    if robots < 1 or starts < 1:
        raise ValueError(f"--robots and --starts must be >= 1, got {robots} and {starts}")
    configs = build.draw_starts(grid, settings["flight_altitude"], robots, starts, seed, settings["headings"])
    name = name or Path(out_dir).name
    text = build.scenario_yaml(name, description or f"{note}; actors: {actor_note}", grid, actors,
                               shape=src.shape, n_robots=robots, settings=settings, source_note=note)
    return write_scenario(out_dir, grid, text, build.starts_csv(configs), settings["headings"], force)


def new_scenario(out_dir: str | os.PathLike, map_source: MapSource, actor_source: ActorSource, *,
                 robots: int = 2, starts: int = 10, seed: int = 0, settings: dict | None = None,
                 name: str | None = None, description: str = "", force: bool = False) -> Scenario:
    """Build, write and validate the scenario folder ``out_dir`` (``scenario new``)."""
    check_out_dir(out_dir, force)
    s = {**build.PAPER, **(settings or {})}
    _, actor_seed, start_seed = _seeds(seed)
    grid = load_map(map_source)
    actors, note = _actors(grid, actor_source, s["time_step"], actor_seed, grid.source)
    src = map_source.heightmap or map_source.occupancy or map_source.mesh or ""
    return _finish(out_dir, grid, actors, note, actor_source, robots, starts, start_seed, s, name, description,
                   f"new from {Path(src).name} --seed {seed}", force)


def generate_scenario(out_dir: str | os.PathLike, kind: str, size: tuple[int, int], *, actors: int = 3,
                      scripted: bool = False, horizon: int = CROWD_HORIZON, shape: str = "box", grid: float = 1.0,
                      robots: int = 2, starts: int = 10, seed: int = 0, settings: dict | None = None,
                      force: bool = False) -> Scenario:
    """A procedural ``kind`` world of ``size`` cells with ``actors`` walkers (``scenario generate``)."""
    check_out_dir(out_dir, force)
    s = {**build.PAPER, **(settings or {})}
    map_seed, actor_seed, start_seed = _seeds(seed)
    hg = HeightGrid(generate.make_heights(kind, size[0], size[1], map_seed), grid, (0.0, 0.0), str(out_dir))
    src = ActorSource(crowd=actors, horizon=horizon, shape=shape, scripted=scripted)
    acts, note = _actors(hg, src, s["time_step"], actor_seed, str(out_dir))
    return _finish(out_dir, hg, acts, note, src, robots, starts, start_seed, s, None, "",
                   f"generate --kind {kind} --size {size[0]}x{size[1]} --seed {seed}", force)
