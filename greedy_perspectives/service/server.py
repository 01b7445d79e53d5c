"""Running the service: load the scenarios, bind, start the worker, serve until SIGTERM or Ctrl-C.

:func:`serve` is what ``greedy-perspectives serve SCENARIO...`` calls. Order, so that every
failure is one line before anything is served: scenarios load (unknown names and duplicate names
fail), the socket binds (a taken port fails before any GL context exists), the worker makes its
oracles and GL contexts (a GL failure raises here), then uvicorn serves. On SIGTERM or Ctrl-C
uvicorn stops listening, in-flight requests finish (up to ``GRACEFUL_SECONDS``), the worker drains
its queue and closes the oracles, and :func:`serve` returns (the CLI exits 0).
"""

from __future__ import annotations

import os
import signal
import socket
from collections.abc import Callable, Sequence
from typing import Any

from ..errors import GreedyPerspectivesError
from ..scenario import Scenario
from .app import create_app
from .limits import DEFAULT_PORT, GRACEFUL_SECONDS, KEEP_ALIVE_SECONDS, LISTEN_BACKLOG, MAX_CONNECTIONS
from .worker import OracleWorker

__all__ = ["load_scenarios", "bind", "serve"]


def load_scenarios(specs: Sequence[str]) -> dict[str, Scenario]:
    """Load scenarios by name or path, keyed by their names (which must differ: they are the
    URLs' ``/scenarios/<name>``); a one-line error otherwise."""
    from .. import scenario as scenario_mod

    out: dict[str, Scenario] = {}
    for spec in specs:
        sc = scenario_mod.load(spec)
        if sc.name in out:
            raise GreedyPerspectivesError(f"two scenarios are named {sc.name!r} ({out[sc.name].path} and {sc.path}); "
                                          f"names must differ, they are the URLs' /scenarios/<name>")
        out[sc.name] = sc
    return out


def bind(host: str, port: int) -> socket.socket:
    """A listening, non-blocking TCP socket on ``host:port`` (port 0: any free port; an IPv6
    address for a host with ``:``), or a one-line :class:`GreedyPerspectivesError`."""
    try:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
        sock.listen(LISTEN_BACKLOG)
        sock.setblocking(False)
        return sock
    except OSError as exc:
        raise GreedyPerspectivesError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None


def serve(specs: Sequence[str], host: str = "127.0.0.1", port: int = DEFAULT_PORT, log_level: str = "warning",
          announce: Callable[[str], Any] | None = None, cache_dir: str | os.PathLike | None = None,
          backend: str | None = None, runs: Sequence[str] = ()) -> None:
    """Load ``specs``, start the worker (GL errors surface here), listen, and serve until SIGTERM
    or Ctrl-C; in-flight requests finish (up to GRACEFUL_SECONDS) and the function returns.
    ``announce`` gets the one line ``serving NAMES on http://HOST:PORT (docs: .../docs)``
    (default: printed). ``cache_dir`` (default: the oracle's default cache folder) and ``backend``
    (default: the first GL backend that works) go to every oracle. ``runs`` (run files, run
    folders, results folders) are loaded and checked against the served scenarios before anything
    binds, and shown at ``/viewer`` (their views rendered before serving starts)."""
    import uvicorn

    from ..viewer.runfile import load_served_runs

    scenarios = load_scenarios(specs)
    named = load_served_runs(list(runs), scenarios)  # a bad RUN fails here, one line
    sock = bind(host, port)  # fail fast on a taken port, before making GL contexts
    try:
        worker = OracleWorker(scenarios, cache_dir=cache_dir, backend=backend).start()
    except BaseException:
        sock.close()
        raise
    try:
        actual = sock.getsockname()[1]
        config = uvicorn.Config(create_app(worker, named), log_level=log_level,
                                timeout_graceful_shutdown=GRACEFUL_SECONDS, limit_concurrency=MAX_CONNECTIONS,
                                timeout_keep_alive=KEEP_ALIVE_SECONDS,
                                access_log=False)
        server = uvicorn.Server(config)
        shown = f"[{host}]" if ":" in host else host
        (announce or (lambda m: print(m, flush=True)))(
            f"serving {', '.join(scenarios)} on http://{shown}:{actual} (docs: http://{shown}:{actual}/docs)")
        # uvicorn re-raises the signal it shut down on, after restoring the handlers it found: with
        # these no-op handlers a graceful stop on SIGTERM or Ctrl-C then returns and exits 0.
        previous = {s: signal.signal(s, lambda *_: None) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            server.run(sockets=[sock])
        finally:
            for s, h in previous.items():
                signal.signal(s, h)
            sock.close()
    finally:
        worker.stop()
