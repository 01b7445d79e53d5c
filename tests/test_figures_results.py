"""figures.results: the result plots write valid, sensibly sized PNG files from real run files, and
show the numbers they are given (each panel's artists read back: dots, reference markers, mean
lines, bands, fits)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from greedy_perspectives import figures as F
from greedy_perspectives.report import ReportData, scaling_rows
from greedy_perspectives.runs import Task, load_runs, make_tasks
from tests.figures_support import capture_figures, check_png, marker_lines
from tests.report_support import swept


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Split: sequential and nocol on starts 0, 1, the formation, and two scaling team sizes."""
    tasks = make_tasks(["split"], ["sequential", "nocol", "formation"], [0, 1], ("paper",))
    tasks += [Task("split", "sequential", 0, "paper", robots=n, fresh_cache=True, group="scaling") for n in (1, 2)]
    return swept(tmp_path_factory, "figure-runs", tasks)


def run(results: Path, name: str) -> dict:
    return json.loads((Path(results) / "runs" / f"{name}.json").read_text())


@pytest.mark.slow
@pytest.mark.gl
def test_normalised_boxplots_from_run_files_is_a_valid_png(results, tmp_path):
    form = run(results, "split-formation")["per_robot_view_reward"]
    vals = {p: [run(results, f"split-{p}-{k}")["per_robot_view_reward"] / form for k in (0, 1)]
            for p in ("nocol", "sequential")}
    check_png(F.normalised_boxplots({"paper": {"split": vals}, "authors-code": {}}, tmp_path / "box.png",
                                    ["split", "large"], reference={"split": {"nocol": 0.98, "sequential": 0.98}}))


@pytest.mark.slow
@pytest.mark.gl
def test_reward_over_time_from_view_reward_lists_is_a_valid_png(results, tmp_path):
    series = {"split": {p: np.array([run(results, f"split-{p}-{k}")["view_reward"] for k in (0, 1)])
                        for p in ("nocol", "sequential")}}
    series["split"]["formation"] = np.array([run(results, "split-formation")["view_reward"]])
    check_png(F.reward_over_time(series, tmp_path / "rt.png", ["split", "merge"], title="t"))


@pytest.mark.slow
@pytest.mark.gl
def test_scaling_figure_from_scaling_runs_and_without_them_are_valid_pngs(results, tmp_path):
    rows = scaling_rows(ReportData(load_runs(results)))
    assert [r["robots"] for r in rows] == [1, 2]
    check_png(F.scaling_figure(rows, tmp_path / "scale.png"))
    check_png(F.scaling_figure([], tmp_path / "empty.png"))


def _exact_colour_pixels(path: Path, hex_colour: str) -> int:
    from PIL import Image

    rgb = tuple(int(hex_colour[i:i + 2], 16) for i in (1, 3, 5))
    with Image.open(path) as im:
        px = np.asarray(im.convert("RGB")).reshape(-1, 3)
    return int((px == rgb).all(axis=1).sum())


def test_normalised_boxplots_with_one_start_show_each_start_in_the_planners_colour_and_say_so(tmp_path):
    vals = {"paper": {"split": {"nocol": [0.81], "sequential": [0.81]}}}
    path = F.normalised_boxplots(vals, tmp_path / "n1.png", ["split", "large"])
    for planner in ("nocol", "sequential"):  # a dot per start, opaque: the planner's exact colour
        assert _exact_colour_pixels(path, F.PLANNER_STYLE[planner][0]) > 20, planner
    fig, ax = F.canvas.plt.subplots()
    from greedy_perspectives.figures.results import _boxplot_panel

    _boxplot_panel(ax, vals["paper"], ["split"], ("nocol", "sequential"), "t", None)
    labels = ax.get_legend_handles_labels()[1]
    assert "Sequential: one dot per start (n=1)" in labels and not ax.patches  # no box from one start
    _boxplot_panel(ax, {"split": {"sequential": [0.8, 0.9, 1.0]}}, ["split"], ("sequential",), "t", None)
    assert "Sequential: one dot per start (n=3); box: quartiles" in ax.get_legend_handles_labels()[1]
    F.canvas.plt.close(fig)


def test_a_line_identical_to_another_is_told_apart_by_its_marker_and_its_legend_entry():
    from greedy_perspectives.figures.results import _series_panel

    same = np.array([[1.0, 3.0, 2.0]])
    fig, ax = F.canvas.plt.subplots()
    _series_panel(ax, "split", {"nocol": same, "sequential": same.copy(), "formation": same + 1})
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    seq = "Sequential (= Seq. w/o inter-robot in Split)"
    assert seq in lines, list(lines)
    assert lines["Seq. w/o inter-robot"].get_marker() != lines[seq].get_marker()
    assert "Formation" in lines  # not identical: no note
    F.canvas.plt.close(fig)


def _texts(ax) -> list[str]:
    return [t.get_text() for t in ax.texts]


def test_normalised_boxplots_show_each_value_in_its_scenario_slot_and_the_papers_ratio(monkeypatch, tmp_path):
    from greedy_perspectives.figures import results as R

    figs = capture_figures(monkeypatch, R)
    values = {"paper": {"split": {"nocol": [0.81, 0.85, 0.9], "sequential": [0.8, 0.84]},
                        "merge": {"sequential": [1.1]}}, "authors-code": {}}
    check_png(F.normalised_boxplots(values, tmp_path / "n.png", ["split", "large", "merge"],
                                    reference={"split": {"sequential": 0.98}}))
    paper_ax, authors_ax = figs[0].axes
    colour = {p: F.PLANNER_STYLE[p][0] for p in ("nocol", "sequential")}
    # two planners share a slot of width 0.8: nocol at -0.2, sequential at +0.2; starts jittered by +-0.25 x 0.4
    (noc,) = marker_lines(paper_ax, "o", colour["nocol"])
    assert noc.get_ydata().tolist() == [0.81, 0.85, 0.9]
    assert np.allclose(noc.get_xdata(), -0.2 + np.array([-0.1, 0.0, 0.1]))
    seq = marker_lines(paper_ax, "o", colour["sequential"])
    assert [ln.get_ydata().tolist() for ln in seq] == [[0.8, 0.84], [1.1]]
    assert np.allclose(seq[0].get_xdata(), [0.1, 0.3]) and np.allclose(seq[1].get_xdata(), [2.2])
    (ref,) = marker_lines(paper_ax, "D")
    assert ref.get_ydata().tolist() == [0.98] and np.allclose(ref.get_xdata(), [0.2])
    assert len(paper_ax.patches) == 1  # a box only for the 3 nocol starts of Split
    assert "not run" in _texts(paper_ax)  # Large (no runs) says so
    assert not marker_lines(authors_ax, "o") and "not run" in _texts(authors_ax)
    lo, hi = paper_ax.get_ylim()
    assert lo < 0.8 and hi > 1.1


def test_reward_over_time_draws_the_mean_over_starts_and_a_one_std_band(monkeypatch, tmp_path):
    from greedy_perspectives.figures import results as R

    figs = capture_figures(monkeypatch, R)
    seq = np.array([[1.0, 2.0, 3.0], [3.0, 4.0, 7.0]])
    check_png(F.reward_over_time({"split": {"sequential": seq, "formation": np.array([[2.0, 2.0, 2.0]])}},
                                 tmp_path / "r.png", ["split", "merge"]))
    split_ax, merge_ax = figs[0].axes[:2]
    lines = {ln.get_label(): ln for ln in split_ax.get_lines()}
    assert lines["Sequential (n=2)"].get_ydata().tolist() == [2.0, 3.0, 5.0]
    assert lines["Sequential (n=2)"].get_xdata().tolist() == [0, 1, 2]
    assert lines["Formation"].get_ydata().tolist() == [2.0, 2.0, 2.0]
    (band,) = split_ax.collections  # fill_between: mean +- population std, only for n > 1
    v = band.get_paths()[0].vertices
    for t, (lo, hi) in enumerate([(1.0, 3.0), (2.0, 4.0), (3.0, 7.0)]):
        at = v[np.isclose(v[:, 0], t), 1]
        assert np.isclose(at.min(), lo) and np.isclose(at.max(), hi), (t, at)
    assert "not run" in _texts(merge_ax) and not merge_ax.get_lines()


def test_scaling_figure_plots_time_fit_views_and_both_rewards_per_team_size(monkeypatch, tmp_path):
    from greedy_perspectives.figures import results as R

    figs = capture_figures(monkeypatch, R)
    rows = [{"robots": k, "time_mean": t, "time_std": 0.1, "render_mean": t / 2, "solve_mean": 0.1,
             "views_mean": v, "total_mean": tot, "total_std": 1.0, "per_mean": tot / k, "per_std": 0.5}
            for k, t, v, tot in ((1, 10.0, 2000.0, 100.0), (2, 11.0, 2500.0, 180.0), (3, 13.0, 2800.0, 240.0))]
    check_png(F.scaling_figure(rows, tmp_path / "s.png"))
    a1, a2, a4, a3 = figs[0].axes  # time, reward, then the twins: views (of a1), per robot (of a2)
    by = {ln.get_label(): ln for ln in a1.get_lines() if not ln.get_label().startswith("_")}
    k = [1, 2, 3]
    assert a1.get_lines()[0].get_ydata().tolist() == [10.0, 11.0, 13.0]  # the errorbar's data line
    assert by["of which rendering"].get_ydata().tolist() == [5.0, 5.5, 6.5]
    assert np.allclose(by["linear fit"].get_ydata(), np.polyval(np.polyfit(k, [10.0, 11.0, 13.0], 1), k))
    assert a4.get_lines()[0].get_ydata().tolist() == [2.0, 2.5, 2.8]  # thousands of views
    assert a2.get_lines()[0].get_ydata().tolist() == [100.0, 180.0, 240.0]
    assert a3.get_lines()[0].get_ydata().tolist() == [100.0, 90.0, 80.0]
    assert all(ln.get_xdata().tolist() == k for ln in (a2.get_lines()[0], a3.get_lines()[0]))
