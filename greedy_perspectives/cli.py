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
from .planners import COMPAT_MODES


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
                   f"{sc.horizon} steps, {sc.n_starts} start configuration{'s' if sc.n_starts != 1 else ''})")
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


# ----------------------------------------------------------------------------------------------
# doctor, render
# ----------------------------------------------------------------------------------------------


@cli.command()
@click.option("--seconds", default=1.0, show_default=True, help="Length of the render self-test.")
def doctor(seconds: float) -> None:
    """Which OpenGL backends work here, the GL renderer, and a render self-test."""
    from .render.context import INSTALL_HINT, create_context, probe_backends
    from .bench import self_test

    click.echo("OpenGL backends:")
    any_ok = False
    for name, ok, what in probe_backends():
        any_ok |= ok
        click.echo(f"  {name:<7} {'ok ' if ok else 'no '} {what}")
    if not any_ok:
        click.echo(f"no backend works: {INSTALL_HINT}", err=True)
        sys.exit(2)
    gl = create_context()
    chosen = f"{gl.backend}: {gl.renderer}, OpenGL {gl.version}"
    gl.release()
    click.echo(f"selected: {chosen} (force one with --gl or $GREEDY_PERSPECTIVES_GL)")
    r = self_test(seconds)
    verdict = "ok" if r["matches_reference"] else "MISMATCH"
    click.echo(f"self-test: {r['states']} Split states in {r['seconds']:.2f} s = {r['states_per_s']:,.0f} states/s; "
               f"planning path vs full-frame reference on {r['checked_views']} views: {verdict}")
    if not r["matches_reference"]:
        sys.exit(1)


def _parse_numbers(text: str, n: int, what: str, option: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise click.BadParameter(f"expected {n} comma-separated numbers {what}, got {text!r}",
                                 param_hint=option) from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise click.BadParameter(f"expected {n} finite comma-separated numbers {what}, got {text!r}",
                                 param_hint=option)
    return values


@cli.command()
@click.argument("scenario_path", metavar="SCENARIO")
@click.option("--robot", default=0, show_default=True, help="Robot whose camera renders the view.")
@click.option("--t", "t", default=0, show_default=True, help="Time step.")
@click.option("--state", default=None, help="Discrete state x,y,heading (cell indices).")
@click.option("--pose", default=None, help="Continuous pose x,y,z,yaw (m, rad).")
@click.option("--start", default=0, show_default=True,
              help="Start configuration whose pose of ROBOT is used when neither --state nor --pose is given.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="PNG file to write.")
@click.option("--scale", default=1.0, show_default=True, help="Image size relative to the render size.")
def render(scenario_path: str, robot: int, t: int, state: str | None, pose: str | None, start: int,
           output: str | None, scale: float) -> None:
    """Render ROBOT's first-person view at step T to a PNG and print the per-face densities."""
    from .camera import state_poses
    from .oracle import RewardOracle, view_reward
    from .render.image import write_png

    sc = scenario_mod.load(scenario_path)
    if not 0 <= robot < sc.n_robots:
        raise click.BadParameter(f"robot must be in 0..{sc.n_robots - 1}", param_hint="--robot")
    if not 0 <= t < sc.horizon:
        raise click.BadParameter(f"t must be in 0..{sc.horizon - 1}", param_hint="--t")
    if state and pose:
        raise click.UsageError("give --state or --pose, not both")
    if pose:
        p = np.array([_parse_numbers(pose, 4, "x,y,z,yaw", "--pose")])
        where = f"pose ({', '.join(f'{v:g}' for v in p[0])})"
    else:
        if state:
            s = _parse_numbers(state, 3, "x,y,heading", "--state")
            if not all(v.is_integer() for v in s):
                raise click.BadParameter("cell indices and heading must be integers", param_hint="--state")
            st = np.array([[int(v) for v in s]])
        else:
            if not 0 <= start < sc.n_starts:
                raise click.BadParameter(f"start must be in 0..{sc.n_starts - 1}", param_hint="--start")
            st = sc.start_states(start)[robot:robot + 1]
        nx, ny = sc.world.shape
        x, y, h = (int(v) for v in st[0])
        if not (0 <= x < nx and 0 <= y < ny and 0 <= h < sc.motion.headings):
            raise click.BadParameter(f"state must have x in 0..{nx - 1}, y in 0..{ny - 1}, heading in "
                                     f"0..{sc.motion.headings - 1}", param_hint="--state")
        p = state_poses(sc.world, sc.motion.headings, st)
        where = f"state ({x}, {y}, {h})"
    camera = sc.robots[robot].camera
    with RewardOracle(sc) as oracle:
        d = oracle.densities_at(robot, p, t)[0]
        if output:
            size = camera.render_size
            size = (max(1, round(size[0] * scale)), max(1, round(size[1] * scale)))
            write_png(output, oracle.renderer.image(camera, p[0], t, size=size))
    click.echo(f"{sc.name}, {sc.robots[robot].name} (tilt {camera.tilt:g}), t = {t}, {where}")
    if output:
        click.echo(f"wrote {output}")
    names = oracle.geometry.face_names
    areas = oracle.face_areas
    click.echo(f"  {'face':<22} {'area m^2':>8} {'px/m^2':>12}")
    for i in np.flatnonzero(d > 0):
        click.echo(f"  {names[i]:<22} {areas[i]:>8.3f} {d[i]:>12.1f}")
    seen = int((d > 0).sum())
    click.echo(f"  {seen} of {len(d)} faces seen; view reward sum_f sqrt(density) = {view_reward(d[None]):.1f}")


# ----------------------------------------------------------------------------------------------
# plan
# ----------------------------------------------------------------------------------------------


def parse_starts(text: str, n_starts: int) -> list[int]:
    """``all``, ``3``, ``0-2`` or ``0,4,7`` -> start configuration indices (validated)."""
    text = text.strip().lower()
    if text == "all":
        return list(range(n_starts))
    out: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part:
                a, b = part.split("-", 1)
                out.extend(range(int(a), int(b) + 1))
            else:
                out.append(int(part))
    except ValueError:
        raise click.BadParameter(f"expected 'all', K, K-L or K,L,...; got {text!r}", param_hint="--start") from None
    bad = [k for k in out if not 0 <= k < n_starts]
    if bad or not out:
        raise click.BadParameter(f"start configurations are 0..{n_starts - 1}; got {text!r}", param_hint="--start")
    return list(dict.fromkeys(out))


_PLAN_HEAD = (f"{'start':>5} {'per-robot Rv':>12} {'r_c':>4} {'env':>4} {'pairs':>5} {'objective':>11} "
              f"{'render s':>8} {'build s':>8} {'solve s':>8} {'total s':>8} {'states':>8} {'hits':>8}")


def _plan_row(rec: dict) -> str:
    sec = rec["seconds"]
    start = "-" if rec["start"] is None else str(rec["start"])
    return (f"{start:>5} {rec['per_robot_view_reward']:>12.1f} {rec['collision_rate']:>4} {rec['env_collisions']:>4} "
            f"{rec['inter_robot_collisions']:>5} {rec['objective']:>11.1f} {sec['render']:>8.3f} {sec['build']:>8.3f} "
            f"{sec['solve']:>8.3f} {sec['total']:>8.3f} {sum(rec['states_explored']):>8} {rec['cache']['hits']:>8}")


@cli.command("plan")
@click.argument("scenario_path", metavar="SCENARIO")
@click.option("--planner", type=click.Choice(["sequential", "nocol", "round-robin", "formation"]),
              default="sequential", show_default=True,
              help="sequential (paper Alg. 1), nocol (no inter-robot constraints), round-robin, formation.")
@click.option("--start", "starts", default="0", show_default=True,
              help="Start configuration(s): K, K-L, K,L,... or all (the formation ignores starts).")
@click.option("--compat", type=click.Choice(list(COMPAT_MODES)), default="paper", show_default=True,
              help="authors-code reproduces the authors' code where it deviates from the paper; "
                   "authors-stationary|camera|formation|averaging switch on one deviation alone.")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Folder for a JSON and a CSV per run and a bird's-eye PNG.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object per run (docs/cli.md).")
@click.option("--animate", is_flag=True, help="With --out: also an animation per run (MP4 with ffmpeg, else GIF).")
def plan_cmd(scenario_path: str, planner: str, starts: str, compat: str, out: str | None, as_json: bool,
             animate: bool = False) -> None:
    """Plan camera views for SCENARIO and print per-robot view reward, collisions and times."""
    import json
    from pathlib import Path

    from .experiments import run_plan, run_record, run_stem, write_run
    from .oracle import RewardOracle

    if animate and not out:
        raise click.UsageError("--animate needs --out DIR (the animations are written there)")
    sc = scenario_mod.load(scenario_path)
    if planner == "formation":
        if sc.formation is None:
            raise click.UsageError(f"scenario {sc.name!r} has no formation section")
        ks: list[int | None] = [None]
    else:
        ks = list(parse_starts(starts, sc.n_starts))
    if not as_json:
        click.echo(f"{sc.name}: {planner} ({compat}), {sc.n_robots} robots, {sc.n_actors} actors, {sc.horizon} steps")
        click.echo(_PLAN_HEAD)
    records = []
    with RewardOracle(sc) as oracle:
        for k in ks:
            result, metrics = run_plan(sc, oracle, planner, k, compat=compat)
            rec = run_record(result, metrics, sc)
            records.append(rec)
            if out:
                write_run(out, rec, result)
                from .figures import birdseye

                birdseye(sc, result, Path(out) / f"{run_stem(sc.name, planner, k, compat)}.png")
                if animate:
                    from .viewer.animate import animate_record

                    animate_record(rec, sc, out, oracle)
            if as_json:
                click.echo(json.dumps(rec, sort_keys=True))
            else:
                click.echo(_plan_row(rec))
    if not as_json and len(records) > 1:
        v = np.array([r["per_robot_view_reward"] for r in records])
        rc = np.array([r["collision_rate"] for r in records])
        click.echo(f"{'mean':>5} {v.mean():>12.1f} {rc.mean():>4.1f}   (pstdev {v.std():.1f} over {len(v)} starts)")
    if out and not as_json:
        click.echo(f"wrote {len(records)} run(s) to {out}")


# ----------------------------------------------------------------------------------------------
# sweep, reproduce
# ----------------------------------------------------------------------------------------------


def _run_sweep(tasks, out: str, workers: int | None, force: bool, executor: str, address: str | None) -> "object":
    """Run a sweep with a progress bar (ETA) on stderr; print failures; return the report."""
    from .experiments import sweep, write_summary

    if address:
        os.environ["RAY_ADDRESS"] = address
    bar_state = {"bar": None}

    def progress(done: int, total: int, stem: str) -> None:
        if total == 0:
            return
        if bar_state["bar"] is None:
            bar = click.progressbar(length=total, label=f"{total} runs", show_eta=True, show_pos=True,
                                    file=sys.stderr, item_show_func=lambda s: s or "")
            bar.__enter__()
            bar_state["bar"] = bar
        if done:
            bar_state["bar"].update(1, stem)

    try:
        report = sweep(tasks, out, workers=workers, force=force, executor=executor, progress=progress)
    finally:
        if bar_state["bar"] is not None:
            bar_state["bar"].__exit__(None, None, None)
    write_summary(out)
    click.echo(f"{len(report.done)} runs done, {len(report.skipped)} already done (skipped), "
               f"{len(report.failed)} failed, in {report.seconds:.1f} s; summary: {os.path.join(out, 'summary.csv')}")
    for stem, error in report.failed:
        click.echo(f"FAILED {stem}: {error}", err=True)
    return report


_SWEEP_OPTIONS = [
    click.option("--out", default="results", show_default=True, type=click.Path(file_okay=False),
                 help="Output folder (runs/, summary.csv, ...)."),
    click.option("--workers", type=int, default=None, help="Worker processes (default: all cores)."),
    click.option("--force", is_flag=True, help="Recompute runs that are already done."),
    click.option("--executor", type=click.Choice(["local", "ray"]), default="local", show_default=True,
                 help="local worker processes, or Ray actors (pip install 'greedy-perspectives[ray]')."),
    click.option("--address", default=None, help="Ray cluster address (with --executor ray; default: a local Ray)."),
]


def _sweep_options(f):
    for opt in reversed(_SWEEP_OPTIONS):
        f = opt(f)
    return f


@cli.command("sweep")
@click.argument("scenarios", nargs=-1, required=True)
@click.option("--planner", "planners", multiple=True, default=("sequential",), show_default=True,
              type=click.Choice(["sequential", "nocol", "round-robin", "formation"]), help="Repeat for several.")
@click.option("--start", "starts", default="all", show_default=True, help="K, K-L, K,L,... or all.")
@click.option("--compat", "compats", multiple=True, default=("paper",), show_default=True,
              type=click.Choice(list(COMPAT_MODES)), help="Repeat for several.")
@_sweep_options
def sweep_cmd(scenarios, planners, starts, compats, out, workers, force, executor, address) -> None:
    """Run planners x SCENARIOS x start configurations in parallel; resumable (finished runs are skipped)."""
    from .experiments import make_tasks

    n_starts = max(scenario_mod.load(s).n_starts for s in scenarios)
    ks = parse_starts(starts, n_starts) if starts.strip().lower() != "all" else None
    tasks = make_tasks(list(scenarios), list(planners), ks, tuple(compats), group="sweep")
    report = _run_sweep(tasks, out, workers, force, executor, address)
    if not report.ok:
        sys.exit(1)


@cli.command("reproduce")
@click.option("--only", default=None, help="Comma-separated scenarios (default: all five).")
@click.option("--starts", "starts", default="all", show_default=True, help="Start configurations: K, K-L, K,L,... or all.")
@click.option("--no-scaling", is_flag=True, help="Skip the scaling experiment (Large with 1..18 robots).")
@click.option("--no-figures", is_flag=True, help="Tables and report only.")
@_sweep_options
def reproduce_cmd(only, starts, no_scaling, no_figures, out, workers, force, executor, address) -> None:
    """Rerun the paper's experiments and write REPORT.md, tables/ and figures/ under --out."""
    import time as _time

    from .experiments import PAPER_SCENARIOS, reproduce_tasks

    names = None
    if only:
        names = [n.strip() for n in only.split(",") if n.strip()]
        bad = [n for n in names if n not in PAPER_SCENARIOS]
        if bad:
            raise click.BadParameter(f"unknown scenario(s) {', '.join(bad)}; expected some of "
                                     f"{', '.join(PAPER_SCENARIOS)}", param_hint="--only")
    ks = None if starts.strip().lower() == "all" else parse_starts(starts, 10)
    t0 = _time.perf_counter()
    tasks = reproduce_tasks(names, ks, scaling=not no_scaling)
    report = _run_sweep(tasks, out, workers, force, executor, address)
    from .report import write_report

    path = write_report(out, figures=not no_figures, sweep_seconds=_time.perf_counter() - t0,
                        progress=lambda m: click.echo(m, err=True))
    click.echo(f"report: {path}")
    if not report.ok:
        sys.exit(1)


# ----------------------------------------------------------------------------------------------
# serve
# ----------------------------------------------------------------------------------------------


def _service_module():
    """``greedy_perspectives.service``, or a one-line error naming the extra to install."""
    try:
        from . import service
    except ImportError as exc:
        raise GreedyPerspectivesError(f"the service needs the 'service' extra ({exc.name} is missing): "
                                      f"pip install 'greedy-perspectives[service]'") from None
    return service


@cli.command("serve")
@click.argument("scenarios", nargs=-1, required=True)
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to bind (0.0.0.0 exposes the service to the network).")
@click.option("--port", default=8765, show_default=True, type=click.IntRange(0, 65535),
              help="TCP port (0: any free port, printed on start).")
@click.option("--log-level", default="warning", show_default=True,
              type=click.Choice(["critical", "error", "warning", "info", "debug"]), help="uvicorn's log level.")
def serve_cmd(scenarios: tuple[str, ...], host: str, port: int, log_level: str) -> None:
    """Serve the reward oracle of SCENARIOS (names or paths) over HTTP/JSON (docs/service.md).

    Stops gracefully on SIGTERM or Ctrl-C: in-flight requests finish, then it exits 0.
    """
    _service_module().serve(list(scenarios), host=host, port=port, log_level=log_level,
                            announce=lambda m: click.echo(m))


# ----------------------------------------------------------------------------------------------
# bench
# ----------------------------------------------------------------------------------------------


@cli.group(cls=_Group)
def bench() -> None:
    """Benchmarks; results are JSON (make bench writes bench.json)."""


@bench.command("render")
@click.option("--scenario", "names", multiple=True, default=("split", "forest"), show_default=True)
@click.option("--sample", default=200, show_default=True, help="Random states per round.")
@click.option("--rounds", default=3, show_default=True)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object keyed by scenario.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="Also write the JSON here.")
def bench_render_cmd(names: tuple[str, ...], sample: int, rounds: int, as_json: bool, output: str | None) -> None:
    """States/s of the naive full-frame path and of the planning path, and their ratio."""
    from .bench import bench_render

    res = bench_render(tuple(names), sample=sample, rounds=rounds,
                       progress=None if as_json else (lambda m: click.echo(m, err=True)))
    _emit(res, as_json, output)
    if not as_json:
        for name, r in res.items():
            click.echo(f"{name}: naive {r['naive_states_per_s']:,.0f} states/s, planning path "
                       f"{r['states_per_s']:,.0f} states/s, ratio {r['ratio']:.1f}x; full sweep "
                       f"{r['sweep_states_per_s']:,.0f} states/s; read-back vs compute reduction "
                       f"{r['readback_vs_compute']:.2f}x; counts equal reference: {r['counts_equal_reference']}")


@bench.command("plan")
@click.option("--scenario", "name", default="split", show_default=True)
@click.option("--start", default=0, show_default=True)
@click.option("--rounds", default=3, show_default=True)
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="Also write the JSON here.")
def bench_plan_cmd(name: str, start: int, rounds: int, as_json: bool, output: str | None) -> None:
    """Wall time to plan a scenario with a cold and a warm oracle cache."""
    from .bench import bench_plan

    res = bench_plan(name, start, rounds=rounds, progress=None if as_json else (lambda m: click.echo(m, err=True)))
    _emit(res, as_json, output)
    if not as_json:
        extra = (f"; the authors' C++ planner takes about {res['authors_cpp_seconds']:.0f} s: "
                 f"{res['speedup_vs_authors_cold']:.0f}x" if res["authors_cpp_seconds"] else "")
        click.echo(f"plan {res['scenario']} start {res['start']} ({res['robots']} robots): cold cache "
                   f"{res['cold_seconds']:.2f} s, warm disk cache {res['warm_disk_seconds']:.2f} s, warm memory "
                   f"{res['warm_memory_seconds']:.2f} s{extra}")


@bench.command("service")
@click.option("--scenario", "name", default="split", show_default=True)
@click.option("--batch", default=256, show_default=True, help="Views per request.")
@click.option("--batches", default=8, show_default=True, help="Requests per pass.")
@click.option("--rounds", default=5, show_default=True, help="Interleaved warm rounds.")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="Also write the JSON here.")
def bench_service_cmd(name: str, batch: int, batches: int, rounds: int, as_json: bool, output: str | None) -> None:
    """Views/s over HTTP (serve in a subprocess) next to the in-process oracle, warm and cold."""
    from .bench import bench_service

    res = bench_service(name, batch=batch, batches=batches, rounds=rounds,
                        progress=None if as_json else (lambda m: click.echo(m, err=True)))
    _emit(res, as_json, output)
    if not as_json:
        for line in _service_lines(res):
            click.echo(line)


def _service_lines(res: dict) -> list[str]:
    out = []
    for size, r in (res.get("by_batch") or {str(res["batch"]): res}).items():
        for kind in ("states", "poses"):
            v = r[kind]
            out.append(f"service {res['scenario']} {kind}, batch {size}: warm HTTP {v['http_views_per_s']:,.0f} "
                       f"views/s (json {v['http_json_views_per_s']:,.0f}, {res['clients']} clients "
                       f"{v['http_clients_views_per_s']:,.0f}) vs in-process {v['inprocess_views_per_s']:,.0f}: "
                       f"{v['ratio']:.1f}x; cold {v['cold_http_views_per_s']:,.0f} vs "
                       f"{v['cold_inprocess_views_per_s']:,.0f}: {v['cold_ratio']:.2f}x; bit-equal {v['bit_equal']}")
    return out


@bench.command("all")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default="bench.json", show_default=True)
def bench_all_cmd(output: str) -> None:
    """Every benchmark, one JSON file (what make bench runs)."""
    from .bench import bench_plan, bench_render, bench_service, machine_info

    say = lambda m: click.echo(m, err=True)  # noqa: E731
    res = {"machine": machine_info(), "render": bench_render(progress=say), "plan": bench_plan(progress=say),
           "service": bench_service(progress=say)}
    _emit(res, False, output)
    r, p = res["render"], res["plan"]
    for name, v in r.items():
        click.echo(f"render {name}: planning path {v['states_per_s']:,.0f} states/s vs naive "
                   f"{v['naive_states_per_s']:,.0f}: {v['ratio']:.1f}x (sweep {v['sweep_states_per_s']:,.0f} states/s)")
    click.echo(f"plan split start 0: cold {p['cold_seconds']:.2f} s, warm {p['warm_disk_seconds']:.2f} s "
               f"({p['speedup_vs_authors_cold']:.0f}x faster than the authors' ~300 s)")
    for line in _service_lines(res["service"]):
        click.echo(line)
    click.echo(f"wrote {output}")


def _emit(res: dict, as_json: bool, output: str | None) -> None:
    import json

    text = json.dumps(res, indent=2, sort_keys=True)
    if output:
        from .files import write_text_atomic

        write_text_atomic(output, text + "\n")
    if as_json:
        click.echo(text)


from .viewer.commands import view_cmd  # noqa: E402

cli.add_command(view_cmd)


def main() -> None:
    """Console-script entry point."""
    cli(prog_name="greedy-perspectives")


if __name__ == "__main__":
    main()
