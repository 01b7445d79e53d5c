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

__all__ = ["bench_render", "bench_plan", "bench_service", "self_test", "machine_info"]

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
    path on the same ``sample`` random grid states of time step 0 (one batch, as the planner asks:
    "R200" of ``../shared/RENDERING-SPEED.md``), interleaved over ``rounds``; plus a full sweep of
    one time step and the compute-shader reduction for comparison."""
    from .render.renderer import Renderer

    out: dict = {}
    for name in names:
        sc = scenario_mod.load(name)
        geo = SceneGeometry.from_scenario(sc)
        camera = sc.robots[min(1, sc.n_robots - 1)].camera
        st, _ = _sample_states(sc, sample, seed=7)
        ts = np.zeros(len(st), dtype=np.int64)  # one time step: the planner's batches are per step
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


def _start_server(name: str, cache_dir: str, backend: str | None):
    """A ``greedy-perspectives serve`` subprocess on a free port; returns ``(process, url)``."""
    import os
    import re
    import subprocess
    import sys

    env = dict(os.environ)
    if backend:
        env["GREEDY_PERSPECTIVES_GL"] = backend
    proc = subprocess.Popen([sys.executable, "-m", "greedy_perspectives", "--cache-dir", cache_dir, "serve", name,
                             "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    line = proc.stdout.readline() if proc.stdout else ""
    m = re.search(r"http://[^ ]+:(\d+) ", line)
    if not m:
        proc.kill()
        err = proc.stderr.read() if proc.stderr else ""
        raise RuntimeError(f"the service did not start: {line.strip()} {err.strip()[-500:]}")
    return proc, f"http://127.0.0.1:{m.group(1)}"


def bench_service(name: str = "split", batch: int | tuple[int, ...] | list[int] = (256, 4096), batches: int = 8,
                  rounds: int = 5, clients: int = 4, backend: str | None = None,
                  progress: Callable[[str], None] | None = None) -> dict:
    """Views/s of the HTTP service (``serve`` in a subprocess, the stdlib client) next to the
    in-process oracle, on the same batches of ``batch`` views (one size or several), for discrete
    states and for continuous poses (random steps; in-process they are grouped per step, as a
    planner would). ``batches`` requests per pass for the first size; a later size gets as many
    views per pass but at least 4 requests (batch 4096 after 8 x 256: 4 x 4096).

    Cold: the first pass over fresh caches, HTTP and in-process batch by batch. Warm: ``rounds``
    interleaved rounds once both caches hold every answer, so the difference is the service's
    overhead (HTTP, encoding, validation, the worker hand-off): the client's default (binary rows,
    binary answers), base64 answers, JSON rows and answers, and ``clients`` threads at once.
    ``ratio`` = in-process views/s / HTTP views/s. The first size's results are at the top level
    (as ``bench service --batch`` reports them); every size's are under ``by_batch``.
    """
    import os
    import signal
    import tempfile

    from .oracle import RewardOracle

    def one_size(sc: scenario_mod.Scenario, oracle, url: str, batch: int, batches: int, rounds: int,
                 clients: int, seed: int, progress: Callable[[str], None] | None) -> dict:
        """One batch size of :func:`bench_service` against a running server and a local oracle."""
        import threading

        from .client import OracleClient, PoseViews

        name = sc.name
        robot = min(1, sc.n_robots - 1)
        rng = np.random.default_rng(5 + 1000 * seed)
        nx, ny = sc.world.shape
        g = sc.world.grid_size
        states = [np.concatenate([st, ts[:, None]], axis=1) for st, ts in
                  (_sample_states(sc, batch, seed=100 + 1000 * seed + b) for b in range(batches))]
        poses = [np.stack([rng.uniform(0, nx * g, batch), rng.uniform(0, ny * g, batch),
                           np.full(batch, sc.world.flight_altitude), rng.uniform(-np.pi, np.pi, batch),
                           rng.integers(0, sc.horizon, batch)], axis=1) for _ in range(batches)]
        fast = OracleClient(url, name)  # the defaults: binary rows, binary answers
        b64 = OracleClient(url, name, format="base64")
        js = OracleClient(url, name, format="json", rows="json")

        def local(kind: str, b: int) -> np.ndarray:
            if kind == "states":
                return oracle.densities(robot, states[b])
            p = poses[b]
            out = np.empty((len(p), oracle.n_faces), dtype=np.float32)
            t = p[:, 4].astype(np.int64)
            for tt in np.unique(t):
                sel = t == tt
                out[sel] = oracle.densities_at(robot, p[sel, :4], int(tt))
            return out

        def remote(client: OracleClient, kind: str, b: int) -> np.ndarray:
            if kind == "states":
                return client.densities(robot, states[b])
            return client.query([PoseViews(poses[b], robot)])[0][0]

        def same(a: np.ndarray, ref: np.ndarray) -> bool:
            return bool(np.array_equal(a.view(np.uint32), ref.view(np.uint32)))

        res: dict = {"scenario": name, "robot": robot, "batch": batch, "batches": batches, "rounds": rounds,
                     "clients": clients, "url_host": "127.0.0.1"}
        for kind in ("states", "poses"):
            if progress:
                progress(f"service {name} {kind}, batch {batch}: cold pass")
            cold_http, cold_local, equal = 0.0, 0.0, True
            for b in range(batches):
                t0 = time.perf_counter()
                a = remote(fast, kind, b)
                cold_http += time.perf_counter() - t0
                t0 = time.perf_counter()
                ref = local(kind, b)
                cold_local += time.perf_counter() - t0
                equal &= same(a, ref)
            for client in (b64, js):
                equal &= same(remote(client, kind, 0), local(kind, 0))
            n = batch * batches
            warm: dict[str, list[float]] = {"local": [], "http": [], "http_base64": [], "http_json": [], "http_clients": []}
            for r in range(rounds):
                if progress:
                    progress(f"service {name} {kind}, batch {batch}: warm round {r + 1}/{rounds}")
                warm["local"].append(n / _time(lambda: [local(kind, b) for b in range(batches)]))
                warm["http"].append(n / _time(lambda: [remote(fast, kind, b) for b in range(batches)]))
                warm["http_base64"].append(n / _time(lambda: [remote(b64, kind, b) for b in range(batches)]))
                warm["http_json"].append(n / _time(lambda: [remote(js, kind, b) for b in range(batches)]))

                def many() -> None:
                    ths = [threading.Thread(target=lambda: [remote(fast, kind, b) for b in range(batches)])
                           for _ in range(clients)]
                    for th in ths:
                        th.start()
                    for th in ths:
                        th.join()

                warm["http_clients"].append(n * clients / _time(many))
            med = {k: statistics.median(v) for k, v in warm.items()}

            def ratio(key: str) -> float:
                return round(statistics.median([a / b for a, b in zip(warm["local"], warm[key])]), 2)

            res[kind] = {
                "inprocess_views_per_s": round(med["local"], 1),
                "http_views_per_s": round(med["http"], 1),
                "http_base64_views_per_s": round(med["http_base64"], 1),
                "http_json_views_per_s": round(med["http_json"], 1),
                "http_clients_views_per_s": round(med["http_clients"], 1),
                "ratio": ratio("http"),
                "ratio_base64": ratio("http_base64"),
                "ratio_json": ratio("http_json"),
                "ratio_per_round": [round(a / b, 2) for a, b in zip(warm["local"], warm["http"])],
                "cold_inprocess_views_per_s": round(n / cold_local, 1),
                "cold_http_views_per_s": round(n / cold_http, 1),
                "cold_ratio": round(cold_http / cold_local, 2),
                "bit_equal": equal,
            }
        for client in (fast, b64, js):
            client.close()  # this thread's connections
        return res

    sizes = [int(batch)] if isinstance(batch, (int, np.integer)) else [int(b) for b in batch]
    sc = scenario_mod.load(name)
    res: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = _start_server(name, os.path.join(tmp, "server"), backend)
        try:
            with RewardOracle(sc, cache_dir=os.path.join(tmp, "local"), backend=backend, quiet=True) as oracle:
                oracle.renderer  # noqa: B018 - the GL context exists before timing, as the server's does
                by_batch = {}
                for k, size in enumerate(sizes):
                    n_batches = batches if k == 0 else max(4, batches * sizes[0] // size)
                    by_batch[str(size)] = one = one_size(sc, oracle, url, size, n_batches, rounds, clients,
                                                         seed=k, progress=progress)
                    if progress:
                        for kind in ("states", "poses"):
                            v = one[kind]
                            progress(f"service {name} {kind}, batch {size}: warm HTTP {v['http_views_per_s']:,.0f} "
                                     f"views/s (base64 {v['http_base64_views_per_s']:,.0f}, json "
                                     f"{v['http_json_views_per_s']:,.0f}) vs in-process "
                                     f"{v['inprocess_views_per_s']:,.0f}: {v['ratio']:.1f}x")
                res.update(by_batch[str(sizes[0])])
                res["by_batch"] = by_batch
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                res_code = proc.wait(60)
            except Exception:
                proc.kill()
                res_code = None
        res["server_exit_code"] = res_code
    return res


