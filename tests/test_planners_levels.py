"""Planning over altitude levels (planners/levels.py with sequential, round robin and exact): the
optimum over levels equals plain enumeration with real EGL densities, the exact planner is never
below the greedy ones, the inter-robot rules, oracle keys at the flight altitude, run records."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from greedy_perspectives import scenario as S
from greedy_perspectives.metrics import collisions, evaluate
from greedy_perspectives.planners import levels, plan
from greedy_perspectives.runs.record import _csv_text, run_record

from .planning_world import CAM, tiny_oracle


def level_scenario(tmp_path, starts=((0, 0, 1, 0), (5, 0, 1, 2)), horizon=3, rule="cell", eps=30.0, turns=True):
    """6 x 6 map: (2, 4) 6 m (blocks 3 and 5 m), (4, 2) 4 m (blocks 3 m); one actor; levels 3, 5, 7 m."""
    hm = np.zeros((6, 6))
    hm[2, 4] = 6.0
    hm[4, 2] = 4.0
    np.save(tmp_path / "map.npy", hm)
    alts = [3, 5, 7]
    traj = [[2.5 + 0.4 * t, 2.5 + 0.3 * t, 0.2 * t] for t in range(horizon)]
    data = {
        "name": "tiny-levels",
        "world": {"height_map": "map.npy", "grid_size": 1, "flight_altitude": 5, "time_step": 0.3, "horizon": horizon},
        "motion": {"headings": 8, "max_translation": 1.5, "max_heading_change": 0.7854 if turns else 0,
                   "altitudes": alts, "max_climb": 1},
        "robots": [{"name": f"r{i}", "camera": dict(CAM, tilt=1.2 if i == 0 else 1.4),
                    "start": [s[0] + 0.5, s[1] + 0.5, alts[s[2]], s[3] * math.pi / 4]} for i, s in enumerate(starts)],
        "actors": [{"name": "a", "shape": {"type": "box", "width": 1, "length": 1, "height": 2.5}, "trajectory": traj}],
        "planner": {"stationary_reward": eps, "inter_robot_constraints": True, "round_robin_iterations": 3,
                    "inter_robot": rule},
    }
    return S.from_dict(data, tmp_path / "scenario.yaml")


def enumerate_level_trajectories(sc, start):
    """Every feasible (T, 4) trajectory x, y, level, heading by plain recursion (no mdp code)."""
    moves = [tuple(m) for m in sc.motion.translations(1.0)]
    turns = list(sc.motion.heading_changes())
    alts, K, T = sc.altitudes, sc.motion.headings, sc.horizon
    hm = sc.world.height_map
    out = []

    def rec(path):
        if len(path) == T:
            out.append(np.array(path, dtype=np.int64))
            return
        x, y, lv, h = path[-1]
        for (dx, dy), dl, dh in itertools.product(moves, (0, -1, 1), turns):
            a, b, c = x + dx, y + dy, lv + dl
            if 0 <= a < 6 and 0 <= b < 6 and 0 <= c < len(alts) and hm[a, b] < alts[c]:
                rec(path + [(a, b, c, (h + dh) % K)])

    rec([tuple(int(v) for v in start)])
    return out


def pose_densities(oracle, sc, robot, trajs):
    """(n, T, F) float64 densities by the oracle's continuous-pose query at each level's z."""
    out = []
    for tr in trajs:
        rows = []
        for t, (x, y, lv, h) in enumerate(tr):
            pose = [[x + 0.5, y + 0.5, sc.altitudes[lv], 2 * math.pi * h / 8]]
            rows.append(oracle.densities_at(robot, pose, t)[0])
        out.append(rows)
    return np.asarray(out, dtype=np.float64)


def stationary_value(trajs, eps):
    return np.array([eps * float(((np.diff(tr[:, :3], axis=0) == 0).all(axis=1)).sum()) for tr in trajs])


def test_single_robot_optimum_over_levels_equals_enumeration(tmp_path, make_renderer):
    sc = level_scenario(tmp_path, starts=((1, 1, 1, 0),))
    with tiny_oracle(sc, make_renderer) as oracle:
        res = plan("sequential", sc, oracle, 0)
        trajs = enumerate_level_trajectories(sc, levels.start_rows(sc, 0)[0])
        dens = pose_densities(oracle, sc, 0, trajs)
        value = np.sqrt(dens).sum(axis=(1, 2)) + stationary_value(trajs, sc.planner.stationary_reward)
        assert res.objective == pytest.approx(value.max(), rel=1e-6)
        assert res.robots[0].states.shape == (3, 4)
        assert res.robots[0].poses[:, 2].tolist() == [sc.altitudes[lv] for lv in res.robots[0].states[:, 2]]
        assert set(np.unique(np.concatenate([tr[:, 2] for tr in trajs]))) == {0, 1, 2}


@pytest.mark.parametrize("rule", ["cell", "cell-and-level"])
def test_exact_over_levels_equals_enumeration_of_pairs(tmp_path, make_renderer, rule):
    sc = level_scenario(tmp_path, starts=((1, 1, 1, 0), (2, 1, 0, 2)), rule=rule, turns=False)
    with tiny_oracle(sc, make_renderer) as oracle:
        starts = levels.start_rows(sc, 0)
        trajs = [enumerate_level_trajectories(sc, s) for s in starts]
        dens = [pose_densities(oracle, sc, i, tr) for i, tr in enumerate(trajs)]
        eps = sc.planner.stationary_reward
        joint = (np.sqrt(dens[0][:, None] + dens[1][None, :]).sum(axis=(2, 3))
                 + stationary_value(trajs[0], eps)[:, None] + stationary_value(trajs[1], eps)[None, :])
        k = 3 if rule == "cell-and-level" else 2
        c0, c1 = np.array(trajs[0])[:, :, :k], np.array(trajs[1])[:, :, :k]
        clash = (c0[:, None] == c1[None, :]).all(axis=3).any(axis=2)
        joint = np.where(clash, -np.inf, joint)
        res = plan("exact", sc, oracle, 0)
        assert res.objective == pytest.approx(joint.max(), rel=1e-6)
        assert collisions(res, sc) == (0, 0, 0)
        for name in ("sequential", "round-robin"):
            greedy = plan(name, sc, oracle, 0)
            assert greedy.objective <= res.objective * (1 + 1e-9)
            assert collisions(greedy, sc) == (0, 0, 0)


def test_stacking_is_allowed_only_under_cell_and_level(tmp_path):
    # a TableOracle-like setting: both robots want cell (2, 2); only stacked can both have it
    from .planning_world import TableOracle

    class LevelTable(TableOracle):
        def densities(self, robot, states, inside="blind", altitude=None):  # the same at every level
            return super().densities(robot, states, inside)

    tables = [np.zeros((3, 6, 6)) for _ in range(2)]
    tables[0][1:, 2, 2] = tables[1][1:, 2, 2] = 100.0
    for rule, expected in (("cell", 20.0), ("cell-and-level", 40.0)):
        sc = level_scenario(tmp_path, starts=((1, 1, 1, 0), (3, 3, 2, 0)), rule=rule, eps=0.0)
        for name in ("exact", "sequential", "round-robin"):
            res = plan(name, sc, LevelTable(tables), 0)
            assert res.objective == pytest.approx(expected), name  # 10 per robot-step at (2, 2): one robot or both
            assert collisions(res, sc)[1] == 0
            assert evaluate(res, sc).inter_robot_collisions == 0


def test_flight_altitude_level_keys_as_the_plain_scenario(tmp_path, make_renderer):
    sc = level_scenario(tmp_path)
    with tiny_oracle(sc, make_renderer) as oracle:
        st = np.array([[1, 1, 1, 0, 0], [1, 1, 0, 0, 0], [1, 1, 2, 3, 2]])
        d = levels.densities(oracle, sc, 0, st)
        assert oracle.memo_size(0) == (1, 0)  # the 5 m state in the plain dense memo (3 m, 7 m: their own)
        np.testing.assert_array_equal(d[0], oracle.densities(0, [[1, 1, 0, 0]])[0])
        np.testing.assert_array_equal(d[1], oracle.densities_at(0, [[1.5, 1.5, 3.0, 0.0]], 0)[0])
        np.testing.assert_array_equal(d[2], oracle.densities_at(0, [[1.5, 1.5, 7.0, 3 * math.pi / 4]], 2)[0])


def test_run_records_carry_levels_and_z(tmp_path, make_renderer):
    sc = level_scenario(tmp_path, starts=((1, 1, 1, 0),))
    with tiny_oracle(sc, make_renderer) as oracle:
        res = plan("sequential", sc, oracle, 0)
        rec = run_record(res, evaluate(res, sc), sc)
        tr = rec["trajectories"][0]
        assert tr["levels"] == res.robots[0].states[:, 2].tolist()
        assert [p[2] for p in tr["poses"]] == [sc.altitudes[lv] for lv in tr["levels"]]
        head = _csv_text(res).splitlines()[0].split(",")
        assert head[-4:] == ["r0.cx", "r0.cy", "r0.level", "r0.heading"]


def test_planners_without_levels_refuse_a_level_scenario(tmp_path):
    sc = level_scenario(tmp_path)
    with pytest.raises(ValueError, match="planner 'receding' does not plan over altitude levels"):
        plan("receding", sc, None, 0)  # type: ignore[arg-type]
