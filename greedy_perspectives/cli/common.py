"""What every command of the CLI shares: the global options, error mapping and logging.

- :class:`Options`: the top-level ``--gl`` and ``--cache-dir``, read by the commands with
  :func:`options` and passed to the API as arguments (never through the environment);
- :class:`Group`: a click group that prints package errors, and files the OS refuses (an
  unwritable ``--out``, ``-o /proc/x.png``), as ``error: ...`` and exits 2;
- :func:`input_errors`: turns an API :class:`~greedy_perspectives.runs.InputError` into click's
  usage error for the option that names the argument (``Invalid value for --start: ...``);
- :func:`install_logging`: the ``greedy_perspectives`` logger writes ``%(message)s`` lines to
  stderr (through click, so test runners capture them) at INFO (progress) by default, DEBUG with
  ``-v``, WARNING with ``-q``; the previous logging state comes back when the command ends.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import click

from ..errors import GreedyPerspectivesError
from ..runs.inputs import InputError

__all__ = ["Options", "options", "Group", "input_errors", "install_logging", "log"]

#: The CLI's own logger (a child of the package logger that :func:`install_logging` configures).
log = logging.getLogger("greedy_perspectives.cli")
F = TypeVar("F", bound=Callable[..., Any])


@dataclass(frozen=True)
class Options:
    """The top-level options: GL backend (``None``: ``$GREEDY_PERSPECTIVES_GL`` or auto) and the
    oracle cache folder (``None``: ``$GREEDY_PERSPECTIVES_CACHE`` or ``~/.cache/greedy-perspectives``)."""

    gl: str | None = None
    cache_dir: str | None = None


def options() -> Options:
    """The :class:`Options` of the command being run (defaults outside the top-level group)."""
    ctx = click.get_current_context(silent=True)
    found = ctx.find_object(Options) if ctx is not None else None
    return found if found is not None else Options()


class Group(click.Group):
    """A click group that turns package errors into ``error: ...`` and exit code 2."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except GreedyPerspectivesError as exc:
            click.echo(f"error: {exc}", err=True)
            ctx.exit(2)
        except OSError as exc:  # a file or folder the OS refuses: bad input, not a bug
            where = f"{exc.filename}: " if exc.filename else ""
            click.echo(f"error: cannot write or read {where}{exc.strerror or exc}", err=True)
            ctx.exit(2)


def input_errors(**hints: str) -> Callable[[F], F]:
    """Decorate a command so that an :class:`InputError` about API parameter ``p`` becomes
    ``click.BadParameter`` for option ``hints[p]``, and any other one a ``click.UsageError``."""

    def wrap(f: F) -> F:
        @functools.wraps(f)
        def run(*args: Any, **kwargs: Any) -> Any:
            try:
                return f(*args, **kwargs)
            except InputError as exc:
                if exc.param in hints:
                    raise click.BadParameter(str(exc), param_hint=hints[exc.param]) from None
                raise click.UsageError(str(exc)) from None

        return run  # type: ignore[return-value]

    return wrap


class _EchoHandler(logging.Handler):
    """Writes each record as one line on the current stderr (``click.echo(err=True)``)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            click.echo(self.format(record), err=True)
        except Exception:  # pragma: no cover - logging must never raise
            self.handleError(record)


def install_logging(verbose: int = 0, quiet: int = 0) -> Callable[[], None]:
    """Route the package's log records to stderr at INFO, one level down per ``-v`` and up per
    ``-q`` (DEBUG..CRITICAL); returns the function that restores the previous state."""
    level = max(logging.DEBUG, min(logging.CRITICAL, logging.INFO + 10 * (quiet - verbose)))
    logger = logging.getLogger("greedy_perspectives")
    before = logger.level
    handler = _EchoHandler()
    handler.setFormatter(logging.Formatter("%(message)s"))
    logger.addHandler(handler)
    logger.setLevel(level)

    def restore() -> None:
        logger.removeHandler(handler)
        logger.setLevel(before)

    return restore
