"""A scenario as text: the summary and the ASCII map that ``greedy-perspectives scenario show`` prints.

:func:`describe` gives one line per part (file, world, obstacles, motion, actors, robots, start
states, planner, formation) and, with ``draw_map``, :func:`text_map` below it. The text is a pure
function of the :class:`~.model.Scenario` (no rendering, no files read). In the map, y points up and
each cell is one character, later marks overwriting earlier ones: ``.`` free, ``+`` an obstacle that
only occludes, ``#`` one that blocks flight, ``*`` an actor's path, ``a``/``A`` an actor's first/last
pose, and the digit ``r % 10`` robot ``r``'s cell in start configuration 0.

:func:`summary` is the same content as JSON-ready values (``scenario show --json``): plain dicts,
lists, numbers and strings, units as in the scenario model (m, rad, s, px).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .model import Scenario

__all__ = ["describe", "text_map", "summary"]


def describe(sc: Scenario, draw_map: bool = True) -> str:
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
    if m.altitudes:
        lines.append(f"  altitudes  {len(m.altitudes)} levels at {', '.join(f'{z:g}' for z in m.altitudes)} m, "
                     f"<= {m.max_climb} level{'s' if m.max_climb != 1 else ''} per step; inter-robot rule "
                     f"{sc.planner.inter_robot}")
    lines += _actor_lines(sc) + _robot_lines(sc) + _start_lines(sc)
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


def _actor_lines(sc: Scenario) -> list[str]:
    lines = [f"  actors     {sc.n_actors}"]
    for a in sc.actors:
        s = a.shape
        shape = (f"box {s.width:g} x {s.length:g} x {s.height:g} m" if s.kind == "box"  # type: ignore[union-attr]
                 else f"cylinder r {s.radius:g} m, h {s.height:g} m, {s.sides} sides")  # type: ignore[union-attr]
        tr = a.trajectory
        length = float(np.hypot(*np.diff(tr[:, :2], axis=0).T).sum())
        lines.append(f"    {a.name:<10} {shape}; ({tr[0, 0]:g}, {tr[0, 1]:g}) -> ({tr[-1, 0]:g}, {tr[-1, 1]:g}), "
                     f"path {length:.1f} m")
    return lines


def _robot_lines(sc: Scenario) -> list[str]:
    lines = [f"  robots     {sc.n_robots}"]
    for r in sc.robots:
        c = r.camera
        rw, rh = c.render_size
        lines.append(f"    {r.name:<10} focal {c.focal:g} px, {c.width} x {c.height} px, tilt {c.tilt:g} rad "
                     f"({math.degrees(math.pi / 2 - c.tilt):.0f} deg below the horizon), rendered {rw} x {rh}")
    return lines


def _start_lines(sc: Scenario) -> list[str]:
    where = f" ({sc.starts_file})" if sc.starts_file else " (from the robots' start poses)"
    lines = [f"  starts     {sc.n_starts} configuration{'s' if sc.n_starts != 1 else ''}{where}; "
             f"states (x, y, heading):"]
    for k in range(sc.n_starts):
        st = sc.start_states(k)
        lines.append(f"    {k:>2}: " + " ".join(f"({x},{y},{h})" for x, y, h in st))
    return lines


def text_map(sc: Scenario) -> list[str]:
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
        (x0, y0), (x1, y1) = a.trajectory[0, :2], a.trajectory[-1, :2]
        put(x0, y0, "a")
        put(x1, y1, "A")
    for r, (x, y, _z, _t) in enumerate(sc.start_poses(0)):
        put(x, y, str(r % 10))
    out = ["  map (y up; # blocks flight, + occludes only, * actor path, a/A actor start/end, "
           "digits: robots of start 0)"]
    for j in reversed(range(ny)):
        out.append(f"  {j:>3} " + " ".join(grid[j]))
    out.append("      " + " ".join(str(i % 10) for i in range(nx)))
    return out


def _plain(v: Any) -> Any:
    """``v`` with dataclasses as dicts, numpy values as lists and numbers, tuples as lists."""
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return {f.name: _plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def summary(sc: Scenario) -> dict[str, Any]:
    """What :func:`describe` prints, as JSON-ready values (``scenario show --json``)."""
    w, m = sc.world, sc.motion
    nx, ny = w.shape
    hm = w.height_map
    actors = [{"name": a.name, "shape": {"kind": a.shape.kind, **_plain(a.shape)},
               "start": a.trajectory[0].tolist(), "end": a.trajectory[-1].tolist(),
               "path_length": float(np.hypot(*np.diff(a.trajectory[:, :2], axis=0).T).sum())} for a in sc.actors]
    robots = [{"name": r.name, "camera": {**_plain(r.camera), "render_size": list(r.camera.render_size)},
               "start": _plain(r.start)} for r in sc.robots]
    return {
        "name": sc.name, "description": sc.description, "path": str(sc.path),
        "world": {"nx": nx, "ny": ny, "grid_size": w.grid_size, "extent": [nx * w.grid_size, ny * w.grid_size],
                  "flight_altitude": w.flight_altitude, "horizon": w.horizon, "time_step": w.time_step,
                  "height_map_file": w.height_map_file, "obstacle_cells": int((hm > 0).sum()),
                  "blocking_cells": int(w.blocked.sum()), "max_height": float(hm.max())},
        "motion": {**_defaults_dropped(_plain(m), not m.altitudes, ("altitudes", "max_climb")),
                   "moves": len(m.translations(w.grid_size)),
                   "heading_changes": sorted(int(k) for k in m.heading_changes())},
        "actors": actors, "robots": robots, "starts_file": sc.starts_file,
        "start_states": [sc.start_states(k).tolist() for k in range(sc.n_starts)],
        "planner": _defaults_dropped(_plain(sc.planner), sc.planner.inter_robot == "cell", ("inter_robot",)),
        "formation": _plain(sc.formation),
    }


def _defaults_dropped(d: dict[str, Any], drop: bool, keys: tuple[str, ...]) -> dict[str, Any]:
    """``d`` without ``keys`` when ``drop``: the altitude settings appear only where they are used,
    so a single-altitude scenario's summary (and its runs' ``scenario_digest``) is as before them."""
    return {k: v for k, v in d.items() if not (drop and k in keys)}
