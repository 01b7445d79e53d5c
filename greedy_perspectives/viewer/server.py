"""The viewer's HTTP server: the page, its scene and first-person images, on 127.0.0.1 by default.

Routes (GET only; everything is served from this package, nothing from the internet):

- ``/`` and ``/index.html``: the page; ``/static/<path>``: its scripts, styles and the vendored
  three.js (files under ``viewer/static/``; no other file is reachable);
- ``/api/scene.json``: :func:`scene.build_scene` of the runs, built once at start;
- ``/api/image.png?run=R&robot=I&t=T``: robot I of run R's first-person view at step T, rendered
  by the run's oracle (:meth:`RewardOracle.image`, the ``render`` command's image and colours) at
  the camera's render size. A bad parameter is a 400 with ``{"error": "<field>: <what>"}``.

The server is single-threaded (:class:`http.server.HTTPServer`): requests are answered one at a
time, so every GL call stays on the thread that made the oracle's context. :func:`bind` fails with
one line when the port is taken. An internal error is answered with a 500 and logged to the
``greedy_perspectives.viewer`` logger; the server keeps serving.
"""

from __future__ import annotations

import json
import logging
import mimetypes
import socket
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, HTTPServer
from importlib import resources
from pathlib import Path
from typing import Any, Protocol
from urllib.parse import parse_qs, urlsplit

import numpy as np
from numpy.typing import ArrayLike

from ..errors import GreedyPerspectivesError
from ..scenario import Camera
from .runfile import Run

__all__ = ["ViewerApp", "ViewerServer", "ImageOracle", "bind", "static_dir", "LOOPBACK", "HOST_WARNING", "TYPES",
           "error_body"]

log = logging.getLogger("greedy_perspectives.viewer")

LOOPBACK = ("127.0.0.1", "localhost", "::1")
HOST_WARNING = ("warning: {host} exposes the viewer to the network (anyone who reaches this port can see "
                "the runs); the default 127.0.0.1 keeps it on this machine (use SSH port forwarding)")
#: Content type of each file suffix the page uses.
TYPES = {".js": "text/javascript; charset=utf-8", ".html": "text/html; charset=utf-8",
          ".css": "text/css; charset=utf-8", ".json": "application/json", ".png": "image/png",
          "": "text/plain; charset=utf-8"}


def static_dir() -> Path:
    """The folder of the page's files (inside the installed package)."""
    return Path(str(resources.files("greedy_perspectives.viewer") / "static"))


class ImageOracle(Protocol):
    """What the viewer needs of an oracle: :meth:`RewardOracle.image
    <greedy_perspectives.oracle.RewardOracle.image>`, ``(h, w, 3) uint8`` at ``size`` (default: the
    camera's render size) from ``pose (4,)`` x, y, z, yaw (m, m, m, rad) at step ``t``."""

    def image(self, camera: int | Camera, pose: ArrayLike, t: int, size: tuple[int, int] | None = None,
              inside: str = "blind") -> np.ndarray: ...


class ViewerApp:
    """What the routes answer, independent of the HTTP server."""

    def __init__(self, runs: list[Run], scene: dict[str, Any], oracle: ImageOracle | None):
        self.runs = runs
        self.scene_bytes = json.dumps(scene, separators=(",", ":")).encode()
        self.oracle = oracle
        self.root = static_dir()

    def static(self, rel: str) -> tuple[int, str, bytes]:
        """``(status, content type, body)`` of a static file, or 404 (no path leaves the folder)."""
        path = (self.root / rel).resolve()
        if self.root.resolve() not in path.parents or not path.is_file():
            return 404, TYPES[".json"], error_body("path", f"no such file: /static/{rel}")
        ctype = TYPES.get(path.suffix) or mimetypes.guess_type(path.name)[0] or "application/octet-stream"
        return 200, ctype, path.read_bytes()

    def image(self, query: dict[str, list[str]]) -> tuple[int, str, bytes]:
        from ..render.png import encode_png

        try:
            r = _int(query, "run", len(self.runs))
            run = self.runs[r]
            i = _int(query, "robot", len(run.names))
            t = _int(query, "t", run.horizon)
        except ValueError as exc:
            return 400, TYPES[".json"], error_body(*str(exc).split(": ", 1))
        assert self.oracle is not None  # runs come with their oracle (open_viewer)
        img = self.oracle.image(run.cameras[i], run.poses[i, t], t, inside=run.inside)
        return 200, TYPES[".png"], encode_png(img)

    def answer(self, target: str) -> tuple[int, str, bytes]:
        url = urlsplit(target)
        path = url.path
        if path in ("/", "/index.html"):
            return self.static("index.html")
        if path.startswith("/static/"):
            return self.static(path[len("/static/"):])
        if path == "/api/scene.json":
            return 200, TYPES[".json"], self.scene_bytes
        if path == "/api/image.png":
            return self.image(parse_qs(url.query))
        return 404, TYPES[".json"], error_body("path", f"no such page: {path}")


def error_body(field: str, message: str = "") -> bytes:
    """``{"error": "<field>: <message>"}`` as JSON bytes."""
    return json.dumps({"error": f"{field}: {message}" if message else field}).encode()


def _int(query: dict[str, list[str]], key: str, n: int) -> int:
    vals = query.get(key)
    try:
        v = int(vals[0]) if vals else None
    except ValueError:
        v = None
    if v is None or not 0 <= v < n:
        raise ValueError(f"{key}: expected an integer in 0..{n - 1}, got {vals[0] if vals else 'nothing'}")
    return v


def bind(host: str, port: int) -> HTTPServer:
    """An :class:`HTTPServer` listening on ``host:port`` (0: any free port), or a one-line error."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET

    class _Server(HTTPServer):
        address_family = family
        allow_reuse_address = False  # a port another process holds is an error, not shared

    try:
        return _Server((host, port), _Handler, bind_and_activate=True)
    except OSError as exc:
        why = "in use" if exc.errno in (98, 48, 10048) else (exc.strerror or str(exc))
        raise GreedyPerspectivesError(f"cannot listen on {host}:{port}: {why}; choose another port with "
                                      f"--port (0: any free port)") from None


class _Handler(BaseHTTPRequestHandler):
    server_version = "greedy-perspectives-viewer"

    def do_GET(self) -> None:  # noqa: N802 (http.server's name)
        app: ViewerApp = self.server.app  # type: ignore[attr-defined]
        try:
            status, ctype, body = app.answer(self.path)
        except Exception as exc:  # a bug: answered, logged, never a dead server
            log.exception("viewer: internal error on %s", self.path)
            status, ctype, body = 500, TYPES[".json"], error_body("server", f"internal error ({type(exc).__name__})")
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, format: str, *args: Any) -> None:  # quiet: the page's requests are not news
        pass


class ViewerServer:
    """The page for ``app`` on ``host:port``; :meth:`run` serves until Ctrl-C or SIGTERM."""

    def __init__(self, app: ViewerApp | None, host: str = "127.0.0.1", port: int = 0):
        self.httpd = bind(host, port)
        self.httpd.app = app  # type: ignore[attr-defined]
        self.host = host

    @property
    def url(self) -> str:
        port = self.httpd.server_address[1]
        shown = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{shown}:{port}/"

    def run(self, announce: Callable[[str], None] | None = None) -> None:
        """Serve until Ctrl-C or SIGTERM, after ``announce(url)`` (default: logged at INFO)."""
        import signal

        (announce or (lambda url: log.info("viewer: %s  (Ctrl-C to stop)", url)))(self.url)
        previous = signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
        try:
            self.httpd.serve_forever(poll_interval=0.2)
        except KeyboardInterrupt:
            pass
        finally:
            signal.signal(signal.SIGTERM, previous)
            self.httpd.server_close()
