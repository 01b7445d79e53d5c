"""OpenGL context creation (greedy_perspectives/render/context.py: EGL, OSMesa, glfw), backend
selection, and the ``doctor`` and ``render`` commands. Contexts are created and released one at a
time. Tests that make a context are marked ``gl``; the error paths that make none are not."""

from __future__ import annotations

import re
import struct

import numpy as np
import pytest
from click.testing import CliRunner

from greedy_perspectives.camera import state_poses
from greedy_perspectives.cli import cli
from greedy_perspectives.errors import GLUnavailableError
from greedy_perspectives.geometry import SceneGeometry
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.render import Renderer, create_context

APT = "libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri"


@pytest.fixture
def no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


@pytest.fixture(autouse=True)
def isolated_env(monkeypatch, tmp_path):
    # the CLI's --gl / --cache-dir write os.environ; monkeypatch restores whatever changes here
    monkeypatch.delenv("GREEDY_PERSPECTIVES_GL", raising=False)
    monkeypatch.setenv("GREEDY_PERSPECTIVES_CACHE", str(tmp_path / "cache"))


@pytest.mark.gl
@pytest.mark.parametrize("backend", ["egl", "osmesa"])
def test_backend_creates_a_working_llvmpipe_context(backend):
    gl = create_context(backend)
    try:
        assert gl.backend == backend
        assert "llvmpipe" in gl.renderer
        assert gl.ctx.version_code >= 330
        # it really draws: clear a small framebuffer and read the colour back
        fbo = gl.ctx.simple_framebuffer((4, 4))
        fbo.use()
        fbo.clear(1.0, 0.0, 0.0, 1.0)
        px = np.frombuffer(fbo.read(components=3), dtype=np.uint8).reshape(-1, 3)
        assert (px == [255, 0, 0]).all()
        fbo.release()
    finally:
        gl.release()


@pytest.mark.gl
def test_osmesa_renderer_counts_equal_egl_renderer_counts(split):
    sc = split
    geo = SceneGeometry.from_scenario(sc)
    cam = sc.robots[1].camera
    rng = np.random.default_rng(4)
    st = np.stack([rng.integers(8, 24, 150), rng.integers(0, 14, 150), rng.integers(0, 8, 150)], axis=1)
    poses = state_poses(sc.world, 8, st)
    results = {}
    for backend in ("egl", "osmesa"):
        with Renderer(geo, backend=backend) as r:
            assert r.backend == backend
            results[backend] = (r.counts(cam, poses, 2), r.counts(cam, poses[:40], 2, reference=True))
    egl, osm = results["egl"], results["osmesa"]
    assert (egl[0].sum(axis=1) > 0).sum() >= 20
    assert np.array_equal(egl[0], osm[0])
    assert np.array_equal(osm[1], osm[0][:40])


def test_unknown_backend_raises_naming_the_choices():
    with pytest.raises(GLUnavailableError) as exc:
        create_context("vulkan")
    msg = str(exc.value)
    assert "'vulkan'" in msg
    for choice in ("auto", "egl", "osmesa", "glfw"):
        assert choice in msg


def test_glfw_without_display_lists_the_attempt_and_the_packages(no_display):
    with pytest.raises(GLUnavailableError) as exc:
        create_context("glfw")
    msg = str(exc.value)
    assert "tried glfw:" in msg and "no display" in msg
    assert "egl:" not in msg and "osmesa:" not in msg  # only the requested backend was tried
    assert APT in msg
    assert "\n" not in msg  # one line


@pytest.mark.gl
def test_environment_variable_selects_the_backend(monkeypatch, no_display, split):
    sc = split
    geo = SceneGeometry.from_scenario(sc)
    for backend in ("osmesa", "egl"):
        monkeypatch.setenv("GREEDY_PERSPECTIVES_GL", backend)
        gl = create_context()
        assert gl.backend == backend
        gl.release()
        with Renderer(geo) as r:
            assert r.backend == backend
    monkeypatch.setenv("GREEDY_PERSPECTIVES_GL", "GLFW ")  # case and spaces are forgiven
    with pytest.raises(GLUnavailableError, match="tried glfw: .*no display"):
        create_context()  # auto would have found EGL: the variable chose glfw
    gl = create_context("egl")  # an explicit argument wins over the variable
    assert gl.backend == "egl"
    gl.release()
    monkeypatch.setenv("GREEDY_PERSPECTIVES_GL", "vulkan")
    with pytest.raises(GLUnavailableError, match="GREEDY_PERSPECTIVES_GL"):
        create_context()


@pytest.mark.gl
def test_auto_picks_egl_first():
    gl = create_context("auto")
    try:
        assert gl.backend == "egl"
    finally:
        gl.release()


@pytest.mark.gl
def test_driver_strings_are_read_while_the_new_context_is_current(split):
    # moderngl caches ctx.info on first read and reads it from whatever context is current: read
    # later, with no context current (another was made, then released), it would be empty
    a = create_context("egl")
    try:
        b = create_context("osmesa")
        b.release()
        assert "llvmpipe" in a.renderer and "Mesa" in a.version
    finally:
        a.release()
    # the renderer's info after a full-frame count, which leaves no context current
    sc = split
    with Renderer(SceneGeometry.from_scenario(sc)) as r:
        r.counts(sc.robots[1].camera, state_poses(sc.world, 8, np.array([[15, 5, 0]])), 2, reference=True)
        assert "llvmpipe" in r.info["renderer"] and "Mesa" in r.info["version"]


# ------------------------------------------------------------------------------------------------
# the command line
# ------------------------------------------------------------------------------------------------


@pytest.mark.gl
def test_doctor_lists_backends_and_passes_its_self_test():
    r = CliRunner().invoke(cli, ["doctor", "--seconds", "0.2"])
    assert r.exit_code == 0, r.output
    out = r.stdout
    assert re.search(r"^\s+egl\s+ok\s+llvmpipe", out, re.M)
    assert re.search(r"^\s+osmesa\s+ok\s+llvmpipe", out, re.M)
    assert re.search(r"^\s+glfw\s+", out, re.M)
    line = [ln for ln in out.splitlines() if ln.startswith("self-test:")]
    assert len(line) == 1 and line[0].endswith(": ok"), line


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    length, tag = struct.unpack(">I4s", data[8:16])
    assert tag == b"IHDR" and length == 13
    width, height, depth, colour = struct.unpack(">IIBB", data[16:26])
    assert depth == 8 and colour == 2  # 8-bit RGB
    return width, height


@pytest.mark.gl
def test_render_writes_png_and_prints_the_per_face_densities(tmp_path, split):
    out = tmp_path / "v.png"
    r = CliRunner().invoke(cli, ["render", "split", "--robot", "1", "--t", "2", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert _png_size(out.read_bytes()) == (400, 300)
    assert f"wrote {out}" in r.stdout
    printed = {m.group(1): float(m.group(3)) for m in
               re.finditer(r"^\s+(actor\d/\S+)\s+([\d.]+)\s+([\d.]+)$", r.stdout, re.M)}
    # the same densities from the API: robot 1's start state of configuration 0, at t = 2
    sc = split
    st = sc.start_states(0)[1]
    with RewardOracle(sc, cache_dir=False) as o:
        d = o.densities(1, np.array([[*st, 2]]))[0]
        names = o.geometry.face_names
    expected = {names[i]: float(d[i]) for i in np.flatnonzero(d > 0)}
    assert expected and printed.keys() == expected.keys()
    for k, v in expected.items():
        assert printed[k] == pytest.approx(v, abs=0.051)
    assert f"{len(expected)} of 24 faces seen" in r.stdout


@pytest.mark.gl
def test_render_scale_option_sets_the_png_size(tmp_path):
    out = tmp_path / "half.png"
    r = CliRunner().invoke(cli, ["render", "split", "--state", "15,5,0", "--scale", "0.5", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert _png_size(out.read_bytes()) == (200, 150)


@pytest.mark.gl  # the checks may run after the oracle is made (not promised either way)
@pytest.mark.parametrize("args,mentions", [
    (["--robot", "4"], "robot must be in 0..3"),
    (["--robot", "-1"], "robot must be in 0..3"),
    (["--t", "15"], "t must be in 0..14"),
    (["--state", "1,2"], "x,y,heading"),
    (["--state", "a,b,c"], "x,y,heading"),
    (["--state", "1.5,2,3"], "integers"),
    (["--state", "40,2,3"], "x in 0..29"),
    (["--pose", "1,2,nan,0"], "x,y,z,yaw"),
], ids=["robot high", "robot negative", "t high", "state short", "state letters", "state float",
        "state off map", "pose nan"])
def test_render_bad_input_exits_2_with_one_error_line_and_no_traceback(tmp_path, args, mentions):
    r = CliRunner().invoke(cli, ["render", "split", *args, "-o", str(tmp_path / "v.png")])
    assert r.exit_code == 2, r.output
    assert isinstance(r.exception, SystemExit)
    assert "Traceback" not in r.output
    errors = [ln for ln in r.stderr.splitlines() if "rror:" in ln]
    assert len(errors) == 1 and mentions in errors[0], r.stderr
    assert not (tmp_path / "v.png").exists()


def test_render_unknown_scenario_is_a_one_line_error():
    r = CliRunner().invoke(cli, ["render", "spilt"])
    assert r.exit_code == 2
    assert r.stderr.strip() == "error: spilt: no such file or shipped scenario (did you mean 'split'?)"
