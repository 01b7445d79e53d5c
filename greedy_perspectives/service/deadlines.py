"""Read deadlines: uvicorn's httptools HTTP protocol, with a bound on how long a client may take to send.

uvicorn bounds only the idle time *between* requests (``timeout_keep_alive``, armed when a response
is complete). A socket that connects and sends nothing, or half a request head, or half a body, is
kept open for ever, and ``MAX_CONNECTIONS`` such sockets make every other request a 503. This
protocol adds one timer per connection (an ``asyncio`` ``call_later``), armed for what the
connection is waiting for:

- the request head (request line and headers): within ``head_seconds`` of the connection opening,
  or of the first byte of the request on a kept-alive connection;
- the request body: within ``body_seconds`` of the head being complete;
- nothing while the app answers, nor between requests (uvicorn's keep-alive timer runs then).

When the timer expires the connection is closed; if the client had sent part of a request that
is not answered yet, a ``408 Request Timeout`` (``Connection: close``) is written first. A
connection that never sent a byte of its request is closed without an answer. The clock does not
run out while the *server* is busy on the connection: while it writes an answer (to the request
before, or to this one before its body is in), or stopped reading (uvicorn's flow control: the app
has not yet taken a large body, or a pipelined request waits for the one before it); the timer is
then armed again for its whole period. A client that sends its request within the bounds, however
slowly, is served.

:func:`deadline_protocol` makes the protocol class with given bounds, for ``uvicorn.Config(http=...)``
(:func:`greedy_perspectives.service.server.server_config`). It is a subclass of the protocol that
``http="auto"`` selects when httptools is installed (it is in the ``service`` extra); it overrides
the parser callbacks ``on_message_begin``, ``on_headers_complete``, ``on_message_complete``, the
``asyncio.Protocol`` methods, ``on_response_complete`` and ``handle_websocket_upgrade``, each
calling uvicorn's too.
"""

from __future__ import annotations

import asyncio
from typing import Any

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from .limits import BODY_SECONDS, HEAD_SECONDS

__all__ = ["DeadlineProtocol", "deadline_protocol"]

#: written when a request is not complete in time (then the connection is closed)
_TIMEOUT_ANSWER = (b"HTTP/1.1 408 Request Timeout\r\ncontent-type: text/plain; charset=utf-8\r\n"
                   b"content-length: 16\r\nconnection: close\r\n\r\nrequest timeout\n")


class DeadlineProtocol(HttpToolsProtocol):
    """uvicorn's httptools protocol with head and body read deadlines (module docstring)."""

    #: s: the request head must be complete within this (from the connection or the request's first byte)
    head_seconds: float = HEAD_SECONDS
    #: s: the request body must be complete within this of the head
    body_seconds: float = BODY_SECONDS

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._timer: asyncio.TimerHandle | None = None
        self._waiting_for = ""  # "head", "body", or "" (nothing from the client: answering, or idle)
        self._begun = False  # a byte of the current request head arrived

    # asyncio.Protocol
    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._wait_for("head")

    def connection_lost(self, exc: Exception | None) -> None:
        self._wait_for("")
        super().connection_lost(exc)

    def data_received(self, data: bytes) -> None:
        if not self._waiting_for:  # the first bytes of the next request: its head's clock starts
            self._wait_for("head")
        super().data_received(data)

    def handle_websocket_upgrade(self) -> None:
        self._wait_for("")  # the connection is handed to the WebSocket protocol, which has its own timers
        super().handle_websocket_upgrade()

    # httptools parser callbacks (called from super().data_received, in the order of the bytes)
    def on_message_begin(self) -> None:
        super().on_message_begin()
        self._begun = True
        if self._waiting_for != "head":  # a pipelined request, after the one before it in the same bytes
            self._wait_for("head")

    def on_headers_complete(self) -> None:
        super().on_headers_complete()
        self._begun = False
        self._wait_for("body")  # a request without a body completes at once (on_message_complete)

    def on_message_complete(self) -> None:
        super().on_message_complete()
        self._wait_for("")

    def on_response_complete(self) -> None:
        super().on_response_complete()  # arms uvicorn's keep-alive timer, unless a pipelined request starts
        if self._waiting_for:  # but a next request is being read already: its deadline holds, not keep-alive's
            self._unset_keepalive_if_required()

    # the timer
    def _wait_for(self, what: str) -> None:
        """Cancel the running timer and arm one for ``what`` (``""``: none)."""
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        self._waiting_for = what
        if what:
            seconds = self.head_seconds if what == "head" else self.body_seconds
            self._timer = self.loop.call_later(seconds, self._expired)

    def _expired(self) -> None:
        self._timer = None
        if self.transport.is_closing():
            return
        cycle, body = self.cycle, self._waiting_for == "body"
        # In the head phase self.cycle is the request before (or None); in the body phase, this one.
        answered = body and cycle.response_started  # the app answered without waiting for the body
        answering = (cycle is not None and cycle.response_started and not cycle.response_complete) if body else \
            (cycle is not None and not cycle.response_complete)
        if answering or self.pipeline or self.flow.read_paused:
            self._wait_for(self._waiting_for)  # the server is busy, not the client: wait again
            return
        if (self._begun or body) and not answered:
            self.transport.write(_TIMEOUT_ANSWER)
            if body:
                cycle.disconnected = True  # the app, waiting for the body, gets http.disconnect and sends nothing
        self._waiting_for = ""
        self.transport.close()


def deadline_protocol(head_seconds: float = HEAD_SECONDS, body_seconds: float = BODY_SECONDS) -> type[DeadlineProtocol]:
    """A :class:`DeadlineProtocol` class with these bounds (s), for ``uvicorn.Config(http=...)``."""
    if not (head_seconds > 0 and body_seconds > 0):
        raise ValueError(f"read deadlines must be > 0 s, got head {head_seconds}, body {body_seconds}")
    return type("DeadlineProtocol", (DeadlineProtocol,), {"head_seconds": head_seconds, "body_seconds": body_seconds})
