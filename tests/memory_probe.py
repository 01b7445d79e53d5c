"""Memory probes of the renderer, run in a fresh interpreter by tests/test_renderer.py.

A probe measured inside the test process also counts what the rest of the suite leaves in the
heap (fragmented arenas, other tests' threads), which made a clean renderer read as 37 MB of growth
on one CI run. Here only the renderer allocates. Usage::

    python tests/memory_probe.py sweeps     # growth (MB) over two full Split sweeps after a warm-up
    python tests/memory_probe.py renderers  # growth (MB) over 20 create/render/close cycles

Prints one JSON object: ``{"growth_mb": float, "views": int, "seen": int}``.
"""

from __future__ import annotations

import gc
import json
import sys

import numpy as np

from greedy_perspectives import scenario
from greedy_perspectives.camera import state_poses
from greedy_perspectives.geometry import SceneGeometry
from greedy_perspectives.render import Renderer


def rss_mb() -> float:
    """This process's resident set size in MiB (Linux /proc)."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def sweeps() -> dict[str, float]:
    """Split, every state of every step (30 x 30 x 8 x 15 = 108,000 views a sweep): one warm-up
    sweep, then two measured ones."""
    sc = scenario.load("split")
    nx, ny = sc.world.shape
    k = sc.motion.headings
    grid = np.array([(x, y, h) for x in range(nx) for y in range(ny) for h in range(k)])
    poses = state_poses(sc.world, k, grid)
    cam = sc.robots[1].camera
    seen = 0
    with Renderer(SceneGeometry.from_scenario(sc)) as r:
        for t in range(sc.horizon):
            r.counts(cam, poses, t)
        gc.collect()
        start = rss_mb()
        for _ in range(2):
            for t in range(sc.horizon):
                seen += int((r.counts(cam, poses, t).sum(axis=1) > 0).sum())
        gc.collect()
        growth = rss_mb() - start
    return {"growth_mb": growth, "views": 2 * len(grid) * sc.horizon, "seen": seen}


def renderers() -> dict[str, float]:
    """20 cycles of create, render 100 views and 3 reference views, close (after one warm-up)."""
    sc = scenario.load("split")
    geo = SceneGeometry.from_scenario(sc)
    cam = sc.robots[1].camera
    rng = np.random.default_rng(2)
    nx, ny = sc.world.shape
    states = np.stack([rng.integers(0, nx, 100), rng.integers(0, ny, 100), rng.integers(0, 8, 100)], axis=1)
    poses = state_poses(sc.world, 8, states)
    with Renderer(geo) as r:
        r.counts(cam, poses, 2)
    gc.collect()
    start = rss_mb()
    for _ in range(20):
        r = Renderer(geo)
        r.counts(cam, poses, 2)
        r.counts(cam, poses[:3], 2, reference=True)
        r.close()
    gc.collect()
    return {"growth_mb": rss_mb() - start, "views": 20 * 103, "seen": 0}


PROBES = {"sweeps": sweeps, "renderers": renderers}

if __name__ == "__main__":
    print(json.dumps(PROBES[sys.argv[1]]()))
