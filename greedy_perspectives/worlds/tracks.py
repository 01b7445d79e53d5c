"""Actor trajectories from recorded tracks (a CSV or whitespace-separated text file).

Columns (names case-insensitive, from a header line): ``id``, time as ``t`` (s) or ``frame``
(with ``fps``), ``x``, ``y`` (m, in the map source's frame) and optionally ``theta`` (rad).
``columns`` maps these roles to other header names or to 0-based column numbers, for files
without a header such as the ETH/UCY ``obsmat.txt`` (``frame=0, id=1, x=2, y=4``). Fields are
split at commas when the first line has one, else at whitespace; a first line with a
non-numeric field is the header.

Resampling to the scenario clock: step ``k`` is time ``t0 + k time_step`` with ``t0`` the earliest
sample of the file (or ``t0``), for ``horizon`` steps (default: up to the last sample). ``x`` and
``y`` are interpolated linearly between an actor's samples and held at its first/last sample
outside them. ``theta``, when given, is unwrapped and interpolated the same way. Without it,
theta is the direction of motion ``atan2(dy, dx)`` of the step to the next pose; the last step and
steps that move less than 1 mm keep the theta of the step before, and leading still steps take the
first moving step's (0 when the actor never moves). Actors are taken in the order their ids first
appear in the file. Positions are shifted by the map's ``origin`` into the scenario frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ScenarioError

__all__ = ["Track", "read_tracks", "resample", "theta_from_motion", "ROLES"]

ROLES = ("id", "t", "frame", "x", "y", "theta")
_STILL = 1e-3  # m: a step shorter than this does not define a direction


@dataclass(frozen=True, eq=False)
class Track:
    """One actor's samples, sorted by time."""

    name: str
    t: np.ndarray  # (n,) float64 s, strictly increasing
    xy: np.ndarray  # (n, 2) float64 m, source frame
    theta: np.ndarray | None  # (n,) float64 rad, or None


def _split(line: str, comma: bool) -> list[str]:
    return [f.strip() for f in line.split(",")] if comma else line.split()


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _roles(header: list[str] | None, columns: dict[str, str], file: str, width: int) -> dict[str, int]:
    """Column index of each role found."""
    names = [h.lower() for h in header] if header else []
    out: dict[str, int] = {}
    for role in ROLES:
        want = columns.get(role, role if header else None)
        if want is None:
            continue
        if want.isdigit():
            out[role] = int(want)
            if out[role] >= width:
                raise ScenarioError(file, "", f"column {want} for '{role}' does not exist ({width} columns)")
        elif want.lower() in names:
            out[role] = names.index(want.lower())
        elif role in columns:
            raise ScenarioError(file, "", f"no column {want!r} for '{role}' (columns: {', '.join(header or [])})")
    for role in ("x", "y", "id"):
        if role not in out:
            shown = ", ".join(header) if header else f"{width} unnamed columns"
            raise ScenarioError(file, "", f"no '{role}' column (columns: {shown}); name one with --columns {role}=NAME")
    if "t" not in out and "frame" not in out:
        raise ScenarioError(file, "", "no 't' (seconds) or 'frame' column; name one with --columns t=NAME")
    return out


def read_tracks(path: str | Path, *, columns: dict[str, str] | None = None, fps: float | None = None) -> list[Track]:
    """The tracks in ``path``, one per actor id (see the module docstring)."""
    path = Path(path)
    file = str(path)
    columns = dict(columns or {})
    bad = sorted(set(columns) - set(ROLES))
    if bad:
        raise ScenarioError(file, "", f"unknown column role {bad[0]!r} in --columns; roles are {', '.join(ROLES)}")
    try:
        lines = [(n, ln) for n, ln in enumerate(path.read_text().splitlines(), 1)
                 if ln.strip() and not ln.startswith("#")]
    except FileNotFoundError:
        raise ScenarioError(file, "", "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(file, "", f"cannot read the file ({exc})") from None
    if not lines:
        raise ScenarioError(file, "", "the file holds no tracks")
    comma = "," in lines[0][1]
    first = _split(lines[0][1], comma)
    header = first if not all(_is_number(f) for f in first) else None
    rows = lines[1:] if header else lines
    roles = _roles(header, columns, file, len(first))
    use_frame = "t" not in roles
    if use_frame and not (fps and fps > 0):
        raise ScenarioError(file, "", "times are frame numbers: give --fps (frames per second, > 0)")
    ids, vals = [], []
    for lineno, line in rows:
        f = _split(line, comma)
        try:
            ids.append(f[roles["id"]])
            vals.append([float(f[roles[r]]) if r in roles else math.nan
                         for r in ("frame" if use_frame else "t", "x", "y", "theta")])
        except (IndexError, ValueError):
            raise ScenarioError(file, f"line {lineno}", f"expected numbers in the columns {', '.join(roles)}, "
                                                        f"got {line.strip()!r}") from None
    v = np.array(vals, dtype=np.float64).reshape(-1, 4)
    if use_frame and fps:  # fps > 0 was checked above
        v[:, 0] /= fps
    if not np.isfinite(v[:, :3]).all() or ("theta" in roles and not np.isfinite(v[:, 3]).all()):
        raise ScenarioError(file, "", "times and positions must be finite numbers")
    return _group(ids, v, "theta" in roles, file)


def _group(ids: list[str], v: np.ndarray, has_theta: bool, file: str) -> list[Track]:
    order = list(dict.fromkeys(ids))
    pos = {name: k for k, name in enumerate(order)}
    idx = np.fromiter((pos[i] for i in ids), dtype=np.int64, count=len(ids))
    tracks = []
    for k, name in enumerate(order):
        rows = v[idx == k]
        rows = rows[np.argsort(rows[:, 0], kind="stable")]
        if len(rows) < 2:
            raise ScenarioError(file, "", f"actor {name!r}: {len(rows)} sample (at least 2 are needed to interpolate)")
        if (np.diff(rows[:, 0]) <= 0).any():
            t = rows[1:, 0][np.diff(rows[:, 0]) <= 0][0]
            raise ScenarioError(file, "", f"actor {name!r}: two samples at t = {t:g} s")
        tracks.append(Track(name, rows[:, 0], rows[:, 1:3], rows[:, 3] if has_theta else None))
    return tracks


def theta_from_motion(xy: np.ndarray) -> np.ndarray:
    """``(H,) float64`` rad: direction of motion of ``xy (H, 2)`` by the module docstring's rule."""
    d = np.diff(xy, axis=0)
    moving = np.hypot(d[:, 0], d[:, 1]) >= _STILL
    theta = np.zeros(len(xy))
    if not moving.any():
        return theta
    ang = np.arctan2(d[:, 1], d[:, 0])
    last = np.maximum.accumulate(np.where(moving, np.arange(len(d)), -1))  # latest moving step so far
    first = int(np.argmax(moving))
    theta[:-1] = ang[np.where(last >= 0, last, first)]
    theta[-1] = theta[-2] if len(xy) > 1 else 0.0
    return theta


def resample(tracks: list[Track], time_step: float, horizon: int | None = None, t0: float | None = None,
             origin: tuple[float, float] = (0.0, 0.0)) -> list[tuple[str, np.ndarray]]:
    """``[(name, (H, 3) float64 x, y, theta)]`` on the scenario clock (see the module docstring)."""
    start = min(float(tr.t[0]) for tr in tracks) if t0 is None else float(t0)
    if horizon is None:
        end = max(float(tr.t[-1]) for tr in tracks)
        horizon = int(math.floor((end - start) / time_step + 1e-9)) + 1
    times = start + time_step * np.arange(horizon)
    out = []
    for tr in tracks:
        x = np.interp(times, tr.t, tr.xy[:, 0]) - origin[0]
        y = np.interp(times, tr.t, tr.xy[:, 1]) - origin[1]
        xy = np.stack([x, y], axis=1)
        theta = np.interp(times, tr.t, np.unwrap(tr.theta)) if tr.theta is not None else theta_from_motion(xy)
        out.append((tr.name, np.concatenate([xy, theta[:, None]], axis=1)))
    return out
