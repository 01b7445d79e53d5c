"""The entry points of ``view``: serve runs in the browser, or write one run's animation.

- :func:`open_viewer` loads and checks the runs (:func:`.runfile.load_runs`), makes one reward
  oracle for their scenario and builds the scene (:func:`.scene.build_scene`); the caller owns
  (closes) the oracle of the :class:`Viewer` it gets;
- :func:`serve_viewer` binds ``host:port`` first (a taken port fails before any rendering), then
  opens the viewer and serves it until Ctrl-C or SIGTERM;
- :func:`export_animation` writes the first run's animation (:func:`.animate.write_animation`).

Options (GL ``backend``, oracle ``cache_dir``) are arguments, as in :mod:`greedy_perspectives.runs`;
progress goes to ``progress(line)``, by default the ``greedy_perspectives.viewer`` logger at INFO.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..oracle import RewardOracle
from .runfile import Run, load_runs

__all__ = ["Viewer", "open_viewer", "serve_viewer", "export_animation"]

log = logging.getLogger("greedy_perspectives.viewer")
PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class Viewer:
    """Loaded runs, the oracle that renders their views, and the scene the page draws."""

    runs: list[Run]
    oracle: RewardOracle
    scene: dict[str, Any]

    @property
    def n_drones(self) -> int:
        return sum(len(r.names) for r in self.runs)


def open_viewer(specs: Sequence[str], scenario: str | None = None, cache_dir: PathLike | None = None,
                backend: str | None = None, progress: Callable[[str], None] | None = None) -> Viewer:
    """The :class:`Viewer` of run specs (files, run folders, results folders): loaded, checked and
    their densities rendered."""
    from .scene import build_scene

    runs = load_runs(list(specs), scenario)
    oracle = RewardOracle(runs[0].scenario, cache_dir=cache_dir, backend=backend)
    try:
        scene = build_scene(runs, oracle, progress=progress or log.info)
    except BaseException:
        oracle.close()
        raise
    return Viewer(runs, oracle, scene)


def serve_viewer(specs: Sequence[str], scenario: str | None = None, host: str = "127.0.0.1", port: int = 0,
                 cache_dir: PathLike | None = None, backend: str | None = None,
                 on_ready: Callable[[Viewer, str], None] | None = None,
                 progress: Callable[[str], None] | None = None) -> None:
    """Serve the viewer of ``specs`` on ``host:port`` (0: any free port) until Ctrl-C or SIGTERM;
    ``on_ready(viewer, url)`` is called once it listens."""
    from .server import ViewerApp, ViewerServer

    server = ViewerServer(None, host, port)  # a taken port fails before any rendering
    try:
        viewer = open_viewer(specs, scenario, cache_dir=cache_dir, backend=backend, progress=progress)
    except BaseException:
        server.httpd.server_close()
        raise
    with viewer.oracle:
        server.httpd.app = ViewerApp(viewer.runs, viewer.scene, viewer.oracle)  # type: ignore[attr-defined]
        announce = (lambda url: on_ready(viewer, url)) if on_ready else (lambda url: log.info("viewer: %s", url))
        server.run(announce=announce)


def export_animation(specs: Sequence[str], path: PathLike, scenario: str | None = None, fps: float = 4.0,
                     cache_dir: PathLike | None = None, backend: str | None = None,
                     progress: Callable[[str], None] | None = None) -> Path:
    """Write the animation of the first run of ``specs`` to ``path`` (.gif, or .mp4 with ffmpeg)."""
    from .animate import check_format, write_animation

    check_format(path)
    runs = load_runs(list(specs), scenario)
    with RewardOracle(runs[0].scenario, cache_dir=cache_dir, backend=backend) as oracle:
        return write_animation(runs[0], path, fps=fps, oracle=oracle, progress=progress or log.info)
