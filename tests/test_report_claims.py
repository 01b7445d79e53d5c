"""report.claims: one check per claim of the paper, each from synthetic runs with known verdicts."""

from __future__ import annotations

import pytest

from greedy_perspectives import paper
from greedy_perspectives.report.claims import (
    CHECKS,
    FAILS,
    HOLDS,
    NOTRUN_MARK,
    Evidence,
    check_collide,
    check_constraints,
    check_diminishing,
    check_forest,
    check_gain,
    check_linear,
    check_no_collisions,
    check_similar,
    check_slows,
    check_traj,
    claims,
    claims_table,
)
from greedy_perspectives.report.data import NOT_RUN, ReportData, scaling_rows
from greedy_perspectives.report.tables import table_ii_cells
from tests.report_support import record


def evidence(runs, mode="paper", scaling=None, traj=None) -> Evidence:
    data = ReportData(runs)
    return Evidence(data, mode, table_ii_cells(data, mode), scaling if scaling is not None else scaling_rows(data),
                    traj)


def main_runs(s, form=None, seq=None, noc=None, mode="paper", **kw):
    runs = [] if form is None else [record(s, "formation", mode, None, per=form)]
    runs += [] if seq is None else [record(s, "sequential", mode, 0, per=seq, **kw)]
    runs += [] if noc is None else [record(s, "nocol", mode, 0, per=noc, collision_rate=kw.get("rc", 1.0))]
    return runs


def test_the_checklist_covers_every_claim_of_the_paper_in_the_documented_order():
    cl = claims(ReportData([]))
    assert {c.key for c in cl} == set(paper.CLAIMS)
    per_mode = [c.__name__ for c in CHECKS[0][1]]
    assert [(c.key, c.mode) for c in cl] == (
        [(n[len("check_"):], m) for m in ("authors-code", "paper") for n in per_mode]
        + [("diminishing", "paper"), ("linear", "paper"), ("slows", "paper"), ("traj", "authors-code"),
           ("traj", "paper")])
    assert all(c.status == NOTRUN_MARK and c.holds is None for c in cl)
    assert [r[0] for r in claims_table(cl).rows] == [NOTRUN_MARK] * len(cl)


def test_gain_holds_when_sequential_beats_formation_everywhere_by_the_papers_average():
    g = paper.SEQ_VS_FORMATION_GAIN_PCT / 100
    runs = [r for s in paper.SEQ_VS_FORMATION_SCENARIOS for r in main_runs(s, form=100.0, seq=100.0 * (1 + g))]
    c = check_gain(evidence(runs))
    assert c.status == HOLDS and c.ours.startswith(f"{100 * g:+.1f}% on average") and "better in 3/3" in c.ours
    runs[-1]["per_robot_view_reward"] = 99.0  # Forest: Sequential below Formation
    assert check_gain(evidence(runs)).status == FAILS
    assert check_gain(evidence(runs[:2])).ours == NOT_RUN


def test_forest_gain_within_three_points_of_18_percent():
    assert check_forest(evidence(main_runs("forest", form=100.0, seq=120.0))).status == HOLDS
    c = check_forest(evidence(main_runs("forest", form=100.0, seq=122.0)))
    assert c.status == FAILS and c.ours == "+22.0%"


def test_similar_needs_both_planners_within_5_percent_of_formation_in_split_and_large():
    runs = main_runs("split", form=100.0, seq=104.0, noc=96.0) + main_runs("large", form=50.0, seq=51.0, noc=50.0)
    c = check_similar(evidence(runs))
    assert c.status == HOLDS and c.ours == "Split: w/o -4.0%, Seq. +4.0%; Large: w/o +0.0%, Seq. +2.0% vs Formation"
    runs[1]["per_robot_view_reward"] = 106.0
    assert check_similar(evidence(runs)).status == FAILS
    assert check_similar(evidence(runs[:3])).status == NOTRUN_MARK  # Large not run


@pytest.mark.parametrize("ratio, status", [(1.019, HOLDS), (0.981, HOLDS), (1.021, FAILS), (0.979, FAILS)])
def test_constraints_barely_change_within_2_percent(ratio, status):
    c = check_constraints(evidence(main_runs("merge", seq=100.0 * ratio, noc=100.0)))
    assert c.status == status and c.ours == f"Sequential vs w/o: Merge {100 * (ratio - 1):+.1f}%"


def test_collide_needs_a_positive_collision_rate_in_every_scenario_run():
    ok = main_runs("split", noc=1.0, rc=0.5) + main_runs("merge", noc=1.0, rc=2.0)
    c = check_collide(evidence(ok))
    assert c.status == HOLDS and c.ours == "r_c: Split 0.5, Merge 2.0"
    assert check_collide(evidence(main_runs("split", noc=1.0, rc=0.0))).status == FAILS


def test_no_collisions_counts_sequential_runs_and_in_paper_mode_round_robin():
    runs = main_runs("split", seq=1.0, mode="authors-code") + main_runs("split", seq=1.0)
    assert check_no_collisions(evidence(runs, "authors-code")).ours == (
        "0 inter-robot collisions in 1 constrained runs; 0 environment collisions")
    runs.append(record("split", "round-robin", "paper", 0, group="round-robin", inter_robot_collisions=2))
    c = check_no_collisions(evidence(runs, "paper"))
    assert c.status == FAILS and c.ours.startswith("2 inter-robot collisions in 2 constrained runs (Sequential and")
    assert check_no_collisions(evidence(runs, "authors-code")).status == HOLDS


def _rows(times, totals, solve=None):
    return [{"robots": k + 1, "time_mean": t, "total_mean": v, "per_mean": v / (k + 1), "views_mean": 10.0 * (k + 1),
             "solve_mean": (solve or times)[k]} for k, (t, v) in enumerate(zip(times, totals))]


def test_scaling_claims_from_the_scaling_rows():
    rows = _rows([10.0, 12.0, 14.0, 16.0, 18.0], [100.0, 150.0, 190.0, 220.0, 240.0])
    ev = evidence([], scaling=rows)
    assert check_diminishing(ev).status == HOLDS  # increments 50, 40 then 30, 20
    lin = check_linear(ev)
    assert lin.status == HOLDS and lin.ours.startswith("total time: R² = 1.000 of a linear fit (2.00 s per robot)")
    slows = check_slows(ev)
    assert slows.status == HOLDS
    assert slows.ours == "first robot 10.00 s; mean increment per later robot 2.00 s (ratio 5.0)"
    flat = evidence([], scaling=_rows([10.0, 30.0, 11.0], [100.0, 90.0, 120.0]))
    assert check_linear(flat).status == FAILS and check_diminishing(flat).status == FAILS
    assert check_slows(flat).status == HOLDS  # increments average 0.5 s; 10 s >= 2 x 0.5 s
    two = evidence([], scaling=_rows([1.0, 2.0], [1.0, 2.0]))
    assert {check_diminishing(two).status, check_linear(two).status, check_slows(two).status} == {NOTRUN_MARK}
    from_two = evidence([], scaling=[dict(r, robots=r["robots"] + 1) for r in rows])
    assert check_slows(from_two).status == NOTRUN_MARK and check_slows(from_two).ours == NOT_RUN


def test_traj_claim_takes_the_split_views_verdict_or_says_why_not():
    ev = evidence([], traj={"verdict": True, "summary": "t=2: 4/4 view both actors"})
    assert (check_traj(ev).status, check_traj(ev).ours) == (HOLDS, "t=2: 4/4 view both actors")
    err = check_traj(evidence([], traj={"error": "not evaluated (RuntimeError: no GL)"}))
    assert (err.status, err.ours) == (NOTRUN_MARK, "not evaluated (RuntimeError: no GL)")
    assert claims(ReportData([]), {"paper": {"verdict": False, "summary": "s"}})[-1].status == FAILS


# Every verdict both ways: each claim on a constructed run set where it holds and one where it fails.


def test_gain_fails_when_the_average_is_off_by_more_than_three_points_though_sequential_wins():
    runs = [r for s in paper.SEQ_VS_FORMATION_SCENARIOS for r in main_runs(s, form=100.0, seq=100.0 * 1.30)]
    c = check_gain(evidence(runs))
    assert c.status == FAILS and "better in 3/3" in c.ours  # +30% everywhere: wins, but not 13.9 +- 3
    runs = [r for s in paper.SEQ_VS_FORMATION_SCENARIOS for r in main_runs(s, form=100.0, seq=100.0 * 1.11)]
    assert check_gain(evidence(runs)).status == HOLDS  # 11 % is within 3 points of 13.9 %
    runs = [r for s in paper.SEQ_VS_FORMATION_SCENARIOS for r in main_runs(s, form=100.0, seq=100.0 * 1.10)]
    assert check_gain(evidence(runs)).status == FAILS  # 3.9 points off


@pytest.mark.parametrize("seq, status", [(115.5, HOLDS), (120.9, HOLDS), (114.9, FAILS), (80.0, FAILS)])
def test_forest_gain_both_sides_of_the_three_point_band(seq, status):
    assert check_forest(evidence(main_runs("forest", form=100.0, seq=seq))).status == status
    assert check_forest(evidence(main_runs("forest", form=100.0))).status == NOTRUN_MARK


def test_similar_fails_on_either_planner_or_either_scenario():
    good = main_runs("split", form=100.0, seq=100.0, noc=100.0) + main_runs("large", form=50.0, seq=50.0, noc=50.0)
    assert check_similar(evidence(good)).status == HOLDS
    for i, per in ((2, 94.0), (4, 53.0), (5, 47.0)):  # Split w/o, Large Seq., Large w/o
        bad = [dict(r) for r in good]
        bad[i]["per_robot_view_reward"] = per
        assert check_similar(evidence(bad)).status == FAILS, (i, per)


def test_constraints_fail_when_any_one_scenario_changes_by_more_than_2_percent():
    runs = main_runs("split", seq=100.0, noc=100.0) + main_runs("forest", seq=97.0, noc=100.0)
    assert check_constraints(evidence(runs)).status == FAILS
    assert check_constraints(evidence(runs[:2])).status == HOLDS
    assert check_constraints(evidence([])).status == NOTRUN_MARK


def test_collide_fails_when_one_scenario_of_several_never_collides():
    runs = main_runs("split", noc=1.0, rc=0.5) + main_runs("merge", noc=1.0, rc=0.0)
    assert check_collide(evidence(runs)).status == FAILS
    assert check_collide(evidence([])).status == NOTRUN_MARK


def test_no_collisions_fails_on_a_sequential_collision_and_ignores_environment_collisions():
    runs = main_runs("split", seq=1.0, env_collisions=3)
    assert check_no_collisions(evidence(runs)).status == HOLDS
    runs[0]["inter_robot_collisions"] = 1
    assert check_no_collisions(evidence(runs)).status == FAILS
    assert check_no_collisions(evidence([])).status == NOTRUN_MARK


def test_diminishing_fails_on_constant_or_growing_increments_and_on_a_drop():
    ok = evidence([], scaling=_rows([1.0, 2.0, 3.0, 4.0], [100.0, 160.0, 200.0, 220.0]))
    assert check_diminishing(ok).status == HOLDS
    for totals in ([100.0, 150.0, 200.0, 250.0],  # linear: later increments not smaller
                   [100.0, 120.0, 160.0, 220.0],  # increasing returns
                   [100.0, 200.0, 190.0, 195.0]):  # total drops by 5 % at one step
        assert check_diminishing(evidence([], scaling=_rows([1.0, 2.0, 3.0, 4.0], totals))).status == FAILS, totals


def test_linear_fails_on_an_exponential_time():
    assert check_linear(evidence([], scaling=_rows([1.0, 2.0, 4.0, 8.0, 16.0, 32.0], [1.0] * 6))).status == FAILS
    assert check_linear(evidence([], scaling=_rows([1.0, 2.1, 2.9, 4.0], [1.0] * 4))).status == HOLDS


@pytest.mark.parametrize("times, status", [
    ([10.0, 14.0, 18.0], HOLDS),  # 10 s >= 2 x 4 s
    ([10.0, 15.0, 20.0], HOLDS),  # exactly 2x
    ([10.0, 16.0, 22.0], FAILS),  # 10 s < 2 x 6 s
    ([10.0, 20.0, 30.0, 40.0], FAILS),  # every robot costs the same: growth does not slow
    ([10.0, 9.0, 8.0], HOLDS),  # later increments <= 0: growth stopped after the first robot
])
def test_slows_by_one_rule_both_ways(times, status):
    c = check_slows(evidence([], scaling=_rows(times, [1.0] * len(times))))
    assert c.status == status
    assert c.ours.endswith("later increments ≤ 0") == (times[-1] <= times[0])


def test_traj_fails_on_a_false_verdict():
    c = check_traj(evidence([], traj={"verdict": False, "summary": "t=9: 3 robots view actor 0"}))
    assert (c.status, c.holds, c.ours) == (FAILS, False, "t=9: 3 robots view actor 0")
