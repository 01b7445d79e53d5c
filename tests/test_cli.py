"""The command line: summaries, validation, exit code 2 and one-line errors for bad input."""

from __future__ import annotations

import subprocess
import sys

import yaml
from click.testing import CliRunner

from greedy_perspectives import __version__
from greedy_perspectives.cli import cli


def run(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def test_version():
    r = run("--version")
    assert r.exit_code == 0 and __version__ in r.output


def test_help_everywhere():
    for args in ([], ["scenario"], ["scenario", "show"], ["scenario", "validate"]):
        r = run(*args, "--help")
        assert r.exit_code == 0 and "Usage:" in r.output


def test_scenario_show_summarises_sizes_robots_actors_obstacles_and_starts():
    r = run("scenario", "show", "split")
    assert r.exit_code == 0
    out = r.output
    assert "30 x 30 cells of 1 m" in out
    assert "71 reach the flight altitude" in out
    assert "robots     4" in out and "actors     2" in out
    assert "10 configurations (starts.csv)" in out
    assert "0: (15,1,0) (12,3,7) (16,6,5) (19,3,1)" in out
    assert "map (y up" in out


def test_scenario_show_large_says_occlusions_only():
    r = run("scenario", "show", "large", "--no-map")
    assert r.exit_code == 0 and "0 reach the flight altitude (occlusions only, no collisions)" in r.output
    assert "map (y up" not in r.output


def test_validate_reports_each_file_and_exits_2_on_any_error(scenario_copy):
    folder, data, write = scenario_copy()
    data["world"]["horizon"] = "ten"
    bad = write()
    r = CliRunner().invoke(cli, ["scenario", "validate", "merge", str(bad)])
    assert r.exit_code == 2
    assert "ok: " in r.output and "merge: 4 robots, 2 actors, 17 steps, 10 start configurations" in r.output
    assert f"error: {bad}: world.horizon: expected an integer >= 1, got 'ten' (str)" in r.output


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
