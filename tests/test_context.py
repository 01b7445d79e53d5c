"""OpenGL context creation (greedy_perspectives/render/context.py: EGL, OSMesa, glfw), backend
selection, and the ``doctor`` and ``render`` commands. Contexts are created and released one at a
time. Tests that make a context are marked ``gl``; the error paths that make none are not."""

from __future__ import annotations

import ctypes.util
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
from greedy_perspectives.render.context import egl_device_count, egl_devices, parse_backend

APT = "libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri"


@pytest.fixture
def no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


#: OSMesa is an optional backend (Debian's libosmesa6; Mesa >= 25.1 no longer ships it): its tests
#: run where the library is installed (tools/system-deps.sh installs it where Debian has it) and
#: skip, saying so, where it is not.
HAS_OSMESA = ctypes.util.find_library("OSMesa") is not None
needs_osmesa = pytest.mark.skipif(not HAS_OSMESA, reason="libOSMesa is not installed (optional backend: "
                                  "apt-get install libosmesa6, or sh tools/system-deps.sh)")
OSMESA = pytest.param("osmesa", marks=needs_osmesa)


@pytest.fixture(autouse=True)
def isolated_env(monkeypatch, tmp_path):
    # the CLI's --gl / --cache-dir write os.environ; monkeypatch restores whatever changes here
    monkeypatch.delenv("GREEDY_PERSPECTIVES_GL", raising=False)
    monkeypatch.setenv("GREEDY_PERSPECTIVES_CACHE", str(tmp_path / "cache"))


@pytest.mark.gl
@pytest.mark.parametrize("backend", ["egl", OSMESA])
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
@needs_osmesa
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
    for backend in (("osmesa", "egl") if HAS_OSMESA else ("egl",)):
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
        b = create_context("osmesa" if HAS_OSMESA else "egl")  # any second context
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
    if HAS_OSMESA:
        assert re.search(r"^\s+osmesa\s+ok\s+llvmpipe", out, re.M)
    else:  # listed, with the reason it is unavailable
        assert re.search(r"^\s+osmesa\s+no\s+.*libOSMesa not found", out, re.M)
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


# ------------------------------------------------------------------------------------------------
# EGL device selection: --gl egl:N, $GREEDY_PERSPECTIVES_GL_DEVICE, doctor's device list
# ------------------------------------------------------------------------------------------------


@pytest.fixture
def no_device_env(monkeypatch):
    monkeypatch.delenv("GREEDY_PERSPECTIVES_GL_DEVICE", raising=False)


@pytest.mark.parametrize("text,expected", [
    ("egl", ("egl", None)), ("EGL:0", ("egl", 0)), (" egl:12 ", ("egl", 12)), ("auto", ("auto", None)),
    ("osmesa", ("osmesa", None)), ("glfw", ("glfw", None))])
def test_parse_backend_reads_an_egl_device_index(text, expected):
    assert parse_backend(text) == expected


@pytest.mark.parametrize("text", ["egl:", "egl:-1", "egl:x", "osmesa:0", "vulkan", "auto:1"])
def test_parse_backend_refuses_anything_else(text):
    with pytest.raises(ValueError, match="egl:N"):
        parse_backend(text)


def _device_counts(sc, backend):
    geo = SceneGeometry.from_scenario(sc)
    rng = np.random.default_rng(12)
    st = np.stack([rng.integers(8, 24, 120), rng.integers(0, 14, 120), rng.integers(0, 8, 120)], axis=1)
    poses = state_poses(sc.world, 8, st)
    with Renderer(geo, backend=backend) as r:
        return r.backend, r.counts(sc.robots[1].camera, poses, 3), r.info["renderer"]


@pytest.mark.gl
def test_egl_device_0_works_and_counts_as_the_default(no_device_env, split):
    devices = egl_devices()
    assert egl_device_count() == len(devices) >= 1
    assert devices[0].index == 0 and devices[0].works
    gl = create_context("egl:0")
    try:
        assert gl.backend == "egl" and gl.device == 0
        assert gl.renderer == devices[0].renderer
    finally:
        gl.release()
    backend, default, _ = _device_counts(split, None)
    backend0, dev0, _ = _device_counts(split, "egl:0")
    assert backend == backend0 == "egl"
    assert (default.sum(axis=1) > 0).sum() >= 20
    assert np.array_equal(default, dev0)


@pytest.mark.gl
def test_device_environment_variable_selects_the_device(monkeypatch):
    monkeypatch.setenv("GREEDY_PERSPECTIVES_GL_DEVICE", "0")
    gl = create_context()  # auto + a device: EGL on that device
    try:
        assert gl.backend == "egl" and gl.device == 0
    finally:
        gl.release()
    with pytest.raises(GLUnavailableError, match="selects an EGL device, but the backend is 'osmesa'"):
        create_context("osmesa")
    monkeypatch.setenv("GREEDY_PERSPECTIVES_GL_DEVICE", "zero")
    with pytest.raises(GLUnavailableError, match="GREEDY_PERSPECTIVES_GL_DEVICE='zero'"):
        create_context()


@pytest.mark.gl
def test_out_of_range_device_is_a_clear_error_naming_the_count(monkeypatch, no_device_env):
    n = egl_device_count()
    assert n is not None and n >= 1
    with pytest.raises(GLUnavailableError) as exc:
        create_context(f"egl:{n}")
    msg = str(exc.value)
    assert f"EGL device {n} requested (--gl egl:{n})" in msg
    assert f"EGL lists {n} device" in msg and "doctor" in msg
    assert "osmesa" not in msg  # no fall-back to another backend
    monkeypatch.setenv("GREEDY_PERSPECTIVES_GL_DEVICE", str(n + 3))
    with pytest.raises(GLUnavailableError, match=f"GREEDY_PERSPECTIVES_GL_DEVICE={n + 3}.*EGL lists {n} device"):
        create_context()
    # the command line: one error line, exit 2
    monkeypatch.delenv("GREEDY_PERSPECTIVES_GL_DEVICE")
    r = CliRunner().invoke(cli, ["--gl", f"egl:{n}", "render", "split", "--state", "15,5,0", "-o", "/dev/null"])
    assert r.exit_code == 2
    assert r.stderr.strip().startswith(f"error: EGL device {n} requested") and f"lists {n} device" in r.stderr


def test_bad_gl_option_is_a_usage_error():
    r = CliRunner().invoke(cli, ["--gl", "egl:x", "doctor"])
    assert r.exit_code == 2 and "Invalid value for '--gl'" in r.stderr and "egl:N" in r.stderr


@pytest.mark.gl
def test_doctor_lists_the_egl_devices(no_device_env):
    r = CliRunner().invoke(cli, ["doctor", "--seconds", "0.1"])
    assert r.exit_code == 0, r.output
    devices = egl_devices()
    assert f"EGL devices ({len(devices)};" in r.stdout
    for d in devices:
        assert re.search(rf"^\s+egl:{d.index}\s+ok\s+{re.escape(d.renderer)}", r.stdout, re.M), r.stdout
    r = CliRunner().invoke(cli, ["--gl", "egl:0", "doctor", "--seconds", "0.1"])
    assert r.exit_code == 0 and "selected: egl device 0: " in r.stdout


def _hardware_device():
    hardware = [d for d in egl_devices() if d.works and not d.software]
    if not hardware:
        found = ", ".join(f"egl:{d.index} {d.renderer}" for d in egl_devices()) or "none"
        pytest.skip(f"no hardware EGL device here (EGL lists: {found}); needs e.g. an NVIDIA GPU with "
                    "the container toolkit, see docs/docker.md")
    return hardware[0]


@pytest.mark.gl
def test_a_hardware_egl_device_renders_planning_counts_equal_to_its_reference(no_device_env, split):
    d = _hardware_device()
    sc = split
    st = np.array([[15, 5, 0], [12, 3, 2], [20, 8, 5]])
    poses = state_poses(sc.world, 8, st)
    with Renderer(SceneGeometry.from_scenario(sc), backend=f"egl:{d.index}") as r:
        assert r.info["renderer"] == d.renderer
        fast = r.counts(sc.robots[1].camera, poses, 2)
        ref = r.counts(sc.robots[1].camera, poses, 2, reference=True)
    assert np.array_equal(fast, ref) and fast.sum() > 0
