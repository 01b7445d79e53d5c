"""The entry points of ``plan``, ``sweep`` and ``reproduce``: each owns every resource it uses.

- :func:`plan_runs` loads the scenario, validates the starts, builds one reward oracle, plans
  each start in turn, records each run, and with ``out`` writes its JSON, CSV and bird's-eye PNG
  (and with ``animate`` its animation, :func:`greedy_perspectives.viewer.animate.animate_record`);
- :func:`sweep_scenarios` builds the task list of scenarios x planners x starts x compats and
  runs it with :func:`~.sweep.sweep`, then writes ``summary.csv``;
- :func:`reproduce` does the same for the paper's experiments and then writes the report.

Options (GL ``backend``, oracle ``cache_dir``, Ray ``address``) are arguments, passed on to every
oracle and worker; ``None`` means the oracle's defaults (``$GREEDY_PERSPECTIVES_GL`` or auto,
``$GREEDY_PERSPECTIVES_CACHE`` or ``~/.cache/greedy-perspectives``). Nothing here writes the
environment. Bad arguments raise :class:`~.inputs.InputError`; progress of long work goes to the
``greedy_perspectives.runs`` logger at INFO level.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..planners import PLANNERS
from ..scenario import Scenario, load
from .inputs import InputError, check_distinct, parse_starts
from .record import check_same_scenario, run_record, run_stem, scenario_digest, write_run
from .summary import write_summary
from .sweep import PROGRESS_EVERY_S, SweepReport, sweep
from .tasks import PAPER_SCENARIOS, make_tasks, reproduce_tasks
from .worker import run_plan

__all__ = ["plan_runs", "sweep_scenarios", "reproduce", "Progress", "limits_study_cli", "receding_study_cli"]

log = logging.getLogger("greedy_perspectives.runs")

#: ``progress(done, total, stem)``: called once with ``done`` 0, then after every run of a sweep.
Progress = Callable[[int, int, str], None]
PathLike = str | os.PathLike[str]


def plan_runs(scenario: str | Scenario, planner: str = "sequential", starts: str | Sequence[int] = "0",
              compat: str = "paper", out: PathLike | None = None, cache_dir: PathLike | None = None,
              backend: str | None = None, on_start: Callable[[Scenario], None] | None = None,
              on_record: Callable[[dict], None] | None = None,
              planner_options: dict[str, Any] | None = None, animate: bool = False,
              render_processes: int | str = 1) -> list[dict]:
    """Plan ``scenario`` (a :class:`Scenario`, a shipped name or a path) with ``planner`` on each
    of ``starts`` (``all``, ``K``, ``K-L``, ``K,L,...`` or a sequence; the formation ignores them)
    and return the run records (``docs/cli.md``), in the order of the starts.

    With ``out``, every run also writes ``out/<stem>.json``, ``.csv`` and a bird's-eye ``.png``;
    with ``animate`` too, an animation ``out/<stem>.mp4`` (ffmpeg) or ``.gif``, rendered with the
    planning oracle (warm cache). ``animate`` without ``out`` is an :class:`InputError`.
    ``on_start(scenario)`` is called once the arguments are valid, before planning;
    ``on_record(record)`` after each run, as soon as it is written. ``planner_options``: keyword
    arguments of the planner (``receding``: ``window``, ``replan_every``, ``predictor``, ``noise``,
    ``seed``), checked before anything runs (an :class:`InputError` naming the option).
    ``render_processes``: 1, 2 for a second render process (the same records), or ``"auto"`` (2
    where ``os.cpu_count()`` is at least 2).
    """
    if planner not in PLANNERS:
        raise InputError(f"unknown planner {planner!r}; expected one of {', '.join(PLANNERS)}", "planner")
    opts = dict(planner_options or {})
    if planner == "receding":
        _check_receding(opts)
    if animate and out is None:
        raise InputError("animate needs out (the animations are written there)", "animate")
    sc = scenario if isinstance(scenario, Scenario) else load(scenario)
    if planner == "receding":
        _check_receding_scenario(sc, compat)
    if planner == "formation-tracking" and sc.formation is None:
        raise InputError(f"scenario {sc.name!r} has no formation section (formation-tracking flies its slots)")
    if planner == "formation":
        if sc.formation is None:
            raise InputError(f"scenario {sc.name!r} has no formation section")
        ks: list[int | None] = [None]
    else:
        ks = list(parse_starts(starts, sc.n_starts))
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)  # an unwritable folder fails before planning (OSError)
        digest = scenario_digest(sc)  # refuse before planning to write over runs of another scenario of this name
        for k in ks:
            check_same_scenario(out, run_stem(sc.name, planner, k, compat), digest, str(sc.path))
    if on_start is not None:
        on_start(sc)
    from ..oracle import RewardOracle
    from ..oracle.pool import auto_render_processes

    records = []
    procs = auto_render_processes(render_processes)
    with RewardOracle(sc, cache_dir=cache_dir, backend=backend, render_processes=procs) as oracle:
        log.debug("plan %s: oracle cache %s", sc.name, oracle.cache_dir or "in memory only")
        for k in ks:
            result, metrics = run_plan(sc, oracle, planner, k, compat=compat, **opts)
            rec = run_record(result, metrics, sc)
            records.append(rec)
            if out is not None:
                from ..figures import birdseye

                write_run(out, rec, result)
                birdseye(sc, result, Path(out) / f"{run_stem(sc.name, planner, k, compat)}.png")
                if animate:
                    from ..viewer.animate import animate_record

                    animate_record(rec, sc, out, oracle)
            if on_record is not None:
                on_record(rec)
    return records


def _check_receding(opts: dict[str, Any]) -> None:
    """The receding planner's options, as :func:`~..planners.receding.check_receding_options`
    says, raised as an :class:`InputError` naming the option."""
    from ..planners.receding import DEFAULT_PREDICTOR, DEFAULT_REPLAN_EVERY, DEFAULT_WINDOW, check_receding_options

    try:
        check_receding_options(opts.get("window", DEFAULT_WINDOW), opts.get("replan_every", DEFAULT_REPLAN_EVERY),
                               opts.get("predictor", DEFAULT_PREDICTOR), opts.get("noise", 0.5))
    except ValueError as exc:
        param = str(exc).split(" ", 1)[0].rstrip(":")
        raise InputError(str(exc), param) from None


def _check_receding_scenario(sc: Scenario, compat: str) -> None:
    """:func:`~..planners.receding.check_receding_scenario` as an :class:`InputError` (naming
    ``compat`` when the mode is at fault), before anything is planned or written."""
    from ..planners.receding import check_receding_scenario

    try:
        check_receding_scenario(sc, compat)
    except ValueError as exc:
        raise InputError(str(exc), "compat" if str(exc).startswith("compat") else None) from None


def sweep_scenarios(scenarios: Sequence[str], planners: Sequence[str] = ("sequential",),
                    starts: str | Sequence[int] = "all", compats: Sequence[str] = ("paper",),
                    out: PathLike = "results", workers: int | None = None, force: bool = False,
                    executor: str = "local", address: str | None = None, backend: str | None = None,
                    cache_dir: PathLike | None = None, progress: Progress | None = None,
                    log_every: float | None = PROGRESS_EVERY_S) -> SweepReport:
    """Run ``planners`` x ``scenarios`` x ``starts`` x ``compats`` (group ``sweep``) into
    ``out/runs`` with :func:`~.sweep.sweep` (resumable) and write ``out/summary.csv``.
    ``starts`` other than ``all`` must exist in at least the scenario with the most starts;
    each scenario runs the ones it has. ``log_every``: seconds between progress lines
    (:func:`~.sweep.sweep`)."""
    specs = list(scenarios)
    loaded = [load(s) for s in specs]
    check_distinct([sc.name for sc in loaded], specs)
    n_starts = max(sc.n_starts for sc in loaded)
    ks = None if isinstance(starts, str) and starts.strip().lower() == "all" else parse_starts(starts, n_starts)
    tasks = make_tasks(specs, list(planners), ks, tuple(compats), group="sweep")
    report = sweep(tasks, out, workers=workers, force=force, executor=executor, backend=backend,
                   progress=progress, cache_dir=cache_dir, address=address, log_every=log_every)
    write_summary(out)
    return report


def _check_names(only: Sequence[str] | None) -> list[str] | None:
    if only is None:
        return None
    names = list(dict.fromkeys(n.strip().lower() for n in only if n.strip()))  # any case, once each
    bad = [n for n in names if n not in PAPER_SCENARIOS]
    if bad:
        raise InputError(f"unknown scenario(s) {', '.join(bad)}; expected some of {', '.join(PAPER_SCENARIOS)}",
                         "only")
    return names


def limits_study_cli(out: PathLike, only: Sequence[str] | None = None, starts: str | Sequence[int] = "all",
                     workers: int | None = None, backend: str | None = None,
                     cache_dir: PathLike | None = None) -> tuple[SweepReport, Path]:
    """``study limits``: :func:`~.limits.limits_study` on ``only`` (some of the paper scenarios,
    any case) x ``starts`` (as :func:`reproduce`); bad names or starts raise :class:`InputError`."""
    from .limits import limits_study

    names = _check_names(only)
    ks = None if isinstance(starts, str) and starts.strip().lower() == "all" else parse_starts(starts, 10)
    return limits_study(out, names, ks, workers=workers, backend=backend, cache_dir=cache_dir)


def receding_study_cli(out: PathLike, only: Sequence[str] | None = None, starts: str | Sequence[int] = "all",
                       workers: int | None = None, backend: str | None = None, cache_dir: PathLike | None = None,
                       figures: bool = True) -> dict[str, Any]:
    """``study receding``: :func:`~.study_receding.receding_study` into ``out`` on ``only`` (some
    of the paper scenarios, any case) x ``starts``, always rerun; bad names or starts raise
    :class:`InputError`."""
    from .study_receding import receding_study

    names = _check_names(only)
    ks = None if isinstance(starts, str) and starts.strip().lower() == "all" else parse_starts(starts, 10)
    return receding_study(out, names, ks, workers=workers, backend=backend, cache_dir=cache_dir, figures=figures,
                          force=True)


def _receding_section(out: PathLike, names: list[str] | None, ks: Sequence[int] | None, **options: Any) -> None:
    """The part of the receding-horizon study ``reproduce`` runs (those of ``names`` in
    :data:`~.study_receding.REPRODUCE_SCENARIOS`, the first
    :data:`~.study_receding.REPRODUCE_STARTS` of ``ks``) into ``out/receding``."""
    from .study_receding import REPRODUCE_SCENARIOS, REPRODUCE_STARTS, receding_study

    study = [n for n in (names or PAPER_SCENARIOS) if n in REPRODUCE_SCENARIOS]
    if not study:
        log.info("receding study: none of these scenarios is in reproduce's part of it (study receding runs them)")
        return
    rec = receding_study(Path(out) / "receding", study, list(range(10) if ks is None else ks)[:REPRODUCE_STARTS],
                         **options)
    log.info(f"receding study: {len(rec['studies'])} scenarios, {rec['seconds']:.0f} s")


def _exact_section(out: PathLike, say: Callable[[str], None], workers: int | None = None) -> None:
    """The exact-optimum study of the report (:func:`~.study_exact.write_exact_study`, resumable)
    into ``out/exact``, in ``workers`` processes (default: the CPU count, as the sweep), with a
    progress line every 10 instances."""
    from .study_exact import REPORT_INSTANCES, write_exact_study

    def progress(i: int, n: int, row: dict[str, Any]) -> None:
        if (i + 1) % 10 == 0 or i + 1 == n:
            say(f"exact study: {i + 1}/{n} instances")

    res = write_exact_study(Path(out) / "exact", REPORT_INSTANCES, 0, progress, workers=workers)
    say(f"exact study: {len(res['instances'])} instances, {res['seconds']:.1f} s")


def reproduce(only: Sequence[str] | None = None, starts: str | Sequence[int] = "all", scaling: bool = True,
              figures: bool = True, out: PathLike = "results", workers: int | None = None, force: bool = False,
              executor: str = "local", address: str | None = None, backend: str | None = None,
              cache_dir: PathLike | None = None, progress: Progress | None = None,
              on_swept: Callable[[SweepReport], None] | None = None, log_every: float | None = PROGRESS_EVERY_S,
              started: float | None = None, altitude: bool = True, limits: bool = True,
              exact: bool = True, receding: bool = True) -> tuple[SweepReport, Path]:
    """Rerun the paper's experiments (:func:`~.tasks.reproduce_tasks`; ``only`` some of
    :data:`~.tasks.PAPER_SCENARIOS`, ``starts`` some of 0..9) into ``out/runs``, write
    ``out/summary.csv``, call ``on_swept(report)``, then write ``out/REPORT.md``, ``tables/`` and
    (with ``figures``) ``figures/``. Returns the sweep's report and the path of REPORT.md.
    ``log_every``: seconds between the sweep's progress lines (:func:`~.sweep.sweep`); ``started``:
    the ``time.perf_counter()`` of the command's start (default: this call's), for the report's
    whole-command wall time. ``limits``: also the "under equal limits" runs
    (:func:`~.limits.limits_tasks`); ``exact``: also the exact-optimum study
    (:data:`~.study_exact.REPORT_INSTANCES` instances into ``out/exact``); ``receding``: also the
    receding-horizon study's part :data:`~.study_receding.REPRODUCE_SCENARIOS` x the first
    :data:`~.study_receding.REPRODUCE_STARTS` starts (of those asked for) into ``out/receding``,
    kept when a whole study is there; ``altitude``: also the
    altitude study (:mod:`~.study_altitude`) on the same scenarios and the first
    :data:`~.study_altitude.REPRODUCE_STARTS` of the starts into ``out/altitude`` (after
    ``on_swept``); each a REPORT.md section, which says "not run" without it."""
    names = _check_names(only)
    ks = None if isinstance(starts, str) and starts.strip().lower() == "all" else parse_starts(starts, 10)
    t0 = time.perf_counter()
    tasks = reproduce_tasks(names, ks, scaling=scaling)
    if limits:
        from .limits import limits_tasks

        tasks += limits_tasks([n for n in PAPER_SCENARIOS if names is None or n in names], ks)
    report = sweep(tasks, out, workers=workers, force=force, executor=executor, backend=backend,
                   progress=progress, cache_dir=cache_dir, address=address, log_every=log_every)
    write_summary(out)
    if on_swept is not None:
        on_swept(report)
    if altitude:
        from .study_altitude import REPRODUCE_STARTS, altitude_sweep

        alt_ks = list(range(10) if ks is None else ks)[:REPRODUCE_STARTS]
        alt = altitude_sweep(Path(out) / "altitude", names, alt_ks, workers=workers, force=force, executor=executor,
                             backend=backend, cache_dir=cache_dir, address=address, log_every=log_every)
        log.info(f"altitude study: {len(alt.done)} runs done, {len(alt.skipped)} already there, "
                 f"{len(alt.failed)} failed, {alt.seconds:.0f} s")
        report.failed.extend(alt.failed)  # a failed altitude run fails the command too
    if exact:
        _exact_section(out, log.info, workers)
    if receding:
        _receding_section(out, names, ks, workers=workers, cache_dir=cache_dir, backend=backend, figures=figures,
                          force=force)
    from ..report import write_report

    path = write_report(out, figures=figures, sweep_seconds=report.seconds, progress=log.info,
                        backend=backend, started=t0 if started is None else started)
    return report, path
