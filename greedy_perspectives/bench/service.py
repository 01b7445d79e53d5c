"""``bench service``: views/s of the HTTP service next to the in-process oracle, warm and cold.

``greedy-perspectives serve`` runs in a subprocess on a free port of 127.0.0.1 with its own cache
folder; the in-process :class:`~greedy_perspectives.oracle.RewardOracle` has another. Both answer
the same seeded batches of views of robot 1 (robot 0 if alone): discrete states (``densities``)
and continuous poses at random time steps (``query`` with :class:`~greedy_perspectives.client.PoseViews`;
in-process they are grouped per time step, as a planner would).

- Cold: the first pass over fresh caches, HTTP and in-process batch by batch; every answer must
  be bit-equal (``bit_equal``, float32 compared as uint32; base64 and JSON answers too).
- Warm: ``rounds`` interleaved rounds once both caches hold every answer, so the difference is
  the service's overhead (HTTP, encoding, validation, the worker hand-off): the client's default
  (binary rows and answers), base64 answers, JSON rows and answers, and ``clients`` threads at once.
- ``ratio`` = in-process views/s / HTTP views/s (median of the per-round ratios).

Batch sizes: ``batches`` requests per pass for the first size; a later size gets as many views
per pass but at least 4 requests (batch 4096 after 8 x 256: 4 x 4096). Seeds: states of batch
``b`` of size number ``k`` use seed ``100 + 1000 k + b``, poses ``default_rng(5 + 1000 k)``.
"""

from __future__ import annotations

import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from functools import partial

import numpy as np

from .. import scenario as scenario_mod
from ..client import OracleClient, PoseViews
from ..oracle import RewardOracle
from .common import Progress, sample_states, timed

__all__ = ["bench_service"]

KINDS = ("states", "poses")
#: Seconds to wait for the server to exit after SIGTERM before killing it.
STOP_TIMEOUT_S = 60
#: The warm variants, in the order each round times them.
WARM = ("local", "http", "http_base64", "http_json", "http_clients")


def _start_server(name: str, cache_dir: str, backend: str | None) -> tuple[subprocess.Popen, str]:
    """A ``greedy-perspectives serve`` subprocess on a free port; returns ``(process, url)``."""
    gl = ["--gl", backend] if backend else []
    proc = subprocess.Popen([sys.executable, "-m", "greedy_perspectives", *gl, "--cache-dir", cache_dir, "serve",
                             name, "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline() if proc.stdout else ""
    m = re.search(r"http://[^ ]+:(\d+) ", line)
    if not m:
        proc.kill()
        err = proc.stderr.read() if proc.stderr else ""
        raise RuntimeError(f"the service did not start: {line.strip()} {err.strip()[-500:]}")
    return proc, f"http://127.0.0.1:{m.group(1)}"


def _stop_server(proc: subprocess.Popen) -> int | None:
    """SIGTERM, then wait for a graceful exit; its exit code, or ``None`` if it had to be killed."""
    proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(STOP_TIMEOUT_S)
    except Exception:
        proc.kill()
        return None


@dataclass(frozen=True, eq=False)
class _Load:
    """The batches of one size: ``states[b] (batch, 4) int64`` x, y, heading, t and
    ``poses[b] (batch, 5) float64`` x, y, z, yaw, t (m, m, m, rad, step)."""

    states: list[np.ndarray]
    poses: list[np.ndarray]

    @property
    def views(self) -> int:
        """Views in one pass over every batch."""
        return sum(len(s) for s in self.states)


def _load(sc: scenario_mod.Scenario, batch: int, batches: int, seed: int) -> _Load:
    """Seeded batches of states and of poses (anywhere over the map at flight altitude, any yaw)."""
    rng = np.random.default_rng(5 + 1000 * seed)
    nx, ny = sc.world.shape
    g = sc.world.grid_size
    states = [np.concatenate([st, ts[:, None]], axis=1) for st, ts in
              (sample_states(sc, batch, seed=100 + 1000 * seed + b) for b in range(batches))]
    poses = [np.stack([rng.uniform(0, nx * g, batch), rng.uniform(0, ny * g, batch),
                       np.full(batch, sc.world.flight_altitude), rng.uniform(-np.pi, np.pi, batch),
                       rng.integers(0, sc.horizon, batch)], axis=1) for _ in range(batches)]
    return _Load(states, poses)


class _Ends:
    """The two ends being compared on one load: the local oracle and three clients of the server."""

    def __init__(self, oracle: RewardOracle, robot: int, load: _Load, url: str, name: str) -> None:
        self.oracle, self.robot, self.load = oracle, robot, load
        self.clients = {"http": OracleClient(url, name),  # the defaults: binary rows, binary answers
                        "http_base64": OracleClient(url, name, format="base64"),
                        "http_json": OracleClient(url, name, format="json", rows="json")}

    def local(self, kind: str, b: int) -> np.ndarray:
        """Batch ``b`` from the in-process oracle (poses grouped per time step)."""
        if kind == "states":
            return self.oracle.densities(self.robot, self.load.states[b])
        p = self.load.poses[b]
        out = np.empty((len(p), self.oracle.n_faces), dtype=np.float32)
        t = p[:, 4].astype(np.int64)
        for tt in np.unique(t):
            sel = t == tt
            out[sel] = self.oracle.densities_at(self.robot, p[sel, :4], int(tt))
        return out

    def remote(self, client: str, kind: str, b: int) -> np.ndarray:
        """Batch ``b`` over HTTP with the client ``client`` (a key of :attr:`clients`)."""
        c = self.clients[client]
        if kind == "states":
            return c.densities(self.robot, self.load.states[b])
        return c.query([PoseViews(self.robot, self.load.poses[b])])[0][0]

    def pass_local(self, kind: str) -> None:
        """Every batch from the in-process oracle."""
        for b in range(len(self.load.states)):
            self.local(kind, b)

    def pass_remote(self, client: str, kind: str) -> None:
        """Every batch over HTTP with one client."""
        for b in range(len(self.load.states)):
            self.remote(client, kind, b)

    def pass_threads(self, kind: str, clients: int) -> None:
        """``clients`` threads each making one default-client pass at the same time."""
        ths = [threading.Thread(target=self.pass_remote, args=("http", kind)) for _ in range(clients)]
        for th in ths:
            th.start()
        for th in ths:
            th.join()

    def close(self) -> None:
        """Close the clients' keep-alive connections."""
        for c in self.clients.values():
            c.close()  # this thread's connections


def _same(a: np.ndarray, ref: np.ndarray) -> bool:
    """Bit equality of two float32 arrays (NaN payloads and signed zeros included)."""
    return bool(np.array_equal(a.view(np.uint32), ref.view(np.uint32)))


def _cold(ends: _Ends, kind: str) -> tuple[float, float, bool]:
    """``(HTTP seconds, in-process seconds, every answer bit-equal)`` of the first pass."""
    http_s, local_s, equal = 0.0, 0.0, True
    for b in range(len(ends.load.states)):
        t0 = time.perf_counter()
        a = ends.remote("http", kind, b)
        http_s += time.perf_counter() - t0
        t0 = time.perf_counter()
        ref = ends.local(kind, b)
        local_s += time.perf_counter() - t0
        equal &= _same(a, ref)
    for client in ("http_base64", "http_json"):
        equal &= _same(ends.remote(client, kind, 0), ends.local(kind, 0))
    return http_s, local_s, equal


def _warm(ends: _Ends, kind: str, rounds: int, clients: int, label: str, progress: Progress) -> dict[str, list[float]]:
    """Views/s of every variant of :data:`WARM`, one entry per round, the variants interleaved."""
    n = ends.load.views
    warm: dict[str, list[float]] = {k: [] for k in WARM}
    for r in range(rounds):
        if progress:
            progress(f"{label}: warm round {r + 1}/{rounds}")
        warm["local"].append(n / timed(lambda: ends.pass_local(kind)))
        for client in ("http", "http_base64", "http_json"):
            warm[client].append(n / timed(partial(ends.pass_remote, client, kind)))
        warm["http_clients"].append(n * clients / timed(lambda: ends.pass_threads(kind, clients)))
    return warm


def _kind_record(warm: dict[str, list[float]], n: int, cold: tuple[float, float, bool]) -> dict:
    """The JSON record of one kind (keys as ``bench service --json`` has always written them)."""
    med = {k: statistics.median(v) for k, v in warm.items()}
    cold_http, cold_local, equal = cold

    def ratio(key: str) -> float:
        """Median over rounds of in-process views/s over ``key``'s views/s."""
        return round(statistics.median([a / b for a, b in zip(warm["local"], warm[key])]), 2)

    return {
        "inprocess_views_per_s": round(med["local"], 1),
        "http_views_per_s": round(med["http"], 1),
        "http_base64_views_per_s": round(med["http_base64"], 1),
        "http_json_views_per_s": round(med["http_json"], 1),
        "http_clients_views_per_s": round(med["http_clients"], 1),
        "ratio": ratio("http"),
        "ratio_base64": ratio("http_base64"),
        "ratio_json": ratio("http_json"),
        "ratio_per_round": [round(a / b, 2) for a, b in zip(warm["local"], warm["http"])],
        "cold_inprocess_views_per_s": round(n / cold_local, 1),
        "cold_http_views_per_s": round(n / cold_http, 1),
        "cold_ratio": round(cold_http / cold_local, 2),
        "bit_equal": equal,
    }


def _one_size(sc: scenario_mod.Scenario, oracle: RewardOracle, url: str, batch: int, batches: int, rounds: int,
              clients: int, seed: int, progress: Progress) -> dict:
    """One batch size of :func:`bench_service` against a running server and a local oracle."""
    robot = min(1, sc.n_robots - 1)
    ends = _Ends(oracle, robot, _load(sc, batch, batches, seed), url, sc.name)
    res: dict = {"scenario": sc.name, "robot": robot, "batch": batch, "batches": batches, "rounds": rounds,
                 "clients": clients, "url_host": "127.0.0.1"}
    try:
        for kind in KINDS:
            label = f"service {sc.name} {kind}, batch {batch}"
            if progress:
                progress(f"{label}: cold pass")
            cold = _cold(ends, kind)
            res[kind] = _kind_record(_warm(ends, kind, rounds, clients, label, progress), ends.load.views, cold)
    finally:
        ends.close()
    return res


def _report(progress: Progress, name: str, size: int, one: dict) -> None:
    """One progress line per kind with the warm rates of a finished size."""
    if not progress:
        return
    for kind in KINDS:
        v = one[kind]
        progress(f"service {name} {kind}, batch {size}: warm HTTP {v['http_views_per_s']:,.0f} "
                 f"views/s (base64 {v['http_base64_views_per_s']:,.0f}, json "
                 f"{v['http_json_views_per_s']:,.0f}) vs in-process "
                 f"{v['inprocess_views_per_s']:,.0f}: {v['ratio']:.1f}x")


def bench_service(name: str = "split", batch: int | tuple[int, ...] | list[int] = (256, 4096), batches: int = 8,
                  rounds: int = 5, clients: int = 4, backend: str | None = None, progress: Progress = None) -> dict:
    """Views/s of the HTTP service next to the in-process oracle on the same batches of ``batch``
    views (one size or several); see the module docstring for what is timed. The first size's
    results are at the top level (as ``bench service --batch`` reports them); every size's are
    under ``by_batch``; ``server_exit_code`` is the server's exit status after SIGTERM."""
    sizes = [int(batch)] if isinstance(batch, (int, np.integer)) else [int(b) for b in batch]
    sc = scenario_mod.load(name)
    res: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = _start_server(name, os.path.join(tmp, "server"), backend)
        try:
            with RewardOracle(sc, cache_dir=os.path.join(tmp, "local"), backend=backend, quiet=True) as oracle:
                oracle.renderer  # noqa: B018 - the GL context exists before timing, as the server's does
                by_batch = {}
                for k, size in enumerate(sizes):
                    n_batches = batches if k == 0 else max(4, batches * sizes[0] // size)
                    by_batch[str(size)] = _one_size(sc, oracle, url, size, n_batches, rounds, clients, k, progress)
                    _report(progress, name, size, by_batch[str(size)])
                res.update(by_batch[str(sizes[0])])
                res["by_batch"] = by_batch
        finally:
            res["server_exit_code"] = _stop_server(proc)
    return res
