"""``bench executors``: one sweep with 1 and 2 workers, on the local pool and on Ray, cold and warm.

This is the measured table of ``docs/scaling.md`` ("Measured speed-up"): :func:`bench_executors`
runs the same sweep (default: sequential and nocol on every start of Split, Merge, Corridor and
Forest, 80 runs) once per configuration and round, the configurations alternating inside each
round, each cold run with a fresh cache folder and a fresh output folder, each warm run on the
cache its cold run of that round filled. Per configuration it records the wall seconds of every
round (the whole :func:`~greedy_perspectives.runs.sweep.sweep` call, pool or Ray start included),
the *work* (the sum of the runs' own ``total_seconds``) and the views *rendered* (the sum of the
oracle misses, ``cache_misses`` in ``summary.csv``) of each cold round, and whether every
configuration gave the same results (``summary.csv`` minus its timing columns).

:func:`executors_table` turns the record into the markdown table, and :func:`splice` writes it
between :data:`BEGIN` and :data:`END` in a document: ``bench executors --doc docs/scaling.md``,
so the document's figures are this command's output, never a hand copy.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..runs.inputs import InputError
from ..runs.summary import TIMING_COLUMNS, load_runs, summary_rows
from ..runs.sweep import sweep
from ..runs.tasks import make_tasks
from .common import machine_info

__all__ = ["bench_executors", "executors_table", "splice", "BEGIN", "END", "SCENARIOS", "PLANNERS"]

SCENARIOS = ("split", "merge", "corridor", "forest")
PLANNERS = ("sequential", "nocol")
BEGIN = "<!-- bench executors: begin (written by `greedy-perspectives bench executors --doc`) -->"
END = "<!-- bench executors: end -->"


def _one(tasks: list, executor: str, workers: int, cache: Path, out: Path, backend: str | None) -> dict[str, Any]:
    """One sweep into ``out`` with the oracle cache ``cache``: wall s, work s, views rendered, rows."""
    t0 = time.perf_counter()
    report = sweep(tasks, out, workers=workers, executor=executor, backend=backend, cache_dir=cache, log_every=None)
    wall = time.perf_counter() - t0
    if report.failed:
        raise RuntimeError(f"bench executors: {len(report.failed)} runs failed, first: {report.failed[0]}")
    rows = summary_rows(load_runs(out))
    work = sum(float(r["total_seconds"]) for r in rows)
    rendered = sum(int(r["cache_misses"]) for r in rows)
    results = [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]
    return {"wall": wall, "work": work, "rendered": rendered, "results": results}


def bench_executors(scenarios: Sequence[str] = SCENARIOS, planners: Sequence[str] = PLANNERS,
                    starts: Sequence[int] | None = None, rounds: int = 2, executors: Sequence[str] = ("local", "ray"),
                    warm: bool = True, backend: str | None = None,
                    progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The module doc's record: ``configs`` (one per executor and 1 or 2 workers: ``cold_seconds``
    and, with ``warm``, ``warm_seconds`` per round, ``work_seconds`` and ``rendered`` per cold
    round), ``speedup`` per executor (median cold 1 worker over median cold 2 workers),
    ``same_results``, ``runs`` and the machine. ``starts`` None: every start."""
    if rounds < 1:
        raise InputError(f"rounds must be >= 1, got {rounds}", "rounds")
    tasks = make_tasks(list(scenarios), list(planners), None if starts is None else list(starts))
    names = [(e, w) for e in executors for w in (1, 2)]
    configs: dict[str, dict[str, Any]] = {f"{e}-{w}": {"executor": e, "workers": w, "cold_seconds": [],
                                                        "warm_seconds": [], "work_seconds": [], "rendered": []}
                                          for e, w in names}
    reference: list[dict] | None = None
    same = True
    with tempfile.TemporaryDirectory(prefix="gp-bench-executors-") as tmp:
        for r in range(rounds):
            for e, w in names:
                key, base = f"{e}-{w}", Path(tmp) / f"r{r}-{e}-{w}"
                if progress:
                    progress(f"bench executors: round {r + 1}/{rounds}, {e} with {w} worker(s), {len(tasks)} runs")
                cold = _one(tasks, e, w, base / "cache", base / "cold", backend)
                c = configs[key]
                c["cold_seconds"].append(round(cold["wall"], 2))
                c["work_seconds"].append(round(cold["work"], 2))
                c["rendered"].append(cold["rendered"])
                if reference is None:
                    reference = cold["results"]
                same = same and cold["results"] == reference
                if warm:
                    hot = _one(tasks, e, w, base / "cache", base / "warm", backend)
                    c["warm_seconds"].append(round(hot["wall"], 2))
                    same = same and hot["results"] == reference
    speedup = {e: round(statistics.median(configs[f"{e}-1"]["cold_seconds"])
                        / statistics.median(configs[f"{e}-2"]["cold_seconds"]), 2) for e in executors}
    return {"configs": configs, "speedup": speedup, "same_results": same, "runs": len(tasks), "rounds": rounds,
            "scenarios": list(scenarios), "planners": list(planners), "machine": machine_info()}


def _seconds(values: list[float]) -> str:
    if not values:
        return "–"
    shown = ", ".join(f"{v:.1f}" for v in values)
    return f"{shown} s (median {statistics.median(values):.1f})" if len(values) > 1 else f"{shown} s"


def executors_table(res: dict[str, Any]) -> str:
    """The markdown of ``res`` (a :func:`bench_executors` record): the command, then one row per
    executor with 1 and 2 workers side by side (cold wall seconds per round, speed-up of the
    medians, work and views rendered in round 1, warm wall seconds)."""
    cmd = (f"`greedy-perspectives bench executors --rounds {res['rounds']}`: `sweep {' '.join(res['scenarios'])} "
           + " ".join(f"--planner {p}" for p in res["planners"]) + f" --start all` ({res['runs']} runs) per "
           f"configuration and round, cold (fresh `--cache-dir` and `--out`) and warm (the cold run's cache); "
           f"machine: {res['machine']['machine']}, {res['machine']['cpus']} CPUs, Python {res['machine']['python']}. "
           "*Work* is the sum of the runs' own times, *rendered* the oracle misses (views rendered), both of "
           "round 1. Same results in every configuration (`summary.csv` minus timing): "
           + ("yes." if res["same_results"] else "**no**."))
    lines = [cmd, "", "| executor | `--workers 1` cold | `--workers 2` cold | speed-up (medians) | work, 1 / 2 workers "
             "| rendered, 1 / 2 workers | warm, 1 / 2 workers |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for e, sp in res["speedup"].items():
        one, two = res["configs"][f"{e}-1"], res["configs"][f"{e}-2"]
        warm = " / ".join(_seconds(c["warm_seconds"]) for c in (one, two))
        lines.append(f"| {e} | {_seconds(one['cold_seconds'])} | {_seconds(two['cold_seconds'])} | {sp:.2f}x | "
                     f"{one['work_seconds'][0]:.1f} / {two['work_seconds'][0]:.1f} s | "
                     f"{one['rendered'][0]:,} / {two['rendered'][0]:,} | {warm} |")
    return "\n".join(lines)


def splice(doc: str, table: str, where: str = "the document") -> str:
    """``doc`` with the text between :data:`BEGIN` and :data:`END` replaced by ``table``;
    :class:`~..runs.inputs.InputError` (param ``doc``) when the markers are missing or out of order."""
    i, j = doc.find(BEGIN), doc.find(END)
    if i < 0 or j < i:
        raise InputError(f"{where} has no `{BEGIN}` ... `{END}` markers (in that order): add them where the "
                         "table goes", "doc")
    return doc[:i + len(BEGIN)] + "\n" + table + "\n" + doc[j:]
