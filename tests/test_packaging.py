"""The wheel, the sdist and the Docker recipe, with real tools: ``python -m build`` on a copy of
the source tree, ``docker/install.sh python`` (the image's Python install step) into a fresh
virtual environment in a temporary folder outside the checkout, and the installed console script
run there: ``doctor``, ``plan``, ``sweep`` (with the environment the Dockerfile sets).

Dependencies resolve through pip as configured on the machine (its cache and index), so the first
run on a new machine downloads them once. About 35 s in all on 2 cores, 20 s of it pip.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCKERFILE = ROOT / "docker" / "Dockerfile"
INSTALL_SH = ROOT / "docker" / "install.sh"
PAPER_SCENARIOS = ["corridor", "forest", "large", "merge", "split"]
SHADER_SUFFIXES = {".glsl", ".vert", ".geom", ".frag", ".comp"}
_SKIP = shutil.ignore_patterns(".venv", ".git", "dist", "build", "*.egg-info", "__pycache__", ".pytest_cache",
                               ".hypothesis", "results", "*.pyc", ".*.part")


def _clean_env(**extra: str) -> dict[str, str]:
    """The environment minus anything pointing at the checkout or its venv."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME") and not k.startswith("GREEDY_PERSPECTIVES_")}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if p and not p.startswith(str(ROOT)))
    env.update(extra)
    return env


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 1200) -> subprocess.CompletedProcess:
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{shlex.join(map(str, cmd))} exited {r.returncode}\n{r.stdout}\n{r.stderr}"
    return r


def _shipped_data_files() -> set[str]:
    """Every shader and paper-scenario file of the checkout, as package paths."""
    files = {f"greedy_perspectives/shaders/{p.name}" for p in (ROOT / "shaders").iterdir()
             if p.suffix in SHADER_SUFFIXES}
    for name in PAPER_SCENARIOS:
        files |= {f"greedy_perspectives/scenarios/{name}/{p.name}" for p in (ROOT / "scenarios" / name).iterdir()
                  if p.is_file()}
    return files


def dockerfile_args_and_env() -> tuple[dict[str, str], dict[str, str]]:
    """The Dockerfile's ``ARG`` defaults and ``ENV`` settings (``KEY=VALUE`` forms)."""
    text = DOCKERFILE.read_text().replace("\\\n", " ")
    args, env = {}, {}
    for line in text.splitlines():
        words = shlex.split(line, comments=True)
        if not words:
            continue
        if words[0].upper() == "ARG" and "=" in words[1]:
            k, v = words[1].split("=", 1)
            args[k] = v
        elif words[0].upper() == "ENV":
            for w in words[1:]:
                k, v = w.split("=", 1)
                env[k] = v
    return args, env


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> dict[str, Path]:
    """``python -m build`` (sdist, then the wheel built from that sdist) on a copy of the checkout."""
    base = tmp_path_factory.mktemp("dist")
    src = base / "src"
    shutil.copytree(ROOT, src, ignore=_SKIP)
    out = base / "out"
    r = _run([sys.executable, "-m", "build", "--outdir", str(out), str(src)], cwd=base, env=_clean_env())
    wheels, sdists = list(out.glob("*.whl")), list(out.glob("*.tar.gz"))
    assert len(wheels) == 1 and len(sdists) == 1, list(out.iterdir())
    (base / "build.log").write_text(r.stdout + r.stderr)
    return {"wheel": wheels[0], "sdist": sdists[0], "log": base / "build.log"}


def test_the_build_gives_no_licence_or_package_warning_and_ships_the_licence_and_examples(dist):
    log = dist["log"].read_text()
    assert "deprecated" not in log and "absent from the `packages`" not in log, log[-3000:]
    meta = zipfile.ZipFile(dist["wheel"])
    metadata = next(meta.read(n).decode() for n in meta.namelist() if n.endswith(".dist-info/METADATA"))
    assert "License-Expression: BSD-3-Clause" in metadata and "License-File: LICENSE" in metadata
    with tarfile.open(dist["sdist"]) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    assert {"LICENSE", "examples/sampling_planner.py", "examples/curl.sh"} <= names


def test_every_package_of_the_tree_is_in_pyproject_packages():
    tomllib = pytest.importorskip("tomllib", reason="tomllib is in the standard library from Python 3.11")
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "greedy_perspectives").rglob("__init__.py")}
    found |= {"greedy_perspectives.shaders", "greedy_perspectives.scenarios"}
    found |= {f"greedy_perspectives.scenarios.{d.name}" for d in (ROOT / "scenarios").iterdir()
              if d.is_dir() and (d / "scenario.yaml").is_file()}
    static = ROOT / "greedy_perspectives" / "viewer" / "static"  # data packages: the page and vendored three.js
    found |= {".".join(d.relative_to(ROOT).parts) for d in (static, *static.rglob("*"))
              if d.is_dir() and any(f.is_file() for f in d.iterdir())}
    assert listed == found, (sorted(found - listed), sorted(listed - found))
    assert (ROOT / "LICENSE").read_text().startswith("BSD 3-Clause License\n\nCopyright (c) ")


@pytest.fixture(scope="module")
def installed(dist, tmp_path_factory) -> dict[str, Path]:
    """The wheel installed by the Docker recipe's Python step into a fresh venv outside the checkout."""
    base = tmp_path_factory.mktemp("installed")
    venv = base / "venv"
    args, _ = dockerfile_args_and_env()
    extras = args.get("EXTRAS", "")
    r = _run(["sh", str(INSTALL_SH), "python", str(venv), str(dist["wheel"]), extras], cwd=base,
             env=_clean_env(PYTHON=sys.executable))
    assert "installed greedy-perspectives" in r.stdout and ", ".join(PAPER_SCENARIOS) in r.stdout
    return {"venv": venv, "base": base}


def test_wheel_and_sdist_contain_every_shader_and_paper_scenario_file(dist):
    wanted = _shipped_data_files()
    assert len([f for f in wanted if "/shaders/" in f]) >= 5 and len(wanted) >= 5 * 3 + 5
    in_wheel = set(zipfile.ZipFile(dist["wheel"]).namelist())
    assert not wanted - in_wheel, f"missing from the wheel: {sorted(wanted - in_wheel)}"
    assert not [n for n in in_wheel if n.startswith(("tests/", "docs/", "docker/"))], "the wheel ships only the package"
    with tarfile.open(dist["sdist"]) as tar:
        names = tar.getnames()
    top = names[0].split("/")[0]
    in_sdist = {n[len(top) + 1:] for n in names}
    # the sdist keeps the repository layout (shaders/, scenarios/ at the top), mapped into the package
    as_repo = {f.replace("greedy_perspectives/shaders/", "shaders/").replace("greedy_perspectives/scenarios/",
                                                                          "scenarios/") for f in wanted}
    assert not as_repo - in_sdist, f"missing from the sdist: {sorted(as_repo - in_sdist)}"
    for f in ("pyproject.toml", "README.md", "MANIFEST.in", "Makefile", "docker/Dockerfile", "docker/install.sh",
              "tests/conftest.py", "greedy_perspectives/cli/main.py"):
        assert f in in_sdist, f"{f} missing from the sdist"


def test_installed_wheel_runs_doctor_outside_the_checkout(installed, tmp_path):
    venv = installed["venv"]
    env = _clean_env(GREEDY_PERSPECTIVES_CACHE=str(tmp_path / "cache"))
    where = _run([str(venv / "bin" / "python"), "-c",
                  "import greedy_perspectives.scenario as s; print(s.__file__); print(s.resolve('split'))"],
                 cwd=tmp_path, env=env).stdout.split()
    for path in where:  # the package and its scenario data come from the venv, not the checkout
        assert Path(path).resolve().is_relative_to(venv.resolve()), path
    r = _run([str(venv / "bin" / "greedy-perspectives"), "doctor", "--seconds", "0.3"], cwd=tmp_path, env=env)
    assert re.search(r"^  egl +ok ", r.stdout, re.M), r.stdout
    assert "planning path vs full-frame reference" in r.stdout and r.stdout.rstrip().endswith("ok"), r.stdout


def test_installed_wheel_plans_split_like_the_checkout(installed, tmp_path):
    cmd = ["plan", "split", "--start", "0", "--json"]
    env = _clean_env(GREEDY_PERSPECTIVES_CACHE=str(tmp_path / "cache"))
    out = _run([str(installed["venv"] / "bin" / "greedy-perspectives"), *cmd], cwd=tmp_path, env=env).stdout
    got = json.loads(out)
    ref_env = _clean_env(GREEDY_PERSPECTIVES_CACHE=str(tmp_path / "ref-cache"))
    ref = json.loads(_run([sys.executable, "-m", "greedy_perspectives", *cmd], cwd=ROOT, env=ref_env).stdout)
    assert got["scenario"] == "split" and got["robots"] == 4
    for key in ("per_robot_view_reward", "objective", "view_reward", "collision_rate", "trajectories"):
        assert got[key] == ref[key], key
    assert got["per_robot_view_reward"] > 0
    assert any((tmp_path / "cache").rglob("*.gpc")), "the oracle cache goes where GREEDY_PERSPECTIVES_CACHE says"


def test_docker_recipe_install_with_the_dockerfile_environment_writes_results_and_cache(installed, tmp_path):
    """What ``docker run IMAGE sweep ...`` does: the Dockerfile's ENV (its /cache and / mapped into
    tmp_path), working directory standing for the image's /, results into ``results``."""
    _, denv = dockerfile_args_and_env()
    root = tmp_path / "root"  # the image's /
    (root / "results").mkdir(parents=True)
    env = _clean_env()
    for k, v in denv.items():
        env[k] = v.replace("/opt/venv", str(installed["venv"])).replace("$PATH", env["PATH"])
    assert env["EGL_PLATFORM"] == "surfaceless"
    env["GREEDY_PERSPECTIVES_CACHE"] = str(root / denv["GREEDY_PERSPECTIVES_CACHE"].lstrip("/"))
    env["MPLCONFIGDIR"] = str(root / denv["MPLCONFIGDIR"].lstrip("/"))
    r = _run(["greedy-perspectives", "sweep", "split", "--start", "0", "--workers", "1"], cwd=root, env=env)
    assert "1 runs done" in r.stdout, r.stdout
    run = json.loads((root / "results" / "runs" / "split-sequential-0.json").read_text())
    assert run["scenario"] == "split" and run["per_robot_view_reward"] > 0
    assert (root / "results" / "summary.csv").is_file()
    assert any((root / "cache").rglob("*.gpc")), "the oracle cache is on the /cache volume"


def test_dockerfile_is_slim_debian_headless_non_root_and_installs_only_through_install_sh():
    text = DOCKERFILE.read_text()
    instr = [shlex.split(line, comments=True) for line in text.replace("\\\n", " ").splitlines()]
    instr = [w for w in instr if w]
    froms = [w[1] for w in instr if w[0] == "FROM"]
    assert len(froms) == 1 and re.fullmatch(r"python:\$\{PYTHON_VERSION\}-slim-bookworm", froms[0])
    runs = [" ".join(w[1:]) for w in instr if w[0] == "RUN"]
    assert runs and all("install.sh" in r for r in runs), runs
    steps = " ".join(runs)
    for step in ("install.sh apt", "install.sh user gp", "install.sh python /opt/venv"):
        assert step in steps, step
    user = [w[1] for w in instr if w[0] == "USER"]
    assert user and user[-1] not in ("root", "0")
    assert any(w[0] == "ENTRYPOINT" for w in instr) and 'ENTRYPOINT ["greedy-perspectives"]' in text
    assert 'VOLUME ["/results", "/cache"]' in text
    _, env = dockerfile_args_and_env()
    assert env["EGL_PLATFORM"] == "surfaceless" and env["GREEDY_PERSPECTIVES_CACHE"] == "/cache"
    assert env["PATH"].startswith("/opt/venv/bin:")
    # the system packages: Mesa's EGL and llvmpipe only, no X server
    pkgs = re.search(r'^APT_PACKAGES="([^"]*)"', INSTALL_SH.read_text(), re.M).group(1).split()
    assert {"libegl1", "libegl-mesa0", "libgl1-mesa-dri"} <= set(pkgs)
    assert not [p for p in pkgs if p.startswith(("xserver", "xvfb", "x11"))]
    # what the Dockerfile COPYs is what `make docker` stages in the build context
    copies = [w[1] for w in instr if w[0] == "COPY"]
    staged = _run(["make", "-n", "docker"], cwd=ROOT, env=_clean_env()).stdout
    cp = next(line for line in staged.splitlines() if line.startswith("cp ") and "dist/docker" in line)
    assert "docker/install.sh" in cp and ".whl" in cp and "docker/Dockerfile" in cp
    assert sorted(copies) == ["*.whl", "install.sh"]


def test_docker_recipe_install_has_the_service_extra_and_serve_answers_health(installed, tmp_path):
    """The image's default EXTRAS make ``docker run -p ... IMAGE serve ...`` work: the same install
    serves (here on the loopback and a free port; in the container with ``--host 0.0.0.0``)."""
    import signal
    import time
    import urllib.request

    args, _ = dockerfile_args_and_env()
    assert "service" in args["EXTRAS"].split(",")
    env = _clean_env(GREEDY_PERSPECTIVES_CACHE=str(tmp_path / "cache"), EGL_PLATFORM="surfaceless")
    proc = subprocess.Popen([str(installed["venv"] / "bin" / "greedy-perspectives"), "serve", "split", "--host",
                             "127.0.0.1", "--port", "0"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()  # "serving split on http://127.0.0.1:PORT ..."
        m = re.search(r"http://127\.0\.0\.1:(\d+)", line)
        assert m, line + (proc.stderr.read() if proc.poll() is not None else "")
        url = f"http://127.0.0.1:{m.group(1)}/health"
        deadline = time.monotonic() + 30
        while True:
            try:
                with urllib.request.urlopen(url, timeout=5) as resp:
                    health = json.load(resp)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        assert health["status"] == "ok" and health["scenarios"] == ["split"]
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, proc.stderr.read()


def test_the_ca_bundle_reaches_pip_as_a_build_secret_never_a_layer():
    text = DOCKERFILE.read_text()
    run_pip = next(block for block in text.split("\nRUN ")[1:] if "install.sh python" in block)
    assert run_pip.startswith("--mount=type=secret,id=ca,required=false") and "CA_BUNDLE=/run/secrets/ca" in run_pip
    assert not [ln for ln in text.splitlines() if ln.startswith(("COPY", "ADD")) and ".crt" in ln]
    assert "PIP_CERT=\"$CA_BUNDLE\"" in INSTALL_SH.read_text()


def test_install_slim_removes_only_the_bundled_test_suites(tmp_path):
    site = tmp_path / "venv" / "lib" / "python3.11" / "site-packages"
    for d in ("numpy/tests", "numpy/core/tests", "numpy/testing", "matplotlib/tests", "greedy_perspectives/x"):
        (site / d).mkdir(parents=True)
        (site / d / "f.py").write_text("")
    _run(["sh", str(INSTALL_SH), "slim", str(tmp_path / "venv")], cwd=tmp_path, env=_clean_env())
    left = sorted(str(p.relative_to(site)) for p in site.rglob("f.py"))
    assert left == ["greedy_perspectives/x/f.py", "numpy/testing/f.py"]


VIEWER_STATIC = ROOT / "greedy_perspectives" / "viewer" / "static"


def test_wheel_carries_the_viewer_page_and_vendored_three_js(dist):
    wanted = {f"greedy_perspectives/viewer/{p.relative_to(VIEWER_STATIC.parent).as_posix()}"
              for p in VIEWER_STATIC.rglob("*") if p.is_file()}
    assert {"greedy_perspectives/viewer/static/index.html", "greedy_perspectives/viewer/static/vendor/three/LICENSE",
            "greedy_perspectives/viewer/static/vendor/three/three.module.min.js"} <= wanted
    in_wheel = set(zipfile.ZipFile(dist["wheel"]).namelist())
    assert not wanted - in_wheel, f"missing from the wheel: {sorted(wanted - in_wheel)}"


def test_installed_wheel_serves_the_viewer(installed, tmp_path):
    import threading
    import urllib.request

    exe = str(installed["venv"] / "bin" / "greedy-perspectives")
    env = _clean_env(GREEDY_PERSPECTIVES_CACHE=str(tmp_path / "cache"))
    _run([exe, "plan", "split", "--planner", "formation", "--out", str(tmp_path / "runs")], cwd=tmp_path, env=env)
    proc = subprocess.Popen([exe, "view", str(tmp_path / "runs")], cwd=tmp_path, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    urls: list[str] = []
    threading.Thread(target=lambda: [urls.append(ln.split()[1]) for ln in proc.stdout
                                     if ln.startswith("viewer: http://")], daemon=True).start()
    try:
        for _ in range(1200):
            if urls or proc.poll() is not None:
                break
            threading.Event().wait(0.1)
        assert urls, f"view exited {proc.poll()}"
        get = lambda p: urllib.request.urlopen(urls[0] + p, timeout=30).read()  # noqa: E731
        assert b"viewer.js" in get("")
        three = VIEWER_STATIC / "vendor" / "three" / "three.module.min.js"
        assert get("static/vendor/three/three.module.min.js") == three.read_bytes()
        assert json.loads(get("api/scene.json"))["runs"][0]["planner"] == "formation"
    finally:
        proc.terminate()
        proc.wait(30)
