"""Scenario loading: the five paper scenarios match Table I; every bad input gets one exact message."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from greedy_perspectives import scenario as S
from greedy_perspectives.errors import ScenarioError

from .conftest import PAPER_SCENARIOS, SCENARIOS

# Paper Table I: robots, actors, time steps, obstacles block the flight altitude; plus the
# formation's robot count (Forest gets a third robot "for free").
TABLE_I = {
    "merge": (4, 2, 17, True, 4),
    "corridor": (2, 2, 17, True, 2),
    "forest": (2, 3, 20, True, 3),
    "large": (18, 6, 10, False, 18),
    "split": (4, 2, 15, True, 4),
}


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_paper_scenarios_match_table_i(name):
    sc = S.load(name)
    robots, actors, steps, blocks, formation_robots = TABLE_I[name]
    assert (sc.n_robots, sc.n_actors, sc.horizon, sc.world.blocks_flight) == (robots, actors, steps, blocks)
    assert sc.formation.robots_per_actor * sc.n_actors == formation_robots
    assert sc.n_starts == 10
    assert all(s.shape == (robots, 4) for s in sc.starts)
    assert sc.world.height_map.shape == (30, 30)
    assert all(a.trajectory.shape == (steps, 3) for a in sc.actors)
    assert all(a.shape == S.Box(1, 1, 2.5) for a in sc.actors)


# Tilts as the authors' files ship them (REFERENCE.md: robot 0 1.2 and the others 1.4; Corridor
# reversed; Large repeats the pattern of four, so robots 0, 4, 8 and 12 have 1.2).
SHIPPED_TILTS = {
    "split": [1.2, 1.4, 1.4, 1.4],
    "merge": [1.2, 1.4, 1.4, 1.4],
    "corridor": [1.4, 1.2],
    "forest": [1.2, 1.4],
    "large": [1.2 if i in (0, 4, 8, 12) else 1.4 for i in range(18)],
}


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_paper_scenarios_keep_shipped_tilts_and_formation_settings(name):
    sc = S.load(name)
    assert [r.camera.tilt for r in sc.robots] == SHIPPED_TILTS[name]
    radius = {"split": 5, "merge": 5, "corridor": 5, "forest": 4, "large": 4}[name]
    per_actor = {"split": 2, "merge": 2, "corridor": 1, "forest": 1, "large": 3}[name]
    assert (sc.formation.radius, sc.formation.robots_per_actor, sc.formation.height,
            sc.formation.camera.tilt, sc.formation.orientations) == (radius, per_actor, 5, 1.4, 8)
    cam = sc.robots[0].camera
    assert (cam.focal, cam.width, cam.height, cam.render_size) == (2500, 4000, 3000, (400, 300))


def test_paper_motion_model_is_eight_neighbours_and_one_heading_step():
    sc = S.load("split")
    moves = sc.motion.translations(sc.world.grid_size)
    assert len(moves) == 9 and moves[0].tolist() == [0, 0]
    assert sorted(map(tuple, moves.tolist())) == sorted((dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1))
    assert sc.motion.heading_changes().tolist() == [0, -1, 1]


def test_velocity_form_multiplies_by_time_step(scenario_copy):
    folder, data, write = scenario_copy("split")
    data["motion"] = {"headings": 8, "max_speed": 0.8, "max_yaw_rate": 0.1}
    sc = S.load(write())
    assert sc.motion.source == "velocity"
    assert math.isclose(sc.motion.max_translation, 0.24)
    # the authors' velocities allow no motion at all: only staying, only the same heading
    assert sc.motion.translations(1.0).tolist() == [[0, 0]]
    assert sc.motion.heading_changes().tolist() == [0]


def test_start_state_uses_floor_and_truncated_heading():
    sc = S.load("split")
    # config 0 rows: (15,1,0) (12,3,-1.5) (16,6,-3.1415) (19,3,1.5)
    assert sc.start_states(0).tolist() == [[15, 1, 0], [12, 3, 7], [16, 6, 5], [19, 3, 1]]


def test_corridor_stray_space_is_tolerated():
    sc = S.load("corridor")
    text = (SCENARIOS / "corridor" / "starts.csv").read_text()
    assert "9,8 ,5,1.5" in text
    assert any(np.allclose(s, [9, 8, 5, 1.5]) for c in sc.starts for s in c)


def test_with_robots_keeps_the_first_k():
    sc = S.load("large").with_robots(3)
    assert sc.n_robots == 3 and all(s.shape == (3, 4) for s in sc.starts)
    assert np.array_equal(sc.starts[4], S.load("large").starts[4][:3])


def test_loaded_values_are_frozen():
    sc = S.load("split")
    with pytest.raises(Exception):
        sc.world.height_map[0, 0] = 3.0
    with pytest.raises(Exception):
        sc.name = "x"  # type: ignore[misc]


# ----------------------------------------------------------------------------------------------
# Bad input: each case asserts the exact message.
# ----------------------------------------------------------------------------------------------


def _error(path) -> str:
    with pytest.raises(ScenarioError) as info:
        S.load(path)
    return str(info.value)


def test_missing_key(scenario_copy):
    folder, data, write = scenario_copy()
    del data["world"]["horizon"]
    p = write()
    assert _error(p) == f"{p}: world.horizon: missing (an integer >= 1)"


def test_wrong_type(scenario_copy):
    folder, data, write = scenario_copy()
    # the shipped file shares one camera mapping between robots (a YAML anchor): copy it first
    data["robots"][2]["camera"] = dict(data["robots"][2]["camera"], tilt="steep")
    p = write()
    assert _error(p) == f"{p}: robots[2].camera.tilt: expected a number, got 'steep' (str)"


def test_boolean_given_as_number_is_a_wrong_type(scenario_copy):
    folder, data, write = scenario_copy()
    data["planner"]["inter_robot_constraints"] = 1
    p = write()
    assert _error(p) == f"{p}: planner.inter_robot_constraints: expected true or false, got 1 (int)"


@pytest.mark.parametrize("value,shown", [(float("nan"), "nan"), (float("inf"), "inf")])
def test_nan_or_inf(scenario_copy, value, shown):
    folder, data, write = scenario_copy()
    data["actors"][0]["trajectory"][3][1] = value
    p = write()
    assert _error(p) == f"{p}: actors[0].trajectory[3][1]: must be finite, got {shown}"


def test_trajectory_length_differs_from_horizon(scenario_copy):
    folder, data, write = scenario_copy()
    data["actors"][1]["trajectory"].pop()
    p = write()
    assert _error(p) == f"{p}: actors[1].trajectory: 14 poses, horizon is 15"


def test_negative_size(scenario_copy):
    folder, data, write = scenario_copy()
    data["actors"][0]["shape"]["height"] = -2.5
    p = write()
    assert _error(p) == f"{p}: actors[0].shape.height: must be > 0, got -2.5"


def test_negative_radius_of_formation(scenario_copy):
    folder, data, write = scenario_copy()
    data["formation"]["radius"] = -5
    p = write()
    assert _error(p) == f"{p}: formation.radius: must be > 0, got -5"


def test_unknown_key_suggests_the_close_one(scenario_copy):
    folder, data, write = scenario_copy()
    data["world"]["horizn"] = data["world"].pop("horizon")
    p = write()
    # a misspelt required key is reported as misspelt, not as missing
    assert _error(p) == f"{p}: world.horizn: unknown key (did you mean 'horizon'?)"
    del data["world"]["horizn"]
    data["wrld"] = {}
    p = write()
    assert _error(p) == f"{p}: wrld: unknown key (did you mean 'world'?)"


def test_unknown_key_in_shape(scenario_copy):
    folder, data, write = scenario_copy()
    data["actors"][0]["shape"]["heigth"] = 2
    p = write()
    assert _error(p) == f"{p}: actors[0].shape.heigth: unknown key (did you mean 'height'?)"


def test_unknown_shape_type(scenario_copy):
    folder, data, write = scenario_copy()
    data["actors"][0]["shape"] = {"type": "cylindre", "radius": 0.5, "height": 2, "sides": 8}
    p = write()
    assert _error(p) == f"{p}: actors[0].shape.type: expected 'box' or 'cylinder', got 'cylindre' (did you mean 'cylinder'?)"


def test_cylinder_actor_loads(scenario_copy):
    folder, data, write = scenario_copy()
    data["actors"][0]["shape"] = {"type": "cylinder", "radius": 0.5, "height": 2, "sides": 8}
    sc = S.load(write())
    assert sc.actors[0].shape == S.Cylinder(0.5, 2.0, 8)


def test_height_map_missing_file(scenario_copy):
    folder, data, write = scenario_copy()
    (folder / "map.npy").unlink()
    p = write()
    assert _error(p) == f"{p}: world.height_map: file not found: {folder / 'map.npy'}"


def test_height_map_not_2d(scenario_copy):
    folder, data, write = scenario_copy()
    np.save(folder / "map.npy", np.zeros((30, 30, 2)))
    p = write()
    assert _error(p) == f"{p}: world.height_map: {folder / 'map.npy'}: expected a 2-D array, got shape (30, 30, 2)"


def test_height_map_not_finite(scenario_copy):
    folder, data, write = scenario_copy()
    hm = np.load(folder / "map.npy")
    hm[3, 4] = np.nan
    np.save(folder / "map.npy", hm)
    p = write()
    assert _error(p) == f"{p}: world.height_map: {folder / 'map.npy'}: heights must be finite, cell [3, 4] is nan"


def test_height_map_not_an_array(scenario_copy):
    folder, data, write = scenario_copy()
    (folder / "map.npy").write_text("not numpy")
    p = write()
    assert _error(p).startswith(f"{p}: world.height_map: cannot read {folder / 'map.npy'} as a .npy array")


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


def test_invalid_yaml_names_the_line(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("world:\n  horizon: [1, 2\n")
    assert _error(p).startswith(f"{p}: line 3: invalid YAML")


def test_unknown_shipped_name_suggests():
    assert _error("spilt") == "spilt: no such file or shipped scenario (did you mean 'split'?)"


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
