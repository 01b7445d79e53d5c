"""Running the service: ``greedy-perspectives serve`` as a subprocess (graceful SIGTERM, one-line
errors with exit code 2), and :func:`load_scenarios` / :func:`bind` on their own."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from greedy_perspectives.client import OracleClient
from greedy_perspectives.errors import GreedyPerspectivesError
from greedy_perspectives.oracle import RewardOracle
from greedy_perspectives.service import bind, load_scenarios

from . import service_support as sup


@pytest.mark.slow
@pytest.mark.gl
def test_sigterm_while_a_batch_is_in_flight_completes_it_with_200_and_exits_0(tmp_path, split):
    proc, url = sup.serve_process(tmp_path / "cache", "split", "--port", "0")
    try:
        rng = np.random.default_rng(42)
        n = 4096  # cold: rendering takes a few tenths of a second
        states = np.stack([rng.integers(0, 30, n), rng.integers(0, 30, n), rng.integers(0, 8, n),
                           rng.integers(0, split.horizon, n)], axis=1)
        out: dict = {}

        def request() -> None:
            try:
                out["d"] = OracleClient(url, "split").densities(1, states)
            except BaseException as exc:  # reported below
                out["error"] = exc

        th = threading.Thread(target=request)
        th.start()
        watch = OracleClient(url, "split")
        deadline = time.monotonic() + 30
        while watch.health()["worker"]["busy_jobs"] == 0 and th.is_alive():
            assert time.monotonic() < deadline
            time.sleep(0.005)
        assert th.is_alive(), "the batch finished before SIGTERM could be sent; make it larger"
        proc.send_signal(signal.SIGTERM)
        th.join(60)
        assert "error" not in out, out.get("error")
        with RewardOracle(split, cache_dir=False, quiet=True) as reference:
            assert np.array_equal(sup.bits(out["d"]), sup.bits(reference.densities(1, states)))  # 200, right answer
        assert proc.wait(60) == 0
    finally:
        sup.stop(proc)


@pytest.mark.slow
def test_serve_rejects_an_unknown_scenario_and_a_taken_port_with_one_line_and_exit_code_2():
    taken = bind("127.0.0.1", 0)
    try:
        port = taken.getsockname()[1]
        for args, needle in ((["nosuch"], "no such file or shipped scenario"),
                             (["split", "--port", str(port)], "cannot listen on 127.0.0.1")):
            r = subprocess.run([sys.executable, "-m", "greedy_perspectives", "serve", *args], capture_output=True,
                               text=True, timeout=120)
            assert r.returncode == 2 and needle in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    finally:
        taken.close()


def test_scenarios_are_keyed_by_name_and_two_of_one_name_are_refused():
    scenarios = load_scenarios(["split", "corridor"])
    assert list(scenarios) == ["split", "corridor"] and scenarios["split"].name == "split"
    with pytest.raises(GreedyPerspectivesError, match="two scenarios are named 'split'"):
        load_scenarios(["split", "split"])


def test_bind_gives_a_listening_socket_or_a_one_line_error():
    sock = bind("127.0.0.1", 0)
    try:
        port = sock.getsockname()[1]
        assert port > 0 and not sock.getblocking()
        with pytest.raises(GreedyPerspectivesError, match=f"cannot listen on 127.0.0.1:{port}"):
            bind("127.0.0.1", port)
    finally:
        sock.close()
