"""runs.record: a run's JSON object, its per-step CSV and its file stem, on a synthetic two-step plan."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import greedy_perspectives as gp
from greedy_perspectives import __version__
from greedy_perspectives.geometry import SceneGeometry
from greedy_perspectives.metrics import RunMetrics
from greedy_perspectives.planners import PlanResult, RobotPlan
from greedy_perspectives.runs.inputs import InputError
from greedy_perspectives.runs.record import (
    _clean,
    _csv_text,
    check_same_scenario,
    run_dir,
    run_record,
    run_stem,
    scenario_digest,
    write_run,
)


def test_run_stems_name_scenario_planner_robots_start_and_a_non_paper_compat():
    assert run_stem("split", "sequential", 3, "paper") == "split-sequential-3"
    assert run_stem("large", "sequential", 2, "paper", robots=5) == "large-sequential-k05-2"
    assert run_stem("split", "formation", None, "authors-code") == "split-formation-authors-code"
    assert str(run_dir("out")) == "out/runs"


def test_clean_makes_numpy_scalars_python_numbers_and_non_finite_floats_null():
    got = _clean({"a": np.float32(1.5), "b": [np.int64(2), math.nan], "c": (math.inf, "x")})
    assert got == {"a": 1.5, "b": [2, None], "c": [None, "x"]}
    assert type(got["a"]) is float and type(got["b"][0]) is int


def _plan(split) -> tuple[PlanResult, RunMetrics]:
    cam = split.robots[0].camera
    robot = RobotPlan("robot0", cam, poses=np.array([[0.5, 1.5, 5.0, 0.0], [1.5, 1.5, 5.0, 0.1234567891234]]),
                      densities=np.zeros((2, 24), np.float32), states=np.array([[0, 1, 0], [1, 1, 0]]),
                      stationary=np.array([False]), states_explored=7)
    result = PlanResult("split", "sequential", 0, "paper", (robot,), view_reward=np.array([1.0, 2.5]),
                        stationary_reward=0.0, timings={"render": 0.5, "build": 0.1, "solve": 0.2, "total": 1.0},
                        cache={"hits": 3, "misses": 1}, info={"order": [0]})
    metrics = RunMetrics(per_robot_view_reward=0.4375, mean_view_reward=1.75, objective=3.5, stationary_reward=0.0,
                         env_collisions=0, inter_robot_collisions=0, collision_rate=0, robots=1, robots_counted=4,
                         states_explored=(7,), render_seconds=0.5, build_seconds=0.1, solve_seconds=0.2,
                         total_seconds=1.0, cache_hits=3, cache_misses=1, averaging="paper")
    return result, metrics


def test_run_record_holds_the_documented_keys_with_exact_values(split):
    result, metrics = _plan(split)
    rec = run_record(result, metrics, split)
    assert rec == {
        "scenario": "split", "planner": "sequential", "start": 0, "compat": "paper",
        "per_robot_view_reward": 0.4375, "view_reward": [1.0, 2.5], "mean_view_reward": 1.75, "objective": 3.5,
        "stationary_reward": 0.0, "collision_rate": 0, "env_collisions": 0, "inter_robot_collisions": 0,
        "robots": 1, "robots_counted": 4, "averaging": "paper",
        "seconds": {"render": 0.5, "build": 0.1, "solve": 0.2, "total": 1.0}, "states_explored": [7],
        "cache": {"hits": 3, "misses": 1}, "info": {"order": [0]},
        "trajectories": [{"name": "robot0", "tilt": split.robots[0].camera.tilt,
                          "poses": [[0.5, 1.5, 5.0, 0.0], [1.5, 1.5, 5.0, 0.123456789]],  # rounded to 9 places
                          "states_explored": 7, "states": [[0, 1, 0], [1, 1, 0]], "stationary": [0]}],
        "version": __version__, "scenario_digest": scenario_digest(split),
        # `view` finds the scenario by its path and refuses a run whose geometry changed since
        "scenario_path": str(split.path), "geometry": SceneGeometry.from_scenario(split).digest(),
    }
    assert len(rec["geometry"]) == 64 and int(rec["geometry"], 16) >= 0  # SHA-256 hex


def test_the_csv_has_one_row_per_step_with_exact_floats(split):
    result, _ = _plan(split)
    assert _csv_text(result).splitlines() == [
        "t,view_reward,robot0.x,robot0.y,robot0.z,robot0.yaw,robot0.cx,robot0.cy,robot0.heading",
        "0,1.0,0.5,1.5,5.0,0.0,0,1,0",
        "1,2.5,1.5,1.5,5.0,0.1234567891234,1,1,0",  # the CSV keeps every digit (repr)
    ]


def test_write_run_writes_the_json_and_csv_under_the_runs_stem(tmp_path, split):
    result, metrics = _plan(split)
    rec = run_record(result, metrics, split)
    js, cs = write_run(tmp_path / "o", rec, result)
    assert (js.name, cs.name) == ("split-sequential-0.json", "split-sequential-0.csv")
    assert json.loads(js.read_text()) == rec and cs.read_text() == _csv_text(result)
    assert not list((tmp_path / "o").glob(".*.part"))
    js2, _ = write_run(tmp_path / "o", rec, result, stem="other")
    assert js2.name == "other.json"


def test_the_yaw_is_written_in_0_to_2pi_and_yaws_in_range_keep_every_bit(split):
    result, metrics = _plan(split)
    r = result.robots[0]
    formation_like = np.array([[0.5, 1.5, 5.0, 7.17], [1.5, 1.5, 5.0, -0.5]])
    r = type(r)(r.name, r.camera, poses=formation_like, densities=r.densities, states=None, stationary=None,
                states_explored=0)
    result = type(result)("split", "formation", None, "paper", (r,), view_reward=result.view_reward,
                          stationary_reward=0.0, timings=result.timings, cache=result.cache, info={})
    rows = [line.split(",") for line in _csv_text(result).splitlines()[1:]]
    assert [float(row[5]) for row in rows] == [7.17 - 2 * math.pi, 2 * math.pi - 0.5]
    assert [p[3] for p in run_record(result, metrics, split)["trajectories"][0]["poses"]] == [
        round(7.17 - 2 * math.pi, 9), round(2 * math.pi - 0.5, 9)]


def test_a_copied_scenario_that_kept_the_name_cannot_overwrite_or_pass_for_the_real_runs(tmp_path, split,
                                                                                           scenario_copy):
    folder, data, write = scenario_copy("split")
    same = scenario_digest(gp.load(write()))
    assert same == scenario_digest(split)  # an unchanged copy (other path, same content) is the same scenario
    data["planner"]["stationary_reward"] = 50.0
    other = gp.load(write())
    assert other.name == "split" and scenario_digest(other) != scenario_digest(split)
    result, metrics = _plan(split)
    write_run(tmp_path / "o", run_record(result, metrics, split), result)
    assert check_same_scenario(tmp_path / "o", "split-sequential-0", scenario_digest(split), "split")
    assert not check_same_scenario(tmp_path / "o", "split-sequential-1", scenario_digest(other), "copy")
    with pytest.raises(InputError, match=r"split-sequential-0.json holds a run of another scenario with the same "
                                         r"name \(scenario digest [0-9a-f]{12}; copy is [0-9a-f]{12}\): give the "
                                         r"scenario its own name") as e:
        check_same_scenario(tmp_path / "o", "split-sequential-0", scenario_digest(other), "copy")
    assert e.value.param == "out"
