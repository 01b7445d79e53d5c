"""Errors that reach users: each carries one line naming what was wrong and where."""

from __future__ import annotations


class GreedyPerspectivesError(Exception):
    """Base class of every error this package raises on purpose (the CLI prints it and exits 2)."""


class ScenarioError(GreedyPerspectivesError, ValueError):
    """A scenario file is invalid: names the file, the key path inside it and what was expected.

    ``str(err)`` is ``"<file>: <key path>: <message>"``, e.g.
    ``scenarios/split/scenario.yaml: actors[1].trajectory: 14 poses, horizon is 15``.
    """

    def __init__(self, file: str, key: str, message: str):
        self.file = str(file)
        self.key = key
        self.message = message
        where = f"{self.file}: {key}" if key else self.file
        super().__init__(f"{where}: {message}")


class GLUnavailableError(GreedyPerspectivesError, RuntimeError):
    """No OpenGL backend could be created; the message lists every attempt and the fix."""
