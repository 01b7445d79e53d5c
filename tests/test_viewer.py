"""The viewer without a browser: RUN loading and checks, the scene JSON, the server's routes, bad input
from the CLI (one line, exit 2) and the animation. Browser tests: tests/test_viewer_browser.py."""

from __future__ import annotations

import io
import json
import math
import shutil
import socket
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from greedy_perspectives import scenario as scenario_mod
from greedy_perspectives.cli import cli
from greedy_perspectives.geometry import SceneGeometry
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.runs import run_plan, run_record, write_run
from greedy_perspectives.viewer import load_runs
from greedy_perspectives.viewer.animate import ffmpeg_exe
from greedy_perspectives.viewer.scene import build_scene, frustum_corners, run_densities
from greedy_perspectives.viewer.server import ViewerApp


def plan_into(folder: Path, spec: str, planner: str = "sequential", start: int | None = 0) -> dict:
    """Plan ``spec`` and write the run into ``folder`` as ``plan --out`` does; returns the record."""
    sc = scenario_mod.load(spec)
    with RewardOracle(sc) as oracle:
        result, metrics = run_plan(sc, oracle, planner, start)
        rec = run_record(result, metrics, sc)
        write_run(folder, rec, result)
    return rec


@pytest.fixture(scope="module")
def runs_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("runs")
    plan_into(d, "split", "sequential", 0)
    plan_into(d, "split", "formation", None)
    return d


@pytest.fixture(scope="module")
def loaded(runs_dir):
    runs = load_runs([str(runs_dir)])
    oracle = RewardOracle(runs[0].scenario)
    yield runs, oracle, build_scene(runs, oracle)
    oracle.close()


def view(*args: str):
    return CliRunner().invoke(cli, ["view", *args], catch_exceptions=False)


def one_error_line(r, needle: str) -> str:
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.output
    assert "Traceback" not in r.output
    return lines[0]


# -- run files ----------------------------------------------------------------------------------


def test_run_record_carries_scenario_path_and_geometry_hash(runs_dir):
    rec = json.loads((runs_dir / "split-sequential-0.json").read_text())
    sc = scenario_mod.load("split")
    assert rec["geometry"] == SceneGeometry.from_scenario(sc).digest()
    assert Path(rec["scenario_path"]) == Path(sc.path)


def test_load_runs_from_file_folder_results_folder_and_json_lines(runs_dir, tmp_path):
    one = load_runs([str(runs_dir / "split-sequential-0.json")])
    assert [r.label for r in one] == ["split-sequential-0"]
    assert one[0].poses.shape == (4, 15, 4) and one[0].cameras[0].tilt == pytest.approx(1.2)
    both = load_runs([str(runs_dir)])
    assert [r.label for r in both] == ["split-formation", "split-sequential-0"]  # sorted file order
    results = tmp_path / "results"
    (results / "runs").mkdir(parents=True)
    shutil.copy(runs_dir / "split-sequential-0.json", results / "runs")
    (results / "summary.csv").write_text("not a run\n")
    assert [r.label for r in load_runs([str(results)])] == ["split-sequential-0"]
    lines = tmp_path / "plan.jsonl"  # what `plan --json > plan.jsonl` writes for two starts
    recs = [json.loads((runs_dir / f"{s}.json").read_text()) for s in ("split-sequential-0", "split-formation")]
    lines.write_text("".join(json.dumps(r) + "\n" for r in recs))
    assert [r.label for r in load_runs([str(lines)])] == ["plan#1", "plan#2"]
    # the same run twice gets two labels
    assert [r.label for r in load_runs([str(runs_dir / "split-formation.json")] * 2)] == [
        "split-formation", "split-formation (2)"]


def test_formation_run_uses_the_formation_camera(runs_dir):
    run = load_runs([str(runs_dir / "split-formation.json")])[0]
    f = scenario_mod.load("split").formation
    assert all(c == f.camera for c in run.cameras)


# -- scene --------------------------------------------------------------------------------------


def test_scene_counts_and_recomputed_view_reward(loaded):
    runs, oracle, scene = loaded
    sc = runs[0].scenario
    assert len(scene["world"]["cells"]) == int((sc.world.height_map > 0).sum())
    assert [a["name"] for a in scene["actors"]] == [a.name for a in sc.actors]
    assert [a["color"] for a in scene["actors"]] == ["#e64d40", "#338ce6"]  # render.palette.ACTOR_HEX
    for run, rs in zip(runs, scene["runs"]):
        assert len(rs["robots"]) == len(run.names)
        # the densities the page paints give back the reward the planner recorded
        np.testing.assert_allclose(rs["view_reward_recomputed"], run.view_reward, rtol=1e-5)
        d = run_densities(run, oracle).astype(np.float64)
        np.testing.assert_allclose(rs["density"][-1], d.sum(axis=(0, 1)), rtol=1e-6, atol=1e-3)
        np.testing.assert_allclose(rs["robots"][1]["reward"], np.sqrt(d[1]).sum(axis=1), rtol=1e-6, atol=1e-3)
        cov = np.array(rs["sqrt_reward"])
        assert (np.diff(cov, axis=0) >= -1e-9).all()  # accumulated: never decreases
        np.testing.assert_allclose(cov[-1].sum(), run.view_reward.sum(), rtol=1e-5)


def test_frustum_centre_lies_on_the_optical_axis():
    cam = scenario_mod.load("split").robots[0].camera
    pose = np.array([[3.0, 4.0, 5.0, 0.0], [3.0, 4.0, 5.0, math.pi / 2]])
    c = frustum_corners(cam, pose, 2.0).mean(axis=1)
    # yaw 0: the axis is (0, sin tilt, -cos tilt); yaw pi/2 turns +y into -x
    np.testing.assert_allclose(c[0], [3.0, 4.0 + 2.0 * math.sin(cam.tilt), 5.0 - 2.0 * math.cos(cam.tilt)], atol=1e-12)
    np.testing.assert_allclose(c[1], [3.0 - 2.0 * math.sin(cam.tilt), 4.0, 5.0 - 2.0 * math.cos(cam.tilt)], atol=1e-12)


# -- server routes ------------------------------------------------------------------------------


def test_routes_page_static_scene_and_images(loaded):
    from PIL import Image

    runs, oracle, scene = loaded
    app = ViewerApp(runs, scene, oracle)
    status, ctype, body = app.answer("/")
    assert status == 200 and ctype.startswith("text/html") and b"viewer.js" in body
    status, ctype, body = app.answer("/static/vendor/three/three.module.min.js")
    assert status == 200 and ctype.startswith("text/javascript") and b"Three.js Authors" in body[:200]
    assert app.answer("/static/../runfile.py")[0] == 404
    assert app.answer("/static/%2e%2e/server.py")[0] == 404
    assert json.loads(app.answer("/api/scene.json")[2])["scenario"] == "split"
    status, ctype, body = app.answer("/api/image.png?run=1&robot=2&t=7")
    assert status == 200 and ctype == "image/png"
    run = runs[1]
    expected = oracle.renderer.image(run.cameras[2], run.poses[2, 7], 7)
    np.testing.assert_array_equal(np.asarray(Image.open(io.BytesIO(body)).convert("RGB")), expected)
    for q, field in (("run=2&robot=0&t=0", "run"), ("run=0&robot=9&t=0", "robot"), ("run=0&robot=0&t=x", "t"),
                     ("run=0&robot=0", "t")):
        status, _, body = app.answer(f"/api/image.png?{q}")
        assert status == 400 and json.loads(body)["error"].startswith(f"{field}: expected an integer"), q
    assert app.answer("/nothing")[0] == 404


# -- bad input: one line, exit 2 ----------------------------------------------------------------


def test_not_a_run_file(tmp_path):
    p = tmp_path / "other.json"
    p.write_text(json.dumps({"hello": 1}))
    one_error_line(view(str(p)), "not a run file: expected a JSON object with scenario, planner")
    q = tmp_path / "notes.txt"
    q.write_text("just text\n")
    one_error_line(view(str(q)), "not a run file")
    one_error_line(view(str(tmp_path / "missing.json")), "no such file or folder")
    (tmp_path / "empty").mkdir()
    one_error_line(view(str(tmp_path / "empty")), "no run files in it or in its runs/")


def test_scenario_not_found_then_changed(scenario_copy, tmp_path):
    folder, data, write = scenario_copy("split")
    data["name"] = "mysplit"
    write()
    runs = tmp_path / "runs"
    plan_into(runs, str(folder))
    run_file = str(runs / "mysplit-sequential-0.json")
    assert load_runs([run_file])[0].scenario.name == "mysplit"
    data["actors"][0]["trajectory"][3][0] += 0.5  # the scenario changes after the run was planned
    write()
    line = one_error_line(view(run_file), "changed since the run was planned (geometry hash")
    assert "--scenario PATH" in line
    # --scenario names another scenario: checked the same way
    one_error_line(view(run_file, "--scenario", "merge"), "changed since the run was planned")
    shutil.rmtree(folder)
    line = one_error_line(view(run_file), "scenario 'mysplit' not found")
    assert "--scenario PATH" in line


def test_runs_of_two_scenarios_are_refused(runs_dir, tmp_path):
    plan_into(tmp_path, "corridor", "formation", None)
    one_error_line(view(str(runs_dir / "split-formation.json"), str(tmp_path / "corridor-formation.json")),
                   "runs of different scenarios")


def test_port_in_use(runs_dir):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        one_error_line(view(str(runs_dir / "split-formation.json"), "--port", str(port)),
                       f"cannot listen on 127.0.0.1:{port}: in use")


def test_export_needs_a_known_format(runs_dir, tmp_path):
    for name in ("a.avi", "a.webm", "a"):
        one_error_line(view(str(runs_dir / "split-formation.json"), "--export", str(tmp_path / name)),
                       "expected a .gif or .mp4 file name")
    if ffmpeg_exe() is None:
        one_error_line(view(str(runs_dir / "split-formation.json"), "--export", str(tmp_path / "a.mp4")),
                       "writing MP4 needs ffmpeg")
    assert list(tmp_path.iterdir()) == []  # nothing written


# -- animation ----------------------------------------------------------------------------------


def check_gif(path: Path, frames: int) -> None:
    """``path`` is a GIF of ``frames`` frames that move."""
    from PIL import Image

    im = Image.open(path)
    assert im.format == "GIF" and im.n_frames == frames
    im.seek(0)
    first = np.asarray(im.convert("RGB"))
    im.seek(frames // 2)
    assert not np.array_equal(first, np.asarray(im.convert("RGB")))  # the frames move


def mp4_info(path: Path) -> tuple[int, float]:
    """``(frames, seconds)`` of the first video stream of ``path``, decoded by ffmpeg (its progress
    line ``frame= N ... time=HH:MM:SS.ss``; ffprobe is not in imageio-ffmpeg)."""
    import re
    import subprocess

    exe = ffmpeg_exe()
    assert exe is not None
    out = subprocess.run([exe, "-hide_banner", "-i", str(path), "-map", "0:v:0", "-f", "null", "-"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    frames = [int(m) for m in re.findall(r"frame=\s*(\d+)", out.stderr)]
    h, m, sec = re.findall(r"time=(\d+):(\d+):([\d.]+)", out.stderr)[-1]
    return frames[-1], 3600 * int(h) + 60 * int(m) + float(sec)


def check_mp4(path: Path, frames: int, fps: float) -> None:
    """``path`` is an MP4 (ISO base media: an ``ftyp`` box first, brand ``isom``/``mp4x``) holding
    ``frames`` H.264 frames lasting ``frames / fps`` s."""
    head = path.read_bytes()[:12]
    assert head[4:8] == b"ftyp" and head[8:11] in (b"iso", b"mp4", b"avc"), head
    n, seconds = mp4_info(path)
    assert n == frames and seconds == pytest.approx(frames / fps, abs=0.5 / fps)


def test_plan_out_animate_writes_one_frame_per_step(tmp_path):

    out = tmp_path / "out"
    r = CliRunner().invoke(cli, ["plan", "corridor", "--planner", "formation", "--out", str(out), "--animate"],
                           catch_exceptions=False)
    assert r.exit_code == 0, r.output
    anim = sorted(out.glob("corridor-formation.*"))
    suffixes = {p.suffix for p in anim}
    assert suffixes == {".json", ".csv", ".png", ".mp4" if ffmpeg_exe() else ".gif"}
    horizon = scenario_mod.load("corridor").horizon
    if ".gif" in suffixes:
        check_gif(out / "corridor-formation.gif", horizon)
    else:
        check_mp4(out / "corridor-formation.mp4", horizon, fps=4.0)
    r = CliRunner().invoke(cli, ["plan", "corridor", "--animate"])
    assert r.exit_code == 2 and "--animate needs --out DIR" in r.output


@pytest.mark.slow
def test_view_export_writes_a_gif_of_every_step(runs_dir, tmp_path):
    path = tmp_path / "split-formation.gif"
    r = view(str(runs_dir / "split-formation.json"), "--export", str(path))
    assert r.exit_code == 0, r.output
    check_gif(path, scenario_mod.load("split").horizon)


@pytest.mark.slow
@pytest.mark.skipif(ffmpeg_exe() is None, reason="no ffmpeg: neither on the PATH nor the imageio-ffmpeg package "
                                                  "(pip install 'greedy-perspectives[mp4]')")
def test_view_export_writes_a_valid_mp4_of_every_step(runs_dir, tmp_path):
    path = tmp_path / "split-formation.mp4"
    r = view(str(runs_dir / "split-formation.json"), "--export", str(path), "--fps", "5")
    assert r.exit_code == 0, r.output
    check_mp4(path, scenario_mod.load("split").horizon, fps=5.0)


# -- the committed screenshots ------------------------------------------------------------------


def test_committed_viewer_screenshots_show_the_current_actor_colours():
    """docs/figures/viewer_*.png (written by tests/test_viewer_browser.py) hold every actor colour of
    the palette (the page's actor legend and actor tops): a palette change without new screenshots
    fails here, no browser needed."""
    from PIL import Image

    from greedy_perspectives.render.palette import actor_hex

    shots = sorted((Path(__file__).resolve().parents[1] / "docs" / "figures").glob("viewer_*.png"))
    assert len(shots) >= 4, shots
    n_actors = scenario_mod.load("split").n_actors  # the screenshots show Split
    for shot in shots:
        px = np.asarray(Image.open(shot).convert("RGB")).astype(np.int32)
        for a in range(n_actors):
            rgb = np.array([int(actor_hex(a)[i:i + 2], 16) for i in (1, 3, 5)])
            close = int((np.abs(px - rgb).max(axis=2) <= 2).sum())
            assert close >= 60, f"{shot.name}: {close} pixels within 2 of actor {a}'s {actor_hex(a)}: regenerate it " \
                                f"(pytest tests/test_viewer_browser.py)"
