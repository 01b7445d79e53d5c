"""The reward oracle over HTTP/JSON, for planners written in any language (docs/service.md).

``greedy-perspectives serve SCENARIO...`` runs :func:`serve`: a FastAPI app (OpenAPI schema at
``/openapi.json``, docs at ``/docs``) served by uvicorn, bound to 127.0.0.1 unless told otherwise.

Threading model (why: an OpenGL context may only be used from the thread that made it):

- the uvicorn event loop (main thread) parses and validates requests, turns each into a *job* of
  homogeneous *parts* (one camera, one kind, one time step for poses) and encodes the answers;
- one :class:`OracleWorker` thread owns every :class:`~greedy_perspectives.oracle.RewardOracle`
  (one per scenario, so one renderer and GL context each) and is the only thread that calls them.
  Jobs wait in a bounded queue; the worker takes every job that is waiting (up to
  :data:`COALESCE_QUERIES` rows), merges the parts that share a scenario, camera, kind and time
  step across jobs into one oracle call, and scatters the rows back. Concurrent clients therefore
  share one cache and one batch, and a bad request is rejected before it reaches the worker;
- on SIGTERM uvicorn stops accepting connections, waits for in-flight requests (whose jobs the
  worker still runs), then the app's lifespan stops the worker after it drained its queue.

Everything a client sends is validated here (types by the pydantic models, ranges against the
scenario with numpy), so an answer is either right or a 4xx naming the field; see
``ErrorBody`` for the error format and :data:`LIMITS` for the limits.
"""

from __future__ import annotations

import asyncio
import base64
import binascii
import collections
import concurrent.futures
import enum
import logging
import math
import signal
import socket
import threading
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal, Mapping, Sequence, Union

import numpy as np
import orjson
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationError, model_validator
from starlette.exceptions import HTTPException as StarletteHTTPException

from . import __version__
from .camera import state_poses
from .errors import GreedyPerspectivesError
from .oracle import RewardOracle
from .scenario import Camera, Scenario

__all__ = [
    "LIMITS", "OracleWorker", "ServiceBusy", "RequestError", "create_app", "serve", "describe_scenario",
    "CameraSpec", "ViewGroup", "StateQuery", "PoseQuery", "DensitiesRequest", "ViewRewardRequest",
    "ImageRequest", "ErrorBody",
]

log = logging.getLogger("greedy_perspectives.service")

# ----------------------------------------------------------------------------------------------
# Limits (documented in docs/service.md and served in every scenario description)
# ----------------------------------------------------------------------------------------------

MAX_QUERIES = 4096  # views (rows plus query objects) in one request; more: 413
MAX_BODY_BYTES = 4 * 1024 * 1024  # request body; more: 413
MAX_PENDING_QUERIES = 65536  # views queued for the worker over all requests; more: 503 (retry)
COALESCE_QUERIES = 16384  # views the worker takes into one batch
MAX_RENDER_SIDE = 2048  # px: rendered width or height of an inline camera or an image
MAX_ALTITUDE = 1000.0  # m: poses need 0 <= z <= this
MAX_ABS_YAW = 100.0  # rad: poses need |yaw| <= this
MAX_INLINE_CAMERAS = 8  # per scenario: memo tables of inline cameras kept in memory (LRU)
MAX_MEMO_POSES = 1_000_000  # per camera: continuous-pose answers kept in memory before it is cleared
GRACEFUL_SECONDS = 30  # SIGTERM: how long in-flight requests may take to finish

LIMITS = {
    "max_queries_per_request": MAX_QUERIES, "max_body_bytes": MAX_BODY_BYTES,
    "max_pending_queries": MAX_PENDING_QUERIES, "coalesce_queries": COALESCE_QUERIES,
    "max_render_side_px": MAX_RENDER_SIDE, "max_altitude_m": MAX_ALTITUDE, "max_abs_yaw_rad": MAX_ABS_YAW,
    "graceful_shutdown_s": GRACEFUL_SECONDS,
}

# ----------------------------------------------------------------------------------------------
# Request models (pydantic: they validate types and give the OpenAPI schema)
# ----------------------------------------------------------------------------------------------

#: A JSON integer (no 3.0, no "3", no true) that fits in 32 bits, so numpy never overflows.
Int = Annotated[int, Field(strict=True, ge=-(2 ** 31), le=2 ** 31 - 1)]
#: A finite JSON number: NaN, Infinity and 1e400 (which Python's json reads as inf) are rejected.
Num = Annotated[float, Field(strict=True, allow_inf_nan=False)]
StateRow = tuple[Int, Int, Int, Int]  # x, y, heading, t
PoseRow = tuple[Num, Num, Num, Num, Int]  # x, y, z, yaw, t
_STATE_COLS = ("x", "y", "heading", "t")
_POSE_COLS = ("x", "y", "z", "yaw", "t")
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
StateRows = Annotated[Union[Annotated[list[StateRow], Field(max_length=MAX_QUERIES), Tag("row-array")],
                            Annotated[BinaryStates, Tag("binary-array")]], Discriminator(_rows_tag)]
#: ``poses``: a JSON array of rows or a binary array object.
PoseRows = Annotated[Union[Annotated[list[PoseRow], Field(max_length=MAX_QUERIES), Tag("row-array")],
                           Annotated[BinaryPoses, Tag("binary-array")]], Discriminator(_rows_tag)]


class CameraSpec(BaseModel):
    """A camera given inline (any pinhole camera, not only a robot's); fields as in the scenario format."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    focal: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1e6)]  # px
    width: Annotated[int, Field(strict=True, ge=1, le=100_000)]  # px, full resolution
    height: Annotated[int, Field(strict=True, ge=1, le=100_000)]  # px, full resolution
    tilt: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-2 * math.pi, le=2 * math.pi)]
    render_scale: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] = 0.1
    near: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1e4)] = 0.1  # m
    far: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1e6)] = 1000.0  # m

    @model_validator(mode="after")
    def _check(self) -> "CameraSpec":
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
CameraRef = Annotated[Union[Annotated[Int, Tag("robot-index")], Annotated[CameraSpec, Tag("inline-camera")]],
                      Discriminator(_camera_tag)]


class _Seen(BaseModel):
    """Who looks: exactly one of ``robot`` (an index) or ``camera`` (an index or an inline camera)."""

    model_config = ConfigDict(extra="forbid")
    robot: Int | None = None
    camera: CameraRef | None = None

    def _check_seen(self) -> None:
        if (self.robot is None) == (self.camera is None):
            raise ValueError("give exactly one of 'robot' or 'camera'")


class ViewGroup(_Seen):
    """Views of one camera: discrete ``states`` rows ``[x, y, heading, t]`` or continuous ``poses``
    rows ``[x, y, z, yaw, t]`` (exactly one of them), each a JSON array of rows or a binary array
    object (:class:`BinaryStates`, :class:`BinaryPoses`). Rows of any time steps may be mixed."""

    states: StateRows | None = None
    poses: PoseRows | None = None

    @model_validator(mode="after")
    def _check(self) -> "ViewGroup":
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


class StateQuery(_Seen):
    """One discrete state seen by a robot: ``{"robot": 0, "x": 3, "y": 4, "heading": 2, "t": 0}``."""

    x: Int
    y: Int
    heading: Int
    t: Int

    @model_validator(mode="after")
    def _check(self) -> "StateQuery":
        self._check_seen()
        return self


class PoseQuery(_Seen):
    """One continuous pose: ``{"camera": 1, "x": 3.5, "y": 4.5, "z": 5, "yaw": 0.7, "t": 0}``."""

    x: Num
    y: Num
    z: Num
    yaw: Num
    t: Int

    @model_validator(mode="after")
    def _check(self) -> "PoseQuery":
        self._check_seen()
        return self


def _query_tag(v: Any) -> str:
    if isinstance(v, StateQuery) or (isinstance(v, dict) and "heading" in v):
        return "state-query"
    return "pose-query"


Query = Annotated[Union[Annotated[StateQuery, Tag("state-query")], Annotated[PoseQuery, Tag("pose-query")]],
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
        Field(default=None, max_length=100_000))
    format: Format = "json"


class ImageRequest(_Seen):
    """A first-person colour view: a discrete ``state`` ``[x, y, heading]`` or a ``pose``
    ``[x, y, z, yaw]`` at step ``t``, at ``scale`` times the camera's render size."""

    state: tuple[Int, Int, Int] | None = None
    pose: tuple[Num, Num, Num, Num] | None = None
    t: Int
    scale: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=16)] = 1.0

    @model_validator(mode="after")
    def _check(self) -> "ImageRequest":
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


# ----------------------------------------------------------------------------------------------
# Errors
# ----------------------------------------------------------------------------------------------


class RequestError(Exception):
    """A request the service refuses: becomes ``ErrorBody`` with ``status``."""

    def __init__(self, status: int, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.status, self.field, self.message = status, field, f"{field}: {message}"


class ServiceBusy(RequestError):
    """The worker's queue is full or the service is stopping: 503, try again."""

    def __init__(self, message: str):
        super().__init__(503, "service", message)


def _error_response(status: int, field: str, message: str, headers: dict | None = None) -> Response:
    return Response(orjson.dumps({"status": status, "field": field, "message": message}), status_code=status,
                    media_type="application/json", headers=headers)


def _loc_path(loc: Sequence[Any]) -> str:
    """``("body", "views", 0, "poses", 3, 1)`` -> ``views[0].poses[3][1]`` (union tags dropped)."""
    out = ""
    for part in loc:
        if part in _TAGS or (part == "body" and not out):
            continue
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "body"


def _validation_response(exc: RequestValidationError) -> Response:
    """The first pydantic error as an ``ErrorBody``: malformed JSON 400, a batch over its limit 413,
    anything else 422."""
    errors = exc.errors()
    err = errors[0] if errors else {"loc": ("body",), "msg": "invalid request", "type": "value_error"}
    kind = err.get("type", "")
    loc = tuple(p for p in err.get("loc", ("body",)) if not (isinstance(p, str) and p in _TAGS)) or ("body",)
    if kind == "json_invalid":
        detail = (err.get("ctx") or {}).get("error", "")
        pos = loc[1] if len(loc) > 1 else "?"
        return _error_response(400, "body", f"body: malformed JSON at character {pos}: {detail}")
    if loc[:2] == ("path", "scenario"):
        return _error_response(404, "scenario", f"scenario: unknown scenario {err.get('input')!r}; loaded: "
                                                f"{(err.get('ctx') or {}).get('expected', '')}")
    path = _loc_path(loc)
    if kind == "too_long" and loc and loc[-1] in ("views", "queries", "states", "poses", "prior"):
        return _error_response(413, path, f"{path}: more than the limit of {MAX_QUERIES} entries per request")
    msg = str(err.get("msg", "invalid"))
    named = path
    if len(loc) >= 3 and isinstance(loc[-1], int) and isinstance(loc[-2], int) and loc[-3] in ("states", "poses"):
        cols = _STATE_COLS if loc[-3] == "states" else _POSE_COLS
        if 0 <= loc[-1] < len(cols):
            named = f"{path} ({cols[loc[-1]]})"  # a row entry: say which column it is
    return _error_response(422, path, f"{named}: {msg}")


# ----------------------------------------------------------------------------------------------
# Jobs and the worker thread
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Part:
    """Rows of one job that one oracle call can answer: one camera and kind, one ``t`` for poses
    (``-1`` for states, which the oracle takes at mixed steps). ``index``: rows of the job's answer."""

    kind: Literal["states", "poses"]
    camera: Camera
    t: int
    rows: np.ndarray  # states (n, 4) int64 x, y, heading, t; poses (n, 4) float64 x, y, z, yaw
    index: np.ndarray  # (n,) int64

    @property
    def key(self) -> tuple:
        return (self.kind, self.camera, self.t)


def _covers(part: Part, n: int) -> bool:
    """Whether ``part`` holds rows ``0..n-1`` in order (its values are then the job's answer)."""
    idx = part.index
    return len(idx) == n and (n == 0 or (idx[0] == 0 and idx[-1] == n - 1 and bool((np.diff(idx) == 1).all())))


@dataclass(eq=False)
class _Job:
    scenario: str
    kind: Literal["densities", "image"]
    n: int  # views, for the queue bound and coalescing
    future: concurrent.futures.Future
    parts: list[Part] = field(default_factory=list)
    image: tuple | None = None  # (camera, pose (4,), t, size)


@dataclass
class WorkerStats:
    """What the worker did: jobs and views answered, batches run, the largest batch."""

    jobs: int = 0
    views: int = 0
    cached_jobs: int = 0  # of ``jobs``: warm discrete-state jobs answered on the event loop (no queue)
    batches: int = 0
    oracle_calls: int = 0
    max_batch_jobs: int = 0
    failed_jobs: int = 0

    def as_dict(self) -> dict:
        return dict(self.__dict__)


class OracleWorker:
    """One thread that owns a :class:`RewardOracle` per scenario and runs every oracle call.

    :meth:`start` creates the oracles and their GL contexts on the worker thread and raises what
    that raised (e.g. :class:`~greedy_perspectives.errors.GLUnavailableError`); :meth:`submit`
    queues a job and returns a future; :meth:`stop` lets the queue drain, then closes the oracles.
    """

    def __init__(self, scenarios: Mapping[str, Scenario], cache_dir: Any = None, backend: str | None = None,
                 quiet: bool = True, max_pending: int = MAX_PENDING_QUERIES, coalesce: int = COALESCE_QUERIES):
        self.scenarios = dict(scenarios)
        self._cache_dir, self._backend, self._quiet = cache_dir, backend, quiet
        self.max_pending, self.coalesce = max_pending, coalesce
        self._queue: collections.deque[_Job] = collections.deque()
        self._cond = threading.Condition()
        # Held by the worker thread around every oracle call (and its stats), and tried without
        # blocking by :meth:`cached_densities` on the event loop: the oracles are not thread-safe.
        self._oracle_lock = threading.Lock()
        self._pending = 0
        self._busy = 0
        self._stopping = False
        self._ready = threading.Event()
        self._startup_error: BaseException | None = None
        self._thread: threading.Thread | None = None
        self._oracles: dict[str, RewardOracle] = {}
        self._robot_cameras = {name: {r.camera for r in sc.robots} for name, sc in self.scenarios.items()}
        self._inline: dict[str, collections.OrderedDict] = {name: collections.OrderedDict() for name in self.scenarios}
        self.stats = WorkerStats()

    # -- lifetime -------------------------------------------------------------------------------

    def start(self, timeout: float = 300.0) -> "OracleWorker":
        """Start the thread (idempotent) and wait until its oracles and GL contexts exist."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="oracle-worker", daemon=True)
            self._thread.start()
        if not self._ready.wait(timeout):
            raise GreedyPerspectivesError(f"the oracle worker did not start within {timeout:g} s")
        if self._startup_error is not None:
            raise self._startup_error
        return self

    def stop(self, timeout: float | None = None) -> None:
        """Refuse new jobs, finish the queued ones, close the oracles and join the thread."""
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive() and self._startup_error is None

    @property
    def stopping(self) -> bool:
        return self._stopping

    def status(self) -> dict:
        """Queue, stats and per-scenario oracle counters (a snapshot, read without locking)."""
        return {"alive": self.alive, "stopping": self._stopping, "queued_jobs": len(self._queue),
                "pending_views": self._pending, "busy_jobs": self._busy, **self.stats.as_dict(),
                "oracles": {name: o.stats.as_dict() for name, o in list(self._oracles.items())}}

    # -- submitting -----------------------------------------------------------------------------

    def submit(self, job: _Job) -> concurrent.futures.Future:
        with self._cond:
            if self._stopping:
                raise ServiceBusy("the service is shutting down")
            if self._pending and self._pending + job.n > self.max_pending:
                raise ServiceBusy(f"{self._pending} views are queued (limit {self.max_pending}); retry later")
            self._pending += job.n
            self._queue.append(job)
            self._cond.notify()
        return job.future

    def densities(self, scenario: str, parts: list[Part], n: int) -> concurrent.futures.Future:
        """Queue density parts; the future gives ``(n, n_faces) float32``."""
        return self.submit(_Job(scenario, "densities", n, concurrent.futures.Future(), parts=parts))

    def cached_densities(self, scenario: str, parts: list[Part], n: int) -> np.ndarray | None:
        """The answer of a discrete-states job straight from the oracle's memo, on the calling
        thread, or ``None`` (then queue it): when any state is not in memory, any part is a pose
        part, or the worker holds the oracle (never waits for it). A memo lookup is a numpy
        gather that touches neither GL nor the disk, so it need not run on the worker thread; the
        lock keeps it from racing the worker's writes, evictions and stats. Same bits as
        ``RewardOracle.densities`` (which answers a fully known batch with this same gather)."""
        if self._stopping or not self.alive or not parts or any(p.kind != "states" for p in parts):
            return None
        if not self._oracle_lock.acquire(blocking=False):
            return None
        try:
            oracle = self._oracles.get(scenario)
            if oracle is None:
                return None
            found = []
            for p in parts:
                v = oracle.lookup(p.camera, p.rows)  # memory only: no GL, no disk
                if v is None:
                    return None
                found.append(v)
            if len(parts) == 1 and _covers(parts[0], n):
                out = found[0]
            else:
                out = np.zeros((n, oracle.n_faces), dtype=np.float32)
                for p, v in zip(parts, found):
                    out[p.index] = v
            oracle.stats.hits += n
            self.stats.jobs += 1
            self.stats.views += n
            self.stats.cached_jobs += 1
            return out
        finally:
            self._oracle_lock.release()

    def image(self, scenario: str, camera: Camera, pose: np.ndarray, t: int,
              size: tuple[int, int]) -> concurrent.futures.Future:
        """Queue an image; the future gives ``(height, width, 3) uint8``."""
        return self.submit(_Job(scenario, "image", 1, concurrent.futures.Future(), image=(camera, pose, t, size)))

    # -- the thread -----------------------------------------------------------------------------

    def _run(self) -> None:
        try:
            for name, sc in self.scenarios.items():
                oracle = RewardOracle(sc, cache_dir=self._cache_dir, backend=self._backend, quiet=self._quiet)
                self._oracles[name] = oracle
                oracle.renderer  # noqa: B018 - create the GL context here, on the thread that will use it
        except BaseException as exc:  # reported by start()
            self._startup_error = exc
            self._close_oracles()
            self._ready.set()
            return
        self._ready.set()
        while True:
            with self._cond:
                while not self._queue and not self._stopping:
                    self._cond.wait()
                if not self._queue:
                    break  # stopping, and everything queued is done
                batch = [self._queue.popleft()]
                n = batch[0].n
                while self._queue and n + self._queue[0].n <= self.coalesce:
                    job = self._queue.popleft()
                    n += job.n
                    batch.append(job)
                self._busy = len(batch)
            live = [j for j in batch if j.future.set_running_or_notify_cancel()]
            try:
                with self._oracle_lock:
                    self._execute(live)
            except BaseException as exc:  # never let one batch kill the worker
                log.exception("oracle worker batch failed")
                for j in live:
                    if not j.future.done():
                        j.future.set_exception(exc)
            finally:
                with self._cond:
                    self._pending -= n
                    self._busy = 0
        with self._oracle_lock:
            self._close_oracles()

    def _close_oracles(self) -> None:
        for oracle in self._oracles.values():
            try:
                oracle.close()
            except Exception:  # pragma: no cover - closing must not raise past shutdown
                log.exception("closing an oracle failed")

    def _call(self, scenario: str, key: tuple, rows: np.ndarray) -> np.ndarray:
        kind, camera, t = key
        oracle = self._oracles[scenario]
        self.stats.oracle_calls += 1
        if kind == "states":
            return oracle.densities(camera, rows)
        return oracle.densities_at(camera, rows, t)

    def _execute(self, batch: list[_Job]) -> None:
        """Answer a batch: one oracle call per (scenario, kind, camera, t) over all its jobs."""
        self.stats.batches += 1
        self.stats.max_batch_jobs = max(self.stats.max_batch_jobs, len(batch))
        groups: dict[tuple, list[tuple[_Job, Part]]] = {}
        outputs: dict[int, np.ndarray] = {}
        failed: dict[int, BaseException] = {}
        for job in batch:
            if job.kind == "image":
                try:
                    camera, pose, t, size = job.image
                    job.future.set_result(self._oracles[job.scenario].renderer.image(camera, pose, t, size=size))
                    self.stats.jobs += 1
                except Exception as exc:
                    self.stats.failed_jobs += 1
                    job.future.set_exception(exc)
                continue
            for part in job.parts:
                groups.setdefault((job.scenario,) + part.key, []).append((job, part))

        def put(job: _Job, part: Part, values: np.ndarray) -> None:
            if len(job.parts) == 1 and _covers(part, job.n):
                outputs[id(job)] = values  # the oracle's answer as it is: no scatter, no copy
            else:
                if id(job) not in outputs:
                    outputs[id(job)] = np.zeros((job.n, self._oracles[job.scenario].n_faces), dtype=np.float32)
                outputs[id(job)][part.index] = values

        for gkey, members in groups.items():
            scenario, key = gkey[0], gkey[1:]
            live = [(j, p) for j, p in members if id(j) not in failed]
            if not live:
                continue
            try:
                rows = live[0][1].rows if len(live) == 1 else np.concatenate([p.rows for _, p in live])
                values = self._call(scenario, key, rows)
                off = 0
                for j, p in live:
                    put(j, p, values[off:off + len(p.rows)])
                    off += len(p.rows)
            except Exception:
                for j, p in live:  # find the job at fault; the others still get their answers
                    try:
                        put(j, p, self._call(scenario, key, p.rows))
                    except Exception as exc:
                        failed[id(j)] = exc
            self._housekeep(scenario, key[1])
        for job in batch:
            if job.kind != "densities":
                continue
            if id(job) in failed:
                self.stats.failed_jobs += 1
                job.future.set_exception(failed[id(job)])
            else:
                self.stats.jobs += 1
                self.stats.views += job.n
                out = outputs.get(id(job))
                if out is None:  # a job without rows
                    out = np.zeros((job.n, self._oracles[job.scenario].n_faces), dtype=np.float32)
                job.future.set_result(out)

    def _housekeep(self, scenario: str, camera: Camera) -> None:
        """Bound memory against any client: keep the memo tables of at most MAX_INLINE_CAMERAS
        inline cameras (LRU; their answers stay on disk), and clear a camera's continuous-pose memo
        past MAX_MEMO_POSES entries (recomputed or reloaded on demand, never wrong)."""
        oracle = self._oracles[scenario]
        if oracle.memo_size(camera)[1] > MAX_MEMO_POSES:
            oracle.forget(camera, poses_only=True)
        if camera in self._robot_cameras[scenario]:
            return
        lru = self._inline[scenario]
        lru[camera] = None
        lru.move_to_end(camera)
        while len(lru) > MAX_INLINE_CAMERAS:
            old, _ = lru.popitem(last=False)
            oracle.forget(old)


# ----------------------------------------------------------------------------------------------
# Turning validated requests into parts (range checks against the scenario, vectorised)
# ----------------------------------------------------------------------------------------------


def _resolve_camera(sc: Scenario, seen: _Seen, where: str) -> Camera:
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


def _first_bad(values: np.ndarray, lo: float, hi: float) -> int:
    bad = (values < lo) | (values > hi)
    return int(np.argmax(bad)) if bad.any() else -1


def _check_states(sc: Scenario, rows: np.ndarray, field_of) -> None:
    """Raise 422 naming the first entry of ``rows (n, 4)`` off the map or out of the horizon."""
    nx, ny = sc.world.shape
    for col, (name, hi, what) in enumerate((("x", nx - 1, "off the map"), ("y", ny - 1, "off the map"),
                                            ("heading", sc.motion.headings - 1, "not a heading"),
                                            ("t", sc.horizon - 1, "time step out of range"))):
        i = _first_bad(rows[:, col], 0, hi)
        if i >= 0:
            raise RequestError(422, field_of(i, col), f"{what}: {name} must be in 0..{hi}, got {int(rows[i, col])}")


def _check_poses(sc: Scenario, rows: np.ndarray, field_of) -> None:
    """Raise 422 naming the first entry of ``rows (n, 5)`` x, y, z, yaw, t outside the documented box."""
    nx, ny = sc.world.shape
    g = sc.world.grid_size
    for col, (name, lo, hi, what) in enumerate((("x", 0.0, nx * g, "off the map"), ("y", 0.0, ny * g, "off the map"),
                                                ("z", 0.0, MAX_ALTITUDE, "altitude out of range"),
                                                ("yaw", -MAX_ABS_YAW, MAX_ABS_YAW, "yaw out of range"),
                                                ("t", 0, sc.horizon - 1, "time step out of range"))):
        i = _first_bad(rows[:, col], lo, hi)
        if i >= 0:
            v = rows[i, col]
            shown = f"{int(v)}" if col == 4 else f"{v:g}"
            raise RequestError(422, field_of(i, col), f"{what}: {name} must be in {lo:g}..{hi:g}, got {shown}")


def _pose_parts(camera: Camera, rows: np.ndarray, index: np.ndarray) -> list[Part]:
    """Split pose rows ``(n, 5)`` into one part per time step (the oracle takes one ``t`` a call)."""
    t = rows[:, 4].astype(np.int64)
    order = np.argsort(t, kind="stable")
    steps, starts = np.unique(t[order], return_index=True)
    bounds = list(starts[1:]) + [len(order)]
    return [Part("poses", camera, int(s), rows[order[a:b], :4], index[order[a:b]])
            for s, a, b in zip(steps, starts, bounds)]


def _decode_rows(enc: BinaryStates | BinaryPoses, where: str) -> np.ndarray:
    """The rows of a binary array, checked: base64 alphabet and padding, and a byte length that
    matches ``shape`` and ``dtype`` (422 naming ``<where>.base64``); poses must be finite."""
    dtype = np.dtype("<i4") if enc.dtype == "int32" else np.dtype("<f8")
    n, cols = enc.shape
    try:
        raw = base64.b64decode(enc.base64, validate=True)
    except (binascii.Error, ValueError) as exc:
        raise RequestError(422, f"{where}.base64", f"not valid base64 ({exc})") from None
    need = n * cols * dtype.itemsize
    if len(raw) != need:
        raise RequestError(422, f"{where}.base64", f"decodes to {len(raw)} bytes; shape [{n}, {cols}] of "
                                                   f"{enc.dtype} needs {need}")
    rows = np.frombuffer(raw, dtype=dtype).reshape(n, cols)
    if dtype.kind == "f":
        bad = ~np.isfinite(rows)
        if bad.any():
            i, c = (int(v) for v in np.argwhere(bad)[0])
            raise RequestError(422, f"{where}[{i}][{c}]", f"{_POSE_COLS[c]} must be a finite number, got {rows[i, c]!r}")
        t = rows[:, 4]
        frac = t != np.floor(t)
        if frac.any():
            i = int(np.argmax(frac))
            raise RequestError(422, f"{where}[{i}][4]", f"t must be an integer, got {t[i]!r}")
    return rows


def _group_arrays(group: ViewGroup, where: str = "views[0]") -> tuple[str, np.ndarray]:
    """``(kind, rows)``: states ``(n, 4)`` integers, poses ``(n, 5)`` float64, from either form."""
    kind, rows = group.kind, group.rows
    if isinstance(rows, (BinaryStates, BinaryPoses)):
        return kind, _decode_rows(rows, f"{where}.{kind}")
    if kind == "states":
        return kind, np.array(rows, dtype=np.int64).reshape(-1, 4)
    return kind, np.array(rows, dtype=np.float64).reshape(-1, 5)


def check_counts(groups: Sequence[ViewGroup], extra: int = 0) -> list[int]:
    """Each group's row count; 413 for a binary group past the per-group limit (a JSON array is
    refused by its model) or for more than MAX_QUERIES views in all."""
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


def group_parts(sc: Scenario, groups: Sequence[ViewGroup], offset: int = 0, name: str = "views") -> tuple[list[Part], list[np.ndarray]]:
    """Validate view groups against ``sc``; returns their parts (answer rows from ``offset`` on,
    groups one after another) and each group's rows (states ``(n, 4)``, poses ``(n, 5)``)."""
    parts: list[Part] = []
    arrays: list[np.ndarray] = []
    for g, group in enumerate(groups):
        where = f"{name}[{g}]"
        camera = _resolve_camera(sc, group, where)
        kind, rows = _group_arrays(group, where)
        arrays.append(rows)
        n = len(rows)
        index = np.arange(offset, offset + n, dtype=np.int64)
        offset += n
        if not n:
            continue
        if kind == "states":
            _check_states(sc, rows, lambda i, c: f"{where}.states[{i}][{c}]")
            parts.append(Part("states", camera, -1, rows, index))
        else:
            _check_poses(sc, rows, lambda i, c: f"{where}.poses[{i}][{c}]")
            parts.extend(_pose_parts(camera, rows, index))
    return parts, arrays


def query_parts(sc: Scenario, queries: Sequence[StateQuery | PoseQuery], offset: int) -> list[Part]:
    """Validate query objects; one part per (camera, kind[, t]), answer rows from ``offset`` on."""
    cams: list[Camera] = []
    s_rows, s_idx, p_rows, p_idx = [], [], [], []
    for i, q in enumerate(queries):  # the object form has to be unpacked one object at a time
        cams.append(_resolve_camera(sc, q, f"queries[{i}]"))
        if isinstance(q, StateQuery):
            s_rows.append((q.x, q.y, q.heading, q.t))
            s_idx.append(i)
        else:
            p_rows.append((q.x, q.y, q.z, q.yaw, q.t))
            p_idx.append(i)
    parts: list[Part] = []
    for kind, rows_l, idx_l, cols in (("states", s_rows, s_idx, _STATE_COLS), ("poses", p_rows, p_idx, _POSE_COLS)):
        if not rows_l:
            continue
        rows = np.array(rows_l, dtype=np.int64 if kind == "states" else np.float64)
        idx = np.array(idx_l, dtype=np.int64)
        field_of = (lambda i, c, idx=idx, cols=cols: f"queries[{idx[i]}].{cols[c]}")
        (_check_states if kind == "states" else _check_poses)(sc, rows, field_of)
        by_cam: dict[Camera, list[int]] = {}
        for k, qi in enumerate(idx_l):
            by_cam.setdefault(cams[qi], []).append(k)
        for cam, ks in by_cam.items():
            sel = np.array(ks, dtype=np.int64)
            if kind == "states":
                parts.append(Part("states", cam, -1, rows[sel], idx[sel] + offset))
            else:
                parts.extend(_pose_parts(cam, rows[sel], idx[sel] + offset))
    return parts


# ----------------------------------------------------------------------------------------------
# Answers
# ----------------------------------------------------------------------------------------------


def _encode_array(a: np.ndarray, fmt: str) -> Any:
    """``json``: the array itself (orjson writes float32 in its shortest exact form); ``base64``:
    ``{"dtype": "float32", "shape": [...], "base64": little-endian bytes}``."""
    a = np.ascontiguousarray(a, dtype=np.float32)
    if fmt == "base64":
        return {"dtype": "float32", "shape": list(a.shape), "base64": base64.b64encode(a.astype("<f4").tobytes()).decode()}
    return a


def _json(obj: Any, status: int = 200) -> Response:
    return Response(orjson.dumps(obj, option=orjson.OPT_SERIALIZE_NUMPY), status_code=status,
                    media_type="application/json")


def describe_scenario(sc: Scenario, oracle_faces: tuple[np.ndarray, np.ndarray, tuple[str, ...]]) -> dict:
    """The JSON description of a scenario: grid, blocked cells, faces (actor, area), robots and
    cameras, actors, start configurations, motion model and the service limits."""
    areas, actors_of, names = oracle_faces
    w = sc.world
    nx, ny = w.shape
    m = sc.motion

    def cam(c: Camera) -> dict:
        return {"focal": c.focal, "width": c.width, "height": c.height, "tilt": c.tilt,
                "render_scale": c.render_scale, "near": c.near, "far": c.far, "render_size": list(c.render_size)}

    def shape(s: Any) -> dict:
        if s.kind == "box":
            return {"kind": "box", "width": s.width, "length": s.length, "height": s.height}
        return {"kind": "cylinder", "radius": s.radius, "height": s.height, "sides": s.sides}

    return {
        "name": sc.name, "description": sc.description, "horizon": sc.horizon, "time_step": w.time_step,
        "grid": {"nx": nx, "ny": ny, "cell_size": w.grid_size, "flight_altitude": w.flight_altitude,
                 "extent": [nx * w.grid_size, ny * w.grid_size]},
        "height_map": w.height_map.tolist(),
        "blocked_cells": np.argwhere(w.blocked).tolist(),
        "motion": {"headings": m.headings, "max_translation": m.max_translation,
                   "max_heading_change": m.max_heading_change,
                   "moves": m.translations(w.grid_size).tolist(), "heading_changes": m.heading_changes().tolist()},
        "n_faces": len(areas),
        "faces": [{"index": i, "name": names[i], "actor": int(actors_of[i]), "area": float(areas[i])}
                  for i in range(len(areas))],
        "actors": [{"index": i, "name": a.name, "shape": shape(a.shape), "trajectory": a.trajectory.tolist()}
                   for i, a in enumerate(sc.actors)],
        "robots": [{"index": i, "name": r.name, "camera": cam(r.camera)} for i, r in enumerate(sc.robots)],
        "starts": [s.tolist() for s in sc.starts],
        "start_states": [sc.start_states(k).tolist() for k in range(sc.n_starts)],
        "planner": {"stationary_reward": sc.planner.stationary_reward,
                    "inter_robot_constraints": sc.planner.inter_robot_constraints},
        "limits": LIMITS,
    }


# ----------------------------------------------------------------------------------------------
# The app
# ----------------------------------------------------------------------------------------------


class _BodyLimit:
    """ASGI middleware: read the whole body first (413 past ``limit`` bytes, before any parsing)
    and parse every POST body as JSON whatever its Content-Type (curl sends form-encoded)."""

    def __init__(self, app: Any, limit: int):
        self.app, self.limit = app, limit

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = [(k, v) for k, v in scope.get("headers", []) if k != b"content-type"]
        length = dict(scope.get("headers", [])).get(b"content-length")
        if length is not None:
            try:
                too_big = int(length) > self.limit
            except ValueError:
                await _error_response(400, "body", "body: invalid Content-Length")(scope, receive, send)
                return
            if too_big:
                await self._too_big(int(length), scope, receive, send)
                return
        chunks, size, more = [], 0, True
        while more:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.limit:
                await self._too_big(size, scope, receive, send)
                return
            chunks.append(chunk)
            more = message.get("more_body", False)
        body = b"".join(chunks)
        replayed = False

        async def replay() -> dict:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        scope = dict(scope, headers=headers + [(b"content-type", b"application/json")])
        await self.app(scope, replay, send)

    async def _too_big(self, size: int, scope: dict, receive: Any, send: Any) -> None:
        await _error_response(413, "body", f"body: {size} bytes or more, the limit is {self.limit} bytes")(
            scope, receive, send)


_ERRORS = {s: {"model": ErrorBody} for s in (400, 404, 413, 422, 503)}


def _body_doc(model: type[BaseModel]) -> dict:
    """``openapi_extra`` declaring ``model`` as the JSON request body (bodies are parsed by
    :func:`_parse`, not by FastAPI, so the schema is declared here and added in ``_openapi``)."""
    return {"requestBody": {"required": True, "content": {"application/json": {
        "schema": {"$ref": f"#/components/schemas/{model.__name__}"}}}}}


async def _parse(request: Request, model: type[BaseModel]) -> Any:
    """Parse and validate the body in one pass of pydantic's JSON parser: faster than json.loads
    plus validation, and it reads NaN/Infinity (and 1e400 as inf) so that the finite-number check
    rejects them naming the field; a syntax error is a 400."""
    body = await request.body()
    try:
        return model.model_validate_json(body)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        for err in errors:
            if err.get("type") == "json_invalid":
                detail = (err.get("ctx") or {}).get("error", err.get("msg", ""))
                raise RequestError(400, "body", f"malformed JSON: {detail}" if body.strip() else
                                   "expected a JSON object, got an empty body") from None
        raise RequestValidationError([dict(e, loc=("body",) + tuple(e.get("loc", ()))) for e in errors]) from None


def create_app(worker: OracleWorker) -> FastAPI:
    """The FastAPI app over ``worker``: its lifespan starts the worker (if needed) and stops it
    (after uvicorn has finished the in-flight requests) on shutdown."""
    state: dict[str, Any] = {}
    # the loaded names as an enum: the schema lists them, and an unknown one is a 404
    Name = enum.Enum("ScenarioName", {n: n for n in worker.scenarios}, type=str)  # type: ignore[misc]

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        await asyncio.to_thread(worker.start)
        state["describe"] = {name: orjson.dumps(describe_scenario(sc, _faces(worker, name)))
                             for name, sc in worker.scenarios.items()}
        try:
            yield
        finally:
            await asyncio.to_thread(worker.stop)

    app = FastAPI(title="greedy-perspectives reward oracle", version=__version__, lifespan=lifespan,
                  description="Per-face pixel densities, view rewards and first-person images of the "
                              "Greedy Perspectives scenarios (docs/service.md).")

    @app.exception_handler(RequestError)
    async def _request_error(request: Request, exc: RequestError) -> Response:
        headers = {"Retry-After": "1"} if exc.status == 503 else None
        return _error_response(exc.status, exc.field, exc.message, headers)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> Response:
        return _validation_response(exc)

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException) -> Response:
        field = "path" if exc.status_code in (404, 405) else "request"
        return _error_response(exc.status_code, field, f"{field}: {exc.detail}")

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> Response:  # a bug: logged, never a crash
        log.exception("unexpected error on %s", request.url.path)
        return _error_response(500, "server", f"server: internal error ({type(exc).__name__})")

    def route(method: str, path: str, **kw: Any):
        """``app.get``/``app.post`` with ``scenario`` typed as the enum (a local type, which the
        postponed annotations of this module could not name)."""
        def deco(fn):
            fn.__annotations__ = {**fn.__annotations__, "scenario": Name}
            app.add_api_route(path, fn, methods=[method], **kw)
            return fn
        return deco

    def scenario_of(name: Any) -> tuple[str, Scenario]:
        key = str(getattr(name, "value", name))
        sc = worker.scenarios.get(key)
        if sc is None:
            raise RequestError(404, "scenario", f"unknown scenario {key!r}; loaded: {', '.join(worker.scenarios)}")
        return key, sc

    async def answer(name: str, parts: list[Part], n: int) -> np.ndarray:
        if not parts:
            return np.zeros((n, len(_faces(worker, name)[0])), dtype=np.float32)
        cached = worker.cached_densities(name, parts, n)  # warm discrete states: no thread hop
        if cached is not None:
            return cached
        try:
            return await asyncio.wrap_future(worker.densities(name, parts, n))
        except ValueError as exc:  # the oracle refused something the checks above let through
            raise RequestError(422, "body", str(exc)) from None

    @app.get("/health", summary="Liveness and readiness", responses={503: {"model": ErrorBody}})
    async def health() -> Response:
        """200 while the worker runs and accepts jobs (503 while stopping), with queue and cache counters."""
        body = {"status": "ok" if worker.alive and not worker.stopping else "unavailable", "version": __version__,
                "scenarios": list(worker.scenarios), "worker": worker.status()}
        return _json(body, 200 if body["status"] == "ok" else 503)

    @app.get("/scenarios", summary="The loaded scenarios")
    async def scenarios() -> Response:
        return _json({"scenarios": [{"name": n, "horizon": sc.horizon, "robots": sc.n_robots, "actors": sc.n_actors,
                                     "faces": len(_faces(worker, n)[0])} for n, sc in worker.scenarios.items()]})

    @route("GET", "/scenarios/{scenario}", summary="Describe a scenario", responses=_ERRORS)
    async def describe(scenario: str) -> Response:
        """Grid and height map, blocked cells, faces (name, actor, area), actors, robots and their
        cameras, horizon, start configurations, motion model and the service limits."""
        return Response(state["describe"][scenario_of(scenario)[0]], media_type="application/json")

    @route("POST", "/scenarios/{scenario}/densities", summary="Per-face densities of a batch of views",
              responses={200: {"description": "JSON, or with `format: binary` the raw little-endian float32 rows",
                               "content": {"application/octet-stream": {}}}, **_ERRORS},
              openapi_extra=_body_doc(DensitiesRequest))
    async def densities(scenario: str, request: Request) -> Response:
        """Answers ``views[g]`` as an ``(n_g, n_faces)`` array and ``queries`` as ``(n, n_faces)``, px/m^2."""
        scenario, sc = scenario_of(scenario)
        body: DensitiesRequest = await _parse(request, DensitiesRequest)
        sizes = check_counts(body.views, len(body.queries))
        total = sum(sizes) + len(body.queries)
        parts, _ = group_parts(sc, body.views)
        parts += query_parts(sc, body.queries, sum(sizes))
        out = await answer(scenario, parts, total)
        if body.format == "binary":
            out = np.ascontiguousarray(out, dtype="<f4")
            return Response(memoryview(out.reshape(-1).view(np.uint8)), media_type="application/octet-stream", headers={
                "X-Scenario": scenario, "X-N-Faces": str(out.shape[1]),
                "X-Views-Rows": ",".join(map(str, sizes)), "X-Queries-Rows": str(len(body.queries))})
        bounds = np.cumsum([0] + sizes)
        return _json({"scenario": scenario, "n_faces": out.shape[1],
                      "views": [_encode_array(out[a:b], body.format) for a, b in zip(bounds[:-1], bounds[1:])],
                      "queries": _encode_array(out[bounds[-1]:], body.format)})

    @route("POST", "/scenarios/{scenario}/view-reward", summary="View reward and marginal gain of a set of views",
              responses=_ERRORS, openapi_extra=_body_doc(ViewRewardRequest))
    async def view_reward(scenario: str, request: Request) -> Response:
        """Coverage ``c[t, f]`` = the sum of the views' densities at step t; ``reward`` = sum over t
        and faces of sqrt(c); with ``prior`` p, ``marginal_gain`` = sum sqrt(p + c) - sqrt(p); each
        view's own gain on top of p (paper eqs. view_reward and sequential)."""
        scenario, sc = scenario_of(scenario)
        body: ViewRewardRequest = await _parse(request, ViewRewardRequest)
        sizes = check_counts(body.views)
        total = sum(sizes)
        n_faces = len(_faces(worker, scenario)[0])
        if body.prior is None:
            prior = np.zeros((sc.horizon, n_faces))
        else:
            lengths = {len(row) for row in body.prior}  # one per time step: a short loop
            if len(body.prior) != sc.horizon or lengths != {n_faces}:
                got = f"{len(body.prior)} rows of " + "/".join(map(str, sorted(lengths))) + " values"
                raise RequestError(422, "prior", f"expected {sc.horizon} rows (time steps) of {n_faces} values "
                                                 f"(faces), got {got}")
            prior = np.array(body.prior, dtype=np.float64)
        parts, arrays = group_parts(sc, body.views)
        d = (await answer(scenario, parts, total)).astype(np.float64)
        steps = np.concatenate([a[:, 3 if a.shape[1] == 4 else 4].astype(np.int64) for a in arrays]) if arrays \
            else np.zeros(0, dtype=np.int64)
        coverage = np.zeros((sc.horizon, n_faces))
        np.add.at(coverage, steps, d)
        root_prior = np.sqrt(prior)
        step_rewards = np.sqrt(coverage).sum(axis=1)
        step_gains = (np.sqrt(prior + coverage) - root_prior).sum(axis=1)
        view_gains = (np.sqrt(prior[steps] + d) - root_prior[steps]).sum(axis=1)
        bounds = np.cumsum([0] + sizes)
        return _json({
            "scenario": scenario, "reward": float(step_rewards.sum()), "step_rewards": step_rewards,
            "marginal_gain": float(step_gains.sum()), "step_gains": step_gains,
            "view_gains": [view_gains[a:b] for a, b in zip(bounds[:-1], bounds[1:])],
            "coverage": _encode_array(coverage, body.format),
        })

    @route("POST", "/scenarios/{scenario}/image", summary="A rendered first-person PNG",
              responses={200: {"content": {"image/png": {}}}, **_ERRORS}, response_class=Response,
              openapi_extra=_body_doc(ImageRequest))
    async def image(scenario: str, request: Request) -> Response:
        """Actors coloured per actor, the map shaded by height; for debugging other planners."""
        scenario, sc = scenario_of(scenario)
        body: ImageRequest = await _parse(request, ImageRequest)
        camera = _resolve_camera(sc, body, "")
        if body.state is not None:
            st = np.array([body.state + (body.t,)], dtype=np.int64)
            _check_states(sc, st, lambda i, c: f"state[{c}]" if c < 3 else "t")
            pose = state_poses(sc.world, sc.motion.headings, st[:, :3])[0]
        else:
            row = np.array([tuple(body.pose) + (body.t,)], dtype=np.float64)
            _check_poses(sc, row, lambda i, c: f"pose[{c}]" if c < 4 else "t")
            pose = row[0, :4]
        rw, rh = camera.render_size
        size = (max(1, round(rw * body.scale)), max(1, round(rh * body.scale)))
        if max(size) > MAX_RENDER_SIDE:
            raise RequestError(422, "scale", f"the image would be {size[0]} x {size[1]} px; at most "
                                             f"{MAX_RENDER_SIDE} px a side")
        rgb = await asyncio.wrap_future(worker.image(scenario, camera, pose, int(body.t), size))
        from .render.image import encode_png

        png = await asyncio.to_thread(encode_png, rgb)
        return Response(png, media_type="image/png")

    def _openapi() -> dict:
        if app.openapi_schema is None:
            from fastapi.openapi.utils import get_openapi

            schema = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
            comps = schema.setdefault("components", {}).setdefault("schemas", {})
            for model in (DensitiesRequest, ViewRewardRequest, ImageRequest):
                js = model.model_json_schema(ref_template="#/components/schemas/{model}")
                for name, sub in js.pop("$defs", {}).items():
                    comps.setdefault(name, sub)
                comps[model.__name__] = js
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = _openapi  # type: ignore[method-assign]
    app.add_middleware(_BodyLimit, limit=MAX_BODY_BYTES)
    return app


def _faces(worker: OracleWorker, name: str) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """``(areas, actor of each face, names)`` of a scenario (from its oracle once the worker runs)."""
    oracle = worker._oracles.get(name)
    if oracle is not None:
        g = oracle.geometry
    else:
        from .geometry import SceneGeometry

        g = SceneGeometry.from_scenario(worker.scenarios[name])
    return g.face_areas, g.face_actor, g.face_names


# ----------------------------------------------------------------------------------------------
# Running it
# ----------------------------------------------------------------------------------------------


def load_scenarios(specs: Sequence[str]) -> dict[str, Scenario]:
    """Load scenarios by name or path, keyed by their names (which must differ)."""
    from . import scenario as scenario_mod

    out: dict[str, Scenario] = {}
    for spec in specs:
        sc = scenario_mod.load(spec)
        if sc.name in out:
            raise GreedyPerspectivesError(f"two scenarios are named {sc.name!r} ({out[sc.name].path} and {sc.path}); "
                                          f"names must differ, they are the URLs' /scenarios/<name>")
        out[sc.name] = sc
    return out


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (port 0: any free port), or a one-line error."""
    try:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
        sock.listen(2048)
        sock.setblocking(False)
        return sock
    except OSError as exc:
        raise GreedyPerspectivesError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None


def serve(specs: Sequence[str], host: str = "127.0.0.1", port: int = 8765, log_level: str = "warning",
          announce: Any = None) -> None:
    """Load ``specs``, start the worker (GL errors surface here), listen, and serve until SIGTERM
    or Ctrl-C; in-flight requests finish (up to GRACEFUL_SECONDS) and the function returns."""
    import uvicorn

    scenarios = load_scenarios(specs)
    sock = bind(host, port)  # fail fast on a taken port, before making GL contexts
    try:
        worker = OracleWorker(scenarios).start()
    except BaseException:
        sock.close()
        raise
    try:
        actual = sock.getsockname()[1]
        config = uvicorn.Config(create_app(worker), log_level=log_level, timeout_graceful_shutdown=GRACEFUL_SECONDS,
                                limit_concurrency=1024, timeout_keep_alive=30, access_log=False)
        server = uvicorn.Server(config)
        shown = f"[{host}]" if ":" in host else host
        (announce or (lambda m: print(m, flush=True)))(f"serving {', '.join(scenarios)} on http://{shown}:{actual} (docs: http://{shown}:{actual}/docs)")
        # uvicorn re-raises the signal it shut down on, after restoring the handlers it found: with
        # these no-op handlers a graceful stop on SIGTERM or Ctrl-C then returns and exits 0.
        previous = {s: signal.signal(s, lambda *_: None) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            server.run(sockets=[sock])
        finally:
            for s, h in previous.items():
                signal.signal(s, h)
            sock.close()
    finally:
        worker.stop()
