"""``view``: parse, call :func:`greedy_perspectives.viewer.api.serve_viewer` (or, with
``--export``, :func:`~greedy_perspectives.viewer.api.export_animation`), print.

Errors are :class:`~greedy_perspectives.errors.GreedyPerspectivesError` (one line, exit 2 through
the CLI's group).
"""

from __future__ import annotations

import sys

import click

from ..viewer.api import Viewer, export_animation, serve_viewer
from ..viewer.server import HOST_WARNING, LOOPBACK
from .common import options

__all__ = ["view_cmd"]


@click.command("view")
@click.argument("runs", nargs=-1, required=True)
@click.option("--scenario", "scenario", default=None,
              help="Scenario the runs were planned on (default: the path or shipped name the run recorded).")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to bind (0.0.0.0 exposes the viewer to the network).")
@click.option("--port", default=0, show_default=True, type=click.IntRange(0, 65535),
              help="TCP port (0: any free port, printed on start).")
@click.option("--export", "export", type=click.Path(dir_okay=False), default=None,
              help="Write an animation of the first run to FILE.gif or FILE.mp4 (needs ffmpeg) instead of serving.")
@click.option("--fps", default=4.0, show_default=True, help="Frames (steps) per second of --export.")
def view_cmd(runs: tuple[str, ...], scenario: str | None, host: str, port: int, export: str | None,
             fps: float) -> None:
    """Show RUNS (plan --json/--out files, run folders, results folders) in an interactive 3D viewer.

    Serves a page on 127.0.0.1 (the URL is printed; forward the port over SSH from a headless
    machine): the map, actors, drones with camera frustums and trails, a timeline, per-face
    coverage, first-person views and the team's view reward over time. Nothing loads from the internet.
    """
    o = options()
    say = lambda m: click.echo(m, err=True)  # noqa: E731
    if export:
        path = export_animation(list(runs), export, scenario, fps=fps, cache_dir=o.cache_dir, backend=o.gl,
                                progress=say)
        click.echo(f"wrote {path}")
        return

    def ready(viewer: Viewer, url: str) -> None:
        if host not in LOOPBACK:
            click.echo(HOST_WARNING.format(host=host), err=True)
        scene = viewer.scene
        click.echo(f"{scene['scenario']}: {len(viewer.runs)} run(s), {viewer.n_drones} drones, "
                   f"{len(scene['actors'])} actors, {scene['world']['horizon']} steps")
        click.echo(f"viewer: {url}  (Ctrl-C to stop)")
        sys.stdout.flush()

    serve_viewer(list(runs), scenario, host, port, cache_dir=o.cache_dir, backend=o.gl, on_ready=ready, progress=say)
