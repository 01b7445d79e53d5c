"""The runs ``serve``'s viewer shows, per served scenario: named at start or uploaded over HTTP.

A :class:`RunShelf` holds, for each served scenario, up to :data:`~.runfile.MAX_RUNS` runs (the
most one page shows) and the page (:class:`~.server.ViewerApp`) over them, the ``view`` command's
page. Runs come from

- :meth:`RunShelf.add_specs`: run files, run folders or results folders (``serve --runs PATH``),
  loaded by :func:`.runfile.load_served_runs`;
- :meth:`RunShelf.add_document`: a run document (what ``plan --json`` prints, or a ``plan --out``
  file) uploaded to ``POST /viewer/runs``, parsed by :func:`.runfile.document_runs`.

Either way each run's scenario is the served scenario of its recorded name and its geometry hash
must match (else a :class:`~.runfile.RunFileError` whose ``reason`` says why, before anything is
kept). An added run's densities are rendered once (:func:`.scene.run_scene`) with
``oracle_of(scenario name)``; its label is made unique on its page (``split-sequential-0 (2)``).
Runs of a scenario keep the order they were added in. One lock serialises additions (so labels
and order are deterministic); a page reads a snapshot and never waits for a rendering.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from typing import Any, Protocol

from ..scenario import Scenario
from .runfile import MAX_RUNS, Run, RunFileError, document_runs, load_served_runs, unique_labels
from .scene import PoseOracle, build_scene, run_scene
from .server import ImageOracle, ViewerApp

__all__ = ["RunShelf", "ShelfOracle"]


class ShelfOracle(PoseOracle, ImageOracle, Protocol):
    """What the shelf needs of a scenario's oracle: densities of poses and first-person images."""


class RunShelf:
    """The runs of each served scenario and their pages (see the module docstring)."""

    def __init__(self, scenarios: dict[str, Scenario], oracle_of: Callable[[str], ShelfOracle]):
        self.scenarios = dict(scenarios)
        self._oracle_of = oracle_of
        self._lock = threading.Lock()
        self._runs: dict[str, list[tuple[Run, dict[str, Any]]]] = {n: [] for n in self.scenarios}
        self._apps: dict[str, ViewerApp] = {}
        self._page_lock = threading.Lock()  # a page is never cached over runs it does not show

    def runs(self, name: str) -> list[Run]:
        """The runs of scenario ``name``, in the order they were added."""
        return [r for r, _ in self._runs[name]]

    def add_specs(self, specs: Sequence[str], progress: Callable[[str], None] | None = None) -> list[Run]:
        """Add the runs of ``specs`` (files or folders); returns them as added (labels final)."""
        return self.add(load_served_runs(list(specs), self.scenarios), progress)

    def add_document(self, text: str) -> list[Run]:
        """Add the runs of an uploaded run document; returns them as added (labels final)."""
        return self.add(document_runs(text, self.scenarios))

    def add(self, runs: list[Run], progress: Callable[[str], None] | None = None) -> list[Run]:
        """Add checked ``runs`` (of served scenarios): all of them, or none if a page would then
        hold more than ``MAX_RUNS``."""
        with self._lock:
            by_name: dict[str, list[Run]] = {}
            for r in runs:
                by_name.setdefault(r.scenario.name, []).append(r)
            for name, new in by_name.items():
                if len(self._runs[name]) + len(new) > MAX_RUNS:
                    raise RunFileError(f"scenario {name!r}: the viewer holds {len(self._runs[name])} runs of it and "
                                       f"shows at most {MAX_RUNS} on one page; {len(new)} more do not fit",
                                       "too_many")
            added = []
            for name, new in by_name.items():
                new = unique_labels(new, tuple(r.label for r, _ in self._runs[name]))
                oracle = self._oracle_of(name)
                for k, r in enumerate(new):
                    if progress:
                        progress(f"rendering the views of {r.label} ({k + 1}/{len(new)})")
                    entry = (r, run_scene(r, oracle))
                    with self._page_lock:
                        self._runs[name] = [*self._runs[name], entry]
                        self._apps.pop(name, None)
                added += new
            return added

    def app(self, name: str) -> ViewerApp:
        """The page of scenario ``name`` over its runs (``KeyError`` for a scenario not served)."""
        with self._page_lock:
            app = self._apps.get(name)
            if app is None:
                entries = self._runs[name]
                scene = build_scene([], None, scenario=self.scenarios[name])
                scene["runs"] = [part for _, part in entries]
                app = ViewerApp([r for r, _ in entries], scene, self._oracle_of(name) if entries else None)
                self._apps[name] = app
            return app

    def listing(self) -> dict[str, list[dict[str, Any]]]:
        """Per scenario, its runs' ``label``, ``planner``, ``source`` and ``mean_view_reward``."""
        return {name: [{"label": r.label, "planner": r.record["planner"], "source": r.source,
                        "mean_view_reward": float(r.view_reward.mean())} for r, _ in entries]
                for name, entries in self._runs.items()}
