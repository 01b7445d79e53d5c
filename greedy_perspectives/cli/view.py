"""``doctor`` and ``render``: the GL backends here, and one robot's first-person view.

Each parses its options, calls one API function (:func:`greedy_perspectives.runs.doctor`,
:func:`greedy_perspectives.runs.render_view`) and formats the answer.
"""

from __future__ import annotations

import json
import math
import sys

import click
import numpy as np

from ..errors import GreedyPerspectivesError
from ..runs.doctor import DoctorReport, doctor
from ..runs.view import View, render_view
from .common import input_errors, options

__all__ = ["doctor_cmd", "render", "parse_numbers"]


def _doctor_lines(r: DoctorReport) -> list[str]:
    lines = ["OpenGL backends:"]
    lines += [f"  {name:<7} {'ok ' if ok else 'no '} {what}" for name, ok, what in r.backends]
    if not r.egl_devices:
        lines.append("EGL devices: none listed (no EGL_EXT_device_enumeration here)")
    else:
        lines.append(f"EGL devices ({len(r.egl_devices)}; pick one with --gl egl:N or $GREEDY_PERSPECTIVES_GL_DEVICE):")
        for d in r.egl_devices:
            kind = "software" if d.software else "hardware"
            extra = f" [{d.vendor}{', ' + d.drm_file if d.drm_file else ''}]" if d.works else ""
            lines.append(f"  egl:{d.index:<3} {'ok ' if d.works else 'no '} {d.renderer}{extra} ({kind})"
                         if d.works else f"  egl:{d.index:<3} no  {d.renderer}")
    return lines


def _doctor_json(r: DoctorReport) -> dict:
    return {"backends": [{"name": n, "ok": ok, "detail": what} for n, ok, what in r.backends],
            "selected": r.selected, "self_test": r.self_test, "ok": r.ok,
            "error": None if r.error is None else str(r.error),
            "install_hint": None if r.any_backend else r.install_hint}


@click.command("doctor")
@click.option("--seconds", default=1.0, show_default=True, help="Length of the render self-test.")
@click.option("--json", "as_json", is_flag=True,
              help="Print one JSON object (backends, selected, self_test, ok, error); same exit codes.")
def doctor_cmd(seconds: float, as_json: bool) -> None:
    """Which OpenGL backends work here, the GL renderer, and a render self-test."""
    r = doctor(seconds, backend=options().gl)
    if as_json:
        click.echo(json.dumps(_doctor_json(r), sort_keys=True))
        sys.exit(2 if not r.any_backend or r.error is not None or r.self_test is None else 0 if r.ok else 1)
    for line in _doctor_lines(r):
        click.echo(line)
    if not r.any_backend:
        click.echo(f"no backend works: {r.install_hint}", err=True)
        sys.exit(2)
    if r.error is not None or r.self_test is None:
        raise r.error or GreedyPerspectivesError("the self-test did not run")
    click.echo(f"selected: {r.selected} (force one with --gl or $GREEDY_PERSPECTIVES_GL)")
    t = r.self_test
    verdict = "ok" if t["matches_reference"] else "MISMATCH"
    click.echo(f"self-test: {t['states']} Split states in {t['seconds']:.2f} s = {t['states_per_s']:,.0f} states/s; "
               f"planning path vs full-frame reference on {t['checked_views']} views: {verdict}")
    if not r.ok:
        sys.exit(1)


def parse_numbers(text: str, n: int, what: str, option: str) -> list[float]:
    """``n`` finite comma-separated numbers from ``text``, else a usage error for ``option``."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise click.BadParameter(f"expected {n} comma-separated numbers {what}, got {text!r}",
                                 param_hint=option) from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise click.BadParameter(f"expected {n} finite comma-separated numbers {what}, got {text!r}",
                                 param_hint=option)
    return values


def _parse_state(text: str) -> list[int]:
    s = parse_numbers(text, 3, "x,y,heading", "--state")
    if not all(v.is_integer() for v in s):
        raise click.BadParameter("cell indices and heading must be integers", param_hint="--state")
    return [int(v) for v in s]


def _view_lines(v: View) -> list[str]:
    where = (f"state ({v.state[0]}, {v.state[1]}, {v.state[2]})" if v.state is not None
             else f"pose ({', '.join(f'{x:g}' for x in v.pose)})")
    lines = [f"{v.scenario}, {v.robot} (tilt {v.tilt:g}), t = {v.t}, {where}"]
    if v.output:
        lines.append(f"wrote {v.output}")
    d = v.densities
    lines.append(f"  {'face':<22} {'area m^2':>8} {'px/m^2':>12}")
    for i in np.flatnonzero(d > 0):
        lines.append(f"  {v.face_names[i]:<22} {v.face_areas[i]:>8.3f} {d[i]:>12.1f}")
    seen = int((d > 0).sum())
    lines.append(f"  {seen} of {len(d)} faces seen; view reward sum_f sqrt(density) = {v.view_reward:.1f}")
    return lines


def _view_json(v: View) -> dict:
    d = v.densities
    return {"scenario": v.scenario, "robot": v.robot, "tilt": v.tilt, "t": v.t,
            "state": None if v.state is None else list(v.state), "pose": list(v.pose), "output": v.output,
            "n_faces": len(d), "faces_seen": int((d > 0).sum()), "view_reward": v.view_reward,
            "faces": [{"name": v.face_names[i], "area": float(v.face_areas[i]), "density": float(d[i])}
                      for i in np.flatnonzero(d > 0)],
            "warnings": list(v.warnings)}


@click.command("render")
@click.argument("scenario_path", metavar="SCENARIO")
@click.option("--robot", default=0, show_default=True, help="Robot whose camera renders the view.")
@click.option("--t", "t", default=0, show_default=True, help="Time step.")
@click.option("--state", default=None, help="Discrete state x,y,heading (cell indices).")
@click.option("--pose", default=None, help="Continuous pose x,y,z,yaw (m, rad).")
@click.option("--start", default=0, show_default=True,
              help="Start configuration whose pose of ROBOT is used when neither --state nor --pose is given.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="PNG file to write.")
@click.option("--scale", default=1.0, show_default=True, help="Image size relative to the render size.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (the faces seen, warnings).")
@input_errors(robot="--robot", t="--t", state="--state", start="--start", scale="--scale")
def render(scenario_path: str, robot: int, t: int, state: str | None, pose: str | None, start: int,
           output: str | None, scale: float, as_json: bool) -> None:
    """Render ROBOT's first-person view at step T to a PNG and print the per-face densities.

    A camera off the map, below the ground or inside an obstacle is rendered all the same, with a
    `warning:` line on stderr per reason (exit code 0)."""
    if state and pose:
        raise click.UsageError("give --state or --pose, not both")
    o = options()
    view = render_view(scenario_path, robot=robot, t=t, state=_parse_state(state) if state else None,
                       pose=parse_numbers(pose, 4, "x,y,z,yaw", "--pose") if pose else None, start=start,
                       output=output, scale=scale, cache_dir=o.cache_dir, backend=o.gl)
    for w in view.warnings:
        click.echo(f"warning: {w}", err=True)
    if as_json:
        click.echo(json.dumps(_view_json(view), sort_keys=True))
        return
    for line in _view_lines(view):
        click.echo(line)
