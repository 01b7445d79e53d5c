"""Pages ``serve`` hosts beside the API, all from local files (no request leaves the server):

- ``GET /viewer``: a list of the served scenarios, each linking to ``/viewer/<name>/``: the
  ``view`` command's page (:mod:`greedy_perspectives.viewer`) over that scenario's scene, built
  on first request with :func:`~greedy_perspectives.viewer.scene.build_scene` (map boxes and actor
  meshes; no runs, so no drones and no first-person images: ``api/image.png`` answers 400);
  ``/viewer/<name>/static/...`` its scripts and the vendored three.js; an unknown name is a 404;
- ``GET /docs``: Swagger UI over ``/openapi.json`` from the ``swagger-ui-bundle-v2`` package's
  assets, mounted at ``/docs/static`` (FastAPI's default page loads them from a CDN).

None of these routes is in the OpenAPI schema.
"""

from __future__ import annotations

import functools
import html

from fastapi import FastAPI, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles

from ..scenario import Scenario
from ..viewer.scene import build_scene
from ..viewer.server import TYPES, ViewerApp, error_body

__all__ = ["mount_viewer", "mount_docs", "DOCS_STATIC"]

#: Where Swagger UI's files are served.
DOCS_STATIC = "/docs/static"


def mount_viewer(app: FastAPI, scenarios: dict[str, Scenario]) -> None:
    """Add ``/viewer`` and ``/viewer/<name>/...`` for ``scenarios`` to ``app``."""

    @functools.cache
    def viewer_of(name: str) -> ViewerApp:
        return ViewerApp([], build_scene([], None, scenario=scenarios[name]), None)

    def index() -> HTMLResponse:
        items = "".join(f'<li><a href="/viewer/{html.escape(n)}/">{html.escape(n)}</a></li>' for n in scenarios)
        return HTMLResponse(f"<!doctype html><meta charset=utf-8><title>greedy-perspectives viewer</title>"
                            f"<h1>Scenarios</h1><ul>{items}</ul>")

    def page(name: str, path: str, request: Request) -> Response:
        if name not in scenarios:
            body = error_body("scenario", f"unknown scenario {name!r}; loaded: {', '.join(scenarios)}")
            return Response(body, status_code=404, media_type=TYPES[".json"])
        query = request.url.query
        status, ctype, body = viewer_of(name).answer("/" + path + (f"?{query}" if query else ""))
        return Response(body, status_code=status, media_type=ctype, headers={"Cache-Control": "no-store"})

    def bare(name: str) -> RedirectResponse:  # the page's links are relative to /viewer/<name>/
        return RedirectResponse(f"/viewer/{name}/")

    app.add_api_route("/viewer", index, methods=["GET"], include_in_schema=False)
    app.add_api_route("/viewer/{name}", bare, methods=["GET"], include_in_schema=False)
    app.add_api_route("/viewer/{name}/{path:path}", page, methods=["GET"], include_in_schema=False)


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
