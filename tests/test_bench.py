"""The benchmarks (greedy_perspectives/bench/) on tiny settings: their JSON records keep the keys
``bench.json`` has always had, and their exactness flags hold. No timing is asserted: performance
figures come from ``make bench``, never from a unit test."""

from __future__ import annotations

import math

import pytest

from greedy_perspectives import __version__, bench
from greedy_perspectives.bench.passes import pass_model
from greedy_perspectives.render.reduce import PassStats

RENDER_KEYS = {"naive_states_per_s", "states_per_s", "ratio", "ratio_per_round", "compute_reduction_states_per_s",
               "readback_vs_compute", "sweep_states_per_s", "sweep_compute_states_per_s", "sweep_states",
               "sample_states", "rounds", "counts_equal_reference", "backend", "renderer"}
PLAN_KEYS = {"scenario", "planner", "start", "robots", "cold_seconds", "warm_disk_seconds", "warm_memory_seconds",
             "states_explored", "authors_cpp_seconds", "authors_cpp_seconds_source", "same_plan_from_disk_cache",
             "warm_disk_misses", "rounds", "cold_two_process_seconds", "two_process_speedup", "same_plan_two_processes"}
SERVICE_KIND_KEYS = {"inprocess_views_per_s", "http_views_per_s", "http_base64_views_per_s", "http_json_views_per_s",
                     "http_clients_views_per_s", "ratio", "ratio_base64", "ratio_json", "ratio_per_round",
                     "cold_inprocess_views_per_s", "cold_http_views_per_s", "cold_ratio", "bit_equal"}
SERVICE_SIZE_KEYS = {"scenario", "robot", "batch", "batches", "rounds", "clients", "url_host", "states", "poses"}
SELF_TEST_KEYS = {"backend", "renderer", "version", "states", "seconds", "states_per_s", "matches_reference",
                  "checked_views", "seeing_views"}


def _positive(*values: float) -> bool:
    return all(isinstance(v, float) and math.isfinite(v) and v > 0 for v in values)


def _ratio_of_rounded(ratio, num, den, half):
    """True when ``ratio`` (rounded to 3 decimals) is num / den taken before num and den were each
    rounded to +-half: the record's ratio is of the unrounded values, so comparing it with a ratio of
    the rounded ones fails at a rounding boundary (it did once in CI: 1.308 against 1.307)."""
    return (num - half) / (den + half) - 0.0005 <= ratio <= (num + half) / (den - half) + 0.0005


def test_machine_info_names_python_cpus_and_version():
    info = bench.machine_info()
    assert set(info) == {"python", "machine", "cpus", "greedy_perspectives"}
    assert info["greedy_perspectives"] == __version__ and info["cpus"] >= 1


@pytest.mark.gl
def test_render_record_keys_and_exactness(split):
    res = bench.bench_render(("split",), sample=20, rounds=1)
    assert list(res) == ["split"]
    r = res["split"]
    assert set(r) == RENDER_KEYS
    assert r["counts_equal_reference"] is True
    nx, ny = split.world.shape
    assert r["sweep_states"] == nx * ny * split.motion.headings and r["sample_states"] == 20 and r["rounds"] == 1
    assert len(r["ratio_per_round"]) == 1 and r["backend"] == "egl" and "llvmpipe" in r["renderer"]
    assert _positive(r["naive_states_per_s"], r["states_per_s"], r["sweep_states_per_s"], r["ratio"])


@pytest.mark.gl
def test_self_test_matches_the_reference():
    r = bench.self_test(0.1)
    assert set(r) == SELF_TEST_KEYS
    assert r["matches_reference"] is True and r["checked_views"] == 40 and r["states"] % 200 == 0
    assert r["seeing_views"] >= 30  # most checked views see an actor (the reference counts pixels there)
    assert "llvmpipe" in r["renderer"] and "Mesa" in r["version"]


@pytest.mark.gl
@pytest.mark.slow
def test_plan_record_keys_and_the_warm_disk_cache_replays_the_plan():
    r = bench.bench_plan("split", rounds=1)
    assert set(r) == PLAN_KEYS
    assert r["same_plan_from_disk_cache"] is True and r["warm_disk_misses"] == 0
    assert (r["scenario"], r["planner"], r["start"], r["robots"]) == ("split", "sequential", 0, 4)
    assert r["authors_cpp_seconds"] == bench.AUTHORS_SPLIT_SECONDS and r["states_explored"] > 0
    assert "recorded reference" in r["authors_cpp_seconds_source"] and "issue 4" in r["authors_cpp_seconds_source"]
    assert _positive(r["cold_seconds"], r["warm_disk_seconds"], r["warm_memory_seconds"], r["cold_two_process_seconds"])
    assert r["same_plan_two_processes"] is True
    assert _ratio_of_rounded(r["two_process_speedup"], r["cold_seconds"], r["cold_two_process_seconds"], 0.0005)


@pytest.mark.gl
@pytest.mark.slow
def test_service_record_keys_bit_equal_answers_and_a_clean_server_exit():
    r = bench.bench_service("split", batch=(8, 16), batches=2, rounds=1, clients=2)
    assert set(r) == SERVICE_SIZE_KEYS | {"by_batch", "server_exit_code"}
    assert r["server_exit_code"] == 0
    assert list(r["by_batch"]) == ["8", "16"]
    assert r["by_batch"]["16"]["batches"] == 4  # a later size: at least 4 requests per pass
    for size in r["by_batch"].values():
        assert set(size) == SERVICE_SIZE_KEYS
        for kind in ("states", "poses"):
            assert set(size[kind]) == SERVICE_KIND_KEYS
            assert size[kind]["bit_equal"] is True
    assert {k: r[k] for k in SERVICE_SIZE_KEYS} == r["by_batch"]["8"]  # the first size at the top level


def _rounds(monkeypatch, results):
    from greedy_perspectives.bench import plan as bench_plan_mod

    it = iter(results)
    monkeypatch.setattr(bench_plan_mod, "_one_round", lambda *a: next(it))


def _round(same=True, misses=0, states=100):
    return {"cold": 2.0, "memory": 0.1, "disk": 0.5, "disk_misses": misses, "states": states, "same": same,
            "cold_two": 1.0, "same_two": same}


def test_plan_exactness_flags_hold_over_every_round_not_just_the_last(monkeypatch):
    _rounds(monkeypatch, [_round(same=False, misses=3), _round(), _round()])
    r = bench.bench_plan("split", rounds=3)
    assert r["same_plan_from_disk_cache"] is False and r["warm_disk_misses"] == 3
    _rounds(monkeypatch, [_round(), _round(misses=1), _round()])
    assert bench.bench_plan("split", rounds=3)["warm_disk_misses"] == 1
    _rounds(monkeypatch, [_round(), _round()])
    r = bench.bench_plan("split", rounds=2)
    assert r["same_plan_from_disk_cache"] is True and r["warm_disk_misses"] == 0 and r["cold_seconds"] == 2.0
    assert r["cold_two_process_seconds"] == 1.0 and r["two_process_speedup"] == 2.0
    assert "speedup_vs_authors_cold" not in r  # no ratio to a number this run did not measure
    _rounds(monkeypatch, [_round(states=100), _round(states=101)])
    with pytest.raises(ValueError, match="different numbers of states"):
        bench.bench_plan("split", rounds=2)


def test_bench_replan_record_on_a_one_step_window():
    r = bench.bench_replan((("split", 1),))
    (c,) = r["cases"]
    assert c["scenario"] == "split" and c["window"] == 1 and c["replans"] == 14 and c["robots"] == 4
    assert set(c["replan_seconds"]) == {"p50", "p95", "max"} and c["rendered_per_replan"]["max"] > 0
    assert set(c["split_seconds"]) == {"render", "build", "solve", "other", "total"}
    assert c["target_p95_seconds"] is None and c["meets_target"] is None and c["fallbacks"] >= 0


@pytest.mark.gl
def test_sweeps_record_one_rate_per_scenario_and_the_renderer():
    from greedy_perspectives.bench.render import bench_sweeps, scenario_records

    res = bench_sweeps(("split", "merge"), steps=2)
    assert set(res) == {"sweeps", "sweep_steps", "renderer", "two_process", "passes"}
    costs, models = res["passes"]["costs"], res["passes"]["sweeps"]
    assert _positive(costs["clear_read_us"], costs["draw_us"], costs["pixel_ns"]) and "llvmpipe" in costs["renderer"]
    assert list(models) == ["split", "merge"]
    for m in models.values():  # one rasterised state or more per sweep, each with a pass or more
        assert m["views"] > 0 and 0 < m["rasterised_share"] <= m["passes_per_state"]
        assert m["mean_pass_px"] > 0 and 0 < m["draw_seconds"] < m["seconds"] and m["plan_seconds"] > 0
    tp = res["two_process"]
    assert tp["scenario"] == "split" and tp["states"] == 30 * 30 * 8 * 15 and tp["equal"] is True
    assert _ratio_of_rounded(tp["speedup"], tp["two_processes"], tp["one_process"], 0.05)
    assert _positive(tp["one_process"])
    assert 0.5 < tp["cpu_scaling"] < 2.5  # two processes of a pure-Python loop against one
    assert 0.0 <= tp["helper_waiting_share"] < 0.5  # with the next piece in its pipe it seldom waits
    assert list(res["sweeps"]) == ["split", "merge"] and res["sweep_steps"] == 2
    assert _positive(*res["sweeps"].values()) and "llvmpipe" in res["renderer"]
    # the extra keys sit beside the scenario records; scenario_records drops them again
    combined = {"split": {"states_per_s": 1.0}, **res}
    assert scenario_records(combined) == {"split": {"states_per_s": 1.0}}


def test_sweeps_default_to_the_five_paper_scenarios(monkeypatch):
    from greedy_perspectives.bench import render as R
    from greedy_perspectives.scenario.catalog import PAPER_SCENARIOS

    seen = []
    stats = PassStats(views=10, rasterised=2, passes=4, map_draws=1, pixels=400, plan_seconds=0.5, draw_seconds=1.0)
    monkeypatch.setattr(R, "_sweep_one",
                        lambda name, steps, backend: (seen.append((name, steps)) or 1.0, "gpu", stats, 2.0))
    monkeypatch.setattr(R, "two_process_sweep", lambda backend: {"speedup": 1.5})
    monkeypatch.setattr(R, "pass_costs", lambda backend: COSTS)
    res = R.bench_sweeps(steps=2)
    assert seen == [(n, 2) for n in PAPER_SCENARIOS] and len(seen) == 5
    assert res == {"sweeps": dict.fromkeys(PAPER_SCENARIOS, 1.0), "sweep_steps": 2, "renderer": "gpu",
                   "two_process": {"speedup": 1.5},
                   "passes": {"costs": COSTS, "sweeps": dict.fromkeys(PAPER_SCENARIOS, pass_model(stats, 2.0, COSTS))}}


#: Prices of one pass for the model tests: 10 us fixed, a 5 us draw, 1 ns per pixel.
COSTS = {"clear_read_us": 10.0, "draw_us": 5.0, "pixel_ns": 1.0, "fragment_ns": 2.0}


def test_the_pass_model_splits_a_sweep_by_the_prices_of_a_pass():
    stats = PassStats(views=1000, rasterised=200, passes=250, map_draws=100, pixels=1_000_000, plan_seconds=0.25,
                      draw_seconds=0.5)
    m = pass_model(stats, 0.8, COSTS)
    # fixed: 250 passes * 15 us + 100 map draws * 5 us = 4.25 ms; pixels: 1e6 * 1 ns = 1 ms
    assert m == {"views": 1000, "rasterised_share": 0.2, "passes_per_state": 0.25, "mean_pass_px": 4000.0,
                 "map_draws_per_pass": 0.4, "seconds": 0.8, "plan_seconds": 0.25, "draw_seconds": 0.5,
                 "draw_us_per_pass": 2000.0, "fixed_price_share": 0.008, "pixel_price_share": 0.002,
                 "rest_us_per_pass": 1979.0}
    empty = pass_model(PassStats(), 0.0, COSTS)  # nothing drawn: no shares, no division by zero
    assert empty["fixed_price_share"] is None and empty["views"] == 0 and empty["rest_us_per_pass"] == 0.0


def test_the_pass_lines_name_the_prices_and_each_sweeps_split():
    from greedy_perspectives.cli.bench import _pass_lines

    stats = PassStats(views=1000, rasterised=200, passes=250, map_draws=100, pixels=1_000_000, plan_seconds=0.25,
                      draw_seconds=0.5)
    lines = _pass_lines({"costs": COSTS, "sweeps": {"split": pass_model(stats, 0.8, COSTS)}})
    assert lines == ["one scissored pass on this driver: clear + read-back 10.0 us, a draw 5.0 us, 1.0 ns per "
                     "pixel cleared and read, 2.0 ns per fragment",
                     "split: 0.25 passes per state of 4,000 px (20 % of states rasterised); CPU planning 0.25 s, "
                     "drawing 0.50 s (2000 us per pass); fixed prices 1 %, pixels 0 % of it, the rest 1979 us per pass"]
    assert _pass_lines(None) == []


def test_the_two_process_line_names_the_target_and_the_machines_ceiling():
    from greedy_perspectives.cli.bench import _two_process_line

    line = _two_process_line({"scenario": "split", "one_process": 20000.4, "two_processes": 31000.0,
                              "speedup": 1.55, "cpu_scaling": 1.372})
    assert line == ("two render processes, split sweep: 31,000 vs 20,000 states/s, 1.55x (target >= 1.8x; "
                    "two busy processes got 1.37x of one from this machine at the time)")
    line = _two_process_line({"scenario": "split", "one_process": 20000.4, "two_processes": 31000.0,
                              "speedup": 1.55, "cpu_scaling": 1.372, "helper_waiting_share": 0.0042})
    assert line.endswith("of one from this machine at the time; the helper waited 0.4 % of its time for pieces)")
