"""Request bodies: read whole and bounded before parsing, then parsed and validated in one pass.

:class:`BodyLimit` (ASGI middleware) refuses a body past ``MAX_BODY_BYTES`` with 413 before any
parsing, and makes every POST body JSON whatever its Content-Type (curl sends form-encoded);
:func:`parse_body` validates it against a request model with pydantic's JSON parser (400 for
malformed JSON, the model's errors otherwise); :func:`body_doc` declares the model in the schema.
"""

from __future__ import annotations

from typing import Any

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ValidationError

from .errors import error_response
from .schema import RequestError

__all__ = ["BodyLimit", "parse_body", "body_doc"]


class BodyLimit:
    """ASGI middleware: read the whole body first (413 past ``limit`` bytes, before any parsing)
    and parse every POST body as JSON whatever its Content-Type (curl sends form-encoded)."""

    def __init__(self, app: Any, limit: int):
        self.app, self.limit = app, limit

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = [(k, v) for k, v in scope.get("headers", []) if k != b"content-type"]
        length = dict(scope.get("headers", [])).get(b"content-length")
        if length is not None:
            try:
                too_big = int(length) > self.limit
            except ValueError:
                await error_response(400, "body", "body: invalid Content-Length")(scope, receive, send)
                return
            if too_big:
                await self._too_big(int(length), scope, receive, send)
                return
        chunks, size, more = [], 0, True
        while more:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.limit:
                await self._too_big(size, scope, receive, send)
                return
            chunks.append(chunk)
            more = message.get("more_body", False)
        body = b"".join(chunks)
        replayed = False

        async def replay() -> dict:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        scope = dict(scope, headers=headers + [(b"content-type", b"application/json")])
        await self.app(scope, replay, send)

    async def _too_big(self, size: int, scope: dict, receive: Any, send: Any) -> None:
        await error_response(413, "body", f"body: {size} bytes or more, the limit is {self.limit} bytes")(
            scope, receive, send)


def body_doc(model: type[BaseModel]) -> dict[str, Any]:
    """``openapi_extra`` declaring ``model`` as the JSON request body (bodies are parsed by
    :func:`parse_body`, not by FastAPI, so the schema is declared here and added in ``_openapi``)."""
    return {"requestBody": {"required": True, "content": {"application/json": {
        "schema": {"$ref": f"#/components/schemas/{model.__name__}"}}}}}


async def parse_body(request: Request, model: type[BaseModel]) -> Any:
    """Parse and validate the body in one pass of pydantic's JSON parser: faster than json.loads
    plus validation, and it reads NaN/Infinity (and 1e400 as inf) so that the finite-number check
    rejects them naming the field; a syntax error is a 400."""
    body = await request.body()
    try:
        return model.model_validate_json(body)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        for err in errors:
            if err.get("type") == "json_invalid":
                detail = (err.get("ctx") or {}).get("error", err.get("msg", ""))
                raise RequestError(400, "body", f"malformed JSON: {detail}" if body.strip() else
                                   "expected a JSON object, got an empty body") from None
        raise RequestValidationError([dict(e, loc=("body",) + tuple(e.get("loc", ()))) for e in errors]) from None
