"""The FastAPI app over an :class:`~.worker.OracleWorker`: routes, error mapping, body limit, schema.

Routes (docs/service.md): ``GET /health``, ``GET /scenarios``, ``GET /scenarios/{scenario}``,
``POST /scenarios/{scenario}/densities``, ``POST .../view-reward``, ``POST .../image``. Each route
is a module-level function that parses (:func:`parse_body`), turns the request into parts
(:mod:`.parts`), awaits the worker and formats (:mod:`.answers`, :mod:`greedy_perspectives.wire`);
it finds the worker and the precomputed descriptions on ``request.app.state``.

Beside the API, ``/viewer`` (the 3D viewer of the served scenarios and their runs, named at start
or uploaded) and ``/docs`` (Swagger UI), both from local files (:mod:`.viewer`).

Errors are mapped to ``ErrorBody`` answers by :mod:`.errors` (400, 404, 413, 422, 503, and a
logged 500 for a bug, never a crash); bodies are bounded and parsed by :mod:`.body`.
"""

from __future__ import annotations

import asyncio
import enum
import functools
import inspect
import typing
from collections.abc import AsyncIterator, Awaitable, Callable, Sequence
from contextlib import asynccontextmanager
from typing import Any

import numpy as np
import orjson
from fastapi import FastAPI, Request
from fastapi.responses import Response

from .. import __version__
from ..camera import state_poses
from ..render.png import encode_png
from ..scenario import Scenario
from ..viewer.runfile import Run
from ..viewer.shelf import RunShelf
from ..wire import H_N_FACES, H_QUERIES_ROWS, H_VIEWS_ROWS, binary_answer, encode_answer, split_rows
from .answers import describe_scenario, reward_answer, view_steps
from .body import BodyLimit, body_doc, parse_body
from .errors import HANDLERS
from .limits import MAX_BODY_BYTES, MAX_RENDER_SIDE
from .parts import Part, check_counts, check_poses, check_states, group_parts, query_parts, resolve_camera
from .schema import DensitiesRequest, ErrorBody, ImageRequest, RequestError, ViewRewardRequest
from .viewer import WorkerOracle, mount_docs, mount_viewer
from .worker import OracleWorker

__all__ = ["create_app"]

_ERRORS: dict[int | str, dict[str, Any]] = {s: {"model": ErrorBody} for s in (400, 404, 413, 422, 503)}


def _json(obj: Any, status: int = 200) -> Response:
    return Response(orjson.dumps(obj, option=orjson.OPT_SERIALIZE_NUMPY), status_code=status,
                    media_type="application/json")


# ----------------------------------------------------------------------------------------------
# Routes (module functions; the worker is request.app.state.worker)
# ----------------------------------------------------------------------------------------------


def _worker(request: Request) -> OracleWorker:
    return request.app.state.worker


def _scenario_of(worker: OracleWorker, name: Any) -> tuple[str, Scenario]:
    """``(name, scenario)`` of a path parameter (the enum member or its value); 404 if unknown."""
    key = str(getattr(name, "value", name))
    sc = worker.scenarios.get(key)
    if sc is None:
        raise RequestError(404, "scenario", f"unknown scenario {key!r}; loaded: {', '.join(worker.scenarios)}")
    return key, sc


async def _answer(worker: OracleWorker, name: str, parts: list[Part], n: int) -> np.ndarray:
    """``(n, n_faces) float32`` densities of ``parts``: warm discrete states on this thread,
    the rest through the worker; an oracle refusal the checks let through is a 422."""
    if not parts:
        return np.zeros((n, len(worker.faces(name)[0])), dtype=np.float32)
    cached = worker.cached_densities(name, parts, n)  # warm discrete states: no thread hop
    if cached is not None:
        return cached
    try:
        return await asyncio.wrap_future(worker.densities(name, parts, n))
    except ValueError as exc:  # the oracle refused something the checks above let through
        raise RequestError(422, "body", str(exc)) from None


async def health(request: Request) -> Response:
    """200 while the worker runs and accepts jobs (503 while stopping), with queue and cache counters."""
    worker = _worker(request)
    body = {"status": "ok" if worker.alive and not worker.stopping else "unavailable", "version": __version__,
            "scenarios": list(worker.scenarios), "worker": worker.status()}
    return _json(body, 200 if body["status"] == "ok" else 503)


async def scenarios(request: Request) -> Response:
    # (no docstring: the schema of this route has no description)
    worker = _worker(request)
    return _json({"scenarios": [{"name": n, "horizon": sc.horizon, "robots": sc.n_robots, "actors": sc.n_actors,
                                 "faces": len(worker.faces(n)[0])} for n, sc in worker.scenarios.items()]})


async def describe(request: Request, scenario: str) -> Response:
    """Grid and height map, blocked cells, faces (name, actor, area), actors, robots and their
    cameras, horizon, start configurations, motion model and the service limits."""
    name = _scenario_of(_worker(request), scenario)[0]
    return Response(request.app.state.describe[name], media_type="application/json")


async def densities(scenario: str, request: Request) -> Response:
    """Answers ``views[g]`` as an ``(n_g, n_faces)`` array and ``queries`` as ``(n, n_faces)``, px/m^2."""
    worker = _worker(request)
    scenario, sc = _scenario_of(worker, scenario)
    body: DensitiesRequest = await parse_body(request, DensitiesRequest)
    sizes = check_counts(body.views, len(body.queries))
    total = sum(sizes) + len(body.queries)
    parts, _ = group_parts(sc, body.views)
    parts += query_parts(sc, body.queries, sum(sizes))
    out = await _answer(worker, scenario, parts, total)
    if body.format == "binary":
        data, n_faces = binary_answer(out)
        return Response(data, media_type="application/octet-stream", headers={
            "X-Scenario": scenario, H_N_FACES: str(n_faces),
            H_VIEWS_ROWS: ",".join(map(str, sizes)), H_QUERIES_ROWS: str(len(body.queries))})
    views, queries = split_rows(out, sizes)
    return _json({"scenario": scenario, "n_faces": out.shape[1],
                  "views": [encode_answer(v, body.format) for v in views],
                  "queries": encode_answer(queries, body.format)})


def _prior(body: ViewRewardRequest, sc: Scenario, n_faces: int) -> np.ndarray | None:
    """The request's prior coverage as ``(horizon, n_faces) float64``, 422 for another shape."""
    if body.prior is None:
        return None
    lengths = {len(row) for row in body.prior}  # one per time step: a short loop
    if len(body.prior) != sc.horizon or lengths != {n_faces}:
        got = f"{len(body.prior)} rows of " + "/".join(map(str, sorted(lengths))) + " values"
        raise RequestError(422, "prior", f"expected {sc.horizon} rows (time steps) of {n_faces} values "
                                         f"(faces), got {got}")
    return np.array(body.prior, dtype=np.float64)


async def view_reward(scenario: str, request: Request) -> Response:
    """Coverage ``c[t, f]`` = the sum of the views' densities at step t; ``reward`` = sum over t
    and faces of sqrt(c); with ``prior`` p, ``marginal_gain`` = sum sqrt(p + c) - sqrt(p); each
    view's own gain on top of p (paper eqs. view_reward and sequential)."""
    worker = _worker(request)
    scenario, sc = _scenario_of(worker, scenario)
    body: ViewRewardRequest = await parse_body(request, ViewRewardRequest)
    sizes = check_counts(body.views)
    prior = _prior(body, sc, len(worker.faces(scenario)[0]))
    parts, arrays = group_parts(sc, body.views)
    d = await _answer(worker, scenario, parts, sum(sizes))
    return _json(reward_answer(scenario, d, view_steps(arrays), sizes, sc.horizon, prior, body.format))


async def image(scenario: str, request: Request) -> Response:
    """Actors coloured per actor, the map shaded by height; for debugging other planners."""
    worker = _worker(request)
    scenario, sc = _scenario_of(worker, scenario)
    body: ImageRequest = await parse_body(request, ImageRequest)
    camera = resolve_camera(sc, body, "")
    if body.state is not None:
        st = np.array([body.state + (body.t,)], dtype=np.int64)
        check_states(sc, st, lambda i, c: f"state[{c}]" if c < 3 else "t")
        pose = state_poses(sc.world, sc.motion.headings, st[:, :3])[0]
    else:
        assert body.pose is not None
        row = np.array([tuple(body.pose) + (body.t,)], dtype=np.float64)
        check_poses(sc, row, lambda i, c: f"pose[{c}]" if c < 4 else "t")
        pose = row[0, :4]
    rw, rh = camera.render_size
    size = (max(1, round(rw * body.scale)), max(1, round(rh * body.scale)))
    if max(size) > MAX_RENDER_SIDE:
        raise RequestError(422, "scale", f"the image would be {size[0]} x {size[1]} px; at most "
                                         f"{MAX_RENDER_SIDE} px a side")
    rgb = await asyncio.wrap_future(worker.image(scenario, camera, pose, int(body.t), size))
    png = await asyncio.to_thread(encode_png, rgb)
    return Response(png, media_type="image/png")


#: The routes in schema order: (method, path, function, add_api_route keywords).
_ROUTES: tuple[tuple[str, str, Callable[..., Awaitable[Response]], dict[str, Any]], ...] = (
    ("GET", "/health", health, {"summary": "Liveness and readiness", "responses": {503: {"model": ErrorBody}}}),
    ("GET", "/scenarios", scenarios, {"summary": "The loaded scenarios"}),
    ("GET", "/scenarios/{scenario}", describe, {"summary": "Describe a scenario", "responses": _ERRORS}),
    ("POST", "/scenarios/{scenario}/densities", densities, {
        "summary": "Per-face densities of a batch of views",
        "responses": {200: {"description": "JSON, or with `format: binary` the raw little-endian float32 rows",
                            "content": {"application/octet-stream": {}}}, **_ERRORS},
        "openapi_extra": body_doc(DensitiesRequest)}),
    ("POST", "/scenarios/{scenario}/view-reward", view_reward, {
        "summary": "View reward and marginal gain of a set of views", "responses": _ERRORS,
        "openapi_extra": body_doc(ViewRewardRequest)}),
    ("POST", "/scenarios/{scenario}/image", image, {
        "summary": "A rendered first-person PNG", "responses": {200: {"content": {"image/png": {}}}, **_ERRORS},
        "response_class": Response, "openapi_extra": body_doc(ImageRequest)}),
)

# ----------------------------------------------------------------------------------------------
# The app
# ----------------------------------------------------------------------------------------------


def _typed(fn: Callable[..., Awaitable[Response]], names: type[enum.Enum]) -> Callable[..., Awaitable[Response]]:
    """``fn`` as FastAPI should see it: the same name and docstring, every annotation resolved,
    and ``scenario`` typed as the app's enum of loaded names (so the schema lists them and an
    unknown one is a 404). The module function itself is left untouched."""
    hints = typing.get_type_hints(fn)
    sig = inspect.signature(fn)
    params = [p.replace(annotation=names if p.name == "scenario" else hints.get(p.name, p.annotation))
              for p in sig.parameters.values()]

    @functools.wraps(fn)
    async def endpoint(*args: Any, **kwargs: Any) -> Response:
        return await fn(*args, **kwargs)

    endpoint.__signature__ = sig.replace(parameters=params, return_annotation=Response)  # type: ignore[attr-defined]
    return endpoint


def _openapi(app: FastAPI) -> dict[str, Any]:
    """The schema FastAPI makes, plus the request models (bodies are parsed by :func:`parse_body`)."""
    if app.openapi_schema is None:
        from fastapi.openapi.utils import get_openapi

        schema = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
        comps = schema.setdefault("components", {}).setdefault("schemas", {})
        for model in (DensitiesRequest, ViewRewardRequest, ImageRequest):
            js = model.model_json_schema(ref_template="#/components/schemas/{model}")
            for name, sub in js.pop("$defs", {}).items():
                comps.setdefault(name, sub)
            comps[model.__name__] = js
        app.openapi_schema = schema
    return app.openapi_schema


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    """Start the worker (if needed), describe its scenarios and render the viewer's named runs;
    stop it after uvicorn has finished the in-flight requests."""
    worker: OracleWorker = app.state.worker
    await asyncio.to_thread(worker.start)
    app.state.describe = {name: orjson.dumps(describe_scenario(sc, worker.faces(name)))
                          for name, sc in worker.scenarios.items()}
    named, app.state.named_runs = app.state.named_runs, []
    if named:
        await asyncio.to_thread(app.state.shelf.add, named)
    try:
        yield
    finally:
        await asyncio.to_thread(worker.stop)


def create_app(worker: OracleWorker, runs: Sequence[Run] = ()) -> FastAPI:
    """The FastAPI app over ``worker``: its lifespan starts the worker (if needed), renders the
    viewer's ``runs`` (checked runs of the served scenarios: ``serve --runs``) and stops the
    worker (after uvicorn has finished the in-flight requests) on shutdown."""
    names = enum.Enum("ScenarioName", {n: n for n in worker.scenarios}, type=str)  # type: ignore[misc]
    app = FastAPI(title="greedy-perspectives reward oracle", version=__version__, lifespan=_lifespan,
                  docs_url=None, redoc_url=None,  # /docs from local assets (mount_docs); no ReDoc (a CDN page)
                  description="Per-face pixel densities, view rewards and first-person images of the "
                              "Greedy Perspectives scenarios (docs/service.md).")
    app.state.worker = worker
    app.state.shelf = RunShelf(dict(worker.scenarios), lambda name: WorkerOracle(worker, name))
    app.state.named_runs = list(runs)
    for exc_type, handler in HANDLERS:
        app.add_exception_handler(exc_type, handler)
    for method, path, fn, kw in _ROUTES:
        app.add_api_route(path, _typed(fn, names), methods=[method], **kw)
    app.openapi = functools.partial(_openapi, app)  # type: ignore[method-assign]
    mount_docs(app)
    mount_viewer(app, app.state.shelf)
    app.add_middleware(BodyLimit, limit=MAX_BODY_BYTES)
    return app
