"""The one interface every planner uses to see the world: :class:`DensityOracle`.

A density oracle answers, for camera views, the per-face pixel densities in px/m^2 of every actor
face (paper eq. pixels; REFERENCE.md "Rendering"): ``count(f) * count_scale / area(f)``, where
``count(f)`` is the number of pixels face ``f`` covers at render resolution and ``count_scale``
(``Camera.count_scale``) rescales them to the full sensor. Two implementations exist:

- :class:`greedy_perspectives.oracle.RewardOracle`: in process, rendering with EGL and caching
  in memory and on disk;
- :class:`greedy_perspectives.client.OracleClient`: the same answers from a ``serve`` process
  over HTTP.

Planners (:mod:`greedy_perspectives.planners`) use only the members below, so a plan computed
through either is the same bit for bit. Both implementations answer identical inputs with
identical float32 values; answers do not depend on the order or grouping of queries.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from ..scenario import Camera

__all__ = ["DensityOracle", "OracleCounters", "OracleStats", "INSIDE_MODES"]

#: What a camera inside an obstacle sees: ``blind`` (nothing: the physical answer, the default) or
#: ``near-clip`` (what a plain OpenGL render gives: the near plane cuts a window into the faces
#: around the camera; the authors' renderer, used by ``compat="authors-code"``).
INSIDE_MODES = ("blind", "near-clip")


class OracleCounters(Protocol):
    """What planners read of an oracle's counters: :class:`OracleStats` in process, the client's
    ``ClientStats`` over HTTP (which has no cache: ``hits`` stays 0)."""

    hits: int  # views answered from memory or disk
    misses: int  # views rendered (over HTTP: views the service answered)
    render_seconds: float  # s spent rendering (over HTTP: waiting for answers)


@dataclass
class OracleStats:
    """Counters of one oracle since it was made (planners read differences of them).

    ``hits``/``misses``: views answered from memory or disk / views that had to be rendered;
    ``disk_loaded``: entries read from disk chunks; ``render_calls``: renderer batches;
    ``render_seconds``: wall seconds spent rendering; ``corrupt_chunks``: paths of damaged cache
    files that were moved aside.
    """

    hits: int = 0
    misses: int = 0
    disk_loaded: int = 0
    render_calls: int = 0
    render_seconds: float = 0.0
    corrupt_chunks: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready counters (``corrupt_chunks`` as a count, seconds rounded to 1 us)."""
        return {"hits": self.hits, "misses": self.misses, "disk_loaded": self.disk_loaded,
                "render_calls": self.render_calls, "render_seconds": round(self.render_seconds, 6),
                "corrupt_chunks": len(self.corrupt_chunks)}


@runtime_checkable
class DensityOracle(Protocol):
    """Per-face pixel densities of a scenario's actors seen from camera views.

    Faces are numbered ``0..n_faces-1`` as in :class:`greedy_perspectives.geometry.SceneGeometry`
    (actor by actor, each actor's faces in mesh order).
    """

    @property
    def n_faces(self) -> int:
        """Number of actor faces (the width of every answer)."""
        ...

    @property
    def face_areas(self) -> np.ndarray:
        """``(n_faces,) float64`` area of each face in m^2."""
        ...

    @property
    def face_actor(self) -> np.ndarray:
        """``(n_faces,) int64`` index of the actor each face belongs to."""
        ...

    @property
    def stats(self) -> OracleCounters:
        """Counters; planners use ``hits``, ``misses`` and ``render_seconds``."""
        ...

    def densities(self, robot: int | Camera, states: ArrayLike, inside: str = "blind",
                  actors: ArrayLike | None = None, altitude: float | ArrayLike | None = None) -> np.ndarray:
        """``(n, n_faces) float32`` px/m^2 seen by ``robot``'s camera (a robot index or a
        :class:`~greedy_perspectives.scenario.Camera`) from discrete states ``states (n, 4)``
        integer ``x, y, heading, t`` (cell indices, heading index in ``0..K-1``, time step); the
        pose is the cell centre at ``altitude`` (m; ``None``: the flight altitude; an ``(n,)``
        array: one per row), the same answer as :meth:`densities_at` at that pose. ``inside``: one
        of :data:`INSIDE_MODES`.
        ``actors``: ``(n_actors, 3)`` ``x, y, theta`` (m, m, rad): draw the actors there for every
        row instead of at step ``t`` of their trajectories (a predicted step); or ``(n, n_actors,
        3)``, one pose set per row (a predicted window in one query). Raises
        ``ValueError`` for a bad shape, dtype, range, altitude or robot."""
        ...

    def densities_at(self, camera: int | Camera, poses: ArrayLike, t: int, inside: str = "blind",
                     actors: ArrayLike | None = None) -> np.ndarray:
        """``(n, n_faces) float32`` px/m^2 seen by ``camera`` (a robot index or a Camera) from
        continuous poses ``poses (n, 4)`` float ``x, y, z, yaw`` (m, m, m, rad) at time step
        ``t``. ``inside``: one of :data:`INSIDE_MODES`. ``actors``: as for :meth:`densities`.
        Raises ``ValueError`` for bad input."""
        ...
