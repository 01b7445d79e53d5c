"""report.data: the run files indexed, and the aggregates every table is made of (exact values)."""

from __future__ import annotations

import json
import math

import numpy as np

from greedy_perspectives.report.data import (
    NOT_RUN,
    ReportData,
    first_start,
    h1_per_robot,
    load_report_data,
    mean_std,
    pct,
    plan_inputs,
    scaling_label,
    scaling_rows,
    starts_note,
)
from tests.report_support import record


def test_records_are_indexed_by_group_scenario_planner_compat_and_sorted_by_start_formation_first():
    runs = [record(start=2, per=3.0), record(start=0, per=1.0), record(start=1, per=2.0, group=None),
            record(planner="formation", start=None, per=9.0), record(compat="authors-code", per=7.0)]
    data = ReportData(runs)
    assert [r["start"] for r in data.main("split", "sequential", "paper")] == [0, 1, 2]  # no group: main
    assert data.values("main", "split", "sequential", "paper") == [1.0, 2.0, 3.0]
    assert data.formation("split", "paper") == 9.0 and data.formation("split", "authors-code") is None
    assert data.get("quirks", "split", "sequential", "paper") == []
    assert data.groups() == {"main": 5}
    assert first_start(data, "split")["start"] == 0 and first_start(data, "merge") is None


def test_groups_are_counted_in_sorted_order():
    data = ReportData([record(group="quirks"), record(group="round-robin"), record(), record(group="quirks")])
    assert list(data.groups().items()) == [("main", 1), ("quirks", 2), ("round-robin", 1)]


def test_scaling_runs_are_kept_apart_for_large_first_by_robots_requested():
    runs = [record("large", group="scaling", robots=3, robots_requested=3, start=1),
            record("large", group="scaling", robots=3, robots_requested=3, start=0),
            record("large", group="scaling", robots=18, robots_requested=None, start=0),
            record("split", group="scaling", robots=1, start=0)]
    data = ReportData(runs)
    assert data.scaling_scenario == "large"
    assert sorted(data.scaling_runs) == [3, 18]  # robots_requested, else robots; split's run ignored
    assert [r["start"] for r in data.scaling_runs[3]] == [0, 1]
    assert data.by == {}  # scaling runs are not main runs
    only_split = ReportData([record("split", group="scaling", robots=1)])
    assert only_split.scaling_scenario == "split" and scaling_label(only_split) == "Split, 1..1 robots"
    assert scaling_label(ReportData([])) == NOT_RUN


def test_mean_std_is_the_population_std_and_nan_for_no_values():
    assert mean_std([1.0, 3.0]) == (2.0, 1.0, 2)
    m, s, n = mean_std([])
    assert math.isnan(m) and math.isnan(s) and n == 0


def test_h1_per_robot_divides_the_sum_over_h_steps_by_h_plus_1_and_the_robots_counted():
    assert h1_per_robot({"view_reward": [1.0, 2.0, 3.0], "robots_counted": 2}) == 6.0 / 4 / 2


def test_starts_note_and_pct():
    assert starts_note(10) == "" and starts_note(3) == " (n=3)"
    assert pct(0.0123) == "+1.2%" and pct(-0.5) == "-50.0%"


def test_scaling_rows_aggregate_each_team_size():
    def run(k, start, total, per):
        return record("large", group="scaling", robots=k, start=start, per=per, mean_view_reward=per * k,
                      seconds={"total": total, "render": total / 2, "build": 0.5, "solve": 1.0},
                      cache={"hits": 0, "misses": 100 * k})

    rows = scaling_rows(ReportData([run(2, 1, 4.0, 10.0), run(2, 0, 2.0, 20.0), run(1, 0, 1.0, 30.0)]))
    assert [r["robots"] for r in rows] == [1, 2]
    r = rows[1]
    assert (r["n"], r["starts"], r["time_mean"], r["time_std"], r["render_mean"]) == (2, [0, 1], 3.0, 1.0, 1.5)
    assert (r["solve_mean"], r["solve_std"], r["views_mean"]) == (1.5, 0.0, 200.0)
    assert (r["per_mean"], r["per_std"], r["total_mean"], r["total_std"]) == (15.0, 5.0, 30.0, 10.0)


def test_plan_inputs_give_each_robot_its_poses_and_the_scenario_camera_with_the_runs_tilt(split):
    tr = [{"name": f"r{i}", "tilt": 0.5 + i, "poses": [[1.0, 2.0, 3.0, 0.0], [1.5, 2.0, 3.0, 0.1]]}
          for i in range(2)]
    poses, cams, names = plan_inputs(record(trajectories=tr), split)
    assert names == ["r0", "r1"] and [c.tilt for c in cams] == [0.5, 1.5]
    assert cams[0].focal == split.robots[0].camera.focal
    assert poses[1].dtype == np.float64 and poses[1].shape == (2, 4)


def test_load_report_data_reads_the_run_json_files_and_accepts_a_folder_without_runs(tmp_path):
    assert load_report_data(tmp_path).runs == []
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "split-sequential-0.json").write_text(json.dumps(record(per=5.0)))
    data = load_report_data(tmp_path)
    assert data.values("main", "split", "sequential", "paper") == [5.0]
