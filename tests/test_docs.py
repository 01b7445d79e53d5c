"""The documentation's example scenario is real: it loads, and the documented summary matches."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from greedy_perspectives import scenario as S

DOC = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"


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
