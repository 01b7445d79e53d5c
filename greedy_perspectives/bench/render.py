"""``bench render``: states/s of the naive full-frame path and of the planning path, and their ratio.

The same ``sample`` random grid states of time step 0 (seed 7) are counted by the naive path (one
full-frame draw and read-back per view, ``Renderer.counts(..., reference=True)``) and by the
planning path in one batch, as the planner asks ("R200" of ``../shared/RENDERING-SPEED.md``);
then a full sweep of one time step (every state, step ``horizon // 2``), each with the read-back
and with the compute-shader reduction. The variants are interleaved round by round and medians
are reported, so a noisy shared machine slows them alike.

With ``sweep_steps`` > 0 (the CLI's default), :func:`bench_sweeps` adds these keys beside the
scenarios: ``sweeps`` (paper scenario -> whole-step sweep states/s: every grid state of robot 1's
camera at ``sweep_steps`` evenly spaced time steps, one :meth:`Renderer.counts` call per step, one
timed pass after a warm-up), ``renderer`` (the driver's ``GL_RENDERER`` string),
``two_process`` (:func:`two_process_sweep`: Split's every state of every step through the oracle
with one and with two render processes) and ``passes`` (:mod:`.passes`: the driver's price of one
scissored pass, ``costs``, and per sweep the passes per state and the share of its time those
prices explain, ``sweeps``).
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

import numpy as np

from .. import scenario as scenario_mod
from ..camera import state_poses
from ..geometry import SceneGeometry
from ..render.reduce import PassStats
from ..render.renderer import Renderer
from ..runs.inputs import InputError
from ..scenario import Camera
from .common import Progress, cpu_scaling, sample_states, timed
from .passes import pass_costs, pass_model

__all__ = ["bench_render", "bench_sweeps", "scenario_records", "two_process_sweep"]

#: The keys :func:`bench_render` adds beside the scenario records when ``sweep_steps`` > 0.
EXTRA_KEYS = ("sweeps", "sweep_steps", "renderer", "two_process", "passes")

#: Planning-path passes per timed round (one pass over ``sample`` states is too short to time).
REPEATS = 10
#: Seed of the sampled states.
SEED = 7


@dataclass(frozen=True, eq=False)
class _Case:
    """The views one scenario is timed on."""

    camera: Camera
    poses: np.ndarray  # (sample, 4) float64 x, y, z, yaw (m, m, m, rad)
    groups: list[tuple[int, np.ndarray]]  # (time step, row indices into poses), as the planner batches them
    sweep_poses: np.ndarray  # (nx * ny * headings, 4) float64: every state of the grid
    sweep_t: int  # time step of the sweep


def _case(sc: scenario_mod.Scenario, sample: int) -> _Case:
    """Robot 1's camera (robot 0's if alone), ``sample`` seeded states at step 0, and the sweep."""
    camera = sc.robots[min(1, sc.n_robots - 1)].camera
    st, _ = sample_states(sc, sample, seed=SEED)
    ts = np.zeros(len(st), dtype=np.int64)  # one time step: the planner's batches are per step
    poses = state_poses(sc.world, sc.motion.headings, st)
    order = np.argsort(ts, kind="stable")
    groups = [(int(t), order[ts[order] == t]) for t in np.unique(ts)]
    nx, ny = sc.world.shape
    sweep = np.array([(x, y, h) for x in range(nx) for y in range(ny) for h in range(sc.motion.headings)])
    return _Case(camera, poses, groups, state_poses(sc.world, sc.motion.headings, sweep), sc.horizon // 2)


def _count_batches(renderer: Renderer, case: _Case, reference: bool) -> None:
    """Count every sampled view, one batch per time step."""
    for t, idx in case.groups:
        renderer.counts(case.camera, case.poses[idx], t, reference=reference)


def _timed_rounds(fast: Renderer, comp: Renderer, case: _Case, rounds: int, label: str,
                  progress: Progress) -> dict[str, list[float]]:
    """Seconds per view of each variant, one entry per round, the variants interleaved."""
    n, n_sweep = len(case.poses), len(case.sweep_poses)
    out: dict[str, list[float]] = {"naive": [], "fast": [], "compute": [], "sweep": [], "sweep_compute": []}

    def repeated(renderer: Renderer) -> None:
        """:data:`REPEATS` passes of the planning path."""
        for _ in range(REPEATS):
            _count_batches(renderer, case, False)

    for r in range(rounds):
        if progress:
            progress(f"{label}: round {r + 1}/{rounds}")
        out["naive"].append(timed(lambda: _count_batches(fast, case, True)) / n)
        out["fast"].append(timed(lambda: repeated(fast)) / (n * REPEATS))
        out["compute"].append(timed(lambda: repeated(comp)) / (n * REPEATS))
        out["sweep"].append(timed(lambda: fast.counts(case.camera, case.sweep_poses, case.sweep_t)) / n_sweep)
        out["sweep_compute"].append(timed(lambda: comp.counts(case.camera, case.sweep_poses, case.sweep_t)) / n_sweep)
    return out


def _rate(seconds: list[float]) -> float:
    """Views per second of the median round, to 0.1."""
    return round(1.0 / statistics.median(seconds), 1)


def _summary(s: dict[str, list[float]], case: _Case, equal: bool, fast: Renderer, rounds: int) -> dict:
    """The JSON record of one scenario (keys as ``bench render --json`` has always written them)."""
    ratios = [n / p for n, p in zip(s["naive"], s["fast"])]
    return {
        "naive_states_per_s": _rate(s["naive"]),
        "states_per_s": _rate(s["fast"]),
        "ratio": round(statistics.median(ratios), 2),
        "ratio_per_round": [round(x, 2) for x in ratios],
        "compute_reduction_states_per_s": _rate(s["compute"]),
        "readback_vs_compute": round(statistics.median([c / p for c, p in zip(s["compute"], s["fast"])]), 2),
        "sweep_states_per_s": _rate(s["sweep"]),
        "sweep_compute_states_per_s": _rate(s["sweep_compute"]),
        "sweep_states": int(len(case.sweep_poses)),
        "sample_states": int(len(case.poses)),
        "rounds": rounds,
        "counts_equal_reference": equal,
        "backend": fast.backend,
        "renderer": fast.info["renderer"],
    }


def _bench_one(name: str, sample: int, rounds: int, backend: str | None, progress: Progress) -> dict:
    """Time scenario ``name``: warm-up, ``rounds`` interleaved rounds, then the exactness check."""
    sc = scenario_mod.load(name)
    case = _case(sc, sample)
    geo = SceneGeometry.from_scenario(sc)
    with Renderer(geo, backend=backend) as fast, Renderer(geo, backend=backend, reduction="compute") as comp:
        _count_batches(fast, case, False)
        _count_batches(comp, case, False)  # warm up shaders and targets
        seconds = _timed_rounds(fast, comp, case, rounds, name, progress)
        t, idx = case.groups[0]
        a = fast.counts(case.camera, case.poses[idx], t)
        b = fast.counts(case.camera, case.poses[idx], t, reference=True)
        return _summary(seconds, case, bool(np.array_equal(a, b)), fast, rounds)


def _sweep_one(name: str, steps: int, backend: str | None) -> tuple[float, str, PassStats, float]:
    """Whole-step sweep states/s of scenario ``name`` over ``steps`` time steps, the renderer, and
    the timed sweep's passes (:class:`PassStats`) and seconds."""
    sc = scenario_mod.load(name)
    case = _case(sc, 1)
    ts = sorted({round(i * (sc.horizon - 1) / max(steps - 1, 1)) for i in range(steps)})
    with Renderer(SceneGeometry.from_scenario(sc), backend=backend) as r:
        r.counts(case.camera, case.sweep_poses[:64], ts[0])  # warm up shaders and targets
        r.stats.reset()
        seconds = timed(lambda: [r.counts(case.camera, case.sweep_poses, t) for t in ts])
        return round(len(ts) * len(case.sweep_poses) / seconds, 1), str(r.info["renderer"]), r.stats, seconds


def two_process_sweep(name: str = "split", rounds: int = 2, backend: str | None = None) -> dict:
    """Every state of every time step of ``name`` for robot 1's camera, as one oracle query (no
    disk cache), with one and with two render processes, interleaved over ``rounds``: medians of
    states/s, their ratio, whether the answers were equal bit for bit, and ``cpu_scaling``: the
    median of :func:`~.common.cpu_scaling` measured before each round (what two processes could
    get from the machine at the time, 2.0 on free cores), and ``helper_waiting_share``: the median
    share of the helper's time in the timed query spent waiting for its next piece
    (``RenderPool.helper_seconds``; what the hand-over costs, apart from the host). The helper's start-up is
    not timed, as the planner's oracle lives for many queries: the helper is ready and both
    processes have rendered a warm-up query before the timed one (before, the warm-up query ran in
    this process alone and did not wait for the helper, so the timed query paid part of its start-up
    and its first shader compiles)."""
    from ..oracle import RewardOracle

    sc = scenario_mod.load(name)
    nx, ny, k = sc.world.shape + (sc.motion.headings,)
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(k), np.arange(sc.horizon), indexing="ij"),
                 axis=-1).reshape(-1, 4)
    rate: dict[int, list[float]] = {1: [], 2: []}
    answers: dict[int, np.ndarray] = {}
    ceiling: list[float] = []
    waiting: list[float] = []  # the helper's share of the timed query spent waiting for a piece
    for _ in range(rounds):
        ceiling.append(cpu_scaling())
        for procs in (1, 2):
            with RewardOracle(sc, cache_dir=False, backend=backend, quiet=True, render_processes=procs) as o:
                # warm up both processes (context, shaders) on robot 0's camera, whose memo the
                # timed query of robot 1's camera does not use
                o.wait_for_render_helper()
                o.densities(0, g[::23])
                before = dict(o._pool.helper_seconds) if o._pool is not None else None
                t0 = time.perf_counter()
                answers[procs] = o.densities(1, g)
                seconds = time.perf_counter() - t0
                if before is not None and o._pool is not None:
                    busy = {k: o._pool.helper_seconds[k] - before[k] for k in before}
                    waiting.append(busy["waiting"] / max(busy["waiting"] + busy["rendering"], 1e-9))
            rate[procs].append(len(g) / seconds)
    one, two = statistics.median(rate[1]), statistics.median(rate[2])
    return {"scenario": name, "states": len(g), "one_process": round(one, 1), "two_processes": round(two, 1),
            "speedup": round(two / one, 3), "cpu_scaling": round(statistics.median(ceiling), 3),
            "equal": bool(np.array_equal(answers[1], answers[2])), "rounds": rounds,
            "helper_waiting_share": round(statistics.median(waiting), 4) if waiting else None}


def bench_sweeps(names: tuple[str, ...] | None = None, steps: int = 2, backend: str | None = None,
                 progress: Progress = None) -> dict:
    """``{"sweeps": {scenario: states/s}, "sweep_steps": steps, "renderer": GL_RENDERER}`` for
    the whole-step sweeps of ``names`` (default: the five paper scenarios)."""
    from ..scenario.catalog import PAPER_SCENARIOS

    rates, renderer, passes = {}, "", {}
    if progress:
        progress("the driver's price of one scissored pass")
    costs = pass_costs(backend)
    for name in names or PAPER_SCENARIOS:
        if progress:
            progress(f"sweep {name}: {steps} time steps")
        rates[name], renderer, stats, seconds = _sweep_one(name, steps, backend)
        passes[name] = pass_model(stats, seconds, costs)
    if progress:
        progress("sweep split: every time step, one and two render processes")
    two = two_process_sweep(backend=backend)
    return {"sweeps": rates, "sweep_steps": steps, "renderer": renderer, "two_process": two,
            "passes": {"costs": costs, "sweeps": passes}}


def scenario_records(res: dict) -> dict:
    """The per-scenario records of a :func:`bench_render` result (without its extra keys)."""
    return {k: v for k, v in res.items() if k not in EXTRA_KEYS}


def bench_render(names: tuple[str, ...] = ("split", "forest"), sample: int = 200, rounds: int = 3,
                 backend: str | None = None, progress: Progress = None, sweep_steps: int = 0) -> dict:
    """States/s of the naive path and of the planning path on ``sample`` random states of time
    step 0 of each scenario in ``names``, interleaved over ``rounds``; plus a full sweep of one
    time step and the compute-shader reduction for comparison. Returns ``{name: record}``, and
    with ``sweep_steps`` > 0 also :func:`bench_sweeps`'s keys for the five paper scenarios."""
    for what, v in (("sample", sample), ("rounds", rounds)):
        if v < 1:
            raise InputError(f"{what} must be >= 1, got {v}", what)
    res: dict = {name: _bench_one(name, sample, rounds, backend, progress) for name in names}
    if sweep_steps > 0:
        res.update(bench_sweeps(steps=sweep_steps, backend=backend, progress=progress))
    return res
