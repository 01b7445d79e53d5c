"""Writing a scenario folder atomically, validated by the loader before it appears.

:func:`write_scenario` writes ``map.npy``, ``starts.csv`` and ``scenario.yaml`` into a temporary
folder beside ``out_dir`` (``.<name>.<random>.part``), loads it with
:func:`greedy_perspectives.scenario.load`, checks that every start state has the drawn heading,
and only then renames it to ``out_dir``. On any error the temporary folder is removed and
``out_dir`` is untouched: a reader sees the whole scenario or nothing. An existing ``out_dir`` is
an error unless ``force``; then the old folder is moved aside, the new one renamed in, and the
old one deleted.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..files import write_text_atomic
from ..scenario import Scenario, load
from .grid import HeightGrid

__all__ = ["write_scenario", "check_out_dir"]


def check_out_dir(out_dir: str | os.PathLike, force: bool) -> Path:
    """``out_dir`` as a Path; raises :class:`ScenarioError` if it exists (and is not to be replaced)."""
    out = Path(out_dir)
    if out.exists() and not force:
        raise ScenarioError(str(out), "", "already exists (choose another folder or pass --force to replace it)")
    if out.exists() and not out.is_dir():
        raise ScenarioError(str(out), "", "exists and is not a folder")
    return out


def write_scenario(out_dir: str | os.PathLike, grid: HeightGrid, yaml_text: str, starts_csv: str,
                   headings: int, force: bool = False) -> Scenario:
    """Write and validate the scenario folder ``out_dir``; returns the loaded :class:`Scenario`."""
    out = check_out_dir(out_dir, force)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".part"))
    try:
        with open(tmp / "map.npy", "wb") as fh:
            np.save(fh, np.ascontiguousarray(grid.heights, dtype=np.float64))
        write_text_atomic(tmp / "starts.csv", starts_csv)
        write_text_atomic(tmp / "scenario.yaml", yaml_text)
        try:
            sc = load(tmp / "scenario.yaml")
        except ScenarioError as exc:  # a bug here, not bad input: say where the draft was
            raise ScenarioError(str(out), "", f"the written scenario does not load ({exc})") from None
        _check_headings(sc, headings, out)
        old = None
        if out.exists():
            old = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".old"))
            os.replace(out, old / "replaced")
        os.replace(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return load(out / "scenario.yaml")


def _check_headings(sc: Scenario, headings: int, out: Path) -> None:
    step = 2.0 * math.pi / headings
    for k in range(sc.n_starts):
        want = np.floor(sc.start_poses(k)[:, 3] / step + 1e-6).astype(np.int64) % headings
        if not np.array_equal(sc.start_states(k)[:, 2], want):
            raise ScenarioError(str(out), "", f"start configuration {k}: headings {sc.start_states(k)[:, 2]} "
                                              f"differ from the drawn {want} (a bug)")
