"""runs.api / runs.view / runs.doctor: the functions the CLI calls, each owning its oracle."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.runs import InputError, doctor, plan_runs, render_view, reproduce, sweep_scenarios

pytestmark = pytest.mark.gl


def test_plan_runs_announces_then_records_each_run_and_writes_its_files(tmp_path, scenarios):
    events = []
    recs = plan_runs("merge", "formation", out=tmp_path / "o", cache_dir=tmp_path / "cache",
                     on_start=lambda sc: events.append(("start", sc.name)),
                     on_record=lambda r: events.append(("run", r["planner"])))
    assert events == [("start", "merge"), ("run", "formation")] and len(recs) == 1
    assert json.loads((tmp_path / "o" / "merge-formation.json").read_text()) == recs[0]
    assert (tmp_path / "o" / "merge-formation.csv").is_file()
    assert (tmp_path / "o" / "merge-formation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list((tmp_path / "cache").rglob("*.gpc")), "the oracle used cache_dir"
    # the same run with the oracle made by hand: identical apart from timing and cache state
    with RewardOracle(scenarios("merge"), cache_dir=False) as o:
        from greedy_perspectives.runs import run_plan, run_record

        ref = run_record(*run_plan(scenarios("merge"), o, "formation", None), scenarios("merge"))
    for r in (ref, recs[0]):
        del r["seconds"], r["cache"]
    assert recs[0] == ref


@pytest.mark.parametrize("call,param,message", [
    (lambda: plan_runs("split", "sequential", "12"), "starts", "start configurations are 0..9; got '12'"),
    (lambda: plan_runs("split", "greedy"), "planner", "unknown planner 'greedy'"),
    (lambda: render_view("split", robot=4), "robot", "robot must be in 0..3"),
    (lambda: render_view("split", t=15), "t", "t must be in 0..14"),
    (lambda: render_view("split", state=(40, 2, 3)), "state",
     "state must have x in 0..29, y in 0..29, heading in 0..7"),
    (lambda: render_view("split", start=10), "start", "start must be in 0..9"),
    (lambda: render_view("split", state=(1, 2, 3), pose=(1, 2, 3, 0)), None, "give --state or --pose, not both"),
    (lambda: reproduce(["spilt"]), "only", "unknown scenario(s) spilt; expected some of split, large, merge"),
    (lambda: sweep_scenarios(["split", "merge"], starts="10"), "starts", "start configurations are 0..9"),
], ids=["starts", "planner", "robot", "t", "state", "start", "state and pose", "only", "sweep starts"])
def test_bad_arguments_raise_an_input_error_naming_the_parameter_before_any_work(call, param, message):
    with pytest.raises(InputError) as e:
        call()
    assert e.value.param == param and str(e.value).startswith(message)


def test_plan_runs_of_the_formation_needs_a_formation_section(scenario_copy):
    folder, data, write = scenario_copy("split")
    del data["formation"]
    with pytest.raises(InputError, match="scenario 'split' has no formation section") as e:
        plan_runs(str(write()), "formation")
    assert e.value.param is None


def test_render_view_of_a_start_pose_equals_the_oracles_densities(tmp_path, split):
    png = tmp_path / "v.png"
    v = render_view(split, robot=1, t=2, start=3, output=png, scale=0.25, cache_dir=False)
    st = split.start_states(3)[1]
    assert v.state == tuple(int(x) for x in st) and (v.robot, v.t) == ("robot1", 2)
    with RewardOracle(split, cache_dir=False) as o:
        d = o.densities(1, np.array([[*st, 2]]))[0]
    np.testing.assert_array_equal(v.densities, d)
    assert v.view_reward == pytest.approx(float(np.sqrt(d.astype(np.float64)).sum()), rel=1e-12)
    assert v.output == str(png) and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.skipif(bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")),
                    reason="glfw works where a display is set; the test needs a backend that fails")
def test_doctor_with_a_forced_backend_that_cannot_work_here_reports_the_probe_and_the_error():
    r = doctor(0.1, backend="glfw")  # no display on a headless machine
    assert [name for name, _, _ in r.backends] == ["egl", "osmesa", "glfw"] and r.any_backend
    assert r.error is not None and "glfw" in str(r.error) and r.self_test is None and not r.ok


def test_reproduce_names_are_case_insensitive_and_counted_once():
    from greedy_perspectives.runs.api import _check_names

    assert _check_names(["Split", "split", " MERGE "]) == ["split", "merge"]
    assert _check_names(None) is None
