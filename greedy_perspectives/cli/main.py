"""The ``greedy-perspectives`` command: a thin layer over the Python API.

Every command parses its options, calls one API function and formats the answer. Global options
come before the command: ``--gl`` (OpenGL backend) and ``--cache-dir`` (reward-oracle cache) are
passed to the API as arguments, ``-v``/``-q`` set the log level (progress and warnings go to
stderr through :mod:`logging`; results go to stdout).

Every error the package raises on purpose is printed as one line on stderr and exits with code 2
(click's own usage errors use 2 as well); nothing prints a traceback for bad input.
"""

from __future__ import annotations

import click

from .. import __version__
from ..render.context import parse_backend
from .bench import bench
from .common import Group, Options, install_logging
from .report import report
from .runs import plan_cmd, reproduce_cmd, sweep_cmd
from .scenario import scenario
from .serve import serve_cmd
from .study import study
from .view import doctor_cmd, render
from .viewer import view_cmd

__all__ = ["cli", "main"]


def _gl_option(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    """``--gl``: one of auto, egl, egl:N, osmesa, glfw (a usage error otherwise)."""
    if value is None:
        return None
    try:
        name, device = parse_backend(value)
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None
    return name if device is None else f"{name}:{device}"


@click.group(cls=Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="greedy-perspectives")
@click.option("--gl", default=None, callback=_gl_option, metavar="[auto|egl|egl:N|osmesa|glfw]",
              help="OpenGL backend (default: $GREEDY_PERSPECTIVES_GL or auto: EGL, then OSMesa, then glfw); "
                   "egl:N uses EGL device N (see doctor; also $GREEDY_PERSPECTIVES_GL_DEVICE).")
@click.option("--cache-dir", type=click.Path(file_okay=False), default=None,
              help="Reward-oracle cache folder (default: $GREEDY_PERSPECTIVES_CACHE or "
                   "~/.cache/greedy-perspectives).")
@click.option("-v", "--verbose", count=True, help="More log output on stderr (repeat for more).")
@click.option("-q", "--quiet", count=True, help="Less log output on stderr: no progress (repeat for less).")
@click.pass_context
def cli(ctx: click.Context, gl: str | None, cache_dir: str | None, verbose: int, quiet: int) -> None:
    """Multi-drone view planning with an occlusion-aware, GPU-free reward oracle."""
    ctx.obj = Options(gl=gl, cache_dir=cache_dir)
    ctx.call_on_close(install_logging(verbose, quiet))


for _command in (scenario, doctor_cmd, render, plan_cmd, sweep_cmd, reproduce_cmd, serve_cmd, bench, study,
                 view_cmd, report):
    cli.add_command(_command)


def main() -> None:
    """Console-script entry point."""
    cli(prog_name="greedy-perspectives")
