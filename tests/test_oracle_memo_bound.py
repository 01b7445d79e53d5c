"""The continuous-pose memo bound holds with the disk cache on (issue 11: ``forget(poses_only=True)``
made the next miss reload every pose chunk on disk, so the bound undid itself: latency 111 ms ->
3 s per 4,096-pose request after 1M poses, RSS 186 -> 342 MB over 409,600 poses).

Two tests: the fast one below, and one over 2,002,944 poses (its bounds are stated above it).

Stated bound: over 98,304 distinct poses in 96 requests of 1,024, clearing the memo past 16,384
entries as the service worker does (``_housekeep``), no entry is ever reloaded from disk
(``stats.disk_loaded`` stays 0: the reload was the whole latency of the defect), the memo never
holds more than 16,384 + 1,024 poses, and the process's resident memory grows by less than 64 MB
between the first clearing and the end. A tiny camera (8 x 6 px) keeps the renders cheap.
"""

from __future__ import annotations

import shutil
import time

import numpy as np
import pytest

from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.scenario import Camera

BOUND, BATCH, REQUESTS = 16_384, 1_024, 96


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        import os
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_pose_memo_stays_bounded_without_reloading_the_disk_cache(split, split_renderer, tmp_path):
    cam = Camera(focal=10, width=8, height=6, tilt=1.4, render_scale=1.0)
    rng = np.random.default_rng(11)
    rss_after_first_clear = None
    cleared = 0
    with RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer, quiet=True) as o:
        for k in range(REQUESTS):
            poses = np.column_stack([rng.uniform(0, 30, BATCH), rng.uniform(0, 30, BATCH),
                                     np.full(BATCH, 5.0), rng.uniform(-3, 3, BATCH)])
            o.densities_at(cam, poses, k % split.horizon)
            assert o.memo_size(cam)[1] <= BOUND + BATCH
            if o.memo_size(cam)[1] > BOUND:
                o.forget(cam, poses_only=True)
                cleared += 1
                if rss_after_first_clear is None:
                    rss_after_first_clear = _rss_mb()
            assert o.stats.disk_loaded == 0, f"request {k}: {o.stats.disk_loaded} entries reloaded from disk"
        assert o.stats.misses == REQUESTS * BATCH  # every pose rendered once, none reloaded
        assert cleared == REQUESTS * BATCH // (BOUND + BATCH)
        assert rss_after_first_clear is not None and _rss_mb() - rss_after_first_clear < 64
    with RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer, quiet=True) as fresh:
        fresh.densities_at(cam, poses[:1], (REQUESTS - 1) % split.horizon)
        assert fresh.stats.disk_loaded >= REQUESTS * BATCH  # the answers are all on disk


# -- over 2,000,000 poses ------------------------------------------------------------------------
# The same clearing over 489 requests of 4,096 poses (2,002,944, the service's largest request)
# with a bound of 131,072 entries (15 clearings). The poses are inside Split's obstacle boxes: with
# inside="blind" the renderer answers them without drawing (all zeros), so the run costs what the
# memo and the disk store cost (pose keys, the memo dict, one chunk file of 4,096 rows per request:
# 272 MB written) and nothing else. Stated bounds, why:
# - latency: the median CPU time of the last 20 requests <= 2x that of the first 20 (flat costs
#   give ~1x; the defect's reload of every pose chunk after a clearing costs 10x and more per
#   request, growing with the poses on disk). CPU time, not wall time: the machine is shared, and
#   the reload is CPU work (reading, hashing, inserting entries). No request may take 20x the first
#   requests' median (fails early rather than running the defect for minutes);
# - memory: RSS right after the last clearing < RSS right after the first + 32 MB (a memo at the
#   bound holds about 45 MB, so one cycle's answers not freed, or the reload, exceeds it);
# - and, as above: nothing reloaded from disk, the memo never past the bound plus one request.
BIG_BOUND, BIG_BATCH, BIG_REQUESTS, WINDOW = 131_072, 4_096, 489, 20


def _blind_poses(scenario, rng: np.random.Generator, n: int) -> np.ndarray:
    """``(n, 4)`` distinct poses x, y, z, yaw strictly inside the map's boxes (below 1 m)."""
    cells = np.argwhere(scenario.world.height_map > 1.0)
    c = cells[rng.integers(0, len(cells), n)]
    g = scenario.world.grid_size
    return np.column_stack([(c[:, 0] + rng.uniform(0.01, 0.99, n)) * g, (c[:, 1] + rng.uniform(0.01, 0.99, n)) * g,
                            rng.uniform(0.1, 0.9, n), rng.uniform(-3, 3, n)])


@pytest.mark.slow
def test_two_million_poses_keep_latency_and_memory_flat_with_the_disk_cache_on(split, split_renderer, tmp_path):
    cam = split.robots[0].camera
    rng = np.random.default_rng(2)
    cpu: list[float] = []
    wall: list[float] = []  # reported, not asserted (the machine is shared)
    rss_at_clear: list[float] = []
    with RewardOracle(split, cache_dir=tmp_path / "cache", renderer=split_renderer, quiet=True) as o:
        o.densities_at(cam, _blind_poses(split, rng, 8), 0)  # warm-up: the table and the store's folder
        for k in range(BIG_REQUESTS):
            poses = _blind_poses(split, rng, BIG_BATCH)
            t0, w0 = time.process_time(), time.perf_counter()
            d = o.densities_at(cam, poses, k % split.horizon)
            cpu.append(time.process_time() - t0)
            wall.append(time.perf_counter() - w0)
            assert not d.any()  # blind: answered without drawing
            if k >= WINDOW:
                first = float(np.median(cpu[:WINDOW]))
                assert cpu[-1] < 20 * first, f"request {k}: {cpu[-1] * 1e3:.0f} ms CPU, first ones {first * 1e3:.0f} ms"
            assert o.stats.disk_loaded == 0, f"request {k}: {o.stats.disk_loaded} entries reloaded from disk"
            assert o.memo_size(cam)[1] <= BIG_BOUND + BIG_BATCH
            if o.memo_size(cam)[1] > BIG_BOUND:
                o.forget(cam, poses_only=True)
                rss_at_clear.append(_rss_mb())
        assert o.stats.misses == BIG_REQUESTS * BIG_BATCH + 8 >= 2_000_000
    shutil.rmtree(tmp_path / "cache")
    first, last = float(np.median(cpu[:WINDOW])), float(np.median(cpu[-WINDOW:]))
    figures = (f"CPU per request: first {first * 1e3:.1f} ms, last {last * 1e3:.1f} ms (median of {WINDOW}; wall "
               f"{np.median(wall[:WINDOW]) * 1e3:.1f} -> {np.median(wall[-WINDOW:]) * 1e3:.1f} ms); RSS "
               f"after clearings {rss_at_clear[0]:.0f} -> {rss_at_clear[-1]:.0f} MB ({len(rss_at_clear)} clearings)")
    print(figures)
    assert len(rss_at_clear) >= 13  # one per 33 requests
    assert last <= 2 * first, figures
    assert rss_at_clear[-1] - rss_at_clear[0] < 32, figures

