"""What every benchmark shares: the machine's description, seeded random states, a stopwatch.

Random states are drawn from ``numpy.random.default_rng(seed)`` in a fixed order (x, y, heading,
then time step), so every run of a benchmark times exactly the same views.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np

from .. import __version__
from ..scenario import Scenario

__all__ = ["Progress", "machine_info", "sample_states", "timed", "cpu_scaling", "SPIN_LOOPS"]

#: A callback for one line of progress (the CLI prints it to stderr), or ``None`` for silence.
Progress = Callable[[str], None] | None


def machine_info() -> dict:
    """Python version, CPU architecture and count, and the package version, for the JSON record."""
    return {"python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count(),
            "greedy_perspectives": __version__}


def sample_states(sc: Scenario, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` random grid states and time steps of ``sc``, the same for the same ``seed``.

    Returns ``(states, steps)``: ``states (n, 3) int64`` rows ``x, y, heading`` (cells, cells,
    heading index) and ``steps (n,) int64`` time steps in ``0 .. horizon - 1``.
    """
    rng = np.random.default_rng(seed)
    nx, ny = sc.world.shape
    st = np.stack([rng.integers(0, nx, n), rng.integers(0, ny, n), rng.integers(0, sc.motion.headings, n)], axis=1)
    ts = rng.integers(0, sc.horizon, n)
    return st, ts


def timed(fn: Callable[[], object]) -> float:
    """Wall-clock seconds (``time.perf_counter``) of one call of ``fn``."""
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


#: Iterations of the pure-Python loop of :func:`cpu_scaling` (about 0.5 s on the reference machine).
SPIN_LOOPS = 4_000_000
_SPIN = f"s = 0\nfor i in range({SPIN_LOOPS}): s += i * i"


def cpu_scaling() -> float:
    """What two busy processes get out of this machine right now: the throughput of a pure-Python
    loop in two processes at once over one alone (2.0 on two free cores). A ceiling for any
    two-process speed-up measured beside it: a shared host's other load lowers it (1.4 was seen
    on the reference machine while a neighbour was busy)."""
    def run(k: int) -> float:
        t0 = time.perf_counter()
        procs = [subprocess.Popen([sys.executable, "-c", _SPIN]) for _ in range(k)]
        for p in procs:
            p.wait()
        return time.perf_counter() - t0

    one = run(1)
    return 2.0 * one / run(2)
