"""The interactive 3D viewer of runs (``greedy-perspectives view``) and run animations.

- :mod:`.runfile`: RUNs (run files, run folders, results folders) loaded and checked against their
  scenario (geometry hash);
- :mod:`.scene`: the JSON scene the page draws (map boxes, actor meshes, drone poses, frustums,
  per-face coverage and rewards per step);
- :mod:`.server`: a small single-threaded HTTP server for the page (``static/``: index.html,
  viewer.js and three.js vendored at a pinned version with its licence), the scene and
  first-person PNGs;
- :mod:`.animate`: a GIF/MP4 of a run (bird's-eye beside first-person views);
- :mod:`.api`: :func:`~.api.open_viewer`, :func:`~.api.serve_viewer`, :func:`~.api.export_animation`,
  the ``view`` command's entry points (:mod:`greedy_perspectives.cli.viewer`);
- ``serve`` mounts the same page at ``/viewer`` (:mod:`greedy_perspectives.service.viewer`).
"""

from .runfile import MAX_RUNS, Run, RunFileError, load_runs

__all__ = ["Run", "RunFileError", "load_runs", "MAX_RUNS"]
