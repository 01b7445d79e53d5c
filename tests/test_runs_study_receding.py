"""The receding-horizon study (runs/study_receding.py) and its REPORT.md section
(report/receding.py): on the tiny real world (straight-walking actor, real EGL rendering) the
scripted predictor with the whole horizon is the offline plan exactly, the constant-velocity
predictor is exact once it has two observations, the files are written and resumed; the summary,
the table and the section's sentences are checked on hand-made rows.
"""

from __future__ import annotations

import json

import pytest

from greedy_perspectives.report.receding import receding_section
from greedy_perspectives.runs.study_receding import (
    CONFIGS,
    config_label,
    receding_study,
    scenario_study,
    summary_rows,
    table_markdown,
)

from .planning_world import tiny_scenario


@pytest.fixture
def tiny_file(tmp_path):
    tiny_scenario(tmp_path, horizon=6, write=True)
    return str(tmp_path / "scenario.yaml")


def _row(st, predictor, window, noise=0.0):
    return next(r for r in st["rows"] if (r["predictor"], r["window"], r["noise"]) == (predictor, window, noise))


@pytest.mark.gl
def test_scenario_study_on_the_tiny_world(tiny_file):
    st = scenario_study(tiny_file, [0], cache_dir=False)
    assert st["scenario"] == "tiny" and st["robots"] == 2 and len(st["rows"]) == len(CONFIGS)
    assert _row(st, "scripted", None)["fraction"] == 1.0  # W = H with the true future: the offline plan
    assert all(r["environment_collisions"] == r["inter_robot_collisions"] == 0 for r in st["rows"])
    assert all(r["fraction"] > 0 and r["replan_seconds"]["p95"] >= r["replan_seconds"]["p50"] for r in st["rows"])
    # the actor walks 0.5 m per step in a straight line: constant velocity is exact from k = 1 on and
    # 0.5 m off at k = 0 (one observation: standing still), so 0.1 m on average over k = 0..4
    err = st["prediction_error"]
    assert err["scripted"] == [0.0, None] and err["constant-velocity"][0] == pytest.approx(0.1, abs=1e-12)
    assert err["constant-velocity"][1] is None  # no replan step has 8 steps ahead in a 6-step horizon
    assert 0 < err["noisy 0.25 m"][0] < err["noisy 1 m"][0]
    m = st["actor_motion"]
    assert m["mean_step_m"] == pytest.approx(0.5) and m["max_step_m"] == pytest.approx(0.5) and m["turn_share"] == 0
    assert st["offline"][0] == pytest.approx(_row(st, "scripted", None)["view_reward"], rel=0, abs=0)


@pytest.mark.gl
def test_receding_study_writes_its_files_resumes_and_feeds_the_report(tiny_file, tmp_path):
    folder = tmp_path / "out" / "receding"
    obj = receding_study(folder, [tiny_file], [0], workers=1, cache_dir=False)
    assert {p.name for p in folder.iterdir()} == {"tiny.json", "study.json", "table.md", "fraction.png"}
    assert json.loads((folder / "study.json").read_text())["summary"] == obj["summary"]
    assert (folder / "table.md").read_text() == table_markdown(obj["summary"])
    before = (folder / "tiny.json").read_bytes()
    again = receding_study(folder, [tiny_file], [0], workers=1, cache_dir=False)  # the study there covers it
    assert again == json.loads((folder / "study.json").read_text())
    (folder / "study.json").unlink()  # killed before its last file: the scenario's file is kept, not replanned
    again = receding_study(folder, [tiny_file], [0], workers=1, cache_dir=False)
    assert (folder / "tiny.json").read_bytes() == before and again["summary"] == obj["summary"]
    with pytest.raises(ValueError, match=r"starts: tiny has start configurations 0..0, got \[3\]"):
        receding_study(tmp_path / "other", [tiny_file], [3], workers=1, cache_dir=False)
    text = "\n".join(receding_section(tmp_path / "out"))
    assert "| scripted W=H | 1.000 (min 1.000) | 1.000 |" in text
    assert "![receding fraction](receding/fraction.png)" in text and "0 environment or inter-robot" in text


def test_the_section_says_not_run_without_a_study(tmp_path):
    assert "Receding study: not run" in "\n".join(receding_section(tmp_path))
    assert "not run" in "\n".join(receding_section(None))


def _study(name, fractions, error=0.9, robots=4):
    """A hand-made per-scenario study: ``fractions`` per config label, one start."""
    rows = [{"start": 0, "predictor": p, "window": w, "noise": n, "view_reward": 0.0,
             "fraction": fractions.get(config_label(p, w, n), 0.5), "environment_collisions": 0,
             "inter_robot_collisions": 0, "collision_rate": 0.0,
             "replan_seconds": {"p50": 0.1, "p95": 0.2, "max": 0.3}, "rendered_per_replan": 100.0, "fallbacks": 0}
            for p, w, n in CONFIGS]
    return {"scenario": name, "robots": robots, "starts": [0], "rows": rows,
            "prediction_error": {"constant-velocity": [error, 2.0], "noisy 0.5 m": [0.4, 1.2]},
            "actor_motion": {"mean_step_m": 1.5, "max_step_m": 3.0, "turn_share": 0.5}}


def test_summary_table_and_prose_on_hand_made_rows(tmp_path):
    a = _study("split", {"constant-velocity W=8": 0.6, "scripted W=8": 0.98}, error=1.2)
    b = _study("corridor", {"constant-velocity W=8": 0.8, "scripted W=8": 0.96, "scripted W=4": 1.01}, error=0.6)
    summary = summary_rows([a, b])
    cell = next(r for r in summary if r["scenario"] == "split" and r["predictor"] == "constant-velocity"
                and r["window"] == 8)
    assert (cell["mean"], cell["min"], cell["p50"], cell["p95"], cell["collisions"]) == (0.6, 0.6, 0.1, 0.2, 0)
    table = table_markdown(summary)
    assert table.splitlines()[0] == "| predictor | Split | Corridor | mean |"
    assert "| constant-velocity W=8 | 0.600 (min 0.600) | 0.800 (min 0.800) | 0.700 |" in table
    (tmp_path / "receding").mkdir()
    (tmp_path / "receding" / "study.json").write_text(json.dumps({"starts": [0], "seed": 0, "summary": summary,
                                                                 "studies": [a, b], "seconds": 1.0}))
    text = "\n".join(receding_section(tmp_path))
    assert "keeps 0.700 of the offline known-trajectory view reward at W = 8" in text
    assert "(scripted) the same replanning keeps 0.970 at W = 8" in text
    assert "Most is lost in Split (0.600 at W = 8; constant-velocity error 1.20 m one step ahead), least in " \
           "Corridor (0.800; 0.60 m); the scenarios lose in the order of that error" in text
    assert "(scripted) the same replanning keeps 0.970 at W = 8 and 0.500 at W = H" in text
    assert "Above 1 (Corridor scripted W=4 1.010): replanning can beat the offline plan" in text
    assert "The most sensitive to noise is Split (0.500 at 1 m)." in text  # a tie: the first scenario
    assert "move 1.50 m per 0.3 s step on average (up to 3.0 m) and turn by more than 45 degrees on 50%" in text
    assert "| Split | 4 | 0.10 / 0.20 | 0.10 / 0.20 | 100 | 0 | 1.20 / 2.00 | 0.40 / 1.20 |" in text
