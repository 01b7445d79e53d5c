"""``serve``'s local pages (greedy_perspectives/service/viewer.py): the viewer at /viewer over the
served scenarios' scenes, and Swagger UI at /docs from the package's own assets, on a real server."""

from __future__ import annotations

import json
import re
import urllib.error
import urllib.request

import pytest
from swagger_ui_bundle import swagger_ui_path

from greedy_perspectives.geometry import SceneGeometry
from greedy_perspectives.render.palette import actor_hex
from greedy_perspectives.viewer.server import static_dir

from .service_support import thread_server


def _get(url: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=30) as r:
            return r.status, r.headers["Content-Type"], r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers["Content-Type"], exc.read()


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with thread_server(["split"], tmp_path_factory.mktemp("cache")) as s:
        yield s


def test_viewer_serves_the_page_and_the_scene_of_each_served_scenario(server):
    status, ctype, body = _get(server.url + "/viewer")
    assert status == 200 and ctype.startswith("text/html") and b'href="/viewer/split/"' in body
    status, _, page = _get(server.url + "/viewer/split/")
    assert status == 200 and page == (static_dir() / "index.html").read_bytes()
    three = static_dir() / "vendor" / "three" / "three.module.min.js"
    assert _get(server.url + "/viewer/split/static/vendor/three/three.module.min.js")[2] == three.read_bytes()
    status, ctype, body = _get(server.url + "/viewer/split/api/scene.json")
    scene = json.loads(body)
    sc = server.scenarios["split"]
    assert status == 200 and ctype == "application/json"
    assert scene["scenario"] == "split" and scene["runs"] == []
    assert scene["world"]["geometry"] == SceneGeometry.from_scenario(sc).digest()
    assert len(scene["world"]["cells"]) == int((sc.world.height_map > 0).sum())
    assert [a["color"] for a in scene["actors"]] == [actor_hex(a) for a in range(sc.n_actors)]


def test_viewer_bad_paths_are_4xx_with_the_field_named(server):
    status, _, body = _get(server.url + "/viewer/nowhere/")
    assert status == 404 and "unknown scenario 'nowhere'" in json.loads(body)["error"]
    status, _, body = _get(server.url + "/viewer/split/static/../../../pyproject.toml")
    assert status == 404
    status, _, body = _get(server.url + "/viewer/split/api/image.png?run=0&robot=0&t=0")
    assert status == 400 and json.loads(body)["error"].startswith("run: expected an integer")
    assert "/viewer" not in json.dumps(json.loads(_get(server.url + "/openapi.json")[2])["paths"])


def test_docs_is_swagger_ui_from_local_assets_only(server):
    status, ctype, body = _get(server.url + "/docs")
    assert status == 200 and ctype.startswith("text/html")
    text = body.decode()
    urls = re.findall(r"""(?:src|href|url)\s*[:=]\s*['"]([^'"]+)['"]""", text)
    assert urls and all(u.startswith("/") for u in urls), urls  # nothing from another host
    assert "'/openapi.json'" in text or '"/openapi.json"' in text
    for name in ("swagger-ui-bundle.js", "swagger-ui.css"):
        assert f"/docs/static/{name}" in text
        status, _, asset = _get(server.url + f"/docs/static/{name}")
        assert status == 200 and asset == (swagger_ui_path / name).read_bytes()
    assert _get(server.url + "/redoc")[0] == 404  # FastAPI's ReDoc page loads from a CDN: not served
