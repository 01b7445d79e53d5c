"""The cached reward oracle: pixel densities per actor face for any camera pose and time step.

``RewardOracle(scenario)`` answers

- :meth:`~RewardOracle.densities` for discrete states ``(x, y, heading, t)`` of a robot, and
- :meth:`~RewardOracle.densities_at` for continuous poses ``(x, y, z, yaw)`` of any camera,

as ``(n, n_faces) float32`` arrays in px/m^2: ``count(f) / render_scale**2 / area(f)`` (paper eq.
pixels; REFERENCE.md "Rendering"). :func:`view_reward` is paper eq. (view_reward) summed over
faces, and :func:`marginal_gain` the gain of a view on top of prior coverage (eq. sequential).

Answers are memoised per camera model and persisted on disk (default
``~/.cache/greedy-perspectives``, or ``$GREEDY_PERSPECTIVES_CACHE``), under a key that hashes
everything that changes them: the drawn geometry (height map, actor meshes and trajectories),
the camera model (intrinsics, tilt, render scale, near, far), the shader sources and the
renderer version. Robots with the same camera share entries; robots with different cameras (the
shipped tilts 1.2 and 1.4) never do (the authors' cache, keyed by state only, shares them).

On disk every batch of new answers is one chunk file, written to a temporary name and renamed
(atomic), with a SHA-256 of its payload in its header. A truncated or corrupted chunk is reported
once, moved aside and its entries recomputed; a wrong answer is never returned.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .camera import state_poses
from .files import write_bytes_atomic
from .geometry import SceneGeometry
from .scenario import Camera, Scenario

__all__ = ["RewardOracle", "OracleStats", "view_reward", "marginal_gain", "default_cache_dir", "CACHE_ENV",
           "INSIDE_MODES"]

CACHE_ENV = "GREEDY_PERSPECTIVES_CACHE"
#: What a camera inside an obstacle sees: ``blind`` (nothing: the physical answer, the default) or
#: ``near-clip`` (what a plain OpenGL render gives: the near plane cuts a window into the faces
#: around the camera; the authors' renderer, used by ``compat="authors-code"``).
INSIDE_MODES = ("blind", "near-clip")
_MAGIC = b"GPCACHE1\n"
_COMPACT_AT = 64  # chunks per key before they are merged into one on load
# Bump when the renderer's output changes without a shader change.
RENDERER_VERSION = "2"


def default_cache_dir() -> Path:
    """``$GREEDY_PERSPECTIVES_CACHE``, else ``$XDG_CACHE_HOME/greedy-perspectives`` or ``~/.cache/...``."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "greedy-perspectives"


def view_reward(densities: np.ndarray) -> np.ndarray | float:
    """Paper eq. (view_reward) summed over faces: ``sum_f sqrt(sum_i densities[..., i, f])``.

    ``densities``: ``(..., n_robots, n_faces)``; returns ``(...)`` float64 (a float for 2-D input).
    """
    d = np.asarray(densities, dtype=np.float64)
    r = np.sqrt(d.sum(axis=-2)).sum(axis=-1)
    return float(r) if np.ndim(r) == 0 else r


def marginal_gain(densities: np.ndarray, prior: np.ndarray) -> np.ndarray:
    """``(n,) float64`` gain of each view ``densities (n, n_faces)`` on top of ``prior (n_faces,)``:
    ``sum_f sqrt(prior_f + d_f) - sqrt(prior_f)`` (paper eq. sequential)."""
    d = np.asarray(densities, dtype=np.float64)
    p = np.asarray(prior, dtype=np.float64)
    return (np.sqrt(p + d) - np.sqrt(p)).sum(axis=-1)


@dataclass
class OracleStats:
    """Counters of one oracle: states answered from memory, from disk, and rendered."""

    hits: int = 0  # answers found in the cache (memory or loaded from disk)
    misses: int = 0  # answers that had to be rendered
    disk_loaded: int = 0  # entries read from disk chunks
    render_calls: int = 0
    render_seconds: float = 0.0
    corrupt_chunks: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"hits": self.hits, "misses": self.misses, "disk_loaded": self.disk_loaded,
                "render_calls": self.render_calls, "render_seconds": round(self.render_seconds, 6),
                "corrupt_chunks": len(self.corrupt_chunks)}


class _StateTable:
    """Dense memo of one camera's answers for discrete states, plus a dict for continuous poses."""

    def __init__(self, shape: tuple[int, int, int, int], n_faces: int):
        self.values = np.zeros(shape + (n_faces,), dtype=np.float32)  # (T, nx, ny, K, F)
        self.known = np.zeros(shape, dtype=bool)  # (T, nx, ny, K)
        self.poses: dict[bytes, np.ndarray] = {}  # (t, x, y, z, yaw) float64 bytes -> (F,) float32
        self.seen: set[str] = set()  # chunk files already loaded (or written) by this process
        self.key = ""


def _pose_key(t: int, pose: np.ndarray) -> bytes:
    return np.concatenate([[float(t)], np.asarray(pose, dtype=np.float64)]).tobytes()


class RewardOracle:
    """Per-face pixel densities for a scenario's cameras, cached in memory and on disk.

    ``cache_dir``: a folder, ``None`` for :func:`default_cache_dir`, or ``False`` for memory only.
    ``backend`` / ``reduction``: passed to the :class:`~greedy_perspectives.render.Renderer`,
    which is created on the first cache miss and owned by the oracle (close it with
    :meth:`close` or use the oracle as a context manager). ``renderer``: use this renderer
    instead (it must draw the same geometry); the oracle does not close it.
    """

    def __init__(self, scenario: Scenario, cache_dir: str | os.PathLike | None | bool = None,
                 backend: str | None = None, reduction: str = "readback", quiet: bool = False,
                 renderer=None):
        self.scenario = scenario
        self.geometry = SceneGeometry.from_scenario(scenario)
        self.stats = OracleStats()
        self._backend = backend
        self._reduction = reduction
        self._renderer = renderer
        self._owns_renderer = renderer is None
        if renderer is not None and renderer.geometry.digest() != self.geometry.digest():
            raise ValueError("the given renderer draws a different scene")
        self._quiet = quiet
        if cache_dir is False:
            self.cache_dir: Path | None = None
        elif cache_dir is None or cache_dir is True:
            self.cache_dir = default_cache_dir()
        else:
            self.cache_dir = Path(cache_dir)
        self._tables: dict[str, _StateTable] = {}
        self._geometry_digest = self.geometry.digest()
        from .render.renderer import shader_digest

        self._shader_digest = shader_digest()
        nx, ny = scenario.world.shape
        self._shape = (scenario.horizon, nx, ny, scenario.motion.headings)
        self._chunk_counter = 0

    # -- properties -----------------------------------------------------------------------------

    @property
    def n_faces(self) -> int:
        return self.geometry.n_faces

    @property
    def face_areas(self) -> np.ndarray:
        """``(n_faces,) float64`` m^2."""
        return self.geometry.face_areas

    @property
    def face_actor(self) -> np.ndarray:
        """``(n_faces,) int64`` actor index of each face."""
        return self.geometry.face_actor

    @property
    def renderer(self):
        """The oracle's renderer (created on first use)."""
        if self._renderer is None:
            from .render.renderer import Renderer

            self._renderer = Renderer(self.geometry, backend=self._backend, reduction=self._reduction)
            self._owns_renderer = True
        return self._renderer

    def camera_of(self, robot: int | Camera) -> Camera:
        if isinstance(robot, Camera):
            return robot
        if isinstance(robot, (int, np.integer)) and not isinstance(robot, bool) and 0 <= robot < self.scenario.n_robots:
            return self.scenario.robots[int(robot)].camera
        raise ValueError(f"robot must be an index in 0..{self.scenario.n_robots - 1} or a Camera, got {robot!r}")

    def camera_key(self, camera: Camera, inside: str = "blind") -> str:
        """The cache key of ``camera`` in this scenario: a SHA-256 of everything that changes answers."""
        if inside not in INSIDE_MODES:
            raise ValueError(f"inside must be one of {INSIDE_MODES}, got {inside!r}")
        desc = {
            "version": RENDERER_VERSION,
            "geometry": self._geometry_digest,
            "shaders": self._shader_digest,
            "camera": [camera.focal, camera.width, camera.height, camera.tilt, camera.render_scale,
                       camera.near, camera.far],
            "grid": [self.scenario.world.grid_size, self.scenario.world.flight_altitude,
                     self.scenario.motion.headings],
        }
        if inside != "blind":
            desc["inside"] = inside
        return hashlib.sha256(json.dumps(desc, sort_keys=True).encode()).hexdigest()

    # -- queries --------------------------------------------------------------------------------

    def densities(self, robot: int | Camera, states: np.ndarray, inside: str = "blind") -> np.ndarray:
        """``(n, n_faces) float32`` px/m^2 seen by ``robot``'s camera from discrete states ``(n, 4)``
        = ``x, y, heading, t`` (the pose is the cell centre at the flight altitude). ``inside``:
        what a camera inside an obstacle sees (see :data:`INSIDE_MODES`)."""
        camera = self.camera_of(robot)
        states = np.asarray(states)
        if states.ndim != 2 or states.shape[1] != 4 or not np.issubdtype(states.dtype, np.integer):
            raise ValueError(f"states must be an (n, 4) integer array x, y, heading, t; got {states.dtype} "
                             f"{states.shape}")
        T, nx, ny, K = self._shape
        for col, (name, hi) in enumerate((("x", nx), ("y", ny), ("heading", K), ("t", T))):
            v = states[:, col]
            if len(v) and (v.min() < 0 or v.max() >= hi):
                raise ValueError(f"states: {name} must be in 0..{hi - 1}, got {int(v.min())}..{int(v.max())}")
        table = self._table(camera, inside)
        x, y, h, t = states[:, 0], states[:, 1], states[:, 2], states[:, 3]
        known = table.known[t, x, y, h]
        if not known.all() and self._refresh(camera, table):  # another process may have them
            known = table.known[t, x, y, h]
        n_missing = int((~known).sum())
        self.stats.hits += len(states) - n_missing
        self.stats.misses += n_missing
        if n_missing:
            miss = states[~known]
            # one render batch per time step, each distinct state once
            for tt in np.unique(miss[:, 3]):
                sel = np.unique(miss[miss[:, 3] == tt][:, :3], axis=0)
                poses = state_poses(self.scenario.world, K, sel)
                values = self._render(camera, poses, int(tt), inside)
                table.values[tt, sel[:, 0], sel[:, 1], sel[:, 2]] = values
                table.known[tt, sel[:, 0], sel[:, 1], sel[:, 2]] = True
                full = np.concatenate([sel, np.full((len(sel), 1), tt)], axis=1)
                self._persist(table, "states", full.astype(np.int32), values)
        return table.values[t, x, y, h]

    def densities_at(self, camera: int | Camera, poses: np.ndarray, t: int, inside: str = "blind") -> np.ndarray:
        """``(n, n_faces) float32`` px/m^2 seen by ``camera`` (a robot index or a Camera) from
        continuous poses ``(n, 4)`` = ``x, y, z, yaw`` at time step ``t``. ``inside``: what a camera
        inside an obstacle sees (see :data:`INSIDE_MODES`)."""
        cam = self.camera_of(camera)
        poses = np.asarray(poses, dtype=np.float64)
        if poses.ndim != 2 or poses.shape[1] != 4:
            raise ValueError(f"poses must be an (n, 4) array x, y, z, yaw; got shape {poses.shape}")
        if not np.isfinite(poses).all():
            raise ValueError("poses must be finite")
        if not isinstance(t, (int, np.integer)) or not 0 <= t < self.scenario.horizon:
            raise ValueError(f"t must be an integer in 0..{self.scenario.horizon - 1}, got {t!r}")
        table = self._table(cam, inside)
        keys = [_pose_key(int(t), p) for p in poses]
        out = np.empty((len(poses), self.n_faces), dtype=np.float32)
        missing = [i for i, k in enumerate(keys) if k not in table.poses]
        if missing and self._refresh(cam, table):
            missing = [i for i, k in enumerate(keys) if k not in table.poses]
        self.stats.hits += len(poses) - len(missing)
        self.stats.misses += len(missing)
        if missing:
            uniq = list(dict.fromkeys(keys[i] for i in missing))
            first = {k: i for i, k in reversed(list(enumerate(keys)))}
            sel = poses[[first[k] for k in uniq]]
            values = self._render(cam, sel, int(t), inside)
            for k, v in zip(uniq, values):
                table.poses[k] = v
            rows = np.concatenate([np.full((len(sel), 1), float(t)), sel], axis=1)
            self._persist(table, "poses", rows, values)
        for i, k in enumerate(keys):
            out[i] = table.poses[k]
        return out

    def _render(self, camera: Camera, poses: np.ndarray, t: int, inside: str) -> np.ndarray:
        t0 = time.perf_counter()
        counts = self.renderer.counts(camera, poses, t, inside=inside)
        self.stats.render_seconds += time.perf_counter() - t0
        self.stats.render_calls += 1
        return (counts * camera.count_scale / self.face_areas).astype(np.float32)

    # -- cache ----------------------------------------------------------------------------------

    def _table(self, camera: Camera, inside: str = "blind") -> _StateTable:
        key = self.camera_key(camera, inside)
        table = self._tables.get(key)
        if table is None:
            table = _StateTable(self._shape, self.n_faces)
            table.key = key
            self._tables[key] = table
            if self.cache_dir is not None:
                self._load(key, table)
        return table

    def _refresh(self, camera: Camera, table: "_StateTable") -> bool:
        """Load chunks that other processes wrote since this table was loaded; True if any."""
        if self.cache_dir is None:
            return False
        before = len(table.seen)
        self._load(table.key, table)
        return len(table.seen) > before

    def _key_dir(self, key: str) -> Path:
        assert self.cache_dir is not None
        return self.cache_dir / key[:2] / key

    def _load(self, key: str, table: _StateTable) -> None:
        folder = self._key_dir(key)
        if not folder.is_dir():
            return
        chunks = sorted(p for p in folder.glob("*.gpc") if p.name not in table.seen)
        loaded = []
        for path in chunks:
            table.seen.add(path.name)
            try:
                kind, rows, values = _read_chunk(path, key, self.n_faces)
            except FileNotFoundError:
                continue  # removed by a concurrent compaction
            except Exception as exc:
                self._corrupt(path, exc)
                continue
            if kind == "states":
                s = rows.astype(np.int64)
                ok = ((s[:, 0] >= 0) & (s[:, 0] < self._shape[1]) & (s[:, 1] >= 0) & (s[:, 1] < self._shape[2])
                      & (s[:, 2] >= 0) & (s[:, 2] < self._shape[3]) & (s[:, 3] >= 0) & (s[:, 3] < self._shape[0]))
                if not ok.all():
                    self._corrupt(path, ValueError("state out of range"))
                    continue
                table.values[s[:, 3], s[:, 0], s[:, 1], s[:, 2]] = values
                table.known[s[:, 3], s[:, 0], s[:, 1], s[:, 2]] = True
            else:
                for r, v in zip(rows, values):
                    table.poses[_pose_key(int(r[0]), r[1:])] = v
            self.stats.disk_loaded += len(rows)
            loaded.append(path)
        if len(loaded) >= _COMPACT_AT:
            self._compact(key, table, loaded)

    def _compact(self, key: str, table: _StateTable, loaded: list[Path]) -> None:
        t, x, y, h = np.nonzero(table.known)
        if len(t):
            states = np.stack([x, y, h, t], axis=1).astype(np.int32)
            table.seen.add(self._write_chunk(key, "states", states, table.values[t, x, y, h]))
        if table.poses:
            rows = np.array([np.frombuffer(k, dtype=np.float64) for k in table.poses])
            table.seen.add(self._write_chunk(key, "poses", rows, np.stack(list(table.poses.values()))))
        for p in loaded:
            try:
                p.unlink()
            except FileNotFoundError:
                pass

    def _corrupt(self, path: Path, exc: Exception) -> None:
        self.stats.corrupt_chunks.append(str(path))
        bad = path.with_suffix(".corrupt")
        try:
            os.replace(path, bad)
        except OSError:
            pass
        if not self._quiet:
            print(f"greedy-perspectives: ignoring corrupted cache file {path} ({exc}); its entries will be "
                  f"recomputed (moved to {bad.name})", file=sys.stderr)

    def _persist(self, table: _StateTable, kind: str, rows: np.ndarray, values: np.ndarray) -> None:
        if self.cache_dir is None or not len(rows):
            return
        try:
            table.seen.add(self._write_chunk(table.key, kind, rows, values))
        except OSError as exc:  # a full or read-only disk must not stop planning
            if not self._quiet:
                print(f"greedy-perspectives: cannot write the oracle cache in {self.cache_dir} ({exc})",
                      file=sys.stderr)
            self.cache_dir = None

    def _write_chunk(self, key: str, kind: str, rows: np.ndarray, values: np.ndarray) -> str:
        folder = self._key_dir(key)
        folder.mkdir(parents=True, exist_ok=True)
        rows = np.ascontiguousarray(rows, dtype=np.int32 if kind == "states" else np.float64)
        values = np.ascontiguousarray(values, dtype=np.float32)
        payload = rows.tobytes() + values.tobytes()
        header = json.dumps({"key": key, "kind": kind, "n": len(rows), "faces": int(values.shape[1]),
                             "sha256": hashlib.sha256(payload).hexdigest(), "version": __version__}).encode()
        self._chunk_counter += 1
        name = f"{kind}-{time.time_ns():020d}-{os.getpid()}-{self._chunk_counter}.gpc"
        write_bytes_atomic(folder / name, _MAGIC + header + b"\n" + payload)
        return name

    def lookup(self, robot: int | Camera, states: np.ndarray, inside: str = "blind") -> np.ndarray | None:
        """:meth:`densities` from memory only: ``(n, n_faces) float32`` if every state ``(n, 4)``
        (already validated) is memoised, else ``None``. Touches neither GL nor the disk, so a
        caller that serialises access to the oracle may run it on any thread. It does not count
        hits (the caller may combine several lookups into one answer)."""
        table = self._tables.get(self.camera_key(self.camera_of(robot), inside))  # never creates one
        if table is None:
            return None
        x, y, h, t = states[:, 0], states[:, 1], states[:, 2], states[:, 3]
        if not table.known[t, x, y, h].all():
            return None
        return table.values[t, x, y, h]

    # -- memory ---------------------------------------------------------------------------------

    def memo_size(self, camera: int | Camera) -> tuple[int, int]:
        """``(discrete states, continuous poses)`` held in memory for ``camera``."""
        table = self._tables.get(self.camera_key(self.camera_of(camera)))
        return (0, 0) if table is None else (int(table.known.sum()), len(table.poses))

    def forget(self, camera: int | Camera, poses_only: bool = False) -> None:
        """Drop ``camera``'s in-memory answers (all, or only the continuous poses) to bound memory;
        answers on disk stay there and are reloaded or recomputed on demand, never wrong."""
        for inside in INSIDE_MODES:
            key = self.camera_key(self.camera_of(camera), inside)
            if poses_only:
                table = self._tables.get(key)
                if table is not None:
                    table.poses.clear()
                    table.seen = {n for n in table.seen if not n.startswith("poses-")}
            else:
                self._tables.pop(key, None)

    # -- lifetime -------------------------------------------------------------------------------

    def close(self) -> None:
        """Release the renderer (the cache is already on disk)."""
        if self._renderer is not None and self._owns_renderer:
            self._renderer.close()
        self._renderer = None

    def __enter__(self) -> "RewardOracle":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- rewards --------------------------------------------------------------------------------

    view_reward = staticmethod(view_reward)
    marginal_gain = staticmethod(marginal_gain)


def _read_chunk(path: Path, key: str, n_faces: int) -> tuple[str, np.ndarray, np.ndarray]:
    """Read and verify one chunk file; raises on any inconsistency."""
    data = path.read_bytes()
    if not data.startswith(_MAGIC):
        raise ValueError("bad magic")
    rest = data[len(_MAGIC):]
    nl = rest.find(b"\n")
    if nl < 0:
        raise ValueError("truncated header")
    header = json.loads(rest[:nl])
    payload = rest[nl + 1:]
    if header.get("key") != key:
        raise ValueError("chunk belongs to another key")
    if hashlib.sha256(payload).hexdigest() != header.get("sha256"):
        raise ValueError("checksum mismatch (truncated or modified)")
    n, faces, kind = int(header["n"]), int(header["faces"]), header["kind"]
    if faces != n_faces or kind not in ("states", "poses"):
        raise ValueError("unexpected layout")
    row_dtype, width = (np.int32, 4) if kind == "states" else (np.float64, 5)
    row_bytes = n * width * np.dtype(row_dtype).itemsize
    if len(payload) != row_bytes + n * faces * 4:
        raise ValueError("payload size mismatch")
    buf = io.BytesIO(payload).getbuffer()
    rows = np.frombuffer(buf[:row_bytes], dtype=row_dtype).reshape(n, width)
    values = np.frombuffer(buf[row_bytes:], dtype=np.float32).reshape(n, faces)
    if not np.isfinite(values).all() or (values < 0).any():
        raise ValueError("invalid densities")
    return kind, rows, values
