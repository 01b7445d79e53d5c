"""REPORT.md's "under equal limits" section (report/limits.py): the table and the generated
verdicts from run records with known numbers."""

from __future__ import annotations

from greedy_perspectives.report.data import ReportData
from greedy_perspectives.report.limits import COLUMNS, column_stats, limits_section, limits_table, verdict


def rec(group: str, planner: str, start, value: float, env: int = 0, pairs: int = 0, lag=None,
        states=(100, 300), seconds: float = 1.0) -> dict:
    return {"group": group, "scenario": "split", "planner": planner, "compat": "paper", "start": start,
            "per_robot_view_reward": value, "env_collisions": env, "inter_robot_collisions": pairs,
            "info": {} if lag is None else {"slot_lag_mean_m": lag}, "states_explored": list(states),
            "robots": 3 if planner == "formation" else 2, "robots_counted": 2,
            "seconds": {"total": seconds}}


def split_data(formation: float = 1700.0, fast: tuple[float, float] = (1500.0, 1700.0)) -> ReportData:
    return ReportData([
        rec("main", "formation", None, formation, env=3, pairs=2),
        rec("limits", "formation-tracking", 0, 400.0, lag=6.0), rec("limits", "formation-tracking", 1, 600.0, lag=8.0),
        rec("limits-fast", "formation-tracking", 0, 900.0, lag=3.0),
        rec("main", "sequential", 0, 1300.0, seconds=2.0), rec("main", "sequential", 1, 1500.0, seconds=4.0),
        rec("limits-fast", "sequential", 0, fast[0], states=(400, 800), seconds=6.0),
        rec("limits-fast", "sequential", 1, fast[1], states=(400, 800), seconds=12.0)])


def test_column_stats_aggregate_the_runs_of_each_column():
    st = column_stats(split_data(), "split")
    assert list(st) == [k for k, *_ in COLUMNS]
    assert st["feasible"] == {"mean": 500.0, "std": 100.0, "n": 2, "env": 0, "pairs": 0, "lag": 7.0,
                              "states": 200.0, "seconds": 1.0, "flown": 2, "counted": 2}
    assert st["formation"]["env"] == 3 and st["formation"]["pairs"] == 2 and st["formation"]["lag"] is None
    assert st["sequential-fast"]["states"] == 600.0 and st["sequential-fast"]["seconds"] == 9.0
    assert column_stats(split_data(), "large") == {k: {} for k, *_ in COLUMNS}


def test_verdict_when_the_formation_wins_only_by_leaving_the_limits():
    text = verdict("split", column_stats(split_data(formation=1700.0), "split"))
    assert text == ("**Split:** sequential planning with fast motion wins under equal limits (1600.0); the formation "
                    "as the paper scores 6.2% more (1700.0) only by leaving the limits: it ignores the motion model; "
                    "3 robot-steps in obstacles and 2 same-cell pairs; it flies 3 robots for the 2 counted; fast "
                    "motion moves sequential planning by +14.3%, and the formation flown under the paper's motion "
                    "ends -64.3% against sequential planning (its robots lag their slots by 7.0 m).")


def test_verdict_names_only_the_limits_the_formation_leaves():
    data = split_data()
    for r in data.runs:
        if r["planner"] == "formation":
            r.update(env_collisions=0, inter_robot_collisions=0, robots=2)
    text = verdict("split", column_stats(ReportData(data.runs), "split"))
    assert "only by leaving the limits: it ignores the motion model; fast motion" in text


def test_verdict_when_a_feasible_plan_beats_the_formation_and_ties_go_to_column_order():
    # sequential fast 1400 ties with sequential (paper) 1400: the earlier column wins
    text = verdict("split", column_stats(split_data(formation=1000.0, fast=(1300.0, 1500.0)), "split"))
    assert text.startswith("**Split:** sequential planning wins under equal limits (1400.0), 28.6% above even the "
                           "formation as the paper (1000.0); fast motion moves sequential planning by +0.0%")


def test_verdict_and_table_with_no_runs_say_not_run():
    assert verdict("large", column_stats(split_data(), "large")) == "**Large:** not run."
    table = limits_table(split_data())
    assert table.header[1:] == [label for _, label, *_ in COLUMNS]
    large = [row for row in table.rows if row[0] == "Large"][0]
    assert large[1:] == [["not run"]] * len(COLUMNS)
    split = [row for row in table.rows if row[0] == "Split"][0]
    assert split[2] == ["500.0 ± 100.0 (n=2)", "collisions: 0 env, 0 pairs", "slot lag 7.0 m"]


def test_section_has_the_table_a_verdict_per_scenario_and_the_cost_table():
    lines = limits_section(split_data())
    assert lines[0] == "## Who wins under equal limits"
    assert sum(1 for line in lines if line.startswith("- **")) == 5
    text = "\n".join(lines)
    assert "| Split | 200 states/robot, 3.00 s | 600 states/robot, 9.00 s | ×3.00 states, ×3.00 time |" in text
