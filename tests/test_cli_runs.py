"""``plan``, ``sweep`` and ``reproduce`` on the command line: the table, ``--json``, the files,
failures reported with exit code 1, usage errors with exit code 2."""

from __future__ import annotations

import csv
import json
import re

import pytest
from click.testing import CliRunner

from greedy_perspectives.cli import cli
from greedy_perspectives.cli.runs import PLAN_HEAD, _mean_row, plan_row

pytestmark = pytest.mark.gl


@pytest.fixture
def cache(tmp_path):
    """``--cache-dir`` options for a fresh oracle cache."""
    return ["--cache-dir", str(tmp_path / "cache")]


def test_plan_prints_the_header_a_row_per_run_and_where_it_wrote(tmp_path, cache):
    out = tmp_path / "o"
    r = CliRunner().invoke(cli, [*cache, "plan", "merge", "--planner", "formation", "--out", str(out)])
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[:2] == ["merge: formation (paper), 4 robots, 2 actors, 17 steps", PLAN_HEAD]
    rec = json.loads((out / "merge-formation.json").read_text())
    # objective 92880.7 since the depth-tie rule (an actor face wins against a coplanar map face,
    # issue 16): 92878.7 before, per-robot view reward 1365.863 -> 1365.892
    assert lines[2] == plan_row(rec) and re.match(r"^    -       1365\.9    2    1     1     92880\.7 ", lines[2])
    assert lines[3:] == [f"wrote 1 run(s) to {out}"] and r.stderr == ""


def test_plan_json_prints_exactly_the_record_it_writes(tmp_path, cache):
    out = tmp_path / "o"
    r = CliRunner().invoke(cli, [*cache, "plan", "merge", "--planner", "formation", "--json", "--out", str(out)])
    assert r.exit_code == 0, r.output
    text = (out / "merge-formation.json").read_text()
    assert r.stdout == json.dumps(json.loads(text), sort_keys=True) + "\n"


def test_plan_with_two_render_processes_prints_the_same_run(tmp_path):
    def run(procs: str) -> dict:
        r = CliRunner().invoke(cli, ["--cache-dir", str(tmp_path / procs), "plan", "split", "--json",
                                     "--render-processes", procs])
        assert r.exit_code == 0, r.output
        return json.loads(r.stdout)

    one, two, auto = run("1"), run("2"), run("auto")
    timing = {k for k in one if "seconds" in k or k in ("timings", "wall_seconds")}
    assert {k: v for k, v in one.items() if k not in timing} == {k: v for k, v in two.items() if k not in timing}
    assert {k: v for k, v in one.items() if k not in timing} == {k: v for k, v in auto.items() if k not in timing}
    assert one["per_robot_view_reward"] > 0


def test_the_mean_row_over_several_starts():
    recs = [{"per_robot_view_reward": 1.0, "collision_rate": 0}, {"per_robot_view_reward": 2.0, "collision_rate": 1}]
    assert _mean_row(recs) == " mean          1.5  0.5   (pstdev 0.5 over 2 starts)"


@pytest.mark.parametrize("args,error", [
    (["--start", "12"], "Error: Invalid value for --start: start configurations are 0..9; got '12'"),
    (["--start", "a-b"], "Error: Invalid value for --start: expected 'all', K, K-L or K,L,...; got 'a-b'"),
    (["--planner", "greedy"], "Error: Invalid value for '--planner': 'greedy' is not one of"),
    (["--render-processes", "3"], "Error: Invalid value for '--render-processes': '3' is not one of 'auto', '1', '2'."),
])
def test_plan_usage_errors_exit_2_and_name_the_option(args, error):
    r = CliRunner().invoke(cli, ["plan", "split", *args])
    assert r.exit_code == 2 and error in r.stderr and r.stdout == ""
    assert r.stderr.startswith("Usage: cli plan [OPTIONS] SCENARIO")  # (CliRunner names the program "cli")


def test_the_formation_on_a_scenario_without_one_is_a_usage_error(scenario_copy):
    folder, data, write = scenario_copy("split")
    del data["formation"]
    r = CliRunner().invoke(cli, ["plan", str(write()), "--planner", "formation"])
    assert r.exit_code == 2 and "Error: scenario 'split' has no formation section" in r.stderr


@pytest.mark.slow
def test_a_failed_run_is_reported_the_others_finish_and_the_exit_code_is_1(tmp_path, cache, scenario_copy):
    folder, data, write = scenario_copy("split")
    del data["formation"]  # the formation planner cannot run on this scenario
    path = write()
    out = tmp_path / "out"
    r = CliRunner().invoke(cli, [*cache, "sweep", str(path), "--planner", "formation", "--planner", "sequential",
                                 "--start", "0", "--out", str(out), "--workers", "1"])
    assert r.exit_code == 1
    assert "1 runs done, 0 already done (skipped), 1 failed" in r.stdout
    assert "FAILED split-formation: ValueError: scenario 'split' has no formation section" in r.stderr
    assert (out / "runs" / "split-sequential-0.json").is_file()
    with open(out / "summary.csv") as fh:
        assert [row["planner"] for row in csv.DictReader(fh)] == ["sequential"]


@pytest.mark.slow
def test_reproduce_narrowed_to_one_scenario_writes_the_report_tables_and_honest_output(tmp_path, cache):
    """The `make demo` command: progress lines without a terminal, a line per figure written and
    none for the others, `report:` once, the whole command's wall time, one start too few to judge."""
    out = tmp_path / "rep"
    # --only: repeated and comma-separated, any case, duplicates once
    r = CliRunner().invoke(cli, [*cache, "reproduce", "--only", "Split", "--only", "split,SPLIT", "--starts", "0",
                                 "--no-scaling", "--no-limits", "--no-exact", "--no-receding", "--out", str(out),
                                 "--workers", "1"])
    assert r.exit_code == 0, r.output
    assert r.stdout.splitlines()[-1] == f"report: {out / 'REPORT.md'}"
    assert r.output.count("REPORT.md") == 1  # "report: ..." once, not also in the log
    assert re.search(r"^progress: 12/12 runs done, 0 failed, [\d a-z]+ elapsed, done$", r.stderr, re.M), r.stderr
    figures = re.findall(r"^figure (\S+): (.*)$", r.stderr, re.M)
    assert figures and all((out / path).is_file() for _, path in figures), figures
    assert {name for name, _ in figures} >= {"scenarios", "results_normalised", "split_gif"}
    assert not {"scaling", "large_gif", "forest_gif"} & {name for name, _ in figures}
    text = (out / "REPORT.md").read_text()
    assert "Table II" in text and "Split" in text
    assert "Receding study: not run" in text and not (out / "receding").exists()  # --no-receding
    wall = re.search(r"^- \*\*Wall time:\*\* ([\d.]+) s (?:\([\d.]+ min\) )?in all \(([\d.]+) s for the sweep;",
                     text, re.M)
    assert wall and float(wall[1]) > float(wall[2]), text[:1500]
    assert "🔸 not enough runs to judge" in text and "(from 1 start(s); at least 3 needed)" in text
    assert not re.search(r"^\| ❌ does not hold \|[^\n]*\| r_c: Split", text, re.M)  # r_c 0.0 from one start
    assert (out / "tables").is_dir() and list((out / "tables").glob("*.tex"))
    groups = {row["group"] for row in csv.DictReader(open(out / "summary.csv"))}
    assert groups == {"main", "quirks", "round-robin"}  # the altitude study's runs are apart, in altitude/runs
    assert len(list((out / "altitude" / "runs").glob("*.json"))) == 2
    assert "## Altitude as a decision (issue 16)" in text and "| Split | 1 |" in text


def test_reproduce_rejects_an_unknown_scenario_with_exit_code_2(tmp_path):
    r = CliRunner().invoke(cli, ["reproduce", "--only", "spilt", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "unknown scenario(s) spilt" in r.output
    assert "Invalid value for --only" in r.stderr and not (tmp_path / "x").exists()


def test_reproduce_only_takes_repeated_and_comma_separated_names_alike(tmp_path):
    for only in (["--only", "split,Spilt"], ["--only", "split", "--only", "Spilt"]):
        r = CliRunner().invoke(cli, ["reproduce", *only, "--out", str(tmp_path / "x")])
        assert r.exit_code == 2 and "unknown scenario(s) spilt" in r.stderr, r.output
