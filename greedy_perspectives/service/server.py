"""Running the service: load the scenarios, bind, start the worker, serve until SIGTERM or Ctrl-C.

:func:`serve` is what ``greedy-perspectives serve SCENARIO...`` calls. Order, so that every
failure is one line before anything is served: scenarios load (unknown names and duplicate names
fail), the socket binds (a taken port fails before any GL context exists), the worker makes its
oracles and GL contexts (a GL failure raises here), then uvicorn serves (:func:`server_config`:
its limits, and the read deadlines of :mod:`.deadlines`). On SIGTERM or Ctrl-C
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
from .deadlines import deadline_protocol  # needs httptools (the service extra): a missing one is named on import
from .limits import (
    BODY_SECONDS,
    DEFAULT_PORT,
    GRACEFUL_SECONDS,
    HEAD_SECONDS,
    KEEP_ALIVE_SECONDS,
    LISTEN_BACKLOG,
    MAX_CONNECTIONS,
    MAX_READ_TIMEOUT,
)
from .worker import OracleWorker

__all__ = ["load_scenarios", "bind", "server_config", "serve"]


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


def _read_deadlines(read_timeout: int | None) -> tuple[int, int, int]:
    """Seconds for a request head, its body and idle keep-alive: the limits, or ``read_timeout`` for all."""
    if read_timeout is None:
        return HEAD_SECONDS, BODY_SECONDS, KEEP_ALIVE_SECONDS
    if not 1 <= read_timeout <= MAX_READ_TIMEOUT:
        raise GreedyPerspectivesError(f"--read-timeout must be 1..{MAX_READ_TIMEOUT} s (MAX_READ_TIMEOUT), "
                                      f"got {read_timeout}")
    return read_timeout, read_timeout, read_timeout


def server_config(app: Any, log_level: str = "warning", read_timeout: int | None = None) -> Any:
    """The ``uvicorn.Config`` serving ``app`` with the service's limits: connections, graceful
    shutdown, and the read deadlines (:mod:`.deadlines`): ``HEAD_SECONDS`` for a request head,
    ``BODY_SECONDS`` for its body, ``KEEP_ALIVE_SECONDS`` idle between requests; ``read_timeout``
    (s, 1..MAX_READ_TIMEOUT) replaces all three (``serve --read-timeout``)."""
    import uvicorn

    head, body, idle = _read_deadlines(read_timeout)
    return uvicorn.Config(app, log_level=log_level, timeout_graceful_shutdown=GRACEFUL_SECONDS,
                          limit_concurrency=MAX_CONNECTIONS, timeout_keep_alive=idle,
                          http=deadline_protocol(head, body), access_log=False)


def serve(specs: Sequence[str], host: str = "127.0.0.1", port: int = DEFAULT_PORT, log_level: str = "warning",
          announce: Callable[[str], Any] | None = None, cache_dir: str | os.PathLike | None = None,
          backend: str | None = None, runs: Sequence[str] = (), read_timeout: int | None = None) -> None:
    """Load ``specs``, start the worker (GL errors surface here), listen, and serve until SIGTERM
    or Ctrl-C; in-flight requests finish (up to GRACEFUL_SECONDS) and the function returns.
    ``announce`` gets the one line ``serving NAMES on http://HOST:PORT (docs: .../docs)``
    (default: printed). ``cache_dir`` (default: the oracle's default cache folder) and ``backend``
    (default: the first GL backend that works) go to every oracle. ``runs`` (run files, run
    folders, results folders) are loaded and checked against the served scenarios before anything
    binds, and shown at ``/viewer`` (their views rendered before serving starts). ``read_timeout``
    (s) replaces the read deadlines of :func:`server_config` (head, body, idle keep-alive)."""
    import uvicorn

    from ..viewer.runfile import load_served_runs

    scenarios = load_scenarios(specs)
    _read_deadlines(read_timeout)  # a bad read_timeout fails before anything starts
    named = load_served_runs(list(runs), scenarios)  # a bad RUN fails here, one line
    sock = bind(host, port)  # fail fast on a taken port, before making GL contexts
    try:
        worker = OracleWorker(scenarios, cache_dir=cache_dir, backend=backend).start()
    except BaseException:
        sock.close()
        raise
    try:
        actual = sock.getsockname()[1]
        config = server_config(create_app(worker, named), log_level, read_timeout)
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
