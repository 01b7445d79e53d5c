"""REPORT.md's exact-optimum section (report/exact.py) from the files the study writes, and the
study's resumable writer (runs/study_exact.write_exact_study)."""

from __future__ import annotations

import json

from greedy_perspectives.report.exact import exact_section
from greedy_perspectives.runs.study_exact import table_markdown, write_exact_study


def test_section_shows_the_table_the_figures_and_the_worst_instance(tmp_path):
    obj = write_exact_study(tmp_path / "exact", 2, 1)
    assert (tmp_path / "exact" / "histogram.png").is_file() and (tmp_path / "exact" / "worst.png").is_file()
    text = "\n".join(exact_section(tmp_path))
    assert text.startswith("## The exact optimum beside the greedy planners")
    assert table_markdown(obj["summary"]) in text + "\n"
    assert "![exact ratios](exact/histogram.png)" in text and "![worst instance](exact/worst.png)" in text
    w = obj["worst"]
    seq = [i["objective"] for i in obj["instances"]]
    assert min(o["sequential"] / o["exact"] for o in seq) == w["sequential"] / w["exact"]
    assert f"sequential {w['sequential']:.1f} against the optimum {w['exact']:.1f}" in text
    assert f"Cost: {obj['seconds']:.1f} s" in text


def test_study_is_resumed_when_its_seed_and_size_match(tmp_path):
    folder = tmp_path / "exact"
    first = write_exact_study(folder, 1, 4)
    stamp = (folder / "study.json").stat().st_mtime_ns
    assert write_exact_study(folder, 1, 4) == json.loads((folder / "study.json").read_text()) == first
    assert (folder / "study.json").stat().st_mtime_ns == stamp  # not rerun
    again = write_exact_study(folder, 1, 5)  # another seed: rerun
    assert again["seed"] == 5 and (folder / "study.json").stat().st_mtime_ns != stamp


def test_section_without_a_study_says_not_run(tmp_path):
    assert exact_section(tmp_path)[2].startswith("Exact study: not run")
    assert exact_section(None)[2].startswith("Exact study: not run")
    (tmp_path / "exact").mkdir()
    (tmp_path / "exact" / "study.json").write_text("{broken")
    assert exact_section(tmp_path)[2].startswith("Exact study: not run")
