"""The client's HTTP transport (standard library only): keep-alive connections with Nagle off,
a body read into one buffer, and the errors after which a request is sent again on a new
connection (:data:`RETRIED`: the server closed an idle keep-alive connection).
"""

from __future__ import annotations

import http.client
import socket

__all__ = ["Connection", "TLSConnection", "read_body", "RETRIED"]

#: Errors of a reused keep-alive connection that the client retries once on a fresh one.
RETRIED = (http.client.RemoteDisconnected, ConnectionResetError, BrokenPipeError, http.client.CannotSendRequest,
           http.client.BadStatusLine)


def read_body(resp: http.client.HTTPResponse) -> bytes | bytearray:
    """The whole body: with a Content-Length, read into one preallocated ``bytearray``."""
    length = resp.getheader("Content-Length")
    if length is None or resp.chunked:
        return resp.read()
    buf = bytearray(int(length))
    view, got = memoryview(buf), 0
    while got < len(buf):
        n = resp.readinto(view[got:])
        if not n:
            raise http.client.IncompleteRead(bytes(view[:got]), len(buf) - got)
        got += n
    resp.read()  # lets http.client finish the response (keep-alive)
    return buf


class Connection(http.client.HTTPConnection):
    """Keep-alive connection with Nagle off: http.client sends the headers and the body in two
    writes, and Nagle plus delayed ACKs would hold the second one back."""

    def connect(self) -> None:
        super().connect()
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)


class TLSConnection(http.client.HTTPSConnection):
    def connect(self) -> None:
        super().connect()
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
