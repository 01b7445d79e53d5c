"""The command line's top level: version, help, one-line errors with exit 2, global options passed
as arguments (never through the environment), and -v/-q logging."""

from __future__ import annotations

import logging
import os
import subprocess
import sys

import pytest
from click.testing import CliRunner

from greedy_perspectives import __version__
from greedy_perspectives.cli import cli

COMMANDS = ([], ["scenario"], ["scenario", "show"], ["scenario", "validate"], ["doctor"], ["render"], ["plan"],
            ["sweep"], ["reproduce"], ["serve"], ["bench"], ["bench", "render"], ["bench", "plan"],
            ["bench", "service"], ["bench", "all"], ["bench", "altitude"], ["bench", "executors"], ["study"],
            ["study", "exact"], ["study", "altitude"], ["study", "receding"])


def run(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def test_version():
    r = run("--version")
    assert r.exit_code == 0 and __version__ in r.output


@pytest.mark.parametrize("args", COMMANDS, ids=lambda a: " ".join(a) or "top")
def test_help_everywhere(args):
    r = run(*args, "--help")
    assert r.exit_code == 0 and "Usage:" in r.output


def test_help_shows_the_registry_planners_and_the_default_port():
    assert "[sequential|nocol|round-robin|formation|exact|receding|formation-tracking]" in run("plan", "--help").output
    assert "[default: 8765; 0<=x<=65535]" in run("serve", "--help").output


def test_console_script_bad_input_is_one_line_exit_2_no_traceback(scenario_copy):
    folder, data, write = scenario_copy()
    data["actors"][1]["trajectory"].pop()
    bad = write()
    p = subprocess.run([sys.executable, "-m", "greedy_perspectives", "scenario", "show", str(bad)],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stderr.strip() == f"error: {bad}: actors[1].trajectory: 14 poses, horizon is 15"
    assert "Traceback" not in p.stderr and p.stdout == ""


def test_missing_scenario_name_exit_2():
    r = CliRunner().invoke(cli, ["scenario", "show", "spilt"])
    assert r.exit_code == 2
    assert "error: spilt: no such file or shipped scenario (did you mean 'split'?)" in r.output


@pytest.mark.gl
def test_cache_dir_and_gl_reach_the_api_without_touching_the_environment(tmp_path, monkeypatch):
    monkeypatch.delenv("GREEDY_PERSPECTIVES_CACHE", raising=False)
    monkeypatch.delenv("GREEDY_PERSPECTIVES_GL", raising=False)
    ours = lambda: {k: v for k, v in os.environ.items() if k.startswith("GREEDY_PERSPECTIVES_") or k == "RAY_ADDRESS"}  # noqa: E731
    before = ours()
    cache = tmp_path / "cache"
    r = CliRunner().invoke(cli, ["--cache-dir", str(cache), "plan", "merge", "--planner", "formation"])
    assert r.exit_code == 0, r.output
    assert list(cache.rglob("*.gpc")), "the plan's oracle wrote its cache under --cache-dir"
    r = CliRunner().invoke(cli, ["--gl", "osmesa", "doctor", "--seconds", "0.1"])
    assert r.exit_code == 0, r.output
    assert "selected: osmesa: " in r.stdout
    assert ours() == before  # (the GL layer itself may set Mesa's EGL_PLATFORM, LP_NUM_THREADS)


@pytest.mark.gl
def test_quiet_hides_progress_verbose_adds_debug_and_the_logging_state_is_restored(tmp_path):
    logger = logging.getLogger("greedy_perspectives")
    level, handlers = logger.level, list(logger.handlers)
    common = ["--cache-dir", str(tmp_path / "cache")]
    sweep = ["sweep", "merge", "--planner", "formation", "--workers", "1", "--force", "--out", str(tmp_path / "o")]
    loud = CliRunner().invoke(cli, [*common, *sweep])
    quiet = CliRunner().invoke(cli, [*common, "-q", *sweep])
    assert loud.exit_code == quiet.exit_code == 0
    assert "1 runs" in loud.stderr and quiet.stderr == ""  # the progress bar's label
    assert loud.stdout.startswith("1 runs done") and quiet.stdout.startswith("1 runs done")
    plan = ["plan", "merge", "--planner", "formation"]
    verbose = CliRunner().invoke(cli, [*common, "-v", *plan])
    normal = CliRunner().invoke(cli, [*common, *plan])
    assert f"plan merge: oracle cache {tmp_path / 'cache'}" in verbose.stderr and normal.stderr == ""
    assert (logger.level, logger.handlers) == (level, handlers)
