"""Reading and validating scenario YAML (scenario/reader.py): the paper's five match Table I, and
every bad input gets one exact message naming the file and the key path."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from greedy_perspectives import scenario as S
from greedy_perspectives.errors import ScenarioError
from greedy_perspectives.scenario.catalog import PAPER_SCENARIOS
from greedy_perspectives.scenario.model import DEFAULT_FAR, DEFAULT_NEAR, DEFAULT_RENDER_SCALE


def _error(path) -> str:
    with pytest.raises(ScenarioError) as info:
        S.load(path)
    return str(info.value)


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


def test_velocity_form_multiplies_by_time_step(scenario_copy):
    folder, data, write = scenario_copy("split")
    data["motion"] = {"headings": 8, "max_speed": 0.8, "max_yaw_rate": 0.1}
    sc = S.load(write())
    assert sc.motion.source == "velocity"
    assert math.isclose(sc.motion.max_translation, 0.24)
    # the authors' velocities allow no motion at all: only staying, only the same heading
    assert sc.motion.translations(1.0).tolist() == [[0, 0]]
    assert sc.motion.heading_changes().tolist() == [0]


def test_camera_defaults_are_the_named_constants(scenario_copy):
    folder, data, write = scenario_copy()
    cam = {k: v for k, v in data["robots"][0]["camera"].items() if k not in ("render_scale", "near", "far")}
    data["robots"][0]["camera"] = cam
    c = S.load(write()).robots[0].camera
    assert (c.render_scale, c.near, c.far) == (DEFAULT_RENDER_SCALE, DEFAULT_NEAR, DEFAULT_FAR)


def test_far_must_exceed_near_and_render_scale_is_at_most_one(scenario_copy):
    folder, data, write = scenario_copy()
    data["robots"][1]["camera"] = dict(data["robots"][1]["camera"], near=5, far=1)
    p = write()
    assert _error(p) == f"{p}: robots[1].camera.far: must be greater than near (5), got 1"
    data["robots"][1]["camera"] = dict(data["robots"][1]["camera"], near=0.1, far=1000, render_scale=2)
    p = write()
    assert _error(p) == f"{p}: robots[1].camera.render_scale: must be <= 1, got 2"


# ----------------------------------------------------------------------------------------------
# Bad input: each case asserts the exact message.
# ----------------------------------------------------------------------------------------------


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
    assert _error(p) == (f"{p}: actors[0].shape.type: expected 'box' or 'cylinder', got 'cylindre' "
                         "(did you mean 'cylinder'?)")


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
    assert _error(p).startswith(f"{p}: world.height_map: cannot read {folder / 'map.npy'}: a height map must be a "
                                "NumPy .npy file (np.save of a 2-D array of heights in m, no pickled objects); "
                                "numpy says: ")


def test_a_height_map_given_as_a_png_names_the_accepted_format(scenario_copy):
    folder, data, write = scenario_copy()
    (folder / "map.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(64))
    data["world"]["height_map"] = "map.png"
    p = write(data)
    assert _error(p) == (f"{p}: world.height_map: cannot read {folder / 'map.png'}: a height map must be a NumPy "
                         ".npy file (np.save of a 2-D array of heights in m, no pickled objects); it is a PNG image")


def test_invalid_yaml_names_the_line(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("world:\n  horizon: [1, 2\n")
    assert _error(p).startswith(f"{p}: line 3: invalid YAML")


def test_from_dict_resolves_files_against_the_given_path(scenario_copy):
    folder, data, write = scenario_copy()
    sc = S.from_dict(yaml.safe_load(write().read_text()), folder / "scenario.yaml")
    ref = S.load(folder)
    assert (sc.path, sc.starts_file, sc.world.height_map_file) == (ref.path, "starts.csv", "map.npy")
    assert np.array_equal(sc.world.height_map, ref.world.height_map) and sc.n_starts == ref.n_starts
