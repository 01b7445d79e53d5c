"""The ``scenario`` group: ``show`` and ``validate`` read scenario files and print what they hold;
``new`` and ``generate`` (:mod:`.worlds`, docs/worlds.md) write scenario folders.

The text of ``show`` is :func:`greedy_perspectives.scenario.describe.describe`; ``validate``
prints ``ok: ...`` per valid file and ``error: ...`` per invalid one, and exits 2 if any is invalid.
"""

from __future__ import annotations

import sys

import click

from .. import scenario as scenario_mod
from ..errors import GreedyPerspectivesError
from ..scenario.describe import describe, text_map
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
def scenario_show(path: str, no_map: bool) -> None:
    """Print a readable summary of the scenario PATH (a file, a folder or a shipped name)."""
    click.echo(describe(scenario_mod.load(path), draw_map=not no_map))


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
    if failed:
        sys.exit(2)
