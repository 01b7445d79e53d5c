"""The service's wire format: one array codec, used by the client and by the service.

Standard library and numpy only, so :mod:`greedy_perspectives.client` can import it without the
renderer, GL, YAML or the web stack (docs/service.md, "Conventions").

An array travels in one of three forms:

- **JSON**: nested arrays of numbers. A float32 answer is written by the service with orjson in
  its shortest exact form, so reading it back as float32 gives the same bits.
- **base64**: the object ``{"dtype": D, "shape": [n, cols], "base64": B}``, ``B`` the standard
  base64 alphabet, padded, of the little-endian row-major bytes. ``D`` is one of :data:`DTYPES`:
  ``int32`` (discrete state rows ``x, y, heading, t``), ``float64`` (pose rows ``x, y, z, yaw,
  t``) or ``float32`` (answers, px/m^2). Exact in every case.
- **binary**: a densities answer whose body is the raw little-endian float32 rows (every view
  group's rows, then the query objects'), ``application/octet-stream``, with the sizes in the
  headers :data:`H_N_FACES`, :data:`H_VIEWS_ROWS` and :data:`H_QUERIES_ROWS`.

Decoding never guesses: :func:`decode_array` with ``validate=True`` (what the service does with
what clients send) checks the alphabet, the padding and that the byte length matches ``shape``
and ``dtype``, raising :class:`WireError` naming the key at fault.

On top of the codec, the values a client writes and reads: :class:`StateViews` / :class:`PoseViews`
(a request's view groups; :func:`camera_json` names a camera), :class:`ViewReward` (the
view-reward answer) and :func:`decode_png` (the image answer, as ``render.png.encode_png``
writes it). The service reads the same JSON with its own pydantic models (``service.schema``).
"""

from __future__ import annotations

import base64
import binascii
import struct
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, is_dataclass
from typing import Any, Union

import numpy as np

__all__ = ["DEFAULT_PORT", "DEFAULT_URL", "DTYPES", "H_N_FACES", "H_VIEWS_ROWS",
           "H_QUERIES_ROWS", "WireError", "encode_array", "decode_array", "encode_answer", "decode_answer",
           "decode_binary", "binary_answer", "split_rows", "CameraLike", "camera_json", "StateViews", "PoseViews",
           "Views", "ViewReward", "decode_png"]

#: TCP port of ``greedy-perspectives serve`` unless told otherwise (the CLI's ``--port`` default,
#: the client's default URL); the one definition, re-exported by ``service.limits``.
DEFAULT_PORT = 8765
#: Where :class:`~greedy_perspectives.client.OracleClient` looks by default.
DEFAULT_URL = f"http://127.0.0.1:{DEFAULT_PORT}"

#: Wire name of each dtype -> its little-endian numpy type.
DTYPES: Mapping[str, np.dtype] = {"int32": np.dtype("<i4"), "float64": np.dtype("<f8"),
                                  "float32": np.dtype("<f4")}
#: Headers of a binary densities answer: faces per row, rows of each view group (comma
#: separated, in request order), rows of the query objects.
H_N_FACES = "X-N-Faces"
H_VIEWS_ROWS = "X-Views-Rows"
H_QUERIES_ROWS = "X-Queries-Rows"


class WireError(ValueError):
    """An array object that does not decode: ``key`` is the key at fault (``base64``, ``dtype``
    or ``shape``) and ``message`` says what was wrong, without the key (callers prefix their path)."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key, self.message = key, message


def encode_array(a: Any, dtype: str) -> dict[str, Any]:
    """The base64 form of ``a`` as ``dtype`` (one of :data:`DTYPES`), row-major little-endian.

    ``a``: any array-like; values are converted with numpy's usual casting (the caller checks the
    range first when it matters, e.g. states outside int32)."""
    arr = np.ascontiguousarray(a, dtype=DTYPES[dtype])
    return {"dtype": dtype, "shape": list(arr.shape), "base64": base64.b64encode(arr.data).decode("ascii")}


def decode_array(obj: Mapping[str, Any], validate: bool = False) -> np.ndarray:
    """The array of a base64 object ``{"dtype", "shape", "base64"}``: read-only, little-endian,
    shape ``shape``.

    ``validate``: reject characters outside the alphabet and bad padding (for input from others;
    answers of the service need no check). Raises :class:`WireError` (key ``dtype``, ``shape`` or
    ``base64``) for an unknown dtype, a bad shape, text that is not base64, or a byte length that
    does not match ``shape`` and ``dtype``."""
    name = str(obj.get("dtype"))
    if name not in DTYPES:
        raise WireError("dtype", f"must be one of {', '.join(DTYPES)}, got {obj.get('dtype')!r}")
    dtype = DTYPES[name]
    shape = [int(v) for v in obj.get("shape", ())]
    if any(v < 0 for v in shape):
        raise WireError("shape", f"entries must be >= 0, got {shape}")
    try:
        raw = base64.b64decode(obj.get("base64", ""), validate=validate)
    except (binascii.Error, ValueError) as exc:
        raise WireError("base64", f"not valid base64 ({exc})") from None
    need = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    if len(raw) != need:
        dims = ", ".join(map(str, shape))
        raise WireError("base64", f"decodes to {len(raw)} bytes; shape [{dims}] of {name} needs {need}")
    return np.frombuffer(raw, dtype=dtype).reshape(shape)


def encode_answer(a: np.ndarray, fmt: str) -> Any:
    """An answer array in form ``fmt``: ``json`` gives the float32 array itself (for orjson's
    numpy serialisation, which writes each value in its shortest exact form), ``base64`` the
    float32 base64 object."""
    arr = np.ascontiguousarray(a, dtype=np.float32)
    return encode_array(arr, "float32") if fmt == "base64" else arr


def decode_answer(obj: Any, n_faces: int | None = None) -> np.ndarray:
    """A float32 answer from its JSON or base64 form (a fresh, writable array). ``n_faces``
    gives an empty JSON answer (``[]``) its shape ``(0, n_faces)``."""
    if isinstance(obj, Mapping):
        return decode_array(obj).astype(np.float32)
    a = np.asarray(obj, dtype=np.float32)
    return a.reshape(-1, n_faces) if n_faces is not None and a.size == 0 else a


def binary_answer(a: np.ndarray) -> tuple[memoryview, int]:
    """``(body, n_faces)`` of the binary form of an ``(n, n_faces)`` answer: its little-endian
    float32 bytes, without a copy when it already is one."""
    arr = np.ascontiguousarray(a, dtype="<f4")
    return memoryview(arr.reshape(-1).view(np.uint8)), int(arr.shape[1])  # type: ignore[arg-type]


def decode_binary(data: bytes | bytearray | memoryview, n_faces: int) -> np.ndarray:
    """``(n, n_faces) float32`` rows of a binary answer body; uses ``data`` in place (so a
    ``bytearray`` gives a writable array without a copy)."""
    out = np.frombuffer(data, dtype="<f4").reshape(-1, n_faces)
    if out.dtype != np.float32:  # pragma: no cover - big-endian machines
        out = out.astype(np.float32)
    return out


def split_rows(a: np.ndarray, sizes: Sequence[int]) -> tuple[list[np.ndarray], np.ndarray]:
    """``([rows of group g], rest)``: ``a``'s rows cut into consecutive groups of ``sizes`` rows
    (views) and what follows them (queries); views of ``a``, no copies."""
    bounds = np.cumsum([0, *sizes])
    return [a[s:e] for s, e in zip(bounds[:-1], bounds[1:])], a[bounds[-1]:]


# ----------------------------------------------------------------------------------------------
# View groups as a client writes them, the view-reward answer as it reads it, and the image answer
# ----------------------------------------------------------------------------------------------

#: A robot index, a mapping of camera fields, or a :class:`~greedy_perspectives.scenario.Camera`.
CameraLike = Union[int, Mapping[str, Any], Any]  # noqa: UP007 - a runtime alias (Any | ... is not allowed)


def camera_json(camera: CameraLike) -> Any:
    """A camera as a request names it: a robot index stays an int; a
    :class:`~greedy_perspectives.scenario.Camera` or a mapping becomes the inline camera object."""
    if isinstance(camera, (int, np.integer)) and not isinstance(camera, bool):
        return int(camera)
    if is_dataclass(camera) and not isinstance(camera, type):
        return {f.name: getattr(camera, f.name) for f in fields(camera)}
    if isinstance(camera, Mapping):
        return {k: v for k, v in camera.items() if k != "render_size"}
    raise TypeError(f"camera must be a robot index, a Camera or a mapping, got {camera!r}")




def _is_camera(v: Any) -> bool:
    """Whether ``v`` can name a camera (a robot index, a mapping or a Camera), not rows of views."""
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return True
    return isinstance(v, Mapping) or (is_dataclass(v) and not isinstance(v, type))


def rows_of(values: Any, width: int, name: str, what: str) -> np.ndarray:
    """``values`` as an ``(n, width)`` array, else ``ValueError`` naming the argument ``name``
    and the columns ``what`` (a single row of ``width`` values is one view)."""
    a = np.asarray(values)
    if a.ndim == 1 and a.size == width:
        a = a[None]
    if a.ndim != 2 or a.shape[1] != width:
        raise ValueError(f"{name} must be (n, {width}) rows {what}; got shape {a.shape}")
    return a


def _order_error(cls: str, first: str, second: str, got: Any) -> TypeError:
    return TypeError(f"{cls}({first}, {second}): the first argument is the {first} (a robot index, a Camera or "
                     f"a mapping), as in OracleClient.densities(robot, states); got {type(got).__name__} "
                     f"{np.asarray(got).shape if not isinstance(got, Mapping) else ''}".rstrip())


@dataclass(frozen=True, init=False)
class StateViews:
    """Views of ``robot`` (an index, or a Camera/mapping) from discrete states ``(n, 4)`` x, y,
    heading, t: ``StateViews(robot, states)``, the argument order of
    ``OracleClient.densities(robot, states)``; ``StateViews(camera=c, states=s)`` names the camera."""

    robot: int | None
    states: Any
    camera: CameraLike | None
    actors: Any  # (n_actors, 3) x, y, theta drawn for every row instead of the trajectories

    def __init__(self, robot: CameraLike | None = None, states: Any = None, *, camera: CameraLike | None = None,
                 actors: Any = None):
        if robot is not None and not _is_camera(robot):
            raise _order_error("StateViews", "robot", "states", robot)
        if robot is not None and not isinstance(robot, (int, np.integer)):
            robot, camera = None, robot  # a Camera or a mapping given first
        if (robot is None) == (camera is None):
            raise TypeError("StateViews needs exactly one of robot (an index) and camera")
        if states is None:
            raise TypeError("StateViews needs states: (n, 4) rows x, y, heading, t")
        object.__setattr__(self, "robot", robot)
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "camera", camera)
        object.__setattr__(self, "actors", actors)

    def to_json(self, binary: bool = False) -> dict[str, Any]:
        """The view group of a request: rows as a JSON array, or (``binary``) as base64 of
        little-endian int32 (the fast form; values outside int32 go as JSON, for the server to name)."""
        a = np.asarray(self.states)
        if a.size and not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"states must be integers x, y, heading, t; got dtype {a.dtype}")
        rows = rows_of(a, 4, "states", "x, y, heading, t") if a.size else a.reshape(0, 4)
        who: dict[str, Any] = ({"robot": int(self.robot)} if self.robot is not None
                               else {"camera": camera_json(self.camera)})
        if self.actors is not None:
            who["actors"] = np.asarray(self.actors, dtype=np.float64).tolist()
        if binary and (not rows.size or (rows.min() >= -2 ** 31 and rows.max() < 2 ** 31)):
            return {**who, "states": encode_array(rows, "int32")}
        return {**who, "states": np.ascontiguousarray(rows, dtype=np.int64)}


@dataclass(frozen=True, init=False)
class PoseViews:
    """Views of ``camera`` (a robot index, a Camera or a mapping) from continuous poses ``(n, 5)``
    x, y, z, yaw, t (or ``(n, 4)`` poses with one step ``t``): ``PoseViews(camera, poses, t)``, the
    argument order of ``OracleClient.densities_at(camera, poses, t)``."""

    camera: CameraLike
    poses: Any
    t: int | None
    actors: Any  # (n_actors, 3) x, y, theta drawn for every row instead of the trajectories

    def __init__(self, camera: CameraLike = 0, poses: Any = None, t: int | None = None, *, actors: Any = None):
        if not _is_camera(camera):
            raise _order_error("PoseViews", "camera", "poses", camera)
        if poses is None:
            raise TypeError("PoseViews needs poses: (n, 5) rows x, y, z, yaw, t, or (n, 4) with t")
        object.__setattr__(self, "camera", camera)
        object.__setattr__(self, "poses", poses)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "actors", actors)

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
        """The rows as JSON lists: x, y, z, yaw floats and t an integer."""
        p = self.array()
        out = np.empty((len(p), 5), dtype=object)  # an object array keeps t an integer in JSON
        out[:, :4] = p[:, :4]
        out[:, 4] = p[:, 4].astype(np.int64)
        return out.tolist()

    def to_json(self, binary: bool = False) -> dict[str, Any]:
        """The view group of a request: rows as a JSON array, or (``binary``) as base64 of
        little-endian float64 ``(n, 5)`` (the fast form; exact, NaN included for the server to name)."""
        who: dict[str, Any] = {"camera": camera_json(self.camera)}
        if self.actors is not None:
            who["actors"] = np.asarray(self.actors, dtype=np.float64).tolist()
        if binary:
            return {**who, "poses": encode_array(self.array(), "float64")}
        return {**who, "poses": self.rows()}


#: A view group of a request.
Views = StateViews | PoseViews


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

    @classmethod
    def from_json(cls, r: Mapping[str, Any]) -> ViewReward:
        """The answer of ``POST /scenarios/{scenario}/view-reward`` (``coverage`` in any form)."""
        return cls(reward=float(r["reward"]), step_rewards=np.asarray(r["step_rewards"], dtype=np.float64),
                   marginal_gain=float(r["marginal_gain"]), step_gains=np.asarray(r["step_gains"], dtype=np.float64),
                   view_gains=[np.asarray(g, dtype=np.float64) for g in r["view_gains"]],
                   coverage=decode_answer(r["coverage"]).astype(np.float64))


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
