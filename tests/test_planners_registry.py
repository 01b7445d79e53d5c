"""The planner registry and ``plan()``: names, dispatch, errors, compat presets, determinism, and
planners that use nothing of the oracle but the DensityOracle protocol (so a remote client can
stand in). Tiny real scenario: tests/planning_world.py."""

from __future__ import annotations

import numpy as np
import pytest

from greedy_perspectives.oracle import DensityOracle, OracleStats
from greedy_perspectives.planners import COMPAT_MODES, PLANNERS, Compat, compat_flags, plan
from greedy_perspectives.planners.compat import COMPAT_PRESETS, averaging_of
from greedy_perspectives.planners.sequential import plan_round_robin, plan_sequential

from .planning_world import tiny

__all__ = ["tiny"]  # the fixture, imported for pytest


class ProtocolOnly:
    """A real RewardOracle seen through the DensityOracle members only: any other attribute a
    planner reached for would raise AttributeError."""

    def __init__(self, inner):
        self._inner = inner
        self.calls = 0

    @property
    def n_faces(self) -> int:
        return self._inner.n_faces

    @property
    def face_areas(self) -> np.ndarray:
        return self._inner.face_areas

    @property
    def face_actor(self) -> np.ndarray:
        return self._inner.face_actor

    @property
    def stats(self) -> OracleStats:
        return self._inner.stats

    def densities(self, robot, states, inside="blind", actors=None):
        self.calls += 1
        return self._inner.densities(robot, states, inside=inside, actors=actors)

    def densities_at(self, camera, poses, t, inside="blind", actors=None):
        self.calls += 1
        return self._inner.densities_at(camera, poses, t, inside=inside, actors=actors)


def assert_same_plan(a, b):
    assert np.array_equal(a.view_reward, b.view_reward) and a.stationary_reward == b.stationary_reward
    assert a.info == b.info and a.robots_counted == b.robots_counted
    for ra, rb in zip(a.robots, b.robots, strict=True):
        assert np.array_equal(ra.poses, rb.poses) and np.array_equal(ra.densities, rb.densities)


def test_same_inputs_give_identical_plans(tiny):
    sc, oracle = tiny
    for name in ("sequential", "nocol", "round-robin", "formation"):
        a, b = plan(name, sc, oracle, 0), plan(name, sc, oracle, 0)
        assert np.array_equal(a.view_reward, b.view_reward)
        for ra, rb in zip(a.robots, b.robots):
            assert np.array_equal(ra.poses, rb.poses)


def test_registry_names_in_order_and_the_cli_choices():
    assert list(PLANNERS) == ["sequential", "nocol", "round-robin", "formation", "exact", "receding",
                              "formation-tracking"]
    assert all(callable(fn) for fn in PLANNERS.values())


@pytest.mark.parametrize("compat", ["paper", "authors-code"])
def test_planners_use_only_the_protocol_and_match_the_oracle_bit_for_bit(tiny, compat):
    sc, oracle = tiny
    proxy = ProtocolOnly(oracle)
    assert isinstance(proxy, DensityOracle) and isinstance(oracle, DensityOracle)
    for name in PLANNERS:
        if name == "receding" and compat_flags(compat).shared_camera_cache:
            with pytest.raises(ValueError, match="does not emulate the authors' shared camera cache"):
                plan(name, sc, oracle, 0, compat=compat)
            continue
        direct = plan(name, sc, oracle, 0, compat=compat)
        calls = proxy.calls
        assert_same_plan(plan(name, sc, proxy, 0, compat=compat), direct)
        assert proxy.calls > calls


def test_plan_dispatches_to_the_planner_functions_with_options(tiny):
    sc, oracle = tiny
    assert_same_plan(plan("sequential", sc, oracle, 0, order=[1, 0]),
                     plan_sequential(sc, oracle, 0, constraints=True, order=[1, 0]))
    assert_same_plan(plan("nocol", sc, oracle, 0), plan_sequential(sc, oracle, 0, constraints=False))
    assert_same_plan(plan("round-robin", sc, oracle, 0, rounds=2), plan_round_robin(sc, oracle, 0, rounds=2))
    res = plan("sequential", sc, oracle, 0, order=[1, 0])
    assert res.info["order"] == [1, 0] and res.planner == "sequential" and res.start == 0
    assert plan("nocol", sc, oracle, 0).planner == "nocol"
    f = plan("formation", sc, oracle, 3)
    assert f.start is None and f.planner == "formation"  # the formation ignores starts


def test_unknown_planner_or_compat_is_a_value_error_naming_the_choices(tiny):
    sc, oracle = tiny
    with pytest.raises(ValueError, match="unknown planner 'greedy'; expected one of sequential, nocol, "
                                         "round-robin, formation"):
        plan("greedy", sc, oracle, 0)
    with pytest.raises(ValueError, match="compat must be one of paper, authors-code"):
        plan("sequential", sc, oracle, 0, compat="authors")
    with pytest.raises(ValueError, match="compat must be one of"):
        compat_flags("")
    assert oracle.stats.misses == 0  # rejected before any query


def test_compat_presets_switch_on_one_quirk_each_and_authors_code_all_of_them():
    assert COMPAT_MODES == tuple(COMPAT_PRESETS) and COMPAT_MODES[:2] == ("paper", "authors-code")
    fields = [f for f in Compat.__dataclass_fields__]
    assert compat_flags("paper") == Compat() and not any(getattr(Compat(), f) for f in fields)
    assert all(getattr(compat_flags("authors-code"), f) for f in fields)
    singles = {name: [f for f in fields if getattr(flags, f)] for name, flags in COMPAT_PRESETS.items()
               if name not in ("paper", "authors-code")}
    assert singles == {"authors-stationary": ["stationary"], "authors-camera": ["shared_camera_cache"],
                       "authors-formation": ["formation"], "authors-averaging": ["averaging"],
                       "authors-inside": ["inside_views"], "authors-start-cells": ["start_cells"]}


def test_averaging_is_the_authors_only_for_non_formation_runs_with_the_averaging_quirk():
    assert averaging_of("paper", "sequential") == "paper"
    assert averaging_of("authors-code", "sequential") == "authors-code"
    assert averaging_of("authors-averaging", "round-robin") == "authors-code"
    assert averaging_of("authors-code", "formation") == "paper"
    assert averaging_of("authors-stationary", "nocol") == "paper"
    with pytest.raises(ValueError, match="compat"):
        averaging_of("nope", "sequential")
