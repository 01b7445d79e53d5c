"""``bench altitude`` (bench/altitude.py) on Split start 0, one round: its JSON record's keys and
the counts behind the ratio. No timing is asserted (performance figures come from make bench)."""

from __future__ import annotations

import pytest

from greedy_perspectives import bench

ALTITUDE_KEYS = {"scenario", "start", "planner", "altitudes", "rounds", "single_cold_seconds", "levels_cold_seconds",
                 "ratio", "target_ratio", "meets_target", "ratio_per_round", "states_ratio", "rendered_ratio",
                 "render_seconds_ratio", "solve_seconds_ratio", "single", "levels"}


@pytest.mark.gl
@pytest.mark.slow
def test_altitude_record_keys_and_counts():
    r = bench.bench_altitude("split", rounds=1)
    assert set(r) == ALTITUDE_KEYS
    assert r["altitudes"] == [3.0, 5.0, 7.0] and r["target_ratio"] == 3.0 and len(r["ratio_per_round"]) == 1
    assert r["meets_target"] == (r["ratio"] <= 3.0)
    # three levels: more states and more views to render (cold: nothing comes from a cache)
    assert r["states_ratio"] > 1.5 and r["rendered_ratio"] > 1.5
    assert r["states_ratio"] == round(r["levels"]["states"] / r["single"]["states"], 3)
    assert 0 < r["single"]["rendered"] < r["levels"]["rendered"]
