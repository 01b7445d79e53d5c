"""A second render process, so that one query uses both cores.

llvmpipe rasterises on ``LP_NUM_THREADS`` threads, but the CPU culling, the draw submission and the
count reduction of :meth:`~greedy_perspectives.render.Renderer.counts` run on one Python thread.
:class:`RenderPool` keeps one helper process (``python -c``, its own EGL context, its own
:class:`~greedy_perspectives.render.Renderer` of the same :class:`~greedy_perspectives.geometry.SceneGeometry`)
and renders a query's independent batches (one per time step) in both processes.

Contract:

- :meth:`RenderPool.counts` takes ``jobs``, a list of ``(poses (n_i, 4) float64 x, y, z, yaw in m,
  m, m, rad; t)``, and returns the ``(n_i, n_faces) int64`` pixel counts of each job, in job order,
  **equal bit for bit** to ``Renderer.counts(camera, poses_i, t_i, inside=inside)`` in this process:
  each job is one ``counts`` call on either side, and a view's count never depends on which other
  views share its batch (the renderer's contract, tested against the full-frame reference).
- Scheduling: jobs go out largest first (ties: lower index, :func:`job_order`); the helper takes
  the next one whenever it is free, this process otherwise. Who renders a job depends on timing,
  the answer does not (each job's counts are the same on either side), so results stay
  deterministic while a helper that is still starting or slowed by other load simply takes fewer.
- A job list with one job, or fewer than :data:`MIN_POSES` poses in all, is rendered here alone
  (the round trip costs more than it saves).
- If the helper dies or answers with an error, the pool is closed, its job is rendered here
  (the same answer) and a warning goes to the ``greedy_perspectives.oracle`` logger.
- ``close()`` is idempotent; the helper also ends when this process does (its pipe closes).
"""

from __future__ import annotations

import logging
import os
import socket
import subprocess
import sys
from collections import deque
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np

from ..geometry import SceneGeometry
from ..scenario import Camera

__all__ = ["RenderPool", "job_order", "auto_render_processes", "MIN_POSES", "HELPER_LP_THREADS"]

log = logging.getLogger("greedy_perspectives.oracle")

#: Below this many poses in one query the pool renders here alone (a round trip through the pipe
#: and the other process costs about 1 ms; 2,000 culled views cost about 20 ms).
MIN_POSES = 2000
#: ``LP_NUM_THREADS`` of the helper process (llvmpipe's rasteriser threads) unless the
#: environment sets it: see docs/performance.md for the measurement that chose it.
HELPER_LP_THREADS = "1"

#: The helper process's program (``python -c``; ``-m`` of this module would import it twice).
_HELPER_MAIN = ("import sys; from multiprocessing.connection import Connection; "
                "from greedy_perspectives.oracle.pool import _serve; _serve(Connection(int(sys.argv[1])))")

Job = tuple[np.ndarray, int]
Render = Callable[[Camera, np.ndarray, int, str], np.ndarray]


def auto_render_processes(choice: int | str = "auto") -> int:
    """Render processes for ``choice``: 1 or 2 as given, ``"auto"`` 2 where ``os.cpu_count()`` is at
    least 2 (what ``plan --render-processes`` does by default), else 1."""
    if choice == "auto":
        return 2 if (os.cpu_count() or 1) >= 2 else 1
    return int(choice)


def job_order(sizes: Sequence[int]) -> list[int]:
    """The order jobs are handed out in: largest first, ties by lower index (longest-processing-
    time-first list scheduling: the last jobs, which decide who waits, are the smallest)."""
    return sorted(range(len(sizes)), key=lambda i: (-int(sizes[i]), i))


def _serve(conn: Connection) -> None:
    """The helper's loop: ``(geometry, backend, reduction)`` first; then each
    ``(job_id, camera, poses, t, inside)`` is answered with ``("ok", job_id, counts)`` or
    ``("error", job_id, text)``; ``None`` or a closed pipe ends it. It says ``("ready", backend)``
    once its renderer exists."""
    from ..render.renderer import Renderer

    try:
        geometry, backend, reduction = conn.recv()
        renderer = Renderer(geometry, backend=backend, reduction=reduction)
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which renders alone
        conn.send(("error", None, f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", None, renderer.backend))
    with renderer:
        while True:
            try:
                msg = conn.recv()
            except EOFError:
                return
            if msg is None:
                return
            job_id, camera, poses, t, inside = msg
            try:
                conn.send(("ok", job_id, renderer.counts(camera, poses, t, inside=inside)))
            except Exception as exc:  # noqa: BLE001
                conn.send(("error", job_id, f"{type(exc).__name__}: {exc}"))


class RenderPool:
    """This process plus one helper process rendering the same geometry (see the module docstring)."""

    def __init__(self, geometry: SceneGeometry, backend: str | None = None, reduction: str = "readback"):
        # A plain ``python -c`` child over an inherited socket, not multiprocessing's spawn, which
        # re-runs the caller's ``__main__`` (a user's script without a main guard would run twice).
        mine, theirs = socket.socketpair()
        env = dict(os.environ)
        env.setdefault("LP_NUM_THREADS", HELPER_LP_THREADS)
        root = str(Path(__file__).resolve().parents[2])  # the helper imports this very package
        env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
        self._proc: subprocess.Popen | None = subprocess.Popen(
            [sys.executable, "-c", _HELPER_MAIN, str(theirs.fileno())], pass_fds=(theirs.fileno(),), env=env,
            stdin=subprocess.DEVNULL)
        theirs.close()
        self._conn = Connection(mine.detach())
        self._conn.send((geometry, backend, reduction))
        self._free = False  # the helper waits for a job (it says "ready" first)
        self.jobs_there = 0  # jobs the helper rendered (for stats and tests)

    @property
    def alive(self) -> bool:
        """Whether the helper runs and has not failed."""
        return self._proc is not None

    def counts(self, camera: Camera, jobs: list[Job], inside: str, render: Render) -> list[np.ndarray]:
        """Counts of every job (the module's contract); ``render(camera, poses, t, inside)`` renders
        a job in this process. Jobs go out in :func:`job_order`; the helper takes the next one
        whenever it is free (so a helper still starting, or slowed by other load, takes fewer) and
        this process takes the next one otherwise."""
        total = sum(len(p) for p, _ in jobs)
        if len(jobs) < 2 or total < MIN_POSES or not self.alive:
            return [render(camera, p, t, inside) for p, t in jobs]
        pending = deque(job_order([len(p) for p, _ in jobs]))
        out: dict[int, np.ndarray] = {}
        busy: int | None = None  # the job the helper is rendering
        while pending or busy is not None:
            if busy is None and self._free and pending:
                busy = pending.popleft()
                if not self._send((busy, camera, *jobs[busy], inside)):
                    pending.appendleft(busy)
                    busy = None
                continue
            if busy is not None and (not pending or self._conn.poll(0)):
                answer = self._receive(busy)  # blocks only when nothing is left to render here
                if answer is None:  # the helper failed: its job comes back here
                    pending.appendleft(busy)
                else:
                    out[busy] = answer
                    self.jobs_there += 1
                busy = None
                continue
            if busy is None and not self._free and self.alive and self._conn.poll(0):
                self._receive(None)  # the helper's "ready"
                continue
            i = pending.popleft()
            out[i] = render(camera, jobs[i][0], jobs[i][1], inside)
        return [out[i] for i in range(len(jobs))]

    def _send(self, msg: tuple) -> bool:
        try:
            self._conn.send(msg)
            self._free = False
            return True
        except (OSError, ValueError) as exc:
            self._fail(f"cannot reach it ({exc})")
            return False

    def _receive(self, job: int | None) -> np.ndarray | None:
        """The answer to ``job`` (``None``: only the "ready" message), or ``None`` if the helper failed."""
        try:
            while True:
                kind, job_id, payload = self._conn.recv()
                if kind == "ready":
                    self._free = True
                    if job is None:
                        return None
                    continue
                if kind == "ok" and job_id == job:
                    self._free = True
                    return payload
                self._fail(str(payload) if kind == "error" else f"unexpected message {kind!r}")
                return None
        except (EOFError, OSError) as exc:
            self._fail(f"it ended ({exc or 'no answer'})")
            return None

    def _fail(self, why: str) -> None:
        log.warning("render helper process failed: %s; rendering in this process only (same answers)", why)
        self.close()

    def close(self) -> None:
        """End the helper (idempotent)."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        try:
            self._conn.send(None)
        except (OSError, ValueError):
            pass
        self._conn.close()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
