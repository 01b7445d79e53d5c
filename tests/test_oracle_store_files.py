"""Special files in the cache folder (issue 11: a FIFO named ``*.gpc`` made every ``plan`` hang, a
symlink to ``/dev/zero`` was read to a MemoryError): only regular files are read, and only after
their size matches the one their header implies. Each is reported and moved aside like any
damaged chunk, and the good chunks beside it still load."""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest

from greedy_perspectives.oracle import MAGIC, ChunkStore, read_chunk

KEY = "ab" + "0" * 62


def _good(store: ChunkStore) -> str:
    return store.write(KEY, "poses", np.array([[2.0, 12.3, 4.1, 5.0, 0.7]]), np.array([[9.0, 8.0, 7.0]]))


def _fifo(path):
    os.mkfifo(path)


def _zero_link(path):
    os.symlink("/dev/zero", path)


def _dir(path):
    path.mkdir()


def _huge_header(path):  # a header claiming 10^9 rows over a tiny payload
    path.write_bytes(MAGIC + json.dumps({"key": KEY, "kind": "poses", "n": 10**9, "faces": 3,
                                         "sha256": "0" * 64}).encode() + b"\n" + b"\0" * 52)


def _endless_header(path):  # no newline in the first 4 KiB after the magic
    path.write_bytes(MAGIC + b"{" * 10_000)


def _padded(path):  # a good chunk with bytes appended
    good = path.with_name("x.tmp")
    good.write_bytes(path.with_name(_GOOD[0]).read_bytes() + b"\0" * 8)
    os.replace(good, path)


_GOOD: list[str] = []


@pytest.mark.parametrize("make, reason", [
    (_fifo, "not a regular file"),
    (_zero_link, "not a regular file"),
    (_dir, "Is a directory"),
    (_huge_header, "payload size mismatch: the file has 261 bytes, its header implies 52000000209"),
    (_endless_header, "truncated header"),
    (_padded, "payload size mismatch: the file has"),
], ids=["fifo", "symlink-to-dev-zero", "directory", "header-claims-1e9-rows", "header-without-end", "padded"])
def test_special_or_oversized_files_are_refused_without_blocking(tmp_path, make, reason):
    store = ChunkStore(tmp_path, n_faces=3, quiet=True, on_corrupt=lambda p: found.append(p))
    found: list[str] = []
    _GOOD[:] = [_good(store)]
    bad = store.folder(KEY) / "poses-00000000000000000000-1-1.gpc"  # sorts first
    make(bad)
    t0 = time.perf_counter()
    with pytest.raises((ValueError, OSError), match=reason):
        read_chunk(bad, KEY, 3)
    chunks = list(store.read_new(KEY, set()))
    assert time.perf_counter() - t0 < 5  # a FIFO blocked forever, /dev/zero ran out of memory
    assert [c.path.name for c in chunks] == _GOOD and found == [str(bad)]
    assert not os.path.lexists(bad) and os.path.lexists(bad.with_suffix(".corrupt"))
