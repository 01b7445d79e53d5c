"""The oracle's on-disk cache: one folder of chunk files per cache key.

Layout: ``<root>/<key[:2]>/<key>/<kind>-<time ns>-<pid>-<n>.gpc``. A chunk holds one batch of
answers of one kind:

- ``states``: rows ``(n, 4) int32`` ``x, y, heading, t``;
- ``poses``: rows ``(n, 5) float64`` ``t, x, y, z, yaw``;

and their densities ``(n, n_faces) float32`` px/m^2. The file is ``GPCACHE1\\n``, a one-line JSON
header (key, kind, n, faces, the SHA-256 of the payload, the package version), then the payload
(rows then densities, little-endian as numpy writes them). Chunks are written to a temporary
name and renamed (atomic), so readers never see a partial file; several processes may share a
folder. A chunk that fails any check (:func:`read_chunk`) is reported once through the
``greedy_perspectives.oracle`` logger, moved aside as ``*.corrupt`` and skipped, so its entries
are recomputed; a wrong answer is never returned. From :data:`COMPACT_AT` chunks on, the caller
merges a key's chunks into one (:meth:`ChunkStore.replace`).
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import stat
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..files import write_bytes_atomic

__all__ = ["ChunkStore", "Chunk", "read_chunk", "MAGIC", "COMPACT_AT", "KINDS"]

log = logging.getLogger("greedy_perspectives.oracle")

MAGIC = b"GPCACHE1\n"
COMPACT_AT = 64  # chunks per key (loaded in one go) from which they are merged into one
KINDS = ("states", "poses")
_ROW_LAYOUT = {"states": (np.int32, 4), "poses": (np.float64, 5)}  # row dtype, row width


@dataclass(frozen=True)
class Chunk:
    """One verified chunk: ``rows`` as in the module docstring, ``values (n, n_faces) float32``."""

    path: Path
    kind: str
    rows: np.ndarray
    values: np.ndarray


MAX_HEADER_BYTES = 4096  # bytes: a chunk's JSON header line (about 200 in practice); read before the payload


def read_chunk(path: Path, key: str, n_faces: int) -> tuple[str, np.ndarray, np.ndarray]:
    """``(kind, rows, values)`` of one chunk file, verified; raises ``ValueError`` on any
    inconsistency (not a regular file, magic, header, key, size, checksum, layout, negative or
    non-finite densities) and ``OSError`` if it cannot be read.

    Only a regular file is read (a FIFO is opened without blocking and refused, a link to a
    device such as ``/dev/zero`` refused), and only after its size matches the one its header
    implies, so no file makes a read hang or run out of memory."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fh.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise ValueError("not a regular file")
        head = fh.read(len(MAGIC) + MAX_HEADER_BYTES)
        if not head.startswith(MAGIC):
            raise ValueError("bad magic")
        nl = head.find(b"\n", len(MAGIC))
        if nl < 0:
            raise ValueError("truncated header")
        header = json.loads(head[len(MAGIC):nl])
        if not isinstance(header, dict) or header.get("key") != key:
            raise ValueError("chunk belongs to another key")
        n, faces, kind = int(header["n"]), int(header["faces"]), header["kind"]
        if faces != n_faces or kind not in KINDS or n < 0:
            raise ValueError("unexpected layout")
        row_dtype, width = _ROW_LAYOUT[kind]
        row_bytes = n * width * np.dtype(row_dtype).itemsize
        if st.st_size != nl + 1 + row_bytes + n * faces * 4:
            raise ValueError(f"payload size mismatch: the file has {st.st_size} bytes, its header implies "
                             f"{nl + 1 + row_bytes + n * faces * 4}")
        payload = head[nl + 1:] + fh.read(st.st_size - len(head))
    if len(payload) != row_bytes + n * faces * 4:
        raise ValueError("payload size mismatch (changed while read)")
    if hashlib.sha256(payload).hexdigest() != header.get("sha256"):
        raise ValueError("checksum mismatch (truncated or modified)")
    buf = io.BytesIO(payload).getbuffer()
    rows = np.frombuffer(buf[:row_bytes], dtype=row_dtype).reshape(n, width)
    values = np.frombuffer(buf[row_bytes:], dtype=np.float32).reshape(n, faces)
    if not np.isfinite(values).all() or (values < 0).any():
        raise ValueError("invalid densities")
    return kind, rows, values


class ChunkStore:
    """The chunk files under ``root`` for answers ``n_faces`` wide.

    ``quiet``: do not log (the corrupt-chunk warning). ``on_corrupt``: called with the path (str)
    of each chunk found damaged, before it is moved aside (the oracle counts them in its stats).
    """

    def __init__(self, root: Path, n_faces: int, quiet: bool = False,
                 on_corrupt: Callable[[str], None] | None = None):
        self.root = Path(root)
        self.n_faces = int(n_faces)
        self.quiet = quiet
        self._on_corrupt = on_corrupt
        self._counter = 0

    def folder(self, key: str) -> Path:
        """The folder of ``key``'s chunks (may not exist)."""
        return self.root / key[:2] / key

    def read_new(self, key: str, seen: set[str]) -> Iterator[Chunk]:
        """Yield ``key``'s chunks whose names are not in ``seen``, in name order, adding each name
        to ``seen``; damaged ones are reported, moved aside and skipped, and ones removed
        meanwhile (a concurrent compaction) skipped silently."""
        folder = self.folder(key)
        if not folder.is_dir():
            return
        for path in sorted(p for p in folder.glob("*.gpc") if p.name not in seen):
            seen.add(path.name)
            try:
                kind, rows, values = read_chunk(path, key, self.n_faces)
            except FileNotFoundError:
                continue
            except Exception as exc:
                self.mark_corrupt(path, exc)
                continue
            yield Chunk(path, kind, rows, values)

    def mark_corrupt(self, path: Path, exc: Exception) -> None:
        """Record ``path`` as damaged, move it to ``*.corrupt`` and log one warning."""
        if self._on_corrupt is not None:
            self._on_corrupt(str(path))
        bad = path.with_suffix(".corrupt")
        try:
            os.replace(path, bad)
        except OSError:
            pass
        if not self.quiet:
            log.warning("greedy-perspectives: ignoring corrupted cache file %s (%s); its entries will be "
                        "recomputed (moved to %s)", path, exc, bad.name)

    def write(self, key: str, kind: str, rows: np.ndarray, values: np.ndarray) -> str:
        """Write one chunk atomically; returns its file name. ``rows`` as in the module docstring
        (converted to the kind's dtype), ``values (n, n_faces)`` (converted to float32). Raises
        ``OSError`` if the disk refuses."""
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        folder = self.folder(key)
        folder.mkdir(parents=True, exist_ok=True)
        rows = np.ascontiguousarray(rows, dtype=_ROW_LAYOUT[kind][0])
        values = np.ascontiguousarray(values, dtype=np.float32)
        payload = rows.tobytes() + values.tobytes()
        header = json.dumps({"key": key, "kind": kind, "n": len(rows), "faces": int(values.shape[1]),
                             "sha256": hashlib.sha256(payload).hexdigest(), "version": __version__}).encode()
        self._counter += 1
        name = f"{kind}-{time.time_ns():020d}-{os.getpid()}-{self._counter}.gpc"
        write_bytes_atomic(folder / name, MAGIC + header + b"\n" + payload)
        return name

    def replace(self, key: str, merged: list[tuple[str, np.ndarray, np.ndarray]], old: list[Path]) -> list[str]:
        """Compaction: write the ``merged`` ``(kind, rows, values)`` chunks, then delete the
        ``old`` chunk files (already deleted ones are fine); returns the new file names."""
        names = [self.write(key, kind, rows, values) for kind, rows, values in merged if len(rows)]
        for p in old:
            try:
                p.unlink()
            except FileNotFoundError:
                pass
        return names
