"""report.prose: the computed paragraphs of "Why our numbers differ" and the scaling notes."""

from __future__ import annotations

from greedy_perspectives.report.data import NOT_RUN, ReportData
from greedy_perspectives.report.prose import DEVIATIONS, deviation_text, scaling_consistency, scaling_note
from tests.report_support import record


def test_deviation_text_is_one_numbered_item_per_deviation_computed_from_the_scenarios(split):
    items = deviation_text(ReportData([]), {"split": split})
    assert len(items) == len(DEVIATIONS) == 7
    assert [i.split(" ", 1)[0] for i in items] == ["1.", "2.", "3.", "4.", "5.", "6.", "7."]
    assert "Split H=15: ×0.9375 (-6.2%)" in items[0]
    assert f"Split {', '.join(f'{r.camera.tilt:g}' for r in split.robots)} (rad" in items[2]
    assert f"From the authors-code formation runs: {NOT_RUN}." in items[1] and f"Measured: {NOT_RUN}." in items[3]


def test_stationary_item_counts_anti_diagonal_moves_of_the_sequential_runs(split):
    def run(group, compat, states):
        return record(group=group, compat=compat, trajectories=[{"states": states}])

    quirk = run("quirks", "authors-stationary", [[5, 5, 0], [6, 4, 0], [5, 5, 1], [5, 6, 1]])  # (1,-1), (-1,1), (0,1)
    paper_mode = run("main", "paper", [[5, 5, 0], [6, 6, 0], [6, 6, 0]])
    item = deviation_text(ReportData([quirk, paper_mode]), {"split": split})[3]
    assert "anti-diagonal moves are 2 of 3 steps (66.7%) in the authors-stationary runs and 0 of 2 (0.0%)" in item


def test_start_cells_item_pairs_the_quirk_runs_with_the_paper_runs_of_the_same_starts(split):
    runs = [record(start=0, per=100.0), record(start=1, per=50.0), record(start=2, per=70.0),
            record(group="quirks", compat="authors-start-cells", start=0, per=90.0),
            record(group="quirks", compat="authors-start-cells", start=1, per=50.0)]
    item = deviation_text(ReportData(runs), {"split": split})[6]
    assert "Effect on the Sequential planner: Split -6.7% (1 of 2 starts change)" in item  # 140 / 150 - 1
    assert NOT_RUN in deviation_text(ReportData([]), {"split": split})[6]


def test_formation_item_names_the_groups_that_never_rotate(split):
    rec = record(planner="formation", compat="authors-code", start=None,
                 info={"orientations": [[0, 0, 1], [0, 0, 2], [0, 0, 3]]})
    assert "Split: groups [0, 1] of 3 never leave orientation 0" in deviation_text(ReportData([rec]), {})[1]


def test_scaling_note_and_consistency_check():
    assert scaling_note(ReportData([])) == "" and scaling_consistency(ReportData([])) == ""
    full = record("large", robots=18, per=50.0, start=0)
    same = record("large", group="scaling", robots=18, per=50.0, start=0, cache={"hits": 0, "misses": 1000},
                  seconds={"total": 2.0, "render": 1.0})
    note = scaling_note(ReportData([full, same]))
    assert "varied over 1000–1000 µs between team sizes" in note
    assert note.endswith("differ by at most 0 in per-robot view reward (consistent).")
    off = dict(same, per_robot_view_reward=50.1)
    assert "(**inconsistent**)" in scaling_consistency(ReportData([full, off]))


def test_scaling_note_says_when_fewer_robots_were_taken_from_a_whole_team_run():
    whole = record("large", group="scaling", robots=2, per=50.0, start=0, cache={"hits": 0, "misses": 10},
                   seconds={"total": 2.0, "render": 1.0})
    alone = record("large", group="scaling", robots=1, per=50.0, start=0, cache={"hits": 0, "misses": 5},
                   seconds={"total": 1.0, "render": 0.5})
    assert "derived_from" not in scaling_note(ReportData([whole, alone]))
    taken = dict(alone, derived_from="large-sequential-k02-0")
    note = scaling_note(ReportData([whole, taken]))
    assert "taken from 1 run(s) of the whole team" in note and "timed up to its last robot" in note
