"""``plan``, ``sweep`` and ``reproduce``: parse, call one function of :mod:`greedy_perspectives.runs`,
format.

``plan`` prints a header, one row per run as it finishes (or one JSON object per run with
``--json``, ``docs/cli.md``) and a mean row over several starts; ``sweep`` and ``reproduce`` (the
paper's experiments, or with ``--scenario DIR`` the same set on your folders) show a progress bar
with an ETA on stderr when it is a terminal, and otherwise (CI, nohup, a log file) a line
``progress: D/N runs done, F failed, ...`` every :data:`~..runs.sweep.PROGRESS_EVERY_S` seconds
(neither with ``-q``), then one summary line, and list failed runs on stderr (exit code 1 if any
failed).
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from collections.abc import Callable
from typing import Any

import click
import numpy as np

from ..planners import COMPAT_MODES, PLANNERS
from ..runs.api import plan_runs, reproduce, sweep_scenarios
from ..runs.sweep import EXECUTORS, PROGRESS_EVERY_S, SweepReport
from ..scenario import Scenario
from ..worlds.experiment import reproduce_scenarios
from .common import input_errors, log, options

__all__ = ["plan_cmd", "sweep_cmd", "reproduce_cmd", "PLAN_HEAD", "plan_row"]

PLAN_HEAD = (f"{'start':>5} {'per-robot Rv':>12} {'r_c':>4} {'env':>4} {'pairs':>5} {'objective':>11} "
             f"{'render s':>8} {'build s':>8} {'solve s':>8} {'total s':>8} {'states':>8} {'hits':>8}")


def plan_row(rec: dict) -> str:
    """One row of ``plan``'s table (columns :data:`PLAN_HEAD`)."""
    sec = rec["seconds"]
    start = "-" if rec["start"] is None else str(rec["start"])
    return (f"{start:>5} {rec['per_robot_view_reward']:>12.1f} {rec['collision_rate']:>4} {rec['env_collisions']:>4} "
            f"{rec['inter_robot_collisions']:>5} {rec['objective']:>11.1f} {sec['render']:>8.3f} {sec['build']:>8.3f} "
            f"{sec['solve']:>8.3f} {sec['total']:>8.3f} {sum(rec['states_explored']):>8} {rec['cache']['hits']:>8}")


def _mean_row(records: list[dict]) -> str:
    v = np.array([r["per_robot_view_reward"] for r in records])
    rc = np.array([r["collision_rate"] for r in records])
    return f"{'mean':>5} {v.mean():>12.1f} {rc.mean():>4.1f}   (pstdev {v.std():.1f} over {len(v)} starts)"


@click.command("plan")
@click.argument("scenario_path", metavar="SCENARIO")
@click.option("--planner", type=click.Choice(list(PLANNERS)), default="sequential", show_default=True,
              help="sequential (paper Alg. 1), nocol (no inter-robot constraints), round-robin, formation, "
                   "receding (receding horizon on predicted actor motion), formation-tracking (the formation's "
                   "slots flown under the motion model and the constraints).")
@click.option("--start", "starts", default="0", show_default=True,
              help="Start configuration(s): K, K-L, K,L,... or all (the formation ignores starts).")
@click.option("--compat", type=click.Choice(list(COMPAT_MODES)), default="paper", show_default=True,
              help="authors-code reproduces the authors' code where it deviates from the paper (the "
                   "near-clip view from inside obstacles included); "
                   + "|".join(m.removeprefix("authors-") if i else m for i, m in
                              enumerate(c for c in COMPAT_MODES if c not in ("paper", "authors-code")))
                   + " switch on one deviation alone (inside: the near-clip view).")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Folder for a JSON and a CSV per run and a bird's-eye PNG.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object per run (docs/cli.md).")
@click.option("--animate", is_flag=True, help="With --out: also an animation per run (MP4 with ffmpeg, else GIF).")
@click.option("--window", type=int, default=8, show_default=True,
              help="receding: steps planned ahead at each replan (W).")
@click.option("--replan-every", type=int, default=1, show_default=True,
              help="receding: steps executed between replans (K <= W).")
@click.option("--predictor", default="constant-velocity", show_default=True,
              help="receding: actor motion predictor: scripted, constant-velocity or noisy.")
@click.option("--noise", type=float, default=0.5, show_default=True,
              help="receding, noisy: position noise in m at one step ahead (grows with sqrt(steps)).")
@click.option("--seed", type=int, default=0, show_default=True, help="receding, noisy: random seed.")
@click.option("--render-processes", type=click.Choice(["auto", "1", "2"]), default="auto", show_default=True,
              help="Render each query's time steps in this many processes (2: a helper process uses the "
                   "second core; auto: 2 where the machine has 2 cores or more; the same plan bit for bit; "
                   "docs/performance.md).")
@input_errors(starts="--start", out="--out", window="--window", replan_every="--replan-every", predictor="--predictor",
              noise="--noise", compat="--compat")
def plan_cmd(scenario_path: str, planner: str, starts: str, compat: str, out: str | None, as_json: bool,
             window: int, replan_every: int, predictor: str, noise: float, seed: int, animate: bool,
             render_processes: str) -> None:
    """Plan camera views for SCENARIO and print per-robot view reward, collisions and times."""

    def header(sc: Scenario) -> None:
        if not as_json:
            click.echo(f"{sc.name}: {planner} ({compat}), {sc.n_robots} robots, {sc.n_actors} actors, "
                       f"{sc.horizon} steps")
            click.echo(PLAN_HEAD)

    def row(rec: dict) -> None:
        click.echo(json.dumps(rec, sort_keys=True) if as_json else plan_row(rec))

    if animate and not out:
        raise click.UsageError("--animate needs --out DIR (the animations are written there)")
    o = options()
    records = plan_runs(scenario_path, planner, starts, compat, out=out, cache_dir=o.cache_dir, backend=o.gl,
                        on_start=header, on_record=row, planner_options=(
                            {"window": window, "replan_every": replan_every, "predictor": predictor, "noise": noise,
                             "seed": seed} if planner == "receding" else None), animate=animate,
                        render_processes=render_processes if render_processes == "auto" else int(render_processes))
    if not as_json and len(records) > 1:
        click.echo(_mean_row(records))
    if out and not as_json:
        click.echo(f"wrote {len(records)} run(s) to {out}")


class _ProgressBar:
    """A click progress bar with an ETA on stderr, made on the first report of a non-empty sweep
    (``progress(done, total, stem)``); none when progress is not logged (``-q``) or stderr is not
    a terminal (then the sweep's progress lines stand in: :attr:`log_every`)."""

    def __init__(self) -> None:
        self.bar: Any = None
        self.tty = sys.stderr.isatty()

    @property
    def log_every(self) -> float | None:
        """The sweep's ``log_every``: no progress lines under a bar."""
        return None if self.tty else PROGRESS_EVERY_S

    def __call__(self, done: int, total: int, stem: str) -> None:
        if total == 0 or not self.tty or not logging.getLogger("greedy_perspectives").isEnabledFor(logging.INFO):
            return
        if self.bar is None:
            self.bar = click.progressbar(length=total, label=f"{total} runs", show_eta=True, show_pos=True,
                                         file=sys.stderr, item_show_func=lambda s: s or "")
            self.bar.__enter__()
        if done:
            self.bar.update(1, stem)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
            self.bar = None


def _with_bar(run: Callable[[_ProgressBar], Any]) -> Any:
    bar = _ProgressBar()
    try:
        return run(bar)
    finally:
        bar.close()


def _print_sweep(report: SweepReport, out: str) -> None:
    click.echo(f"{len(report.done)} runs done, {len(report.skipped)} already done (skipped), "
               f"{len(report.failed)} failed, in {report.seconds:.1f} s; summary: {os.path.join(out, 'summary.csv')}")
    for stem, error in report.failed:
        log.error("FAILED %s: %s", stem, error)


_SWEEP_OPTIONS = [
    click.option("--out", default="results", show_default=True, type=click.Path(file_okay=False),
                 help="Output folder (runs/, summary.csv, ...)."),
    click.option("--workers", type=click.IntRange(min=1), default=None, help="Worker processes (default: all cores)."),
    click.option("--force", is_flag=True, help="Recompute runs that are already done."),
    click.option("--executor", type=click.Choice(list(EXECUTORS)), default="local", show_default=True,
                 help="local worker processes, or Ray actors (pip install 'greedy-perspectives[ray]')."),
    click.option("--address", default=None, help="Ray cluster address (with --executor ray; default: a local Ray)."),
]


def _check_address(executor: str, address: str | None) -> None:
    if address is not None and executor != "ray":
        raise click.UsageError("--address is the Ray cluster's: give it with --executor ray")


def _sweep_options(f: Callable[..., Any]) -> Callable[..., Any]:
    for opt in reversed(_SWEEP_OPTIONS):
        f = opt(f)
    return f


@click.command("sweep")
@click.argument("scenarios", nargs=-1, required=True)
@click.option("--planner", "planners", multiple=True, default=("sequential",), show_default=True,
              type=click.Choice(list(PLANNERS)), help="Repeat for several.")
@click.option("--start", "starts", default="all", show_default=True, help="K, K-L, K,L,... or all.")
@click.option("--compat", "compats", multiple=True, default=("paper",), show_default=True,
              type=click.Choice(list(COMPAT_MODES)), help="Repeat for several.")
@_sweep_options
@input_errors(starts="--start", scenarios="SCENARIOS", out="--out")
def sweep_cmd(scenarios: tuple[str, ...], planners: tuple[str, ...], starts: str, compats: tuple[str, ...],
              out: str, workers: int | None, force: bool, executor: str, address: str | None) -> None:
    """Run planners x SCENARIOS x start configurations in parallel; resumable (finished runs are skipped)."""
    _check_address(executor, address)
    o = options()
    report = _with_bar(lambda bar: sweep_scenarios(
        scenarios, planners, starts, compats, out=out, workers=workers, force=force, executor=executor,
        address=address, backend=o.gl, cache_dir=o.cache_dir, progress=bar, log_every=bar.log_every))
    _print_sweep(report, out)
    if not report.ok:
        sys.exit(1)


@click.command("reproduce")
@click.option("--only", multiple=True, metavar="NAMES",
              help="Scenarios, comma-separated or repeated, any case: --only split,merge or --only split "
                   "--only merge (default: all five).")
@click.option("--starts", "starts", default="all", show_default=True,
              help="Start configurations: K, K-L, K,L,... or all.")
@click.option("--no-scaling", is_flag=True, help="Skip the scaling experiment (Large with 1..18 robots).")
@click.option("--no-figures", is_flag=True, help="Tables and report only.")
@click.option("--no-altitude", is_flag=True, help="Skip the altitude study (sequential with altitudes 3/5/7 m "
                                                  "against fixed 5 m on the same starts, into OUT/altitude; "
                                                  "alone: study altitude).")
@click.option("--no-limits", is_flag=True, help="Skip the 'under equal limits' runs (feasible formation, fast motion).")
@click.option("--no-exact", is_flag=True, help="Skip the exact-optimum study (100 small instances).")
@click.option("--no-receding", is_flag=True, help="Skip the receding-horizon study (replanning on predicted "
              "motion against the offline plan, into OUT/receding; alone: study receding).")
@click.option("--scenario", "user_dirs", multiple=True, type=click.Path(file_okay=False),
              help="Run the experiment set on this scenario folder instead (repeatable; docs/worlds.md).")
@_sweep_options
@input_errors(only="--only", starts="--start", out="--out")
def reproduce_cmd(only: tuple[str, ...], starts: str, no_scaling: bool, no_figures: bool, no_altitude: bool,
                  no_limits: bool, no_exact: bool, no_receding: bool, user_dirs: tuple[str, ...], out: str,
                  workers: int | None, force: bool, executor: str, address: str | None) -> None:
    """Rerun the paper's experiments and write REPORT.md, tables/ and figures/ under --out."""
    _check_address(executor, address)
    if only and user_dirs:
        raise click.UsageError("give --only (paper scenarios) or --scenario (your folders), not both")
    started = time.perf_counter()
    o = options()
    bar = _ProgressBar()

    def swept(report: SweepReport) -> None:
        bar.close()
        _print_sweep(report, out)

    common: dict[str, Any] = dict(scaling=not no_scaling, figures=not no_figures, out=out, workers=workers, force=force,
                                  executor=executor, address=address, backend=o.gl, cache_dir=o.cache_dir,
                                  progress=bar, on_swept=swept)
    try:
        if user_dirs:
            report, path = reproduce_scenarios(user_dirs, starts, **common)
        else:
            names = [n for part in only for n in part.split(",")] if only else None
            report, path = reproduce(names, starts, log_every=bar.log_every, started=started,
                                     altitude=not no_altitude, limits=not no_limits, exact=not no_exact,
                                     receding=not no_receding, **common)
    finally:
        bar.close()
    click.echo(f"report: {path}")
    if not report.ok:
        sys.exit(1)
