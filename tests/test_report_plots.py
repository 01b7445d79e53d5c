"""report.plots: which figures the report makes from which runs, and that a failing or empty
figure never loses the report."""

from __future__ import annotations

from pathlib import Path

from PIL import Image

from greedy_perspectives.report.data import NOT_RUN, ReportData
from greedy_perspectives.report.plots import make_figures
from greedy_perspectives.report.rerender import Rerenderer
from tests.report_support import record

PLOTS = {"results_normalised", "reward_over_time_authors-code", "reward_over_time_paper", "scaling"}


def _make(tmp_path: Path, runs: list[dict], scenarios: dict, only: set[str] | None) -> tuple[dict, list, Rerenderer]:
    said: list[str] = []
    rr = Rerenderer()
    try:
        made = make_figures(tmp_path, ReportData(runs), scenarios, rr, {}, said.append, only=only)
    finally:
        rr.close()
    return made, said, rr


def test_figures_without_runs_are_not_run_and_nothing_is_rendered(tmp_path, split):
    made, said, rr = _make(tmp_path, [], {"split": split}, PLOTS | {"split_trajectory", "split_gif"})
    assert made == {name: NOT_RUN for name in PLOTS | {"split_trajectory", "split_gif"}}
    assert said == []  # a line only for a figure written (issue 11: none for the ones not made)
    assert rr.gl_info is None and not list((tmp_path / "figures").iterdir())


def test_result_plots_are_made_from_the_runs_under_figures(tmp_path, split):
    runs = [record(planner="formation", start=None, per=50.0, view_reward=[200.0] * 15)]
    runs += [record(planner=p, start=k, per=48.0 + k, view_reward=[190.0 + k] * 15) for p in ("sequential", "nocol")
             for k in (0, 1)]
    made, _, _ = _make(tmp_path, runs, {"split": split}, PLOTS)
    assert made == {"results_normalised": "figures/results_normalised.png",
                    "reward_over_time_authors-code": NOT_RUN,
                    "reward_over_time_paper": "figures/reward_over_time_paper.png", "scaling": NOT_RUN}
    with Image.open(tmp_path / "figures" / "results_normalised.png") as im:
        assert im.format == "PNG" and im.size[0] > 300


def test_a_failing_figure_is_reported_and_the_others_are_still_made(tmp_path, split):
    broken = record(view_reward=[1.0] * 15)
    del broken["trajectories"]
    made, _, _ = _make(tmp_path, [broken], {"split": split}, {"split_trajectory", "reward_over_time_paper"})
    assert made["split_trajectory"] == "failed: KeyError: 'trajectories'"
    assert made["reward_over_time_paper"] == "figures/reward_over_time_paper.png"
