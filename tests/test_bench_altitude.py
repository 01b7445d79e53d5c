"""``bench altitude`` (bench/altitude.py) on Split start 0, one round: its JSON record's keys and
the counts behind the ratio. No timing is asserted (performance figures come from make bench)."""

from __future__ import annotations

import os

import pytest

from greedy_perspectives import bench

FIGURES = {"render_processes", "single_cold_seconds", "levels_cold_seconds", "ratio", "meets_target",
           "ratio_per_round", "render_seconds_ratio", "solve_seconds_ratio"}
ALTITUDE_KEYS = FIGURES | {"scenario", "start", "planner", "altitudes", "rounds", "target_ratio", "one_process",
                           "states_ratio", "rendered_ratio", "single", "levels"}


@pytest.mark.gl
@pytest.mark.slow
def test_altitude_record_keys_and_counts():
    r = bench.bench_altitude("split", rounds=1)
    assert set(r) == ALTITUDE_KEYS
    assert r["altitudes"] == [3.0, 5.0, 7.0] and r["target_ratio"] == 3.0 and len(r["ratio_per_round"]) == 1
    assert r["meets_target"] == (r["ratio"] <= 3.0)
    # the headline is plan's default (two render processes on a machine with two cores), beside one
    assert r["render_processes"] == (2 if (os.cpu_count() or 1) >= 2 else 1)
    one = r["one_process"]
    assert set(one) == FIGURES and one["render_processes"] == 1 and one["meets_target"] == (one["ratio"] <= 3.0)
    for fig in (r, one):  # one round: the ratio is that round's ratio of the two cold times
        assert len(fig["ratio_per_round"]) == 1 and fig["ratio"] == fig["ratio_per_round"][0]
        assert fig["ratio"] == pytest.approx(fig["levels_cold_seconds"] / fig["single_cold_seconds"], abs=2e-3)
    # three levels: more states and more views to render (cold: nothing comes from a cache)
    assert r["states_ratio"] > 1.5 and r["rendered_ratio"] > 1.5
    assert r["states_ratio"] == round(r["levels"]["states"] / r["single"]["states"], 3)
    assert 0 < r["single"]["rendered"] < r["levels"]["rendered"]


def test_the_cli_line_names_the_processes_and_both_ratios():
    from greedy_perspectives.cli.bench import _altitude_line

    rec = {"scenario": "split", "start": 0, "altitudes": [3.0, 5.0, 7.0], "single_cold_seconds": 3.145,
           "levels_cold_seconds": 8.344, "ratio": 2.671, "render_processes": 2, "target_ratio": 3.0,
           "one_process": {"ratio": 3.428}, "rendered_ratio": 3.365}
    assert _altitude_line(rec) == (
        "altitude split start 0: cold 3.15 s at one altitude, 8.34 s at 3/5/7 m: 2.67x with 2 render processes, "
        "as plan does (target <= 3x); one process 3.43x; views rendered 3.37x")
    assert "with 1 render process, as plan does" in _altitude_line({**rec, "render_processes": 1})
