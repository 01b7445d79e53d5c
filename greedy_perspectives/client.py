"""A small typed client of the reward-oracle service (``greedy-perspectives serve``; docs/service.md).

Standard library (``http.client``, ``json``), numpy and :mod:`greedy_perspectives.wire` only (orjson
is used when installed), so a planner can use the oracle without the renderer, GL or YAML:
``import greedy_perspectives.client`` loads none of them. The calls mirror
:class:`~greedy_perspectives.oracle.RewardOracle`:

- :class:`OracleClient` implements :class:`~greedy_perspectives.oracle.DensityOracle` for its
  default scenario (``n_faces``, ``face_areas``, ``face_actor``, ``stats``, ``densities``,
  ``densities_at``), so ``plan(name, scenario, OracleClient(url, name))`` runs any planner
  against a remote ``serve`` process and gives the in-process plan bit for bit;
- :meth:`OracleClient.densities` ``(robot, states (n, 4) x, y, heading, t)`` and
  :meth:`OracleClient.densities_at` ``(camera, poses (n, 4) x, y, z, yaw at t, or (n, 5) rows)``
  return ``(n, n_faces) float32`` px/m^2, bit-equal to the in-process oracle's; batches larger
  than the service's ``max_queries_per_request`` are sent as several requests (in order);
- :meth:`OracleClient.view_reward` and :meth:`OracleClient.marginal_gain` evaluate a set of views
  (:class:`StateViews` / :class:`PoseViews`) on the server, optionally on top of prior coverage;
- :meth:`OracleClient.describe` and :meth:`OracleClient.image` give the scenario and a rendered view.

``inside``: the service answers what a camera inside an obstacle sees as ``blind`` (nothing, the
in-process default) and has no other mode, so any other value raises ``ValueError``.

Every refusal raises :class:`ServiceError` carrying the HTTP status, the field and the message.
One client may be shared by threads: each thread keeps its own keep-alive connection.
"""

from __future__ import annotations

import http.client
import json
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from .camera import cell_poses
from .http_transport import RETRIED, Connection, TLSConnection, read_body
from .rowsets import by_row_set
from .wire import (
    DEFAULT_URL,
    H_N_FACES,
    H_VIEWS_ROWS,
    CameraLike,
    PoseViews,
    StateViews,
    ViewReward,
    Views,
    camera_json,
    decode_answer,
    decode_binary,
    decode_png,
    rows_of,
    split_rows,
)

__all__ = ["OracleClient", "ServiceError", "StateViews", "PoseViews", "ViewReward", "ClientStats", "FaceArray",
           "decode_png", "CameraLike"]

_camera_json = camera_json  # the name before the codec moved to wire

try:  # optional (the service extra has it): encodes numpy rows ten times faster than json
    import orjson as _orjson
except ImportError:  # pragma: no cover - the stdlib path below
    _orjson = None  # type: ignore[assignment]


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot encode {type(obj).__name__} as JSON")


def dumps(obj: Any) -> bytes:
    """JSON bytes of ``obj`` (numpy arrays allowed); NaN is written as NaN so that the service
    names the field at fault instead of the client failing."""
    if _orjson is not None:
        try:
            return _orjson.dumps(obj, option=_orjson.OPT_SERIALIZE_NUMPY)
        except TypeError:
            pass  # e.g. a non-contiguous or object array: the stdlib path handles it
    return json.dumps(obj, default=_default).encode()


def loads(data: bytes | bytearray) -> Any:
    return _orjson.loads(data) if _orjson is not None else json.loads(data)


class ServiceError(Exception):
    """The service refused a request (or could not be reached: ``status`` 0)."""

    def __init__(self, status: int, field: str, message: str):
        super().__init__(f"HTTP {status}: {message}" if status else message)
        self.status, self.field, self.message = status, field, message


def _check_inside(inside: str) -> None:
    if inside != "blind":
        raise ValueError(f"inside must be 'blind' over HTTP (the service has no other mode), got {inside!r}; "
                         f"use an in-process RewardOracle for {inside!r}")


@dataclass
class ClientStats:
    """The client's counters, with :class:`~greedy_perspectives.oracle.OracleStats`' names.

    ``misses``: views whose densities the service answered (the client keeps no cache, and cannot
    tell which of them the service rendered: its own counters are in :meth:`OracleClient.health`);
    ``hits``: always 0; ``render_seconds``: wall seconds spent waiting for density answers (HTTP
    round trips included), what a planner's ``render`` timing then measures; ``render_calls``:
    density requests sent. ``disk_loaded`` and ``corrupt_chunks`` stay empty (the service's)."""

    hits: int = 0
    misses: int = 0
    disk_loaded: int = 0
    render_calls: int = 0
    render_seconds: float = 0.0
    corrupt_chunks: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {"hits": self.hits, "misses": self.misses, "disk_loaded": self.disk_loaded,
                "render_calls": self.render_calls, "render_seconds": round(self.render_seconds, 6),
                "corrupt_chunks": len(self.corrupt_chunks)}


class FaceArray(np.ndarray):
    """A face array of the client's default scenario (``client.face_areas``, the
    :class:`~greedy_perspectives.oracle.DensityOracle` property) that can also be called as the
    method it used to be: ``client.face_areas(scenario)`` gives that scenario's (a plain array).
    Arithmetic on it gives plain arrays."""

    _client: OracleClient | None
    _key: str

    @classmethod
    def make(cls, values: np.ndarray, client: OracleClient, key: str) -> FaceArray:
        out = np.asarray(values).view(cls)
        out._client, out._key = client, key
        return out

    def __array_finalize__(self, obj: Any) -> None:
        self._client = getattr(obj, "_client", None)
        self._key = getattr(obj, "_key", "")

    def __array_wrap__(self, array: Any, context: Any = None, return_scalar: bool = False) -> Any:
        return array[()] if return_scalar else np.asarray(array)

    def __call__(self, scenario: str | None = None) -> np.ndarray:
        if self._client is None:
            raise TypeError("this face array is not bound to a client")
        return self._client._faces(self._key, scenario)


FORMATS = ("binary", "base64", "json")
ROWS = ("binary", "json")

class OracleClient:
    """Client of one service at ``url``; ``scenario`` is the default for every call (needed when
    the service loads several) and the scenario of the :class:`DensityOracle` members.
    ``format``: how answers come back: ``binary`` (raw float32, the fastest; ``view_reward`` then
    uses base64), ``base64`` (exact float32 inside JSON) or ``json``. ``rows``: how view rows are
    sent: ``binary`` (base64 arrays, the fastest) or ``json`` arrays. ``timeout``: seconds per
    request."""

    def __init__(self, url: str = DEFAULT_URL, scenario: str | None = None, timeout: float = 300.0,
                 format: str = "binary", rows: str = "binary"):
        parts = urlsplit(url if "://" in url else f"http://{url}")
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise ValueError(f"expected an http(s)://host:port URL, got {url!r}")
        self.url = url
        self._https = parts.scheme == "https"
        self._host, self._port = parts.hostname, parts.port or (443 if self._https else 80)
        self._prefix = parts.path.rstrip("/")
        self.timeout = timeout
        if format not in FORMATS:
            raise ValueError(f"format must be one of {', '.join(FORMATS)}; got {format!r}")
        if rows not in ROWS:
            raise ValueError(f"rows must be one of {', '.join(ROWS)}; got {rows!r}")
        self.format, self.rows = format, rows
        self._scenario = scenario
        self._local = threading.local()
        self._described: dict[str, dict] = {}
        self._stats = ClientStats()
        self._stats_lock = threading.Lock()

    # -- HTTP -----------------------------------------------------------------------------------

    def _connection(self) -> http.client.HTTPConnection:
        conn = getattr(self._local, "conn", None)
        if conn is None:
            cls = TLSConnection if self._https else Connection
            conn = cls(self._host, self._port, timeout=self.timeout)
            self._local.conn = conn
        return conn

    def close(self) -> None:
        """Close this thread's connection (others close when their threads end)."""
        conn = getattr(self._local, "conn", None)
        if conn is not None:
            conn.close()
            self._local.conn = None

    def __enter__(self) -> OracleClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def request(self, method: str, path: str, body: Any = None) -> tuple[int, str, bytes]:
        """Send one request (JSON body) and return ``(status, content type, body)``; raises
        :class:`ServiceError` for any status >= 400. A dropped keep-alive connection is retried once
        (every call is a pure function of its input, so repeating it is safe)."""
        status, headers, data = self._request(method, path, body)
        return status, headers.get("Content-Type", ""), bytes(data)

    def _request(self, method: str, path: str, body: Any = None) -> tuple[int, Any, bytes | bytearray]:
        """:meth:`request` giving the headers, and a body read straight into a ``bytearray`` when
        its length is known (so numpy can use it in place, writable, without another copy)."""
        payload = None if body is None else dumps(body)
        headers = {"Content-Type": "application/json"} if payload is not None else {}
        for attempt in (0, 1):
            conn = self._connection()
            try:
                conn.request(method, self._prefix + path, body=payload, headers=headers)
                resp = conn.getresponse()
                data = read_body(resp)
                break
            except RETRIED as exc:
                self.close()
                if attempt:
                    raise ServiceError(0, "connection", f"connection to {self.url} failed: {exc}") from None
            except OSError as exc:
                self.close()
                raise ServiceError(0, "connection", f"cannot reach {self.url}: {exc}") from None
        if resp.status >= 400:
            try:
                err = json.loads(data)
                raise ServiceError(resp.status, str(err.get("field", "")), str(err.get("message", data[:200])))
            except (ValueError, AttributeError):
                raise ServiceError(resp.status, "", bytes(data[:200]).decode(errors="replace")) from None
        return resp.status, resp.headers, data

    def _json(self, method: str, path: str, body: Any = None) -> Any:
        return loads(self._request(method, path, body)[2])

    # -- scenario -------------------------------------------------------------------------------

    def health(self) -> dict:
        """The service's health: status, loaded scenarios, worker queue and cache counters."""
        return self._json("GET", "/health")

    def scenarios(self) -> list[str]:
        return [s["name"] for s in self._json("GET", "/scenarios")["scenarios"]]

    def scenario(self, scenario: str | None = None) -> str:
        """The scenario a call uses: ``scenario``, the client's default, or the only one served."""
        if scenario is not None:
            return scenario
        if self._scenario is None:
            names = self.scenarios()
            if len(names) != 1:
                raise ValueError(f"the service loads {len(names)} scenarios ({', '.join(names)}); name one")
            self._scenario = names[0]
        return self._scenario

    def describe(self, scenario: str | None = None) -> dict:
        """The scenario's description (grid, blocked cells, faces, robots, cameras, starts, limits); cached."""
        name = self.scenario(scenario)
        if name not in self._described:
            self._described[name] = self._json("GET", f"/scenarios/{name}")
        return self._described[name]

    def _faces(self, key: str, scenario: str | None = None) -> np.ndarray:
        """``(n_faces,)`` of every face's ``key``: ``area`` float64 m^2 or ``actor`` int64."""
        dtype = np.float64 if key == "area" else np.int64
        return np.array([f[key] for f in self.describe(scenario)["faces"]], dtype=dtype)

    # -- the DensityOracle members (the default scenario) ---------------------------------------

    @property
    def n_faces(self) -> int:
        """Number of actor faces of the default scenario (the width of every answer)."""
        return int(self.describe()["n_faces"])

    @property
    def face_areas(self) -> FaceArray:
        """``(n_faces,) float64`` m^2 of the default scenario; ``face_areas(scenario)`` for another."""
        return FaceArray.make(self._faces("area"), self, "area")

    @property
    def face_actor(self) -> FaceArray:
        """``(n_faces,) int64`` actor of each face; ``face_actor(scenario)`` for another scenario."""
        return FaceArray.make(self._faces("actor"), self, "actor")

    @property
    def stats(self) -> ClientStats:
        """This client's counters (see :class:`ClientStats` for what they mean over HTTP)."""
        return self._stats

    # -- densities ------------------------------------------------------------------------------

    def query(self, views: Sequence[Views] = (), queries: Sequence[Mapping[str, Any]] = (),
              scenario: str | None = None) -> tuple[list[np.ndarray], np.ndarray]:
        """Densities of view groups and of query objects in one request: ``([(n_g, F)], (m, F))``."""
        name = self.scenario(scenario)
        binary = self.rows == "binary"
        body = {"views": [v.to_json(binary) for v in views], "queries": list(queries), "format": self.format}
        t0 = time.perf_counter()
        _, headers, data = self._request("POST", f"/scenarios/{name}/densities", body)
        if self.format != "binary":
            res = loads(data)
            f = int(res["n_faces"])
            out = [decode_answer(v, f) for v in res["views"]], decode_answer(res["queries"], f)
        else:
            sizes = [int(v) for v in headers.get(H_VIEWS_ROWS, "").split(",") if v]
            out = split_rows(decode_binary(data, int(headers[H_N_FACES])), sizes)  # in place: a fresh bytearray
        n = sum(len(v) for v in out[0]) + len(out[1])
        with self._stats_lock:
            self._stats.misses += n
            self._stats.render_calls += 1
            self._stats.render_seconds += time.perf_counter() - t0
        return out

    def _max_rows(self, scenario: str | None) -> int:
        """Views the service takes in one request (its ``max_queries_per_request``)."""
        return max(1, int(self.describe(scenario)["limits"]["max_queries_per_request"]))

    def _chunked(self, make: Any, n: int, scenario: str | None) -> np.ndarray:
        """``make(a, b)`` (the views of rows ``a..b-1``) answered in requests of at most
        :meth:`_max_rows` rows, concatenated in order; one request when they fit."""
        step = self._max_rows(scenario)
        if n <= step:
            return self.query([make(0, n)], scenario=scenario)[0][0]
        return np.concatenate([self.query([make(a, min(a + step, n))], scenario=scenario)[0][0]
                               for a in range(0, n, step)])

    def densities(self, robot: int | CameraLike, states: Any, inside: str = "blind",
                  scenario: str | None = None, actors: Any = None, altitude: Any = None) -> np.ndarray:
        """``(n, n_faces) float32`` px/m^2 seen by ``robot``'s camera (or a Camera) from discrete
        states ``(n, 4)`` x, y, heading, t: as ``RewardOracle.densities``. ``inside``: only
        ``"blind"`` (``ValueError`` otherwise). ``actors``: ``(n_actors, 3)`` x, y, theta drawn
        for every row instead of the trajectories (the service checks them: 422 naming the entry),
        or ``(n, n_actors, 3)``, one pose set per row (one request per distinct set).
        ``altitude`` (m, or an ``(n,)`` array: one per row): the states at that altitude, asked as
        their poses (the same answer: :func:`~greedy_perspectives.camera.cell_poses`)."""
        _check_inside(inside)
        rows = rows_of(states, 4, "states", "x, y, heading, t")
        z = None if altitude is None else np.asarray(altitude, dtype=np.float64)
        if z is not None and z.shape not in ((), (len(rows),)):
            raise ValueError(f"altitude must be a number or one per state (shape ({len(rows)},)), got shape {z.shape}")
        if actors is not None and np.ndim(actors) == 3:  # one pose set per row: one request per set
            per_row = np.asarray(actors, dtype=np.float64)
            if len(per_row) != len(rows) or not len(rows):
                raise ValueError(f"actors must be one (n_actors, 3) set per state ({len(rows)} of them, at least "
                                 f"one); got shape {per_row.shape}")
            return by_row_set(per_row.reshape(len(rows), -1), lambda sel, a: self.densities(
                robot, rows[sel], inside, scenario, a.reshape(per_row.shape[1:]),
                None if z is None or z.ndim == 0 else z[sel]))
        if z is not None:
            grid = self.describe(scenario)
            poses = cell_poses(grid["grid"]["cell_size"], grid["motion"]["headings"], rows, z)
            return self.densities_at(robot, np.column_stack([poses, rows[:, 3]]), None, inside, scenario, actors)
        return self._chunked(lambda s, e: StateViews(robot, rows[s:e], actors=actors), len(rows), scenario)

    def densities_at(self, camera: CameraLike, poses: Any, t: int | None = None, inside: str = "blind",
                     scenario: str | None = None, actors: Any = None) -> np.ndarray:
        """``(n, n_faces) float32`` px/m^2 seen by ``camera`` (a robot index, a Camera or a mapping)
        from poses ``(n, 4)`` x, y, z, yaw at step ``t`` (or ``(n, 5)`` rows with their own t):
        as ``RewardOracle.densities_at``. ``inside``: only ``"blind"`` (``ValueError`` otherwise).
        ``actors``: as for :meth:`densities`."""
        _check_inside(inside)
        rows = PoseViews(camera, poses, t).array()  # (n, 5) x, y, z, yaw, t
        return self._chunked(lambda s, e: PoseViews(camera, rows[s:e], actors=actors), len(rows), scenario)

    # -- rewards --------------------------------------------------------------------------------

    def view_reward(self, views: Sequence[Views], prior: Any = None, scenario: str | None = None) -> ViewReward:
        """Reward, per-step coverage and (on top of ``prior (horizon, n_faces)``) marginal gains of a
        set of views, e.g. several robots at one step or whole trajectories."""
        name = self.scenario(scenario)
        body: dict[str, Any] = {"views": [v.to_json(self.rows == "binary") for v in views],
                                "format": "base64" if self.format == "binary" else self.format}
        if prior is not None:
            body["prior"] = np.asarray(prior, dtype=np.float64).tolist()
        return ViewReward.from_json(self._json("POST", f"/scenarios/{name}/view-reward", body))

    def marginal_gain(self, views: Sequence[Views], prior: Any, scenario: str | None = None) -> np.ndarray:
        """``(n,) float64`` gain of each view alone on top of ``prior (horizon, n_faces)`` (all
        groups' views one after another): as ``RewardOracle.marginal_gain`` per view."""
        gains = self.view_reward(views, prior, scenario).view_gains
        return np.concatenate(gains) if gains else np.zeros(0)

    # -- images ---------------------------------------------------------------------------------

    def image_png(self, camera: CameraLike, t: int, *, state: Sequence[int] | None = None,
                  pose: Sequence[float] | None = None, scale: float = 1.0, scenario: str | None = None) -> bytes:
        """PNG bytes of the first-person view from a discrete ``state`` or a continuous ``pose``."""
        name = self.scenario(scenario)
        body: dict[str, Any] = {"camera": camera_json(camera), "t": int(t), "scale": float(scale)}
        if state is not None:
            body["state"] = [int(v) for v in state]
        if pose is not None:
            body["pose"] = [float(v) for v in pose]
        return self.request("POST", f"/scenarios/{name}/image", body)[2]

    def image(self, camera: CameraLike, t: int, *, state: Sequence[int] | None = None,
              pose: Sequence[float] | None = None, scale: float = 1.0, scenario: str | None = None) -> np.ndarray:
        """``(height, width, 3) uint8`` first-person view (see :meth:`image_png`)."""
        return decode_png(self.image_png(camera, t, state=state, pose=pose, scale=scale, scenario=scenario))
