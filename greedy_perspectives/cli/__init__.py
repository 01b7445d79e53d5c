"""The ``greedy-perspectives`` command line (:mod:`.main`), one module per group of commands:

- :mod:`.common`: global options, error mapping, logging;
- :mod:`.scenario`: ``scenario show|validate``, with ``new|generate`` from :mod:`.worlds`;
- :mod:`.view`: ``doctor``, ``render``;
- :mod:`.runs`: ``plan``, ``sweep``, ``reproduce``;
- :mod:`.serve`: ``serve``;
- :mod:`.viewer`: ``view``;
- :mod:`.bench`: ``bench render|plan|service|replan|all``;
- :mod:`.study`: ``study exact`` (the exact optimum against the greedy planners).
"""

from __future__ import annotations

from ..runs.inputs import parse_starts
from .main import cli, main
from .runs import PLAN_HEAD as _PLAN_HEAD
from .runs import plan_row as _plan_row
from .scenario import describe, text_map
from .view import parse_numbers as _parse_numbers

__all__ = ["cli", "main", "describe", "text_map", "parse_starts", "_PLAN_HEAD", "_plan_row", "_parse_numbers"]
