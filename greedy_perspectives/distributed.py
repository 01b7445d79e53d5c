"""Old import path of the Ray executor: it moved to :mod:`greedy_perspectives.runs.distributed`.

``_Queue`` is :class:`greedy_perspectives.runs.queue.WorkQueue`, the one hand-out order of both
executors.
"""

from __future__ import annotations

from .runs.distributed import (
    EXECUTORS,
    RAY_HINT,
    _absolute,
    _probe,
    _ray_init,
    _visible,
    forwarded_environment,
    run_distributed,
)
from .runs.queue import WorkQueue as _Queue

__all__ = ["run_distributed", "EXECUTORS", "RAY_HINT", "forwarded_environment", "_Queue", "_absolute", "_probe",
           "_ray_init", "_visible"]
