"""``--executor ray`` on a real local Ray instance: the same runs as the local executor, written
into the same folder, resumable, and the connect-to-an-existing-cluster path (``--address``).

About 25 s on 2 cores: Ray takes ~5 s to start an instance, and every sweep renders for real.
Ray is in the dev extra, so these tests never skip: without Ray, the import below fails them.
(The hand-out order, shared with the local pool, is tested in test_runs_queue.py.)
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import ray

from greedy_perspectives.runs import TIMING_COLUMNS, make_tasks, sweep

ROOT = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.ray, pytest.mark.slow, pytest.mark.gl]


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("GREEDY_PERSPECTIVES_", "RAY_ADDRESS"))}
    env["RAY_USAGE_STATS_ENABLED"] = "0"
    env.update(extra)
    return env


def _cli(*args: str, cache: Path, **env: str) -> subprocess.CompletedProcess:
    r = subprocess.run([sys.executable, "-m", "greedy_perspectives", "--cache-dir", str(cache), *args], cwd=ROOT,
                       env=_env(**env), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"exit {r.returncode}\n{r.stdout}\n{r.stderr}"
    return r


def summary_without_timing(out: Path) -> list[dict]:
    with open(out / "summary.csv", newline="") as fh:
        return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in csv.DictReader(fh)]


def _chunk_pids(cache: Path) -> set[int]:
    """The processes that wrote the oracle cache: chunk file names end in ``-<pid>-<n>.gpc``."""
    return {int(p.stem.split("-")[-2]) for p in cache.rglob("*.gpc")}


def test_ray_sweep_summary_and_run_files_equal_the_local_executors_except_timing(tmp_path):
    sweep_args = ["sweep", "split", "merge", "--planner", "sequential", "--start", "0-1", "--workers", "2"]
    _cli(*sweep_args, "--out", str(tmp_path / "local"), cache=tmp_path / "cache-local")
    r = _cli(*sweep_args, "--out", str(tmp_path / "ray"), "--executor", "ray", cache=tmp_path / "cache-ray")
    assert "4 runs done, 0 already done (skipped), 0 failed" in r.stdout, r.stdout + r.stderr

    local, distributed = summary_without_timing(tmp_path / "local"), summary_without_timing(tmp_path / "ray")
    assert [(row["scenario"], row["start"]) for row in local] == [("merge", "0"), ("merge", "1"), ("split", "0"),
                                                                  ("split", "1")]
    assert distributed == local
    for stem in ("split-sequential-0", "split-sequential-1", "merge-sequential-0", "merge-sequential-1"):
        # the per-step CSV (view reward and every pose at every step) is byte-identical
        assert (tmp_path / "ray" / "runs" / f"{stem}.csv").read_bytes() == \
            (tmp_path / "local" / "runs" / f"{stem}.csv").read_bytes()
        rec = json.loads((tmp_path / "ray" / "runs" / f"{stem}.json").read_text())
        assert rec["group"] == "sweep" and rec["trajectories"]
    # the Ray workers used --cache-dir (passed on to them), from at most --workers long-lived
    # processes: each actor kept its oracle between the runs it was given
    pids = _chunk_pids(tmp_path / "cache-ray")
    assert 1 <= len(pids) <= 2, pids


@pytest.fixture(scope="module")
def ray_cluster():
    """A Ray instance started by this process (2 CPUs), standing for an existing cluster."""
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    ctx = ray.init(address="local", num_cpus=2, num_gpus=0, include_dashboard=False, log_to_driver=False)
    try:
        yield ctx.address_info["gcs_address"]
    finally:
        ray.shutdown()


def test_ray_sweep_resumes_on_an_existing_cluster_and_leaves_it_running(ray_cluster, tmp_path, monkeypatch):
    out = tmp_path / "out"
    monkeypatch.setenv("GREEDY_PERSPECTIVES_CACHE", str(tmp_path / "cache"))  # forwarded to the workers
    # in this process: Ray is already initialised, so the sweep uses it and does not shut it down
    report = sweep(make_tasks(["split"], ["sequential"], [0]), out, workers=2, executor="ray")
    assert report.ok and report.done == ["split-sequential-0"], report
    assert ray.is_initialized()
    first = out / "runs" / "split-sequential-0.json"
    stamp = first.stat().st_mtime_ns

    # a second driver (the CLI) connects with --address: start 0 is skipped, start 1 runs
    r = _cli("sweep", "split", "--start", "0-1", "--out", str(out), "--executor", "ray",
             "--address", ray_cluster, cache=tmp_path / "cache")
    assert "1 runs done, 1 already done (skipped), 0 failed" in r.stdout, r.stdout + r.stderr
    assert first.stat().st_mtime_ns == stamp, "a finished run is not recomputed"
    rows = summary_without_timing(out)
    assert [(row["scenario"], row["start"]) for row in rows] == [("split", "0"), ("split", "1")]
    # the cluster outlived the driver that connected to it
    assert ray.is_initialized() and ray.cluster_resources().get("CPU") == 2


def test_ray_executor_without_ray_installed_says_which_extra_to_install(tmp_path):
    code = ("import sys; sys.modules['ray'] = None; from greedy_perspectives.cli import main; "
            f"sys.argv = ['greedy-perspectives', 'sweep', 'split', '--start', '0', '--out', {str(tmp_path)!r}, "
            "'--executor', 'ray']; main()")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=_env(), capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "pip install 'greedy-perspectives[ray]'" in r.stderr and "Traceback" not in r.stderr


def test_ray_executor_with_an_unreachable_address_fails_at_once_in_one_line(tmp_path):
    # Ray itself would retry a wrong address for minutes; port 1 on the loopback refuses at once
    r = subprocess.run([sys.executable, "-m", "greedy_perspectives", "sweep", "split", "--start", "0", "--out",
                        str(tmp_path), "--executor", "ray", "--address", "127.0.0.1:1"], cwd=ROOT, env=_env(),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "error: cannot reach the Ray cluster at 127.0.0.1:1" in r.stderr and "Traceback" not in r.stderr
    assert not list((tmp_path / "runs").glob("*.json"))

