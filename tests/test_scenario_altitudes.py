"""Altitude levels in the scenario format (scenario/reader.py, starts.py, model.py, describe.py):
``motion.altitudes``, ``motion.max_climb`` and ``planner.inter_robot`` are read and validated with
messages naming the key; start poses give their level; a single altitude is today's scenario."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from greedy_perspectives import scenario as S
from greedy_perspectives.errors import ScenarioError
from greedy_perspectives.runs.record import scenario_digest
from greedy_perspectives.scenario.describe import describe, summary

CAM = {"focal": 2500, "width": 4000, "height": 3000, "render_scale": 0.05, "tilt": 1.4}


def base(tmp_path, z=(5, 5), **motion):
    hm = np.zeros((6, 6))
    hm[2, 4] = 6.0
    hm[4, 2] = 4.0
    np.save(tmp_path / "map.npy", hm)
    return {
        "name": "alt",
        "world": {"height_map": "map.npy", "grid_size": 1, "flight_altitude": 5, "time_step": 0.3, "horizon": 3},
        "motion": {"headings": 8, "max_translation": 1.5, "max_heading_change": 0.7854, **motion},
        "robots": [{"name": "r0", "camera": CAM, "start": [0.5, 0.5, z[0], 0.0]},
                   {"name": "r1", "camera": CAM, "start": [5.5, 0.5, z[1], math.pi / 2]}],
        "actors": [{"name": "a", "shape": {"type": "box", "width": 1, "length": 1, "height": 2.5},
                    "trajectory": [[2.5, 2.5, 0.0]] * 3}],
    }


def load(tmp_path, data):
    return S.from_dict(data, tmp_path / "scenario.yaml")


def error(tmp_path, data) -> str:
    with pytest.raises(ScenarioError) as info:
        load(tmp_path, data)
    return str(info.value)


def test_levels_are_read_and_starts_give_their_level(tmp_path):
    sc = load(tmp_path, base(tmp_path, z=(3, 7), altitudes=[3, 5, 7], max_climb=2))
    assert sc.motion.altitudes == (3.0, 5.0, 7.0) and sc.motion.max_climb == 2
    assert sc.altitudes == (3.0, 5.0, 7.0) and sc.n_levels == 3
    assert sc.start_levels(0).tolist() == [0, 2]
    blocked = sc.level_blocked()
    assert blocked.shape == (3, 6, 6)
    assert [bool(b[4, 2]) for b in blocked] == [True, False, False]  # 4 m blocks 3 m only
    assert [bool(b[2, 4]) for b in blocked] == [True, True, False]  # 6 m blocks 3 m and 5 m
    assert sc.planner.inter_robot == "cell"
    assert "altitudes  3 levels at 3, 5, 7 m, <= 2 levels per step; inter-robot rule cell" in describe(sc)
    assert summary(sc)["motion"]["altitudes"] == [3.0, 5.0, 7.0]


def test_one_altitude_is_todays_scenario_bit_for_bit(tmp_path):
    plain = load(tmp_path, base(tmp_path))
    one = load(tmp_path, base(tmp_path, altitudes=[5], max_climb=1))
    assert one.motion == plain.motion and one.motion.altitudes == ()
    assert summary(one) == summary(plain) and scenario_digest(one) == scenario_digest(plain)
    assert "altitudes" not in summary(plain)["motion"] and "inter_robot" not in summary(plain)["planner"]
    assert plain.altitudes == (5.0,) and plain.n_levels == 1
    assert scenario_digest(load(tmp_path, base(tmp_path, altitudes=[5, 7]))) != scenario_digest(plain)


@pytest.mark.parametrize("value, message", [
    ("high", "motion.altitudes: expected a list of 1 to 16 increasing altitudes in m, e.g. [3, 5, 7], got 'high'"),
    ([], "motion.altitudes: expected a list of 1 to 16 increasing altitudes in m"),
    ([3, "x"], "motion.altitudes[1]: expected a number > 0, got 'x' (str)"),
    ([3, -1], "motion.altitudes[1]: must be > 0, got -1"),
    ([5, 3], "motion.altitudes[1]: altitudes must be strictly increasing, got 3 after 5"),
    ([3, 3], "motion.altitudes[1]: altitudes must be strictly increasing, got 3 after 3"),
    ([5, 2000], "motion.altitudes[1]: must be <= 1000 (MAX_HEIGHT: float32 geometry), got 2000"),
    (list(range(1, 18)), "motion.altitudes: 17 levels, more than MAX_LEVELS 16"),
])
def test_bad_altitudes_name_the_key_and_what_was_expected(tmp_path, value, message):
    assert message in error(tmp_path, base(tmp_path, altitudes=value))


@pytest.mark.parametrize("value, message", [
    (0, "motion.max_climb: must be >= 1, got 0"),
    (1.5, "motion.max_climb: expected an integer >= 1, got 1.5"),
    (16, "motion.max_climb: must be <= 15 (MAX_CLIMB: at most 15 levels apart), got 16"),
])
def test_bad_max_climb(tmp_path, value, message):
    assert message in error(tmp_path, base(tmp_path, altitudes=[3, 5], max_climb=value))


def test_inter_robot_rule_is_checked_with_a_suggestion(tmp_path):
    data = base(tmp_path, altitudes=[3, 5])
    data["planner"] = {"inter_robot": "cell-and-levels"}
    assert ("planner.inter_robot: expected one of cell, cell-and-level, got 'cell-and-levels' "
            "(did you mean 'cell-and-level'?)") in error(tmp_path, data)
    data["planner"] = {"inter_robot": "cell-and-level"}
    assert load(tmp_path, data).planner.inter_robot == "cell-and-level"


def test_a_start_altitude_not_in_the_list_is_an_error(tmp_path):
    msg = error(tmp_path, base(tmp_path, z=(5, 6), altitudes=[3, 5, 7]))
    assert "robots[1].start: start z = 6 is not one of motion.altitudes [3, 5, 7]" in msg
    # without levels the flight altitude rule stands, as before
    plain = error(tmp_path, base(tmp_path, z=(5, 6)))
    assert "robots[1].start: start z = 6, robots fly at the flight altitude 5" in plain


def test_a_start_is_blocked_at_its_own_level_only(tmp_path):
    data = base(tmp_path, altitudes=[3, 5, 7])
    data["robots"][0]["start"] = [4.5, 2.5, 3, 0.0]  # cell (4, 2) is 4 m high
    assert "start (4.5, 2.5) is inside blocked cell [4, 2] (height 4 >= altitude 3)" in error(tmp_path, data)
    ok = copy.deepcopy(data)
    ok["robots"][0]["start"] = [4.5, 2.5, 5, 0.0]
    assert load(tmp_path, ok).start_levels(0).tolist() == [1, 1]


def test_starts_csv_z_gives_the_level(tmp_path):
    data = base(tmp_path, altitudes=[3, 5, 7])
    for r in data["robots"]:
        del r["start"]
    (tmp_path / "starts.csv").write_text("x,y,z,theta\n0.5,0.5,7,0\n5.5,0.5,3,0\n0.5,5.5,5,0\n5.5,5.5,4,0\n")
    data["starts"] = "starts.csv"
    msg = error(tmp_path, data)
    assert "starts.csv" in msg and "configuration 1, robot 1 (line 5)" in msg and "start z = 4" in msg
    (tmp_path / "starts.csv").write_text("x,y,z,theta\n0.5,0.5,7,0\n5.5,0.5,3,0\n")
    assert load(tmp_path, data).start_levels(0).tolist() == [2, 0]
