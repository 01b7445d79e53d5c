"""The viewer page in a real browser: Debian's Chromium driven by selenium through chromedriver
(tools/install-browser.sh installs both; nothing is downloaded). The page is served by a real
``greedy-perspectives view`` process on 127.0.0.1. Screenshots go to docs/figures/viewer_*.png
when they differ from the ones there by more than :data:`SCREENSHOT_NOISE` of their pixels
(:func:`keep_screenshot`), so a test run leaves the docs alone unless the viewer changed.

Skips (with the reason) only where no Chromium or chromedriver is installed."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from greedy_perspectives import scenario as scenario_mod
from greedy_perspectives.geometry import SceneGeometry

from .service_support import post, serve_process, stop
from .test_viewer import plan_into

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)
DRIVER = shutil.which("chromedriver")
#: Share of pixels two screenshots of the same page may differ in: the same viewer drew 62-227
#: of 1,059,800 pixels differently from run to run (0.006-0.021 %); a label, a legend swatch or
#: a layout change moves far more.
SCREENSHOT_NOISE = 0.0005


def keep_screenshot(browser, name: str) -> None:
    """Save the page as ``docs/figures/<name>`` unless the file there shows the same picture (no
    more than :data:`SCREENSHOT_NOISE` of its pixels differ and the size is the same)."""
    from PIL import Image

    FIGURES.mkdir(parents=True, exist_ok=True)
    path = FIGURES / name
    new = browser.get_screenshot_as_png()
    if path.exists():
        a = np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)
        b = np.asarray(Image.open(io.BytesIO(new)).convert("RGB"), dtype=np.int16)
        if a.shape == b.shape and (np.abs(a - b).max(axis=2) > 0).mean() <= SCREENSHOT_NOISE:
            return
    path.write_bytes(new)

pytestmark = pytest.mark.skipif(CHROMIUM is None or DRIVER is None,
                                reason="no Chromium/chromedriver installed (run tools/install-browser.sh)")


@pytest.fixture(scope="module")
def runs_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("runs")
    plan_into(d, "split", "sequential", 0)
    plan_into(d, "split", "formation", None)
    return d


@pytest.fixture(scope="module")
def viewer(runs_dir):
    """``(url, port)`` of a ``view`` process serving the two runs; stopped afterwards."""
    yield from view_process(runs_dir)


def view_process(folder: Path):
    """Start ``view FOLDER``, yield ``(url, port)``, then stop it (SIGTERM must end it cleanly)."""
    proc = subprocess.Popen([sys.executable, "-m", "greedy_perspectives", "view", str(folder)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    found: list[str] = []
    lines: list[str] = []

    def read() -> None:
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("viewer: http://"):
                found.append(line.split()[1])

    threading.Thread(target=read, daemon=True).start()
    deadline = time.monotonic() + 300
    while not found and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
    if not found:
        proc.kill()
        pytest.fail("view did not start: " + "".join(lines))
    url = found[0]
    yield url, int(url.rstrip("/").rsplit(":", 1)[1])
    proc.terminate()
    assert proc.wait(30) == 0  # SIGTERM stops it cleanly


def chromium():
    """A headless Chromium driven by selenium (the caller quits it)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1400,900",
              "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-background-networking",
              "--disable-component-update", "--no-first-run"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    drv = webdriver.Chrome(options=opts, service=Service(DRIVER))
    drv.set_page_load_timeout(120)
    return drv


@pytest.fixture(scope="module")
def browser(viewer):
    drv = chromium()
    drv.get(viewer[0])
    wait_for(drv, "return window.viewerState && window.viewerState.ready", 120)
    yield drv
    drv.quit()


def wait_for(drv, script: str, timeout: float = 30):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = drv.execute_script(script)
        if v:
            return v
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for: {script}; state: {drv.execute_script('return window.viewerState')}")


def state(drv) -> dict:
    return drv.execute_script("return window.viewerState")


def scene(viewer) -> dict:
    from urllib.request import urlopen

    with urlopen(viewer[0] + "api/scene.json") as r:
        return json.load(r)


def go_to(drv, t: int) -> None:
    """Move the slider to step t with the keyboard, as a user would."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    slider = drv.find_element(By.ID, "slider")
    slider.send_keys(Keys.HOME)
    for _ in range(t):
        slider.send_keys(Keys.ARROW_RIGHT)
    wait_for(drv, f"return window.viewerState.t === {t}")


def canvas_pixels(drv) -> np.ndarray:
    from PIL import Image
    from selenium.webdriver.common.by import By

    png = drv.find_element(By.ID, "scene3d").screenshot_as_png
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int32)


def near(pixels: np.ndarray, hex_color: str, tol: int = 10) -> int:
    rgb = np.array([int(hex_color[i:i + 2], 16) for i in (1, 3, 5)])
    return int((np.abs(pixels - rgb).max(axis=2) <= tol).sum())


def test_loads_without_console_errors_or_outside_requests(browser, viewer):
    severe = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert severe == []
    urls = []
    for e in browser.get_log("performance"):
        msg = json.loads(e["message"])["message"]
        if msg["method"] == "Network.requestWillBeSent":
            urls.append(msg["params"]["request"]["url"])
    base = f"http://127.0.0.1:{viewer[1]}/"
    assert any(u.endswith("/static/vendor/three/three.module.min.js") for u in urls), urls  # the log works
    assert any(u.endswith("/api/scene.json") for u in urls), urls
    outside = [u for u in urls if not (u.startswith(base) or u.startswith("data:"))]
    assert outside == []
    assert state(browser)["errors"] == []


def test_scene_holds_the_expected_objects(browser):
    sc = scenario_mod.load("split")
    s = state(browser)
    geo = SceneGeometry.from_scenario(sc)
    assert s["counts"] == {"mapBoxes": len(geo.cells), "actors": sc.n_actors,
                           "drones": sc.n_robots + sc.formation.robots_per_actor * sc.n_actors, "runs": 2}
    assert [a["name"] for a in s["actors"]] == [a.name for a in sc.actors]


def test_slider_puts_actors_and_drones_at_their_poses(browser, viewer):
    sc = scenario_mod.load("split")
    data = scene(viewer)
    for t in (0, 6, sc.horizon - 1):
        go_to(browser, t)
        s = state(browser)
        for a, actor in zip(s["actors"], sc.actors):
            x, y, th = actor.trajectory[t]
            np.testing.assert_allclose(a["position"], [x, y, 0.0], atol=1e-5)
            assert a["yaw"] == pytest.approx(th, abs=1e-6)
        for run_state, run in zip(s["runs"], data["runs"]):
            rec = json.loads(Path(run["source"]).read_text())
            for d, traj in zip(run_state["drones"], rec["trajectories"]):
                x, y, z, yaw = traj["poses"][t]
                np.testing.assert_allclose(d["position"], [x, y, z], atol=1e-5)
                assert d["yaw"] == pytest.approx(yaw, abs=1e-6)
        assert browser.find_element("id", "step").text.startswith(f"t = {t} / {sc.horizon - 1}")


def test_clicking_a_drone_shows_its_view_and_reward(browser, viewer):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    go_to(browser, 5)
    s = state(browser)
    drones = [(k, i, d["screen"]) for k, r in enumerate(s["runs"]) for i, d in enumerate(r["drones"])]
    pts = np.array([p for _, _, p in drones])
    gaps = [np.sort(np.hypot(*(pts - p).T))[1] for p in pts]  # distance to the nearest other drone
    k, i, (x, y) = drones[int(np.argmax(gaps))]  # the most isolated one: nothing else under the cursor
    canvas = browser.find_element(By.ID, "scene3d")
    rect = browser.execute_script("return arguments[0].getBoundingClientRect().toJSON()", canvas)
    ActionChains(browser).move_to_element_with_offset(
        canvas, int(round(x - rect["left"] - rect["width"] / 2)), int(round(y - rect["top"] - rect["height"] / 2))
    ).click().perform()
    wait_for(browser, "return window.viewerState.image.loaded")
    s = state(browser)
    assert s["selected"] == {"run": k, "robot": i}
    run = scene(viewer)["runs"][k]
    w, h = run["robots"][i]["camera"]["render_size"]
    assert (s["image"]["t"], s["image"]["width"], s["image"]["height"]) == (5, w, h)
    src = browser.find_element(By.ID, "drone-img").get_attribute("src")
    assert src.endswith(f"api/image.png?run={k}&robot={i}&t=5")
    info = browser.find_element(By.ID, "drone-info").text
    assert f"{run['robots'][i]['reward'][5]:.1f}" in info and f"{run['view_reward'][5]:.1f}" in info
    keep_screenshot(browser, "viewer_drone.png")
    go_to(browser, 6)  # the view follows the step
    wait_for(browser, "return window.viewerState.image.loaded && window.viewerState.image.t === 6")


def test_screenshot_is_not_blank_and_shows_the_actor_colours(browser):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    Select(browser.find_element("id", "mode")).select_by_value("actor")
    go_to(browser, 0)
    px = canvas_pixels(browser)
    assert px.std() > 10 and len(np.unique(px.reshape(-1, 3), axis=0)) > 100
    keep_screenshot(browser, "viewer_overview.png")
    boxes = browser.find_elements(By.CSS_SELECTOR, "input.run-visible")
    for b in boxes:  # hide the drones and frusta, which may stand above an actor
        b.click()
    wait_for(browser, "return window.viewerState.runs.every((r) => !r.visible)")
    px = canvas_pixels(browser)
    for a in state(browser)["actors"]:
        assert near(px, a["color"]) > 20, a  # the top faces show the exact actor colour
    for b in boxes:
        b.click()


def test_coverage_colouring_with_colour_bar(browser, viewer):
    from selenium.webdriver.support.ui import Select

    go_to(browser, 9)
    before = canvas_pixels(browser)
    Select(browser.find_element("id", "mode")).select_by_value("density")
    wait_for(browser, "return window.viewerState.mode === 'density'")
    s = state(browser)
    run = scene(viewer)["runs"][s["coverageRun"]]
    assert s["colorbar"]["max"] == pytest.approx(max(run["density"][-1]))
    assert "px/m²" in browser.find_element("id", "cb-units").text
    after = canvas_pixels(browser)
    assert browser.find_element("id", "colorbar-box").is_displayed()
    assert near(after, s["actors"][0]["color"]) < near(before, s["actors"][0]["color"])  # faces repainted
    keep_screenshot(browser, "viewer_coverage.png")
    Select(browser.find_element("id", "mode")).select_by_value("actor")


def test_runs_toggle_side_by_side_and_play(browser):
    from selenium.webdriver.common.by import By

    box = browser.find_element(By.CSS_SELECTOR, "input.run-visible[data-run='1']")
    box.click()
    wait_for(browser, "return !window.viewerState.runs[1].visible")
    box.click()
    browser.find_element(By.ID, "side-by-side").click()
    wait_for(browser, "return window.viewerState.sideBySide")
    go_to(browser, 4)
    keep_screenshot(browser, "viewer_side_by_side.png")
    browser.find_element(By.ID, "side-by-side").click()
    go_to(browser, 0)
    browser.find_element(By.ID, "play").click()
    wait_for(browser, "return window.viewerState.t >= 2", 30)
    assert state(browser)["playing"]
    browser.find_element(By.ID, "play").click()
    assert not state(browser)["playing"]
    assert [e for e in browser.get_log("browser") if e["level"] == "SEVERE"] == []


def test_side_by_side_viewports_carry_their_run_label_planner_and_reward(browser, viewer):
    from selenium.webdriver.common.by import By

    assert state(browser)["labels"] == []  # one viewport: no labels
    browser.find_element(By.ID, "side-by-side").click()
    wait_for(browser, "return window.viewerState.sideBySide && window.viewerState.labels.length === 2")
    go_to(browser, 7)
    wait_for(browser, "return window.viewerState.labels.every((l) => l.text.includes('R_v(7)'))")
    canvas = browser.execute_script("return document.getElementById('scene3d').getBoundingClientRect().toJSON()")
    labels = state(browser)["labels"]
    for i, (lab, run) in enumerate(zip(labels, scene(viewer)["runs"])):
        v = run["view_reward"]
        assert lab["run"] == i
        assert lab["text"] == (f"{run['label']} · {run['planner']} · R_v(7) = {v[7]:.1f} · "
                               f"Σ_t R_v = {sum(v):.1f}")
        assert lab["left"] == pytest.approx(canvas["left"] + i * canvas["width"] / 2, abs=1.5)  # over its viewport
        assert lab["width"] == pytest.approx(canvas["width"] / 2, abs=1.5)
    browser.find_element(By.CSS_SELECTOR, "input.run-visible[data-run='1']").click()  # one run shown: one viewport
    wait_for(browser, "return window.viewerState.labels.length === 0")
    browser.find_element(By.CSS_SELECTOR, "input.run-visible[data-run='1']").click()
    wait_for(browser, "return window.viewerState.labels.length === 2")
    browser.find_element(By.ID, "side-by-side").click()
    wait_for(browser, "return window.viewerState.labels.length === 0")


def projected(s: dict, pos, vp: tuple[float, float, float, float]) -> tuple[float, float]:
    """Client pixel of world point ``pos`` (m) in viewport ``vp`` = (left, top, width, height), client
    pixels, through the page's camera matrices (column-major, as three.js stores them)."""
    view = np.array(s["camera"]["view"]).reshape(4, 4).T
    proj = np.array(s["camera"]["projection"]).reshape(4, 4).T
    clip = proj @ view @ np.array([*pos, 1.0])
    x, y = clip[:2] / clip[3]
    return vp[0] + (x + 1) / 2 * vp[2], vp[1] + (1 - y) / 2 * vp[3]


def click_at(drv, x: float, y: float) -> None:
    """A real click at client pixel (x, y) of the canvas."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    canvas = drv.find_element(By.ID, "scene3d")
    rect = drv.execute_script("return arguments[0].getBoundingClientRect().toJSON()", canvas)
    ActionChains(drv).move_to_element_with_offset(
        canvas, int(round(x - rect["left"] - rect["width"] / 2)), int(round(y - rect["top"] - rect["height"] / 2))
    ).click().perform()


def test_side_by_side_click_picks_the_drone_of_the_viewport_under_the_pointer(browser, viewer):
    """Side by side, a click is matched in the viewport under the pointer, with that viewport's camera
    and that run's drones only (#14): one click in each half selects the drone drawn there."""
    from selenium.webdriver.common.by import By

    t = 3
    browser.find_element(By.ID, "side-by-side").click()
    go_to(browser, t)
    canvas = browser.execute_script("return document.getElementById('scene3d').getBoundingClientRect().toJSON()")
    half = canvas["width"] / 2
    wait_for(browser, "const p = window.viewerState.camera.projection;"
                      f"return Math.abs(p[5] / p[0] - {half / canvas['height']}) < 1e-4")  # drawn at the halves' aspect
    s = state(browser)
    data = scene(viewer)
    assert sorted(r["planner"] for r in data["runs"]) == ["formation", "sequential"]  # two different runs
    for k in (0, 1):  # the left viewport shows run 0, the right one run 1
        vp = (canvas["left"] + k * half, canvas["top"], half, canvas["height"])
        pts = np.array([projected(s, rb["poses"][t][:3], vp) for rb in data["runs"][k]["robots"]])
        np.testing.assert_allclose([d["screen"] for d in s["runs"][k]["drones"]], pts, atol=0.01)
        inside = (pts[:, 0] > vp[0] + 10) & (pts[:, 0] < vp[0] + half - 10) & (pts[:, 1] > vp[1] + 40) \
            & (pts[:, 1] < vp[1] + vp[3] - 10)  # clear of the edges and the label
        gaps = [np.sort(np.hypot(*(pts - p).T))[1] if ok else -1 for p, ok in zip(pts, inside)]
        i = int(np.argmax(gaps))  # the most isolated of its run's drones in its viewport
        assert gaps[i] > 0, pts
        click_at(browser, *pts[i])
        wait_for(browser, "const s = window.viewerState;"
                          f"return s.image.loaded && s.image.run === {k} && s.image.robot === {i} && s.image.t === {t}")
        assert state(browser)["selected"] == {"run": k, "robot": i}
        run, rb = data["runs"][k], data["runs"][k]["robots"][i]
        src = browser.find_element(By.ID, "drone-img").get_attribute("src")
        assert src.endswith(f"api/image.png?run={k}&robot={i}&t={t}")
        assert browser.find_element(By.ID, "drone-title").text == f"{rb['name']} of {run['label']}, t = {t}"
        info = browser.find_element(By.ID, "drone-info").text
        assert f"{rb['reward'][t]:.1f}" in info and f"{run['view_reward'][t]:.1f}" in info
    assert state(browser)["errors"] == []
    browser.find_element(By.ID, "side-by-side").click()
    wait_for(browser, "return !window.viewerState.sideBySide")


def test_serve_viewer_shows_an_uploaded_run(runs_dir, tmp_path):
    """``serve``'s /viewer: a run POSTed to /viewer/runs appears on its scenario's page, its drones
    in the page's state at the run's poses."""
    proc, url = serve_process(tmp_path / "cache", "split", "--port", "0")
    drv = None
    try:
        doc = json.dumps(json.loads((runs_dir / "split-formation.json").read_text()), sort_keys=True)
        status, body = post(int(url.rsplit(":", 1)[1]), "/viewer/runs", doc)
        assert status == 201, body
        assert body["runs"] == [{"scenario": "split", "label": "split-formation", "url": "/viewer/split/"}]
        drv = chromium()
        drv.get(url + "/viewer/split/")
        wait_for(drv, "return window.viewerState && window.viewerState.ready", 120)
        s = state(drv)
        rec = json.loads(doc)
        assert s["counts"]["runs"] == 1 and s["counts"]["drones"] == len(rec["trajectories"])
        assert [r["label"] for r in s["runs"]] == ["split-formation"]
        for d, traj in zip(s["runs"][0]["drones"], rec["trajectories"]):
            assert d["name"] == traj["name"]
            np.testing.assert_allclose(d["position"], traj["poses"][0][:3], atol=1e-5)
        assert s["errors"] == [] and [e for e in drv.get_log("browser") if e["level"] == "SEVERE"] == []
    finally:
        if drv is not None:
            drv.quit()
        proc.terminate()
        proc.wait(60)
        stop(proc)


def test_an_altitude_run_puts_each_drone_at_its_level_at_every_step(tmp_path):
    """A plan over altitude levels (Split with ``motion.altitudes: [3, 5, 7]``): the page draws each
    drone at its pose's z, step by step, so an altitude plan is seen as flown (issue 14: the run
    file carries what the page needs)."""
    from greedy_perspectives.runs.study_altitude import variant_scenario

    spec = variant_scenario("split", tmp_path / "scenario")
    rec = plan_into(tmp_path / "runs", str(spec), "sequential", 0)
    assert len({p[2] for tr in rec["trajectories"] for p in tr["poses"]}) > 1  # it changes level
    gen = view_process(tmp_path / "runs")
    url, _ = next(gen)
    drv = chromium()
    try:
        drv.get(url)
        wait_for(drv, "return window.viewerState && window.viewerState.ready", 120)
        horizon = len(rec["trajectories"][0]["poses"])
        for t in range(horizon):
            go_to(drv, t)
            (run,) = state(drv)["runs"]
            for d, traj in zip(run["drones"], rec["trajectories"], strict=True):
                np.testing.assert_allclose(d["position"], traj["poses"][t][:3], atol=1e-5)
        assert state(drv)["errors"] == [] and [e for e in drv.get_log("browser") if e["level"] == "SEVERE"] == []
    finally:
        drv.quit()
        next(gen, None)


def test_a_screenshot_replaces_the_docs_figure_only_when_the_picture_changed(tmp_path, monkeypatch):
    from PIL import Image

    monkeypatch.setattr(sys.modules[__name__], "FIGURES", tmp_path)

    class Page:  # what keep_screenshot uses of a browser
        def __init__(self, img: np.ndarray):
            buf = io.BytesIO()
            Image.fromarray(img).save(buf, format="PNG")
            self.png = buf.getvalue()

        def get_screenshot_as_png(self) -> bytes:
            return self.png

    base = np.full((100, 200, 3), 40, np.uint8)
    keep_screenshot(Page(base), "v.png")
    first = (tmp_path / "v.png").read_bytes()
    noisy = base.copy()
    noisy[0, :10] = 255  # 10 of 20,000 pixels: 0.05 %, within the noise
    keep_screenshot(Page(noisy), "v.png")
    assert (tmp_path / "v.png").read_bytes() == first
    changed = base.copy()
    changed[:10, :10] = 255  # 100 pixels: 0.5 %
    keep_screenshot(Page(changed), "v.png")
    assert (tmp_path / "v.png").read_bytes() == Page(changed).png
    keep_screenshot(Page(np.zeros((50, 200, 3), np.uint8)), "v.png")  # another size: replaced
    assert np.asarray(Image.open(tmp_path / "v.png")).shape == (50, 200, 3)
