"""Figure functions write valid, sensibly sized PNG / GIF files from real run files."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from greedy_perspectives import figures as F
from greedy_perspectives.experiments import Task, make_tasks, sweep
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.report import ReportData, _scaling_rows
from greedy_perspectives.experiments import load_runs
from greedy_perspectives.scenario import load


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Split: sequential and nocol on starts 0, 1, the formation, and two scaling team sizes."""
    out = tmp_path_factory.mktemp("figruns")
    tasks = make_tasks(["split"], ["sequential", "nocol", "formation"], [0, 1], ("paper",))
    tasks += [Task("split", "sequential", 0, "paper", robots=n, fresh_cache=True, group="scaling") for n in (1, 2)]
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("GREEDY_PERSPECTIVES_CACHE", str(tmp_path_factory.mktemp("figcache")))
        rep = sweep(tasks, out, workers=1)
    assert rep.ok, rep.failed
    return out


@pytest.fixture(scope="module")
def split():
    return load("split")


@pytest.fixture(scope="module")
def renderer(split):
    o = RewardOracle(split, cache_dir=False)
    yield o.renderer
    o.close()


def run(results: Path, name: str) -> dict:
    return json.loads((Path(results) / "runs" / f"{name}.json").read_text())


def plan_of(rec: dict, sc):
    poses = [np.asarray(t["poses"]) for t in rec["trajectories"]]
    cams = [replace(sc.robots[i].camera, tilt=t["tilt"]) for i, t in enumerate(rec["trajectories"])]
    return poses, cams


def check_png(path: Path, min_px: int = 300, max_px: int = 5000) -> tuple[int, int]:
    path = Path(path)
    assert path.is_file() and path.stat().st_size > 5000
    with Image.open(path) as im:
        assert im.format == "PNG"
        im.verify()
    with Image.open(path) as im:
        w, h = im.size
    assert min_px <= w <= max_px and min_px <= h <= max_px, (w, h)
    return w, h


def test_birdseye_still_writes_a_png(split, tmp_path):
    check_png(F.birdseye(split, path=tmp_path / "b.png"))


def test_scenario_maps_of_all_five_scenarios_is_a_valid_png(tmp_path):
    scs = [load(s) for s in ("split", "large", "merge", "corridor", "forest")]
    w, h = check_png(F.scenario_maps(scs, tmp_path / "maps.png"))
    assert w > h  # a 3 x 2 grid


def test_normalised_boxplots_from_run_files_is_a_valid_png(results, tmp_path):
    form = run(results, "split-formation")["per_robot_view_reward"]
    vals = {p: [run(results, f"split-{p}-{k}")["per_robot_view_reward"] / form for k in (0, 1)]
            for p in ("nocol", "sequential")}
    check_png(F.normalised_boxplots({"paper": {"split": vals}, "authors-code": {}}, tmp_path / "box.png",
                                    ["split", "large"], reference={"split": {"nocol": 0.98, "sequential": 0.98}}))


def test_reward_over_time_from_view_reward_lists_is_a_valid_png(results, tmp_path):
    series = {"split": {p: np.array([run(results, f"split-{p}-{k}")["view_reward"] for k in (0, 1)])
                        for p in ("nocol", "sequential")}}
    series["split"]["formation"] = np.array([run(results, "split-formation")["view_reward"]])
    check_png(F.reward_over_time(series, tmp_path / "rt.png", ["split", "merge"], title="t"))


def test_scaling_figure_from_scaling_runs_and_without_them_are_valid_pngs(results, tmp_path):
    rows = _scaling_rows(ReportData(load_runs(results)))
    assert [r["robots"] for r in rows] == [1, 2]
    check_png(F.scaling_figure(rows, tmp_path / "scale.png"))
    check_png(F.scaling_figure([], tmp_path / "empty.png"))


def test_trajectory_views_renders_a_robots_by_times_grid_png(results, split, renderer, tmp_path):
    poses, cams = plan_of(run(results, "split-sequential-0"), split)
    caps = {(0, 2): "actor0 1.0% · actor1 2.0%"}
    w, h = check_png(F.trajectory_views(split, poses, cams, renderer, tmp_path / "traj.png", times=(2, 9, 14),
                                        captions=caps))
    assert w > h


def test_plan_animation_writes_a_small_gif_with_one_frame_per_step(results, split, renderer, tmp_path):
    poses, cams = plan_of(run(results, "split-sequential-0"), split)
    path = F.plan_animation(split, poses, cams, renderer, tmp_path / "plan.gif", fps=8)
    assert path.stat().st_size < 3_000_000
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.n_frames == split.horizon
        w, h = im.size
        assert 300 <= w <= 2000 and 200 <= h <= 1200
        assert abs(im.info.get("duration", 0) - 125) <= 10  # 8 fps (GIF stores centiseconds)
