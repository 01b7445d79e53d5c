"""What the service reads and what it refuses: the pydantic request models and the error types.

The models validate types (strict JSON integers and finite numbers, exactly one of each pair of
alternatives, no unknown keys) and give the OpenAPI schema; ranges against a scenario are checked
afterwards with numpy (:mod:`.parts`). Every refusal is an :class:`ErrorBody`
``{"status", "field", "message"}``, raised inside the service as :class:`RequestError`.
Row forms: a JSON array of rows, or a binary array object (:class:`BinaryStates`,
:class:`BinaryPoses`, the base64 form of :mod:`greedy_perspectives.wire`).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, model_validator

from ..scenario.model import DEFAULT_FAR, DEFAULT_NEAR, DEFAULT_RENDER_SCALE, Camera
from .limits import MAX_BODY_BYTES, MAX_PRIOR_ROWS, MAX_QUERIES, MAX_RENDER_SIDE

__all__ = ["CameraSpec", "ViewGroup", "StateQuery", "PoseQuery", "Query", "DensitiesRequest", "ViewRewardRequest",
           "ImageRequest", "ErrorBody", "BinaryStates", "BinaryPoses", "RequestError", "ServiceBusy", "Seen"]

#: A JSON integer (no 3.0, no "3", no true) that fits in 32 bits, so numpy never overflows.
Int = Annotated[int, Field(strict=True, ge=-(2 ** 31), le=2 ** 31 - 1)]
#: A finite JSON number: NaN, Infinity and 1e400 (which Python's json reads as inf) are rejected.
Num = Annotated[float, Field(strict=True, allow_inf_nan=False)]
StateRow = tuple[Int, Int, Int, Int]  # x, y, heading, t
PoseRow = tuple[Num, Num, Num, Num, Int]  # x, y, z, yaw, t
#: union tags, dropped from error locations
_TAGS = {"robot-index", "inline-camera", "state-query", "pose-query", "row-array", "binary-array"}
#: Rows in a binary array: the row count (413 past MAX_QUERIES, checked with the other counts).
Count = Annotated[int, Field(strict=True, ge=0, le=2 ** 31 - 1)]
#: Base64 text of a binary array (standard alphabet, padded); the body limit bounds it too.
B64 = Annotated[str, Field(max_length=MAX_BODY_BYTES)]


class BinaryStates(BaseModel):
    """Discrete states as one array: ``base64`` of little-endian int32 rows x, y, heading, t
    (``shape`` ``[n, 4]``, row-major): the fast form, validated with numpy instead of per entry."""

    model_config = ConfigDict(extra="forbid")
    dtype: Literal["int32"]
    shape: tuple[Count, Literal[4]]
    base64: B64


class BinaryPoses(BaseModel):
    """Continuous poses as one array: ``base64`` of little-endian float64 rows x, y, z, yaw, t
    (``shape`` ``[n, 5]``, row-major; t an integer value): the fast form."""

    model_config = ConfigDict(extra="forbid")
    dtype: Literal["float64"]
    shape: tuple[Count, Literal[5]]
    base64: B64


def _rows_tag(v: Any) -> str:
    return "binary-array" if isinstance(v, (dict, BinaryStates, BinaryPoses)) else "row-array"


#: ``states``: a JSON array of rows or a binary array object.
StateRows = Annotated[Annotated[list[StateRow], Field(max_length=MAX_QUERIES), Tag("row-array")]
                      | Annotated[BinaryStates, Tag("binary-array")], Discriminator(_rows_tag)]
#: ``poses``: a JSON array of rows or a binary array object.
PoseRows = Annotated[Annotated[list[PoseRow], Field(max_length=MAX_QUERIES), Tag("row-array")]
                     | Annotated[BinaryPoses, Tag("binary-array")], Discriminator(_rows_tag)]


class CameraSpec(BaseModel):
    """A camera given inline (any pinhole camera, not only a robot's); fields as in the scenario format."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    focal: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1e6)]  # px
    width: Annotated[int, Field(strict=True, ge=1, le=100_000)]  # px, full resolution
    height: Annotated[int, Field(strict=True, ge=1, le=100_000)]  # px, full resolution
    tilt: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-2 * math.pi, le=2 * math.pi)]
    render_scale: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] = DEFAULT_RENDER_SCALE
    near: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1e4)] = DEFAULT_NEAR  # m
    far: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1e6)] = DEFAULT_FAR  # m

    @model_validator(mode="after")
    def _check(self) -> CameraSpec:
        if not self.far > self.near:
            raise ValueError(f"far ({self.far:g}) must be greater than near ({self.near:g})")
        w, h = self.to_camera().render_size
        if max(w, h) > MAX_RENDER_SIDE:
            raise ValueError(f"width/height x render_scale renders {w} x {h} px; at most {MAX_RENDER_SIDE} "
                             f"px a side")
        return self

    def to_camera(self) -> Camera:
        return Camera(focal=float(self.focal), width=int(self.width), height=int(self.height),
                      tilt=float(self.tilt), render_scale=float(self.render_scale), near=float(self.near),
                      far=float(self.far))


def _camera_tag(v: Any) -> str:
    return "inline-camera" if isinstance(v, (dict, CameraSpec)) else "robot-index"


#: A robot index (its camera) or an inline camera.
CameraRef = Annotated[Annotated[Int, Tag("robot-index")] | Annotated[CameraSpec, Tag("inline-camera")],
                      Discriminator(_camera_tag)]


class Seen(BaseModel):
    """Who looks: exactly one of ``robot`` (an index) or ``camera`` (an index or an inline camera)."""

    model_config = ConfigDict(extra="forbid")
    robot: Int | None = None
    camera: CameraRef | None = None

    def _check_seen(self) -> None:
        if (self.robot is None) == (self.camera is None):
            raise ValueError("give exactly one of 'robot' or 'camera'")


class ViewGroup(Seen):
    """Views of one camera: discrete ``states`` rows ``[x, y, heading, t]`` or continuous ``poses``
    rows ``[x, y, z, yaw, t]`` (exactly one of them), each a JSON array of rows or a binary array
    object (:class:`BinaryStates`, :class:`BinaryPoses`). Rows of any time steps may be mixed."""

    states: StateRows | None = None
    poses: PoseRows | None = None
    #: ``(n_actors, 3)`` x, y, theta (m, m, rad): draw the actors here for every row of the group
    #: instead of at the rows' steps of their trajectories (checked in parts.py: 422 naming the entry)
    actors: list[list[float]] | None = Field(default=None, max_length=1024)

    @model_validator(mode="after")
    def _check(self) -> ViewGroup:
        self._check_seen()
        if (self.states is None) == (self.poses is None):
            raise ValueError("give exactly one of 'states' or 'poses'")
        return self

    @property
    def rows(self) -> Any:
        return self.states if self.states is not None else self.poses

    @property
    def kind(self) -> str:
        return "states" if self.states is not None else "poses"

    @property
    def n(self) -> int:
        rows = self.rows
        if isinstance(rows, (BinaryStates, BinaryPoses)):
            return rows.shape[0]
        return len(rows or ())


class StateQuery(Seen):
    """One discrete state seen by a robot: ``{"robot": 0, "x": 3, "y": 4, "heading": 2, "t": 0}``."""

    x: Int
    y: Int
    heading: Int
    t: Int

    @model_validator(mode="after")
    def _check(self) -> StateQuery:
        self._check_seen()
        return self


class PoseQuery(Seen):
    """One continuous pose: ``{"camera": 1, "x": 3.5, "y": 4.5, "z": 5, "yaw": 0.7, "t": 0}``."""

    x: Num
    y: Num
    z: Num
    yaw: Num
    t: Int

    @model_validator(mode="after")
    def _check(self) -> PoseQuery:
        self._check_seen()
        return self


def _query_tag(v: Any) -> str:
    if isinstance(v, StateQuery) or (isinstance(v, dict) and "heading" in v):
        return "state-query"
    return "pose-query"


Query = Annotated[Annotated[StateQuery, Tag("state-query")] | Annotated[PoseQuery, Tag("pose-query")],
                  Discriminator(_query_tag)]
Format = Literal["json", "base64"]
DensityFormat = Literal["json", "base64", "binary"]


class DensitiesRequest(BaseModel):
    """A batch of density queries: ``views`` (groups of rows, the fast form) and/or ``queries``
    (one object per view). ``format``: ``json`` nested arrays, ``base64`` little-endian float32 in
    the JSON answer, or ``binary``: the answer is the raw little-endian float32 rows themselves
    (``application/octet-stream``, every group's rows then the queries'; sizes in headers)."""

    model_config = ConfigDict(extra="forbid")
    views: list[ViewGroup] = Field(default_factory=list, max_length=MAX_QUERIES)
    queries: list[Query] = Field(default_factory=list, max_length=MAX_QUERIES)
    format: DensityFormat = "json"


class ViewRewardRequest(BaseModel):
    """A set of views (several robots at one step, or whole trajectories) and an optional prior
    coverage ``(horizon, n_faces)`` px/m^2 (e.g. what the robots planned before collect)."""

    model_config = ConfigDict(extra="forbid")
    views: list[ViewGroup] = Field(default_factory=list, max_length=MAX_QUERIES)
    prior: list[list[Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, le=1e30)]]] | None = (
        Field(default=None, max_length=MAX_PRIOR_ROWS))
    format: Format = "json"


class ImageRequest(Seen):
    """A first-person colour view: a discrete ``state`` ``[x, y, heading]`` or a ``pose``
    ``[x, y, z, yaw]`` at step ``t``, at ``scale`` times the camera's render size."""

    state: tuple[Int, Int, Int] | None = None
    pose: tuple[Num, Num, Num, Num] | None = None
    t: Int
    scale: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=16)] = 1.0

    @model_validator(mode="after")
    def _check(self) -> ImageRequest:
        self._check_seen()
        if (self.state is None) == (self.pose is None):
            raise ValueError("give exactly one of 'state' or 'pose'")
        return self


class ErrorBody(BaseModel):
    """Every error: the HTTP status, the field at fault (a path like ``views[0].poses[3][1]``,
    ``body`` or ``scenario``) and a one-line message that starts with that field."""

    status: int
    field: str
    message: str




class RequestError(Exception):
    """A request the service refuses: becomes ``ErrorBody`` with ``status``; ``message`` starts
    with ``field``."""

    def __init__(self, status: int, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.status, self.field, self.message = status, field, f"{field}: {message}"


class ServiceBusy(RequestError):
    """The worker's queue is full or the service is stopping: 503, try again."""

    def __init__(self, message: str):
        super().__init__(503, "service", message)
