"""The service's limits: every bound it puts on a client, each with its unit and its reason.

The module itself imports no web stack and no GL (but ``import greedy_perspectives.service.limits``
runs the package's ``__init__``, which does: code that must work without the ``service`` extra, like
the CLI, takes ``DEFAULT_PORT`` from :mod:`greedy_perspectives.wire`). The numbers are documented in
docs/service.md ("Limits") and :data:`LIMITS` is served in every scenario description. The pose
box (``MAX_ALTITUDE``, ``MAX_ABS_YAW``) is the scenario's (:mod:`greedy_perspectives.scenario.model`,
the one home of the state/pose bounds).
"""

from __future__ import annotations

from ..scenario.model import MAX_ABS_YAW, MAX_ALTITUDE, MAX_RENDER_SIDE
from ..wire import DEFAULT_PORT

__all__ = ["DEFAULT_PORT", "MAX_QUERIES", "MAX_BODY_BYTES", "MAX_RUN_BYTES", "MAX_PENDING_QUERIES", "COALESCE_QUERIES",
           "MAX_RENDER_SIDE", "MAX_ALTITUDE", "MAX_ABS_YAW", "MAX_INLINE_CAMERAS", "MAX_MEMO_POSES",
           "GRACEFUL_SECONDS", "MAX_CONNECTIONS", "KEEP_ALIVE_SECONDS", "HEAD_SECONDS", "BODY_SECONDS",
           "MAX_READ_TIMEOUT",
           "LISTEN_BACKLOG", "START_SECONDS",
           "LIMITS"]

# DEFAULT_PORT (TCP port of ``serve``) is defined in greedy_perspectives.wire, which the client
# shares without importing the service; it is re-exported here with the other limits.

#: views (rows plus query objects) in one request; more: 413. Bounds one request's memory and latency.
MAX_QUERIES = 4096
#: bytes: a run document uploaded to the viewer (``POST /viewer/runs``); more: 413. A plan of 12
#: drones over 100 steps is ~0.1 MB; the runs are kept in memory (at most viewer.MAX_RUNS a
#: scenario). Not in LIMITS: a viewer page's bound, not the oracle API's.
MAX_RUN_BYTES = 2 * 1024 * 1024
#: rows (time steps) of a view-reward request's prior coverage; more: 413. Far above any horizon.
MAX_PRIOR_ROWS = 100_000
#: bytes: a request body; more: 413. The body is read completely before parsing.
MAX_BODY_BYTES = 4 * 1024 * 1024
#: views queued for the worker over all requests; more: 503 (retry). Back-pressure, not unbounded memory.
MAX_PENDING_QUERIES = 65536
#: views the worker takes into one batch: coalesced jobs are merged up to this.
COALESCE_QUERIES = 16384
# MAX_RENDER_SIDE (px: rendered width or height of a camera or an image; GL framebuffers and
# answer size) is the scenario model's too: a scenario file is held to the same bound.
# MAX_ALTITUDE (m: poses need 0 <= z <= this) and MAX_ABS_YAW (rad: poses need |yaw| <= this)
# are imported from scenario.model above, with their reasons.
#: per scenario: memo tables of inline cameras kept in memory (LRU; each is ~10-20 MB, evicted ones
#: are reloaded from disk).
MAX_INLINE_CAMERAS = 8
#: per camera: continuous-pose answers kept in memory before they are cleared (recomputed or
#: reloaded on demand, never wrong).
MAX_MEMO_POSES = 1_000_000
#: s: after SIGTERM, how long in-flight requests may take to finish.
GRACEFUL_SECONDS = 30
#: concurrent connections (uvicorn ``limit_concurrency``; more: 503).
MAX_CONNECTIONS = 1024
#: s: an idle keep-alive connection stays open this long (clients reuse one per thread).
KEEP_ALIVE_SECONDS = 30
#: s: a request's head (request line and headers) must be in within this of the connection opening
#: or of the request's first byte; later: 408 and the connection is closed (closed silently if no byte
#: came). A head is a few hundred bytes; without a bound, MAX_CONNECTIONS idle or slow sockets would
#: make every other request a 503 (service.deadlines).
HEAD_SECONDS = 10
#: s: a request's body must be in within this of its head; later: 408, closed. MAX_BODY_BYTES in this
#: time is ~140 kB/s, far below any link the service is meant for; bounds slow-body sockets as above.
BODY_SECONDS = 30
#: s: the most ``serve --read-timeout`` may set the three bounds above to (a bound, not a way round one).
MAX_READ_TIMEOUT = 3600
#: connections: the listening socket's backlog (bursts of clients connecting at once).
LISTEN_BACKLOG = 2048
#: s: how long the worker may take to make its oracles and GL contexts before start() gives up.
START_SECONDS = 300.0

#: The limits a client can run into, as served in every scenario description (keys with units).
LIMITS = {
    "max_queries_per_request": MAX_QUERIES, "max_body_bytes": MAX_BODY_BYTES,
    "max_pending_queries": MAX_PENDING_QUERIES, "coalesce_queries": COALESCE_QUERIES,
    "max_render_side_px": MAX_RENDER_SIDE, "max_altitude_m": MAX_ALTITUDE, "max_abs_yaw_rad": MAX_ABS_YAW,
    "graceful_shutdown_s": GRACEFUL_SECONDS,
}
