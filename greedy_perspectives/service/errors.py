"""Every refusal as an ``ErrorBody`` ``{"status", "field", "message"}``, the message one line
that starts with the field (a path like ``views[0].poses[3][1]``, ``body`` or ``scenario``).

Statuses: malformed JSON 400; an unknown scenario or path 404 (405 for a wrong method); a batch
or body over its limit 413; anything else invalid 422 (a row entry also names its column, e.g.
``views[0].states[0][2] (heading)``); a full queue or a stopping service 503 with
``Retry-After: 1``. An unexpected exception is a bug: logged, answered 500, never a crash.
Only the first pydantic error is reported.
"""

from __future__ import annotations

import logging
from collections.abc import Awaitable, Callable, Sequence
from typing import Any

import orjson
from fastapi import Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from ..scenario.model import POSE_COLUMNS, STATE_COLUMNS
from .limits import MAX_PRIOR_ROWS, MAX_QUERIES
from .schema import _TAGS, RequestError

__all__ = ["error_response", "validation_response", "HANDLERS"]

log = logging.getLogger("greedy_perspectives.service")


def error_response(status: int, field: str, message: str, headers: dict[str, str] | None = None) -> Response:
    """An ``ErrorBody`` response (``message`` already starts with ``field``)."""
    return Response(orjson.dumps({"status": status, "field": field, "message": message}), status_code=status,
                    media_type="application/json", headers=headers)


def _loc_path(loc: Sequence[Any]) -> str:
    """``("body", "views", 0, "poses", 3, 1)`` -> ``views[0].poses[3][1]`` (union tags dropped)."""
    out = ""
    for part in loc:
        if part in _TAGS or (part == "body" and not out):
            continue
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "body"


def validation_response(exc: RequestValidationError) -> Response:
    """The first pydantic error as an ``ErrorBody``: malformed JSON 400, an unknown scenario 404,
    a batch over its limit 413, anything else 422 (a row entry also names its column)."""
    errors = exc.errors()
    err: dict[str, Any] = dict(errors[0]) if errors else {"loc": ("body",), "msg": "invalid request",
                                                           "type": "value_error"}
    kind = err.get("type", "")
    loc = tuple(p for p in err.get("loc", ("body",)) if not (isinstance(p, str) and p in _TAGS)) or ("body",)
    if kind == "json_invalid":
        detail = (err.get("ctx") or {}).get("error", "")
        pos = loc[1] if len(loc) > 1 else "?"
        return error_response(400, "body", f"body: malformed JSON at character {pos}: {detail}")
    if loc[:2] == ("path", "scenario"):
        return error_response(404, "scenario", f"scenario: unknown scenario {err.get('input')!r}; loaded: "
                                               f"{(err.get('ctx') or {}).get('expected', '')}")
    path = _loc_path(loc)
    if kind == "too_long" and loc and loc[-1] == "prior":
        limit = (err.get("ctx") or {}).get("max_length", MAX_PRIOR_ROWS)
        return error_response(413, path, f"{path}: more than the limit of {limit} rows")
    if kind == "too_long" and loc and loc[-1] in ("views", "queries", "states", "poses"):
        return error_response(413, path, f"{path}: more than the limit of {MAX_QUERIES} entries per request")
    msg = str(err.get("msg", "invalid"))
    named = path
    if len(loc) >= 3 and isinstance(loc[-1], int) and isinstance(loc[-2], int) and loc[-3] in ("states", "poses"):
        cols = STATE_COLUMNS if loc[-3] == "states" else POSE_COLUMNS
        if 0 <= loc[-1] < len(cols):
            named = f"{path} ({cols[loc[-1]]})"  # a row entry: say which column it is
    return error_response(422, path, f"{named}: {msg}")


async def _on_request_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, RequestError)
    headers = {"Retry-After": "1"} if exc.status == 503 else None
    return error_response(exc.status, exc.field, exc.message, headers)


async def _on_invalid(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, RequestValidationError)
    return validation_response(exc)


def _allowed(request: Request) -> str:
    """The methods the routes matching ``request``'s path accept (RFC 9110: a 405 names them)."""
    from starlette.routing import Match

    methods: set[str] = set()
    for route in request.app.routes:
        match, _ = route.matches({**request.scope, "method": "GET"}) if hasattr(route, "matches") else (None, None)
        if match is not None and match != Match.NONE:
            methods |= set(getattr(route, "methods", None) or ())
    return ", ".join(sorted(methods))


async def _on_http_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, StarletteHTTPException)
    field = "path" if exc.status_code in (404, 405) else "request"
    headers = dict(exc.headers or {})
    if exc.status_code == 405 and "allow" not in {k.lower() for k in headers}:
        headers["Allow"] = _allowed(request)
    return error_response(exc.status_code, field, f"{field}: {exc.detail}", headers or None)


async def _on_unexpected(request: Request, exc: Exception) -> Response:  # a bug: logged, never a crash
    log.exception("unexpected error on %s", request.url.path)
    return error_response(500, "server", f"server: internal error ({type(exc).__name__})")


#: exception type -> handler, registered in this order.
HANDLERS: tuple[tuple[type[Exception], Callable[[Request, Exception], Awaitable[Response]]], ...] = (
    (RequestError, _on_request_error), (RequestValidationError, _on_invalid),
    (StarletteHTTPException, _on_http_error), (Exception, _on_unexpected))
