"""Generated worlds plan like the paper's: 32 procedural scenarios (4 kinds x 8 seeds), each planned
with the sequential planner (inter-robot constraints on) and the formation baseline.

Issue "Your own world". Checks per scenario: no environment and no inter-robot collision in the
sequential plan; the formation plans every step; and the production render path's per-face
counts equal the full-frame reference (``Renderer.counts(..., reference=True)``, as in
tests/test_render.py) on the states the sequential planner flew plus random states near the
actors, at the first, middle and last step. Everything renders for real (EGL, llvmpipe). Small
worlds (14 x 14 cells, 2 robots, 2 actors, 5 steps) keep it at about 20 s of CPU: marked slow.
"""

from __future__ import annotations

import numpy as np
import pytest

from greedy_perspectives.camera import state_poses
from greedy_perspectives.geometry import SceneGeometry
from greedy_perspectives.metrics import collisions
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.planners import plan
from greedy_perspectives.render import Renderer
from greedy_perspectives.worlds import generate_scenario
from greedy_perspectives.worlds.generate import KINDS

SEEDS = range(8)
NEAR = 8  # random states per checked step, within 4 cells of an actor


def near_actor_states(sc, t: int, rng: np.random.Generator) -> np.ndarray:
    """``(NEAR, 3) int64`` states (x, y, heading) within 4 cells of the actors at step ``t``."""
    nx, ny = sc.world.shape
    centres = np.array([a.trajectory[t, :2] for a in sc.actors])
    c = centres[rng.integers(0, len(centres), NEAR)]
    xy = np.floor(c / sc.world.grid_size + rng.uniform(-4, 4, (NEAR, 2))).astype(np.int64)
    xy = np.clip(xy, 0, [nx - 1, ny - 1])
    return np.concatenate([xy, rng.integers(0, sc.motion.headings, (NEAR, 1))], axis=1)


def check_counts_equal_reference(sc, result, rng) -> int:
    """Assert production == reference counts; returns how many compared views see an actor."""
    seeing = 0
    with Renderer(SceneGeometry.from_scenario(sc)) as r:
        for ri, robot in enumerate(result.robots):
            cam = sc.robots[ri].camera
            for t in sorted({0, sc.horizon // 2, sc.horizon - 1}):
                states = np.concatenate([robot.states[t:t + 1], near_actor_states(sc, t, rng)])
                poses = state_poses(sc.world, sc.motion.headings, states)
                got, ref = r.counts(cam, poses, t), r.counts(cam, poses, t, reference=True)
                bad = np.flatnonzero((got != ref).any(axis=1))
                assert not len(bad), (f"{sc.name} robot {ri} t {t}: state {states[bad[0]]}: "
                                      f"{got[bad[0]]} vs {ref[bad[0]]}")
                seeing += int((ref.sum(axis=1) > 0).sum())
    return seeing


@pytest.mark.slow
def test_generated_worlds_plan_without_collisions_and_render_like_the_reference(tmp_path):
    planned, seeing, blocking = 0, 0, 0
    for kind in KINDS:
        for seed in SEEDS:
            sc = generate_scenario(tmp_path / f"{kind}{seed}", kind, (14, 14), actors=2, horizon=5, robots=2,
                                   starts=10, seed=seed)
            assert sc.n_starts == 10
            blocking += sc.world.blocks_flight
            with RewardOracle(sc, cache_dir=False) as oracle:
                seq = plan("sequential", sc, oracle, start=seed % sc.n_starts)
                form = plan("formation", sc, oracle)
            assert collisions(seq, sc) == (0, 0, 0), f"{sc.name}: {collisions(seq, sc)}"
            assert seq.horizon == form.horizon == sc.horizon
            assert np.isfinite(form.view_reward).all() and (form.view_reward >= 0).all()
            seeing += check_counts_equal_reference(sc, seq, np.random.default_rng(seed))
            planned += 1
    assert planned >= 30
    assert blocking >= 24, f"only {blocking} worlds block flight: the collision check would be weak"
    assert seeing >= 200, f"only {seeing} compared views see an actor"
