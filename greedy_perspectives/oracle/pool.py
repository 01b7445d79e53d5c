"""A second render process, so that one query uses both cores.

With ``LP_NUM_THREADS=0`` (the default of :mod:`greedy_perspectives.render.context`) llvmpipe
rasterises on the calling thread, so one :meth:`~greedy_perspectives.render.Renderer.counts` call
uses one core. :class:`RenderPool` keeps one helper process (``python -c``, its own EGL context, its
own :class:`~greedy_perspectives.render.Renderer` of the same
:class:`~greedy_perspectives.geometry.SceneGeometry`) and renders a query's pieces in both processes.

Contract:

- :meth:`RenderPool.counts` takes ``jobs``, a list of ``(poses (n_i, 4) float64 x, y, z, yaw in m,
  m, m, rad; t, placed)``, and returns the ``(n_i, n_faces) int64`` pixel counts of each job, in job
  order, **equal bit for bit** to ``Renderer.counts(camera, poses_i, t_i, inside=inside)`` in this
  process, or, where ``placed`` is ``(actor_triangles, actor_corners)`` (actors at explicit poses,
  :func:`~greedy_perspectives.geometry.place_actors`), to ``Renderer.counts_posed``:
  each piece is one ``counts`` call on either side, and a view's count never depends on which other
  views share its batch (the renderer's contract, tested against the full-frame reference).
- Pieces: a job longer than ``total / PIECES`` poses (and than :data:`MIN_PIECE`) is cut into
  equal consecutive parts (:func:`job_pieces`); a job's counts are its pieces' counts in order.
- Scheduling: pieces go out largest first (ties: lower index, :func:`job_order`). A feeder thread
  hands the helper the next piece as soon as it has answered the last one, and this thread renders
  the next one whenever it is free. Who renders a piece depends on timing, the answer does not, so
  results stay deterministic while a helper that is still starting or slowed by other load simply
  takes fewer. The helper holds :data:`AHEAD` pieces (the next already in its pipe; a piece ahead
  only while another is left for this thread), written by a sender thread while the feeder reads
  answers: one thread doing both could deadlock, both processes blocked sending more than a socket
  buffer holds. This thread starts rendering once the helper's first piece is sent (at most
  :data:`_FIRST_SEND_WAIT` s later).
- Start-up: the helper starts with the pool (:class:`~greedy_perspectives.oracle.RewardOracle`
  makes the pool when it is made, with ``render_processes=2``), so its start-up (about 0.8 s:
  imports, EGL context, shaders) overlaps this process's own work; no query waits for it.
  :meth:`RenderPool.wait_ready` does (benchmarks that time queries without the start-up).
- A query of fewer than :data:`MIN_POSES` poses in all is rendered here alone (the round trip
  costs more than it saves); a query of one job is cut into pieces like any other.
- If the helper dies or answers with an error, the pool is closed, its piece is rendered here
  (the same answer) and a warning goes to the ``greedy_perspectives.oracle`` logger.
- ``close()`` is idempotent; a helper still starting is killed after :data:`_STARTING_WAIT`
  seconds rather than waited for; the helper also ends when this process does (its pipe closes).
"""

from __future__ import annotations

import logging
import os
import queue
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import SceneGeometry
from ..scenario import Camera

if TYPE_CHECKING:
    from ..render.renderer import Renderer

__all__ = ["RenderPool", "render_job", "job_order", "job_pieces", "auto_render_processes", "MIN_POSES",
           "HELPER_LP_THREADS"]

log = logging.getLogger("greedy_perspectives.oracle")

#: Below this many poses in one query the pool renders here alone (a round trip through the pipe
#: and the other process costs about 1 ms; 1,000 culled views cost about 10 ms, and 1,000 views
#: near the actors about 100 ms: a receding replan's first window, docs/performance.md).
MIN_POSES = 1000
#: ``LP_NUM_THREADS`` of the helper process (llvmpipe's rasteriser threads) unless the
#: environment sets it: ``0`` as in this process (it rasterises on its own thread). With both
#: processes busy, a rasteriser thread of its own made the helper about a quarter slower (the
#: hand-off at every read-back); docs/performance.md has the measurement.
HELPER_LP_THREADS = "0"

#: The helper process's program (``python -c``; ``-m`` of this module would import it twice).
_HELPER_MAIN = ("import sys; from multiprocessing.connection import Connection; "
                "from greedy_perspectives.oracle.pool import _serve; _serve(Connection(int(sys.argv[1])))")

#: Pieces per query: a job longer than ``total / PIECES`` poses (and than :data:`MIN_PIECE`) is cut
#: into pieces, so that the last pieces, which decide how long one process waits for the other,
#: are small. Each piece is one ``Renderer.counts`` call (a few ms of fixed cost).
PIECES = 32
#: Poses: no job is cut into pieces shorter than this.
MIN_PIECE = 1000
#: Seconds: how often the feeder looks for the helper's "ready" (and whether the query ended), or
#: for a failed send while it waits for an answer.
_READY_POLL = 0.005
#: Pieces the helper holds at a time once it is ready: the one it renders and the next, already
#: in its pipe. With one, it waited 4-5 % of a Split sweep for the next piece: this process's
#: feeder thread first has to get the GIL from its rendering thread (6-19 ms a piece, measured in
#: the helper).
AHEAD = 2
#: Seconds a query waits, before this process renders its first piece, for the helper's first
#: piece to be sent: the feeder and sender threads need the GIL, which this thread would hold for
#: milliseconds at a time while it renders (the helper's first piece went out 3-7 ms late).
_FIRST_SEND_WAIT = 0.01
#: Seconds ``close()`` waits for a helper that has not said "ready" before it is killed.
_STARTING_WAIT = 0.2

Placed = tuple[np.ndarray, np.ndarray]  # actor_triangles (n_tri, 3, 3) float32, actor_corners (A, 8, 3) float64
Job = tuple[np.ndarray, int, Placed | None]  # poses (n, 4), t, actors at explicit poses or None
Render = Callable[[Camera, Job, str], np.ndarray]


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


def job_pieces(sizes: Sequence[int]) -> list[tuple[int, int, int]]:
    """``(job, start, stop)`` pieces of jobs of ``sizes`` poses, in job order: each job cut into
    equal parts of at most ``max(MIN_PIECE, ceil(total / PIECES))`` poses (part ``k`` of ``p`` of a
    job of ``n`` poses starts at ``n * k // p``, so where ``p`` does not divide ``n`` the later parts
    are one longer)."""
    cap = max(MIN_PIECE, -(-sum(sizes) // PIECES))
    out = []
    for job, n in enumerate(sizes):
        parts = max(1, -(-n // cap))
        bounds = [n * k // parts for k in range(parts + 1)]
        out += [(job, a, b) for a, b in zip(bounds[:-1], bounds[1:])]
    return out


class _Work:
    """The pieces of one query still to render (a queue two threads take from) and the answers."""

    def __init__(self, order: deque[int]):
        self._order = order
        self._lock = threading.Lock()
        self.done: dict[int, np.ndarray] = {}
        self.stop = threading.Event()  # this thread has taken its last piece
        self.sent = threading.Event()  # the helper has its first piece, or will get none

    def next(self, leave: int = 0) -> int | None:
        """The next piece, if more than ``leave`` are left."""
        with self._lock:
            return self._order.popleft() if len(self._order) > leave else None

    def give_back(self, i: int) -> None:
        with self._lock:
            self._order.appendleft(i)


def render_job(renderer: Renderer, camera: Camera, job: Job, inside: str) -> np.ndarray:
    """``(n, n_faces) int64`` counts of one job: ``Renderer.counts``, or ``counts_posed`` for
    actors at explicit poses."""
    poses, t, placed = job
    if placed is None:
        return renderer.counts(camera, poses, t, inside=inside)
    return renderer.counts_posed(camera, poses, *placed, inside=inside)


def _serve(conn: Connection) -> None:
    """The helper's loop: ``(geometry, backend, reduction)`` first; then each
    ``(job_id, camera, (poses, t, placed), inside)`` is answered with ``("ok", job_id, (counts,
    waited, rendered))`` (seconds it waited for that piece since its last answer, and rendering it) or
    ``("error", job_id, text)``; ``None`` or a closed pipe ends it, quietly, also when the pipe
    closes while it says something (an oracle closed while its helper was starting: before, the
    helper printed a ``BrokenPipeError`` traceback on saying it was ready). It says
    ``("ready", backend)`` once its renderer exists."""
    try:
        _answer(conn)
    except (BrokenPipeError, ConnectionResetError, EOFError):
        return  # this process's oracle is gone: nobody to answer


def _answer(conn: Connection) -> None:
    """:func:`_serve`'s loop; a closed pipe raises out of it."""
    from ..render.renderer import Renderer

    try:
        geometry, backend, reduction = conn.recv()
        renderer = Renderer(geometry, backend=backend, reduction=reduction)
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which renders alone
        conn.send(("error", None, f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", None, renderer.backend))
    idle_since = time.perf_counter()
    with renderer:
        while True:
            try:
                msg = conn.recv()
            except EOFError:
                return
            if msg is None:
                return
            job_id, camera, job, inside = msg
            started = time.perf_counter()
            try:
                counts = render_job(renderer, camera, job, inside)
                conn.send(("ok", job_id, (counts, started - idle_since, time.perf_counter() - started)))
                idle_since = time.perf_counter()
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
        #: seconds the helper spent rendering pieces, and waiting for a piece while a query had
        #: more for it (the wait before each query's first piece is not counted: no query ran)
        self.helper_seconds = {"rendering": 0.0, "waiting": 0.0}

    @property
    def alive(self) -> bool:
        """Whether the helper runs and has not failed."""
        return self._proc is not None

    def counts(self, camera: Camera, jobs: list[Job], inside: str, render: Render) -> list[np.ndarray]:
        """Counts of every job (the module's contract); ``render(camera, job, inside)`` renders a
        piece (a job of fewer poses) in this process. The jobs are cut into :func:`job_pieces`, which go out in
        :func:`job_order`: a feeder thread hands the helper the next piece as soon as it answers,
        and this thread renders the next one whenever it is free."""
        total = sum(len(job[0]) for job in jobs)
        if total < MIN_POSES or not self.alive:
            return [render(camera, job, inside) for job in jobs]
        pieces = job_pieces([len(job[0]) for job in jobs])
        work = _Work(deque(job_order([b - a for _, a, b in pieces])))

        def piece(i: int) -> Job:
            job, a, b = pieces[i]
            poses, t, placed = jobs[job]
            return poses[a:b], t, placed

        feeder = threading.Thread(target=self._feed, args=(camera, inside, piece, work), daemon=True)
        feeder.start()
        work.sent.wait(_FIRST_SEND_WAIT)  # the helper's first piece goes out before this thread renders
        try:
            while (i := work.next()) is not None:
                work.done[i] = render(camera, piece(i), inside)
        finally:
            work.stop.set()
            feeder.join()
        while (i := work.next()) is not None:  # what a failed helper gave back
            work.done[i] = render(camera, piece(i), inside)
        parts: list[list[np.ndarray]] = [[] for _ in jobs]
        for i, (job, _, _) in enumerate(pieces):
            parts[job].append(work.done[i])
        return [p[0] if len(p) == 1 else np.concatenate(p) for p in parts]

    def _feed(self, camera: Camera, inside: str, piece: Callable[[int], Job], work: _Work) -> None:
        """The feeder thread: once the helper has said "ready" (a query that ends first hands it
        nothing: its "ready" is read by a later query), it keeps :data:`AHEAD` pieces at the
        helper, written by a sender thread (:meth:`_send_pieces`) while this one reads the
        answers, in order, until none is left or the helper fails (its pieces go back to ``work``).
        Reading and writing in two threads, neither process can block the other: the helper
        blocked sending an answer is always read."""
        try:
            self._feed_pieces(camera, inside, piece, work)
        finally:
            work.sent.set()

    def _feed_pieces(self, camera: Camera, inside: str, piece: Callable[[int], Job], work: _Work) -> None:
        """:meth:`_feed`'s work (``work.sent`` is set once the first piece is sent or none will be)."""
        if not self._free:
            work.sent.set()  # a helper still starting: this thread renders meanwhile
        while self.alive and not self._free:
            if self._conn.poll(_READY_POLL):
                self._receive(None)
            elif work.stop.is_set():
                return
        outbox: queue.SimpleQueue[int | None] = queue.SimpleQueue()
        failed: list[str] = []  # what the sender could not send
        sender = threading.Thread(target=self._send_pieces, args=(camera, inside, piece, outbox, failed, work.sent),
                                  daemon=True)
        sender.start()
        held: deque[int] = deque()  # pieces handed to the sender, in order: the helper answers in this order
        first = self.jobs_there  # this query's first piece: the helper's wait before it is not the query's
        failure: list[str] = []  # why the helper failed, if it did
        try:
            while self.alive:
                while len(held) < AHEAD and (i := work.next(leave=1 if held else 0)) is not None:
                    held.append(i)
                    outbox.put(i)
                if not held:
                    self._free = True  # every piece answered: the helper waits
                    return
                answer = self._next_answer(held[0], failed, failure)
                if answer is None:
                    return
                counts, waited, rendered = answer
                work.done[held.popleft()] = counts
                self.helper_seconds["waiting"] += waited if self.jobs_there > first else 0.0
                self.helper_seconds["rendering"] += rendered
                self.jobs_there += 1
        finally:
            if failure and self._proc is not None:  # end it first: a send blocked on it then fails
                self._proc.kill()
            outbox.put(None)
            sender.join()
            if failure:
                self._fail(failure[0])  # closes the pipe, now that no thread writes to it
            for i in reversed(held):  # back in their order, first at the front
                work.give_back(i)

    def _send_pieces(self, camera: Camera, inside: str, piece: Callable[[int], Job],
                     outbox: queue.SimpleQueue[int | None], failed: list[str], sent: threading.Event) -> None:
        """The sender thread of :meth:`_feed`: writes each piece of ``outbox`` to the helper until
        ``None``; an error stops it and is left in ``failed`` for the feeder."""
        while (i := outbox.get()) is not None:
            if failed or not self.alive:
                continue
            try:
                self._free = False  # before the send: its answer may come back before the next line
                self._conn.send((i, camera, piece(i), inside))
            except Exception as exc:  # noqa: BLE001 - e.g. the helper is gone: the feeder fails the pool
                failed.append(f"cannot reach it ({type(exc).__name__}: {exc})")
            sent.set()

    def _next_answer(self, job: int, failed: list[str],
                     failure: list[str]) -> tuple[np.ndarray, float, float] | None:
        """:meth:`_receive` of ``job``, waiting in steps of :data:`_READY_POLL` s so that a failed
        send (``failed``) is seen; ``None`` if the helper failed, with the reason put in ``failure``
        (the caller fails the pool once its sender has stopped)."""
        try:
            while not self._conn.poll(_READY_POLL):
                if failed:
                    failure.append(failed[0])
                    return None
            return self._receive(job, failure.append)
        except Exception as exc:  # noqa: BLE001 - e.g. an answer that cannot be read: rendered here
            failure.append(f"{type(exc).__name__}: {exc}")
            return None

    def wait_ready(self, timeout: float) -> bool:
        """Block until the helper has said "ready" (at most ``timeout`` s); whether it has. Not
        while :meth:`counts` runs."""
        if self.alive and not self._free and self._conn.poll(timeout):
            self._receive(None)
        return self.alive and self._free

    def _receive(self, job: int | None,
                 fail: Callable[[str], object] | None = None) -> tuple[np.ndarray, float, float] | None:
        """The answer to ``job`` (``None``: only the "ready" message): counts and the helper's
        seconds waiting and rendering (:func:`_serve`), or ``None`` if the helper failed
        (``fail(why)``, default :meth:`_fail`)."""
        fail = fail or self._fail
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
                fail(str(payload) if kind == "error" else f"unexpected message {kind!r}")
                return None
        except (EOFError, OSError) as exc:
            fail(f"it ended ({exc or 'no answer'})")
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
        try:  # a helper still starting would first finish its start-up: it is not waited for
            proc.wait(timeout=5 if self._free else _STARTING_WAIT)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
