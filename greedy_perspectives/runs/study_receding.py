"""The receding-horizon study (issue 15): what real-time replanning on predicted actor motion
costs against the paper's offline plan with known trajectories.

For each paper scenario and start, :func:`scenario_study` plans the offline ``sequential`` plan
(paper mode, inter-robot constraints on: the reference) and ``receding`` (``K = 1``, replanning
at every step) for every :data:`CONFIGS` entry: ``scripted`` and ``constant-velocity`` with a
window ``W`` in ``{2, 4, 8, H}`` (``H = T - 1``: the whole remaining horizon at every replan), and
``noisy`` with ``sigma`` in ``{0.25, 0.5, 1.0}`` m at ``W = 8`` (seed 0). Every run is scored on the
true trajectories; a row records its view reward as a fraction of the offline plan's on the same
start, its collisions (environment, inter-robot, r_c), its replan latency (p50, p95, max) and
the views it rendered. The predictors' own error is measured beside: the mean distance between
predicted and true actor positions one step and :data:`ERROR_AHEAD` steps ahead, over every
replan step (it is independent of the robots).

One oracle per scenario plans all of its runs, so views rendered for one run (the same predicted
poses recur across starts and windows: a prediction depends on the actors only) are reused by
the next: latencies here are those of a warm oracle; ``bench replan`` measures them cold.
:func:`receding_study` runs the scenarios in up to ``workers`` processes (the costliest first,
:data:`_COST_ORDER`) and writes ``<folder>/<scenario>.json`` as each ends (resumable: a file of
the same starts and configs is kept), then ``study.json`` (every row and the summary of
:func:`summary_rows`), ``table.md`` and ``fraction.png``. The fixed run order and seed make every
number the same in every run of the study, except the seconds and the views rendered (which
depend on what the oracle's disk cache already holds).
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from ..files import write_bytes_atomic
from ..procs import no_main_in_children
from ..scenario import PAPER_SCENARIOS, load

__all__ = ["CONFIGS", "ERROR_AHEAD", "REPRODUCE_STARTS", "REPRODUCE_SCENARIOS", "scenario_study", "receding_study",
           "summary_rows", "config_label", "predictor_label", "table_markdown"]

log = logging.getLogger("greedy_perspectives.runs")

#: ``(predictor, window, noise m)`` in table order; window None is ``H = T - 1``.
CONFIGS: tuple[tuple[str, int | None, float], ...] = (
    ("scripted", 2, 0.0), ("scripted", 4, 0.0), ("scripted", 8, 0.0), ("scripted", None, 0.0),
    ("constant-velocity", 2, 0.0), ("constant-velocity", 4, 0.0), ("constant-velocity", 8, 0.0),
    ("constant-velocity", None, 0.0),
    ("noisy", 8, 0.25), ("noisy", 8, 0.5), ("noisy", 8, 1.0))
SEED = 0  # of the noisy predictor, every run
ERROR_AHEAD = 8  # steps ahead of the second prediction-error column
#: What ``reproduce`` runs of the study, within its budget of 3 more minutes on 2 cores: the first
#: :data:`REPRODUCE_STARTS` starts of those asked for, on the scenarios asked for that are in
#: :data:`REPRODUCE_SCENARIOS`. Measured (docs/performance.md): with 2 starts the scenarios cost
#: Large 258, Forest 122, Merge 103, Split 56, Corridor 41 s in one process (the predicted poses
#: of a config are rendered once for all starts, so the cost grows much slower than the starts);
#: Large alone would double the budget. ``study receding`` runs all five on all 10 starts.
REPRODUCE_STARTS = 2
REPRODUCE_SCENARIOS = ("split", "merge", "corridor", "forest")
#: Paper scenarios by measured study cost, highest first (the figures above): the order the
#: processes take them in, so that they end together; other scenarios follow, most robots first.
_COST_ORDER = ("large", "forest", "merge", "split", "corridor")


def predictor_label(predictor: str, noise: float) -> str:
    """``scripted``, ``constant-velocity``, ``noisy 0.5 m``: the keys of ``prediction_error``."""
    return f"noisy {noise:g} m" if predictor == "noisy" else predictor


def config_label(predictor: str, window: int | None, noise: float) -> str:
    """``scripted W=8``, ``constant-velocity W=H``, ``noisy 0.5 m W=8``."""
    return f"{predictor_label(predictor, noise)} W={'H' if window is None else window}"


def _prediction_error(sc: Any) -> dict[str, list[float | None]]:
    """Per predictor: mean actor position error (m) 1 and :data:`ERROR_AHEAD` steps ahead over
    every replan step ``k`` that has a step that far ahead, None if none has (the noisy ones with
    their sigma)."""
    from ..planners.predictors import make_predictor

    true = np.stack([a.trajectory for a in sc.actors], axis=1).astype(np.float64)  # (T, A, 3)
    T = len(true)
    out: dict[str, list[float | None]] = {}
    for predictor, noise in dict.fromkeys((p, n) for p, _, n in CONFIGS):
        predict = make_predictor(predictor, sc, noise, SEED)
        errs: dict[int, list[float]] = {1: [], ERROR_AHEAD: []}
        for k in range(T - 1):
            steps = min(ERROR_AHEAD, T - 1 - k)
            pred = predict(true[:k + 1].copy(), steps)
            d = np.linalg.norm(pred[..., :2] - true[k + 1:k + 1 + steps, :, :2], axis=-1)  # (steps, A)
            for j in errs:
                if j <= steps:
                    errs[j].append(float(d[j - 1].mean()))
        out[predictor_label(predictor, noise)] = [float(np.mean(errs[j])) if errs[j] else None
                                                  for j in (1, ERROR_AHEAD)]
    return out


def _actor_motion(sc: Any) -> dict[str, float]:
    """How the actors move: mean and max step length (m per time step) and the share of steps
    whose direction turns by more than 45 degrees from the step before."""
    true = np.stack([a.trajectory for a in sc.actors], axis=1).astype(np.float64)  # (T, A, 3)
    d = np.diff(true[..., :2], axis=0)  # (T-1, A, 2)
    length = np.linalg.norm(d, axis=-1)
    a, b = d[:-1], d[1:]
    moving = (length[:-1] > 0) & (length[1:] > 0)
    cos = (a * b).sum(-1) / np.where(moving, length[:-1] * length[1:], 1.0)
    turns = (cos < np.cos(np.pi / 4)) & moving
    return {"mean_step_m": float(length.mean()), "max_step_m": float(length.max()),
            "turn_share": float(turns.sum() / max(int(moving.sum()), 1))}


def scenario_study(spec: str, starts: Sequence[int], cache_dir: Any = None, backend: str | None = None,
                   progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every :data:`CONFIGS` run of scenario ``spec`` (a paper scenario's name or a scenario file)
    on ``starts`` with one oracle (module doc; ``cache_dir`` False: in memory only):
    ``{"scenario", "robots", "starts", "configs", "offline", "rows", "prediction_error",
    "actor_motion", "seconds"}``."""
    from ..metrics import collisions
    from ..oracle import RewardOracle
    from ..planners import plan

    t0 = time.perf_counter()
    sc = load(spec)
    name = sc.name
    rows: list[dict[str, Any]] = []
    with RewardOracle(sc, cache_dir=cache_dir, backend=backend, quiet=True) as oracle:
        offline = {k: float(plan("sequential", sc, oracle, k).view_reward.sum()) for k in starts}
        for predictor, window, noise in CONFIGS:
            w = sc.horizon - 1 if window is None else window
            c0 = time.perf_counter()
            for k in starts:
                res = plan("receding", sc, oracle, k, window=w, predictor=predictor, noise=noise, seed=SEED)
                env, inter, rc = collisions(res, sc)
                replans = res.measured["replans"]
                view = float(res.view_reward.sum())
                rows.append({"start": k, "predictor": predictor, "window": window, "noise": noise,
                             "view_reward": view, "fraction": view / offline[k], "environment_collisions": env,
                             "inter_robot_collisions": inter, "collision_rate": rc,
                             "replan_seconds": res.measured["replan_seconds"],
                             "rendered_per_replan": float(np.mean([r["rendered"] for r in replans])),
                             "fallbacks": int(res.info["fallbacks"])})
            if progress is not None:
                progress(f"receding study: {name} {config_label(predictor, window, noise)}: {len(starts)} starts, "
                         f"{time.perf_counter() - c0:.1f} s")
    return {"scenario": name, "robots": sc.n_robots, "starts": list(starts), "configs": [list(c) for c in CONFIGS],
            "offline": offline, "rows": rows, "prediction_error": _prediction_error(sc),
            "actor_motion": _actor_motion(sc), "seconds": time.perf_counter() - t0}


def summary_rows(studies: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per scenario and config: mean and min fraction of the offline view reward, collisions
    (summed), replan p50 (median over starts) and p95 (max over starts), views rendered per
    replan (mean)."""
    out = []
    for st in studies:
        for predictor, window, noise in CONFIGS:
            rs = [r for r in st["rows"] if (r["predictor"], r["window"], r["noise"]) == (predictor, window, noise)]
            if not rs:
                continue
            q = np.array([r["fraction"] for r in rs])
            out.append({"scenario": st["scenario"], "predictor": predictor, "window": window, "noise": noise,
                        "starts": len(rs), "mean": float(q.mean()), "min": float(q.min()),
                        "collisions": sum(r["environment_collisions"] + r["inter_robot_collisions"] for r in rs),
                        "p50": float(np.median([r["replan_seconds"]["p50"] for r in rs])),
                        "p95": float(max(r["replan_seconds"]["p95"] for r in rs)),
                        "rendered": float(np.mean([r["rendered_per_replan"] for r in rs]))})
    return out


def table_markdown(summary: Sequence[dict[str, Any]]) -> str:
    """Fraction of the offline view reward: one row per config, one column per scenario, and the
    mean over scenarios."""
    names = list(dict.fromkeys(r["scenario"] for r in summary))
    lines = ["| predictor | " + " | ".join(n.capitalize() for n in names) + " | mean |",
             "| --- |" + " ---: |" * (len(names) + 1)]
    for predictor, window, noise in CONFIGS:
        cells = {r["scenario"]: r for r in summary if (r["predictor"], r["window"], r["noise"]) ==
                 (predictor, window, noise)}
        if not cells:
            continue
        vals = [f"{cells[n]['mean']:.3f} (min {cells[n]['min']:.3f})" if n in cells else "-" for n in names]
        mean = np.mean([c["mean"] for c in cells.values()])
        lines.append(f"| {config_label(predictor, window, noise)} | " + " | ".join(vals) + f" | {mean:.3f} |")
    return "\n".join(lines) + "\n"


def _load_done(path: Path, starts: list[int]) -> dict[str, Any] | None:
    try:
        obj = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    ok = isinstance(obj, dict) and obj.get("starts") == starts and obj.get("configs") == [list(c) for c in CONFIGS]
    return obj if ok else None


def _covering(path: Path, names: list[str], starts: list[int]) -> dict[str, Any] | None:
    """The study in ``path`` if it has every one of ``names`` and ``starts`` and today's configs."""
    try:
        obj = json.loads(path.read_text())
        have = {st["scenario"] for st in obj["studies"]}
        configs = all(st.get("configs") == [list(c) for c in CONFIGS] for st in obj["studies"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return obj if configs and set(names) <= have and set(starts) <= set(obj.get("starts", ())) else None


def _cost_rank(sc: Any) -> tuple[int, int]:
    """Sort key: :data:`_COST_ORDER` first, then the most robots."""
    known = _COST_ORDER.index(sc.name) if sc.name in _COST_ORDER else len(_COST_ORDER)
    return known, -sc.n_robots


def _init_log(level: int) -> None:
    """A spawned worker logs its progress lines at the parent's level, as plain lines on stderr."""
    logging.basicConfig(level=level, format="%(message)s")


def _run_one(args: tuple[str, list[int], Any, str | None, str]) -> str:
    """Worker: :func:`scenario_study` of one scenario written to its JSON file (returns its path)."""
    spec, starts, cache_dir, backend, path = args
    obj = scenario_study(spec, starts, cache_dir, backend, log.info)
    write_bytes_atomic(Path(path), json.dumps(obj, indent=1).encode())
    return path


def receding_study(folder: str | os.PathLike[str], scenarios: Sequence[str] | None = None,
                   starts: Sequence[int] | None = None, workers: int | None = None, cache_dir: Any = None,
                   backend: str | None = None, figures: bool = True, force: bool = False) -> dict[str, Any]:
    """Run :func:`scenario_study` for ``scenarios`` (names or files; default the five paper
    scenarios) on ``starts`` (default 0..9) in up to ``workers`` processes (default 2) and write
    the study's files into ``folder`` (module doc); returns the ``study.json`` object. Unless
    ``force``, a ``study.json`` there that covers every scenario and start asked for (e.g. the
    whole study, before a ``reproduce`` that asks for part of it) is returned as it is."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    loaded = {spec: load(spec) for spec in (PAPER_SCENARIOS if scenarios is None else scenarios)}
    files = {spec: folder / f"{sc.name}.json" for spec, sc in loaded.items()}
    ks = list(range(10) if starts is None else starts)
    for sc in loaded.values():
        if not ks or not all(0 <= k < sc.n_starts for k in ks):
            raise ValueError(f"starts: {sc.name} has start configurations 0..{sc.n_starts - 1}, got {ks}")
    old = None if force else _covering(folder / "study.json", [sc.name for sc in loaded.values()], ks)
    if old is not None:
        return old
    t0 = time.perf_counter()
    todo = [spec for spec in loaded if force or _load_done(files[spec], ks) is None]
    todo.sort(key=lambda spec: _cost_rank(loaded[spec]))  # the longest first, so two processes end together
    cache = cache_dir if cache_dir is None or cache_dir is False else str(cache_dir)
    jobs = [(spec, ks, cache, backend, str(files[spec])) for spec in todo]
    n_proc = min(len(jobs), workers or 2)
    if n_proc > 1:
        with no_main_in_children(), ProcessPoolExecutor(n_proc, mp_context=multiprocessing.get_context("spawn"),
                                                        initializer=_init_log,
                                                        initargs=(log.getEffectiveLevel(),)) as pool:
            for path in pool.map(_run_one, jobs):
                log.info(f"receding study: {Path(path).stem} done")
    else:
        for job in jobs:
            _run_one(job)
    studies = [_load_done(files[spec], ks) for spec in loaded]
    missing = [loaded[spec].name for spec, st in zip(loaded, studies) if st is None]
    if missing:
        raise RuntimeError(f"receding study: no result for {', '.join(missing)}")
    summary = summary_rows(studies)  # type: ignore[arg-type]  # None excluded above
    write_bytes_atomic(folder / "table.md", table_markdown(summary).encode())
    if figures:
        from ..figures.receding import fraction_figure

        fraction_figure(summary, folder / "fraction.png")
    obj = {"starts": ks, "seed": SEED, "summary": summary, "studies": studies,
           "seconds": time.perf_counter() - t0}
    write_bytes_atomic(folder / "study.json", json.dumps(obj, indent=1).encode())
    return obj
