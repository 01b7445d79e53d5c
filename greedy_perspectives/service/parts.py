"""Turning validated requests into *parts*: rows one oracle call can answer, checked against the scenario.

A request's views (``views`` groups and ``queries`` objects) get answer rows ``0..n-1`` in request
order: every group's rows one after another, then the query objects. :func:`group_parts` and
:func:`query_parts` split them into :class:`Part` s of one camera and kind (and one time step for
poses, since ``densities_at`` takes one ``t``), each remembering which answer rows it fills.

Ranges are checked here, vectorised, with the scenario's bounds (``scenario.bounds.check_states`` /
``check_poses``, their one home): states on the map, a valid heading and a step of the horizon;
poses finite, on the map's extent, ``0 <= z <= MAX_ALTITUDE``, ``|yaw| <= MAX_ABS_YAW`` and an
integral step of the horizon. The *first* bad entry (a non-finite value first, row-major; else
the lowest column, then the lowest row) is reported as a 422 naming it, e.g.
``views[0].states[3][1]``; :func:`check_counts`
refuses batches over :data:`~.limits.MAX_QUERIES` with 413. Pose rows of one step keep their
request order inside their part (a stable sort), so answers never depend on the grouping.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..scenario import Camera, Scenario, bounds
from ..scenario.model import POSE_COLUMNS, STATE_COLUMNS
from ..wire import WireError, decode_array
from .limits import MAX_QUERIES
from .schema import BinaryPoses, BinaryStates, CameraSpec, PoseQuery, RequestError, Seen, StateQuery, ViewGroup

__all__ = ["Part", "covers", "resolve_camera", "check_states", "check_poses", "check_actors", "pose_parts",
           "decode_rows", "group_arrays", "check_counts", "group_parts", "query_parts"]

#: ``field_of(row, column)``: the request path of an entry, for error messages.
FieldOf = Callable[[int, int], str]


@dataclass(frozen=True, eq=False)
class Part:
    """Rows of one job that one oracle call can answer: one camera and kind, one ``t`` for poses
    (``-1`` for states, which the oracle takes at mixed steps). ``index``: rows of the job's answer."""

    kind: Literal["states", "poses"]
    camera: Camera
    t: int
    rows: np.ndarray  # states (n, 4) int64 x, y, heading, t; poses (n, 4) float64 x, y, z, yaw
    index: np.ndarray  # (n,) int64
    actors: np.ndarray | None = None  # (n_actors, 3) float64 x, y, theta drawn instead of the step's
    inside: str = "blind"  # what a camera inside an obstacle sees (the oracle's ``inside``; the viewer's runs)

    @property
    def key(self) -> tuple[str, Camera, int, bytes | None, str]:
        """What parts must share to be merged into one oracle call: ``(kind, camera, t, actor
        pose bytes or None, inside)``."""
        return (self.kind, self.camera, self.t, None if self.actors is None else self.actors.tobytes(), self.inside)


def covers(part: Part, n: int) -> bool:
    """Whether ``part`` holds rows ``0..n-1`` in order (its values are then the job's answer)."""
    idx = part.index
    return len(idx) == n and (n == 0 or (idx[0] == 0 and idx[-1] == n - 1 and bool((np.diff(idx) == 1).all())))


def resolve_camera(sc: Scenario, seen: Seen, where: str) -> Camera:
    """The camera ``seen`` names: a robot's (422 naming ``<where>.robot``/``.camera`` if there is
    no such robot) or its inline camera."""
    if seen.robot is not None:
        ref: Any = seen.robot
        name = f"{where}.robot" if where else "robot"
    else:
        ref = seen.camera
        name = f"{where}.camera" if where else "camera"
    if isinstance(ref, CameraSpec):
        return ref.to_camera()
    if not 0 <= ref < sc.n_robots:
        raise RequestError(422, name, f"unknown robot {ref}; {sc.name} has robots 0..{sc.n_robots - 1}")
    return sc.robots[ref].camera


def check_states(sc: Scenario, rows: np.ndarray, field_of: FieldOf) -> None:
    """Raise 422 naming the first entry of ``rows (n, 4)`` integer x, y, heading, t off the map,
    not a heading, or out of the horizon (the scenario's bounds, first column then first row)."""
    try:
        bounds.check_states(sc, rows)
    except bounds.BoundsError as exc:
        raise RequestError(422, field_of(exc.row, exc.column), exc.detail) from None


def check_poses(sc: Scenario, rows: np.ndarray, field_of: FieldOf) -> None:
    """Raise 422 naming the first entry of ``rows (n, 5)`` x, y, z, yaw, t (m, m, m, rad, step)
    that is not finite, whose t is not an integer, or that is outside the scenario's pose box."""
    try:
        bounds.check_poses(sc, rows)
    except bounds.BoundsError as exc:
        raise RequestError(422, field_of(exc.row, exc.column), exc.detail) from None


def check_actors(sc: Scenario, actors: Any, where: str) -> np.ndarray:
    """A group's ``actors`` as ``(n_actors, 3) float64`` (:func:`bounds.check_actor_poses`); 422
    naming ``<where>.actors`` for a wrong shape or ``<where>.actors[i][c]`` for a bad entry."""
    try:
        arr = np.array(actors, dtype=np.float64)
        return bounds.check_actor_poses(sc, arr)
    except bounds.BoundsError as exc:
        raise RequestError(422, f"{where}.actors[{exc.row}][{exc.column}]", exc.detail) from None
    except ValueError as exc:
        raise RequestError(422, f"{where}.actors", str(exc)) from None


def pose_parts(camera: Camera, rows: np.ndarray, index: np.ndarray,
               actors: np.ndarray | None = None) -> list[Part]:
    """Split pose rows ``(n, 5)`` into one part per time step, in increasing ``t`` (the oracle
    takes one ``t`` a call); rows of one step keep their order."""
    t = rows[:, 4].astype(np.int64)
    order = np.argsort(t, kind="stable")
    steps, starts = np.unique(t[order], return_index=True)
    bounds = list(starts[1:]) + [len(order)]
    return [Part("poses", camera, int(s), rows[order[a:b], :4], index[order[a:b]], actors)
            for s, a, b in zip(steps, starts, bounds)]


def decode_rows(enc: BinaryStates | BinaryPoses, where: str) -> np.ndarray:
    """The rows of a binary array, decoded: base64 alphabet and padding, and a byte length that
    matches ``shape`` and ``dtype`` (422 naming ``<where>.base64``). Values are checked by
    :func:`check_states` / :func:`check_poses` (finite, integral ``t``, in bounds)."""
    try:
        return decode_array({"dtype": enc.dtype, "shape": list(enc.shape), "base64": enc.base64}, validate=True)
    except WireError as exc:
        raise RequestError(422, f"{where}.{exc.key}", exc.message) from None


def group_arrays(group: ViewGroup, where: str = "views[0]") -> tuple[str, np.ndarray]:
    """``(kind, rows)``: states ``(n, 4)`` integers, poses ``(n, 5)`` float64, from either form."""
    kind, rows = group.kind, group.rows
    if isinstance(rows, (BinaryStates, BinaryPoses)):
        return kind, decode_rows(rows, f"{where}.{kind}")
    if kind == "states":
        return kind, np.array(rows, dtype=np.int64).reshape(-1, 4)
    return kind, np.array(rows, dtype=np.float64).reshape(-1, 5)


def check_counts(groups: Sequence[ViewGroup], extra: int = 0) -> list[int]:
    """Each group's row count; 413 for a binary group past the per-group limit (a JSON array is
    refused by its model) or for more than MAX_QUERIES views in all (``extra``: query objects)."""
    sizes = []
    for g, group in enumerate(groups):
        n = group.n
        if n > MAX_QUERIES:
            where = f"views[{g}].{group.kind}"
            raise RequestError(413, where, f"{n} rows, more than the limit of {MAX_QUERIES} entries per request")
        sizes.append(n)
    total = sum(sizes) + extra
    if total > MAX_QUERIES:
        raise RequestError(413, "views", f"{total} views in one request, the limit is {MAX_QUERIES}")
    return sizes


def group_parts(sc: Scenario, groups: Sequence[ViewGroup], offset: int = 0,
                name: str = "views") -> tuple[list[Part], list[np.ndarray]]:
    """Validate view groups against ``sc``; returns their parts (answer rows from ``offset`` on,
    groups one after another) and each group's rows (states ``(n, 4)``, poses ``(n, 5)``)."""
    parts: list[Part] = []
    arrays: list[np.ndarray] = []
    for g, group in enumerate(groups):
        where = f"{name}[{g}]"
        camera = resolve_camera(sc, group, where)
        kind, rows = group_arrays(group, where)
        arrays.append(rows)
        n = len(rows)
        index = np.arange(offset, offset + n, dtype=np.int64)
        offset += n
        if not n:
            continue
        actors = None if group.actors is None else check_actors(sc, group.actors, where)

        def field_of(i: int, c: int, where: str = where, kind: str = kind) -> str:
            return f"{where}.{kind}[{i}][{c}]"

        if kind == "states":
            check_states(sc, rows, field_of)
            parts.append(Part("states", camera, -1, rows, index, actors))
        else:
            check_poses(sc, rows, field_of)
            parts.extend(pose_parts(camera, rows, index, actors))
    return parts, arrays


def query_parts(sc: Scenario, queries: Sequence[StateQuery | PoseQuery], offset: int) -> list[Part]:
    """Validate query objects; one part per (camera, kind[, t]), answer rows from ``offset`` on."""
    cams: list[Camera] = []
    s_rows, s_idx, p_rows, p_idx = [], [], [], []
    for i, q in enumerate(queries):  # the object form has to be unpacked one object at a time
        cams.append(resolve_camera(sc, q, f"queries[{i}]"))
        if isinstance(q, StateQuery):
            s_rows.append((q.x, q.y, q.heading, q.t))
            s_idx.append(i)
        else:
            p_rows.append((q.x, q.y, q.z, q.yaw, q.t))
            p_idx.append(i)
    parts: list[Part] = []
    for kind, rows_l, idx_l, cols in (("states", s_rows, s_idx, STATE_COLUMNS), ("poses", p_rows, p_idx, POSE_COLUMNS)):
        if not rows_l:
            continue
        rows = np.array(rows_l, dtype=np.int64 if kind == "states" else np.float64)
        idx = np.array(idx_l, dtype=np.int64)

        def field_of(i: int, c: int, idx: np.ndarray = idx, cols: tuple[str, ...] = cols) -> str:
            return f"queries[{idx[i]}].{cols[c]}"

        (check_states if kind == "states" else check_poses)(sc, rows, field_of)
        by_cam: dict[Camera, list[int]] = {}
        for k, qi in enumerate(idx_l):
            by_cam.setdefault(cams[qi], []).append(k)
        for cam, ks in by_cam.items():
            sel = np.array(ks, dtype=np.int64)
            if kind == "states":
                parts.append(Part("states", cam, -1, rows[sel], idx[sel] + offset))
            else:
                parts.extend(pose_parts(cam, rows[sel], idx[sel] + offset))
    return parts
