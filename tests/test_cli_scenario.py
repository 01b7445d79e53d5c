"""``scenario show`` and ``scenario validate``: summaries, validation, exit code 2 on any error."""

from __future__ import annotations

from click.testing import CliRunner

from greedy_perspectives.cli import cli


def run(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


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
