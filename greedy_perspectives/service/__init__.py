"""The reward oracle over HTTP/JSON, for planners written in any language (docs/service.md).

``greedy-perspectives serve SCENARIO...`` runs :func:`serve`: a FastAPI app (OpenAPI schema at
``/openapi.json``, docs at ``/docs``) served by uvicorn, bound to 127.0.0.1 unless told otherwise.

Threading model (why: an OpenGL context may only be used from the thread that made it):

- the uvicorn event loop (main thread) parses and validates requests, turns each into a *job* of
  homogeneous *parts* (one camera, one kind, one time step for poses) and encodes the answers;
- one :class:`OracleWorker` thread owns every :class:`~greedy_perspectives.oracle.RewardOracle`
  (one per scenario, so one renderer and GL context each) and is the only thread that calls them.
  Jobs wait in a bounded queue; the worker takes every job that is waiting (up to
  :data:`COALESCE_QUERIES` rows), merges the parts that share a scenario, camera, kind and time
  step across jobs into one oracle call, and scatters the rows back. Concurrent clients therefore
  share one cache and one batch, and a bad request is rejected before it reaches the worker;
- on SIGTERM uvicorn stops accepting connections, waits for in-flight requests (whose jobs the
  worker still runs), then the app's lifespan stops the worker after it drained its queue.

Everything a client sends is validated here (types by the pydantic models, ranges against the
scenario with numpy), so an answer is either right or a 4xx naming the field; see
``ErrorBody`` for the error format and :data:`LIMITS` for the limits.

One concept a module:

- :mod:`.limits`: every limit, with its unit and reason (and the default port);
- :mod:`.schema`: the pydantic request models, ``ErrorBody`` and :class:`RequestError`;
- :mod:`.parts`: requests -> :class:`Part` s, range checks, batch counts;
- :mod:`.worker`: :class:`OracleWorker`, the thread that owns the oracles;
- :mod:`.answers`: scenario descriptions and view-reward answers;
- :mod:`.errors`: exceptions -> ``ErrorBody`` answers (the status of every refusal);
- :mod:`.body`: request bodies, bounded before parsing and validated in one pass;
- :mod:`.app`: :func:`create_app` and the routes (module functions);
- :mod:`.deadlines`: uvicorn's HTTP protocol with read deadlines (request head, body);
- :mod:`.server`: :func:`load_scenarios`, :func:`bind`, :func:`server_config`, :func:`serve`.

The array codec is :mod:`greedy_perspectives.wire`, shared with the client. Every name that was
importable from the former single module ``service.py`` and is used elsewhere is importable here.
"""

from __future__ import annotations

from .answers import describe_scenario, reward_answer
from .app import create_app
from .limits import (
    COALESCE_QUERIES,
    DEFAULT_PORT,
    GRACEFUL_SECONDS,
    LIMITS,
    MAX_ABS_YAW,
    MAX_ALTITUDE,
    MAX_BODY_BYTES,
    MAX_INLINE_CAMERAS,
    MAX_MEMO_POSES,
    MAX_PENDING_QUERIES,
    MAX_QUERIES,
    MAX_RENDER_SIDE,
)
from .parts import Part, check_counts, group_parts, query_parts
from .schema import (
    CameraSpec,
    DensitiesRequest,
    ErrorBody,
    ImageRequest,
    PoseQuery,
    RequestError,
    ServiceBusy,
    StateQuery,
    ViewGroup,
    ViewRewardRequest,
)
from .server import bind, load_scenarios, serve
from .worker import OracleWorker, WorkerStats

__all__ = [
    "LIMITS", "OracleWorker", "ServiceBusy", "RequestError", "create_app", "serve", "describe_scenario",
    "CameraSpec", "ViewGroup", "StateQuery", "PoseQuery", "DensitiesRequest", "ViewRewardRequest",
    "ImageRequest", "ErrorBody",
    # also importable, as from the former module
    "load_scenarios", "bind", "group_parts", "query_parts", "check_counts", "Part", "WorkerStats",
    "reward_answer", "DEFAULT_PORT", "MAX_QUERIES", "MAX_BODY_BYTES", "MAX_PENDING_QUERIES", "COALESCE_QUERIES",
    "MAX_RENDER_SIDE", "MAX_ALTITUDE", "MAX_ABS_YAW", "MAX_INLINE_CAMERAS", "MAX_MEMO_POSES", "GRACEFUL_SECONDS",
]
