"""``render``, ``doctor`` and ``scenario show`` answers for scripts (``--json``), ``render``'s
warnings at impossible poses, and what ``plan --help`` and docs/cli.md say about ``--compat``."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from greedy_perspectives.cli import cli
from greedy_perspectives.planners import COMPAT_MODES

DOCS_CLI = Path(__file__).resolve().parents[1] / "docs" / "cli.md"


def run(*args: str):
    return CliRunner().invoke(cli, list(args))


@pytest.mark.gl
@pytest.mark.parametrize("where,warning", [
    (["--state", "14,12,0"], "warning: the camera is inside an obstacle: cell (14, 12) is 5.5 m tall and the camera "
                             "is at z = 5 m (the paper's rule sees nothing from inside an obstacle)"),
    (["--pose", "500,500,5,0"], "warning: the pose (500, 500) m is off the map (x and y in 0..30 m x 0..30 m)"),
    (["--pose", "15,5,-1,0"], "warning: the camera is below the ground (z = -1 m)"),
])
def test_render_at_an_impossible_pose_warns_and_exits_0(tmp_path, where, warning):
    r = run("--cache-dir", str(tmp_path / "c"), "render", "split", *where)
    assert r.exit_code == 0, r.output
    assert warning in r.stderr.splitlines(), r.stderr
    assert "faces seen" in r.stdout


@pytest.mark.gl
def test_render_json_has_the_faces_seen_and_no_warning_at_a_good_state(tmp_path):
    r = run("--cache-dir", str(tmp_path / "c"), "render", "split", "--robot", "1", "--json")  # start 0's pose
    assert r.exit_code == 0 and r.stderr == "", r.output
    v = json.loads(r.stdout)
    assert v["scenario"] == "split" and len(v["state"]) == 3 and v["warnings"] == []
    assert v["faces_seen"] == len(v["faces"]) > 0 and v["n_faces"] == 24
    assert v["view_reward"] == pytest.approx(sum(f["density"] ** 0.5 for f in v["faces"]), rel=1e-5)
    bad = json.loads(run("--cache-dir", str(tmp_path / "c"), "render", "split", "--state", "14,12,0",
                         "--json").stdout)
    assert bad["faces_seen"] == 0 and bad["warnings"][0].startswith("the camera is inside an obstacle")


@pytest.mark.gl
def test_doctor_json_lists_the_backends_and_the_self_test():
    r = run("doctor", "--seconds", "0.1", "--json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert any(b["name"] == "egl" and b["ok"] for b in d["backends"]) and d["ok"] is True
    assert d["self_test"]["matches_reference"] is True and d["error"] is None and d["selected"].startswith("egl")


def test_scenario_show_json_is_the_summary_as_one_object():
    r = run("scenario", "show", "split", "--json")
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["name"] == "split" and s["world"]["nx"] == 30 and s["world"]["blocking_cells"] == 71
    assert len(s["start_states"]) == 10 and len(s["robots"]) == 4 and s["robots"][0]["camera"]["tilt"] == 1.2
    assert s["actors"][0]["shape"]["kind"] == "box" and s["formation"]["robots_per_actor"] == 2


def test_plan_help_and_docs_name_every_compat_mode_and_the_near_clip_view():
    text = " ".join(run("plan", "--help").output.split())
    for mode in COMPAT_MODES:
        short = mode.removeprefix("authors-")
        assert mode in text or f"|{short}" in text, mode
    assert "near-clip" in text and "inside" in text
    doc = " ".join(DOCS_CLI.read_text().split())
    for mode in COMPAT_MODES:
        assert f"`{mode}`" in doc, mode
    assert "near-clip view from inside an obstacle" in doc


@pytest.mark.gl
def test_plan_out_refuses_to_overwrite_runs_of_another_scenario_with_the_same_name(tmp_path, scenario_copy):
    out = tmp_path / "runs"
    cache = ["--cache-dir", str(tmp_path / "c")]
    assert run(*cache, "plan", "split", "--planner", "formation", "--out", str(out)).exit_code == 0
    before = (out / "split-formation.json").read_bytes()
    folder, data, write = scenario_copy("split")
    data["formation"]["radius"] = 4.0  # a different scenario that kept `name: split`
    r = run(*cache, "plan", str(write()), "--planner", "formation", "--out", str(out))
    assert r.exit_code == 2, r.output
    assert "Invalid value for --out" in r.stderr and "holds a run of another scenario with the same name" in r.stderr
    assert (out / "split-formation.json").read_bytes() == before
    shutil.rmtree(folder)
