"""runs.sweep: resumable, parallel, deterministic; the oracle cache folder reaches every worker."""

from __future__ import annotations

import csv
import json
import logging
import re

import pytest

from greedy_perspectives.runs import TIMING_COLUMNS, make_tasks, run_dir, sweep, write_summary
from greedy_perspectives.runs.sweep import _duration

pytestmark = [pytest.mark.gl, pytest.mark.slow]


def _summary_without_timing(out):
    with open(out / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def test_sweep_skips_finished_runs_and_force_recomputes_them(tmp_path):
    tasks = make_tasks(["split"], ["sequential", "formation"], [0, 1])
    cache = tmp_path / "cache"
    seen = []
    first = sweep(tasks, tmp_path / "out", workers=1, cache_dir=cache, progress=lambda *a: seen.append(a))
    assert sorted(first.done) == ["split-formation", "split-sequential-0", "split-sequential-1"]
    assert seen[0] == (0, 3, "") and [s[:2] for s in seen[1:]] == [(1, 3), (2, 3), (3, 3)]
    assert list(cache.rglob("*.gpc")), "the oracle cache went to cache_dir"
    again = sweep(tasks, tmp_path / "out", workers=1, cache_dir=cache)
    assert again.done == [] and sorted(again.skipped) == sorted(first.done)
    forced = sweep(tasks, tmp_path / "out", workers=1, force=True, cache_dir=cache)
    assert sorted(forced.done) == sorted(first.done)


def test_a_killed_sweep_resumes_with_only_the_missing_runs(tmp_path):
    tasks = make_tasks(["split"], ["sequential"], [0, 1, 2])
    out, cache = tmp_path / "out", tmp_path / "cache"
    sweep(tasks, out, workers=1, cache_dir=cache)
    runs = run_dir(out)
    before = json.loads((runs / "split-sequential-1.json").read_text())
    # a kill in the middle of run 1: its JSON never appeared, a temporary file was left behind
    (runs / "split-sequential-1.json").unlink()
    (runs / ".split-sequential-1.json.abc.part").write_text("{half")
    resumed = sweep(tasks, out, workers=1, cache_dir=cache)
    assert resumed.done == ["split-sequential-1"] and len(resumed.skipped) == 2
    assert not list(runs.glob(".*.part"))
    after = json.loads((runs / "split-sequential-1.json").read_text())
    for key in ("view_reward", "objective", "per_robot_view_reward", "trajectories", "collision_rate"):
        assert after[key] == before[key]


def test_two_sweeps_with_two_workers_give_identical_results_apart_from_timing(tmp_path):
    # separate oracle caches: the second sweep renders every view itself instead of reading the first's
    tasks = make_tasks(["split", "corridor"], ["sequential", "nocol"], [0, 1])
    a, b = tmp_path / "a", tmp_path / "b"
    ra = sweep(tasks, a, workers=2, cache_dir=tmp_path / "cache-a")
    rb = sweep(tasks, b, workers=1, cache_dir=tmp_path / "cache-b")
    assert ra.ok and rb.ok and len(ra.done) == len(tasks) == len(rb.done)
    for out in (a, b):
        misses = [json.loads(p.read_text())["cache"]["misses"] for p in sorted((out / "runs").glob("*.json"))]
        assert len(misses) == len(tasks) and sum(misses) > 0, misses  # each sweep rendered
    write_summary(a)
    write_summary(b)
    assert _summary_without_timing(a) == _summary_without_timing(b)
    for path in sorted(run_dir(a).glob("*.csv")):
        assert path.read_bytes() == (run_dir(b) / path.name).read_bytes()
    # the spawned worker processes wrote the cache given as an argument (chunk names end in -<pid>-<n>)
    assert len({p.stem.split("-")[-2] for p in (tmp_path / "cache-a").rglob("*.gpc")}) >= 2


def test_a_sweep_logs_progress_lines_with_done_total_failed_and_an_eta(tmp_path, caplog, scenario_copy):
    folder, data, write = scenario_copy("split")
    del data["formation"]  # the formation run fails
    tasks = make_tasks([str(write())], ["formation", "sequential"], [0])
    with caplog.at_level(logging.INFO, logger="greedy_perspectives.runs"):
        report = sweep(tasks, tmp_path / "out", workers=1, cache_dir=tmp_path / "cache", log_every=0)
    assert len(report.failed) == 1
    lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("progress:")]
    assert len(lines) == 2, lines
    assert re.fullmatch(r"progress: 1/2 runs done, [01] failed, [\d a-z]+ elapsed, ETA [\d a-z]+", lines[0]), lines
    assert re.fullmatch(r"progress: 2/2 runs done, 1 failed, [\d a-z]+ elapsed, done", lines[1]), lines
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="greedy_perspectives.runs"):
        sweep(tasks, tmp_path / "out2", workers=1, cache_dir=tmp_path / "cache", log_every=None)
    assert not [r for r in caplog.records if r.getMessage().startswith("progress:")]


@pytest.mark.parametrize("seconds,text", [(0.4, "0 s"), (59.4, "59 s"), (61, "1 min 01 s"), (3725, "1 h 02 min")])
def test_progress_durations(seconds, text):
    assert _duration(seconds) == text
