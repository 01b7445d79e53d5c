"""The continuous-pose memo bound holds with the disk cache on (issue 11: ``forget(poses_only=True)``
made the next miss reload every pose chunk on disk, so the bound undid itself: latency 111 ms ->
3 s per 4,096-pose request after 1M poses, RSS 186 -> 342 MB over 409,600 poses).

Stated bound: over 98,304 distinct poses in 96 requests of 1,024, clearing the memo past 16,384
entries as the service worker does (``_housekeep``), no entry is ever reloaded from disk
(``stats.disk_loaded`` stays 0: the reload was the whole latency of the defect), the memo never
holds more than 16,384 + 1,024 poses, and the process's resident memory grows by less than 64 MB
between the first clearing and the end. A tiny camera (8 x 6 px) keeps the renders cheap.
"""

from __future__ import annotations

import numpy as np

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
