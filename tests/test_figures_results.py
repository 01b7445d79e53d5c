"""figures.results: the result plots write valid, sensibly sized PNG files from real run files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from greedy_perspectives import figures as F
from greedy_perspectives.report import ReportData, scaling_rows
from greedy_perspectives.runs import Task, load_runs, make_tasks
from tests.figures_support import check_png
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
