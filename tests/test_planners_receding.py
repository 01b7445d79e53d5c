"""Receding-horizon planning (planners/receding.py) and its predictors (planners/predictors.py).

Exact expectations: the scripted predictor with a window covering the horizon gives the offline
sequential plan bit for bit (Split, and the tiny world); predictors give the documented poses;
bad options are refused naming the option.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from greedy_perspectives.metrics import collisions
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.planners import plan
from greedy_perspectives.planners.predictors import make_predictor
from greedy_perspectives.planners.receding import plan_receding

from .planning_world import TableOracle, corridor_scenario, tiny_oracle, tiny_scenario


def _same_plan(a, b) -> bool:
    return (all(np.array_equal(x.states, y.states) for x, y in zip(a.robots, b.robots))
            and np.array_equal(a.view_reward, b.view_reward) and a.objective == b.objective)


def test_scripted_full_window_equals_the_offline_sequential_plan_on_split(split, split_renderer):
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        offline = plan("sequential", split, o, 2)
        rec = plan("receding", split, o, 2, window=split.horizon, predictor="scripted")
        assert _same_plan(offline, rec) and rec.info["protected_starts"] == []
        assert rec.planner == "receding" and len(rec.measured["replans"]) == split.horizon - 1
        # the scripted future is the stored steps: asked from their dense memo, no posed table (the
        # few misses are the cells other robots hold, which a window asks and the offline plan never
        # explores)
        assert not o._posed and rec.cache["misses"] < 0.01 * rec.cache["hits"]
        short = plan_receding(split, o, 2, window=3, predictor="scripted")
        assert collisions(short, split) == (0, 0, 0)


@pytest.mark.parametrize("compat", ["paper", "authors-start-cells"])
def test_scripted_full_window_keeps_the_offline_start_cell_rule(split, split_renderer, compat):
    # on start 3 the paper's rule (no start cell forbidden) and the authors' (every other robot's
    # start cell forbidden) give different offline plans; the receding planner follows each
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        offline = plan("sequential", split, o, 3, compat=compat)
        assert _same_plan(offline, plan("receding", split, o, 3, window=split.horizon - 1, predictor="scripted",
                                        compat=compat))
        other = plan("sequential", split, o, 3, compat="authors-start-cells" if compat == "paper" else "paper")
        assert not _same_plan(offline, other)


class _PosedTableOracle(TableOracle):
    """:class:`TableOracle` that also takes the receding planner's ``actors=`` (ignored: its
    tables are per step)."""

    def densities(self, robot, states, inside="blind", actors=None):
        return super().densities(robot, states, inside)


def _corridor(tmp_path, starts, tables, compat="paper"):
    sc = corridor_scenario(tmp_path, starts, distinct_cameras=True)  # the planner asks once per camera
    res = plan_receding(sc, _PosedTableOracle(tables), 0, window=2, replan_every=1, predictor="scripted",
                        compat=compat)
    return [r.states[:, 0].tolist() for r in res.robots], res, sc


def _target(cell, T=3):
    tb = np.zeros((T, 6, 3))
    tb[:, cell, 1] = 1e4
    return tb


def test_receding_start_cell_rule_on_the_corridor(tmp_path):
    # robot 0 (x = 1) is drawn to x = 3, robot 1 (x = 0) to x = 1: the paper's rule lets robot 1 in
    # once robot 0 left, the authors' keeps robot 0's start cell free (as the offline planner)
    xs, res, _ = _corridor(tmp_path, (1, 0), [_target(3), _target(1)])
    assert xs == [[1, 2, 3], [0, 1, 1]] and res.info["protected_starts"] == []
    xs, res, _ = _corridor(tmp_path, (1, 0), [_target(3), _target(1)], "authors-start-cells")
    assert xs == [[1, 2, 3], [0, 0, 0]] and res.info["protected_starts"] == [0, 1]
    # robot 2 at the dead end x = 0 would be boxed in by robots 0 and 1 drawn to x = 0 and 1: its
    # start cell is protected and the window planned again
    xs, res, sc = _corridor(tmp_path, (1, 2, 0), [_target(0), _target(1), np.zeros((3, 6, 3))])
    assert xs == [[1, 1, 1], [2, 2, 2], [0, 0, 0]] and res.info["protected_starts"] == [2]
    assert res.info["fallbacks"] == 0 and collisions(res, sc) == (0, 0, 0)


def test_a_protected_robot_stuck_away_from_its_start_falls_back_to_holding_current_cells(tmp_path):
    # one-step windows; robot 2 (x = 3) is drawn to the dead end x = 5 by t = 2, robots 0 (x = 2) and
    # 1 (x = 1), planned first, follow it to x = 5 and x = 4 at t = 3: robot 2 is stuck at k = 2,
    # protecting its start x = 3 does not free it, so the window holds every robot's current cell
    def drawn(cells):
        tb = np.zeros((4, 6, 3))
        for t, x in enumerate(cells, start=1):
            tb[t, x, 1] = 1e4
        return tb

    tables = [drawn([3, 4, 5]), drawn([2, 3, 4]), drawn([4, 5, 5])]
    sc = corridor_scenario(tmp_path, (2, 1, 3), horizon=4, distinct_cameras=True)
    res = plan_receding(sc, _PosedTableOracle(tables), 0, window=1, predictor="scripted")
    assert [r.states[:, 0].tolist() for r in res.robots] == [[2, 3, 4, 4], [1, 2, 3, 3], [3, 4, 5, 5]]
    assert [r["fallback"] for r in res.measured["replans"]] == [False, False, True]
    assert res.info["fallbacks"] == 1 and res.info["protected_starts"] == [2]
    assert collisions(res, sc) == (0, 0, 0)


@pytest.mark.parametrize("replan_every", [1, 2])
def test_receding_on_the_tiny_world(tmp_path, make_renderer, replan_every):
    sc = tiny_scenario(tmp_path, horizon=6)
    with tiny_oracle(sc, make_renderer) as o:
        offline = plan("sequential", sc, o, 0)
        assert _same_plan(offline, plan_receding(sc, o, 0, window=5, replan_every=replan_every, predictor="scripted"))
        cv = plan_receding(sc, o, 0, window=2, replan_every=replan_every)
        assert [r["step"] for r in cv.measured["replans"]] == list(range(0, 5, replan_every))
        assert collisions(cv, sc) == (0, 0, 0)
        assert set(cv.measured["replan_seconds"]) == {"p50", "p95", "max"}
        r0 = cv.measured["replans"][0]
        assert r0["rendered"] == r0["misses"] and r0["states"] > 0 and r0["fallback"] is False
        # scored on the true trajectories: the same densities as querying the executed states
        st = np.concatenate([cv.robots[0].states, np.arange(6)[:, None]], axis=1)
        assert np.array_equal(cv.robots[0].densities, o.densities(0, st))
        again = plan_receding(sc, o, 0, window=2, replan_every=replan_every)
        assert _same_plan(cv, again)  # deterministic


def test_leaving_out_the_current_states_reward_changes_no_window_plan(split, split_renderer, monkeypatch):
    # a window's step 0 holds only the robots' current states, so its densities are not asked
    # (zero); asking them with the true actors, as before, must give the same plan bit for bit
    from greedy_perspectives.planners import receding

    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as o:
        lean = plan_receding(split, o, 1, window=4, replan_every=2)
        queried = []
        plain = receding._Window.densities

        def with_step_0(self, robot, states):
            out = plain(self, robot, states)
            now = states[:, 3] == 0
            assert not out[now].any()
            queried.append(int(now.sum()))
            q = states[now].copy()
            q[:, 3] += self.k
            out[now] = self.oracle.densities(robot, q)  # the true actors at step k
            return out

        monkeypatch.setattr(receding._Window, "densities", with_step_0)
        full = plan_receding(split, o, 1, window=4, replan_every=2)
        assert sum(queried) == len(queried) == split.n_robots * len(full.measured["replans"])
        assert _same_plan(lean, full)


def test_predictors_give_the_documented_poses(split):
    true = np.stack([a.trajectory for a in split.actors], axis=1)
    assert np.array_equal(make_predictor("scripted", split)(true[:4], 3), true[4:7])
    cv = make_predictor("constant-velocity", split)
    assert np.array_equal(cv(true[:1], 2), np.stack([true[0], true[0]]))  # first step: stationary
    obs = np.array([[[10.0, 10.0, 3.0]] * 2, [[11.0, 9.5, -3.0]] * 2])  # heading change wraps: +0.283
    got = cv(obs, 2)
    d = 2 * math.pi - 6.0
    assert np.allclose(got[:, 0], [[12.0, 9.0, -3.0 + d], [13.0, 8.5, -3.0 + 2 * d]])
    far = cv(np.array([[[25.0, 1.0, 0.0]] * 2, [[29.5, 0.5, 0.0]] * 2]), 2)
    assert np.array_equal(far[1, 0, :2], [30.0, 0.0])  # clipped into the map box
    noisy = make_predictor("noisy", split, 0.5, 7)
    rng = np.random.default_rng(7)
    want = true[3:6].copy()
    want[..., :2] += 0.5 * np.sqrt([1.0, 2.0, 3.0])[:, None, None] * rng.standard_normal((3, 2, 2))
    nx, ny = split.world.shape
    want[..., 0], want[..., 1] = np.clip(want[..., 0], 0, nx), np.clip(want[..., 1], 0, ny)
    assert np.array_equal(noisy(true[:3], 3), want)


@pytest.mark.parametrize("kwargs, match", [
    ({"window": 0}, "window must be an integer >= 1"),
    ({"window": 2, "replan_every": 3}, r"replan_every must be <= window \(2\)"),
    ({"noise": -0.1}, "noise must be a finite number >= 0"),
    ({"noise": float("nan")}, "noise must be a finite number >= 0"),
    ({"predictor": "psychic"}, "predictor must be one of scripted, constant-velocity, noisy"),
])
def test_bad_options_are_refused_naming_the_option(split, kwargs, match):
    with pytest.raises(ValueError, match=match):
        plan_receding(split, None, 0, **kwargs)  # type: ignore[arg-type]  # refused before any query


@pytest.mark.parametrize("args, option", [
    (["--window", "0"], "--window"),
    (["--window", "3", "--replan-every", "4"], "--replan-every"),
    (["--noise", "-1"], "--noise"),
    (["--noise", "nan"], "--noise"),
    (["--predictor", "psychic"], "--predictor"),
])
def test_cli_refuses_bad_receding_options_with_exit_2_and_writes_nothing(tmp_path, args, option):
    from click.testing import CliRunner

    from greedy_perspectives.cli import cli as main

    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["plan", "split", "--planner", "receding", *args, "--out", str(out)])
    assert res.exit_code == 2 and f"Invalid value for {option}" in res.output
    assert not out.exists()


def test_cli_plan_receding_json_has_the_common_keys_and_the_replans(tmp_path, make_renderer):
    import json

    from click.testing import CliRunner

    from greedy_perspectives.cli import cli as main

    res = CliRunner().invoke(main, ["--cache-dir", str(tmp_path / "c"), "plan", "split", "--planner", "receding",
                                    "--window", "2", "--replan-every", "2", "--predictor", "scripted", "--json"])
    assert res.exit_code == 0, res.output
    rec = json.loads(res.output.strip().splitlines()[-1])
    for key in ("per_robot_view_reward", "collision_rate", "env_collisions", "inter_robot_collisions", "seconds",
                "states_explored", "cache", "trajectories", "replans", "replan_seconds"):
        assert key in rec
    assert rec["planner"] == "receding" and len(rec["replans"]) == 7 and rec["collision_rate"] == 0
    assert rec["info"]["window"] == 2 and rec["info"]["predictor"] == "scripted"


@pytest.mark.parametrize("case", ["authors-code", "levels"])
def test_plan_refuses_what_receding_cannot_plan_before_writing_anything(tmp_path, case):
    from click.testing import CliRunner

    from greedy_perspectives.cli import cli
    from greedy_perspectives.runs.study_altitude import variant_scenario

    out = tmp_path / "out"
    if case == "authors-code":  # the authors' shared camera cache: named as the --compat option's fault
        args, last = ["split", "--compat", "authors-code"], "Error: Invalid value for --compat: compat 'authors-code'"
    else:  # altitude levels: the scenario's fault
        args = [str(variant_scenario("split", tmp_path)), "--compat", "paper"]
        last = "Error: planner 'receding' does not plan over altitude levels; scenario 'split-altitudes'"
    r = CliRunner().invoke(cli, ["plan", *args, "--planner", "receding", "--out", str(out)])
    assert r.exit_code == 2 and "Traceback" not in r.output, r.output
    assert r.output.strip().splitlines()[-1].startswith(last) and not out.exists()
