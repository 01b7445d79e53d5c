"""report.plots: which figures the report makes from which runs, what their panels show (the run
files' numbers, read back from the figures' artists), and that a failing or empty figure never
loses the report."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from greedy_perspectives.report.data import NOT_RUN, ReportData
from greedy_perspectives.report.plots import make_figures
from greedy_perspectives.report.rerender import Rerenderer
from tests.figures_support import capture_figures, marker_lines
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


def test_result_plots_show_the_run_files_numbers(tmp_path, split, monkeypatch):
    from greedy_perspectives import figures as F
    from greedy_perspectives import paper
    from greedy_perspectives.figures import results as R

    figs = capture_figures(monkeypatch, R)
    vr = {("sequential", 0): [190.0, 200.0], ("sequential", 1): [194.0, 212.0], ("nocol", 0): [180.0, 190.0]}
    runs = [record(planner="formation", start=None, per=50.0, view_reward=[200.0, 200.0])]
    runs += [record(planner=p, start=k, per=40.0 + k + (p == "nocol"), view_reward=v) for (p, k), v in vr.items()]
    runs += [record(planner="formation", start=None, per=60.0, compat="authors-code"),
             record(start=0, per=45.0, compat="authors-code")]
    made, _, _ = _make(tmp_path, runs, {"split": split}, {"results_normalised", "reward_over_time_paper"})
    assert made["results_normalised"] != NOT_RUN and made["reward_over_time_paper"] != NOT_RUN
    box, over_time = figs
    authors_panel, paper_panel = box.axes  # authors-code mode first (report.MODES), then paper mode
    assert paper_panel.get_title().startswith("paper mode")
    assert [ln.get_ydata().tolist() for ln in marker_lines(authors_panel, "o")] == [[45.0 / 60.0]]
    seq = marker_lines(paper_panel, "o", F.PLANNER_STYLE["sequential"][0])
    assert [ln.get_ydata().tolist() for ln in seq] == [[40.0 / 50.0, 41.0 / 50.0]]  # per-start / formation's
    (noc,) = marker_lines(paper_panel, "o", F.PLANNER_STYLE["nocol"][0])
    assert noc.get_ydata().tolist() == [41.0 / 50.0]
    P = paper.TABLE_II["split"]
    (ref,) = [ln for ln in marker_lines(paper_panel, "D") if np.isclose(ln.get_xdata()[0], 0.2)]
    assert np.isclose(ref.get_ydata()[0], P.seq_mean / P.formation)  # the published ratio, at Sequential's slot
    lines = {ln.get_label(): ln for ln in over_time.axes[0].get_lines()}
    assert over_time.axes[0].get_title() == "Split"
    assert lines["Sequential (n=2)"].get_ydata().tolist() == [192.0, 206.0]  # mean R_v(t) over the two starts
    assert lines["Seq. w/o inter-robot"].get_ydata().tolist() == [180.0, 190.0]
    assert lines["Formation"].get_ydata().tolist() == [200.0, 200.0]


def _hover_record(sc, **fields) -> dict:
    """A paper-mode Sequential run of ``sc`` whose robots hover over their start cells."""
    T, s = sc.horizon, sc.start_states(0)
    g, z = sc.world.grid_size, sc.world.flight_altitude
    trs = [{"name": r.name, "tilt": r.camera.tilt,
            "poses": [[(s[i, 0] + 0.5) * g, (s[i, 1] + 0.5) * g, z, 0.0]] * T} for i, r in enumerate(sc.robots)]
    return record(scenario=sc.name, trajectories=trs, **fields)


def test_animations_drawn_in_worker_processes_are_the_files_drawn_here(tmp_path, scenarios):
    split, corridor = scenarios("split"), scenarios("corridor")
    broken = _hover_record(corridor)
    broken["trajectories"][0]["poses"] = [[1.0, 2.0]]  # fails inside the worker
    runs = [_hover_record(split), broken]
    both = {"split_gif", "corridor_gif"}
    said: list[str] = []
    rr = Rerenderer()
    try:
        scs = {"split": split, "corridor": corridor}
        pooled = make_figures(tmp_path / "pool", ReportData(runs), scs, rr, {}, said.append, only=both, workers=2)
        gl_from_workers = rr.gl_info
        here = make_figures(tmp_path / "here", ReportData(runs), scs, rr, {}, lambda _: None,
                            only={"split_gif"}, workers=1)
    finally:
        rr.close()
    assert list(pooled) == ["split_gif", "corridor_gif"]  # the figures' order
    assert pooled["split_gif"] == here["split_gif"] == "figures/split_sequential.gif"
    assert pooled["corridor_gif"].startswith("failed: IndexError: ") and "corridor" not in pooled["split_gif"]
    assert said == [f"figure {k}: {v}" for k, v in pooled.items()]
    gif = (tmp_path / "pool" / pooled["split_gif"]).read_bytes()
    assert gif == (tmp_path / "here" / here["split_gif"]).read_bytes()
    with Image.open(tmp_path / "pool" / pooled["split_gif"]) as im:
        assert im.n_frames == split.horizon
    assert gl_from_workers is not None  # the header's GL line, although only workers drew the animations
