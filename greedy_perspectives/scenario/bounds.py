"""The one home of the state and pose bounds: what every oracle query, service request and
planner input is checked against.

Bounds: :func:`check_states` takes ``(n, 4)`` integer rows ``x, y, heading, t`` in
``0..nx-1, 0..ny-1, 0..K-1, 0..horizon-1``; :func:`check_poses` takes ``(n, 4)`` rows ``x, y, z,
yaw`` at a step ``t`` or ``(n, 5)`` rows ``x, y, z, yaw, t``: finite, ``t`` an integer in
``0..horizon-1`` and, with ``box=True``, ``0 <= x <= nx g``, ``0 <= y <= ny g``,
``0 <= z <= MAX_ALTITUDE``, ``|yaw| <= MAX_ABS_YAW``. Tie-break: a non-finite value is the first in
row-major order; an out-of-bounds one is the first row of the first column (in column order)
holding one. The error, a :class:`BoundsError` (``ValueError``), carries ``row``, ``column`` and
``detail`` so a caller names the place in its own terms (the service: ``views[0].states[3][1]``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .model import MAX_ABS_YAW, MAX_ALTITUDE, POSE_COLUMNS, Scenario

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["ACTOR_COLUMNS", "Bound", "BoundsError", "check_actor_poses", "check_actor_rows", "check_pose_array",
           "check_poses", "check_states", "check_time_step", "pose_bounds", "state_bounds"]



@dataclass(frozen=True)
class Bound:
    """The closed range ``lo..hi`` of one column; ``reason`` names what a value outside it means.

    State bounds are ``int`` (shown as ``0..29``), pose bounds ``float`` (shown with ``:g``);
    ``integer`` says the column's values are shown as integers.
    """

    name: str
    lo: int | float
    hi: int | float
    reason: str
    integer: bool

    @property
    def range_text(self) -> str:
        """``"0..29"`` (states, ``str``) or ``"-100..100"`` (poses, ``:g``)."""
        return "..".join(str(v) if isinstance(v, int) else f"{v:g}" for v in (self.lo, self.hi))

    def shown(self, value: Any) -> str:
        """``value`` as the messages show it: an integer, or ``:g``."""
        return str(int(value)) if self.integer else f"{value:g}"


class BoundsError(ValueError):
    """A state or pose value outside its bounds: row ``row`` (0-based), column ``column`` (0-based,
    named ``name``) of ``kind`` (``"states"`` or ``"poses"``). ``detail`` is the message without the
    place (``off the map: y must be in 0..29, got 30``); ``str()`` is ``states[row][column]: detail``."""

    def __init__(self, kind: str, row: int, column: int, name: str, value: Any, detail: str):
        super().__init__(f"{kind}[{row}][{column}]: {detail}")
        self.kind, self.row, self.column, self.name, self.value, self.detail = kind, row, column, name, value, detail


def state_bounds(scenario: Scenario) -> tuple[Bound, ...]:
    """The bounds of the columns ``x, y, heading, t`` of a discrete state."""
    nx, ny = scenario.world.shape
    return (Bound("x", 0, nx - 1, "off the map", True), Bound("y", 0, ny - 1, "off the map", True),
            Bound("heading", 0, scenario.motion.headings - 1, "not a heading", True),
            Bound("t", 0, scenario.horizon - 1, "time step out of range", True))


def pose_bounds(scenario: Scenario, box: bool = True, with_t: bool = True) -> tuple[Bound, ...]:
    """The bounds of the columns ``x, y, z, yaw`` (``box``) and ``t`` (``with_t``) of a pose."""
    nx, ny = scenario.world.shape
    g = scenario.world.grid_size
    out: list[Bound] = []
    if box:
        out += [Bound("x", 0.0, float(nx * g), "off the map", False),
                Bound("y", 0.0, float(ny * g), "off the map", False),
                Bound("z", 0.0, MAX_ALTITUDE, "altitude out of range", False),
                Bound("yaw", -MAX_ABS_YAW, MAX_ABS_YAW, "yaw out of range", False)]
    if with_t:
        out.append(Bound("t", 0.0, float(scenario.horizon - 1), "time step out of range", True))
    return tuple(out)


def _check_bounds(kind: str, rows: np.ndarray, bounds: tuple[Bound, ...], columns: tuple[int, ...]) -> None:
    """Raise :class:`BoundsError` for the first row of the first column (in order) outside its bound."""
    for bound, col in zip(bounds, columns):
        values = rows[:, col]
        bad = (values < bound.lo) | (values > bound.hi)
        if bad.any():
            i = int(np.argmax(bad))
            v = values[i]
            detail = f"{bound.reason}: {bound.name} must be in {bound.range_text}, got {bound.shown(v)}"
            raise BoundsError(kind, i, col, bound.name, v, detail)


def check_states(scenario: Scenario, states: ArrayLike) -> np.ndarray:
    """``states`` as an ``(n, 4)`` integer array ``x, y, heading, t`` (cells, heading steps, time
    steps), checked against :func:`state_bounds`; returned as given (``np.asarray``, dtype kept).

    Raises ``ValueError`` for a wrong shape or a non-integer dtype, :class:`BoundsError` for the
    first value out of bounds (first column in order, then first row).
    """
    arr = np.asarray(states)
    if arr.ndim != 2 or arr.shape[1] != 4 or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"states must be an (n, 4) integer array x, y, heading, t; got {arr.dtype} {arr.shape}")
    _check_bounds("states", arr, state_bounds(scenario), (0, 1, 2, 3))
    return arr


def check_time_step(t: Any, horizon: int) -> int:
    """``t`` as an ``int`` in ``0..horizon-1``; ``ValueError`` otherwise (a bool is not a time step)."""
    if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, np.integer)):
        raise ValueError(f"time step must be an integer, got {t!r}")
    if not 0 <= t < horizon:
        raise ValueError(f"time step {t} out of range 0..{horizon - 1}")
    return int(t)


def check_pose_array(poses: ArrayLike, columns: int = 4) -> np.ndarray:
    """``poses`` as a finite ``(n, columns) float64`` array (``x, y, z, yaw`` in m, m, m, rad, and a
    fifth column ``t`` when ``columns`` is 5). Raises ``ValueError`` for a wrong shape,
    :class:`BoundsError` for the first non-finite value (row-major) and, with a ``t`` column, for
    the first ``t`` that is not an integer."""
    arr = np.asarray(poses, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != columns:
        names = ", ".join(POSE_COLUMNS[:columns])
        raise ValueError(f"poses must be an (n, {columns}) array {names}; got shape {arr.shape}")
    _check_finite("poses", arr, POSE_COLUMNS)
    if columns == 5:
        t = arr[:, 4]
        frac = t != np.floor(t)
        if frac.any():
            i = int(np.argmax(frac))
            raise BoundsError("poses", i, 4, "t", t[i], f"t must be an integer, got {t[i]!r}")
    return arr


def _check_finite(kind: str, arr: np.ndarray, columns: tuple[str, ...]) -> None:
    """:class:`BoundsError` (``kind``) for the first non-finite value of ``arr (n, c)``, row-major."""
    bad = ~np.isfinite(arr)
    if bad.any():
        i, c = (int(v) for v in np.argwhere(bad)[0])
        name = columns[c]
        raise BoundsError(kind, i, c, name, arr[i, c], f"{name} must be a finite number, got {arr[i, c]!r}")


ACTOR_COLUMNS = ("x", "y", "theta")


def check_actor_poses(scenario: Scenario, actors: ArrayLike) -> np.ndarray:
    """Explicit poses of the scenario's actors for one step, as an ``(n_actors, 3) float64`` array
    ``x, y, theta`` (m, m, rad; the layout of ``Actor.trajectory`` rows), one row per actor in
    scenario order. Every value must be finite, ``0 <= x <= nx g``, ``0 <= y <= ny g`` and
    ``|theta| <= MAX_ABS_YAW``. Raises ``ValueError`` for a wrong shape, :class:`BoundsError`
    (kind ``"actors"``) for the first non-finite value (row-major), else the first row of the first
    column out of bounds."""
    arr = np.asarray(actors, dtype=np.float64)
    n = scenario.n_actors
    if arr.shape != (n, 3):
        raise ValueError(f"actors must be an ({n}, 3) array x, y, theta (one row per actor); got shape {arr.shape}")
    _check_actor_values(scenario, arr)
    return arr + 0.0  # -0.0 -> 0.0: equal poses have equal bytes (the oracle's memo key)


def _check_actor_values(scenario: Scenario, rows: np.ndarray) -> None:
    """The value checks of :func:`check_actor_poses` on actor poses ``rows (m, 3)``."""
    _check_finite("actors", rows, ACTOR_COLUMNS)
    nx, ny = scenario.world.shape
    g = scenario.world.grid_size
    bounds = (Bound("x", 0.0, float(nx * g), "off the map", False),
              Bound("y", 0.0, float(ny * g), "off the map", False),
              Bound("theta", -MAX_ABS_YAW, MAX_ABS_YAW, "heading out of range", False))
    _check_bounds("actors", rows, bounds, (0, 1, 2))


def check_actor_rows(scenario: Scenario, actors: ArrayLike, n: int) -> np.ndarray:
    """:func:`check_actor_poses` for a query of ``n`` rows: one ``(n_actors, 3)`` pose set for every
    row, or one set per row, ``(n, n_actors, 3) float64`` (checked in one pass, the first bad value
    as :func:`check_actor_poses` finds it over all rows' poses, reported as ``ValueError``
    ``actors of row i: actors[a][c]: ...``). ``ValueError`` for a wrong shape."""
    arr = np.asarray(actors, dtype=np.float64)
    if arr.ndim != 3:
        return check_actor_poses(scenario, arr)
    a = scenario.n_actors
    if arr.shape != (n, a, 3):
        raise ValueError(f"actors must be ({a}, 3) for every row or ({n}, {a}, 3), one pose set per row; "
                         f"got shape {arr.shape}")
    try:
        _check_actor_values(scenario, arr.reshape(-1, 3))
    except BoundsError as exc:
        row, actor = divmod(exc.row, a)
        raise ValueError(f"actors of row {row}: actors[{actor}][{exc.column}]: {exc.detail}") from exc
    return arr + 0.0  # -0.0 -> 0.0, as check_actor_poses


def check_poses(scenario: Scenario, poses: ArrayLike, t: int | None = None, *, box: bool = True) -> np.ndarray:
    """Continuous poses checked against ``scenario``, as a ``float64`` array.

    With ``t`` (a time step): ``poses`` is ``(n, 4)`` ``x, y, z, yaw`` (m, m, m, rad) and ``t`` must
    be an integer in ``0..horizon-1`` (:func:`check_time_step`). Without: ``poses`` is ``(n, 5)``
    ``x, y, z, yaw, t`` with integral ``t``. Every value must be finite
    (:func:`check_pose_array`). ``box=True`` also requires :func:`pose_bounds`' box
    (``0 <= x <= nx g``, ``0 <= y <= ny g``, ``0 <= z <= MAX_ALTITUDE``, ``|yaw| <= MAX_ABS_YAW``);
    ``box=False`` lets a camera stand anywhere (the oracle renders what it sees).
    """
    arr = check_pose_array(poses, 4 if t is not None else 5)
    if t is not None:
        check_time_step(t, scenario.horizon)
    bounds = pose_bounds(scenario, box=box, with_t=t is None)
    columns = ((0, 1, 2, 3) if box else ()) + ((4,) if t is None else ())
    _check_bounds("poses", arr, bounds, columns)
    return arr
