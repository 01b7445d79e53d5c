"""The altitude study (runs/study_altitude.py, report/altitude.py): the variant scenarios, the
table's numbers from run files (synthetic records with known values), the generated prose and
the section without runs. Planning itself is covered by test_planners_levels.py."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from greedy_perspectives import scenario as S
from greedy_perspectives.report.altitude import altitude_prose, altitude_section, altitude_table
from greedy_perspectives.runs.study_altitude import altitude_rows, altitude_tasks, variant_scenario


def test_variant_is_the_shipped_scenario_with_three_levels(tmp_path):
    path = variant_scenario("corridor", tmp_path)
    text = path.read_text()
    assert variant_scenario("corridor", tmp_path).read_text() == text  # idempotent
    base, var = S.load("corridor"), S.load(path)
    assert var.name == "corridor-altitudes" and var.altitudes == (3.0, 5.0, 7.0) and var.motion.max_climb == 1
    assert var.planner.inter_robot == "cell" and base.motion.altitudes == ()
    np.testing.assert_array_equal(var.world.height_map, base.world.height_map)
    assert var.n_starts == base.n_starts == 10
    for k in range(var.n_starts):
        np.testing.assert_array_equal(var.start_poses(k), base.start_poses(k))
        assert var.start_levels(k).tolist() == [1] * var.n_robots


def test_tasks_pair_each_fixed_run_with_its_variant(tmp_path):
    tasks = altitude_tasks(tmp_path, ["corridor", "split"], [0, 3])
    assert [(t.group, t.start) for t in tasks[:4]] == [("altitude-fixed", 0), ("altitude", 0),
                                                       ("altitude-fixed", 3), ("altitude", 3)]
    assert tasks[0].scenario == "corridor" and tasks[1].scenario.endswith("corridor-altitudes/scenario.yaml")
    assert {t.planner for t in tasks} == {"sequential"} and len(tasks) == 8


def _record(group, scenario, start, reward, poses, levels, states, misses, seconds):
    trajs = [{"name": f"robot{i}", "poses": p.tolist()} for i, p in enumerate(poses)]
    for t, lv in zip(trajs, levels or []):
        t["levels"] = lv
    return {"group": group, "scenario": scenario, "planner": "sequential", "compat": "paper", "start": start,
            "per_robot_view_reward": reward, "states_explored": states, "cache": {"hits": 0, "misses": misses},
            "seconds": {"build": seconds / 4, "solve": seconds / 4, "render": seconds / 2, "total": seconds},
            "env_collisions": 0, "inter_robot_collisions": 0, "trajectories": trajs}


@pytest.fixture
def study_folder(tmp_path):
    """Two starts of Corridor: robot 0 hovers at 7 m over a 6 m cell, robot 1 at 3 m on open ground."""
    sc = S.load("corridor")
    hm = sc.world.height_map
    tall = tuple(int(v) for v in np.argwhere((hm >= 5) & (hm < 7))[0])
    low = tuple(int(v) for v in np.argwhere(hm == 0)[0])
    T = sc.horizon
    cells = [tall, low]
    poses = [np.array([[c[0] + 0.5, c[1] + 0.5, z, 0.0]] * T) for c, z in zip(cells, (7.0, 3.0))]
    fixed_poses = [np.array([[c[0] + 0.5, c[1] + 0.5, 5.0, 0.0]] * T) for c in cells]
    runs = tmp_path / "runs"
    runs.mkdir()
    rows = [_record("altitude-fixed", "corridor", 0, 100.0, fixed_poses, None, [10, 10], 40, 2.0),
            _record("altitude", "corridor-altitudes", 0, 110.0, poses, [[2] * T, [0] * T], [30, 30], 100, 6.0),
            _record("altitude-fixed", "corridor", 1, 200.0, fixed_poses, None, [10, 10], 40, 2.0),
            _record("altitude", "corridor-altitudes", 1, 200.0, poses, [[2] * T, [0] * T], [30, 30], 100, 6.0)]
    for i, r in enumerate(rows):
        (runs / f"run{i}.json").write_text(json.dumps(r))
    actors = np.stack([a.trajectory[:, :2] for a in sc.actors], axis=1)  # (T, A, 2)
    dist = [float(np.mean([min(math.dist(p[t, :2], a) for a in actors[t]) for t in range(T)])) for p in poses]
    return tmp_path, dist


def test_rows_from_run_files(study_folder):
    folder, dist = study_folder
    [row] = altitude_rows(folder)
    assert row["scenario"] == "corridor" and row["starts"] == [0, 1]
    assert row["fixed"] == 150.0 and row["altitudes"] == 155.0
    assert row["gains_pct"] == pytest.approx([10.0, 0.0]) and row["gain_pct"] == pytest.approx(5.0)
    assert row["pays"] == 1
    assert row["level_share"] == [0.5, 0.0, 0.5]
    assert row["top_over_blocked"] == 1.0  # every 7 m step is over the 6 m cell
    assert row["dist_by_level"][0] == pytest.approx(dist[1]) and row["dist_by_level"][2] == pytest.approx(dist[0])
    assert math.isnan(row["dist_by_level"][1])
    assert (row["states_ratio"], row["rendered_ratio"], row["solve_ratio"], row["time_ratio"]) == (3.0, 2.5, 3.0, 3.0)
    assert (row["fixed_seconds"], row["altitudes_seconds"]) == (2.0, 6.0)


def test_table_and_prose_are_generated_from_the_numbers(study_folder):
    folder, dist = study_folder
    rows = altitude_rows(folder)
    table = altitude_table(rows)
    assert table[2] == ("| Corridor | 2 | 150.0 | 155.0 | +5.0% | 1/2 | 50%/0%/50% | 100% | x3.00 | 100 (x2.50) | "
                        "x3.00 | 2.0 -> 6.0 s (x3.00) |")
    text = "\n".join(altitude_prose(rows))
    assert "by more than 0.5% in 1 of 1 scenarios; most in Corridor (+5.0%, 1 of 2 starts)." in text
    assert "50% of robot-steps at 3 m, 0% of robot-steps at 5 m, 50% of robot-steps at 7 m" in text
    assert "Of the steps at 7 m, Corridor 100% are over cells at least 5 m high" in text
    closer = "closer to" if dist[1] < dist[0] else "no closer to"
    assert (f"At 3 m the robots are {closer} the actors than at 7 m: mean horizontal distance to the nearest "
            f"actor {dist[1]:.1f} m against {dist[0]:.1f} m") in text
    assert "x3.00 the states" in text and "x2.50 the views rendered" in text


def test_fixed_runs_that_rendered_nothing_give_no_render_ratio(study_folder):
    folder, _ = study_folder
    for path in (folder / "runs").glob("*.json"):
        rec = json.loads(path.read_text())
        if rec["group"] == "altitude-fixed":
            rec["cache"]["misses"] = 0
            path.write_text(json.dumps(rec))
    rows = altitude_rows(folder)
    assert math.isnan(rows[0]["rendered_ratio"]) and rows[0]["altitudes_rendered"] == 100
    assert "| x3.00 | 100 | x3.00 |" in altitude_table(rows)[2]
    assert "views to render that the fixed runs did not need" in "\n".join(altitude_prose(rows))


def test_section_without_runs_says_not_run(tmp_path):
    lines = altitude_section(tmp_path, figures=False)
    assert lines[0].startswith("## Altitude as a decision") and "Not run" in lines[2]
