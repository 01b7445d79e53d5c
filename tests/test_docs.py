"""The documentation's example scenario is real: it loads, and the documented summary matches."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import numpy as np
import pytest

from greedy_perspectives import scenario as S

DOC = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"
README = Path(__file__).resolve().parents[1] / "README.md"


def _example_blocks() -> tuple[str, str, str]:
    text = DOC.read_text()
    section = text[text.index("## A complete example"):]
    blocks = re.findall(r"```(\w*)\n(.*?)```", section, flags=re.S)
    yaml_text = next(b for lang, b in blocks if lang == "yaml")
    csv_text = next(b for lang, b in blocks if lang == "" and "x,y,z,theta" in b)
    py_text = next(b for lang, b in blocks if lang == "python")
    return yaml_text, csv_text, py_text


def test_the_example_scenario_in_docs_loads(tmp_path, monkeypatch):
    yaml_text, csv_text, py_text = _example_blocks()
    folder = tmp_path / "example"
    folder.mkdir()
    (folder / "scenario.yaml").write_text(yaml_text)
    (folder / "starts.csv").write_text(csv_text)
    monkeypatch.chdir(folder)
    exec(compile(py_text, "docs/scenarios.md", "exec"), {"np": np, "__name__": "__doc_example__"})
    assert (folder / "map.npy").is_file()
    sc = S.load(folder)
    assert sc.n_actors == 2 and {a.shape.kind for a in sc.actors} == {"box", "cylinder"}
    assert sc.n_robots == 2 and sc.robots[0].camera == sc.robots[1].camera
    assert sc.n_starts >= 1


@pytest.mark.gl
@pytest.mark.slow
def test_the_readme_python_snippet_prints_the_per_robot_view_reward_that_plan_prints():
    text = README.read_text()
    snippet = re.search(r"From Python:\n\n```python\n(.*?)```", text, flags=re.S)[1]
    ns: dict = {"__name__": "__readme__"}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(snippet, "README.md", "exec"), ns)
    per_robot, objective = (float(v) for v in out.getvalue().split())  # two numbers, no array
    assert per_robot == ns["result"].per_robot_view_reward and objective == ns["result"].objective
    assert 0 < per_robot < sum(ns["result"].view_reward)


def test_the_lone_seven_metre_blocks_of_the_shipped_maps_are_documented_as_the_authors_data():
    text = DOC.read_text()
    para = text[text.index("**Lone 7 m blocks.**"):][:600]
    assert "authors' `map.npy`" in para
    for name in ("split", "corridor", "merge"):
        hm = S.load(name).world.height_map
        p = np.pad(hm, 1)
        lone = [(i, j) for i, j in np.argwhere(hm > 0) if (p[i:i + 3, j:j + 3] > 0).sum() == 1]
        assert len(lone) == 1 and hm[lone[0]] == 7.0, (name, lone)
        i, j = lone[0]
        assert re.search(rf"\({i}, {j}\) in [^.]*`{name}`", para), (name, lone)


ROOT = Path(__file__).resolve().parents[1]


def test_the_readme_and_ci_install_system_packages_through_the_one_script():
    import subprocess

    readme = (ROOT / "README.md").read_text()
    setup = readme[readme.index("## Two commands"):][:600]
    assert "sh tools/system-deps.sh" in setup and "apt-get install" not in setup
    assert "sh tools/system-deps.sh" in (ROOT / ".ci" / "run").read_text()
    script = (ROOT / "tools" / "system-deps.sh").read_text()
    assert subprocess.run(["sh", "-n", str(ROOT / "tools" / "system-deps.sh")]).returncode == 0
    listed = {p for key in ("REQUIRED", "OPTIONAL") for p in script.split(f'{key}="')[1].split('"')[0].split()}
    # every package the README names as needed for headless GL is on the one list
    for pkg in ("libegl1", "libegl-mesa0", "libgl1", "libgl1-mesa-dri", "libosmesa6", "python3-venv", "make"):
        assert pkg in listed, pkg


def test_user_docs_do_not_point_at_files_a_user_of_the_repository_does_not_have():
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        assert "../shared" not in doc.read_text() and "REFERENCE.md" not in doc.read_text(), doc.name
