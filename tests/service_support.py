"""Helpers shared by the service and client tests: real servers on 127.0.0.1 and test views.

- :func:`thread_server`: ``create_app`` served by uvicorn from a thread on a free port (its
  worker thread owns the GL contexts), for tests that also look at the worker;
- :func:`serve_process`: a ``greedy-perspectives serve`` subprocess on a free port (``--port 0``);
- :func:`states`, :func:`poses_near_actors`: views that see the actors; :func:`local_poses`: the
  in-process answer of pose rows ``(n, 5)`` (one ``densities_at`` call per step); :func:`bits`:
  float32 as uint32, to compare answers bit for bit.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from greedy_perspectives.client import OracleClient, ServiceError

ROOT = Path(__file__).resolve().parents[1]
D = "/scenarios/split/densities"
R = "/scenarios/split/view-reward"
I = "/scenarios/split/image"  # noqa: E741 - the image route, as D and R


def wait_ready(client: OracleClient, timeout: float = 60.0) -> None:
    """Poll ``/health`` until the service is ready; fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            if client.health()["status"] == "ok":
                return
        except ServiceError:
            pass
        assert time.monotonic() < deadline, "the test server did not start"
        time.sleep(0.05)


@contextmanager
def thread_server(names: list[str], cache_dir: Path, runs: tuple[str, ...] = ()) -> Iterator[SimpleNamespace]:
    """``names`` served from a thread on a free port with cache ``cache_dir`` (and the viewer's
    named ``runs``, as ``serve --runs``); yields ``(url, port, worker, scenarios, client, app)``. On
    exit the server stops and the worker must be down (its lifespan stopped it after the in-flight
    requests)."""
    import uvicorn

    from greedy_perspectives import service
    from greedy_perspectives.viewer.runfile import load_served_runs

    scenarios = service.load_scenarios(names)
    named = load_served_runs(list(runs), scenarios)
    worker = service.OracleWorker(scenarios, cache_dir=cache_dir)
    sock = service.bind("127.0.0.1", 0)
    port = sock.getsockname()[1]
    app = service.create_app(worker, named)
    srv = uvicorn.Server(uvicorn.Config(app, log_level="warning"))
    thread = threading.Thread(target=srv.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{port}"
    client = OracleClient(url, names[0])
    wait_ready(client)
    try:
        yield SimpleNamespace(url=url, port=port, worker=worker, scenarios=scenarios, client=client, app=app)
    finally:
        srv.should_exit = True
        thread.join(30)
        assert not worker.alive


def serve_process(cache_dir: Path, *args: str) -> tuple[subprocess.Popen, str]:
    """Start ``greedy-perspectives --cache-dir CACHE serve ARGS``; returns ``(process, url)``
    once it printed its address (the caller stops it)."""
    proc = subprocess.Popen([sys.executable, "-m", "greedy_perspectives", "--cache-dir", str(cache_dir),
                             "serve", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline() if proc.stdout else ""
    m = re.search(r"http://127\.0\.0\.1:(\d+) ", line)
    assert m, (line, proc.stderr.read() if proc.poll() is not None and proc.stderr else "")
    return proc, f"http://127.0.0.1:{m.group(1)}"


def stop(proc: subprocess.Popen) -> None:
    """Kill ``proc`` if it still runs, and reap it."""
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (nothing listens on it)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def post(port: int, path: str, body: bytes | str | dict) -> tuple[int, Any]:
    """POST ``body`` (a dict is JSON-encoded, a str sent as is) with plain http.client."""
    import http.client

    data = json.dumps(body).encode() if isinstance(body, dict) else (body.encode() if isinstance(body, str) else body)
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    try:
        conn.request("POST", path, body=data, headers={"Content-Type": "application/json"})
        resp = conn.getresponse()
        return resp.status, json.loads(resp.read() or b"null")
    finally:
        conn.close()


def states(sc: Any, n: int, seed: int) -> np.ndarray:
    """Random states, plus every robot's start state at every step (views that see the actors)."""
    rng = np.random.default_rng(seed)
    nx, ny = sc.world.shape
    rand = np.stack([rng.integers(0, nx, n), rng.integers(0, ny, n), rng.integers(0, sc.motion.headings, n),
                     rng.integers(0, sc.horizon, n)], axis=1)
    st = sc.start_states(0)
    starts = np.array([[*s, t] for t in range(sc.horizon) for s in st])
    return np.concatenate([starts, rand]).astype(np.int64)


def poses_near_actors(sc: Any, n: int, seed: int) -> np.ndarray:
    """Rows ``x, y, z, yaw, t``: poses 3-8 m from actor 0, looking roughly at it."""
    rng = np.random.default_rng(seed)
    t = rng.integers(0, sc.horizon, n)
    a = sc.actors[0].trajectory[t, :2]
    ang = rng.uniform(-math.pi, math.pi, n)
    r = rng.uniform(3, 8, n)
    nx, ny = sc.world.shape
    x = np.clip(a[:, 0] + r * np.cos(ang), 0, nx * sc.world.grid_size)
    y = np.clip(a[:, 1] + r * np.sin(ang), 0, ny * sc.world.grid_size)
    yaw = np.arctan2(-(a[:, 0] - x), a[:, 1] - y) + rng.normal(0, 0.2, n)  # a camera at yaw 0 looks along +y
    return np.stack([x, y, rng.uniform(4, 7, n), yaw, t], axis=1)


def local_poses(oracle: Any, camera: Any, rows: np.ndarray) -> np.ndarray:
    """The in-process answer of pose rows ``(n, 5)`` x, y, z, yaw, t: one call per step."""
    out = np.empty((len(rows), oracle.n_faces), dtype=np.float32)
    t = rows[:, 4].astype(np.int64)
    for tt in np.unique(t):
        out[t == tt] = oracle.densities_at(camera, rows[t == tt, :4], int(tt))
    return out


def bits(a: np.ndarray) -> np.ndarray:
    """``a`` as float32 bit patterns (uint32): equal bits, equal answers."""
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)
