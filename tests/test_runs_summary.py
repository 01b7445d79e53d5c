"""runs.summary: summary.csv read back from run files, sorted, with exact float text."""

from __future__ import annotations

import json

from greedy_perspectives.runs.summary import SUMMARY_COLUMNS, TIMING_COLUMNS, load_runs, write_summary


def _rec(group, scenario, planner, start, reward, compat="paper"):
    return {"group": group, "scenario": scenario, "planner": planner, "compat": compat, "start": start,
            "robots": 4, "per_robot_view_reward": reward, "mean_view_reward": reward * 4, "objective": 0.1,
            "collision_rate": 0, "env_collisions": 1, "inter_robot_collisions": 2, "states_explored": [3, 4],
            "cache": {"hits": 5}, "seconds": {"render": 0.123456, "total": 2.0}}


def test_summary_rows_are_sorted_and_formatted_exactly(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    recs = [_rec("sweep", "split", "sequential", 1, 1.25), _rec("main", "split", "formation", None, 2.0),
            _rec("sweep", "split", "sequential", 0, 1 / 3), _rec("main", "merge", "sequential", 9, 0.5)]
    for i, r in enumerate(recs):
        (runs / f"r{i}.json").write_text(json.dumps(r))
    assert [(r["group"], r["scenario"], r["start"]) for r in load_runs(tmp_path)] == [
        ("main", "merge", 9), ("main", "split", None), ("sweep", "split", 0), ("sweep", "split", 1)]
    lines = write_summary(tmp_path).read_text().splitlines()
    assert lines[0] == ",".join(SUMMARY_COLUMNS)
    assert lines[1] == "main,merge,sequential,paper,9,4,0.5,2.0,0.1,0,1,2,7,5,0,0.1235,0.0000,0.0000,2.0000"
    assert lines[2].startswith("main,split,formation,paper,,4,2.0,")
    assert lines[3].startswith("sweep,split,sequential,paper,0,4,0.3333333333333333,1.3333333333333333,")
    assert set(TIMING_COLUMNS) < set(SUMMARY_COLUMNS)


def test_an_empty_results_folder_gives_a_header_only_summary(tmp_path):
    assert write_summary(tmp_path).read_text() == ",".join(SUMMARY_COLUMNS) + "\n"
