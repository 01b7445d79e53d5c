"""The scenarios shipped with the package, and how a scenario argument names a file.

A scenario is given as a YAML file, a folder holding :data:`SCENARIO_FILE`, or the name of a
shipped scenario (a folder of ``greedy_perspectives.scenarios``). :func:`resolve` tries them in that
order; an unknown name is a :class:`~greedy_perspectives.errors.ScenarioError` with a did-you-mean
suggestion (else the list of shipped names).

:data:`PAPER_SCENARIOS` is the one list of the paper's five scenarios, in Table II's row order;
``paper.SCENARIOS`` is this tuple (other lists of the five should import it).
"""

from __future__ import annotations

import difflib
import os
from importlib import resources
from pathlib import Path

from ..errors import ScenarioError

__all__ = ["SCENARIO_FILE", "PAPER_SCENARIOS", "shipped_names", "resolve"]

#: File name looked for when a scenario is given as a directory.
SCENARIO_FILE = "scenario.yaml"

#: The paper's five scenarios, in Table II's row order.
PAPER_SCENARIOS: tuple[str, ...] = ("split", "large", "merge", "corridor", "forest")

_PACKAGE = "greedy_perspectives.scenarios"


def shipped_names() -> list[str]:
    """Names of the scenarios shipped with the package (the paper's five), sorted."""
    root = resources.files(_PACKAGE)
    return sorted(p.name for p in root.iterdir() if p.is_dir() and (p / SCENARIO_FILE).is_file())


def resolve(spec: str | os.PathLike) -> Path:
    """The scenario file for ``spec``: a YAML file, a directory holding ``scenario.yaml``, or a shipped name."""
    path = Path(spec)
    if path.is_dir():
        path = path / SCENARIO_FILE
    if path.is_file():
        return path
    text = str(spec)
    if os.sep not in text and not text.endswith((".yaml", ".yml")):
        root = resources.files(_PACKAGE)
        candidate = root / text / SCENARIO_FILE
        if candidate.is_file():
            return Path(str(candidate))
        names = shipped_names()
        close = difflib.get_close_matches(text, names, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else f"; shipped scenarios: {', '.join(names)}"
        raise ScenarioError(text, "", f"no such file or shipped scenario{hint}")
    raise ScenarioError(text, "", "file not found")
