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
