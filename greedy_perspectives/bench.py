"""Benchmarks (``make bench``, ``greedy-perspectives bench ...``) and the doctor's self-test.

Numbers are ratios measured in one run, the compared variants interleaved round by round, because
the machines are shared and noisy; absolute rates are reported beside them for the record.
"""

from __future__ import annotations

import platform
import statistics
import time
from typing import Callable

import numpy as np

from . import __version__
from . import scenario as scenario_mod
from .camera import state_poses
from .geometry import SceneGeometry

__all__ = ["bench_render", "bench_plan", "self_test", "machine_info"]

#: The authors' C++ planner on Split, start configuration 0, on this kind of machine (issue 4).
AUTHORS_SPLIT_SECONDS = 300.0


def machine_info() -> dict:
    import os

    return {"python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count(),
            "greedy_perspectives": __version__}


def _sample_states(sc: scenario_mod.Scenario, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` random grid states ``(x, y, heading)`` and time steps, seeded (same every run)."""
    rng = np.random.default_rng(seed)
    nx, ny = sc.world.shape
    st = np.stack([rng.integers(0, nx, n), rng.integers(0, ny, n), rng.integers(0, sc.motion.headings, n)], axis=1)
    ts = rng.integers(0, sc.horizon, n)
    return st, ts


def _time(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def bench_render(names: tuple[str, ...] = ("split", "forest"), sample: int = 200, rounds: int = 3,
                 backend: str | None = None, progress: Callable[[str], None] | None = None) -> dict:
    """States/s of the naive path (one full-frame draw and read-back per view) and of the planning
    path on the same random states, interleaved over ``rounds``; plus a full sweep of one time step
    and the compute-shader reduction for comparison."""
    from .render.renderer import Renderer

    out: dict = {}
    for name in names:
        sc = scenario_mod.load(name)
        geo = SceneGeometry.from_scenario(sc)
        camera = sc.robots[min(1, sc.n_robots - 1)].camera
        st, ts = _sample_states(sc, sample, seed=7)
        poses = state_poses(sc.world, sc.motion.headings, st)
        order = np.argsort(ts, kind="stable")
        groups = [(int(t), order[ts[order] == t]) for t in np.unique(ts)]
        nx, ny = sc.world.shape
        sweep = np.array([(x, y, h) for x in range(nx) for y in range(ny) for h in range(sc.motion.headings)])
        sweep_poses = state_poses(sc.world, sc.motion.headings, sweep)
        sweep_t = sc.horizon // 2
        with Renderer(geo, backend=backend) as fast, Renderer(geo, backend=backend, reduction="compute") as comp:
            def run(renderer, reference: bool):
                for t, idx in groups:
                    renderer.counts(camera, poses[idx], t, reference=reference)

            run(fast, False)
            run(comp, False)  # warm up shaders and targets
            naive_s, prod_s, comp_s, sweep_s, comp_sweep_s = [], [], [], [], []
            reps = 10
            for r in range(rounds):
                if progress:
                    progress(f"{name}: round {r + 1}/{rounds}")
                naive_s.append(_time(lambda: run(fast, True)) / sample)
                prod_s.append(_time(lambda: [run(fast, False) for _ in range(reps)]) / (sample * reps))
                comp_s.append(_time(lambda: [run(comp, False) for _ in range(reps)]) / (sample * reps))
                sweep_s.append(_time(lambda: fast.counts(camera, sweep_poses, sweep_t)) / len(sweep))
                comp_sweep_s.append(_time(lambda: comp.counts(camera, sweep_poses, sweep_t)) / len(sweep))
            a = fast.counts(camera, poses[groups[0][1]], groups[0][0])
            b = fast.counts(camera, poses[groups[0][1]], groups[0][0], reference=True)
            ratios = [n / p for n, p in zip(naive_s, prod_s)]
            out[name] = {
                "naive_states_per_s": round(1.0 / statistics.median(naive_s), 1),
                "states_per_s": round(1.0 / statistics.median(prod_s), 1),
                "ratio": round(statistics.median(ratios), 2),
                "ratio_per_round": [round(x, 2) for x in ratios],
                "compute_reduction_states_per_s": round(1.0 / statistics.median(comp_s), 1),
                "readback_vs_compute": round(statistics.median([c / p for c, p in zip(comp_s, prod_s)]), 2),
                "sweep_states_per_s": round(1.0 / statistics.median(sweep_s), 1),
                "sweep_compute_states_per_s": round(1.0 / statistics.median(comp_sweep_s), 1),
                "sweep_states": int(len(sweep)),
                "sample_states": int(sample),
                "rounds": rounds,
                "counts_equal_reference": bool(np.array_equal(a, b)),
                "backend": fast.backend,
                "renderer": fast.info["renderer"],
            }
    return out


def bench_plan(name: str = "split", start: int = 0, planner: str = "sequential", rounds: int = 3,
               backend: str | None = None, progress: Callable[[str], None] | None = None) -> dict:
    """Wall time to plan ``name`` with a cold oracle cache (fresh folder, new GL context), with a
    warm on-disk cache (new oracle, same folder) and with a warm in-memory cache (same oracle)."""
    import tempfile

    from .oracle import RewardOracle
    from .planners import plan

    sc = scenario_mod.load(name)
    cold, disk, memory, states = [], [], [], 0
    for r in range(rounds):
        if progress:
            progress(f"plan {name}: round {r + 1}/{rounds}")
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            with RewardOracle(sc, cache_dir=tmp, backend=backend) as oracle:
                res = plan(planner, sc, oracle, start)
                cold.append(time.perf_counter() - t0)
                t1 = time.perf_counter()
                plan(planner, sc, oracle, start)
                memory.append(time.perf_counter() - t1)
            states = sum(rp.states_explored for rp in res.robots)
            t2 = time.perf_counter()
            with RewardOracle(sc, cache_dir=tmp, backend=backend) as oracle:
                again = plan(planner, sc, oracle, start)
                disk_misses = oracle.stats.misses
            disk.append(time.perf_counter() - t2)
            same = bool(np.array_equal(res.view_reward, again.view_reward))
    cold_s = statistics.median(cold)
    return {
        "scenario": name, "planner": planner, "start": start, "robots": sc.n_robots,
        "cold_seconds": round(cold_s, 3), "warm_disk_seconds": round(statistics.median(disk), 3),
        "warm_memory_seconds": round(statistics.median(memory), 3), "states_explored": int(states),
        "authors_cpp_seconds": AUTHORS_SPLIT_SECONDS if name == "split" else None,
        "speedup_vs_authors_cold": round(AUTHORS_SPLIT_SECONDS / cold_s, 1) if name == "split" else None,
        "same_plan_from_disk_cache": same, "warm_disk_misses": int(disk_misses), "rounds": rounds,
    }


def self_test(seconds: float = 1.0, backend: str | None = None) -> dict:
    """Render random Split states for about ``seconds`` and check a few against the reference path.

    Returns throughput and whether the planning path matched the full-frame reference exactly.
    """
    from .render.renderer import Renderer

    sc = scenario_mod.load("split")
    geo = SceneGeometry.from_scenario(sc)
    camera = sc.robots[1].camera
    st, ts = _sample_states(sc, 4000, seed=11)
    poses = state_poses(sc.world, sc.motion.headings, st)
    with Renderer(geo, backend=backend) as r:
        t_check = int(ts[0])
        idx = np.flatnonzero(ts == t_check)[:40]
        equal = bool(np.array_equal(r.counts(camera, poses[idx], t_check),
                                    r.counts(camera, poses[idx], t_check, reference=True)))
        done, t0 = 0, time.perf_counter()
        chunk = 200
        while time.perf_counter() - t0 < seconds:
            sl = slice(done % len(st), done % len(st) + chunk)
            r.counts(camera, poses[sl], int(ts[sl][0]))
            done += chunk
        elapsed = time.perf_counter() - t0
        return {"backend": r.backend, "renderer": r.info["renderer"], "version": r.info["version"],
                "states": done, "seconds": round(elapsed, 3), "states_per_s": round(done / elapsed, 1),
                "matches_reference": equal, "checked_views": int(len(idx))}

