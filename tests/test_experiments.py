"""Sweeps: resumable, parallel, deterministic; failures reported without stopping the others."""

from __future__ import annotations

import csv
import json

import pytest
from click.testing import CliRunner

from greedy_perspectives import experiments as E
from greedy_perspectives.cli import cli


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A fresh oracle cache for this test and the worker processes it spawns."""
    path = tmp_path / "cache"
    monkeypatch.setenv("GREEDY_PERSPECTIVES_CACHE", str(path))
    return path


def _summary_without_timing(out):
    with open(out / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    return [{k: v for k, v in r.items() if k not in E.TIMING_COLUMNS} for r in rows]


def test_sweep_skips_finished_runs_and_force_recomputes_them(tmp_path, cache):
    tasks = E.make_tasks(["split"], ["sequential", "formation"], [0, 1])
    first = E.sweep(tasks, tmp_path / "out", workers=1)
    assert sorted(first.done) == ["split-formation", "split-sequential-0", "split-sequential-1"]
    again = E.sweep(tasks, tmp_path / "out", workers=1)
    assert again.done == [] and sorted(again.skipped) == sorted(first.done)
    forced = E.sweep(tasks, tmp_path / "out", workers=1, force=True)
    assert sorted(forced.done) == sorted(first.done)


def test_a_killed_sweep_resumes_with_only_the_missing_runs(tmp_path, cache):
    tasks = E.make_tasks(["split"], ["sequential"], [0, 1, 2])
    out = tmp_path / "out"
    E.sweep(tasks, out, workers=1)
    runs = E.run_dir(out)
    before = json.loads((runs / "split-sequential-1.json").read_text())
    # a kill in the middle of run 1: its JSON never appeared, a temporary file was left behind
    (runs / "split-sequential-1.json").unlink()
    (runs / ".split-sequential-1.json.abc.part").write_text("{half")
    resumed = E.sweep(tasks, out, workers=1)
    assert resumed.done == ["split-sequential-1"] and len(resumed.skipped) == 2
    assert not list(runs.glob(".*.part"))
    after = json.loads((runs / "split-sequential-1.json").read_text())
    for key in ("view_reward", "objective", "per_robot_view_reward", "trajectories", "collision_rate"):
        assert after[key] == before[key]


def test_two_sweeps_with_two_workers_give_identical_results_apart_from_timing(tmp_path, cache):
    tasks = E.make_tasks(["split", "corridor"], ["sequential", "nocol"], [0, 1])
    a, b = tmp_path / "a", tmp_path / "b"
    ra = E.sweep(tasks, a, workers=2)
    rb = E.sweep(tasks, b, workers=1)
    assert ra.ok and rb.ok and len(ra.done) == len(tasks) == len(rb.done)
    E.write_summary(a)
    E.write_summary(b)
    assert _summary_without_timing(a) == _summary_without_timing(b)
    for path in sorted(E.run_dir(a).glob("*.csv")):
        assert path.read_bytes() == (E.run_dir(b) / path.name).read_bytes()


def test_a_failed_run_is_reported_the_others_finish_and_the_exit_code_is_1(tmp_path, cache, scenario_copy):
    folder, data, write = scenario_copy("split")
    del data["formation"]  # the formation planner cannot run on this scenario
    path = write()
    out = tmp_path / "out"
    r = CliRunner().invoke(cli, ["sweep", str(path), "--planner", "formation", "--planner", "sequential",
                                 "--start", "0", "--out", str(out), "--workers", "1"])
    assert r.exit_code == 1
    assert "1 runs done, 0 already done (skipped), 1 failed" in r.output
    assert "FAILED split-formation: ValueError: scenario 'split' has no formation section" in r.output
    assert (E.run_dir(out) / "split-sequential-0.json").is_file()
    with open(out / "summary.csv") as fh:
        assert [row["planner"] for row in csv.DictReader(fh)] == ["sequential"]


def test_reproduce_narrowed_to_one_scenario_writes_the_report_and_tables(tmp_path, cache):
    out = tmp_path / "rep"
    r = CliRunner().invoke(cli, ["reproduce", "--only", "split", "--starts", "0", "--no-scaling", "--no-figures",
                                 "--out", str(out), "--workers", "1"])
    assert r.exit_code == 0, r.output
    text = (out / "REPORT.md").read_text()
    assert "Table II" in text and "Split" in text
    assert (out / "tables").is_dir() and list((out / "tables").glob("*.tex"))
    groups = {row["group"] for row in csv.DictReader(open(out / "summary.csv"))}
    assert groups == {"main", "quirks", "round-robin"}


def test_reproduce_rejects_an_unknown_scenario_with_exit_code_2(tmp_path):
    r = CliRunner().invoke(cli, ["reproduce", "--only", "spilt", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "unknown scenario(s) spilt" in r.output


def test_reproduce_tasks_cover_the_papers_experiments():
    tasks = E.reproduce_tasks()
    by = {}
    for t in tasks:
        by.setdefault(t.group, []).append(t)
    main = by["main"]
    assert {(t.scenario, t.planner, t.compat) for t in main} >= {
        (s, p, c) for s in E.PAPER_SCENARIOS for p in ("sequential", "nocol", "formation") for c in ("paper", "authors-code")}
    assert len([t for t in main if t.planner == "sequential" and t.compat == "paper"]) == 50
    scaling = by["scaling"]
    assert {t.robots for t in scaling} == set(range(1, 19)) and len(scaling) == 180
    assert all(t.fresh_cache and t.scenario == "large" for t in scaling)
    assert {t.scenario for t in by["round-robin"]} == {"split", "corridor"}
