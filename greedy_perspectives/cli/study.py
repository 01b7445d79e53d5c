"""``study exact``, ``study limits`` and ``study altitude``: the studies beyond the paper's experiments.

``study exact`` (:mod:`greedy_perspectives.runs.study_exact`) prints one progress line per
instance (stderr, not with ``-q``), then the ratio table; writes ``study.json`` (every instance),
``table.md``, ``histogram.png`` and ``worst.png`` to ``--out``. ``study limits``
(:mod:`greedy_perspectives.runs.limits`) sweeps the "under equal limits" runs into ``--out/runs``
and writes ``--out/LIMITS.md``, the REPORT.md section alone.

``study receding``: the receding-horizon study (:mod:`greedy_perspectives.runs.study_receding`),
the section ``reproduce`` writes too; files into ``--out`` (``OUT/receding`` of a results folder
is where the report reads them), prints the fraction table.

``study altitude``: the altitude study (:mod:`greedy_perspectives.runs.study_altitude`), the
section ``reproduce`` writes too; runs into ``OUT/altitude``, prints the section (Markdown).
"""

from __future__ import annotations

import sys
from typing import Any

import click

from ..runs.api import limits_study_cli, receding_study_cli
from ..runs.inputs import parse_starts
from ..runs.study_exact import table_markdown, write_exact_study
from ..scenario import PAPER_SCENARIOS
from .common import Group, input_errors, log, options

__all__ = ["study"]


def _only_and_starts(f: Any) -> Any:
    """``--only NAMES`` (paper scenarios, comma-separated or repeated) and ``--starts``."""
    f = click.option("--starts", "starts", default="all", show_default=True,
                     help="Start configurations: K, K-L, K,L,... or all.")(f)
    return click.option("--only", multiple=True, metavar="NAMES", help="Paper scenarios, comma-separated or "
                        "repeated (default: all five).")(f)


def _names(only: tuple[str, ...]) -> list[str] | None:
    """``--only``'s names, split at commas; None for all."""
    return [n for part in only for n in part.split(",")] if only else None


@click.group(cls=Group)
def study() -> None:
    """Studies beyond the paper's experiments."""


@study.command("exact")
@click.option("--instances", type=click.IntRange(min=1), default=100, show_default=True,
              help="Random small instances (8 x 8 map, 1-2 actors, 2 robots, horizon 4-6).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the instance generator.")
@click.option("--out", type=click.Path(file_okay=False), default="exact-study", show_default=True,
              help="Folder for study.json, table.md, histogram.png and worst.png.")
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Worker processes (default: CPU count).")
def exact_cmd(instances: int, seed: int, out: str, workers: int | None) -> None:
    """Sequential, round robin and nocol against the exact joint optimum (planner: exact)."""

    def progress(i: int, n: int, row: dict[str, Any]) -> None:
        o = row["objective"]
        log.info(f"instance {i + 1}/{n}: T={row['horizon']} actors={row['actors']} "
                 f"sequential/exact {o['sequential'] / o['exact']:.4f} joint states {row['joint_states']:,}")

    res = write_exact_study(out, instances, seed, progress, force=True, workers=workers)
    click.echo(table_markdown(res["summary"]), nl=False)


@study.command("limits")
@_only_and_starts
@click.option("--out", type=click.Path(file_okay=False), default="results", show_default=True,
              help="Results folder: runs/ (shared with reproduce: runs already there are not rerun) and LIMITS.md.")
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Worker processes (default: CPU count).")
@input_errors(only="--only", starts="--starts", out="--out")
def limits_cmd(only: tuple[str, ...], starts: str, out: str, workers: int | None) -> None:
    """Who wins under equal limits: formation, feasible formation, sequential at paper and fast motion."""
    o = options()
    names = _names(only)
    report, path = limits_study_cli(out, names, starts, workers=workers, backend=o.gl, cache_dir=o.cache_dir)
    click.echo(f"limits: {path}")
    if not report.ok:
        for stem, err in report.failed:
            click.echo(f"failed: {stem}: {err}", err=True)
        sys.exit(1)


@study.command("altitude")
@click.option("--only", multiple=True, type=click.Choice(list(PAPER_SCENARIOS), case_sensitive=False),
              help="Scenarios (repeat; default: all five).")
@click.option("--starts", default="all", show_default=True, help="Start configurations: K, K-L, K,L,... or all.")
@click.option("--out", type=click.Path(file_okay=False), default="results", show_default=True,
              help="Results folder: runs go to OUT/altitude/runs (shared with reproduce --out OUT).")
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Worker processes (default: cores).")
@click.option("--fresh-cache", is_flag=True, help="Plan every run with an empty oracle cache (cold times).")
@click.option("--no-figures", is_flag=True, help="No figure.")
@click.option("--force", is_flag=True, help="Rerun runs that are already there.")
@input_errors(starts="--starts", out="--out")
def altitude_cmd(only: tuple[str, ...], starts: str, out: str, workers: int | None, fresh_cache: bool,
                 no_figures: bool, force: bool) -> None:
    """Sequential planning with altitudes 3/5/7 m against fixed 5 m (issue 16), 5 scenarios x 10 starts."""
    from ..report.altitude import altitude_study

    o = options()
    ks = None if starts.strip().lower() == "all" else parse_starts(starts, 10)
    report, path = altitude_study(out, [n.lower() for n in only] or None, ks, fresh_cache, not no_figures,
                                  workers=workers, force=force, backend=o.gl, cache_dir=o.cache_dir)
    click.echo(path.read_text(encoding="utf-8"), nl=False)
    for stem, err in report.failed:
        log.error(f"failed: {stem}: {err}")
    if report.failed:
        raise SystemExit(1)


@study.command("receding")
@_only_and_starts
@click.option("--out", type=click.Path(file_okay=False), default="results/receding", show_default=True,
              help="Folder for study.json, table.md, fraction.png and one JSON per scenario (REPORT.md reads "
                   "RESULTS/receding).")
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Processes, one scenario each (default 2).")
@click.option("--no-figures", is_flag=True, help="No figure.")
@input_errors(only="--only", starts="--starts", out="--out")
def receding_cmd(only: tuple[str, ...], starts: str, out: str, workers: int | None, no_figures: bool) -> None:
    """Receding-horizon replanning (scripted, constant-velocity, noisy; W = 2, 4, 8, H) against the offline plan."""
    o = options()
    names = _names(only)
    res = receding_study_cli(out, names, starts, workers=workers, backend=o.gl, cache_dir=o.cache_dir,
                             figures=not no_figures)
    from ..runs.study_receding import table_markdown

    click.echo(table_markdown(res["summary"]), nl=False)
