"""The text summary and map of a scenario (scenario/describe.py): exact text for a tiny world."""

from __future__ import annotations

import numpy as np
import pytest

from greedy_perspectives import scenario as S
from greedy_perspectives.scenario.describe import describe, text_map

CAM = {"focal": 2500, "width": 4000, "height": 3000}


def tiny(tmp_path, **changes):
    """A 4 x 3 map: cell [1, 2] blocks flight (6 m), cell [3, 0] only occludes (2 m); one actor
    walking from (0.5, 0.5) to (2.5, 0.5); robots r0 in cell (3, 2) and r1 in cell (0, 2)."""
    hm = np.zeros((4, 3))
    hm[1, 2] = 6.0
    hm[3, 0] = 2.0
    np.save(tmp_path / "map.npy", hm)
    data = {
        "name": "tiny",
        "world": {"height_map": "map.npy", "grid_size": 1, "flight_altitude": 5, "time_step": 0.5, "horizon": 2},
        "motion": {"headings": 8, "max_translation": 1.5, "max_heading_change": 0.7854},
        "actors": [{"name": "a", "shape": {"type": "box", "width": 1, "length": 1, "height": 2.5},
                    "trajectory": [[0.5, 0.5, 0], [2.5, 0.5, 0]]}],
        "robots": [{"name": "r0", "camera": dict(CAM, tilt=1.2), "start": [3.5, 2.5, 5, 0]},
                   {"name": "r1", "camera": dict(CAM, tilt=1.4), "start": [0.5, 2.5, 5, 1.6]}],
    }
    data.update(changes)
    return S.from_dict(data, tmp_path / "scenario.yaml")


def test_describe_gives_the_exact_summary_and_map(tmp_path):
    sc = tiny(tmp_path)
    assert describe(sc).split("\n") == [
        "tiny",
        f"  file       {tmp_path / 'scenario.yaml'}",
        "  world      4 x 3 cells of 1 m (4 x 3 m), flight altitude 5 m, 2 steps of 0.5 s",
        "  obstacles  2 cells above ground (max 6 m), 1 reach the flight altitude",
        "  motion     8 headings; per step: <= 1.5 m (9 moves incl. staying), <= 0.7854 rad "
        "(heading changes -1, 0, +1)",
        "  actors     1",
        "    a          box 1 x 1 x 2.5 m; (0.5, 0.5) -> (2.5, 0.5), path 2.0 m",
        "  robots     2",
        "    r0         focal 2500 px, 4000 x 3000 px, tilt 1.2 rad (21 deg below the horizon), rendered 400 x 300",
        "    r1         focal 2500 px, 4000 x 3000 px, tilt 1.4 rad (10 deg below the horizon), rendered 400 x 300",
        "  starts     1 configuration (from the robots' start poses); states (x, y, heading):",
        "     0: (3,2,0) (0,2,2)",
        "  planner    stationary reward 100, inter-robot constraints on, round robin 5 iterations",
        "  formation  (none)",
        "",
        "  map (y up; # blocks flight, + occludes only, * actor path, a/A actor start/end, digits: robots of start 0)",
        "    2 1 # . 0",
        "    1 . . . .",
        "    0 a . A +",
        "      0 1 2 3",
    ]


def test_describe_without_the_map_is_the_summary_alone(tmp_path):
    sc = tiny(tmp_path)
    full = describe(sc)
    assert describe(sc, draw_map=False) == full[:full.index("\n\n  map")]
    assert "\n".join(text_map(sc)) == full[full.index("  map"):]


def test_describe_shows_velocities_cylinders_planner_and_formation(tmp_path):
    sc = tiny(tmp_path, description="a test",
              motion={"headings": 8, "max_speed": 5, "max_yaw_rate": 1},
              actors=[{"name": "can", "shape": {"type": "cylinder", "radius": 0.5, "height": 2, "sides": 8},
                       "trajectory": [[0.5, 0.5, 0], [0.5, 1.5, 0]]}],
              planner={"stationary_reward": 30, "inter_robot_constraints": False, "round_robin_iterations": 3},
              formation={"robots_per_actor": 2, "radius": 2.5, "height": 5, "camera": dict(CAM, tilt=1.4)})
    lines = describe(sc, draw_map=False).split("\n")
    assert lines[0] == "tiny: a test"
    # 5 m/s x 0.5 s = 2.5 m: 21 offsets; 1 rad/s x 0.5 s = 0.5 rad, under one heading step
    assert lines[4] == ("  motion     8 headings; from velocities x time step: <= 2.5 m (21 moves incl. staying), "
                        "<= 0.5 rad (heading changes 0)")
    assert lines[6] == "    can        cylinder r 0.5 m, h 2 m, 8 sides; (0.5, 0.5) -> (0.5, 1.5), path 1.0 m"
    assert lines[-2] == "  planner    stationary reward 30, inter-robot constraints off, round robin 3 iterations"
    assert lines[-1] == ("  formation  2 per actor (2 robots), radius 2.5 m, height 5 m, 8 orientations, "
                         "tilt 1.4 rad")


@pytest.mark.parametrize("name", ["split", "large"])
def test_describe_of_a_shipped_scenario_lists_every_start_configuration(name):
    sc = S.load(name)
    text = describe(sc)
    assert f"  starts     10 configurations ({sc.starts_file}); states (x, y, heading):" in text
    for k in range(sc.n_starts):
        assert f"    {k:>2}: " + " ".join(f"({x},{y},{h})" for x, y, h in sc.start_states(k)) in text
    nx, ny = sc.world.shape
    assert len(text_map(sc)) == 1 + ny + 1 and all(len(row) == 6 + 2 * nx - 1 for row in text_map(sc)[1:])
