"""``study exact``: the optimality-gap study (:mod:`greedy_perspectives.runs.study_exact`).

Prints one progress line per instance (stderr, not with ``-q``), then the ratio table; writes
``study.json`` (every instance), ``table.md``, ``histogram.png`` and ``worst.png`` to ``--out``.

``study altitude``: the altitude study (:mod:`greedy_perspectives.runs.study_altitude`), the
section ``reproduce`` writes too; runs into ``OUT/altitude``, prints the section (Markdown).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from ..files import write_bytes_atomic
from ..runs.inputs import parse_starts
from ..runs.study_exact import exact_study
from ..scenario import PAPER_SCENARIOS
from .common import Group, input_errors, log, options

__all__ = ["study"]


@click.group(cls=Group)
def study() -> None:
    """Studies beyond the paper's experiments."""


def table_markdown(rows: list[dict[str, Any]]) -> str:
    """The ratio table: one row per comparison."""
    lines = ["| planner | vs | instances | mean | min | optimal |", "| --- | --- | ---: | ---: | ---: | ---: |"]
    lines += [f"| {r['planner']} | {r['reference']} | {r['instances']} | {r['mean']:.4f} | {r['min']:.4f} | "
              f"{100 * r['optimal']:.0f}% |" for r in rows]
    return "\n".join(lines) + "\n"


@study.command("exact")
@click.option("--instances", type=click.IntRange(min=1), default=100, show_default=True,
              help="Random small instances (8 x 8 map, 1-2 actors, 2 robots, horizon 4-6).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the instance generator.")
@click.option("--out", type=click.Path(file_okay=False), default="exact-study", show_default=True,
              help="Folder for study.json, table.md, histogram.png and worst.png.")
def exact_cmd(instances: int, seed: int, out: str) -> None:
    """Sequential, round robin and nocol against the exact joint optimum (planner: exact)."""
    from ..figures.study import ratio_histogram, worst_instance

    def progress(i: int, n: int, row: dict[str, Any]) -> None:
        o = row["objective"]
        log.info(f"instance {i + 1}/{n}: T={row['horizon']} actors={row['actors']} "
                 f"sequential/exact {o['sequential'] / o['exact']:.4f} joint states {row['joint_states']:,}")

    res = exact_study(instances, seed, progress)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    rows = res.summary()
    write_bytes_atomic(folder / "study.json", json.dumps({"seed": seed, "summary": rows,
                                                          "instances": res.instances}, indent=1).encode())
    text = table_markdown(rows)
    write_bytes_atomic(folder / "table.md", text.encode())
    ratio_histogram(res, folder / "histogram.png")
    if res.worst is not None:
        worst_instance(*res.worst, folder / "worst.png")
    click.echo(text, nl=False)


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
