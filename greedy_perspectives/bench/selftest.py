"""The ``doctor`` command's render self-test: throughput on random Split states, and exactness.

40 sampled views of one time step are counted by the planning path and by the full-frame
reference path: the first :data:`SEEING` of the first :data:`CANDIDATES` that the reference sees
an actor from, then the first ones it sees nothing from. ``matches_reference`` is whether they agree
exactly and at least :data:`SEEING` of them see an actor (``seeing_views``), so a path that drew
nothing could not pass. Then batches of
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
#: Views compared with the reference path, of which SEEING must see an actor, chosen among CANDIDATES.
CHECKED, SEEING, CANDIDATES = 40, 30, 300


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
        cand = np.flatnonzero(ts == t_check)[:CANDIDATES]
        ref = r.counts(camera, poses[cand], t_check, reference=True)
        sees = ref.sum(axis=1) > 0
        pick = np.concatenate([np.flatnonzero(sees)[:SEEING], np.flatnonzero(~sees)])[:CHECKED]
        idx = cand[pick]
        seeing = int(sees[pick].sum())
        equal = bool(np.array_equal(r.counts(camera, poses[idx], t_check), ref[pick])) and seeing >= SEEING
        done, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            sl = slice(done % len(st), done % len(st) + CHUNK)
            r.counts(camera, poses[sl], int(ts[sl][0]))
            done += CHUNK
        elapsed = time.perf_counter() - t0
        return {"backend": r.backend, "renderer": r.info["renderer"], "version": r.info["version"],
                "states": done, "seconds": round(elapsed, 3), "states_per_s": round(done / elapsed, 1),
                "matches_reference": equal, "checked_views": int(len(idx)), "seeing_views": seeing}
