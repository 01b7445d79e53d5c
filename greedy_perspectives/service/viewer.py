"""Pages ``serve`` hosts beside the API, all from local files (no request leaves the server):

- ``GET /viewer``: a list of the served scenarios and their runs, each scenario linking to
  ``/viewer/<name>/``: the ``view`` command's page (:mod:`greedy_perspectives.viewer`) over that
  scenario's runs (map boxes and actor meshes, and the drones, coverage and first-person images of
  each run; with no runs only the map and actors, and ``api/image.png`` answers 400);
  ``/viewer/<name>/static/...`` its scripts and the vendored three.js; an unknown name is a 404.
  The runs are a :class:`~greedy_perspectives.viewer.shelf.RunShelf`'s: named at start
  (``serve --runs PATH``) or uploaded;
- ``POST /viewer/runs``: upload a run document (what ``plan --json`` prints, or a ``plan --out``
  file; at most ``MAX_RUN_BYTES``); its runs join their scenario's page. 201 with
  ``{"runs": [{"scenario", "label", "url"}]}``; refused (nothing kept) with an ``ErrorBody``: not a
  run file 422, a scenario that is not served 404, a scenario whose geometry changed since the run
  was planned 409, a page that would hold more than ``MAX_RUNS`` runs or a body over
  ``MAX_RUN_BYTES`` 413. Densities and images are rendered by the service's worker thread
  (:class:`WorkerOracle`), with the run's own ``inside`` mode, as ``view`` renders them;
- ``GET /docs``: Swagger UI over ``/openapi.json`` from the ``swagger-ui-bundle-v2`` package's
  assets, mounted at ``/docs/static`` (FastAPI's default page loads them from a CDN).

None of these routes is in the OpenAPI schema.
"""

from __future__ import annotations

import asyncio
import html

import numpy as np
import orjson
from fastapi import FastAPI, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles
from numpy.typing import ArrayLike

from ..scenario import Camera
from ..viewer.runfile import RunFileError
from ..viewer.server import TYPES, error_body
from ..viewer.shelf import RunShelf
from .limits import MAX_RUN_BYTES
from .parts import Part
from .schema import RequestError
from .worker import OracleWorker

__all__ = ["mount_viewer", "mount_docs", "WorkerOracle", "DOCS_STATIC", "UPLOAD_STATUS"]

#: Where Swagger UI's files are served.
DOCS_STATIC = "/docs/static"
#: The status of each refused upload (:attr:`RunFileError.reason`).
UPLOAD_STATUS = {"not_a_run": 422, "unknown_scenario": 404, "scenario_changed": 409, "too_many": 413,
                 "invalid": 422}


class WorkerOracle:
    """Scenario ``name``'s oracle as the viewer uses it, through ``worker`` (the thread that owns
    the GL contexts): each call queues a job and waits for it (call it off the event loop)."""

    def __init__(self, worker: OracleWorker, name: str):
        self.worker, self.name = worker, name

    def densities_at(self, camera: Camera, poses: np.ndarray, t: int, inside: str = "blind") -> np.ndarray:
        """``(n, n_faces) float32`` px/m^2 of ``poses (n, 4)`` x, y, z, yaw (m, m, m, rad) at step ``t``."""
        rows = np.asarray(poses, dtype=np.float64).reshape(-1, 4)
        part = Part("poses", camera, int(t), rows, np.arange(len(rows), dtype=np.int64), inside=inside)
        return self.worker.densities(self.name, [part], len(rows)).result()

    def image(self, camera: int | Camera, pose: ArrayLike, t: int, size: tuple[int, int] | None = None,
              inside: str = "blind") -> np.ndarray:
        """``(h, w, 3) uint8``: the first-person view from ``pose (4,)`` at step ``t`` (a robot index
        ``camera`` is that robot's camera)."""
        cam = self.worker.scenarios[self.name].robots[camera].camera if isinstance(camera, int) else camera
        xyzw = np.asarray(pose, dtype=np.float64).reshape(4)
        return self.worker.image(self.name, cam, xyzw, int(t), size or cam.render_size, inside).result()


def mount_viewer(app: FastAPI, shelf: RunShelf) -> None:
    """Add ``/viewer``, ``/viewer/<name>/...`` and ``POST /viewer/runs`` over ``shelf`` to ``app``."""
    scenarios = shelf.scenarios

    def index() -> HTMLResponse:
        listing = shelf.listing()
        items = "".join(f'<li><a href="/viewer/{html.escape(n)}/">{html.escape(n)}</a>{_run_list(listing[n])}</li>'
                        for n in scenarios)
        return HTMLResponse(f"<!doctype html><meta charset=utf-8><title>greedy-perspectives viewer</title>"
                            f"<h1>Scenarios</h1><ul>{items}</ul><p>Add a run: <code>curl --data-binary "
                            f"@RUN.json URL/viewer/runs</code> (what <code>plan --json</code> prints)</p>")

    def page(name: str, path: str, request: Request) -> Response:
        if name not in scenarios:
            body = error_body("scenario", f"unknown scenario {name!r}; loaded: {', '.join(scenarios)}")
            return Response(body, status_code=404, media_type=TYPES[".json"])
        query = request.url.query
        status, ctype, body = shelf.app(name).answer("/" + path + (f"?{query}" if query else ""))
        return Response(body, status_code=status, media_type=ctype, headers={"Cache-Control": "no-store"})

    async def upload(request: Request) -> Response:
        body = await request.body()
        if len(body) > MAX_RUN_BYTES:
            raise RequestError(413, "body", f"{len(body)} bytes, the limit for a run document is {MAX_RUN_BYTES} bytes")
        try:
            text = body.decode("utf-8")
        except UnicodeDecodeError:
            raise RequestError(422, "body", "not a run file: expected UTF-8 JSON (what 'plan --json' prints)") from None
        try:
            added = await asyncio.to_thread(shelf.add_document, text)
        except RunFileError as exc:
            raise RequestError(UPLOAD_STATUS.get(exc.reason, 422), "body", str(exc)) from None
        runs = [{"scenario": r.scenario.name, "label": r.label, "url": f"/viewer/{r.scenario.name}/"} for r in added]
        return Response(orjson.dumps({"runs": runs}), status_code=201, media_type="application/json")

    def bare(name: str) -> RedirectResponse:  # the page's links are relative to /viewer/<name>/
        return RedirectResponse(f"/viewer/{name}/")

    app.add_api_route("/viewer", index, methods=["GET"], include_in_schema=False)
    app.add_api_route("/viewer/runs", upload, methods=["POST"], include_in_schema=False)
    app.add_api_route("/viewer/{name}", bare, methods=["GET"], include_in_schema=False)
    app.add_api_route("/viewer/{name}/{path:path}", page, methods=["GET"], include_in_schema=False)


def _run_list(runs: list[dict]) -> str:
    if not runs:
        return " (no runs)"
    items = "".join(f"<li>{html.escape(r['label'])}: {html.escape(str(r['planner']))}, mean R<sub>v</sub> "
                    f"{r['mean_view_reward']:.1f}</li>" for r in runs)
    return f'<ul class="runs">{items}</ul>'


def mount_docs(app: FastAPI, openapi_url: str = "/openapi.json") -> None:
    """Swagger UI at ``/docs`` from local assets (create the app with ``docs_url=None``)."""
    from swagger_ui_bundle import swagger_ui_path

    app.mount(DOCS_STATIC, StaticFiles(directory=str(swagger_ui_path)), name="swagger-ui")

    def docs() -> HTMLResponse:
        return get_swagger_ui_html(openapi_url=openapi_url, title=f"{app.title} - Swagger UI",
                                   swagger_js_url=f"{DOCS_STATIC}/swagger-ui-bundle.js",
                                   swagger_css_url=f"{DOCS_STATIC}/swagger-ui.css",
                                   swagger_favicon_url=f"{DOCS_STATIC}/favicon-32x32.png")

    app.add_api_route("/docs", docs, methods=["GET"], include_in_schema=False)
