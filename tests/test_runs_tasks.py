"""runs.tasks: the task lists of sweep and reproduce, and what is left to do."""

from __future__ import annotations

import json

import pytest

from greedy_perspectives.runs.inputs import InputError
from greedy_perspectives.runs.limits import limits_tasks, study_tasks
from greedy_perspectives.runs.tasks import PAPER_SCENARIOS, Task, load_name, make_tasks, pending, reproduce_tasks


def test_make_tasks_is_the_cross_product_in_order_with_one_formation_run_per_compat():
    tasks = make_tasks(["split", "merge"], ["sequential", "formation"], [1, 0, 99], ("paper", "authors-code"), "g")
    assert [(t.scenario, t.planner, t.start, t.compat) for t in tasks] == [
        ("split", "sequential", 1, "paper"), ("split", "sequential", 0, "paper"),
        ("split", "sequential", 1, "authors-code"), ("split", "sequential", 0, "authors-code"),
        ("split", "formation", None, "paper"), ("split", "formation", None, "authors-code"),
        ("merge", "sequential", 1, "paper"), ("merge", "sequential", 0, "paper"),
        ("merge", "sequential", 1, "authors-code"), ("merge", "sequential", 0, "authors-code"),
        ("merge", "formation", None, "paper"), ("merge", "formation", None, "authors-code")]
    assert {t.group for t in tasks} == {"g"}  # start 99 does not exist: dropped
    assert len(make_tasks(["split"], ["nocol"])) == 10  # starts None: every start


def test_task_stems_use_the_scenarios_own_name():
    assert Task("scenarios/split", "sequential", 2, robots=3).stem("split") == "split-sequential-k03-2"
    assert load_name("split") == "split"


def test_reproduce_tasks_cover_the_papers_experiments():
    tasks = reproduce_tasks()
    by: dict[str, list[Task]] = {}
    for t in tasks:
        by.setdefault(t.group, []).append(t)
    main = by["main"]
    assert {(t.scenario, t.planner, t.compat) for t in main} >= {
        (s, p, c) for s in PAPER_SCENARIOS for p in ("sequential", "nocol", "formation")
        for c in ("paper", "authors-code")}
    assert len([t for t in main if t.planner == "sequential" and t.compat == "paper"]) == 50
    scaling = by["scaling"]
    # one task per start plans all 18 robots and writes the runs of 1..18 (test_runs_worker.py)
    assert [(t.start, t.robots) for t in scaling] == [(k, 18) for k in range(10)]
    assert all(t.fresh_cache and t.prefixes and t.scenario == "large" for t in scaling)
    assert [t.stem("large") for t in scaling[:2]] == ["large-sequential-k18-0", "large-sequential-k18-1"]
    assert {t.scenario for t in by["round-robin"]} == {"split", "corridor"}


def test_reproduce_tasks_narrowed_to_one_scenario_and_start():
    tasks = reproduce_tasks(["split"], [0], scaling=True)  # scaling needs large: none
    assert {t.scenario for t in tasks} == {"split"} and {t.start for t in tasks} == {0, None}
    assert {t.group for t in tasks} == {"main", "quirks", "round-robin"}


def test_limits_tasks_and_their_stems():
    tasks = limits_tasks(["split"], [0, 1])
    assert [(t.group, t.planner, t.start, t.motion) for t in tasks] == [
        ("limits", "formation-tracking", 0, "paper"), ("limits", "formation-tracking", 1, "paper"),
        ("limits-fast", "sequential", 0, "fast"), ("limits-fast", "sequential", 1, "fast"),
        ("limits-fast", "formation-tracking", 0, "fast"), ("limits-fast", "formation-tracking", 1, "fast")]
    assert [t.stem("split") for t in tasks[2:4]] == ["split-sequential-0-motion-fast", "split-sequential-1-motion-fast"]
    assert tasks[0].stem("split") == "split-formation-tracking-0"
    assert len(limits_tasks()) == 5 * 10 * 3
    # study limits alone: the main runs the table compares with, as reproduce names them
    main = [t for t in study_tasks(["split"], [0]) if t.group == "main"]
    assert [(t.planner, t.start, t.compat) for t in main] == [("sequential", 0, "paper"), ("formation", None, "paper")]
    assert {t.stem("split") for t in main} <= {t.stem("split") for t in reproduce_tasks(["split"], [0])}


def test_pending_checks_a_motion_variant_against_its_own_digest(tmp_path):
    from greedy_perspectives.runs.record import scenario_digest
    from greedy_perspectives.runs.variants import fast_motion
    from greedy_perspectives.scenario import load

    (tmp_path / "runs").mkdir()
    task = limits_tasks(["split"], [0])[1]  # sequential, fast motion
    (tmp_path / "runs" / "split-sequential-0-motion-fast.json").write_text(
        json.dumps({"scenario_digest": scenario_digest(fast_motion(load("split")))}))
    assert pending([task], tmp_path) == ([], ["split-sequential-0-motion-fast"])
    (tmp_path / "runs" / "split-sequential-0-motion-fast.json").write_text(
        json.dumps({"scenario_digest": scenario_digest(load("split"))}))  # the paper motion's digest: another scenario
    with pytest.raises(InputError, match="another scenario"):
        pending([task], tmp_path)


def test_pending_skips_runs_whose_json_exists_unless_forced(tmp_path):
    tasks = make_tasks(["split"], ["sequential"], [0, 1])
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "split-sequential-1.json").write_text("{}")
    (tmp_path / "runs" / "split-sequential-0.csv").write_text("")  # a CSV alone is not a finished run
    todo, done = pending(tasks, tmp_path)
    assert [t.start for t in todo] == [0] and done == ["split-sequential-1"]
    todo, done = pending(tasks, tmp_path, force=True)
    assert todo == tasks and done == []


def test_pending_refuses_a_run_file_of_another_scenario_with_the_same_name(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "split-sequential-0.json").write_text(json.dumps({"scenario_digest": "0123456789ab"}))
    tasks = make_tasks(["split"], ["sequential"], [0, 1])
    for force in (False, True):  # --force would overwrite it: refused too
        with pytest.raises(InputError, match="holds a run of another scenario with the same name"):
            pending(tasks, tmp_path, force=force)
    (runs / "split-sequential-0.json").write_text(json.dumps({"scenario": "split"}))  # before digests: taken
    todo, done = pending(tasks, tmp_path)
    assert done == ["split-sequential-0"] and len(todo) == 1
