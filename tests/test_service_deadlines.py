"""Read deadlines (service/deadlines.py), against a real ``serve --read-timeout 3`` on 127.0.0.1,
and against uvicorn serving a two-route test app with the same protocol (:func:`server_config`).

Slow sockets (connected and silent, half a request head, half a body) are closed within the bound
(plus a margin for a loaded 2-core machine), the partial requests with a 408, while a normal client
is answered; a client that sends its request slowly but within the bounds is served, and its idle
kept-alive connection is closed after the bound too. Without the deadlines every slow socket stays
open (uvicorn bounds only idle keep-alive): measured open after 60 s. The clock does not run while
the server answers: an answer slower than the bound is delivered whole, and a request answered
before its body is in gets no second answer.
"""

from __future__ import annotations

import asyncio
import http.client
import json
import selectors
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from greedy_perspectives.client import OracleClient
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.service import bind
from greedy_perspectives.service.server import server_config

from . import service_support as sup

BOUND = 3  # s: --read-timeout of the server below
MARGIN = 4.0  # s: timers on a loaded 2-core machine fire late, never early


HEAD = b"POST /scenarios/split/densities HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"


@pytest.fixture(scope="module")
def server(tmp_path_factory) -> Iterator[tuple[int, str]]:
    proc, url = sup.serve_process(tmp_path_factory.mktemp("cache"), "split", "--port", "0",
                                  "--read-timeout", str(BOUND))
    try:
        sup.wait_ready(OracleClient(url, "split"))
        yield int(url.rsplit(":", 1)[1]), url
    finally:
        sup.stop(proc)
        err = proc.stderr.read() if proc.stderr else ""
        assert "Traceback" not in err and "Exception" not in err, err  # a timed-out body is no app error


def request_bytes(body: bytes) -> tuple[bytes, bytes]:
    """The head and the body of a densities request for ``body``."""
    return HEAD + b"Content-Length: %d\r\n\r\n" % len(body), body


def slow_sockets(port: int, n: int) -> dict[socket.socket, str]:
    """``n`` sockets, a third each silent, with half a head, with the head and half a body."""
    head, body = request_bytes(json.dumps({"views": [{"robot": 0, "states": [[1, 1, 0, 0]]}]}).encode())
    sent = {"idle": b"", "half head": head[: len(head) // 2], "half body": head + body[: len(body) // 2]}
    out = {}
    for i in range(n):
        kind = list(sent)[i % 3]
        s = socket.create_connection(("127.0.0.1", port), timeout=10)
        s.sendall(sent[kind])
        out[s] = kind
    return out


def wait_closed(socks: dict[socket.socket, str], t0: float, limit: float) -> dict[socket.socket, tuple[float, bytes]]:
    """For each socket: when (s after ``t0``) the server closed it and what it wrote first; stops at ``limit``."""
    sel = selectors.DefaultSelector()
    got: dict[socket.socket, bytes] = {}
    for s in socks:
        s.setblocking(False)
        sel.register(s, selectors.EVENT_READ)
        got[s] = b""
    closed: dict[socket.socket, tuple[float, bytes]] = {}
    while len(closed) < len(socks) and time.monotonic() - t0 < limit:
        for key, _ in sel.select(0.1):
            s = key.fileobj
            assert isinstance(s, socket.socket)
            try:
                data = s.recv(4096)
            except ConnectionResetError:
                data = b""
            got[s] += data
            if not data:
                closed[s] = (time.monotonic() - t0, got[s])
                sel.unregister(s)
    for s in socks:
        s.close()
    return closed


@pytest.mark.slow
@pytest.mark.gl
def test_fifty_slow_sockets_are_closed_within_the_bound_while_a_normal_request_is_answered(server, split):
    port, url = server
    t0 = time.monotonic()
    socks = slow_sockets(port, 50)
    states = np.array([[2, 3, 0, 0], [5, 5, 1, 1]])
    answer = OracleClient(url, "split").densities(0, states)  # served while the 50 sockets are open
    answered = time.monotonic() - t0
    closed = wait_closed(socks, t0, BOUND + MARGIN)
    assert answered < BOUND, f"the normal request took {answered:.1f} s"
    with RewardOracle(split, cache_dir=False, quiet=True) as reference:
        assert np.array_equal(sup.bits(answer), sup.bits(reference.densities(0, states)))
    assert len(closed) == 50, f"{50 - len(closed)} of 50 slow sockets still open after {BOUND + MARGIN} s"
    for s, (at, first) in closed.items():
        assert BOUND - 0.5 <= at <= BOUND + MARGIN, (socks[s], at)  # opened within 0.5 s of t0
        expected = b"" if socks[s] == "idle" else b"HTTP/1.1 408 Request Timeout\r\n"
        assert first.startswith(expected) and (expected or not first), (socks[s], first)


@pytest.mark.slow
@pytest.mark.gl
def test_a_slow_client_within_the_bounds_is_served_and_its_idle_connection_is_closed_after_the_bound(server, split):
    port, _ = server
    rng = np.random.default_rng(3)
    n = 800
    states = np.stack([rng.integers(0, 30, n), rng.integers(0, 30, n), rng.integers(0, 8, n),
                       rng.integers(0, split.horizon, n)], axis=1)
    head, body = request_bytes(json.dumps({"views": [{"robot": 1, "states": states.tolist()}]}, indent=4).encode())
    assert len(body) > 65536  # past uvicorn's flow-control high-water mark: the server pauses reading
    s = socket.create_connection(("127.0.0.1", port), timeout=60)
    t0 = time.monotonic()
    for data in (head, body):  # each in 4 pieces over 1.8 s: each phase < BOUND, both together > BOUND
        step = -(-len(data) // 4)
        for i in range(0, len(data), step):
            s.sendall(data[i: i + step])
            time.sleep(0.6 if i + step < len(data) else 0.0)
    sending = time.monotonic() - t0
    assert sending > BOUND
    reply = http.client.HTTPResponse(s)  # reads the answer from the socket, which stays open
    reply.begin()
    assert reply.status == 200, reply.read()[:200]
    got = np.array(json.loads(reply.read())["views"][0], dtype=np.float32)
    reply.close()
    idle = wait_closed({s: "kept alive"}, time.monotonic(), BOUND + MARGIN)  # idle keep-alive: closed too
    with RewardOracle(split, cache_dir=False, quiet=True) as reference:
        assert np.array_equal(sup.bits(got), sup.bits(reference.densities(1, states)))
    assert len(idle) == 1 and idle[s][1] == b"" and idle[s][0] >= BOUND - 0.5, idle


async def _test_app(scope: dict, receive: Any, send: Any) -> None:
    """``GET /slow``: answers after 2 s without reading anything; ``POST /early``: answers at once,
    without reading the body."""
    if scope["type"] != "http":
        return
    if scope["path"] == "/slow":
        await asyncio.sleep(2.0)
    await send({"type": "http.response.start", "status": 200, "headers": [(b"content-length", b"2")]})
    await send({"type": "http.response.body", "body": b"ok"})


@pytest.fixture
def test_server() -> Iterator[int]:
    """``_test_app`` served with ``server_config(read_timeout=1)`` from a thread; yields the port."""
    import uvicorn

    srv = uvicorn.Server(server_config(_test_app, read_timeout=1))
    sock = bind("127.0.0.1", 0)
    thread = threading.Thread(target=srv.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    while not srv.started:
        time.sleep(0.01)
    try:
        yield sock.getsockname()[1]
    finally:
        srv.should_exit = True
        thread.join(10)
        sock.close()


def read_all(s: socket.socket, limit: float = 1 + MARGIN) -> tuple[bytes, float]:
    """Everything the server writes until it closes ``s`` (or ``limit`` s), and when it closed."""
    t0, out = time.monotonic(), b""
    s.settimeout(limit)
    while True:
        data = s.recv(4096)
        if not data:
            return out, time.monotonic() - t0
        out += data


def test_an_answer_slower_than_the_bound_is_delivered_and_a_half_sent_next_request_then_gets_408(test_server):
    with socket.create_connection(("127.0.0.1", test_server)) as s:
        s.sendall(b"GET /slow HTTP/1.1\r\nHost: x\r\n\r\nGET /slow HTTP/1.1\r\nHost:")  # pipelined, half
        out, at = read_all(s)
    first, second = out.split(b"HTTP/1.1 ")[1:]
    assert first.startswith(b"200 OK") and first.endswith(b"ok") and second.startswith(b"408 Request Timeout"), out
    assert 2.0 <= at <= 3.0 + MARGIN, at  # the answer after 2 s (not cut at 1 s), then the next head's bound


def test_a_request_answered_before_its_body_is_in_gets_no_second_answer(test_server):
    with socket.create_connection(("127.0.0.1", test_server)) as s:
        s.sendall(b"POST /early HTTP/1.1\r\nHost: x\r\nContent-Length: 100\r\n\r\n{")
        out, at = read_all(s)
    assert out.count(b"HTTP/1.1 ") == 1 and out.startswith(b"HTTP/1.1 200 OK\r\n"), out
    assert 1.0 - 0.5 <= at <= 1.0 + MARGIN, at
