"""The oracle's disk cache (oracle/store.py, through RewardOracle and on its own): answers
reloaded without rendering, damaged chunk files detected, reported once and recomputed,
compaction, and the chunk format's checks.
"""

from __future__ import annotations

import hashlib
import json
import logging
import subprocess
import sys

import numpy as np
import pytest

from greedy_perspectives.oracle import MAGIC, ChunkStore, RewardOracle, read_chunk

from .oracle_world import TIMES, chunk_files, states_near_actors

LOGGER = "greedy_perspectives.oracle"


def warnings(caplog) -> str:
    """The text of the oracle logger's records, one per line."""
    return "\n".join(r.getMessage() for r in caplog.records if r.name == LOGGER)


def test_new_oracle_on_same_cache_dir_loads_from_disk_without_rendering(split, split_renderer, tmp_path):
    st = states_near_actors(split, TIMES, 30, seed=3)
    poses = np.array([[12.3, 4.1, 5.0, 0.7], [16.0, 2.5, 6.5, 0.1]])
    with RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer) as a:
        d_a = a.densities(1, st)
        p_a = a.densities_at(1, poses, 2)
    assert chunk_files(tmp_path)
    with RewardOracle(split, cache_dir=tmp_path) as b:
        d_b = b.densities(1, st)
        p_b = b.densities_at(1, poses, 2)
        assert b.stats.disk_loaded >= len(np.unique(st, axis=0)) + len(poses)
        assert b.stats.misses == 0 and b.stats.render_calls == 0
        assert b.stats.hits == len(st) + len(poses)
        assert b._renderer is None  # no GL context was even created
    assert np.array_equal(d_a, d_b) and np.array_equal(p_a, p_b)


def _truncate(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _flip(path):
    data = bytearray(path.read_bytes())
    for k in range(len(data) - 40, len(data) - 8):  # inside the payload (the densities)
        data[k] ^= 0x5A
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("damage", [_truncate, _flip], ids=["truncated", "bytes-flipped"])
def test_damaged_chunk_is_detected_reported_once_and_recomputed(split, split_renderer, tmp_path, caplog, damage):
    st = states_near_actors(split, TIMES, 30, seed=4)
    with RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer) as a:
        a.densities(1, st)
    chunks = chunk_files(tmp_path)
    assert len(chunks) == len(TIMES)  # one chunk per rendered batch (one per time step)
    victim = chunks[1]
    damage(victim)
    caplog.set_level(logging.WARNING, logger=LOGGER)
    caplog.clear()
    with RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer) as b:
        got = b.densities(1, st)
        again = b.densities(1, st)
        assert b.stats.corrupt_chunks == [str(victim)]
        assert b.stats.misses > 0  # the damaged chunk's states were rendered again
    err = warnings(caplog)
    assert err.count("corrupted cache file") == 1 and str(victim) in err
    caplog.clear()
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as fresh:
        expected = fresh.densities(1, st)
    assert np.array_equal(got, expected) and np.array_equal(again, expected)
    # the damaged file was moved aside and its entries written again: a third oracle is silent
    with RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer) as c:
        third = c.densities(1, st)
        assert c.stats.corrupt_chunks == [] and c.stats.render_calls == 0
    assert warnings(caplog) == ""
    assert np.array_equal(third, expected)


def test_many_chunks_are_compacted_on_load_without_changing_values(split, split_renderer, tmp_path):
    # every call with new states writes one chunk; from 64 chunks on, loading merges them
    rng = np.random.default_rng(7)
    cells = rng.permutation(30 * 30)[:70]
    st = np.stack([cells // 30, cells % 30, rng.integers(0, 8, 70), np.full(70, 4)], axis=1)
    with RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer) as a:
        one_by_one = np.concatenate([a.densities(1, st[k:k + 1]) for k in range(len(st))])
    assert len(chunk_files(tmp_path)) == 70
    with RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer) as b:
        loaded = b.densities(1, st)
        assert b.stats.render_calls == 0 and b.stats.disk_loaded == 70
    assert len(chunk_files(tmp_path)) == 1
    with RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer) as c:
        again = c.densities(1, st)
        assert c.stats.render_calls == 0 and c.stats.disk_loaded == 70
    assert np.array_equal(loaded, one_by_one) and np.array_equal(again, one_by_one)


# ------------------------------------------------------------------------------------------------
# the chunk store on its own (no rendering)
# ------------------------------------------------------------------------------------------------

KEY = "ab" + "0" * 62


def some_chunks(store: ChunkStore):
    states = np.array([[1, 2, 3, 4], [0, 0, 7, 14]], dtype=np.int64)
    s_values = np.array([[0.0, 1.5, 2.25], [3.0, 0.0, 0.125]])
    poses = np.array([[2.0, 12.3, 4.1, 5.0, 0.7]])
    p_values = np.array([[9.0, 8.0, 7.0]], dtype=np.float32)
    return store.write(KEY, "states", states, s_values), store.write(KEY, "poses", poses, p_values)


def test_chunks_round_trip_in_name_order_and_each_is_read_once(tmp_path):
    store = ChunkStore(tmp_path, n_faces=3)
    names = some_chunks(store)
    assert store.folder(KEY) == tmp_path / "ab" / KEY and sorted(p.name for p in store.folder(KEY).iterdir()) == \
        sorted(names)
    seen: set[str] = set()
    chunks = list(store.read_new(KEY, seen))
    assert [c.kind for c in chunks] == ["poses", "states"] and seen == set(names)  # "poses-..." < "states-..."
    poses, states = chunks
    assert states.rows.dtype == np.int32 and states.rows.tolist() == [[1, 2, 3, 4], [0, 0, 7, 14]]
    assert states.values.dtype == np.float32 and states.values.tolist() == [[0.0, 1.5, 2.25], [3.0, 0.0, 0.125]]
    assert poses.rows.dtype == np.float64 and poses.rows.tolist() == [[2.0, 12.3, 4.1, 5.0, 0.7]]
    assert poses.values.tolist() == [[9.0, 8.0, 7.0]]
    assert list(store.read_new(KEY, seen)) == []  # nothing new
    assert list(store.read_new("cd" + "0" * 62, set())) == []  # no folder yet
    with pytest.raises(ValueError, match="kind"):
        store.write(KEY, "images", states.rows, states.values)


def _forge(path, header_edit=None, payload=None):
    data = path.read_bytes()
    head, rest = data[len(MAGIC):].split(b"\n", 1)
    header = json.loads(head)
    if payload is not None:
        rest = payload
        header["sha256"] = hashlib.sha256(rest).hexdigest()
    if header_edit:
        header.update(header_edit)
    path.write_bytes(MAGIC + json.dumps(header).encode() + b"\n" + rest)


@pytest.mark.parametrize("damage, message", [
    (lambda p: p.write_bytes(b"GPCACHE2\n" + p.read_bytes()[9:]), "bad magic"),
    (lambda p: p.write_bytes(MAGIC + b'{"key": '), "truncated header"),
    (lambda p: _forge(p, {"key": "x" * 64}), "another key"),
    (lambda p: _forge(p, {"sha256": "0" * 64}), "checksum"),
    (lambda p: _forge(p, {"faces": 4}), "unexpected layout"),
    (lambda p: _forge(p, {"kind": "images"}), "unexpected layout"),
    (lambda p: _forge(p, {"n": 3}), "payload size"),
    (lambda p: _forge(p, payload=np.zeros(5, np.float64).tobytes() + np.array([1, -1, 0], np.float32).tobytes()),
     "invalid densities"),
    (lambda p: _forge(p, payload=np.zeros(5, np.float64).tobytes() + np.array([1, np.nan, 0], np.float32).tobytes()),
     "invalid densities"),
], ids=["magic", "header", "key", "checksum", "faces", "kind", "size", "negative", "nan"])
def test_read_chunk_rejects_every_inconsistency(tmp_path, damage, message):
    store = ChunkStore(tmp_path, n_faces=3)
    name = some_chunks(store)[1]  # the poses chunk: 1 row of 5 float64, 3 float32 values
    path = store.folder(KEY) / name
    assert read_chunk(path, KEY, 3)[0] == "poses"
    damage(path)
    with pytest.raises(ValueError, match=message):
        read_chunk(path, KEY, 3)


def test_a_damaged_chunk_is_moved_aside_counted_and_logged_once_unless_quiet(tmp_path, caplog):
    caplog.set_level(logging.WARNING, logger=LOGGER)
    for quiet in (False, True):
        root = tmp_path / str(quiet)
        found: list[str] = []
        store = ChunkStore(root, n_faces=3, quiet=quiet, on_corrupt=found.append)
        s_name, p_name = some_chunks(store)
        bad = store.folder(KEY) / s_name
        _flip(bad)
        caplog.clear()
        assert [c.kind for c in store.read_new(KEY, set())] == ["poses"]
        assert found == [str(bad)] and not bad.exists() and bad.with_suffix(".corrupt").exists()
        if quiet:
            assert warnings(caplog) == ""
        else:
            assert warnings(caplog) == (f"greedy-perspectives: ignoring corrupted cache file {bad} (checksum mismatch "
                                        f"(truncated or modified)); its entries will be recomputed (moved to "
                                        f"{bad.with_suffix('.corrupt').name})")
        assert [c.kind for c in store.read_new(KEY, set())] == ["poses"] and len(found) == 1  # gone for good


def test_without_logging_set_up_the_warning_reaches_stderr_as_before(tmp_path):
    store = ChunkStore(tmp_path, n_faces=3)
    bad = store.folder(KEY) / some_chunks(store)[0]
    _flip(bad)
    code = ("import sys; from pathlib import Path; from greedy_perspectives.oracle import ChunkStore; "
            f"print(len(list(ChunkStore(Path(sys.argv[1]), 3).read_new({KEY!r}, set()))))")
    run = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, check=True)
    assert run.stdout == "1\n"
    assert run.stderr.startswith(f"greedy-perspectives: ignoring corrupted cache file {bad} (") and \
        run.stderr.count("\n") == 1


def test_replace_writes_the_merged_chunks_and_removes_the_old_ones(tmp_path):
    store = ChunkStore(tmp_path, n_faces=3)
    old = [store.folder(KEY) / n for n in some_chunks(store)]
    seen: set[str] = set()
    merged = [(c.kind, c.rows, c.values) for c in store.read_new(KEY, seen)]
    merged.append(("states", np.zeros((0, 4), np.int32), np.zeros((0, 3), np.float32)))  # empty: not written
    old[0].unlink()  # already gone (another process compacted): fine
    names = store.replace(KEY, merged, old)
    assert len(names) == 2 and sorted(p.name for p in store.folder(KEY).iterdir()) == sorted(names)
    again = {c.kind: c for c in store.read_new(KEY, set())}
    for kind, rows, values in merged[:2]:
        assert np.array_equal(again[kind].rows, rows) and np.array_equal(again[kind].values, values)


def test_a_states_chunk_outside_the_state_space_is_treated_as_damaged(split, split_renderer, tmp_path, caplog):
    caplog.set_level(logging.WARNING, logger=LOGGER)
    o = RewardOracle(split, cache_dir=tmp_path, renderer=split_renderer)
    key = o.camera_key(split.robots[1].camera)
    store = ChunkStore(tmp_path, o.n_faces)
    store.write(key, "states", np.array([[30, 0, 0, 0]]), np.ones((1, o.n_faces)))  # x = 30 is off the map
    with o:
        d = o.densities(1, np.array([[17, 2, 2, 0]]))
        assert len(o.stats.corrupt_chunks) == 1 and o.stats.disk_loaded == 0 and o.stats.misses == 1
    assert "state out of range" in warnings(caplog)
    with RewardOracle(split, cache_dir=False, renderer=split_renderer) as fresh:
        assert np.array_equal(d, fresh.densities(1, np.array([[17, 2, 2, 0]])))
