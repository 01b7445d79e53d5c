"""The start-configuration CSV beside a scenario file, and the checks every start pose passes.

A starts CSV holds rows ``x,y,z,theta`` (m, m, m, rad); with ``N`` robots, configuration ``k`` is
data rows ``kN .. kN+N-1``. A header line ``x,y,z,theta`` is optional, blank lines are skipped and
stray spaces around numbers are tolerated (the shipped corridor file has ``9,8 ,5,1.5``). Every
problem is a :class:`~greedy_perspectives.errors.ScenarioError` naming the CSV and the line.

A start pose must lie on the map, at the flight altitude (with ``motion.altitudes``: at one of
them, which gives the robot's start level), outside the cells blocked at that altitude, and no two
robots of one configuration may start in the same cell (at any level); the first offending pose
(configuration by configuration, robot by robot) is reported.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from .model import World, level_of

_HEADER = ["x", "y", "z", "theta"]


def read_starts_csv(path: Path, n_robots: int) -> list[np.ndarray]:
    """Start configurations from a CSV of ``x,y,z,theta`` rows; configuration k is rows kN..kN+N-1.

    Returns one ``(n_robots, 4) float64`` array per configuration. A header line ``x,y,z,theta``
    is optional; blank lines are skipped and stray spaces around numbers are tolerated (the
    shipped corridor file has ``9,8 ,5,1.5``).
    """
    file = str(path)
    if not path.is_file():
        raise ScenarioError(file, "", "file not found")
    rows: list[list[float]] = []
    for lineno, fields in _csv_rows(path):
        cells = [c.strip() for c in fields]
        if not any(cells):
            continue
        if not rows and [c.lower() for c in cells] == _HEADER:
            continue
        rows.append(_row(fields, cells, file, f"line {lineno}"))
    if not rows:
        raise ScenarioError(file, "", "no start poses")
    if len(rows) % n_robots:
        raise ScenarioError(file, "", f"{len(rows)} rows is not a multiple of the {n_robots} robots "
                                      f"(configuration k is rows k*{n_robots} .. k*{n_robots}+{n_robots - 1})")
    arr = np.array(rows, dtype=np.float64)
    return [arr[k:k + n_robots] for k in range(0, len(rows), n_robots)]


def _csv_rows(path: Path) -> Iterator[tuple[int, list[str]]]:
    """``(line number, fields)`` of each CSV line; a file that is not UTF-8 or a field past the csv
    module's size limit is a :class:`ScenarioError` naming the line."""
    file = str(path)
    lineno = 0
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            for fields in reader:
                lineno = reader.line_num
                yield lineno, fields
    except UnicodeDecodeError as exc:
        raise ScenarioError(file, "", f"not UTF-8 text (byte 0x{exc.object[exc.start]:02x})") from None
    except csv.Error as exc:
        raise ScenarioError(file, f"line {lineno + 1}", f"unreadable CSV ({exc})") from None


def _row(fields: list[str], cells: list[str], file: str, where: str) -> list[float]:
    """One data row: four finite numbers."""
    if len(cells) != 4:
        raise ScenarioError(file, where, f"expected 4 comma-separated numbers x,y,z,theta, "
                                         f"got {len(cells)} fields: {','.join(fields)!r}")
    values = []
    for name, c in zip(_HEADER, cells):
        try:
            v = float(c)
        except ValueError:
            raise ScenarioError(file, where, f"{name}: expected a number, got {c!r}") from None
        if not math.isfinite(v):
            raise ScenarioError(file, where, f"{name}: must be finite, got {c}")
        values.append(v)
    return values


def _check_starts(configs: list[np.ndarray], world: World, file: str,
                  where: Callable[[int, int], str], altitudes: tuple[float, ...] = ()) -> None:
    """Raise for the first start pose off the map, off the flight altitude (or every one of
    ``altitudes``), in a cell blocked at its altitude or in another robot's cell; ``where(k, r)``
    names configuration ``k``'s robot ``r`` in the message."""
    if altitudes:
        _check_levels(configs, altitudes, file, where)
    nx, ny = world.shape
    g = world.grid_size
    for k, poses in enumerate(configs):
        seen: dict[tuple[int, int], int] = {}
        for r, (x, y, z, _theta) in enumerate(poses):
            i, j = world.cell_of(x, y)
            loc = where(k, r)
            if not (0 <= i < nx and 0 <= j < ny):
                raise ScenarioError(file, loc, f"start ({x:g}, {y:g}) is outside the map "
                                               f"(x in [0, {nx * g:g}), y in [0, {ny * g:g}))")
            alt = z if altitudes else world.flight_altitude
            if world.height_map[i, j] >= alt:
                what = "altitude" if altitudes else "flight altitude"
                raise ScenarioError(file, loc, f"start ({x:g}, {y:g}) is inside blocked cell [{i}, {j}] "
                                               f"(height {world.height_map[i, j]:g} >= {what} {alt:g})")
            if not altitudes and abs(z - world.flight_altitude) > 1e-9:
                raise ScenarioError(file, loc, f"start z = {z:g}, robots fly at the flight altitude "
                                               f"{world.flight_altitude:g}")
            if (i, j) in seen:
                raise ScenarioError(file, loc, f"robots {seen[(i, j)]} and {r} both start in cell [{i}, {j}]")
            seen[(i, j)] = r


def _check_levels(configs: list[np.ndarray], altitudes: tuple[float, ...], file: str,
                  where: Callable[[int, int], str]) -> None:
    """Raise for the first start pose whose z is none of ``altitudes`` (m)."""
    for k, poses in enumerate(configs):
        levels = level_of(poses[:, 2], altitudes)
        if (levels < 0).any():
            r = int(np.argmax(levels < 0))
            shown = ", ".join(f"{a:g}" for a in altitudes)
            raise ScenarioError(file, where(k, r), f"start z = {poses[r, 2]:g} is not one of motion.altitudes "
                                                   f"[{shown}] (the start's altitude gives its level)")


def _csv_line(path: Path, row: int) -> int:
    """1-based line number of data row ``row`` (0-based) in a starts CSV, for messages."""
    n = -1
    for lineno, fields in _csv_rows(path):
        cells = [c.strip() for c in fields]
        if not any(cells) or (n < 0 and [c.lower() for c in cells] == _HEADER):
            continue
        n += 1
        if n == row:
            return lineno
    return -1
