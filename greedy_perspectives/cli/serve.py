"""``serve``: the reward oracle of some scenarios over HTTP/JSON (:func:`greedy_perspectives.service.serve`).

The service's packages (FastAPI, uvicorn, ...) are the ``service`` extra, imported only when the
command runs; the default port is :data:`greedy_perspectives.wire.DEFAULT_PORT` (re-exported by
``service.limits``), which imports none of them.
"""

from __future__ import annotations

from types import ModuleType

import click

from ..errors import GreedyPerspectivesError
from ..wire import DEFAULT_PORT
from .common import options

__all__ = ["serve_cmd"]


def _service_module() -> ModuleType:
    """``greedy_perspectives.service``, or a one-line error naming the extra to install."""
    try:
        from .. import service
    except ImportError as exc:
        raise GreedyPerspectivesError(f"the service needs the 'service' extra ({exc.name} is missing): "
                                      f"pip install 'greedy-perspectives[service]'") from None
    return service


@click.command("serve")
@click.argument("scenarios", nargs=-1, required=True)
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to bind (0.0.0.0 exposes the service to the network).")
@click.option("--port", default=DEFAULT_PORT, show_default=True, type=click.IntRange(0, 65535),
              help="TCP port (0: any free port, printed on start).")
@click.option("--runs", "runs", multiple=True, metavar="PATH",
              help="A run file, run folder or results folder to show at /viewer (repeat for more); "
                   "runs can also be uploaded: POST a 'plan --json' document to /viewer/runs.")
@click.option("--log-level", default="warning", show_default=True,
              type=click.Choice(["critical", "error", "warning", "info", "debug"]), help="uvicorn's log level.")
@click.option("--read-timeout", type=click.IntRange(min=1), default=None, metavar="S",
              help="Seconds a client may take to send a request head, to send its body, and to stay idle "
                   "between requests (default: 10 s, 30 s and 30 s; at most 3600); later, the connection is closed.")
def serve_cmd(scenarios: tuple[str, ...], host: str, port: int, runs: tuple[str, ...], log_level: str,
              read_timeout: int | None) -> None:
    """Serve the reward oracle of SCENARIOS (names or paths) over HTTP/JSON (docs/service.md).

    Stops gracefully on SIGTERM or Ctrl-C: in-flight requests finish, then it exits 0.
    """
    o = options()
    _service_module().serve(list(scenarios), host=host, port=port, log_level=log_level, announce=click.echo,
                            cache_dir=o.cache_dir, backend=o.gl, runs=list(runs), read_timeout=read_timeout)
