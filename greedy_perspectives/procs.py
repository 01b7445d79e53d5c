"""Child processes that never run the caller's ``__main__``.

:class:`ProcessMap` runs ``target(job)`` for each job of a list in at most ``processes``
``python -c`` child processes at a time, one child per chunk of ``chunk`` consecutive jobs. The
children start when it is made (the caller can do other work meanwhile); iterating it yields each
job's :class:`Outcome` in job order, as soon as that job's chunk is done. Jobs, targets and
results travel pickled through the child's stdin and stdout.

Why not ``multiprocessing``: its ``spawn`` and ``forkserver`` children import the caller's main
module again, so a user's script without an ``if __name__ == "__main__":`` guard would run once
more in every child (the report's animations are drawn from ``write_report``, which scripts
call); ``fork`` would copy this process's GL state. A ``python -c`` child imports only this
package (as :mod:`~greedy_perspectives.oracle.pool`'s helper does).

:func:`no_main_in_children` is the same guarantee for ``multiprocessing``'s spawn children (the
sweep's and the receding study's worker pools): while it is open, ``__main__`` shows spawn
neither a file nor a module name to import again, so their children start from the task
functions' own modules alone (which is all they unpickle).

Errors: an exception in ``target`` is that job's outcome (``error`` = ``"Type: message"``), and the
other jobs go on; a child that dies without an answer fails every job of its chunk with its exit
code and the last line of its stderr.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["Outcome", "ProcessMap", "no_main_in_children"]

_CHILD = "from greedy_perspectives.procs import _child; _child()"


@dataclass(frozen=True)
class Outcome:
    """One job's result, or ``error`` (``"Type: message"``) where it failed."""

    value: Any = None
    error: str | None = None


def _child() -> None:
    """The child's program: ``(target "module:function", jobs)`` on stdin, outcomes on stdout."""
    import importlib

    answer = os.fdopen(os.dup(1), "wb")  # the outcomes' channel; what the jobs print goes to stderr
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    target, jobs = pickle.load(sys.stdin.buffer)
    module, name = target.split(":")
    fn = getattr(importlib.import_module(module), name)
    out = []
    for job in jobs:
        try:
            out.append(Outcome(fn(job)))
        except Exception as exc:  # noqa: BLE001 - the job's outcome, told to the parent
            out.append(Outcome(error=f"{type(exc).__name__}: {exc}"))
    answer.write(pickle.dumps(out))
    answer.flush()


def _run_chunk(target: str, jobs: Sequence[Any]) -> list[Outcome]:
    """One child over ``jobs``: their outcomes, or a failure of each if the child gave none."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[1])  # the child imports this very package
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    proc = subprocess.run([sys.executable, "-c", _CHILD], input=pickle.dumps((target, list(jobs))),
                          capture_output=True, env=env, check=False)
    if proc.returncode == 0:
        try:
            out = pickle.loads(proc.stdout)
            if isinstance(out, list) and len(out) == len(jobs):
                return out
        except Exception:  # noqa: BLE001 - an unreadable answer fails the chunk below
            pass
    last = (proc.stderr.decode(errors="replace").strip().splitlines() or ["no message"])[-1]
    return [Outcome(error=f"WorkerError: the worker process ended with code {proc.returncode}: {last}")] * len(jobs)


class ProcessMap:
    """``target(job)`` (``target`` = ``"package.module:function"``, a module-level function) for
    every job, in at most ``processes`` children at once of ``chunk`` jobs each (module
    docstring). Iterate for the outcomes in job order; :meth:`close` (or ``with``) waits for the
    running children and drops the ones not started."""

    def __init__(self, target: str, jobs: Sequence[Any], processes: int, chunk: int = 1):
        if processes < 1 or chunk < 1:
            raise ValueError(f"processes and chunk must be >= 1, got {processes} and {chunk}")
        self._pool = ThreadPoolExecutor(max_workers=processes)  # a thread waits on each child
        self._futures: list[Future[list[Outcome]]] = [
            self._pool.submit(_run_chunk, target, jobs[i:i + chunk]) for i in range(0, len(jobs), chunk)]

    def __iter__(self) -> Iterator[Outcome]:
        for future in self._futures:
            yield from future.result()

    def close(self) -> None:
        """Wait for the children running; start no other (idempotent)."""
        self._pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> ProcessMap:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@contextmanager
def no_main_in_children() -> Iterator[None]:
    """While open, ``multiprocessing`` spawn and forkserver children do not import the caller's
    ``__main__`` (its ``__file__`` is hidden and its ``__spec__`` is None; both are put back on
    exit). Whatever the children run must live in importable modules, not in ``__main__``."""
    main = sys.modules.get("__main__")
    if main is None:
        yield
        return
    missing = object()
    saved = {name: getattr(main, name, missing) for name in ("__file__", "__spec__")}
    try:
        if saved["__file__"] is not missing:
            del main.__file__
        main.__spec__ = None
        yield
    finally:
        for name, value in saved.items():
            if value is missing:
                if hasattr(main, name):
                    delattr(main, name)
            else:
                setattr(main, name, value)
