"""The ``greedy-perspectives`` command: a thin layer over the Python API.

Every error the package raises on purpose is printed as one line on stderr and exits with code 2
(click's own usage errors use 2 as well); nothing prints a traceback for bad input.
"""

from __future__ import annotations

import math
import os
import sys
from typing import Any

import click
import numpy as np

from . import __version__
from .errors import GreedyPerspectivesError
from . import scenario as scenario_mod


class _Group(click.Group):
    """A click group that turns package errors into ``error: ...`` and exit code 2."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except GreedyPerspectivesError as exc:
            click.echo(f"error: {exc}", err=True)
            ctx.exit(2)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="greedy-perspectives")
@click.option("--gl", type=click.Choice(["auto", "egl", "osmesa", "glfw"]), default=None,
              help="OpenGL backend (default: $GREEDY_PERSPECTIVES_GL or auto: EGL, then OSMesa, then glfw).")
@click.option("--cache-dir", type=click.Path(file_okay=False), default=None,
              help="Reward-oracle cache folder (default: $GREEDY_PERSPECTIVES_CACHE or "
                   "~/.cache/greedy-perspectives).")
def cli(gl: str | None, cache_dir: str | None) -> None:
    """Multi-drone view planning with an occlusion-aware, GPU-free reward oracle."""
    if gl:
        os.environ["GREEDY_PERSPECTIVES_GL"] = gl
    if cache_dir:
        os.environ["GREEDY_PERSPECTIVES_CACHE"] = cache_dir


# ----------------------------------------------------------------------------------------------
# scenario
# ----------------------------------------------------------------------------------------------


@cli.group(cls=_Group)
def scenario() -> None:
    """Inspect and check scenario files (format: docs/scenarios.md)."""


@scenario.command("show")
@click.argument("path")
@click.option("--no-map", is_flag=True, help="Do not draw the text map.")
def scenario_show(path: str, no_map: bool) -> None:
    """Print a readable summary of the scenario PATH (a file, a folder or a shipped name)."""
    sc = scenario_mod.load(path)
    click.echo(describe(sc, draw_map=not no_map))


@scenario.command("validate")
@click.argument("paths", nargs=-1, required=True)
def scenario_validate(paths: tuple[str, ...]) -> None:
    """Check every scenario in PATHS; exit code 2 if any is invalid."""
    failed = 0
    for p in paths:
        try:
            sc = scenario_mod.load(p)
        except GreedyPerspectivesError as exc:
            click.echo(f"error: {exc}", err=True)
            failed += 1
            continue
        click.echo(f"ok: {sc.path} ({sc.name}: {sc.n_robots} robots, {sc.n_actors} actors, "
                   f"{sc.horizon} steps, {sc.n_starts} start configurations)")
    if failed:
        sys.exit(2)


def describe(sc: scenario_mod.Scenario, draw_map: bool = True) -> str:
    """The text of ``scenario show``."""
    w = sc.world
    nx, ny = w.shape
    g = w.grid_size
    hm = w.height_map
    m = sc.motion
    dh = m.heading_changes()
    lines = [f"{sc.name}" + (f": {sc.description}" if sc.description else ""), f"  file       {sc.path}"]
    lines.append(f"  world      {nx} x {ny} cells of {g:g} m ({nx * g:g} x {ny * g:g} m), "
                 f"flight altitude {w.flight_altitude:g} m, {w.horizon} steps of {w.time_step:g} s")
    n_obst = int((hm > 0).sum())
    n_block = int(w.blocked.sum())
    lines.append(f"  obstacles  {n_obst} cells above ground (max {hm.max():g} m), {n_block} reach the flight "
                 f"altitude" + ("" if n_block else " (occlusions only, no collisions)"))
    src = "per step" if m.source == "per-step" else "from velocities x time step"
    lines.append(f"  motion     {m.headings} headings; {src}: <= {m.max_translation:g} m "
                 f"({len(m.translations(g))} moves incl. staying), <= {m.max_heading_change:.4g} rad "
                 f"(heading changes {', '.join(f'{int(k):+d}' if k else '0' for k in sorted(dh))})")
    lines.append(f"  actors     {sc.n_actors}")
    for a in sc.actors:
        s = a.shape
        shape = (f"box {s.width:g} x {s.length:g} x {s.height:g} m" if s.kind == "box"
                 else f"cylinder r {s.radius:g} m, h {s.height:g} m, {s.sides} sides")
        tr = a.trajectory
        length = float(np.hypot(*np.diff(tr[:, :2], axis=0).T).sum())
        lines.append(f"    {a.name:<10} {shape}; ({tr[0, 0]:g}, {tr[0, 1]:g}) -> ({tr[-1, 0]:g}, {tr[-1, 1]:g}), "
                     f"path {length:.1f} m")
    lines.append(f"  robots     {sc.n_robots}")
    for r in sc.robots:
        c = r.camera
        rw, rh = c.render_size
        lines.append(f"    {r.name:<10} focal {c.focal:g} px, {c.width} x {c.height} px, tilt {c.tilt:g} rad "
                     f"({math.degrees(math.pi / 2 - c.tilt):.0f} deg below the horizon), rendered {rw} x {rh}")
    where = f" ({sc.starts_file})" if sc.starts_file else " (from the robots' start poses)"
    lines.append(f"  starts     {sc.n_starts} configuration{'s' if sc.n_starts != 1 else ''}{where}; "
                 f"states (x, y, heading):")
    for k in range(sc.n_starts):
        st = sc.start_states(k)
        lines.append(f"    {k:>2}: " + " ".join(f"({x},{y},{h})" for x, y, h in st))
    p = sc.planner
    lines.append(f"  planner    stationary reward {p.stationary_reward:g}, inter-robot constraints "
                 f"{'on' if p.inter_robot_constraints else 'off'}, round robin {p.round_robin_iterations} iterations")
    f = sc.formation
    if f is None:
        lines.append("  formation  (none)")
    else:
        lines.append(f"  formation  {f.robots_per_actor} per actor ({f.robots_per_actor * sc.n_actors} robots), "
                     f"radius {f.radius:g} m, height {f.height:g} m, {f.orientations} orientations, "
                     f"tilt {f.camera.tilt:g} rad")
    if draw_map:
        lines.append("")
        lines.extend(text_map(sc))
    return "\n".join(lines)


def text_map(sc: scenario_mod.Scenario) -> list[str]:
    """A text picture of the map, y up: ``#`` blocks the robots, ``+`` occludes only, ``a``/``A`` actor
    start/end, digits the robots of start configuration 0."""
    w = sc.world
    nx, ny = w.shape
    grid = [["." for _ in range(nx)] for _ in range(ny)]
    for i in range(nx):
        for j in range(ny):
            if w.blocked[i, j]:
                grid[j][i] = "#"
            elif w.height_map[i, j] > 0:
                grid[j][i] = "+"

    def put(x: float, y: float, ch: str) -> None:
        i, j = w.cell_of(x, y)
        if 0 <= i < nx and 0 <= j < ny:
            grid[j][i] = ch

    for a in sc.actors:
        for x, y, _ in a.trajectory:
            put(x, y, "*")
    for a in sc.actors:
        put(*a.trajectory[0, :2], "a")
        put(*a.trajectory[-1, :2], "A")
    for r, (x, y, _z, _t) in enumerate(sc.start_poses(0)):
        put(x, y, str(r % 10))
    out = ["  map (y up; # blocks flight, + occludes only, * actor path, a/A actor start/end, "
           "digits: robots of start 0)"]
    for j in reversed(range(ny)):
        out.append(f"  {j:>3} " + " ".join(grid[j]))
    out.append("      " + " ".join(str(i % 10) for i in range(nx)))
    return out


def main() -> None:
    """Console-script entry point."""
    cli(prog_name="greedy-perspectives")


if __name__ == "__main__":
    main()
