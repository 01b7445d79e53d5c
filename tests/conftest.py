"""Shared fixtures: the paper scenarios, session-wide GL renderers with a GL error check, and real
scenario files copied into temporary folders.

Markers (registered in pyproject.toml, ``--strict-markers``): ``gl`` (renders with a real OpenGL
context), ``slow`` (more than about 5 s on 2 cores), ``ray`` (starts a local Ray). Every test that
uses one of the GL fixtures below (:data:`GL_FIXTURES`) is marked ``gl`` by
:func:`pytest_collection_modifyitems`; tests that make their own contexts carry the mark
themselves. ``pytest -m "not slow"`` is the quick loop.

GL fixtures (as moderngl's own ``tests/conftest.py``): a context made once is reused, and after
every test that used it ``ctx.error`` must be ``GL_NO_ERROR``, so a GL error is reported by the
test that caused it. Renderers of the pool stay open for the whole session (about 10 to 20 MB
each); a test that needs a renderer of its own lifetime uses ``make_renderer`` or ``Renderer``.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from greedy_perspectives import scenario as scenario_mod
from greedy_perspectives.geometry import SceneGeometry

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
PAPER_SCENARIOS = list(scenario_mod.PAPER_SCENARIOS)  # the one list: greedy_perspectives/scenario/catalog.py

#: Fixtures that hold a GL context: a test using one is marked ``gl``.
GL_FIXTURES = frozenset({"renderers", "split_renderer", "paper_renderer", "make_renderer"})


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark every test that uses a GL fixture as ``gl``."""
    for item in items:
        if GL_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.gl)


# ------------------------------------------------------------------------------------------------
# scenarios
# ------------------------------------------------------------------------------------------------

_LOADED: dict[str, scenario_mod.Scenario] = {}


def load_scenario(name: str) -> scenario_mod.Scenario:
    """The shipped scenario ``name``, loaded once per session (scenarios are frozen values)."""
    if name not in _LOADED:
        _LOADED[name] = scenario_mod.load(name)
    return _LOADED[name]


@pytest.fixture(scope="session")
def scenarios() -> Callable[[str], scenario_mod.Scenario]:
    """``load(name)``: a shipped scenario, loaded once per session."""
    return load_scenario


@pytest.fixture(scope="session")
def split() -> scenario_mod.Scenario:
    """The paper's Split scenario (4 robots, 2 actors, 30 x 30 cells, 15 steps)."""
    return load_scenario("split")


@pytest.fixture(scope="session", params=PAPER_SCENARIOS)
def paper_scenario(request: pytest.FixtureRequest) -> scenario_mod.Scenario:
    """Each of the five paper scenarios in turn (tests are grouped by scenario)."""
    return load_scenario(request.param)


@pytest.fixture
def scenario_copy(tmp_path: Path) -> Callable[..., tuple[Path, Any, Callable[..., Path]]]:
    """Copy a shipped scenario folder into tmp_path; returns (folder, parsed yaml, write)."""

    def make(name: str = "split") -> tuple[Path, Any, Callable[..., Path]]:
        dst = tmp_path / name
        shutil.copytree(SCENARIOS / name, dst)
        path = dst / "scenario.yaml"
        data = yaml.safe_load(path.read_text())

        def write(d: Any = None) -> Path:
            path.write_text(yaml.safe_dump(data if d is None else d, sort_keys=False))
            return path

        return dst, data, write

    return make


# ------------------------------------------------------------------------------------------------
# GL: renderers and the error check
# ------------------------------------------------------------------------------------------------


def _gl_error(renderer: Any) -> str:
    """``glGetError`` of the renderer's own context (it is made current for the query)."""
    with renderer.ctx:
        return str(renderer.ctx.error)


def assert_no_gl_error(renderer: Any) -> None:
    """``glGetError`` of the renderer's own context is ``GL_NO_ERROR`` (closed renderers pass)."""
    if renderer.backend != "closed":
        error = _gl_error(renderer)
        assert error == "GL_NO_ERROR", f"OpenGL error left by this test: {error}"


class RendererPool:
    """Renderers of the shipped scenarios, one per ``(scenario, options)``, made on first use and
    closed at the end of the session."""

    def __init__(self) -> None:
        self._live: dict[tuple, Any] = {}

    def get(self, name: str, **options: Any) -> Any:
        """The session's renderer of scenario ``name`` with ``Renderer`` keyword ``options``."""
        from greedy_perspectives.render import Renderer

        key = (name, tuple(sorted(options.items())))
        if key not in self._live:
            self._live[key] = Renderer(SceneGeometry.from_scenario(load_scenario(name)), **options)
        return self._live[key]

    def close(self) -> None:
        for r in self._live.values():
            r.close()
        self._live.clear()


@pytest.fixture(scope="session")
def _renderer_pool() -> Iterator[RendererPool]:
    pool = RendererPool()
    yield pool
    pool.close()


@pytest.fixture
def renderers(_renderer_pool: RendererPool) -> Iterator[Callable[..., Any]]:
    """``get(name, **options)``: the session's renderer of a shipped scenario; every renderer the
    test got is checked for GL errors after it."""
    used: list[Any] = []

    def get(name: str, **options: Any) -> Any:
        r = _renderer_pool.get(name, **options)
        used.append(r)
        return r

    yield get
    for r in used:
        assert_no_gl_error(r)


@pytest.fixture
def split_renderer(renderers: Callable[..., Any]) -> Any:
    """The session's Split renderer (default options), GL-checked after the test."""
    return renderers("split")


@pytest.fixture
def paper_renderer(renderers: Callable[..., Any], paper_scenario: scenario_mod.Scenario) -> Any:
    """The session's renderer of ``paper_scenario`` (default options), GL-checked after the test."""
    return renderers(paper_scenario.name)


@pytest.fixture
def make_renderer() -> Iterator[Callable[..., Any]]:
    """``make(geometry, **options)``: a new renderer for this test only (usable with ``with``).
    Its GL error state is read when it is closed, by the test or after it, and must be clean."""
    from greedy_perspectives.render import Renderer

    made: list[Any] = []
    errors: list[str] = []

    def make(geometry: SceneGeometry, **options: Any) -> Any:
        r = Renderer(geometry, **options)
        close = r.close

        def checked_close() -> None:
            if r.backend != "closed":
                errors.append(_gl_error(r))
            close()

        r.close = checked_close  # Renderer.__exit__ calls self.close()
        made.append(r)
        return r

    yield make
    for r in made:
        r.close()
    bad = [e for e in errors if e != "GL_NO_ERROR"]
    assert not bad, f"OpenGL errors left by this test: {bad}"
