"""scenario.checks: actors overlapping obstacle cells, found exactly on constructed cases (axis
aligned, rotated, touching), and warned about by ``scenario validate`` without failing it."""

from __future__ import annotations

import json
import math

import numpy as np
from click.testing import CliRunner

from greedy_perspectives import scenario as S
from greedy_perspectives.cli import cli
from greedy_perspectives.scenario.checks import actor_overlaps


def world_with(tmp_path, poses, heights=None, shape=None):
    hm = np.zeros((6, 6))
    for (i, j), h in (heights or {(3, 3): 2.5, (1, 4): 6.0}).items():
        hm[i, j] = h
    np.save(tmp_path / "map.npy", hm)
    cam = {"focal": 2500, "width": 4000, "height": 3000, "render_scale": 0.05, "tilt": 1.2}
    data = {"name": "overlaps", "world": {"height_map": "map.npy", "grid_size": 1, "flight_altitude": 5,
                                          "time_step": 0.3, "horizon": len(poses)},
            "motion": {"headings": 8, "max_translation": 1.5, "max_heading_change": 0.7854},
            "robots": [{"name": "r0", "camera": cam, "start": [0.5, 0.5, 5, 0]}],
            "actors": [{"name": "walker", "shape": shape or {"type": "box", "width": 1, "length": 1, "height": 2.5},
                        "trajectory": [list(p) for p in poses]}]}
    (tmp_path / "scenario.yaml").write_text(json.dumps(data))  # JSON is YAML
    return S.from_dict(data, tmp_path / "scenario.yaml")


def test_axis_aligned_rotated_and_touching_footprints(tmp_path):
    poses = [(3.5, 3.5, 0.0),  # on cell (3, 3) exactly: coplanar tops
             (2.5, 3.5, 0.0),  # beside it, sharing an edge only: no overlap
             (2.5, 2.5, math.pi / 4),  # rotated 45 deg at (2.5, 2.5): reaches 0.707 m, not into (3, 3)
             (2.8, 2.8, math.pi / 4),  # the rotated corner now reaches x = 3.51: overlaps (3, 3)
             (1.5, 4.2, 0.0)]  # the 6 m cell (1, 4), and not (1, 3) below since y from 3.7
    found = [(o.t, o.cell, o.cell_height) for o in actor_overlaps(world_with(tmp_path, poses))]
    assert found == [(0, (3, 3), 2.5), (3, (3, 3), 2.5), (4, (1, 4), 6.0)]
    o = actor_overlaps(world_with(tmp_path, poses))[0]
    assert o.message() == "actor 'walker' (#0) at step 0 overlaps obstacle cell (3, 3) (height 2.5 m; coplanar tops)"


def test_cylinder_footprint_and_validate_warns_without_failing(tmp_path):
    cyl = {"type": "cylinder", "radius": 0.6, "height": 2.0, "sides": 8}
    sc = world_with(tmp_path, [(2.5, 3.5, 0.0), (2.3, 3.5, 0.0)], shape=cyl)
    assert [(o.t, o.cell) for o in actor_overlaps(sc)] == [(0, (3, 3))]  # 0.1 m into the cell, then clear
    r = CliRunner().invoke(cli, ["scenario", "validate", str(tmp_path / "scenario.yaml")])
    assert r.exit_code == 0 and r.stdout.startswith("ok: ")
    assert "warning: " in r.stderr
    assert "at step 0 overlaps obstacle cell (3, 3) (height 2.5 m; actor 2 m tall)" in r.stderr
