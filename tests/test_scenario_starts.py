"""The starts CSV and the checks of start poses (scenario/starts.py): exact messages naming the CSV,
the configuration, the robot and the line."""

from __future__ import annotations

import numpy as np
import pytest

from greedy_perspectives import scenario as S
from greedy_perspectives.errors import ScenarioError
from greedy_perspectives.scenario.starts import read_starts_csv

from .conftest import SCENARIOS


def _error(path) -> str:
    with pytest.raises(ScenarioError) as info:
        S.load(path)
    return str(info.value)


def test_corridor_stray_space_is_tolerated():
    sc = S.load("corridor")
    text = (SCENARIOS / "corridor" / "starts.csv").read_text()
    assert "9,8 ,5,1.5" in text
    assert any(np.allclose(s, [9, 8, 5, 1.5]) for c in sc.starts for s in c)


def test_start_outside_the_map(scenario_copy):
    folder, data, write = scenario_copy()
    csv = folder / "starts.csv"
    lines = csv.read_text().splitlines()
    lines[3] = "31,2,5,0"  # configuration 0, robot 2
    csv.write_text("\n".join(lines) + "\n")
    p = write()
    assert _error(p) == (f"{csv}: configuration 0, robot 2 (line 4): start (31, 2) is outside the map "
                         "(x in [0, 30), y in [0, 30))")


def test_start_inside_a_blocked_cell(scenario_copy):
    folder, data, write = scenario_copy()
    csv = folder / "starts.csv"
    lines = csv.read_text().splitlines()
    lines[6] = "10.5,12.5,5,0"  # configuration 1, robot 1; split's wall covers x 8..21, y 10..14
    csv.write_text("\n".join(lines) + "\n")
    p = write()
    assert _error(p) == (f"{csv}: configuration 1, robot 1 (line 7): start (10.5, 12.5) is inside blocked "
                         "cell [10, 12] (height 5.5 >= flight altitude 5)")


def test_two_robots_start_in_one_cell(scenario_copy):
    folder, data, write = scenario_copy()
    csv = folder / "starts.csv"
    lines = csv.read_text().splitlines()
    lines[2] = "15.7,1.2,5,0"  # configuration 0, robot 1 in robot 0's cell [15, 1]
    csv.write_text("\n".join(lines) + "\n")
    p = write()
    assert _error(p) == f"{csv}: configuration 0, robot 1 (line 3): robots 0 and 1 both start in cell [15, 1]"


def test_malformed_csv_row(scenario_copy):
    folder, data, write = scenario_copy()
    csv = folder / "starts.csv"
    lines = csv.read_text().splitlines()
    lines[5] = "12, 4,5"
    csv.write_text("\n".join(lines) + "\n")
    p = write()
    assert _error(p) == f"{csv}: line 6: expected 4 comma-separated numbers x,y,z,theta, got 3 fields: '12, 4,5'"


def test_non_number_in_csv(scenario_copy):
    folder, data, write = scenario_copy()
    csv = folder / "starts.csv"
    lines = csv.read_text().splitlines()
    lines[5] = "12, four ,5,0"
    csv.write_text("\n".join(lines) + "\n")
    p = write()
    assert _error(p) == f"{csv}: line 6: y: expected a number, got 'four'"


def test_csv_rows_not_a_multiple_of_robots(scenario_copy):
    folder, data, write = scenario_copy()
    csv = folder / "starts.csv"
    csv.write_text(csv.read_text().rstrip("\n") + "\n1,1,5,0\n")
    p = write()
    assert _error(p) == (f"{csv}: 41 rows is not a multiple of the 4 robots "
                         "(configuration k is rows k*4 .. k*4+3)")


def test_csv_tolerates_spaces_and_blank_lines(scenario_copy):
    folder, data, write = scenario_copy()
    csv = folder / "starts.csv"
    lines = csv.read_text().splitlines()
    lines[1] = "  15 ,  1 , 5 , 0  "
    csv.write_text("\n".join(lines[:3] + [""] + lines[3:]) + "\n\n")
    sc = S.load(write())
    assert sc.start_states(0).tolist()[0] == [15, 1, 0]


def test_start_z_must_be_the_flight_altitude(scenario_copy):
    folder, data, write = scenario_copy()
    csv = folder / "starts.csv"
    lines = csv.read_text().splitlines()
    lines[1] = "15,1,4,0"
    csv.write_text("\n".join(lines) + "\n")
    p = write()
    assert _error(p) == f"{csv}: configuration 0, robot 0 (line 2): start z = 4, robots fly at the flight altitude 5"


def test_per_robot_starts_without_csv(scenario_copy):
    folder, data, write = scenario_copy()
    del data["starts"]
    for i, r in enumerate(data["robots"]):
        r["start"] = [2 + 2 * i, 1, 5, 0]
    sc = S.load(write())
    assert sc.n_starts == 1 and sc.start_states(0)[:, 0].tolist() == [2, 4, 6, 8]
    data["robots"][1]["start"] = [2.5, 1.5, 5, 0]
    p = write()
    assert _error(p) == f"{p}: robots[1].start: robots 0 and 1 both start in cell [2, 1]"


def test_read_starts_csv_splits_rows_into_configurations(tmp_path):
    p = tmp_path / "starts.csv"
    p.write_text("x,y,z,theta\n1,2,5,0\n3,4,5,0.5\n\n5,6,5,1\n7,8,5,1.5\n")
    configs = read_starts_csv(p, 2)
    assert [c.tolist() for c in configs] == [[[1, 2, 5, 0], [3, 4, 5, 0.5]], [[5, 6, 5, 1], [7, 8, 5, 1.5]]]
    assert all(c.dtype == np.float64 for c in configs)


@pytest.mark.parametrize("text, message", [
    ("", "no start poses"),
    ("x,y,z,theta\n", "no start poses"),
    ("1,2,5,nan\n", "line 1: theta: must be finite, got nan"),
], ids=["empty", "header-only", "nan"])
def test_read_starts_csv_rejects(tmp_path, text, message):
    p = tmp_path / "starts.csv"
    p.write_text(text)
    with pytest.raises(ScenarioError) as info:
        read_starts_csv(p, 1)
    assert str(info.value) == f"{p}: {message}"


def test_starts_csv_and_per_robot_starts_are_exclusive(scenario_copy):
    folder, data, write = scenario_copy()
    data["robots"][2]["start"] = [2, 1, 5, 0]
    p = write()
    assert _error(p) == f"{p}: robots[2].start: give start poses either per robot or in the starts CSV, not both"
    del data["starts"]
    p = write()
    assert _error(p) == (f"{p}: robots[0].start: missing (give every robot a start pose, or a 'starts' CSV "
                         "file at the top level)")
    (folder / "starts.csv").unlink()
    data["starts"] = "starts.csv"
    del data["robots"][2]["start"]
    p = write()
    assert _error(p) == f"{folder / 'starts.csv'}: file not found"
