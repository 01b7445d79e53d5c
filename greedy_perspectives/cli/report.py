"""``report readme``: README.md's results block from a results folder (:mod:`greedy_perspectives.report.readme`).

``--write README`` puts ``RESULTS/README-block.md`` (written by ``reproduce``) between the
README's ``<!-- results:begin -->`` and ``<!-- results:end -->`` lines; ``--check README`` only
compares and exits 1 when the README's block differs (stale).
"""

from __future__ import annotations

import click

from ..report.readme import BLOCK_FILE, update_readme
from .common import Group

__all__ = ["report"]


@click.group(cls=Group)
def report() -> None:
    """What a results folder's report feeds: README.md's results block."""


@report.command("readme")
@click.argument("results", type=click.Path(file_okay=False))
@click.option("--write", "write_to", type=click.Path(dir_okay=False), default=None,
              help="README to rewrite with the results folder's block.")
@click.option("--check", "check", type=click.Path(dir_okay=False), default=None,
              help="README to compare with the results folder's block (exit 1 when it differs).")
def readme_cmd(results: str, write_to: str | None, check: str | None) -> None:
    """Put RESULTS/README-block.md into a README (--write), or check that it is there (--check)."""
    if (write_to is None) == (check is None):
        raise click.UsageError("give one of --write README or --check README")
    path = write_to if write_to is not None else check
    assert path is not None
    same = update_readme(results, path, write=write_to is not None)
    src = f"{results.rstrip('/')}/{BLOCK_FILE}"
    if same:
        click.echo(f"{path}: results block up to date with {src}")
    elif write_to is not None:
        click.echo(f"{path}: results block rewritten from {src}")
    else:
        click.echo(f"{path}: results block is stale (differs from {src}); run "
                   f"`greedy-perspectives report readme {results} --write {path}`", err=True)
        click.get_current_context().exit(1)
