"""A small typed client of the reward-oracle service (``greedy-perspectives serve``; docs/service.md).

Standard library only (``http.client``, ``json``) plus numpy, so a planner can use the oracle
without the renderer or GL. The calls mirror :class:`~greedy_perspectives.oracle.RewardOracle`:

- :meth:`OracleClient.densities` ``(robot, states (n, 4) x, y, heading, t)`` and
  :meth:`OracleClient.densities_at` ``(camera, poses (n, 4) x, y, z, yaw, t)`` return
  ``(n, n_faces) float32`` px/m^2, bit-equal to the in-process oracle's;
- :meth:`OracleClient.view_reward` and :meth:`OracleClient.marginal_gain` evaluate a set of views
  (:class:`StateViews` / :class:`PoseViews`) on the server, optionally on top of prior coverage;
- :meth:`OracleClient.describe` and :meth:`OracleClient.image` give the scenario and a rendered view.

Every refusal raises :class:`ServiceError` carrying the HTTP status, the field and the message.
One client may be shared by threads: each thread keeps its own keep-alive connection.
"""

from __future__ import annotations

import base64
import http.client
import json
import socket
import struct
import threading
import zlib
from dataclasses import dataclass, fields, is_dataclass
from typing import Any, Mapping, Sequence, Union
from urllib.parse import urlsplit

import numpy as np

__all__ = ["OracleClient", "ServiceError", "StateViews", "PoseViews", "ViewReward", "decode_png"]

CameraLike = Union[int, Mapping[str, Any], Any]  # a robot index, a mapping, or a scenario.Camera

try:  # optional (the service extra has it): encodes numpy rows ten times faster than json
    import orjson as _orjson
except ImportError:  # pragma: no cover - the stdlib path below
    _orjson = None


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


def loads(data: bytes) -> Any:
    return _orjson.loads(data) if _orjson is not None else json.loads(data)


class ServiceError(Exception):
    """The service refused a request (or could not be reached: ``status`` 0)."""

    def __init__(self, status: int, field: str, message: str):
        super().__init__(f"HTTP {status}: {message}" if status else message)
        self.status, self.field, self.message = status, field, message


def _camera_json(camera: CameraLike) -> Any:
    """A robot index stays an int; a :class:`~greedy_perspectives.scenario.Camera` or a mapping
    becomes the inline camera object."""
    if isinstance(camera, (int, np.integer)) and not isinstance(camera, bool):
        return int(camera)
    if is_dataclass(camera):
        return {f.name: getattr(camera, f.name) for f in fields(camera)}
    if isinstance(camera, Mapping):
        return {k: v for k, v in camera.items() if k != "render_size"}
    raise TypeError(f"camera must be a robot index, a Camera or a mapping, got {camera!r}")


@dataclass(frozen=True)
class StateViews:
    """Views of ``robot`` (an index) or ``camera`` from discrete states ``(n, 4)`` x, y, heading, t."""

    states: Any
    robot: int | None = None
    camera: CameraLike | None = None

    def to_json(self, binary: bool = False) -> dict:
        """The view group of a request: rows as a JSON array, or (``binary``) as base64 of
        little-endian int32 (the fast form; values outside int32 go as JSON, for the server to name)."""
        a = np.asarray(self.states)
        if a.size and not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"states must be integers x, y, heading, t; got dtype {a.dtype}")
        rows = a.reshape(-1, 4)
        who = {"robot": int(self.robot)} if self.robot is not None else {"camera": _camera_json(self.camera)}
        if binary and (not rows.size or (rows.min() >= -2 ** 31 and rows.max() < 2 ** 31)):
            return {**who, "states": _binary(rows, "<i4", "int32")}
        return {**who, "states": np.ascontiguousarray(rows, dtype=np.int64)}


@dataclass(frozen=True)
class PoseViews:
    """Views of ``camera`` (a robot index, a Camera or a mapping) from continuous poses ``(n, 5)``
    x, y, z, yaw, t (or ``(n, 4)`` poses with one step ``t``)."""

    poses: Any
    camera: CameraLike = 0
    t: int | None = None

    def array(self) -> np.ndarray:
        """``(n, 5) float64`` rows x, y, z, yaw, t (t checked to be integers)."""
        p = np.asarray(self.poses, dtype=np.float64)
        p = p.reshape(-1, p.shape[-1] if p.ndim else 1)
        if self.t is not None:
            if p.shape[1] != 4:
                raise ValueError(f"with t, poses must be (n, 4) x, y, z, yaw; got shape {p.shape}")
            return np.concatenate([p, np.full((len(p), 1), float(int(self.t)))], axis=1)
        if p.shape[1] != 5:
            raise ValueError(f"poses must be (n, 5) x, y, z, yaw, t (or give t); got shape {p.shape}")
        if not np.array_equal(p[:, 4].astype(np.int64), p[:, 4]):
            raise ValueError("poses: the time step column must hold integers")
        return p

    def rows(self) -> list:
        p = np.asarray(self.poses, dtype=np.float64)
        p = p.reshape(-1, p.shape[-1] if p.ndim else 1)
        if self.t is not None:
            if p.shape[1] != 4:
                raise ValueError(f"with t, poses must be (n, 4) x, y, z, yaw; got shape {p.shape}")
            steps = np.full(len(p), int(self.t), dtype=np.int64)
        else:
            if p.shape[1] != 5:
                raise ValueError(f"poses must be (n, 5) x, y, z, yaw, t (or give t); got shape {p.shape}")
            steps = p[:, 4].astype(np.int64)
            if not np.array_equal(steps, p[:, 4]):
                raise ValueError("poses: the time step column must hold integers")
        # an object array keeps x, y, z, yaw floats and t an integer in JSON
        out = np.empty((len(p), 5), dtype=object)
        out[:, :4] = p[:, :4]
        out[:, 4] = steps
        return out.tolist()

    def to_json(self, binary: bool = False) -> dict:
        """The view group of a request: rows as a JSON array, or (``binary``) as base64 of
        little-endian float64 ``(n, 5)`` (the fast form; exact, NaN included for the server to name)."""
        if binary:
            return {"camera": _camera_json(self.camera), "poses": _binary(self.array(), "<f8", "float64")}
        return {"camera": _camera_json(self.camera), "poses": self.rows()}


Views = Union[StateViews, PoseViews]


def _binary(rows: np.ndarray, dtype: str, name: str) -> dict:
    """The service's binary array object: ``{"dtype", "shape", "base64"}`` of little-endian rows."""
    a = np.ascontiguousarray(rows, dtype=dtype)
    return {"dtype": name, "shape": list(a.shape), "base64": base64.b64encode(a.data).decode("ascii")}


@dataclass(frozen=True)
class ViewReward:
    """The answer of :meth:`OracleClient.view_reward` (paper eqs. view_reward and sequential).

    ``coverage (horizon, n_faces)``: the views' summed densities per step; ``reward`` = sum of
    ``step_rewards`` = sum_t sum_f sqrt(coverage); ``marginal_gain`` = sum of ``step_gains`` =
    sum sqrt(prior + coverage) - sqrt(prior); ``view_gains[g][i]``: view i of group g alone on
    top of the prior (its own reward when there is none)."""

    reward: float
    step_rewards: np.ndarray
    marginal_gain: float
    step_gains: np.ndarray
    view_gains: list[np.ndarray]
    coverage: np.ndarray


def _decode_array(obj: Any, n_faces: int | None = None) -> np.ndarray:
    if isinstance(obj, dict):
        data = base64.b64decode(obj["base64"])
        return np.frombuffer(data, dtype="<f4").reshape(obj["shape"]).astype(np.float32)
    a = np.asarray(obj, dtype=np.float32)
    return a.reshape(-1, n_faces) if n_faces is not None and a.size == 0 else a


def decode_png(data: bytes) -> np.ndarray:
    """``(height, width, 3) uint8`` of the service's PNGs (8-bit RGB, filter 0, as ``encode_png`` writes)."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG")
    pos, idat, w, h = 8, [], 0, 0
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        tag, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        if tag == b"IHDR":
            w, h, depth, colour = struct.unpack(">IIBB", body[:10])
            if (depth, colour) != (8, 2):
                raise ValueError("expected an 8-bit RGB PNG")
        elif tag == b"IDAT":
            idat.append(body)
        pos += 12 + length
    raw = np.frombuffer(zlib.decompress(b"".join(idat)), dtype=np.uint8).reshape(h, 1 + 3 * w)
    if raw[:, 0].any():
        raise ValueError("PNG row filters other than 0 are not supported")
    return raw[:, 1:].reshape(h, w, 3).copy()


def _read(resp: http.client.HTTPResponse) -> bytes | bytearray:
    """The whole body: with a Content-Length, read into one preallocated ``bytearray``."""
    length = resp.getheader("Content-Length")
    if length is None or resp.chunked:
        return resp.read()
    buf = bytearray(int(length))
    view, got = memoryview(buf), 0
    while got < len(buf):
        n = resp.readinto(view[got:])
        if not n:
            raise http.client.IncompleteRead(bytes(view[:got]), len(buf) - got)
        got += n
    resp.read()  # lets http.client finish the response (keep-alive)
    return buf


class _Connection(http.client.HTTPConnection):
    """Keep-alive connection with Nagle off: http.client sends the headers and the body in two
    writes, and Nagle plus delayed ACKs would hold the second one back."""

    def connect(self) -> None:
        super().connect()
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)


class _TLSConnection(http.client.HTTPSConnection):
    def connect(self) -> None:
        super().connect()
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)


FORMATS = ("binary", "base64", "json")
ROWS = ("binary", "json")


class OracleClient:
    """Client of one service at ``url``; ``scenario`` is the default for every call (needed when
    the service loads several). ``format``: how answers come back: ``binary`` (raw float32, the
    fastest; ``view_reward`` then uses base64), ``base64`` (exact float32 inside JSON) or ``json``.
    ``rows``: how view rows are sent: ``binary`` (base64 arrays, the fastest) or ``json`` arrays."""

    def __init__(self, url: str = "http://127.0.0.1:8765", scenario: str | None = None, timeout: float = 300.0,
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

    # -- HTTP -----------------------------------------------------------------------------------

    def _connection(self) -> http.client.HTTPConnection:
        conn = getattr(self._local, "conn", None)
        if conn is None:
            cls = _TLSConnection if self._https else _Connection
            conn = cls(self._host, self._port, timeout=self.timeout)
            self._local.conn = conn
        return conn

    def close(self) -> None:
        """Close this thread's connection (others close when their threads end)."""
        conn = getattr(self._local, "conn", None)
        if conn is not None:
            conn.close()
            self._local.conn = None

    def __enter__(self) -> "OracleClient":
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
                data = _read(resp)
                break
            except (http.client.RemoteDisconnected, ConnectionResetError, BrokenPipeError,
                    http.client.CannotSendRequest, http.client.BadStatusLine) as exc:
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

    def face_areas(self, scenario: str | None = None) -> np.ndarray:
        return np.array([f["area"] for f in self.describe(scenario)["faces"]], dtype=np.float64)

    def face_actor(self, scenario: str | None = None) -> np.ndarray:
        return np.array([f["actor"] for f in self.describe(scenario)["faces"]], dtype=np.int64)

    # -- densities ------------------------------------------------------------------------------

    def query(self, views: Sequence[Views] = (), queries: Sequence[Mapping[str, Any]] = (),
              scenario: str | None = None) -> tuple[list[np.ndarray], np.ndarray]:
        """Densities of view groups and of query objects in one request: ``([(n_g, F)], (m, F))``."""
        name = self.scenario(scenario)
        binary = self.rows == "binary"
        body = {"views": [v.to_json(binary) for v in views], "queries": list(queries), "format": self.format}
        _, headers, data = self._request("POST", f"/scenarios/{name}/densities", body)
        if self.format != "binary":
            res = loads(data)
            f = int(res["n_faces"])
            return [_decode_array(v, f) for v in res["views"]], _decode_array(res["queries"], f)
        f = int(headers["X-N-Faces"])
        sizes = [int(v) for v in headers.get("X-Views-Rows", "").split(",") if v]
        out = np.frombuffer(data, dtype="<f4").reshape(-1, f)  # in place: data is a fresh bytearray
        if out.dtype != np.float32:  # pragma: no cover - big-endian machines
            out = out.astype(np.float32)
        bounds = np.cumsum([0] + sizes)
        return [out[a:b] for a, b in zip(bounds[:-1], bounds[1:])], out[bounds[-1]:]

    def densities(self, robot: int | CameraLike, states: Any, scenario: str | None = None) -> np.ndarray:
        """``(n, n_faces) float32`` px/m^2 seen by ``robot``'s camera (or a Camera) from discrete
        states ``(n, 4)`` x, y, heading, t: as ``RewardOracle.densities``."""
        views = StateViews(states, robot=robot) if isinstance(robot, (int, np.integer)) else \
            StateViews(states, camera=robot)
        return self.query([views], scenario=scenario)[0][0]

    def densities_at(self, camera: CameraLike, poses: Any, t: int | None = None,
                     scenario: str | None = None) -> np.ndarray:
        """``(n, n_faces) float32`` px/m^2 seen by ``camera`` (a robot index, a Camera or a mapping)
        from poses ``(n, 4)`` x, y, z, yaw at step ``t`` (or ``(n, 5)`` rows with their own t)."""
        return self.query([PoseViews(poses, camera, t)], scenario=scenario)[0][0]

    # -- rewards --------------------------------------------------------------------------------

    def view_reward(self, views: Sequence[Views], prior: Any = None, scenario: str | None = None) -> ViewReward:
        """Reward, per-step coverage and (on top of ``prior (horizon, n_faces)``) marginal gains of a
        set of views, e.g. several robots at one step or whole trajectories."""
        name = self.scenario(scenario)
        body: dict[str, Any] = {"views": [v.to_json(self.rows == "binary") for v in views],
                                "format": "base64" if self.format == "binary" else self.format}
        if prior is not None:
            body["prior"] = np.asarray(prior, dtype=np.float64).tolist()
        r = self._json("POST", f"/scenarios/{name}/view-reward", body)
        return ViewReward(reward=float(r["reward"]), step_rewards=np.asarray(r["step_rewards"], dtype=np.float64),
                          marginal_gain=float(r["marginal_gain"]),
                          step_gains=np.asarray(r["step_gains"], dtype=np.float64),
                          view_gains=[np.asarray(g, dtype=np.float64) for g in r["view_gains"]],
                          coverage=_decode_array(r["coverage"]).astype(np.float64))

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
        body: dict[str, Any] = {"camera": _camera_json(camera), "t": int(t), "scale": float(scale)}
        if state is not None:
            body["state"] = [int(v) for v in state]
        if pose is not None:
            body["pose"] = [float(v) for v in pose]
        return self.request("POST", f"/scenarios/{name}/image", body)[2]

    def image(self, camera: CameraLike, t: int, *, state: Sequence[int] | None = None,
              pose: Sequence[float] | None = None, scale: float = 1.0, scenario: str | None = None) -> np.ndarray:
        """``(height, width, 3) uint8`` first-person view (see :meth:`image_png`)."""
        return decode_png(self.image_png(camera, t, state=state, pose=pose, scale=scale, scenario=scenario))
