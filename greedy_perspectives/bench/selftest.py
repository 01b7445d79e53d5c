"""The ``doctor`` command's render self-test: throughput on random Split states, and exactness.

The first 40 sampled views of one time step are counted by the planning path and by the
full-frame reference path; ``matches_reference`` is whether they agree exactly. Then batches of
``CHUNK`` states (seed 11) are counted for about ``seconds``.
"""

from __future__ import annotations

import time

import numpy as np

from .. import scenario as scenario_mod
from ..camera import state_poses
from ..geometry import SceneGeometry
from ..render.renderer import Renderer
from .common import sample_states

__all__ = ["self_test"]

#: States per timed batch.
CHUNK = 200
#: Views compared with the reference path.
CHECKED = 40


def self_test(seconds: float = 1.0, backend: str | None = None) -> dict:
    """Render random Split states for about ``seconds`` and check a few against the reference path.

    Returns throughput and whether the planning path matched the full-frame reference exactly.
    """
    sc = scenario_mod.load("split")
    geo = SceneGeometry.from_scenario(sc)
    camera = sc.robots[1].camera
    st, ts = sample_states(sc, 4000, seed=11)
    poses = state_poses(sc.world, sc.motion.headings, st)
    with Renderer(geo, backend=backend) as r:
        t_check = int(ts[0])
        idx = np.flatnonzero(ts == t_check)[:CHECKED]
        equal = bool(np.array_equal(r.counts(camera, poses[idx], t_check),
                                    r.counts(camera, poses[idx], t_check, reference=True)))
        done, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            sl = slice(done % len(st), done % len(st) + CHUNK)
            r.counts(camera, poses[sl], int(ts[sl][0]))
            done += CHUNK
        elapsed = time.perf_counter() - t0
        return {"backend": r.backend, "renderer": r.info["renderer"], "version": r.info["version"],
                "states": done, "seconds": round(elapsed, 3), "states_per_s": round(done / elapsed, 1),
                "matches_reference": equal, "checked_views": int(len(idx))}
