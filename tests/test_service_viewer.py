"""``serve``'s local pages (greedy_perspectives/service/viewer.py): the viewer at /viewer over the
served scenarios' scenes and runs (named with ``--runs`` or uploaded to ``POST /viewer/runs``), and
Swagger UI at /docs from the package's own assets, on a real server."""

from __future__ import annotations

import io
import json
import re
import urllib.error
import urllib.request

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image
from swagger_ui_bundle import swagger_ui_path

from greedy_perspectives.cli import cli
from greedy_perspectives.geometry import SceneGeometry
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.render.palette import actor_hex
from greedy_perspectives.service.limits import MAX_RUN_BYTES
from greedy_perspectives.viewer import load_runs
from greedy_perspectives.viewer import shelf as shelf_mod
from greedy_perspectives.viewer.scene import build_scene
from greedy_perspectives.viewer.server import static_dir

from .service_support import post, thread_server
from .test_viewer import plan_into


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


# -- runs in serve's viewer: named at start (serve --runs) and uploaded (POST /viewer/runs) ---------


@pytest.fixture(scope="module")
def runs_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("runs")
    plan_into(d, "split", "sequential", 0)
    plan_into(d, "split", "formation", None)
    return d


@pytest.fixture(scope="module")
def served(runs_dir, tmp_path_factory):
    """``serve split --runs RUNS_DIR`` from a thread."""
    with thread_server(["split"], tmp_path_factory.mktemp("cache-runs"), runs=(str(runs_dir),)) as s:
        yield s


@pytest.fixture(scope="module")
def in_process(runs_dir):
    """What ``view RUNS_DIR`` draws: its runs, oracle and scene."""
    runs = load_runs([str(runs_dir)])
    with RewardOracle(runs[0].scenario) as oracle:
        yield runs, oracle, json.loads(json.dumps(build_scene(runs, oracle)))


def _scene(server) -> dict:
    status, _, body = _get(server.url + "/viewer/split/api/scene.json")
    assert status == 200
    return json.loads(body)


def test_named_runs_are_listed_and_drawn_as_view_draws_them(served, in_process):
    runs, oracle, ref = in_process
    status, _, body = _get(served.url + "/viewer")
    page = body.decode()
    assert status == 200 and 'href="/viewer/split/"' in page
    for r in runs:
        assert f"{r.label}: {r.record['planner']}, mean R<sub>v</sub> {r.view_reward.mean():.1f}" in page
    scene = _scene(served)
    assert [r["label"] for r in scene["runs"]] == ["split-formation", "split-sequential-0"]
    assert scene["runs"] == ref["runs"]  # poses, frusta, densities, rewards: as view computes them
    run = runs[1]
    status, ctype, png = _get(served.url + "/viewer/split/api/image.png?run=1&robot=2&t=3")
    assert status == 200 and ctype == "image/png"
    want = oracle.image(run.cameras[2], run.poses[2, 3], 3, inside=run.inside)
    np.testing.assert_array_equal(np.asarray(Image.open(io.BytesIO(png)).convert("RGB")), want)


def test_an_uploaded_run_joins_its_scenarios_page(served):
    r = CliRunner().invoke(cli, ["plan", "split", "--planner", "formation", "--json"], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    doc = r.output.strip().splitlines()[-1]  # what plan --json prints: one object per line
    before = _scene(served)["runs"]
    status, body = post(served.port, "/viewer/runs", doc)
    assert status == 201, body
    label = "split-formation (2)"  # the named split-formation keeps its label
    assert body == {"runs": [{"scenario": "split", "label": label, "url": "/viewer/split/"}]}
    after = _scene(served)["runs"]
    assert after[:len(before)] == before and [x["label"] for x in after[len(before):]] == [label]
    rec = json.loads(doc)
    assert [rb["poses"] for rb in after[-1]["robots"]] == [
        np.round(t["poses"], 6).tolist() for t in rec["trajectories"]]
    assert after[-1]["view_reward"] == np.round(rec["view_reward"], 4).tolist()
    assert f"{label}: formation" in _get(served.url + "/viewer")[2].decode()


def test_uploads_that_are_not_runs_of_a_served_scenario_are_refused(served, runs_dir, monkeypatch):
    good = json.loads((runs_dir / "split-sequential-0.json").read_text())
    n = len(_scene(served)["runs"])
    cases = [
        (b"{}", 422, "not a run file: expected a JSON object with scenario, planner"),
        (b"hello", 422, "not a run file"),
        (b"\xff\xfe\x00", 422, "not a run file: expected UTF-8 JSON"),
        (b"", 422, "not a run file"),
        (json.dumps(dict(good, scenario="large")), 404, "scenario 'large' is not served (served: split)"),
        (json.dumps(dict(good, geometry="0" * 64)), 409, "changed since the run was planned (geometry hash"),
        (json.dumps(dict(good, trajectories=good["trajectories"][:1] * 40)), 422, "more robots than scenario"),
        (b" " * (MAX_RUN_BYTES + 1), 413, f"the limit for a run document is {MAX_RUN_BYTES} bytes"),
    ]
    for body, want, needle in cases:
        status, err = post(served.port, "/viewer/runs", body)
        assert (status, err["field"]) == (want, "body") and needle in err["message"], (body[:60], status, err)
        assert "\n" not in err["message"]
    monkeypatch.setattr(shelf_mod, "MAX_RUNS", n)  # the page is full
    status, err = post(served.port, "/viewer/runs", json.dumps(good))
    assert status == 413 and f"shows at most {n} on one page" in err["message"]
    assert len(_scene(served)["runs"]) == n  # nothing refused was kept


def test_serve_runs_that_are_not_run_files_fail_before_serving(tmp_path):
    bad = tmp_path / "notes.json"
    bad.write_text('{"hello": 1}')
    for path, needle in ((bad, "not a run file"), (tmp_path / "gone", "no such file or folder")):
        r = CliRunner().invoke(cli, ["serve", "split", "--port", "0", "--runs", str(path)], catch_exceptions=False)
        lines = [ln for ln in r.output.splitlines() if ln.strip()]
        assert r.exit_code == 2 and len(lines) == 1 and needle in lines[0], r.output


def test_first_person_views_follow_the_runs_inside_mode(served, runs_dir, in_process):
    """A camera inside an obstacle sees nothing under the paper's rule (``blind``) and the plain
    render under the authors' code (``near-clip``), in serve's viewer as in ``view``."""
    oracle = in_process[1]
    rec = json.loads((runs_dir / "split-sequential-0.json").read_text())
    inside = [8.5, 10.5, 3.0, 0.0]  # inside the 7 m map box of cell (8, 10)
    rec["trajectories"][0]["poses"] = [inside] * len(rec["view_reward"])
    cam = served.scenarios["split"].robots[0].camera
    for compat, mode in (("paper", "blind"), ("authors-code", "near-clip")):
        status, body = post(served.port, "/viewer/runs", json.dumps(dict(rec, compat=compat)))
        assert status == 201, body
        k = [r["label"] for r in _scene(served)["runs"]].index(body["runs"][0]["label"])
        status, _, png = _get(served.url + f"/viewer/split/api/image.png?run={k}&robot=0&t=3")
        img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
        want = oracle.image(cam, np.array(inside), 3, inside=mode)
        np.testing.assert_array_equal(img, want)
        assert img.any() == (mode == "near-clip"), mode
