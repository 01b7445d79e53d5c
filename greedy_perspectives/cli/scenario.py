"""The ``scenario`` group: ``show`` and ``validate`` read scenario files and print what they hold;
``new`` and ``generate`` (:mod:`.worlds`, docs/worlds.md) write scenario folders.

The text of ``show`` is :func:`greedy_perspectives.scenario.describe.describe`; ``validate``
prints ``ok: ...`` per valid file and ``error: ...`` per invalid one, and exits 2 if any is invalid;
for a valid file it also prints (stderr) one ``warning: ...`` line per actor overlapping an obstacle
cell (:func:`greedy_perspectives.scenario.checks.actor_overlaps`), which does not fail it.
"""

from __future__ import annotations

import json
import sys

import click

from .. import scenario as scenario_mod
from ..errors import GreedyPerspectivesError
from ..scenario.checks import actor_overlaps
from ..scenario.describe import describe, summary, text_map
from .common import Group
from .worlds import generate_cmd, new_cmd

__all__ = ["scenario", "describe", "text_map"]


@click.group(cls=Group)
def scenario() -> None:
    """Inspect and check scenario files (format: docs/scenarios.md)."""


scenario.add_command(new_cmd)  # new, generate: docs/worlds.md
scenario.add_command(generate_cmd)

@scenario.command("show")
@click.argument("path")
@click.option("--no-map", is_flag=True, help="Do not draw the text map.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object (no map).")
def scenario_show(path: str, no_map: bool, as_json: bool) -> None:
    """Print a readable summary of the scenario PATH (a file, a folder or a shipped name)."""
    sc = scenario_mod.load(path)
    click.echo(json.dumps(summary(sc), sort_keys=True) if as_json else describe(sc, draw_map=not no_map))


def _validated(sc: scenario_mod.Scenario) -> str:
    s = "s" if sc.n_starts != 1 else ""
    return (f"ok: {sc.path} ({sc.name}: {sc.n_robots} robots, {sc.n_actors} actors, "
            f"{sc.horizon} steps, {sc.n_starts} start configuration{s})")


@scenario.command("validate")
@click.argument("paths", nargs=-1, required=True)
def scenario_validate(paths: tuple[str, ...]) -> None:
    """Check every scenario in PATHS; exit code 2 if any is invalid."""
    failed = 0
    for p in paths:
        try:
            sc = scenario_mod.load(p)
        except GreedyPerspectivesError as exc:
            click.echo(f"error: {exc}", err=True)
            failed += 1
            continue
        click.echo(_validated(sc))
        for o in actor_overlaps(sc):
            click.echo(f"warning: {sc.path}: {o.message()}", err=True)
    if failed:
        sys.exit(2)
