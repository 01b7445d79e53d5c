"""``scenario new`` and ``scenario generate``: parse options, call one function of
:mod:`greedy_perspectives.worlds`, print a line.

Both are commands of the ``scenario`` group (:mod:`.scenario`). Errors are package errors
(``error: FILE: what``, exit 2, via the group) or click usage errors (exit 2); ``ValueError`` from
the API (a bad option combination) becomes a usage error.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import click

from ..errors import ScenarioError
from ..scenario import Scenario
from ..worlds import api, generate
from ..worlds.build import PAPER, SHAPES

__all__ = ["new_cmd", "generate_cmd"]


def _columns(text: str | None) -> dict[str, str]:
    if not text:
        return {}
    out = {}
    for part in text.split(","):
        role, sep, col = part.partition("=")
        if not sep or not role.strip() or not col.strip():
            raise click.BadParameter(f"expected ROLE=COLUMN[,ROLE=COLUMN...], got {text!r}", param_hint="--columns")
        out[role.strip().lower()] = col.strip()
    return out


def _size(text: str) -> tuple[int, int]:
    try:
        nx, ny = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise click.BadParameter(f"expected NXxNY cells such as 40x40, got {text!r}", param_hint="--size") from None
    return nx, ny


def _settings(flight_altitude: float | None, time_step: float | None, tilt: float | None) -> dict[str, float]:
    given = {"flight_altitude": flight_altitude, "time_step": time_step, "tilt": tilt}
    return {k: v for k, v in given.items() if v is not None}


def _report(sc: Scenario) -> None:
    click.echo(f"wrote {sc.path}: {sc.world.shape[0]} x {sc.world.shape[1]} cells, {int(sc.world.blocked.sum())} "
               f"blocked, {sc.n_actors} actors, {sc.horizon} steps, {sc.n_robots} robots, "
               f"{sc.n_starts} start configurations")


_COMMON = [
    click.option("--robots", type=int, default=2, show_default=True, help="Robots (cameras)."),
    click.option("--starts", type=int, default=10, show_default=True, help="Start configurations to draw."),
    click.option("--seed", type=int, default=0, show_default=True, help="Seed of every random draw."),
    click.option("--shape", type=click.Choice(list(SHAPES)), default="box", show_default=True,
                 help="Actor solid: box 1 x 1 x 2.5 m or cylinder r 0.3 m, h 1.8 m."),
    click.option("--flight-altitude", type=float, default=None, help=f"m (default {PAPER['flight_altitude']:g})."),
    click.option("--time-step", type=float, default=None, help=f"s per step (default {PAPER['time_step']:g})."),
    click.option("--tilt", type=float, default=None,
                 help=f"Camera tilt, rad from straight down (default {PAPER['tilt']:g})."),
    click.option("--force", is_flag=True, help="Replace OUT_DIR if it exists."),
]


def _common(f: Callable[..., Any]) -> Callable[..., Any]:
    for opt in reversed(_COMMON):
        f = opt(f)
    return f


@click.command("new")
@click.argument("out_dir", type=click.Path(file_okay=False))
@click.option("--heightmap", type=click.Path(dir_okay=False),
              help=".npy, or a grayscale PNG/TIFF (with --max-height or --metres-per-level).")
@click.option("--occupancy", type=click.Path(dir_okay=False), help="ROS map_server YAML (image beside it).")
@click.option("--mesh", type=click.Path(dir_okay=False), help="OBJ/STL/PLY/GLB mesh (trimesh).")
@click.option("--grid", type=float, default=1.0, show_default=True, help="m per scenario cell.")
@click.option("--resolution", type=float, default=None, help="m per height-map pixel (default: --grid).")
@click.option("--max-height", type=float, default=None, help="m at an image's top grey level.")
@click.option("--metres-per-level", type=float, default=None, help="m per grey level of an image.")
@click.option("--obstacle-height", type=float, default=7.0, show_default=True, help="m of occupied cells.")
@click.option("--unknown", type=click.Choice(["occupied", "free"]), default="occupied", show_default=True,
              help="Unknown cells of an occupancy map.")
@click.option("--mesh-samples", type=int, default=3, show_default=True, help="Rays per cell side (3: 3 x 3 rays).")
@click.option("--up", type=click.Choice(["z", "y"]), default="z", show_default=True, help="Mesh up axis (glTF: y).")
@click.option("--tracks", type=click.Path(dir_okay=False), help="Tracks CSV: id, t or frame, x, y[, theta].")
@click.option("--columns", default=None, help="Column map ROLE=NAME|INDEX,... (roles id, t, frame, x, y, theta).")
@click.option("--fps", type=float, default=None, help="Frames per second of a frame column.")
@click.option("--t0", type=float, default=None, help="s: the tracks' time of step 0 (default: the first sample).")
@click.option("--horizon", type=int, default=None,
              help=f"Steps (tracks: to the last sample; crowd: {api.CROWD_HORIZON}).")
@click.option("--crowd", type=int, default=None, help="Simulate N walkers in groups instead of --tracks.")
@click.option("--name", default=None, help="Scenario name (default: OUT_DIR's name).")
@click.option("--description", default="", help="One line of text.")
@_common
def new_cmd(out_dir: str, heightmap: str | None, occupancy: str | None, mesh: str | None, grid: float,
            resolution: float | None, max_height: float | None, metres_per_level: float | None,
            obstacle_height: float, unknown: str, mesh_samples: int, up: str, tracks: str | None,
            columns: str | None, fps: float | None, t0: float | None, horizon: int | None, crowd: int | None,
            name: str | None, description: str, robots: int, starts: int, seed: int, shape: str,
            flight_altitude: float | None, time_step: float | None, tilt: float | None, force: bool) -> None:
    """Write a scenario folder OUT_DIR from a map and tracks or a crowd (docs/worlds.md)."""
    maps = api.MapSource(heightmap=heightmap, occupancy=occupancy, mesh=mesh, grid=grid, resolution=resolution,
                         max_height=max_height, metres_per_level=metres_per_level, obstacle_height=obstacle_height,
                         unknown=unknown, mesh_samples=mesh_samples, up=up)
    actors = api.ActorSource(tracks=tracks, crowd=crowd, columns=_columns(columns), fps=fps, t0=t0,
                             horizon=horizon, shape=shape)
    try:
        sc = api.new_scenario(out_dir, maps, actors, robots=robots, starts=starts, seed=seed,
                              settings=_settings(flight_altitude, time_step, tilt), name=name,
                              description=description, force=force)
    except ValueError as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise click.UsageError(str(exc)) from None
    _report(sc)


@click.command("generate")
@click.argument("out_dir", type=click.Path(file_okay=False))
@click.option("--kind", type=click.Choice(list(generate.KINDS)), required=True, help="Procedural world.")
@click.option("--size", default="40x40", show_default=True, help="NXxNY cells.")
@click.option("--grid", type=float, default=1.0, show_default=True, help="m per cell.")
@click.option("--actors", type=int, default=3, show_default=True, help="Walkers.")
@click.option("--scripted", is_flag=True, help="Actors walk shortest paths alone instead of a crowd.")
@click.option("--horizon", type=int, default=api.CROWD_HORIZON, show_default=True, help="Steps.")
@_common
def generate_cmd(out_dir: str, kind: str, size: str, grid: float, actors: int, scripted: bool, horizon: int,
                 robots: int, starts: int, seed: int, shape: str, flight_altitude: float | None,
                 time_step: float | None, tilt: float | None, force: bool) -> None:
    """Write a procedural world (forest, city, corridor, open) with walkers to OUT_DIR."""
    try:
        sc = api.generate_scenario(out_dir, kind, _size(size), actors=actors, scripted=scripted, horizon=horizon,
                                   shape=shape, grid=grid, robots=robots, starts=starts, seed=seed,
                                   settings=_settings(flight_altitude, time_step, tilt), force=force)
    except ValueError as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise click.UsageError(str(exc)) from None
    _report(sc)

