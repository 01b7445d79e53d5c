"""The ``view`` command: parse, call :func:`open_viewer` or :func:`animate.write_animation`, print.

``cli.py`` attaches it with one line (``cli.add_command(view_cmd)``); errors are
:class:`GreedyPerspectivesError` (one line, exit 2 through the CLI's group).
"""

from __future__ import annotations

import sys

import click

__all__ = ["view_cmd", "open_viewer"]


def open_viewer(specs: list[str], scenario: str | None = None, progress=None):
    """``(runs, oracle, scene)`` for run specs: loaded, checked and their densities rendered."""
    from ..oracle import RewardOracle
    from .runfile import load_runs
    from .scene import build_scene

    runs = load_runs(specs, scenario)
    oracle = RewardOracle(runs[0].scenario)
    try:
        scene = build_scene(runs, oracle, progress=progress)
    except BaseException:
        oracle.close()
        raise
    return runs, oracle, scene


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
    from .server import HOST_WARNING, LOOPBACK, ViewerApp, ViewerServer

    say = lambda m: click.echo(m, err=True)  # noqa: E731
    if export:
        from .animate import check_format, write_animation
        from .runfile import load_runs

        check_format(export)
        loaded = load_runs(list(runs), scenario)
        path = write_animation(loaded[0], export, fps=fps, progress=say)
        click.echo(f"wrote {path}")
        return
    server = ViewerServer(None, host, port)  # a taken port fails before any rendering
    try:
        loaded, oracle, scene = open_viewer(list(runs), scenario, progress=say)
    except BaseException:
        server.httpd.server_close()
        raise
    with oracle:
        server.httpd.app = ViewerApp(loaded, scene, oracle)  # type: ignore[attr-defined]
        if host not in LOOPBACK:
            click.echo(HOST_WARNING.format(host=host), err=True)
        n = sum(len(r.names) for r in loaded)
        click.echo(f"{scene['scenario']}: {len(loaded)} run(s), {n} drones, {len(scene['actors'])} actors, "
                   f"{scene['world']['horizon']} steps")
        server.run(announce=lambda m: (click.echo(m), sys.stdout.flush()))
